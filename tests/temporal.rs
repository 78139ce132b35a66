//! The default whole-shot solve on real motion with noisy clicks: its contract (user bits hard,
//! user scale wins, absent joints absent, strength 0 = the paper's per-frame answer) and that it
//! beats the per-frame answer on noisy clicks.

use celcap::skeleton::{bvh, Skeleton};
use celcap::solve::{solve_frame, solve_observations, Depth, FrameObs, OrbitCamera, SolveOptions};
use celcap::synth::{observe, to_view, Rng, View};
use glam::{DVec2, DVec3};
use proptest::prelude::*;

struct Shot {
    skel: Skeleton,
    worlds: Vec<Vec<DVec3>>,
    obs: Vec<FrameObs>,
    times: Vec<f64>,
    view: View,
}

/// The BVH file `file` of `tests/data`.
fn data(file: &str) -> bvh::BvhData {
    let src = std::fs::read_to_string(format!("{}/tests/data/{file}", env!("CARGO_MANIFEST_DIR")))
        .unwrap();
    bvh::parse(&src, file).unwrap()
}

/// The accuracy benchmark's view of `skel` from `yaw` (pitch 10, the figure's span 500 px).
fn span_view(skel: &Skeleton, yaw: f64) -> View {
    View {
        camera: OrbitCamera::new(yaw, 10.0),
        pixels_per_unit: 500.0 / skel.rest_span(),
        center: DVec2::new(960.0, 540.0),
    }
}

fn shot(file: &str, yaw: f64, noise: f64, seed: u64, frames: usize) -> Shot {
    let data = data(file);
    let skel = data.skeleton.clone();
    let view = span_view(&skel, yaw);
    let worlds: Vec<Vec<DVec3>> = (0..data.frame_count().min(frames))
        .map(|f| data.world_positions(f))
        .collect();
    let obs = observed(&skel, &worlds, &view, noise, seed);
    let times = (0..worlds.len())
        .map(|f| f as f64 * data.frame_time)
        .collect();
    Shot {
        skel,
        worlds,
        obs,
        times,
        view,
    }
}

/// Mean root-relative error, mm on a 1.7 m figure.
/// Every frame of `worlds` clicked in `view` with `noise` px (draws from `seed`), all bits given.
fn observed(
    skel: &Skeleton,
    worlds: &[Vec<DVec3>],
    view: &View,
    noise: f64,
    seed: u64,
) -> Vec<FrameObs> {
    let mut rng = Rng::new(seed);
    worlds
        .iter()
        .map(|w| observe(skel, w, view, noise, &mut rng))
        .collect()
}

fn mean_error(s: &Shot, poses: &[celcap::solve::FramePose]) -> f64 {
    let span = s.skel.rest_span();
    let (mut sum, mut n) = (0.0, 0usize);
    for (w, pose) in s.worlds.iter().zip(poses) {
        let t: Vec<DVec3> = w.iter().map(|&p| to_view(&s.view, p)).collect();
        let root = pose.joints[0].unwrap();
        for (j, p) in pose.joints.iter().enumerate().skip(1) {
            let p = p.unwrap();
            sum += ((p - root) - (t[j] - t[0])).length() / span * 1700.0;
            n += 1;
        }
    }
    sum / n as f64
}

/// [`mean_error`] of frame `f` of `s` alone.
fn frame_error(s: &Shot, poses: &[celcap::solve::FramePose], f: usize) -> f64 {
    mean_error(
        &Shot {
            skel: s.skel.clone(),
            worlds: vec![s.worlds[f].clone()],
            obs: Vec::new(),
            times: Vec::new(),
            view: s.view,
        },
        &poses[f..=f],
    )
}

#[test]
fn smoothing_beats_the_per_frame_answer_on_noisy_clicks() {
    let s = shot("jumping_jacks.bvh", 45.0, 1.0, 3, 125);
    let ppu = s.view.pixels_per_unit;
    let given = SolveOptions {
        pixels_per_unit: Some(ppu),
        ..Default::default()
    };
    let default = solve_observations(&s.skel, &s.obs, &s.times, &given).unwrap();
    assert!(
        (default.smoothing - 1.0).abs() < 0.3,
        "noise estimate {}",
        default.smoothing
    );
    let paper = solve_observations(
        &s.skel,
        &s.obs,
        &s.times,
        &SolveOptions {
            smoothing: Some(0.0),
            ..given.clone()
        },
    )
    .unwrap();
    let (a, b) = (
        mean_error(&s, &default.solution.poses),
        mean_error(&s, &paper.solution.poses),
    );
    assert!(a < 0.8 * b, "default {a} mm, per-frame {b} mm");
}

#[test]
fn strength_zero_is_the_paper_answer_and_a_user_scale_wins() {
    let s = shot("dab.bvh", 30.0, 1.0, 5, 60);
    let ppu = s.view.pixels_per_unit * 1.01;
    let o = SolveOptions {
        pixels_per_unit: Some(ppu),
        smoothing: Some(0.0),
        ..Default::default()
    };
    let solved = solve_observations(&s.skel, &s.obs, &s.times, &o).unwrap();
    assert_eq!(solved.scales.pixels_per_unit, ppu);
    for (f, obs) in s.obs.iter().enumerate() {
        let bits: Vec<_> = obs
            .depth
            .iter()
            .map(|d| d.unwrap_or(celcap::solve::Depth::Near))
            .collect();
        let want = solve_frame(&s.skel, obs, &bits, &solved.scales, 0.0);
        assert_eq!(solved.solution.poses[f].joints, want.joints, "frame {f}");
    }
    // A user scale wins with the default smoothing too.
    let o = SolveOptions {
        pixels_per_unit: Some(ppu),
        ..Default::default()
    };
    let solved = solve_observations(&s.skel, &s.obs, &s.times, &o).unwrap();
    assert_eq!(solved.scales.pixels_per_unit, ppu);
}

#[test]
fn the_shots_own_scale_is_reported_beside_a_user_scale() {
    // Noisy clicks, no held drawings: the scale the shot says is measured on the same smoothed
    // clicks whether or not the user gives one, and reported the same.
    let s = shot("dab.bvh", 30.0, 1.0, 5, 60);
    let estimated = solve_observations(&s.skel, &s.obs, &s.times, &SolveOptions::default());
    let estimated = estimated.unwrap();
    let shot_ppu = estimated.estimate.pixels_per_unit.expect("a scale");
    assert_eq!(estimated.scales.pixels_per_unit, shot_ppu);
    assert!(
        (shot_ppu / s.view.pixels_per_unit - 1.0).abs() < 0.02,
        "{shot_ppu}"
    );
    let ppu = s.view.pixels_per_unit * 1.05;
    let o = SolveOptions {
        pixels_per_unit: Some(ppu),
        ..Default::default()
    };
    let given = solve_observations(&s.skel, &s.obs, &s.times, &o).unwrap();
    assert_eq!(given.scales.pixels_per_unit, ppu);
    assert_eq!(given.estimate.pixels_per_unit, Some(shot_ppu));
    assert_eq!(given.smoothing, estimated.smoothing);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// Whatever bits the user gives are kept; joints not clicked (and everything below them)
    /// stay absent; everything else is finite.
    #[test]
    fn user_bits_are_hard_and_absent_joints_stay_absent(
        seed in 0u64..1000,
        keep in 0.0f64..1.0,
        drop_joint in 1usize..20,
        drop_from in 0usize..30,
        noise in 0.0f64..2.0,
    ) {
        let mut s = shot("zombie.bvh", 60.0, noise, seed, 40);
        let n = s.skel.len();
        let mut rng = Rng::new(seed ^ 77);
        for o in s.obs.iter_mut() {
            for d in o.depth.iter_mut() {
                if rng.uniform() > keep {
                    *d = None;
                }
            }
        }
        let dj = drop_joint % n;
        for o in s.obs.iter_mut().skip(drop_from).take(5) {
            o.points[dj] = None;
        }
        s.obs[drop_from + 1].points[0] = None;
        let solved = solve_observations(&s.skel, &s.obs, &s.times, &SolveOptions::default()).unwrap();
        for (f, o) in s.obs.iter().enumerate() {
            for j in 0..n {
                if let Some(b) = o.depth[j] {
                    prop_assert_eq!(solved.solution.bits[f][j], b, "frame {} joint {}", f, j);
                    prop_assert!(!solved.solution.proposed[f][j]);
                }
                let p = solved.solution.poses[f].joints[j];
                if o.reachable(&s.skel, j) {
                    prop_assert!(p.is_some_and(|p| p.is_finite()), "frame {} joint {}: {:?}", f, j, p);
                } else {
                    prop_assert!(p.is_none(), "frame {} joint {} should be absent", f, j);
                }
            }
        }
    }
}

/// Bones leaving one joint are rigid with each other, so a bone that bounces off the picture
/// plane (a V-shaped depth, which read alone looks like a crossing) keeps its side when a
/// sibling stays clear of the plane: from the first frame's bits, every bit comes back right.
#[test]
fn a_sibling_clear_of_the_plane_keeps_a_bouncing_bone_on_its_side() {
    let yaml = "format: celcap-skeleton/1\nid: trio\njoints:\n  - name: Root\n  - {name: A, parent: Root, offset: [1, 0, 0]}\n  - {name: B, parent: Root, offset: [0, 0.3, 1]}\n  - {name: C, parent: Root, offset: [0, 1, 0]}\n";
    let skel = celcap::skeleton::yaml::parse(yaml).unwrap();
    let view = View {
        camera: OrbitCamera::new(0.0, 0.0),
        pixels_per_unit: 100.0,
        center: DVec2::new(500.0, 500.0),
    };
    let n = 40;
    let mut rng = Rng::new(3);
    let mut worlds = Vec::new();
    let mut obs = Vec::new();
    for f in 0..n {
        // A turns about the vertical toward the picture plane and bounces back off it.
        let t = f as f64 - 20.0;
        let yaw = 0.004 + 0.06 * t.abs();
        let rot = glam::DQuat::from_rotation_y(-yaw);
        let w: Vec<DVec3> = skel.joints.iter().map(|j| rot * j.offset).collect();
        let mut o = observe(&skel, &w, &view, 0.0, &mut rng);
        let truth = o.depth.clone();
        if f > 0 {
            o.depth = vec![None; skel.len()];
        }
        worlds.push((w, truth));
        obs.push(o);
    }
    let times: Vec<f64> = (0..n).map(|f| f as f64 / 24.0).collect();
    let solved = solve_observations(&skel, &obs, &times, &SolveOptions::default()).unwrap();
    for (f, (_, truth)) in worlds.iter().enumerate() {
        for (j, t) in truth.iter().enumerate().skip(1) {
            assert_eq!(
                solved.solution.bits[f][j],
                t.unwrap(),
                "frame {f}, joint {}",
                skel.joints[j].name
            );
        }
    }
}

/// A knee bends backward only: a leg that starts straight (its shin in the picture plane, so the
/// drawing and the first frame's bits cannot say which way it will fold) and then bends is read
/// as folding backward, away from the camera when the figure faces it and toward the camera
/// when it has its back to it. Without the plugin's `bend` both views would be read alike.
/// `n` frames of the human plugin's rest pose with the subtree below `joint` turned by `rot(f)`
/// about that joint.
fn turned_human(
    joint: &str,
    n: usize,
    rot: impl Fn(usize) -> glam::DMat3,
) -> (Skeleton, Vec<Vec<DVec3>>) {
    let skel = celcap::skeleton::registry::load_skeleton("human").unwrap();
    let a = skel.index_of(joint).unwrap();
    let rest = skel.rest_positions();
    let worlds = (0..n)
        .map(|f| {
            let mut w = rest.clone();
            turn_below(&skel, &mut w, a, rot(f));
            w
        })
        .collect();
    (skel, worlds)
}

/// Turns the joints below joint `a` (not `a` itself) by `r` about `a`, in the positions `w`.
fn turn_below(skel: &Skeleton, w: &mut [DVec3], a: usize, r: glam::DMat3) {
    for j in 0..skel.len() {
        if skel.is_descendant(j, a) && j != a {
            w[j] = w[a] + r * (w[j] - w[a]);
        }
    }
}

/// A level orthographic view of the human plugin from `yaw`, 300 px per unit.
fn human_view(yaw: f64) -> View {
    View {
        camera: OrbitCamera::new(yaw, 0.0),
        pixels_per_unit: 300.0,
        center: DVec2::new(960.0, 540.0),
    }
}

/// The default solve of `worlds` clicked in `view` with `noise` px (random draw `seed`), at
/// 24 fps, the bits of the first frame given; with every frame's true bits.
fn solve_from_first_bits(
    skel: &Skeleton,
    worlds: &[Vec<DVec3>],
    view: &View,
    noise: f64,
    seed: u64,
) -> (Vec<Vec<Option<Depth>>>, celcap::solve::Solved) {
    solve_from_first_bits_with(skel, worlds, view, noise, seed, &SolveOptions::default())
}

/// [`solve_from_first_bits`] with the solve's `options`.
fn solve_from_first_bits_with(
    skel: &Skeleton,
    worlds: &[Vec<DVec3>],
    view: &View,
    noise: f64,
    seed: u64,
    options: &SolveOptions,
) -> (Vec<Vec<Option<Depth>>>, celcap::solve::Solved) {
    let mut obs = observed(skel, worlds, view, noise, seed);
    let truth = obs.iter().map(|o| o.depth.clone()).collect();
    for o in obs.iter_mut().skip(1) {
        o.depth.iter_mut().for_each(|d| *d = None);
    }
    let times: Vec<f64> = (0..worlds.len()).map(|f| f as f64 / 24.0).collect();
    let solved = solve_observations(skel, &obs, &times, options).unwrap();
    (truth, solved)
}

#[test]
fn a_knee_that_starts_straight_folds_backward_whichever_way_the_figure_faces() {
    let n = 60;
    // Straight for 20 frames, then folding to 80 degrees; the shin swings back (-z).
    let (skel, worlds) = turned_human("LeftKnee", n, |f| {
        let t = ((f as f64 - 20.0) / 40.0).clamp(0.0, 1.0);
        glam::DMat3::from_rotation_x(-(80f64).to_radians() * t)
    });
    let ankle = skel.index_of("LeftAnkle").unwrap();
    for (yaw, want) in [(0.0, Depth::Far), (180.0, Depth::Near)] {
        let (_, solved) = solve_from_first_bits(&skel, &worlds, &human_view(yaw), 0.0, 1);
        for f in 30..n {
            assert_eq!(solved.solution.bits[f][ankle], want, "yaw {yaw}, frame {f}");
        }
    }
}

/// A human skeleton written as some capture exports write one (a Rokoko BVH): every bone along
/// its own joint's x axis, the joints' turns left to the motion, so that with no rotation every
/// chain lies along one line and no knee is seen in it.
fn along_x_human() -> Skeleton {
    let joints: Vec<(String, Option<String>, DVec3)> = [
        ("Hips", "", [0.0, 0.0, 0.0]),
        ("Spine", "Hips", [0.0, 13.0, 0.0]),
        ("Spine1", "Spine", [12.7, 0.0, 0.0]),
        ("Spine2", "Spine1", [12.8, 0.0, 0.0]),
        ("Neck", "Spine2", [18.2, 0.0, 0.0]),
        ("Head", "Neck", [11.0, 0.0, 0.0]),
        ("LeftShoulder", "Spine2", [10.4, -7.0, 1.9]),
        ("LeftArm", "LeftShoulder", [13.5, 0.0, 0.0]),
        ("LeftForeArm", "LeftArm", [26.1, 0.0, 0.0]),
        ("LeftHand", "LeftForeArm", [28.9, 0.0, 0.0]),
        ("RightShoulder", "Spine2", [10.4, 7.0, 1.9]),
        ("RightArm", "RightShoulder", [13.5, 0.0, 0.0]),
        ("RightForeArm", "RightArm", [26.1, 0.0, 0.0]),
        ("RightHand", "RightForeArm", [28.9, 0.0, 0.0]),
        ("LeftUpLeg", "Hips", [8.1, 0.0, 0.0]),
        ("LeftLeg", "LeftUpLeg", [43.2, 0.0, 0.0]),
        ("LeftFoot", "LeftLeg", [43.3, 0.0, 0.0]),
        ("LeftToeBase", "LeftFoot", [14.6, 0.0, 0.0]),
        ("RightUpLeg", "Hips", [-8.1, 0.0, 0.0]),
        ("RightLeg", "RightUpLeg", [43.2, 0.0, 0.0]),
        ("RightFoot", "RightLeg", [43.3, 0.0, 0.0]),
        ("RightToeBase", "RightFoot", [14.6, 0.0, 0.0]),
    ]
    .iter()
    .map(|(n, p, o)| {
        (
            n.to_string(),
            (!p.is_empty()).then(|| p.to_string()),
            DVec3::from(*o),
        )
    })
    .collect();
    Skeleton::from_tree("along_x", &joints).unwrap()
}

/// The knee test above on a skeleton whose rest pose is no standing figure: the priors read it
/// standing ([`celcap::solve::upright::upright`]), so its knee still folds backward only. The
/// figure stands in that pose (legs down, feet forward) and bends its left knee by 80 degrees,
/// seen from the front and from behind, with 1 px of click noise.
#[test]
fn a_skeleton_along_its_joints_axes_still_has_knees_that_fold_backward() {
    let skel = along_x_human();
    let standing = celcap::solve::upright::upright(&skel).expect("a standing pose");
    let rest = standing.rest_positions();
    let knee = skel.index_of("LeftLeg").unwrap();
    let ankle = skel.index_of("LeftFoot").unwrap();
    let n = 60;
    let worlds: Vec<Vec<DVec3>> = (0..n)
        .map(|f| {
            let t = ((f as f64 - 20.0) / 40.0).clamp(0.0, 1.0);
            let mut w = rest.clone();
            turn_below(
                &skel,
                &mut w,
                knee,
                glam::DMat3::from_rotation_x(-(80f64).to_radians() * t),
            );
            w
        })
        .collect();
    let view = |yaw: f64| View {
        camera: OrbitCamera::new(yaw, 0.0),
        pixels_per_unit: 4.0,
        center: DVec2::new(960.0, 540.0),
    };
    for (yaw, want) in [(0.0, Depth::Far), (180.0, Depth::Near)] {
        for seed in 1..=3 {
            let (_, solved) = solve_from_first_bits(&skel, &worlds, &view(yaw), 1.0, seed);
            let wrong = (35..n)
                .filter(|&f| solved.solution.bits[f][ankle] != want)
                .count();
            assert_eq!(wrong, 0, "yaw {yaw}, seed {seed}");
        }
    }
}

/// The scale a shot's noisy clicks give (1 px; no rigid triple to lean on in jumping_jacks, only
/// the bound over all bones and frames, robust to the noise) within 1 % of the truth.
#[test]
fn the_scale_of_a_noisy_shot_is_estimated_within_one_percent() {
    let mut worst: f64 = 0.0;
    for (file, frames) in [
        ("jumping_jacks.bvh", 100),
        ("zombie.bvh", 200),
        ("dab.bvh", 200),
    ] {
        for (yaw, seed) in [(0.0, 1), (90.0, 2), (135.0, 3)] {
            let s = shot(file, yaw, 1.0, seed, frames);
            let solved =
                solve_observations(&s.skel, &s.obs, &s.times, &SolveOptions::default()).unwrap();
            let err = solved.scales.pixels_per_unit / s.view.pixels_per_unit - 1.0;
            worst = worst.max(err.abs());
        }
    }
    // 0.53 % here; 0.86 % when the longest smoothed drawing is lowered by 2 sigmas of its
    // noise instead of 3 (the target is 1 %).
    assert!(worst < 0.007, "worst scale error {:.3} %", 100.0 * worst);
}

/// The skeleton of [`along_x_human`] with five fingers of three bones on each hand, as a Rokoko
/// export has them: ten small triangles per hand.
fn along_x_human_with_fingers() -> Skeleton {
    let base = along_x_human();
    let mut joints: Vec<(String, Option<String>, DVec3)> = (0..base.len())
        .map(|j| {
            let parent = base.joints[j].parent.map(|p| base.name(p).to_string());
            (base.name(j).to_string(), parent, base.joints[j].offset)
        })
        .collect();
    for (hand, side) in [("LeftHand", 1.0), ("RightHand", -1.0)] {
        for (k, (finger, at)) in [
            ("Thumb", [2.1, -0.1, 2.8]),
            ("Index", [2.6, -0.1, 1.6]),
            ("Middle", [2.8, -0.1, 0.5]),
            ("Ring", [2.7, -0.1, -0.5]),
            ("Pinky", [2.5, -0.1, -1.5]),
        ]
        .into_iter()
        .enumerate()
        {
            let name = |i: usize| format!("{hand}{finger}{i}");
            let at = DVec3::new(at[0], at[1], side * at[2]);
            joints.push((name(1), Some(hand.to_string()), at));
            joints.push((
                name(2),
                Some(name(1)),
                DVec3::new(5.0 - 0.3 * k as f64, 0.0, 0.0),
            ));
            joints.push((name(3), Some(name(2)), DVec3::new(4.0, 0.0, 0.0)));
        }
    }
    Skeleton::from_tree("along_x_fingers", &joints).unwrap()
}

/// The scale of a short noisy shot (one second) of a figure with fingers: the hands' small
/// triangles (twenty of them, against six of the pelvis and chest) are weighed by their size, so
/// their noise does not bias the estimate (a plain median over the triangles: 2.2 % off here,
/// 0.26 % weighed).
#[test]
fn the_fingers_of_a_hand_do_not_bias_the_estimated_scale() {
    let skel = along_x_human_with_fingers();
    let standing = celcap::solve::upright::upright(&skel).expect("a standing pose");
    let rest = standing.rest_positions();
    let n = 24;
    // Turning about the vertical axis while the arms swing down and up again.
    let worlds: Vec<Vec<DVec3>> = (0..n)
        .map(|f| {
            let t = f as f64 / n as f64;
            let turn = glam::DMat3::from_rotation_y(std::f64::consts::TAU * 0.6 * t);
            let mut w = rest.clone();
            for (arm, sign) in [("LeftArm", 1.0), ("RightArm", -1.0)] {
                let a = skel.index_of(arm).unwrap();
                let swing =
                    glam::DMat3::from_rotation_z(-sign * 1.2 * (std::f64::consts::PI * t).sin());
                turn_below(&skel, &mut w, a, swing);
            }
            w.iter().map(|&p| turn * p).collect()
        })
        .collect();
    let view = View {
        camera: OrbitCamera::new(20.0, 10.0),
        pixels_per_unit: 500.0 / standing.rest_span(),
        center: DVec2::new(960.0, 540.0),
    };
    let mut worst: f64 = 0.0;
    for seed in 1..=4 {
        let (_, solved) = solve_from_first_bits(&skel, &worlds, &view, 1.0, seed);
        let err = solved.scales.pixels_per_unit / view.pixels_per_unit - 1.0;
        worst = worst.max(err.abs());
    }
    assert!(worst < 0.01, "worst scale error {:.3} %", 100.0 * worst);
}

/// Cartoon timing: a pose held for 12 frames, snapped to another in one frame, held, snapped
/// back (held drawings and a smear). With 1 px clicks and every bit given, the default solve
/// smooths the holds without dragging the snaps: at the frames on either side of each snap the
/// pose is as close to the truth as the paper's per-frame answer is on average, not halfway
/// between the two poses.
#[test]
fn held_drawings_and_snaps_are_not_blurred() {
    let s = shot("jumping_jacks.bvh", 30.0, 0.0, 1, 100);
    // Two poses far apart: the first frame and the one most different from it.
    let a = 0;
    let pose_gap = |f: usize| -> f64 {
        let (pa, pf) = (&s.worlds[a], &s.worlds[f]);
        pa.iter()
            .zip(pf)
            .map(|(x, y)| ((*x - pa[0]) - (*y - pf[0])).length())
            .sum()
    };
    let b = (0..s.worlds.len())
        .max_by(|&x, &y| pose_gap(x).total_cmp(&pose_gap(y)))
        .unwrap();
    let order: Vec<usize> = [a, b, a]
        .iter()
        .flat_map(|&f| std::iter::repeat_n(f, 12))
        .collect();
    let worlds: Vec<Vec<DVec3>> = order.iter().map(|&f| s.worlds[f].clone()).collect();
    let obs = observed(&s.skel, &worlds, &s.view, 1.0, 11);
    let times: Vec<f64> = (0..worlds.len()).map(|f| f as f64 / 24.0).collect();
    let held = Shot {
        skel: s.skel.clone(),
        worlds,
        obs,
        times,
        view: s.view,
    };
    let given = SolveOptions {
        pixels_per_unit: Some(held.view.pixels_per_unit),
        ..Default::default()
    };
    let solve = |smoothing: Option<f64>| {
        let o = SolveOptions {
            smoothing,
            ..given.clone()
        };
        solve_observations(&held.skel, &held.obs, &held.times, &o).unwrap()
    };
    let default = solve(None);
    let paper = solve(Some(0.0));
    let n = held.worlds.len();
    let paper_mean: f64 = (0..n)
        .map(|f| frame_error(&held, &paper.solution.poses, f))
        .sum::<f64>()
        / n as f64;
    let held_mean: f64 = (0..n)
        .filter(|f| f % 12 != 0 && f % 12 != 11)
        .map(|f| frame_error(&held, &default.solution.poses, f))
        .sum::<f64>()
        / (n - 6) as f64;
    assert!(
        held_mean < 0.8 * paper_mean,
        "held frames {held_mean} mm, per-frame answer {paper_mean} mm"
    );
    // The poses are some 360 mm apart per joint; a blurred snap is off by a good part of that.
    // (Here 17-29 mm against 22 mm; forcing a 5 px smoothing blurs even the holds, 28 mm.)
    for f in [11, 12, 23, 24] {
        let e = frame_error(&held, &default.solution.poses, f);
        assert!(
            e < 1.5 * paper_mean,
            "frame {f} next to a snap: {e} mm (per-frame answer {paper_mean} mm on average)"
        );
    }
    assert!(pose_gap(b) / s.skel.rest_span() * 1700.0 / s.skel.len() as f64 > 150.0);
}

/// Frames of the human plugin's rest pose with the subtree below `joint` turned by `turn(f)` about
/// that joint (after the subtree is first turned by `pre`), seen at `yaw` with clicks of `noise`
/// px; the bits of the first frame given. Returns the frames where `bone` is out of the picture
/// plane by a fifth of its length and its solved bit there is not the truth.
fn limb_shot_misses(
    joint: &str,
    bone: &str,
    pre: glam::DMat3,
    turn: impl Fn(f64) -> glam::DMat3,
    yaw: f64,
    noise: f64,
) -> Vec<usize> {
    let n = 60;
    // Still for 10 frames, turning over 40, held for 10.
    let (skel, worlds) = turned_human(joint, n, |f| {
        turn(((f as f64 - 10.0) / 40.0).clamp(0.0, 1.0)) * pre
    });
    let b = skel.index_of(bone).unwrap();
    let view = human_view(yaw);
    let (truth, solved) = solve_from_first_bits(&skel, &worlds, &view, noise, 3);
    let p = skel.joints[b].parent.unwrap();
    (0..n)
        .filter(|&f| {
            let (q, r) = (to_view(&view, worlds[f][b]), to_view(&view, worlds[f][p]));
            let out = (q.z - r.z).abs() > 0.2 * skel.bone_length(b);
            out && Some(solved.solution.bits[f][b]) != truth[f][b]
        })
        .collect()
}

/// Limbs and trunk leaving the picture plane from a pose in it, where the drawing cannot say
/// which way: the anatomy decides. A thigh swinging out sideways (seen from the side) is not read
/// crossing under the body, an arm raised sideways from hanging not through the torso, a trunk
/// bending forward (seen from the front) not bending back, with exact clicks and at 1 px.
#[test]
fn limbs_and_trunk_leave_the_picture_plane_the_way_a_body_can() {
    use glam::DMat3;
    type Turn = fn(f64) -> DMat3;
    let cases: [(&str, &str, DMat3, Turn, f64); 3] = [
        // The left thigh out to +x by 35 degrees, seen from the side.
        (
            "LeftHip",
            "LeftKnee",
            DMat3::IDENTITY,
            |t| DMat3::from_rotation_z(35f64.to_radians() * t),
            90.0,
        ),
        // The left arm hanging, then raised out to +x by 50 degrees, seen from the side.
        (
            "LeftShoulder",
            "LeftElbow",
            DMat3::from_rotation_z(-90f64.to_radians()),
            |t| DMat3::from_rotation_z(50f64.to_radians() * t),
            90.0,
        ),
        // The trunk bending forward (+z) by 40 degrees at the spine, seen from the front.
        (
            "Spine",
            "Chest",
            DMat3::IDENTITY,
            |t| DMat3::from_rotation_x(40f64.to_radians() * t),
            0.0,
        ),
    ];
    for (joint, bone, pre, turn, yaw) in &cases {
        // From either side: the readings' order must not decide.
        for yaw in [*yaw, yaw + 180.0] {
            for noise in [0.0, 1.0] {
                let misses = limb_shot_misses(joint, bone, *pre, turn, yaw, noise);
                assert!(
                    misses.is_empty(),
                    "{bone} at yaw {yaw}, {noise} px: wrong in frames {misses:?}"
                );
            }
        }
    }
}

/// `n` frames of `rest` (positions about the root): still for 12 frames, then turning by 200
/// degrees in 48 frames, `turn(angle)` the rotation by an angle (radians) about the up axis.
fn turning_round(rest: &[DVec3], n: usize, turn: impl Fn(f64) -> glam::DMat3) -> Vec<Vec<DVec3>> {
    (0..n)
        .map(|f| {
            let t = ((f as f64 - 12.0) / 48.0).clamp(0.0, 1.0);
            let r = turn((200f64).to_radians() * t);
            rest.iter().map(|&p| r * (p - rest[0])).collect()
        })
        .collect()
}

/// The shots of `worlds` (1 px, first-frame bits, seeds 1-6, seen from 20, 110, 200 and 290
/// degrees at pitch 10) whose pelvis bones (by name) are wrong in more than 4 of their bits over
/// the last 8 frames, as (yaw, seed, wrong bits). A bone at the plane in the last frames may go
/// either way; the pelvis read mirrored is 24 of 24 wrong.
fn pelvis_read_mirrored(
    skel: &Skeleton,
    worlds: &[Vec<DVec3>],
    pelvis: &[&str],
) -> Vec<(f64, u64, usize)> {
    let n = worlds.len();
    let pelvis: Vec<usize> = pelvis.iter().map(|j| skel.index_of(j).unwrap()).collect();
    let mut misses = Vec::new();
    for yaw in [20.0, 110.0, 200.0, 290.0] {
        let view = span_view(skel, yaw);
        for seed in 1..=6 {
            let (truth, solved) = solve_from_first_bits(skel, worlds, &view, 1.0, seed);
            let wrong = (n - 8..n)
                .flat_map(|f| pelvis.iter().map(move |&j| (f, j)))
                .filter(|&(f, j)| solved.solution.bits[f][j] != truth[f][j].unwrap())
                .count();
            if wrong > 4 {
                misses.push((yaw, seed, wrong));
            }
        }
    }
    misses
}

/// A figure whose pelvis is not flat (zombie's: the spine leaves the hips behind the legs)
/// turning round on the spot, seen at 1 px from a few sides with the first frame's bits only:
/// the hips and the spine pass the picture plane one after another, and the depths alone read a
/// turn back as well as a turn through. The pelvis's mirror image reverses its handedness, so
/// it is not a pose of the pelvis: the turn is followed through, the pelvis's bones on their
/// sides after it (without the handedness, 4 of the 24 shots end mirrored).
#[test]
fn a_pelvis_turning_round_through_the_picture_plane_is_followed() {
    let misses = zombie_pelvis_turned_mirrored(&data("zombie.bvh").skeleton);
    assert!(misses.is_empty(), "(yaw, seed, wrong bits): {misses:?}");
}

/// [`pelvis_read_mirrored`] of a zombie-like `skel` (its hips and spine named as zombie's)
/// turning round on the spot about the motion's up (z).
fn zombie_pelvis_turned_mirrored(skel: &Skeleton) -> Vec<(f64, u64, usize)> {
    let mut worlds = turning_round(&skel.rest_positions(), 72, glam::DMat3::from_rotation_z);
    celcap::synth::stand_upright(skel, &mut worlds);
    pelvis_read_mirrored(skel, &worlds, &["Spine", "LeftUpLeg", "RightUpLeg"])
}

/// The same turn on zombie's skeleton with its hips and spine hung from joints a hair's breadth
/// off the root (0.05 % of the figure's span, as some exporters write them: `OFFSET 0.1 0 0`
/// on a figure of 190): such a joint is a point, and the pelvis is the bones below the three
/// (taken as zero-length bones are, its turn is followed; as bones of their own, all three
/// pointing one way, the pelvis had no frame at all).
#[test]
fn a_pelvis_on_joints_a_hair_off_the_root_is_still_the_pelvis() {
    let zombie = data("zombie.bvh").skeleton;
    let hair = DVec3::new(0.0005 * zombie.rest_span(), 0.0, 0.0);
    let mut tree: Vec<(String, Option<String>, DVec3)> = Vec::new();
    for j in &zombie.joints {
        let parent = j.parent.map(|p| zombie.joints[p].name.clone());
        if j.parent == Some(0) {
            let at = format!("{}_at", j.name);
            tree.push((at.clone(), parent, hair));
            tree.push((j.name.clone(), Some(at), j.offset));
        } else {
            tree.push((j.name.clone(), parent, j.offset));
        }
    }
    let skel = Skeleton::from_tree("zombie_hair", &tree).unwrap();
    assert!(skel.is_point(skel.index_of("Spine_at").unwrap()));
    let misses = zombie_pelvis_turned_mirrored(&skel);
    assert!(misses.is_empty(), "(yaw, seed, wrong bits): {misses:?}");
}

/// A CMU figure seen nearly from the front shrugs its shoulders: its collar joints (zero-length,
/// below the chest) turn, so the chest's group of neck and collar bones is only nearly rigid, and
/// a collar bone lying 0.03 to 0.08 of its length off the picture plane has no side the group's
/// products can tell. With exact clicks and the first frame's bits its own course keeps it on its
/// side (told by the group, it was given the wrong one for 30 and 34 of the 72 frames).
#[test]
fn a_collar_bone_near_the_picture_plane_keeps_its_side_through_a_shrug() {
    let skel = data("jumping_jacks.bvh").skeleton;
    let rest = skel.rest_positions();
    let at = |name: &str| skel.index_of(name).unwrap();
    let collars = [(at("LeftCollar"), 1.0), (at("RightCollar"), -1.0)];
    let view = span_view(&skel, -10.0);
    // Shrugs (degrees about the forward axis) and swings forward (about the up axis).
    for (lift, swing) in [(10.0f64, 0.0f64), (20.0, 5.0)] {
        let worlds: Vec<Vec<DVec3>> = (0..72)
            .map(|f| {
                let s = (2.0 * std::f64::consts::PI * f as f64 / 36.0).sin();
                let mut w = rest.clone();
                for (c, side) in collars {
                    let r = glam::DMat3::from_rotation_z((side * lift * s).to_radians())
                        * glam::DMat3::from_rotation_y((side * swing * s).to_radians());
                    turn_below(&skel, &mut w, c, r);
                }
                w
            })
            .collect();
        let (truth, solved) = solve_from_first_bits(&skel, &worlds, &view, 0.0, 1);
        for bone in ["LeftShoulder", "RightShoulder"] {
            let j = at(bone);
            let wrong = (0..72)
                .filter(|&f| solved.solution.bits[f][j] != truth[f][j].unwrap())
                .count();
            assert_eq!(wrong, 0, "{bone}, shrug {lift}, swing {swing}");
        }
    }
}

/// The solve treats a figure and its mirror image alike: the skeleton's rest pose and every
/// click mirrored left to right give the answer mirrored, the same near/far bits and the same
/// scale (noisy clicks, first-frame bits, gaps bridged; a prior that favoured one side of the
/// figure, or one turning direction, would break it).
#[test]
fn a_mirrored_figure_gets_the_mirrored_answer() {
    let mut s = shot("zombie.bvh", 30.0, 1.0, 5, 120);
    for o in s.obs.iter_mut().skip(1) {
        o.depth.iter_mut().for_each(|d| *d = None);
    }
    // A few clicks left out (bridged).
    for f in [20, 21, 57] {
        s.obs[f].points[7] = None;
    }
    let mut mirror = s.skel.clone();
    for j in &mut mirror.joints {
        j.offset.x = -j.offset.x;
    }
    let flipped: Vec<FrameObs> = s
        .obs
        .iter()
        .map(|o| FrameObs {
            points: o
                .points
                .iter()
                .map(|p| p.map(|p| DVec2::new(1920.0 - p.x, p.y)))
                .collect(),
            depth: o.depth.clone(),
        })
        .collect();
    let opts = SolveOptions::default();
    let a = solve_observations(&s.skel, &s.obs, &s.times, &opts).unwrap();
    let b = solve_observations(&mirror, &flipped, &s.times, &opts).unwrap();
    assert!((a.scales.pixels_per_unit - b.scales.pixels_per_unit).abs() < 1e-9);
    assert_eq!(a.solution.bits, b.solution.bits);
    let span = s.skel.rest_span();
    for (pa, pb) in a.solution.poses.iter().zip(&b.solution.poses) {
        let (ra, rb) = (pa.joints[0].unwrap(), pb.joints[0].unwrap());
        for (qa, qb) in pa.joints.iter().zip(&pb.joints) {
            assert_eq!(qa.is_some(), qb.is_some());
            if let (Some(qa), Some(qb)) = (qa, qb) {
                let (da, db) = (*qa - ra, *qb - rb);
                let want = DVec3::new(-da.x, da.y, da.z);
                assert!((db - want).length() < 1e-6 * span, "{da:?} {db:?}");
            }
        }
    }
}

/// The rest pose `rest` of `skel` with one arm posed: the upper arm (from the shoulder `s` to the
/// elbow `e`) turned by `upper` from its rest direction, every joint below the elbow by `fore`.
fn arm_posed(
    skel: &Skeleton,
    rest: &[DVec3],
    (s, e): (usize, usize),
    upper: glam::DMat3,
    fore: glam::DMat3,
) -> Vec<DVec3> {
    let mut w = rest.to_vec();
    let elbow = rest[s] + upper * (rest[e] - rest[s]);
    w[e] = elbow;
    for j in (0..skel.len()).filter(|&j| skel.is_descendant(j, e) && j != e) {
        w[j] = elbow + fore * (rest[j] - rest[e]);
    }
    w
}

/// A forearm held forward (the elbow bent square) while the arm is raised sideways from
/// hanging, seen from a little off the front and the back at 1 px with the first frame's bits:
/// the forearm stays in front of the body all through. The elbow's hinge alone, carried without
/// the upper arm's twist, lets it be read pointing back the whole way from some sides; a forearm
/// hardly points behind the body.
#[test]
fn a_forearm_held_forward_while_the_arm_rises_stays_in_front() {
    use glam::DMat3;
    let n = 60;
    let skel = celcap::skeleton::registry::load_skeleton("human").unwrap();
    let (s, e) = (
        skel.index_of("LeftShoulder").unwrap(),
        skel.index_of("LeftElbow").unwrap(),
    );
    let wrist = skel.index_of("LeftWrist").unwrap();
    let rest = skel.rest_positions();
    let hang = DMat3::from_rotation_z(-90f64.to_radians());
    // The forearm forward (+z) across the upper arm.
    let bent = DMat3::from_rotation_y(-90f64.to_radians());
    let worlds: Vec<Vec<DVec3>> = (0..n)
        .map(|f| {
            let t = ((f as f64 - 10.0) / 40.0).clamp(0.0, 1.0);
            let upper = DMat3::from_rotation_z(-100f64.to_radians() * t) * hang;
            arm_posed(&skel, &rest, (s, e), upper, upper * bent)
        })
        .collect();
    for w in &worlds {
        assert!((w[wrist] - w[e]).normalize().z > 0.99);
    }
    for yaw in [30.0, 150.0] {
        for seed in 1..=3 {
            let (truth, solved) =
                solve_from_first_bits(&skel, &worlds, &human_view(yaw), 1.0, seed);
            let wrong: Vec<usize> = (0..n)
                .filter(|&f| Some(solved.solution.bits[f][wrist]) != truth[f][wrist])
                .collect();
            assert!(
                wrong.is_empty(),
                "yaw {yaw}, seed {seed}: wrong in frames {wrong:?}"
            );
        }
    }
}

/// A runner's arm: the left upper arm swung far behind the body (50 to 70 degrees from hanging,
/// never forward), the forearm folded 90 degrees forward from it, seen from the front and from
/// behind at 1 px with the first frame's bits. The upper arm's prior that arms point in front of
/// the body says the mirror image all through; the user's bit says this arm is behind. Before
/// the bit was read so (and before a flip after the first frame paid what it pays elsewhere),
/// the upper arm was read in front from the second frame on.
#[test]
fn an_arm_given_far_behind_the_body_stays_behind() {
    use glam::DMat3;
    let n = 72;
    let skel = celcap::skeleton::registry::load_skeleton("human").unwrap();
    let (s, e) = (
        skel.index_of("LeftShoulder").unwrap(),
        skel.index_of("LeftElbow").unwrap(),
    );
    let rest = skel.rest_positions();
    let hang = DMat3::from_rotation_z(-90f64.to_radians());
    let worlds: Vec<Vec<DVec3>> = (0..n)
        .map(|f| {
            let back = (60.0 + 10.0 * (f as f64 * std::f64::consts::TAU / 24.0).sin()).to_radians();
            let upper = DMat3::from_rotation_x(back) * hang;
            let fore = DMat3::from_rotation_x(back - 90f64.to_radians()) * hang;
            arm_posed(&skel, &rest, (s, e), upper, fore)
        })
        .collect();
    for w in &worlds {
        assert!((w[e] - w[s]).normalize().z < -0.7);
    }
    for yaw in [0.0, 180.0] {
        for seed in 1..=3 {
            let (truth, solved) =
                solve_from_first_bits(&skel, &worlds, &human_view(yaw), 1.0, seed);
            let wrong = (0..n)
                .filter(|&f| Some(solved.solution.bits[f][e]) != truth[f][e])
                .count();
            assert!(wrong <= 2, "yaw {yaw}, seed {seed}: {wrong} frames wrong");
        }
    }
}

/// A runner's arms, swung in turn far behind the body (5 to 65 degrees from hanging, never
/// forward), each forearm folded 90 degrees forward from its upper arm, seen from the front and
/// from behind at 1 px with the first frame's bits. In the first frame the left arm is at its
/// farthest back and the right one nearly hanging, so the user's bits say only of the left one
/// that it goes behind the body; the right one follows it there. Without that reading of the
/// bits (the behind-the-body prior off only for the arm the bits put behind) the right upper arm
/// was read in front from the second frame on (71 of 72 frames wrong in each of the six shots).
#[test]
fn an_arm_swinging_as_far_behind_as_the_other_was_given_goes_there() {
    use glam::DMat3;
    let n = 72;
    let skel = celcap::skeleton::registry::load_skeleton("human").unwrap();
    let at = |name: &str| skel.index_of(name).unwrap();
    let arms = [
        (at("LeftShoulder"), at("LeftElbow"), -90f64, 1.0),
        (at("RightShoulder"), at("RightElbow"), 90.0, -1.0),
    ];
    let rest = skel.rest_positions();
    let worlds: Vec<Vec<DVec3>> = (0..n)
        .map(|f| {
            let swing = (f as f64 * std::f64::consts::TAU / 24.0).cos();
            let mut w = rest.clone();
            for (s, e, hang, phase) in arms {
                let hang = DMat3::from_rotation_z(hang.to_radians());
                let back = (35.0 + 30.0 * phase * swing).to_radians();
                let upper = DMat3::from_rotation_x(back) * hang;
                let fore = DMat3::from_rotation_x(back - 90f64.to_radians()) * hang;
                let posed = arm_posed(&skel, &rest, (s, e), upper, fore);
                for j in (0..skel.len()).filter(|&j| skel.is_descendant(j, s) && j != s) {
                    w[j] = posed[j];
                }
            }
            w
        })
        .collect();
    let (le, re) = (arms[0].1, arms[1].1);
    let back = |w: &[DVec3], s: usize, e: usize| -(w[e] - w[s]).normalize().z;
    assert!(back(&worlds[0], arms[0].0, le) > 0.85 && back(&worlds[0], arms[1].0, re) < 0.1);
    assert!(worlds.iter().all(|w| back(w, arms[1].0, re) > 0.0));
    for yaw in [0.0, 180.0] {
        for seed in 1..=3 {
            let (truth, solved) =
                solve_from_first_bits(&skel, &worlds, &human_view(yaw), 1.0, seed);
            for e in [le, re] {
                let wrong = (0..n)
                    .filter(|&f| Some(solved.solution.bits[f][e]) != truth[f][e])
                    .count();
                assert!(
                    wrong <= 2,
                    "yaw {yaw}, seed {seed}, {}: {wrong} frames wrong",
                    skel.name(e)
                );
            }
        }
    }
}

/// Jumping jacks seen from the side: the left arm, straight, swung out sideways from hanging to
/// overhead and back twice (toward the camera from one side, away from it from the other), at
/// 1 px with the first frame's bits (and with exact clicks). Hanging, the forearm is in the
/// picture plane, and the mirror image of a straight arm is a forearm folded back by twice the
/// arm's angle to the plane, which the elbow's side does not rule out (the fold is across it);
/// an elbow does not fold past some 145 degrees, and the arm overhead would be folded flat.
/// Without that limit the forearm is read folded back from one side, over most of the shot, in
/// 3 of the 6 noisy shots.
#[test]
fn a_straight_arm_swung_out_sideways_is_not_read_folded_back() {
    use glam::DMat3;
    let n = 96;
    let (skel, worlds) = turned_human("LeftShoulder", n, |f| {
        let t = (1.0 - (std::f64::consts::TAU * f as f64 / 48.0).cos()) / 2.0;
        DMat3::from_rotation_z((-85.0 + 160.0 * t).to_radians())
    });
    let (e, wrist) = (
        skel.index_of("LeftElbow").unwrap(),
        skel.index_of("LeftWrist").unwrap(),
    );
    let mut bad = Vec::new();
    for yaw in [90.0, 270.0] {
        let view = View {
            camera: OrbitCamera::new(yaw, 10.0),
            ..human_view(yaw)
        };
        for (noise, seed) in [(0.0, 1), (1.0, 1), (1.0, 2), (1.0, 3)] {
            let (_, solved) = solve_from_first_bits(&skel, &worlds, &view, noise, seed);
            // Where the forearm is out of the picture plane by a fifth of its length.
            let wrong: Vec<usize> = (0..n)
                .filter(|&f| {
                    let (a, b) = (
                        to_view(&view, worlds[f][wrist]),
                        to_view(&view, worlds[f][e]),
                    );
                    (a.z - b.z).abs() > 0.2 * skel.bone_length(wrist)
                        && solved.solution.bits[f][wrist] != Depth::from_dz(a.z - b.z)
                })
                .collect();
            if !wrong.is_empty() {
                bad.push(format!(
                    "yaw {yaw}, {noise} px, seed {seed}: frames {wrong:?}"
                ));
            }
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

/// A leg raised forward 60 degrees, straight, seen from the front and from 45 degrees off with
/// the camera a little above (so the standing leg points a little away): the thigh crosses the
/// picture plane toward the camera and is read so, with exact clicks. Its mirror image, swung
/// back, stays nearer the leg's rest direction all through; a prior that took a bone as stiff
/// because one of its readings kept near its rest direction read the leg swung back for 90
/// frames of 120.
#[test]
fn a_leg_raised_forward_is_not_read_swung_back() {
    use glam::DMat3;
    let n = 120;
    let (skel, worlds) = turned_human("RightHip", n, |f| {
        let t = ((f as f64 - 10.0) / 40.0).clamp(0.0, 1.0);
        DMat3::from_rotation_x(-60f64.to_radians() * t)
    });
    let knee = skel.index_of("RightKnee").unwrap();
    for yaw in [0.0, 315.0] {
        let view = View {
            camera: OrbitCamera::new(yaw, 10.0),
            ..human_view(yaw)
        };
        let (truth, solved) = solve_from_first_bits(&skel, &worlds, &view, 0.0, 1);
        let wrong: Vec<usize> = (0..n)
            .filter(|&f| Some(solved.solution.bits[f][knee]) != truth[f][knee])
            .collect();
        assert!(wrong.is_empty(), "yaw {yaw}: wrong in frames {wrong:?}");
    }
}

/// The human plugin crouching on both feet planted: the hips go down by up to 0.3 and up again
/// over three seconds, the knees forward, the ankles and toes where they stand.
fn crouch(n: usize) -> (Skeleton, Vec<Vec<DVec3>>) {
    let skel = celcap::skeleton::registry::load_skeleton("human").unwrap();
    let rest = skel.rest_positions();
    let ix = |name: &str| skel.index_of(name).unwrap();
    let worlds = (0..n)
        .map(|f| {
            let t = f as f64 / (n - 1) as f64;
            let down = DVec3::new(0.0, -0.15 * (1.0 - (std::f64::consts::TAU * t).cos()), 0.0);
            let mut w: Vec<DVec3> = rest.iter().map(|&p| p + down).collect();
            for side in ["Left", "Right"] {
                let (hip, knee) = (ix(&format!("{side}Hip")), ix(&format!("{side}Knee")));
                let (ankle, toe) = (ix(&format!("{side}Ankle")), ix(&format!("{side}Toe")));
                let (l1, l2) = (skel.bone_length(knee), skel.bone_length(ankle));
                w[ankle] = rest[ankle];
                w[toe] = rest[toe];
                // The knee forward (+z) of the line from the hip down to the ankle.
                let d = (w[ankle] - w[hip]).length();
                let cos = ((l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d)).clamp(-1.0, 1.0);
                let (s, c) = (cos.acos().sin(), cos);
                let down = (w[ankle] - w[hip]) / d;
                w[knee] = w[hip] + l1 * (c * down + s * DVec3::Z);
            }
            w
        })
        .collect();
    (skel, worlds)
}

/// Both feet planted, the figure seen from four oblique sides (its legs bending out of the
/// picture plane) at 1 px with the first frame's bits: the depth between the two toes stays put
/// within 0.1 of a unit in all but at most one of the 16 shots (a leg read mirrored moves it;
/// without held contacts 6 of the 16 shots are off by 0.3-0.6). Which single shot tips is
/// chaotic: the one from 60 degrees, seed 2, is off by 0.32 at a scale 0.15 % below the truth
/// and within 0.06 at 0.3 % below, 0.05 % below or at the truth (the scale estimate's weighted
/// median lands it 0.15 % below).
#[test]
fn feet_planted_through_a_crouch_keep_their_depth_apart() {
    let n = 72;
    let (skel, worlds) = crouch(n);
    let (lt, rt) = (
        skel.index_of("LeftToe").unwrap(),
        skel.index_of("RightToe").unwrap(),
    );
    let mut offs = Vec::new();
    for yaw in [30.0, 60.0, 120.0, 150.0] {
        let view = human_view(yaw);
        for seed in 1..=4 {
            let (_, solved) = solve_from_first_bits(&skel, &worlds, &view, 1.0, seed);
            let truth = to_view(&view, worlds[0][lt]).z - to_view(&view, worlds[0][rt]).z;
            let mut worst: f64 = 0.0;
            for pose in &solved.solution.poses {
                if let (Some(a), Some(b)) = (pose.joints[lt], pose.joints[rt]) {
                    worst = worst.max(((a.z - b.z) - truth).abs());
                }
            }
            offs.push(worst);
        }
    }
    let off = offs.iter().filter(|&&w| w >= 0.1).count();
    assert!(
        off <= 1,
        "the toes' depth apart off by 0.1 or more in {off} shots: {offs:?}"
    );
}

#[test]
fn the_bones_of_a_rigid_group_near_the_picture_plane_take_their_depth_from_each_other() {
    // Every bit given, 1 px: the depths left to find are magnitudes. The pelvis's spine bone and
    // the chest's neck stand near the picture plane of a view a little from above, where their
    // own foreshortening says little; the hips and the collar bones beside them say more.
    // Mean depth error over the three views, in bone lengths: 0.019-0.021 over four draws of
    // the noise, 0.031-0.035 with each bone's depth from its own drawing alone.
    let (mut all, mut runs) = (0.0, 0);
    for (yaw, seed) in [(30.0, 1), (60.0, 2), (90.0, 3)] {
        let s = shot("dab.bvh", yaw, 1.0, seed, 200);
        let o = SolveOptions {
            pixels_per_unit: Some(s.view.pixels_per_unit),
            ..Default::default()
        };
        let solved = solve_observations(&s.skel, &s.obs, &s.times, &o).unwrap();
        let (mut sum, mut n) = (0.0, 0usize);
        for name in ["Spine", "Neck", "LeftShoulder", "RightShoulder"] {
            let j = s.skel.index_of(name).unwrap();
            let p = s.skel.joints[j].parent.unwrap();
            let r = s.skel.bone_length(j);
            for (w, pose) in s.worlds.iter().zip(&solved.solution.poses) {
                let t = |k: usize| to_view(&s.view, w[k]);
                let got = pose.joints[j].unwrap() - pose.joints[p].unwrap();
                sum += (got.z - (t(j).z - t(p).z)).abs() / r;
                n += 1;
            }
        }
        all += sum / n as f64;
        runs += 1;
    }
    let mean = all / runs as f64;
    assert!(mean < 0.026, "mean depth error {mean} of a bone length");
}

/// Animation on twos: each drawing shown for two frames, each frame clicked on its own with 1 px
/// noise, the first frame's bits and the scale given. The two frames of a drawing are solved as
/// one (the same pose for both) wherever the motion steps from drawing to drawing by clearly more
/// than the noise (here 84-86 % of the drawings; not where the figure is nearly still), and the
/// answer is nearer the truth (jumping_jacks from 45 and 135 degrees, three seeds: 31.8 mm,
/// against 36.5 with every frame solved on its own).
#[test]
fn a_shot_on_twos_is_solved_one_drawing_at_a_time() {
    let s = shot("jumping_jacks.bvh", 0.0, 0.0, 1, 400);
    let (mut errors, mut shares) = (Vec::new(), Vec::new());
    for yaw in [45.0, 135.0] {
        let view = View {
            camera: OrbitCamera::new(yaw, 10.0),
            ..s.view
        };
        // Every other frame of the capture (30 fps), each shown twice: 15 drawings a second.
        let worlds: Vec<Vec<DVec3>> = s
            .worlds
            .iter()
            .step_by(2)
            .flat_map(|w| [w.clone(), w.clone()])
            .collect();
        for seed in 1..=3 {
            let given = SolveOptions {
                pixels_per_unit: Some(view.pixels_per_unit),
                ..Default::default()
            };
            let (_, solved) =
                solve_from_first_bits_with(&s.skel, &worlds, &view, 1.0, seed, &given);
            let poses = &solved.solution.poses;
            let same = (0..poses.len() / 2)
                .filter(|k| poses[2 * k] == poses[2 * k + 1])
                .count();
            shares.push(same as f64 / (poses.len() / 2) as f64);
            let on = Shot {
                skel: s.skel.clone(),
                worlds: worlds.clone(),
                obs: Vec::new(),
                times: Vec::new(),
                view,
            };
            errors.push(mean_error(&on, poses));
        }
    }
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    assert!(
        shares.iter().all(|&s| s > 0.75),
        "drawings solved as one: {shares:?}"
    );
    assert!(mean < 34.0, "on twos: {mean} mm ({errors:?})");
}

/// A shot with held drawings is solved one drawing at a time, but what the shot says of its scale
/// frame by frame (the diagnostics' figures) is each frame's own: a held drawing shifts no later
/// frame's figures onto another frame.
#[test]
fn held_drawings_leave_each_frame_its_own_scale_figures() {
    let s = shot("jumping_jacks.bvh", 45.0, 0.0, 1, 120);
    // A drawing in the middle of the jumps held for four frames, every other frame its own.
    let worlds: Vec<Vec<DVec3>> = s.worlds[..60]
        .iter()
        .chain(std::iter::repeat_n(&s.worlds[60], 3))
        .chain(&s.worlds[60..])
        .cloned()
        .collect();
    let obs = observed(&s.skel, &worlds, &s.view, 1.0, 3);
    let times: Vec<f64> = (0..obs.len()).map(|f| f as f64 / 24.0).collect();
    let solved = solve_observations(&s.skel, &obs, &times, &SolveOptions::default()).unwrap();
    let poses = &solved.solution.poses;
    assert_eq!(poses.len(), obs.len());
    assert!(poses[60] == poses[63], "the held drawing is solved as one");
    let own = celcap::solve::scale::estimate_scales(&s.skel, &obs, &[]);
    assert_eq!(solved.estimate.frame_bounds, own.frame_bounds);
    assert_eq!(solved.estimate.frame_triples, own.frame_triples);
}

/// The human plugin turning round on the spot, seen at 1 px with the first frame's bits only. Its
/// pelvis is flat (the hips and the spine leave the root in one plane), so the pelvis's mirror
/// image is a pose of it too and no handedness tells the two apart: the feet do, where the body
/// is seen from the side. From 110 and 290 degrees the turn ends side-on and is followed through
/// (without the feet 5 of those 12 shots ended mirrored); from 20 and 200 it ends some 20 to 40
/// degrees from facing the camera or away, where the feet point along the line of sight in
/// both readings, and 2 of 6 shots end mirrored either way.
#[test]
fn a_flat_pelvis_turning_round_is_followed_where_the_feet_are_seen_from_the_side() {
    let skel = celcap::skeleton::registry::load_skeleton("human").unwrap();
    // The turn about the vertical (y).
    let worlds = turning_round(&skel.rest_positions(), 72, glam::DMat3::from_rotation_y);
    let misses = pelvis_read_mirrored(&skel, &worlds, &["Spine", "LeftHip", "RightHip"]);
    let side_on = misses
        .iter()
        .filter(|m| m.0 == 110.0 || m.0 == 290.0)
        .count();
    assert!(
        side_on == 0 && misses.len() <= 4,
        "(yaw, seed, wrong bits): {misses:?}"
    );
}

/// The cartoon plugin's figure turning round with its head drawn `head` times the model's (every
/// bone of the plugin is in a segment; the head's rigid triangles are then that many times as
/// large on screen as the others), clicked at `noise` px from 30 degrees. The estimated global
/// scale over the true one, and the estimated head factor, the user's head factor `user` given.
fn cartoon_head_scales(head: f64, noise: f64, user: Option<f64>) -> (f64, f64) {
    let skel = celcap::skeleton::registry::load_skeleton("cartoon").unwrap();
    let hs = skel.segment_index("head").unwrap();
    let mut drawn = skel.clone();
    for j in drawn.joints.iter_mut().filter(|j| j.segment == Some(hs)) {
        j.offset *= head;
    }
    let view = span_view(&skel, 30.0);
    let rest = drawn.rest_positions();
    let worlds: Vec<Vec<DVec3>> = (0..120)
        .map(|f| {
            let t = f as f64 / 24.0;
            let q = glam::DQuat::from_rotation_y(1.5 * t)
                * glam::DQuat::from_rotation_x(0.2 * (2.0 * t).sin());
            rest.iter().map(|&p| q * p).collect()
        })
        .collect();
    let obs = observed(&skel, &worlds, &view, noise, 5);
    let times: Vec<f64> = (0..obs.len()).map(|f| f as f64 / 24.0).collect();
    let mut segment_scales = vec![None; skel.segments.len()];
    segment_scales[hs] = user;
    let options = SolveOptions {
        segment_scales,
        ..Default::default()
    };
    let solved = solve_observations(&skel, &obs, &times, &options).unwrap();
    (
        solved.scales.pixels_per_unit / view.pixels_per_unit,
        solved.estimate.segments[hs],
    )
}

#[test]
fn a_head_drawn_larger_or_smaller_is_its_segments_factor_not_the_figures_scale() {
    for head in [0.8, 1.3, 1.6] {
        // Exact clicks: both exact.
        let (global, k) = cartoon_head_scales(head, 0.0, None);
        assert!(
            (global - 1.0).abs() < 1e-9,
            "head x{head}: global scale x{global}"
        );
        assert!((k - head).abs() < 1e-9, "head x{head}: head factor {k}");
        // 1 px.
        let (global, k) = cartoon_head_scales(head, 1.0, None);
        assert!(
            (global - 1.0).abs() < 0.01,
            "head x{head}, 1 px: global scale x{global}"
        );
        assert!(
            (k / head - 1.0).abs() < 0.02,
            "head x{head}, 1 px: head factor {k}"
        );
        // The user's factor for the head: its triangles measure the global scale through it.
        let (global, _) = cartoon_head_scales(head, 1.0, Some(head));
        assert!(
            (global - 1.0).abs() < 0.01,
            "head x{head} given: global scale x{global}"
        );
    }
}

/// `obs` with the click of `joint` at frame `f` moved by `by` pixels.
fn slipped(mut obs: Vec<FrameObs>, slips: &[(usize, usize, DVec2)]) -> Vec<FrameObs> {
    for &(f, j, by) in slips {
        obs[f].points[j] = obs[f].points[j].map(|p| p + by);
    }
    obs
}

#[test]
fn a_click_slipped_onto_another_line_is_left_out_and_bridged() {
    let s = shot("jumping_jacks.bvh", 30.0, 1.0, 5, 125);
    let joint = |name: &str| s.skel.index_of(name).unwrap();
    // A wrist, the root (which moves every other joint's root-relative track) and a knee, each
    // off by 20-30 px for one frame; the clicks' noise is 1 px.
    let slips = [
        (30, joint("RightWrist"), DVec2::new(25.0, -10.0)),
        (60, 0, DVec2::new(-20.0, 0.0)),
        (61, joint("LeftElbow"), DVec2::new(0.0, 22.0)),
        (100, joint("LeftKnee"), DVec2::new(14.0, 24.0)),
    ];
    let given = SolveOptions {
        pixels_per_unit: Some(s.view.pixels_per_unit),
        ..Default::default()
    };
    let clean = solve_observations(&s.skel, &s.obs, &s.times, &given).unwrap();
    assert_eq!(clean.slips, vec![], "no slip in the clean clicks");
    let obs = slipped(s.obs.clone(), &slips);
    let solved = solve_observations(&s.skel, &obs, &s.times, &given).unwrap();
    let want: Vec<(usize, usize)> = slips.iter().map(|&(f, j, _)| (f, j)).collect();
    assert_eq!(solved.slips, want);
    // Every joint still has a position there, near the truth.
    for &(f, j) in &want {
        assert!(
            solved.solution.poses[f].joints[j].is_some(),
            "frame {f} joint {j}"
        );
    }
    let (e_clean, e_slipped) = (
        mean_error(&s, &clean.solution.poses),
        mean_error(&s, &solved.solution.poses),
    );
    assert!(
        e_slipped < e_clean * 1.05 + 0.2,
        "slipped {e_slipped} mm against {e_clean} mm clean"
    );
    // Each slipped frame's pose is as good as the clean solve's there.
    for &(f, _, _) in &slips {
        let (c, e) = (
            frame_error(&s, &clean.solution.poses, f),
            frame_error(&s, &solved.solution.poses, f),
        );
        assert!(e < c + 5.0, "frame {f}: {e} mm against {c} mm clean");
    }
}

#[test]
fn snaps_holds_and_sweeps_are_not_slips() {
    // The dab's and the jumping jacks' sweeps at 1 px from every view, as captured (30 fps) and
    // on twos (every other pose, each held for two frames).
    for file in ["dab.bvh", "jumping_jacks.bvh"] {
        for yaw in [0.0, 45.0, 90.0, 135.0] {
            let s = shot(file, yaw, 1.0, 3, 400);
            let solved = solve_observations(&s.skel, &s.obs, &s.times, &SolveOptions::default());
            assert_eq!(solved.unwrap().slips, vec![], "{file} from {yaw}");
            let twos: Vec<Vec<DVec3>> = s
                .worlds
                .iter()
                .step_by(2)
                .flat_map(|w| [w.clone(), w.clone()])
                .collect();
            let obs = observed(&s.skel, &twos, &s.view, 1.0, 4);
            let solved = solve_observations(&s.skel, &obs, &s.times, &SolveOptions::default());
            assert_eq!(solved.unwrap().slips, vec![], "{file} from {yaw} on twos");
        }
    }
    // A snap between two poses far apart, each held for half a second.
    let s = shot("jumping_jacks.bvh", 30.0, 0.0, 1, 100);
    let order = [0, 60, 0, 60]
        .iter()
        .flat_map(|&f| std::iter::repeat_n(f, 12));
    let worlds: Vec<Vec<DVec3>> = order.map(|f| s.worlds[f].clone()).collect();
    let obs = observed(&s.skel, &worlds, &s.view, 1.0, 11);
    let times: Vec<f64> = (0..worlds.len()).map(|f| f as f64 / 24.0).collect();
    let solved = solve_observations(&s.skel, &obs, &times, &SolveOptions::default()).unwrap();
    assert_eq!(solved.slips, vec![]);
}
