//! Temporal smoothing of series sampled once per frame: the penalised least squares
//! `min_x sum_f w_f (x_f - y_f)^2 + lambda sum_f (x_{f-1} - 2 x_f + x_{f+1})^2`, whose normal
//! equations are pentadiagonal and solved in O(n); and the estimate of the click noise of a shot.

/// A symmetric positive definite pentadiagonal matrix, factored (L D L^T) once and solved for
/// several right-hand sides.
#[derive(Debug, Clone, Default)]
pub struct Penta {
    d: Vec<f64>,
    m1: Vec<f64>,
    m2: Vec<f64>,
}

impl Penta {
    /// Factors `diag(w) + lambda D2^T D2` (D2 the second difference) for `w.len()` frames.
    pub fn smoother(w: &[f64], lambda: f64) -> Penta {
        Penta::smoother_by(w.len(), |i| w[i], lambda)
    }

    /// [`Penta::smoother`] for `n` frames weighted `w(i)`.
    #[inline(always)]
    fn smoother_by(n: usize, w: impl Fn(usize) -> f64, lambda: f64) -> Penta {
        // A ridge keeps frames without data well posed (linear trends are in the null space).
        let ridge = 1e-12 * (1.0 + lambda);
        if !(n >= 3 && lambda > 0.0) {
            return Penta::factor_rows(n, |i| [w(i) + ridge, 0.0, 0.0]);
        }
        let (l4, l2) = (4.0 * lambda, 2.0 * lambda);
        // Row i of the sum of the penalty's rows (1, -2, 1) at frames k, k+1, k+2, added up in
        // the order of k.
        Penta::factor_rows(n, |i| {
            let mut a = [w(i), 0.0, 0.0];
            if i >= 2 {
                a[0] += lambda;
            }
            if i >= 1 && i + 2 <= n {
                a[0] += l4;
                a[1] -= l2;
            }
            if i + 3 <= n {
                a[0] += lambda;
                a[1] -= l2;
                a[2] += lambda;
            }
            a[0] += ridge;
            a
        })
    }

    /// Factors the matrix with diagonal `a0`, first and second super-diagonals `a1`, `a2`.
    pub fn factor(a0: &[f64], a1: &[f64], a2: &[f64]) -> Penta {
        Penta::factor_rows(a0.len(), |i| [a0[i], a1[i], a2[i]])
    }

    /// Factors the `n` rows `row(i)` = (diagonal, first, second super-diagonal).
    ///
    /// The recurrence runs on values carried in registers (the rows before the first are zeros,
    /// which subtract nothing). Its latency is a division per row; but on a stretch of equal rows
    /// (a smoother with every frame weighted alike) it settles within a few dozen rows on values
    /// that reproduce themselves exactly, and from there the rows are copied until the matrix
    /// changes (the same numbers the recurrence would give).
    #[inline(always)]
    fn factor_rows(n: usize, row: impl Fn(usize) -> [f64; 3]) -> Penta {
        // Every row is written once, in order (nothing zeroed first).
        let (mut d, mut m1, mut m2) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        let same = |x: f64, y: f64| x.to_bits() == y.to_bits();
        let same_row = |x: &[f64; 3], y: &[f64; 3]| x.iter().zip(y).all(|(x, y)| same(*x, *y));
        // Row i - 1's d, m1, m2, row i - 2's d, m2, and row i - 1 of the matrix.
        let (mut d1, mut p1, mut q1, mut d2, mut q2) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let mut last = [f64::NAN; 3];
        let mut i = 0;
        while i < n {
            let a = row(i);
            let di = a[0] - p1 * p1 * d1 - q2 * q2 * d2;
            let di = if di > 1e-300 { di } else { 1e-300 };
            let (m1i, m2i) = ((a[1] - q1 * p1 * d1) / di, a[2] / di);
            d.push(di);
            m1.push(m1i);
            m2.push(m2i);
            // What row i + 1 is computed from equals what row i was.
            let settled = same(di, d1)
                && same(m1i, p1)
                && same(m2i, q1)
                && same(d1, d2)
                && same(q1, q2)
                && same_row(&a, &last);
            (d1, p1, q1, d2, q2) = (di, m1i, m2i, d1, q1);
            last = a;
            i += 1;
            if settled {
                while i < n && same_row(&row(i), &last) {
                    d.push(di);
                    m1.push(m1i);
                    m2.push(m2i);
                    i += 1;
                }
            }
        }
        Penta { d, m1, m2 }
    }

    /// Solves A x = b in place.
    pub fn solve(&self, b: &mut [f64]) {
        let n = b.len().min(self.d.len());
        let (d, m1, m2) = (&self.d[..n], &self.m1[..n], &self.m2[..n]);
        let b = &mut b[..n];
        // L y = b, then D: y_{i-1}, y_{i-2} and their multipliers carried (zeros before the
        // first row).
        let (mut y1, mut y2, mut p1, mut q1, mut q2) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..n {
            let y = b[i] - p1 * y1 - q2 * y2;
            b[i] = y / d[i];
            (y1, y2, p1, q1, q2) = (y, y1, m1[i], m2[i], q1);
        }
        // L^T x = y, the last two rows first.
        if n >= 2 {
            b[n - 2] -= m1[n - 2] * b[n - 1];
        }
        if n >= 3 {
            let (mut x1, mut x2) = (b[n - 2], b[n - 1]);
            for i in (0..n - 2).rev() {
                let x = b[i] - m1[i] * x1 - m2[i] * x2;
                b[i] = x;
                (x1, x2) = (x, x1);
            }
        }
    }

    /// Solves A x = b and A u = c in place, in one pass (each right-hand side's recurrence
    /// waits on its own previous rows: two of them keep the processor busy). The same numbers
    /// as [`Penta::solve`] on each.
    pub fn solve_pair(&self, b: &mut [f64], c: &mut [f64]) {
        let n = b.len().min(c.len()).min(self.d.len());
        let (d, m1, m2) = (&self.d[..n], &self.m1[..n], &self.m2[..n]);
        let (b, c) = (&mut b[..n], &mut c[..n]);
        let (mut y1, mut y2, mut z1, mut z2) = (0.0, 0.0, 0.0, 0.0);
        let (mut p1, mut q1, mut q2) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let y = b[i] - p1 * y1 - q2 * y2;
            let z = c[i] - p1 * z1 - q2 * z2;
            b[i] = y / d[i];
            c[i] = z / d[i];
            (y1, y2, z1, z2, p1, q1, q2) = (y, y1, z, z1, m1[i], m2[i], q1);
        }
        if n >= 2 {
            b[n - 2] -= m1[n - 2] * b[n - 1];
            c[n - 2] -= m1[n - 2] * c[n - 1];
        }
        if n >= 3 {
            let (mut x1, mut x2, mut u1, mut u2) = (b[n - 2], b[n - 1], c[n - 2], c[n - 1]);
            for i in (0..n - 2).rev() {
                let x = b[i] - m1[i] * x1 - m2[i] * x2;
                let u = c[i] - m1[i] * u1 - m2[i] * u2;
                (b[i], c[i]) = (x, u);
                (x1, x2, u1, u2) = (x, x1, u, u1);
            }
        }
    }
}

/// Smooths `y` in place with weights `w` (0: no data at that frame) and strength `lambda`
/// (0 returns `y` where `w > 0`).
pub fn smooth_series(y: &mut [f64], w: &[f64], lambda: f64) {
    let p = Penta::smoother(w, lambda);
    for (v, &wi) in y.iter_mut().zip(w) {
        *v *= wi;
    }
    p.solve(y);
}

/// Smooths two series sampled at the same frames, every frame weighted 1 (one factorisation).
pub fn smooth_pair(xs: &mut [f64], ys: &mut [f64], lambda: f64) {
    let p = Penta::smoother_by(xs.len(), |_| 1.0, lambda);
    p.solve_pair(xs, ys);
}

/// Mean square of the second differences of a series.
pub fn second_difference_power(y: &[f64]) -> f64 {
    second_difference_power_over(y, 1)
}

/// Mean square of the second differences over `lag` frames (`y[f] - 2 y[f + lag] + y[f + 2 lag]`)
/// of a series; 0 when it is too short to have one (or `lag` is 0).
pub fn second_difference_power_over(y: &[f64], lag: usize) -> f64 {
    if lag == 0 || y.len() <= 2 * lag {
        return 0.0;
    }
    let m = y.len() - 2 * lag;
    let s: f64 = (0..m)
        .map(|f| {
            let a = y[f] - 2.0 * y[f + lag] + y[f + 2 * lag];
            a * a
        })
        .sum();
    s / m as f64
}

/// The fourth difference of five samples (numbers, or points: each coordinate's): annihilates
/// cubics; on white noise of standard deviation s it has standard deviation s * sqrt(70).
pub fn fourth_difference<T>(w: &[T]) -> T
where
    T: Copy + std::ops::Add<Output = T> + std::ops::Sub<Output = T>,
    f64: std::ops::Mul<T, Output = T>,
{
    w[0] - 4.0 * w[1] + 6.0 * w[2] - 4.0 * w[3] + w[4]
}

/// Estimates the standard deviation of the click noise (pixels, per coordinate) from series of
/// clicks (each a run of consecutive frames of one joint's u or v): the lower quartile of the absolute
/// fourth difference, which smooth motion barely reaches at animation frame rates while click noise
/// dominates it. Held drawings (repeated clicks) and sudden jumps hardly move a median. `0` when
/// no series has five samples.
pub fn estimate_noise<'a>(series: impl Iterator<Item = &'a [f64]>) -> f64 {
    let series: Vec<&[f64]> = series.filter(|s| s.len() >= 5).collect();
    let total: usize = series.iter().map(|s| s.len() - 4).sum();
    let stride = noise_stride(total);
    let mut v: Vec<f64> = Vec::with_capacity(total / stride + series.len());
    for s in series {
        v.extend(
            s.windows(5)
                .step_by(stride)
                .map(|w| fourth_difference(w).abs()),
        );
    }
    noise_of_samples(v)
}

/// The stride [`estimate_noise`] samples `total` fourth differences with: a few thousand samples
/// pin a quartile down, so a long shot is sampled.
pub fn noise_stride(total: usize) -> usize {
    (total / 8192).max(1)
}

/// [`estimate_noise`] from its samples: the absolute fourth differences of the windows of five
/// frames every [`noise_stride`] frames of each series (those that are not numbers left out).
pub fn noise_of_samples(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return 0.0;
    }
    let k = v.len() / 4;
    let (_, m, _) = v.select_nth_unstable_by(k, f64::total_cmp);
    // The lower quartile of |N(0, 1)| is 0.3186.
    *m / (0.318_639_4 * 70f64.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Dense reference: builds A and solves by Gaussian elimination.
    #[allow(clippy::needless_range_loop)]
    fn dense(w: &[f64], lambda: f64, y: &[f64]) -> Vec<f64> {
        let n = w.len();
        let mut a = vec![vec![0.0; n]; n];
        for i in 0..n {
            a[i][i] = w[i] + 1e-12 * (1.0 + lambda);
        }
        for k in 0..n.saturating_sub(2) {
            let c = [1.0, -2.0, 1.0];
            for i in 0..3 {
                for j in 0..3 {
                    a[k + i][k + j] += lambda * c[i] * c[j];
                }
            }
        }
        let mut b: Vec<f64> = y.iter().zip(w).map(|(y, w)| y * w).collect();
        for c in 0..n {
            let p = (c..n)
                .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
                .unwrap();
            a.swap(c, p);
            b.swap(c, p);
            for r in c + 1..n {
                let f = a[r][c] / a[c][c];
                for k in c..n {
                    a[r][k] -= f * a[c][k];
                }
                b[r] -= f * b[c];
            }
        }
        let mut x = vec![0.0; n];
        for i in (0..n).rev() {
            let s: f64 = (i + 1..n).map(|k| a[i][k] * x[k]).sum();
            x[i] = (b[i] - s) / a[i][i];
        }
        x
    }

    /// The factorisation row by row as written in the textbook, every row computed.
    fn plain_factor(a0: &[f64], a1: &[f64], a2: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = a0.len();
        let (mut d, mut m1, mut m2) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            let mut di = a0[i];
            let mut a = a1[i];
            if i >= 1 {
                di -= m1[i - 1] * m1[i - 1] * d[i - 1];
                a -= m2[i - 1] * m1[i - 1] * d[i - 1];
            }
            if i >= 2 {
                di -= m2[i - 2] * m2[i - 2] * d[i - 2];
            }
            d[i] = if di > 1e-300 { di } else { 1e-300 };
            m1[i] = a / d[i];
            m2[i] = a2[i] / d[i];
        }
        (d, m1, m2)
    }

    #[test]
    fn a_settled_factor_is_copied_exactly() {
        // Long stretches of equal weights (where the factor settles and is copied), with a
        // change of weight in the middle and at the end.
        for lambda in [0.0, 0.01, 0.3, 2.0, 3.0, 37.0, 1e3, 1e5] {
            let w: Vec<f64> = (0..1000)
                .map(|i| match i {
                    400..=449 => 0.25,
                    990.. => 0.0,
                    _ => 1.0,
                })
                .collect();
            let p = Penta::smoother(&w, lambda);
            let n = w.len();
            let (mut a0, mut a1, mut a2) = (w.clone(), vec![0.0; n], vec![0.0; n]);
            if lambda > 0.0 {
                for k in 0..n - 2 {
                    a0[k] += lambda;
                    a0[k + 1] += 4.0 * lambda;
                    a0[k + 2] += lambda;
                    a1[k] -= 2.0 * lambda;
                    a1[k + 1] -= 2.0 * lambda;
                    a2[k] += lambda;
                }
            }
            a0.iter_mut().for_each(|a| *a += 1e-12 * (1.0 + lambda));
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let (d, m1, m2) = plain_factor(&a0, &a1, &a2);
            assert_eq!(bits(&p.d), bits(&d), "{lambda}");
            assert_eq!(bits(&p.m1), bits(&m1), "{lambda}");
            assert_eq!(bits(&p.m2), bits(&m2), "{lambda}");
            // Two right-hand sides at once are each solved as alone.
            let y: Vec<f64> = (0..n).map(|i| (i as f64 * 0.1).sin()).collect();
            let (mut b, mut e) = (y.clone(), y.clone());
            let mut c: Vec<f64> = y.iter().map(|v| -3.0 * v).collect();
            let mut f = c.clone();
            p.solve_pair(&mut b, &mut c);
            p.solve(&mut e);
            p.solve(&mut f);
            assert_eq!((bits(&b), bits(&c)), (bits(&e), bits(&f)), "{lambda}");
        }
    }

    proptest! {
        #[test]
        fn banded_solve_matches_dense(
            data in proptest::collection::vec((-10.0f64..10.0, 0.1f64..3.0), 1..40),
            lambda in 0.0f64..50.0,
        ) {
            let y: Vec<f64> = data.iter().map(|d| d.0).collect();
            let w: Vec<f64> = data.iter().map(|d| d.1).collect();
            let want = dense(&w, lambda, &y);
            let mut got = y.clone();
            smooth_series(&mut got, &w, lambda);
            for (a, b) in got.iter().zip(&want) {
                prop_assert!((a - b).abs() < 1e-7 * (1.0 + b.abs()), "{a} vs {b}");
            }
        }

        #[test]
        fn lines_are_kept_and_zero_strength_is_identity(
            a in -5.0f64..5.0, b in -1.0f64..1.0, n in 3usize..50, lambda in 0.0f64..1e4,
        ) {
            let y: Vec<f64> = (0..n).map(|i| a + b * i as f64).collect();
            let mut s = y.clone();
            smooth_series(&mut s, &vec![1.0; n], lambda);
            for (p, q) in s.iter().zip(&y) {
                prop_assert!((p - q).abs() < 1e-6, "{p} vs {q}");
            }
            let mut z: Vec<f64> = (0..n).map(|i| ((i * 7919) % 13) as f64).collect();
            let z0 = z.clone();
            smooth_series(&mut z, &vec![1.0; n], 0.0);
            for (p, q) in z.iter().zip(&z0) {
                prop_assert!((p - q).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn noise_estimate_finds_white_noise_and_ignores_smooth_motion() {
        let mut rng = crate::synth::Rng::new(3);
        let s: Vec<f64> = (0..4000)
            .map(|i| 100.0 * (i as f64 * 0.05).sin() + 1.5 * rng.gauss())
            .collect();
        let e = estimate_noise(std::iter::once(s.as_slice()));
        assert!((e - 1.5).abs() < 0.1, "{e}");
        let smooth: Vec<f64> = (0..400).map(|i| 100.0 * (i as f64 * 0.05).sin()).collect();
        assert!(estimate_noise(std::iter::once(smooth.as_slice())) < 1e-3);
    }
}
