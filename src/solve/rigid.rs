//! The depths of a rigid group's bones, refined together in one frame.
//!
//! The bones leaving one joint keep their rest offsets `o_i` in that joint's frame, so any two of
//! them keep their angle: `z_i z_j = o_i . o_j - d_i . d_j` (d the drawn vectors, z the depths,
//! all in skeleton units). Each bone's own drawing tells its depth through its foreshortening,
//! `z_i^2 = r_i^2 - d_i^2`, which says little near the picture plane (a pelvis's spine bone of a
//! figure seen from the front), where a product with a sibling well out of the plane (a hip bone
//! seen from three quarters) says more. Of a group's `k` depths the bones' own fits give `k`
//! readings and the products `k (k - 1) / 2` more, each weighed by its noise.

use glam::{DVec2, DVec3};

/// A member of a rigid group in one frame: its rest offset, its drawn vector and its depth as
/// fitted on its own (skeleton units), and the noise variance of its drawn vector per coordinate.
#[derive(Debug, Clone, Copy)]
pub struct Member {
    pub offset: DVec3,
    pub drawn: DVec2,
    pub z: f64,
    pub var: f64,
}

/// A bone's own depth is trusted as if it stood at least this share of its length out of the
/// picture plane (its noise, `|d| s / |z|`, is not taken as endless at the plane).
pub const OWN_FLOOR: f64 = 0.05;

/// Gauss-Newton steps (ten seeds of the accuracy benchmark at 1 px: 2, 3 and 4 steps give the
/// same to 0.05 mm, but with two the bundled demo's neck in its first frame is off by more than
/// the demo test allows: from a start far from the answer two steps are not enough).
const STEPS: usize = 4;

/// The most members a group is refined with ([`refine`] leaves a larger group's own depths as
/// they are).
pub const MAX_MEMBERS: usize = 6;

/// The members' depths minimising
/// `sum_i (z_i - zhat_i)^2 / v_i + sum_{i<j} (z_i z_j - p_ij)^2 / v_ij`,
/// with `zhat_i` a member's own depth, `v_i = s_i^2 d_i^2 / max(zhat_i^2, (0.05 r_i)^2)` its
/// noise, `p_ij = o_i . o_j - d_i . d_j` and `v_ij = (s_i^2 + s_j^2) (d_i^2 + d_j^2) / 2`. From
/// the members' own depths (their sides as chosen; a product's sign follows them), a few
/// Gauss-Newton steps, written to `z` (one per member). `false`, and `z` left alone, when a step
/// cannot be taken (no noise, fewer than two or more than [`MAX_MEMBERS`] members, a degenerate
/// group): the members' own depths stand.
pub fn refine(members: &[Member], z: &mut [f64]) -> bool {
    let k = members.len();
    if !(2..=MAX_MEMBERS).contains(&k) || z.len() < k {
        return false;
    }
    let mut own = [0.0; MAX_MEMBERS];
    for (w, m) in own.iter_mut().zip(members) {
        let r2 = m.offset.length_squared();
        let v = m.var * m.drawn.length_squared() / (m.z * m.z).max(OWN_FLOOR * OWN_FLOOR * r2);
        if !(v.is_finite() && v > 0.0) {
            return false;
        }
        *w = 1.0 / v;
    }
    // Per pair: the product the rigidity fixes and its weight (0: no say).
    let mut want = [[0.0; MAX_MEMBERS]; MAX_MEMBERS];
    let mut weight = [[0.0; MAX_MEMBERS]; MAX_MEMBERS];
    for i in 0..k {
        for j in i + 1..k {
            let (a, b) = (&members[i], &members[j]);
            want[i][j] = a.offset.dot(b.offset) - a.drawn.dot(b.drawn);
            let v = 0.5 * (a.var + b.var) * (a.drawn.length_squared() + b.drawn.length_squared());
            if v.is_finite() && v > 0.0 {
                weight[i][j] = 1.0 / v;
            }
        }
    }
    let mut x = [0.0; MAX_MEMBERS];
    for (x, m) in x.iter_mut().zip(members) {
        *x = m.z;
    }
    for _ in 0..STEPS {
        let mut g = [0.0; MAX_MEMBERS];
        let mut h = [[0.0; MAX_MEMBERS]; MAX_MEMBERS];
        for i in 0..k {
            g[i] = (x[i] - members[i].z) * own[i];
            h[i][i] = own[i];
        }
        for i in 0..k {
            for j in i + 1..k {
                let w = weight[i][j];
                let res = (x[i] * x[j] - want[i][j]) * w;
                g[i] += res * x[j];
                g[j] += res * x[i];
                h[i][i] += x[j] * x[j] * w;
                h[j][j] += x[i] * x[i] * w;
                h[i][j] += x[i] * x[j] * w;
            }
        }
        if !cholesky_solve(&mut h, &mut g, k) {
            return false;
        }
        for (x, s) in x.iter_mut().zip(g).take(k) {
            *x -= s;
        }
    }
    if x[..k].iter().any(|v| !v.is_finite()) {
        return false;
    }
    z[..k].copy_from_slice(&x[..k]);
    true
}

/// Solves `h x = b` in place of `b` for the symmetric positive definite leading `k x k` block of
/// `h` (its upper triangle read, its lower one overwritten by the Cholesky factor); `false` if it
/// is not positive definite.
fn cholesky_solve(
    h: &mut [[f64; MAX_MEMBERS]; MAX_MEMBERS],
    b: &mut [f64; MAX_MEMBERS],
    k: usize,
) -> bool {
    for c in 0..k {
        let d = h[c][c] - h[c][..c].iter().map(|v| v * v).sum::<f64>();
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        h[c][c] = d;
        for r in c + 1..k {
            let dot: f64 = h[r][..c].iter().zip(&h[c][..c]).map(|(a, b)| a * b).sum();
            h[r][c] = (h[c][r] - dot) / d;
        }
    }
    for r in 0..k {
        for p in 0..r {
            b[r] -= h[r][p] * b[p];
        }
        b[r] /= h[r][r];
    }
    for r in (0..k).rev() {
        for p in r + 1..k {
            b[r] -= h[p][r] * b[p];
        }
        b[r] /= h[r][r];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DMat3;
    use proptest::prelude::*;

    /// A pelvis: two hip bones and a spine bone, turned by `rot`, as members with exact drawings
    /// and depths.
    fn pelvis(rot: DMat3) -> Vec<Member> {
        [
            DVec3::new(0.1, -0.05, 0.0),
            DVec3::new(-0.1, -0.05, 0.0),
            DVec3::new(0.0, 0.12, -0.02),
        ]
        .iter()
        .map(|&o| {
            let v = rot * o;
            Member {
                offset: o,
                drawn: v.truncate(),
                z: v.z,
                var: 1e-6,
            }
        })
        .collect()
    }

    #[test]
    fn a_member_near_the_picture_plane_takes_its_depth_from_its_siblings() {
        // Seen from three quarters and a little above: the hips well out of the plane, the spine
        // close to it. The spine's own depth is off by 0.02 (a sixth of its length, what 1 px of
        // click noise does to it there); its siblings' are right.
        let rot = DMat3::from_rotation_x(0.17) * DMat3::from_rotation_y(0.8);
        let exact = pelvis(rot);
        let mut noisy = exact.clone();
        noisy[2].z += 0.02;
        let mut z = vec![0.0; 3];
        assert!(refine(&noisy, &mut z));
        let before = (noisy[2].z - exact[2].z).abs();
        let after = (z[2] - exact[2].z).abs();
        assert!(after < 0.3 * before, "{before} -> {after}: {z:?}");
        for i in 0..2 {
            assert!((z[i] - exact[i].z).abs() < 0.005, "hip {i}: {z:?}");
        }
    }

    #[test]
    fn without_noise_or_siblings_nothing_is_refined() {
        let exact = pelvis(DMat3::IDENTITY);
        let mut z = vec![7.0; 3];
        assert!(!refine(&exact[..1], &mut z));
        let silent: Vec<Member> = exact.iter().map(|m| Member { var: 0.0, ..*m }).collect();
        assert!(!refine(&silent, &mut z));
        assert_eq!(z, vec![7.0; 3]);
    }

    proptest! {
        #[test]
        fn an_exact_group_is_kept(yaw in -3.1f64..3.1, pitch in -1.2f64..1.2, roll in -1.0f64..1.0) {
            let rot = DMat3::from_euler(glam::EulerRot::YXZ, yaw, pitch, roll);
            let exact = pelvis(rot);
            let mut z = vec![0.0; 3];
            prop_assert!(refine(&exact, &mut z));
            for (a, m) in z.iter().zip(&exact) {
                prop_assert!((a - m.z).abs() < 1e-9, "{a} against {}", m.z);
            }
        }
    }
}
