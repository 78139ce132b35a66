//! Property tests of the maths: random skeletons, poses and views, projected orthographically
//! with the exact bits, reconstruct within 1e-6 of the span; the three-point rule recovers the
//! scale from exact clicks; the bound holds; nothing non-finite ever comes out.

use celcap::skeleton::Skeleton;
use celcap::solve::scale::{candidate_variance, scale_bound, scale_candidates_from_triple};
use celcap::solve::{solve_frame, Depth, FrameObs, OrbitCamera, Scales};
use celcap::synth::{observe, to_view, Rng, View};
use glam::{DMat3, DQuat, DVec2, DVec3};
use proptest::prelude::*;

/// A random tree: joint i > 0 hangs on a random earlier joint.
fn skeleton(parents: &[usize], offsets: &[[f64; 3]]) -> Skeleton {
    let mut tree = vec![("j0".to_string(), None, DVec3::ZERO)];
    for (i, (&p, o)) in parents.iter().zip(offsets).enumerate() {
        let parent = p % (i + 1);
        tree.push((
            format!("j{}", i + 1),
            Some(format!("j{parent}")),
            DVec3::from(*o),
        ));
    }
    Skeleton::from_tree("random", &tree).unwrap()
}

fn pose(s: &Skeleton, rot: &[[f64; 3]]) -> Vec<DVec3> {
    let mut p = vec![DVec3::ZERO; s.len()];
    let mut r = vec![DMat3::IDENTITY; s.len()];
    for j in 0..s.len() {
        let q = DQuat::from_euler(glam::EulerRot::ZXY, rot[j][0], rot[j][1], rot[j][2]);
        match s.joints[j].parent {
            None => r[j] = DMat3::from_quat(q),
            Some(par) => {
                r[j] = r[par] * DMat3::from_quat(q);
                p[j] = p[par] + r[par] * s.joints[j].offset;
            }
        }
    }
    p
}

fn offsets() -> impl Strategy<Value = Vec<[f64; 3]>> {
    prop::collection::vec(prop::array::uniform3(-1.0f64..1.0), 1..30)
}

/// A triangle turned at random and drawn at a scale `ppu` (orthographic): its clicks, rest sides
/// and `ppu`, where it is neither nearly edge-on nor tiny (the three-point rule needs area).
fn seen_triangles() -> impl Strategy<Value = ([DVec2; 3], [f64; 3], f64)> {
    (
        prop::array::uniform3(prop::array::uniform3(-1.0f64..1.0)),
        prop::array::uniform3(-3.2f64..3.2),
        5.0f64..2000.0,
    )
        .prop_filter_map("edge-on or tiny", |(tri, rot, ppu)| {
            seen_triangle(tri, rot, ppu).map(|(uv, r)| (uv, r, ppu))
        })
}

/// The candidate of `c` nearest `to`.
fn nearest(c: &[f64], to: f64) -> f64 {
    c.iter()
        .copied()
        .min_by(|a, b| (a - to).abs().total_cmp(&(b - to).abs()))
        .unwrap()
}

/// The triangle `tri` turned by `rot` and drawn at `ppu`: its clicks and rest sides, `None` when
/// it is nearly edge-on or tiny.
fn seen_triangle(tri: [[f64; 3]; 3], rot: [f64; 3], ppu: f64) -> Option<([DVec2; 3], [f64; 3])> {
    let q = DQuat::from_euler(glam::EulerRot::ZXY, rot[0], rot[1], rot[2]);
    let p = tri.map(|t| q * DVec3::from(t));
    let r = [
        p[0].distance(p[1]),
        p[1].distance(p[2]),
        p[2].distance(p[0]),
    ];
    let uv = p.map(|x| DVec2::new(x.x * ppu, -x.y * ppu));
    let area2d = (uv[1] - uv[0]).perp_dot(uv[2] - uv[0]).abs() / (ppu * ppu);
    let area3d = (p[1] - p[0]).cross(p[2] - p[0]).length();
    (r.iter().all(|&x| x > 0.05) && area2d > 0.05 * area3d && area3d > 1e-2).then_some((uv, r))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn exact_clicks_and_bits_reconstruct_the_pose(
        offs in offsets(),
        parents in prop::collection::vec(0usize..1000, 30),
        rots in prop::collection::vec(prop::array::uniform3(-3.2f64..3.2), 31),
        yaw in -180.0f64..180.0, pitch in -80.0f64..80.0, ppu in 5.0f64..2000.0,
    ) {
        let s = skeleton(&parents[..offs.len()], &offs);
        let world = pose(&s, &rots);
        let view = View { camera: OrbitCamera::new(yaw, pitch), pixels_per_unit: ppu, center: DVec2::new(400.0, 300.0) };
        let obs = observe(&s, &world, &view, 0.0, &mut Rng::new(0));
        let bits: Vec<Depth> = obs.depth.iter().map(|d| d.unwrap_or(Depth::Near)).collect();
        let sol = solve_frame(&s, &obs, &bits, &Scales::uniform(ppu, &s), 0.0);
        let span = s.rest_span().max(1e-9);
        let truth: Vec<DVec3> = world.iter().map(|&p| to_view(&view, p)).collect();
        let root = sol.joints[0].unwrap();
        for j in 0..s.len() {
            let p = sol.joints[j].unwrap();
            let e = ((p - root) - (truth[j] - truth[0])).length();
            prop_assert!(e <= 1e-6 * span, "joint {j}: error {e} of span {span}");
        }
        prop_assert!(sol.clamped.is_empty(), "exact clicks clamp nothing: {:?}", sol.clamped);
        // The bound holds: no bone looks longer than it is.
        let b = scale_bound(&s, &obs, &[]).unwrap_or(0.0);
        prop_assert!(b <= ppu * (1.0 + 1e-9), "bound {b} above the true scale {ppu}");
    }

    #[test]
    fn three_points_recover_the_scale((uv, r, ppu) in seen_triangles()) {
        let c = scale_candidates_from_triple(uv, r);
        prop_assert!(c.iter().any(|&x| (x - ppu).abs() <= 1e-5 * ppu), "{c:?} lacks {ppu}");
    }

    #[test]
    fn a_candidates_variance_is_how_it_moves_with_the_clicks((uv, r, ppu) in seen_triangles()) {
        let c = scale_candidates_from_triple(uv, r);
        // Away from a double root, where the candidate's slope is steep.
        prop_assume!(c.len() == 2 && c[1] > 1.05 * c[0]);
        let ppu = nearest(&c, ppu);
        // Central differences over the six click coordinates, the same root followed.
        let h = 1e-5 * ppu;
        let at = |uv: [DVec2; 3]| nearest(&scale_candidates_from_triple(uv, r), ppu);
        let mut fd = 0.0;
        for i in 0..3 {
            for d in [DVec2::X, DVec2::Y] {
                let (mut up, mut down) = (uv, uv);
                up[i] += h * d;
                down[i] -= h * d;
                let g = (at(up) - at(down)) / (2.0 * h) / ppu;
                fd += g * g;
            }
        }
        let v = candidate_variance(uv, r, ppu);
        prop_assert!((v - fd).abs() <= 1e-3 * fd, "{v} against {fd}");
    }

    #[test]
    fn a_candidate_the_clicks_do_not_fix_has_no_weight(
        a in prop::array::uniform2(-100.0f64..100.0),
        b in prop::array::uniform2(-100.0f64..100.0),
        c in prop::array::uniform2(-100.0f64..100.0),
        r in prop::array::uniform3(0.1f64..2.0),
    ) {
        let uv = [DVec2::from(a), DVec2::from(b), DVec2::from(c)];
        let cands = scale_candidates_from_triple(uv, r);
        for &p in cands.iter() {
            let v = candidate_variance(uv, r, p);
            prop_assert!(v >= 0.0, "{v}");
        }
        // The vertex of a quadratic without a real root: its slope there is 0.
        let k = r[2] * r[2] - r[0] * r[0] - r[1] * r[1];
        let (a2, b2, c2) = ((uv[0] - uv[1]).length_squared(), (uv[1] - uv[2]).length_squared(), (uv[2] - uv[0]).length_squared());
        let m = a2 + b2 - c2;
        let qa = 4.0 * a2 * b2 - m * m;
        let qb = -(4.0 * (a2 * r[1] * r[1] + b2 * r[0] * r[0]) + 2.0 * k * m);
        let t = -qb / (2.0 * qa);
        prop_assume!(t > 0.0 && t.is_finite());
        prop_assert_eq!(candidate_variance(uv, r, 1.0 / t.sqrt()), f64::INFINITY);
    }

    #[test]
    fn any_clicks_give_finite_joints_or_none(
        offs in offsets(),
        parents in prop::collection::vec(0usize..1000, 30),
        pts in prop::collection::vec(prop::option::of(prop::array::uniform2(-1e6f64..1e6)), 31),
        near in prop::collection::vec(any::<bool>(), 31),
        ppu in 1e-3f64..1e4, root_z in -1e3f64..1e3,
    ) {
        let s = skeleton(&parents[..offs.len()], &offs);
        let obs = FrameObs {
            points: pts[..s.len()].iter().map(|p| p.map(DVec2::from)).collect(),
            depth: vec![None; s.len()],
        };
        let bits: Vec<Depth> = near[..s.len()].iter().map(|&n| if n { Depth::Near } else { Depth::Far }).collect();
        let sol = solve_frame(&s, &obs, &bits, &Scales::uniform(ppu, &s), root_z);
        for j in 0..s.len() {
            match sol.joints[j] {
                Some(p) => prop_assert!(p.is_finite()),
                None => prop_assert!(!obs.reachable(&s, j)),
            }
        }
        for c in &sol.clamped {
            prop_assert!(c.excess_px.is_finite() && c.excess_frac.is_finite());
        }
    }
}
