//! Near/far inference over time: for one bone and a run of consecutive frames, the sign of its
//! depth in every frame, chosen by dynamic programming so that the bone's 3D motion is as smooth
//! as possible (least squared 3D acceleration of the bone vector), with the bits the user set as
//! hard constraints and optional per-frame preferences (joint-limit priors, continuity with an
//! earlier run).
//!
//! The drawn (image-plane) part of the bone is the same for both choices, so only the depth
//! enters the cost: with `z_f = s_f * a_f` (a_f >= 0 the depth magnitude, s_f = +-1) the cost is
//! `sum_f (z_{f-1} - 2 z_f + z_{f+1})^2 + mu sum_f (z_f - z_{f-1})^2 + sum_f u_f(s_f)`.
//! A bone crossing the image plane changes sign (its depth keeps a straight course through 0),
//! a bone touching it and coming back keeps it: the acceleration tells them apart where a
//! frame-to-frame "closest to the previous frame" rule cannot.

use super::Depth;

/// Weight of the velocity term relative to the acceleration term: small, it only breaks ties
/// (two-frame runs) and slightly prefers fewer crossings.
pub const VELOCITY_WEIGHT: f64 = 0.05;

fn idx(d: Depth) -> usize {
    match d {
        Depth::Near => 0,
        Depth::Far => 1,
    }
}

const SIGNS: [f64; 2] = [1.0, -1.0];
const DEPTHS: [Depth; 2] = [Depth::Near, Depth::Far];

/// Chooses the sign of every frame of one bone's run. `depth_abs[f]` is the magnitude of the
/// bone's depth at frame f (bone units), `fixed[f]` the user's bit (a hard constraint) and
/// `prior[f]` an extra cost for choosing near / far at that frame (`[0, 0]` for none).
pub fn infer_signs(depth_abs: &[f64], fixed: &[Option<Depth>], prior: &[[f64; 2]]) -> Vec<Depth> {
    infer_signs_on(depth_abs, None, 1.0, fixed, prior)
}

/// As [`infer_signs`], with the cost shared between the bone's own acceleration (weight
/// `own`) and that of its end joint (weight `1 - own`), whose depth is `base[f]` (the parent
/// joint's, relative to the root) plus the bone's.
pub fn infer_signs_on(
    depth_abs: &[f64],
    base: Option<&[f64]>,
    own: f64,
    fixed: &[Option<Depth>],
    prior: &[[f64; 2]],
) -> Vec<Depth> {
    let n = depth_abs.len();
    let joint_w = if base.is_some() { 1.0 - own } else { 0.0 };
    let own_w = if base.is_some() { own } else { 1.0 };
    let base_at = |f: usize| base.map_or(0.0, |b| b[f]);
    let acc_cost = |f: usize, c: f64, a: f64, b: f64| -> f64 {
        // Bone depths c, a, b at frames f-2, f-1, f.
        let o = c - 2.0 * a + b;
        let j = o + base_at(f - 2) - 2.0 * base_at(f - 1) + base_at(f);
        own_w * o * o + joint_w * j * j
    };
    if n == 0 {
        return Vec::new();
    }
    let unary = |f: usize, s: usize| -> f64 {
        match fixed.get(f).copied().flatten() {
            Some(d) if idx(d) != s => f64::INFINITY,
            _ => prior.get(f).map_or(0.0, |p| p[s]),
        }
    };
    let z = |f: usize, s: usize| SIGNS[s] * depth_abs[f];
    if n == 1 {
        let s = if unary(0, 1) < unary(0, 0) { 1 } else { 0 };
        return vec![DEPTHS[s]];
    }
    // cost[a][b]: best cost of frames 0..=f with s_{f-1} = a, s_f = b.
    let mut cost = [[0.0f64; 2]; 2];
    for (a, row) in cost.iter_mut().enumerate() {
        for (b, c) in row.iter_mut().enumerate() {
            let v = z(1, b) - z(0, a);
            *c = unary(0, a) + unary(1, b) + VELOCITY_WEIGHT * v * v;
        }
    }
    // back[f][a][b]: the best s_{f-2} for state (s_{f-1} = a, s_f = b) at frame f.
    let mut back: Vec<[[u8; 2]; 2]> = vec![[[0; 2]; 2]; n];
    for (f, back_f) in back.iter_mut().enumerate().skip(2) {
        let mut next = [[f64::INFINITY; 2]; 2];
        for a in 0..2 {
            for b in 0..2 {
                let ub = unary(f, b);
                if ub == f64::INFINITY {
                    continue;
                }
                let v = z(f, b) - z(f - 1, a);
                let mut best = f64::INFINITY;
                let mut arg = 0u8;
                for (c, row) in cost.iter().enumerate() {
                    let t = row[a] + acc_cost(f, z(f - 2, c), z(f - 1, a), z(f, b));
                    if t < best {
                        best = t;
                        arg = c as u8;
                    }
                }
                next[a][b] = best + VELOCITY_WEIGHT * v * v + ub;
                back_f[a][b] = arg;
            }
        }
        cost = next;
    }
    let (mut a, mut b) = (0usize, 0usize);
    let mut best = f64::INFINITY;
    for (i, row) in cost.iter().enumerate() {
        for (j, &c) in row.iter().enumerate() {
            if c < best {
                best = c;
                a = i;
                b = j;
            }
        }
    }
    let mut out = vec![Depth::Near; n];
    out[n - 1] = DEPTHS[b];
    out[n - 2] = DEPTHS[a];
    for f in (2..n).rev() {
        let c = back[f][a][b] as usize;
        out[f - 2] = DEPTHS[c];
        b = a;
        a = c;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn truth(n: usize, z0: f64, v: f64, acc: f64) -> Vec<f64> {
        (0..n)
            .map(|f| z0 + v * f as f64 + 0.5 * acc * (f * f) as f64)
            .collect()
    }

    proptest! {
        /// A smooth depth course (a parabola) through the image plane, anchored by the first
        /// frame's bit only, comes back with every sign right.
        #[test]
        fn smooth_crossings_are_followed_from_one_bit(
            n in 3usize..60, z0 in 0.2f64..1.0, v in -0.2f64..0.2, acc in -0.02f64..0.02,
            near in any::<bool>(),
        ) {
            let mut z = truth(n, z0, v, acc);
            if !near {
                z.iter_mut().for_each(|x| *x = -*x);
            }
            // Keep clear of frames near the plane, where a touch and a crossing look alike.
            prop_assume!(z.iter().all(|x| x.abs() > 0.03));
            let a: Vec<f64> = z.iter().map(|x| x.abs()).collect();
            let mut fixed = vec![None; n];
            fixed[0] = Some(Depth::from_dz(z[0]));
            let s = infer_signs(&a, &fixed, &vec![[0.0; 2]; n]);
            for f in 0..n {
                prop_assert_eq!(s[f], Depth::from_dz(z[f]), "frame {}", f);
            }
        }

        /// User bits are never overridden, whatever the motion says.
        #[test]
        fn user_bits_are_hard(
            a in proptest::collection::vec(0.0f64..1.0, 1..30),
            bits in proptest::collection::vec(proptest::option::of(any::<bool>()), 30),
        ) {
            let fixed: Vec<Option<Depth>> = bits[..a.len()]
                .iter()
                .map(|b| b.map(|n| if n { Depth::Near } else { Depth::Far }))
                .collect();
            let s = infer_signs(&a, &fixed, &vec![[0.0; 2]; a.len()]);
            for (f, b) in fixed.iter().enumerate() {
                if let Some(b) = b {
                    prop_assert_eq!(s[f], *b);
                }
            }
        }
    }

    #[test]
    fn a_touch_keeps_the_side() {
        // The depth comes close to the picture plane at frame 10 and goes back.
        let z: Vec<f64> = (0..21)
            .map(|f| 0.02 + ((f as f64 - 10.0) / 10.0).powi(2))
            .collect();
        let mut fixed = vec![None; 21];
        fixed[10] = Some(Depth::Far);
        let s = infer_signs(&z, &fixed, &vec![[0.0; 2]; 21]);
        assert!(s.iter().all(|&d| d == Depth::Far), "{s:?}");
    }
}
