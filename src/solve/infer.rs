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

/// Weight of the velocity term relative to the acceleration term: it breaks ties (two-frame
/// runs) and prefers fewer crossings where the acceleration cannot tell (noisy depths near the
/// picture plane). Tuned on the accuracy benchmark (0.05 .. 10 tried: larger helps a little with 1 px noise, hurts on exact clicks and makes clean fast crossings fail).
pub const VELOCITY_WEIGHT: f64 = 0.05;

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
    if n == 0 {
        return Vec::new();
    }
    // Per frame: the two candidate depths and their unary costs.
    let zc: Vec<[f64; 2]> = depth_abs.iter().map(|&a| [a, -a]).collect();
    let un: Vec<[f64; 2]> = (0..n)
        .map(|f| {
            let p = prior.get(f).copied().unwrap_or([0.0; 2]);
            match fixed.get(f).copied().flatten() {
                Some(Depth::Near) => [p[0], f64::INFINITY],
                Some(Depth::Far) => [f64::INFINITY, p[1]],
                None => p,
            }
        })
        .collect();
    if n == 1 {
        let s = if un[0][1] < un[0][0] { 1 } else { 0 };
        return vec![DEPTHS[s]];
    }
    // cost[a][b]: best cost of frames 0..=f with s_{f-1} = a, s_f = b.
    let mut cost = [[0.0f64; 2]; 2];
    for (a, row) in cost.iter_mut().enumerate() {
        for (b, c) in row.iter_mut().enumerate() {
            let v = zc[1][b] - zc[0][a];
            *c = un[0][a] + un[1][b] + VELOCITY_WEIGHT * v * v;
        }
    }
    // back[f][a][b]: the best s_{f-2} for state (s_{f-1} = a, s_f = b) at frame f.
    let mut back: Vec<[[u8; 2]; 2]> = vec![[[0; 2]; 2]; n];
    for f in 2..n {
        let bd = base.map_or(0.0, |b| b[f - 2] - 2.0 * b[f - 1] + b[f]);
        let (z0, z1, z2) = (zc[f - 2], zc[f - 1], zc[f]);
        let mut next = [[f64::INFINITY; 2]; 2];
        let mut bk = [[0u8; 2]; 2];
        for a in 0..2 {
            for b in 0..2 {
                let ub = un[f][b];
                if ub == f64::INFINITY {
                    continue;
                }
                let mid = z2[b] - 2.0 * z1[a];
                let o0 = z0[0] + mid;
                let o1 = z0[1] + mid;
                let c0 = cost[0][a] + own_w * o0 * o0 + joint_w * (o0 + bd) * (o0 + bd);
                let c1 = cost[1][a] + own_w * o1 * o1 + joint_w * (o1 + bd) * (o1 + bd);
                let v = z2[b] - z1[a];
                let (best, arg) = if c1 < c0 { (c1, 1) } else { (c0, 0) };
                next[a][b] = best + VELOCITY_WEIGHT * v * v + ub;
                bk[a][b] = arg;
            }
        }
        back[f] = bk;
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
