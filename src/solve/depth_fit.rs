//! The depth of a bone over a run of frames, fitted to what the clicks say of it.
//!
//! A bone's depth magnitude is `sqrt(r^2 - d^2)` (eq. 3). Near the picture plane (d close to r)
//! the square root turns click noise into large depth noise, and a drawing a little too long
//! clamps the depth at 0. The squared depth `m = r^2 - d^2` has a noise of about `2 r s` (s the
//! noise of the drawing per coordinate) whatever the pose, and it is unbiased once the noise's
//! own `E|n|^2` is added back. So the depth is fitted to the squared depths as clicked, under a
//! smoothness penalty: near the plane the clicks say little and the neighbouring frames decide,
//! away from it the clicks decide (a frame's weight in the fit is its depth's own sensitivity,
//! about `4 z^2 / s_m^2`, rather than a guess from a noisy square root).

use super::smooth::Penta;
use super::Depth;

/// How much the steps of [`fit_depths`] are damped: this share of the data term's mean
/// curvature is added at every frame (frames near the picture plane, where the clicks say
/// little of the depth, move with their neighbours rather than on their own). On the accuracy
/// benchmark at 1 px with every bit (seed 1, two steps): 0.1 13.14 mm, 0.3 13.01, 1 13.03.
pub const DAMPING: f64 = 0.3;

/// Fits signed depths to squared depths over a run of frames: from `z` (the sides chosen by the
/// inference), `steps` damped Newton steps on
/// `sum_f ((z_f^2 - m_f) / sigma_f)^2 + lambda sum_f (z_{f-1} - 2 z_f + z_{f+1})^2`
/// (the data term's curvature where it is convex, its Gauss-Newton part elsewhere, worked out at
/// the start; each step one pentadiagonal solve). A frame whose bit is `fixed` keeps its side.
pub fn fit_depths(
    z: &mut [f64],
    m: &[f64],
    sigma: &[f64],
    lambda: f64,
    fixed: &[Option<Depth>],
    steps: usize,
) {
    let n = z.len().min(m.len()).min(sigma.len());
    if n < 3 || !(lambda > 0.0 && lambda.is_finite()) {
        return;
    }
    let inv: Vec<f64> = sigma[..n]
        .iter()
        .map(|&s| {
            if s > 0.0 && s.is_finite() {
                1.0 / s
            } else {
                0.0
            }
        })
        .collect();
    let mut g = vec![0.0; n];
    let mut factored: Option<Penta> = None;
    for _ in 0..steps {
        // The data term's gradient (halved), then the smoothness term's.
        for f in 0..n {
            g[f] = 2.0 * (z[f] * z[f] - m[f]) * z[f] * inv[f] * inv[f];
        }
        for f in 0..n - 2 {
            let a = lambda * (z[f] - 2.0 * z[f + 1] + z[f + 2]);
            g[f] += a;
            g[f + 1] -= 2.0 * a;
            g[f + 2] += a;
        }
        // The curvature at the start serves every step (a chord method: factoring is most of a
        // step's cost, and the pose is the same within 0.2 mm on the benchmark): the data
        // term's (halved), damped, and the smoothness term's lambda D2^T D2.
        let p = factored.get_or_insert_with(|| {
            let mut w: Vec<f64> = (0..n)
                .map(|f| {
                    let zz = z[f] * z[f];
                    (4.0 * zz).max(6.0 * zz - 2.0 * m[f]) * inv[f] * inv[f]
                })
                .collect();
            let damp = DAMPING * (w.iter().sum::<f64>() / n as f64).max(1e-12);
            for v in &mut w {
                *v += damp;
            }
            Penta::smoother(&w, lambda)
        });
        p.solve(&mut g);
        for f in 0..n {
            z[f] -= g[f];
            if let Some(Some(b)) = fixed.get(f) {
                if b.sign() * z[f] < 0.0 {
                    z[f] = 0.0;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_noisy_crossing_is_fitted_on_a_straight_course_through_zero() {
        // z = 0.1 (f - 10.3): squared depths with a deterministic jitter of 0.02 (a depth of 0.14
        // near the plane).
        let n = 21;
        let truth: Vec<f64> = (0..n).map(|f| 0.1 * (f as f64 - 10.3)).collect();
        let m: Vec<f64> = truth
            .iter()
            .enumerate()
            .map(|(f, z)| z * z + 0.02 * (f as f64 * 2.7).sin())
            .collect();
        // The start: square roots of the clamped squared depths, signed by the true side.
        let mut z: Vec<f64> = m
            .iter()
            .zip(&truth)
            .map(|(m, t)| m.max(0.0).sqrt() * t.signum())
            .collect();
        let before: f64 = z.iter().zip(&truth).map(|(a, b)| (a - b).abs()).sum();
        fit_depths(&mut z, &m, &vec![0.02; n], 50.0, &[], 10);
        let after: f64 = z.iter().zip(&truth).map(|(a, b)| (a - b).abs()).sum();
        assert!(after < 0.5 * before, "{before} -> {after}: {z:?}");
        for (f, (a, b)) in z.iter().zip(&truth).enumerate() {
            assert!((a - b).abs() < 0.06, "frame {f}: {a} against {b}");
        }
    }

    #[test]
    fn a_bit_the_user_set_keeps_its_side() {
        let m = vec![0.0; 9];
        let mut z = vec![0.05, 0.04, 0.03, 0.02, -0.01, -0.02, -0.03, -0.04, -0.05];
        let mut fixed = vec![None; 9];
        fixed[5] = Some(Depth::Near);
        fit_depths(&mut z, &m, &[0.01; 9], 10.0, &fixed, 20);
        assert!(z[5] >= 0.0, "{z:?}");
    }

    #[test]
    fn without_smoothness_nothing_moves() {
        let mut z = vec![0.3, -0.2, 0.1];
        fit_depths(&mut z, &[0.0; 3], &[1.0; 3], 0.0, &[], 10);
        assert_eq!(z, vec![0.3, -0.2, 0.1]);
    }
}
