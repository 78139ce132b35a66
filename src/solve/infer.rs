//! Near/far inference over time: for one bone (or a rigid group of bones that mirror together)
//! and a run of consecutive frames, the sign of its depth in every frame, chosen by dynamic
//! programming so that the 3D motion is as smooth as possible, with the bits the user set as
//! hard constraints and optional per-frame preferences (continuity with an earlier run).
//!
//! The drawn (image-plane) part of a bone is the same for both choices, so only the depth enters
//! the cost: with `z_f = s_f * a_f` (a_f >= 0 the depth magnitude, s_f = +-1) the cost is a sum of
//! squared finite differences of z. The default is the third difference (jerk): a bone crossing
//! the picture plane keeps a smooth course through 0, and a bone touching it and coming back
//! follows a smooth parabola; both cost no jerk when read the right way, while the mirrored
//! readings have a kink (a touch read as a crossing) or a jump of curvature (a crossing read as
//! a touch). A cost on acceleration alone cannot see the second case: a parabola and its
//! mirrored continuation have the same squared acceleration, so it prefers crossings at every
//! near touch (measured: 58 mm against 35 mm with jerk on the accuracy benchmark, exact clicks,
//! first-frame bits).
//!
//! At an end of a run whose bit is the user's, the depth is taken as held for two frames beyond
//! it (the differences that reach past the end are counted with those frames at the end's
//! depth): a flip between the first two frames then pays what it pays anywhere else. Without
//! them a step there met one third difference instead of three, a sixth of the cost, and the
//! priors could undo a first frame's bits for the price of one jump. An end the user left open
//! stays free (nothing is known of the motion beyond it; held, it would prefer a touch to a
//! crossing in the last frames).

use super::Depth;

const DEPTHS: [Depth; 2] = [Depth::Near, Depth::Far];

/// Chooses the sign of every frame of one bone's run. `depth_abs[f]` is the magnitude of the
/// bone's depth at frame f (bone units), `fixed[f]` the user's bit (a hard constraint) and
/// `prior[f]` an extra cost for choosing near / far at that frame (`[0, 0]` for none).
pub fn infer_signs(depth_abs: &[f64], fixed: &[Option<Depth>], prior: &[[f64; 2]]) -> Vec<Depth> {
    infer(
        depth_abs,
        1,
        None,
        1.0,
        OrderWeights::JERK,
        fixed,
        prior,
        false,
    )
    .0
}

/// Costs of the higher-order inference: weights of the squared velocity, acceleration and jerk
/// (third difference) of the depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrderWeights {
    pub vel: f64,
    pub acc: f64,
    pub jerk: f64,
}

impl OrderWeights {
    /// The default: jerk, with a little velocity and acceleration to decide runs too short
    /// for a third difference (and ties).
    pub const JERK: OrderWeights = OrderWeights {
        vel: 1e-5,
        acc: 1e-4,
        jerk: 1.0,
    };
}

/// The inference for `dim` depths that flip together (a rigid group: the sign of frame f
/// multiplies the whole vector `z[f * dim..(f + 1) * dim]`). With `base` (per frame and
/// component, the parent joint's depth relative to the root), the cost is shared between the
/// depths' own differences (weight `own`) and those of their end joints (`base + z`, weight
/// `1 - own`). A state holds the last three signs.
///
/// A run's end whose bit is the user's is counted as held ([`Edges`]).
///
/// With `want_margins`, also per frame how sure the choice is: the cost of the cheapest course
/// with the other sign at that frame less that of the chosen course (min-marginals: the other
/// course may flip any stretch of frames around it, so a whole pass read the other way is what
/// it weighs). 0 is a tie; infinite where the user's bit decides (`None`: not asked for, or
/// every frame's bit given).
#[allow(clippy::too_many_arguments)]
pub fn infer(
    z: &[f64],
    dim: usize,
    base: Option<&[f64]>,
    own: f64,
    wts: OrderWeights,
    fixed: &[Option<Depth>],
    prior: &[[f64; 2]],
    want_margins: bool,
) -> (Vec<Depth>, Option<Vec<f64>>) {
    let n = z.len().checked_div(dim).unwrap_or(0);
    if fixed.len() >= n && fixed[..n].iter().all(|b| b.is_some()) {
        let signs = fixed[..n]
            .iter()
            .map(|b| b.unwrap_or(Depth::Near))
            .collect();
        return (signs, None);
    }
    let joint_w = if base.is_some() { 1.0 - own } else { 0.0 };
    let own_w = if base.is_some() { own } else { 1.0 };
    let unary: Vec<[f64; 2]> = (0..n)
        .map(|f| {
            let p = prior.get(f).copied().unwrap_or([0.0; 2]);
            match fixed.get(f).copied().flatten() {
                Some(Depth::Near) => [p[0], f64::INFINITY],
                Some(Depth::Far) => [f64::INFINITY, p[1]],
                None => p,
            }
        })
        .collect();
    let un = |f: usize, s: usize| unary[f][s];
    const VEL: [f64; 2] = [-1.0, 1.0];
    const ACC: [f64; 3] = [1.0, -2.0, 1.0];
    const JERK: [f64; 4] = [-1.0, 3.0, -3.0, 1.0];
    // Cost of the differences ending at frame `last`, the signs of the k frames up to it in s.
    let term = |last: usize, s: &[usize]| -> f64 {
        let k = s.len();
        let first = last + 1 - k;
        let mut c = 0.0;
        for d in 0..dim {
            let zz = |i: usize| {
                let v = z[(first + i) * dim + d];
                if s[i] == 0 {
                    v
                } else {
                    -v
                }
            };
            let bb = |i: usize| base.map_or(0.0, |b| b[(first + i) * dim + d]);
            let mut add = |w: f64, co: &[f64]| {
                if w == 0.0 || k < co.len() {
                    return;
                }
                let o = k - co.len();
                let (mut a, mut ab) = (0.0, 0.0);
                for (i, c) in co.iter().enumerate() {
                    a += c * zz(o + i);
                    ab += c * bb(o + i);
                }
                c += w * (own_w * a * a + joint_w * (a + ab) * (a + ab));
            };
            add(wts.vel, &VEL);
            add(wts.acc, &ACC);
            add(wts.jerk, &JERK);
        }
        c
    };
    if n == 0 {
        return (Vec::new(), None);
    }
    let edges = Edges {
        z,
        base,
        dim,
        own_w,
        joint_w,
        wts,
        held: [
            fixed.first().copied().flatten().is_some(),
            fixed.get(n - 1).copied().flatten().is_some(),
        ],
    };
    if n <= 3 {
        let mut best = (f64::INFINITY, 0usize);
        // Per frame and sign, the cheapest course with that sign there.
        let mut marg = vec![[f64::INFINITY; 2]; n];
        for m in 0..(1usize << n) {
            let s: Vec<usize> = (0..n).map(|i| (m >> i) & 1).collect();
            let mut c = 0.0;
            if n == 3 {
                c += edges.start([0, 1, 2], m) + edges.end([2, 1, 0], reversed(m));
            }
            for f in 0..n {
                c += un(f, s[f]) + term(f, &s[..=f]);
            }
            if c < best.0 {
                best = (c, m);
            }
            for (f, mg) in marg.iter_mut().enumerate() {
                mg[s[f]] = mg[s[f]].min(c);
            }
        }
        let signs = (0..n).map(|i| DEPTHS[(best.1 >> i) & 1]).collect();
        let margins = want_margins.then(|| {
            (0..n)
                .map(|f| {
                    let k = (best.1 >> f) & 1;
                    marg[f][1 - k] - marg[f][k]
                })
                .collect()
        });
        return (signs, margins);
    }
    // state = s_{f-2} | s_{f-1} << 1 | s_f << 2, at f = 2 first.
    let mut cost = [f64::INFINITY; 8];
    for (m, c) in cost.iter_mut().enumerate() {
        let s = [m & 1, (m >> 1) & 1, (m >> 2) & 1];
        *c = un(0, s[0]) + un(1, s[1]) + un(2, s[2]) + term(1, &s[..2]) + term(2, &s);
        *c += edges.start([0, 1, 2], m);
    }
    let mut back: Vec<[u8; 8]> = vec![[0; 8]; n];
    let no_base;
    let base_v = match base {
        Some(b) => b,
        None => {
            no_base = vec![0.0; z.len()];
            &no_base
        }
    };
    let dp = Forward {
        z,
        base: base_v,
        own_w,
        joint_w,
        wts,
        unary: &unary,
    };
    let mut rec = want_margins.then(|| Record {
        cost: vec![[f64::INFINITY; 8]; n],
        step: vec![[[f64::INFINITY; 8]; 2]; n],
    });
    if let Some(r) = rec.as_mut() {
        r.cost[2] = cost;
    }
    // The loop over the components compiled for the common sizes (a bone alone, small sibling
    // groups): the same arithmetic, without the per-component bookkeeping.
    match dim {
        1 => dp.run::<1>(1, &mut cost, &mut back, rec.as_mut()),
        2 => dp.run::<2>(2, &mut cost, &mut back, rec.as_mut()),
        3 => dp.run::<3>(3, &mut cost, &mut back, rec.as_mut()),
        _ => dp.run::<0>(dim, &mut cost, &mut back, rec.as_mut()),
    }
    // The last state's signs are of frames n-3, n-2, n-1: read from the last one back.
    let end: [f64; 8] = std::array::from_fn(|m| edges.end([n - 1, n - 2, n - 3], reversed(m)));
    for (c, e) in cost.iter_mut().zip(&end) {
        *c += e;
    }
    let mut m = (0..8)
        .min_by(|&a, &b| cost[a].total_cmp(&cost[b]))
        .unwrap_or(0);
    let mut out = vec![Depth::Near; n];
    for f in (3..n).rev() {
        out[f] = DEPTHS[(m >> 2) & 1];
        let s0 = back[f][m] as usize;
        m = s0 | (m & 1) << 1 | ((m >> 1) & 1) << 2;
    }
    out[2] = DEPTHS[(m >> 2) & 1];
    out[1] = DEPTHS[(m >> 1) & 1];
    out[0] = DEPTHS[m & 1];
    let margins = rec.map(|r| r.margins(&out, end));
    (out, margins)
}

/// Three signs in the other order (bit 0 to bit 2).
fn reversed(m: usize) -> usize {
    (m >> 2) & 1 | (m & 2) | (m & 1) << 2
}

/// The differences of [`infer`]'s cost that reach past an end of the run, with the depth held
/// for two frames beyond it (the vectors and weights as `infer`'s).
struct Edges<'a> {
    z: &'a [f64],
    base: Option<&'a [f64]>,
    dim: usize,
    own_w: f64,
    joint_w: f64,
    wts: OrderWeights,
    /// Whether the first / last frame's bit is the user's: only then is its end held.
    held: [bool; 2],
}

impl Edges<'_> {
    fn start(&self, frames: [usize; 3], m: usize) -> f64 {
        self.cost(0, frames, m)
    }

    fn end(&self, frames: [usize; 3], m: usize) -> f64 {
        self.cost(1, frames, m)
    }

    /// At the run's start (`end` 0) or end (1), 0 unless it is held. `frames`: the run's three
    /// frames from the edge inward, their signs in `m` (bit k: `frames[k]`). With e the depths
    /// from the edge and the two frames beyond it at e_0, the third differences reaching past it
    /// are e_1 - e_0 and 2 e_0 - 3 e_1 + e_2, the second e_1 - e_0 (the first: 0).
    fn cost(&self, end: usize, frames: [usize; 3], m: usize) -> f64 {
        const JERK: [[f64; 3]; 2] = [[-1.0, 1.0, 0.0], [2.0, -3.0, 1.0]];
        const ACC: [f64; 3] = [-1.0, 1.0, 0.0];
        let mut c = 0.0;
        if !self.held[end] {
            return c;
        }
        for d in 0..self.dim {
            let at = |k: usize| frames[k] * self.dim + d;
            let zz: [f64; 3] = std::array::from_fn(|k| {
                let v = self.z[at(k)];
                if (m >> k) & 1 == 0 {
                    v
                } else {
                    -v
                }
            });
            let bb: [f64; 3] = std::array::from_fn(|k| self.base.map_or(0.0, |b| b[at(k)]));
            let mut add = |w: f64, co: &[f64; 3]| {
                let a: f64 = co.iter().zip(&zz).map(|(c, v)| c * v).sum();
                let ab: f64 = co.iter().zip(&bb).map(|(c, v)| c * v).sum();
                c += w * (self.own_w * a * a + self.joint_w * (a + ab) * (a + ab));
            };
            add(self.wts.jerk, &JERK[0]);
            add(self.wts.jerk, &JERK[1]);
            add(self.wts.acc, &ACC);
        }
        c
    }
}

/// What the forward pass of [`infer`] leaves for the margins: per frame f (from 2)
/// the cheapest cost of frames 0..=f per state, and (from 3) the cost of the step into each
/// state from its two predecessors (s_{f-3} = near, far).
struct Record {
    cost: Vec<[f64; 8]>,
    step: Vec<[[f64; 8]; 2]>,
}

impl Record {
    /// Per frame, the cheapest course with the other sign there less the cheapest with the
    /// chosen one: the forward costs plus the costs to go (the steps run backward).
    fn margins(&self, chosen: &[Depth], end: [f64; 8]) -> Vec<f64> {
        let n = self.cost.len();
        // The cost to go from the last frame: the run's held end.
        let mut togo = end;
        // Per frame and sign, the cheapest whole course with that sign there.
        let mut best = vec![[f64::INFINITY; 2]; n];
        for f in (2..n).rev() {
            for m in 0..8 {
                let total = self.cost[f][m] + togo[m];
                let b = &mut best[f][(m >> 2) & 1];
                *b = b.min(total);
                if f == 2 {
                    // Frames 0 and 1 are the first two signs of frame 2's states.
                    for k in 0..2 {
                        let b = &mut best[k][(m >> k) & 1];
                        *b = b.min(total);
                    }
                }
            }
            if f > 2 {
                let mut prev = [f64::INFINITY; 8];
                for (m, &tg) in togo.iter().enumerate() {
                    for (s0, step) in self.step[f].iter().enumerate() {
                        let p = s0 | (m & 3) << 1;
                        prev[p] = prev[p].min(step[m] + tg);
                    }
                }
                togo = prev;
            }
        }
        (0..n)
            .map(|f| {
                let k = chosen[f] as usize;
                let (mine, other) = (best[f][k], best[f][1 - k]);
                if other == f64::INFINITY {
                    f64::INFINITY
                } else {
                    (other - mine).max(0.0)
                }
            })
            .collect()
    }
}

/// The forward pass of [`infer`] from frame 3 on: per state, the cheapest cost of
/// the frames so far and the sign of the frame that dropped out of it.
struct Forward<'a> {
    z: &'a [f64],
    base: &'a [f64],
    own_w: f64,
    joint_w: f64,
    wts: OrderWeights,
    unary: &'a [[f64; 2]],
}

/// Per state `m = s_{f-2} | s_{f-1} << 1 | s_f << 2`, the sign of its frame `k` (0: f - 2).
const fn state_signs(k: usize) -> [f64; 8] {
    let mut s = [1.0; 8];
    let mut m = 0;
    while m < 8 {
        if (m >> k) & 1 == 1 {
            s[m] = -1.0;
        }
        m += 1;
    }
    s
}
const S1: [f64; 8] = state_signs(0);
const S2: [f64; 8] = state_signs(1);
const S3: [f64; 8] = state_signs(2);

impl Forward<'_> {
    /// `D` is the number of components when known at compile time (0: `dim`, at run time).
    /// Every state's cost is worked out side by side (arrays over the 8 states, which the
    /// compiler turns into vector code) and without branches on the data: a sign the user
    /// excluded, or an unreachable state, costs infinity, which is never below the best so far
    /// (as if it had been skipped).
    #[inline(always)]
    fn run<const D: usize>(
        &self,
        dim: usize,
        cost: &mut [f64; 8],
        back: &mut [[u8; 8]],
        mut rec: Option<&mut Record>,
    ) {
        let dim = if D == 0 { dim } else { D };
        let (own_w, joint_w, wts) = (self.own_w, self.joint_w, self.wts);
        const SIGN: [f64; 2] = [1.0, -1.0];
        let row = |f: usize| f * dim..(f + 1) * dim;
        let (z, b) = (self.z, self.base);
        for f in 3..back.len() {
            let (z0, z1, z2, z3) = (&z[row(f - 3)], &z[row(f - 2)], &z[row(f - 1)], &z[row(f)]);
            let (b0, b1, b2, b3) = (&b[row(f - 3)], &b[row(f - 2)], &b[row(f - 1)], &b[row(f)]);
            let un = self.unary[f];
            // Per state: the unary cost and the lower differences (which do not depend on
            // s_{f-3}), and per s_{f-3} the jerk term.
            let mut lower: [f64; 8] = std::array::from_fn(|m| un[m >> 2]);
            let mut jc = [[0.0; 8]; 2];
            for d in 0..dim {
                let jb = 2.0 * joint_w * (b3[d] - 3.0 * b2[d] + 3.0 * b1[d] - b0[d]);
                let ab = b3[d] - 2.0 * b2[d] + b1[d];
                let vb = b3[d] - b2[d];
                for m in 0..8 {
                    let (z1, z2, z3) = (S1[m] * z1[d], S2[m] * z2[d], S3[m] * z3[d]);
                    // own j^2 + joint (j + jb)^2 = j (j + 2 joint jb) + joint jb^2 (own + joint
                    // = 1), and the last part is the same for every state: left out.
                    let part = z3 - 3.0 * z2 + 3.0 * z1;
                    if wts.acc != 0.0 {
                        let a = z3 - 2.0 * z2 + z1;
                        lower[m] += wts.acc * (own_w * a * a + joint_w * (a + ab) * (a + ab));
                    }
                    if wts.vel != 0.0 {
                        let v = z3 - z2;
                        lower[m] += wts.vel * (own_w * v * v + joint_w * (v + vb) * (v + vb));
                    }
                    for s0 in 0..2 {
                        let j = part - SIGN[s0] * z0[d];
                        jc[s0][m] += j * (j + jb);
                    }
                }
            }
            let mut next = [f64::INFINITY; 8];
            let mut bk = [0u8; 8];
            if let Some(r) = rec.as_deref_mut() {
                for m in 0..8 {
                    r.step[f][0][m] = lower[m] + wts.jerk * jc[0][m];
                    r.step[f][1][m] = lower[m] + wts.jerk * jc[1][m];
                }
            }
            for m in 0..8 {
                // The two states this one can follow: s_{f-3} = near, far.
                let prev = (m & 3) << 1;
                let t0 = cost[prev] + lower[m] + wts.jerk * jc[0][m];
                let t1 = cost[prev | 1] + lower[m] + wts.jerk * jc[1][m];
                // Near on a tie.
                let first = if t0 < f64::INFINITY {
                    t0
                } else {
                    f64::INFINITY
                };
                (next[m], bk[m]) = if t1 < first { (t1, 1) } else { (first, 0) };
            }
            back[f] = bk;
            *cost = next;
            if let Some(r) = rec.as_deref_mut() {
                r.cost[f] = next;
            }
        }
    }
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
        /// frame's bit only, comes back with every sign right (from four frames: in three, the
        /// start held still can outweigh the rest of a fast course).
        #[test]
        fn smooth_crossings_are_followed_from_one_bit(
            n in 4usize..60, z0 in 0.2f64..1.0, v in -0.2f64..0.2, acc in -0.02f64..0.02,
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

    /// The whole cost of one course of signs, from the definition (every difference of every
    /// order over the run), for checking the dynamic programming against.
    fn course_cost(
        z: &[f64],
        dim: usize,
        base: Option<&[f64]>,
        own: f64,
        prior: &[[f64; 2]],
        fixed: &[Option<Depth>],
        s: &[usize],
    ) -> f64 {
        let w = OrderWeights::JERK;
        let (own_w, joint_w) = if base.is_some() {
            (own, 1.0 - own)
        } else {
            (1.0, 0.0)
        };
        let n = s.len();
        let mut c = 0.0;
        for f in 0..n {
            let banned = fixed[f].is_some_and(|b| b as usize != s[f]);
            c += if banned {
                f64::INFINITY
            } else {
                prior[f][s[f]]
            };
        }
        let orders: [(f64, &[f64]); 3] = [
            (w.vel, &[-1.0, 1.0]),
            (w.acc, &[1.0, -2.0, 1.0]),
            (w.jerk, &[-1.0, 3.0, -3.0, 1.0]),
        ];
        // The run with two frames held beyond each end whose bit is the user's (from 3 frames).
        let mut frames: Vec<usize> = (0..n).collect();
        if n >= 3 {
            if fixed[0].is_some() {
                frames.splice(0..0, [0, 0]);
            }
            if fixed[n - 1].is_some() {
                frames.extend([n - 1, n - 1]);
            }
        }
        for (wt, co) in orders {
            for first in 0..(frames.len() + 1).saturating_sub(co.len()) {
                for d in 0..dim {
                    let (mut a, mut ab) = (0.0, 0.0);
                    for (i, k) in co.iter().enumerate() {
                        let f = frames[first + i];
                        let sign = if s[f] == 0 { 1.0 } else { -1.0 };
                        a += k * sign * z[f * dim + d];
                        ab += k * base.map_or(0.0, |b| b[f * dim + d]);
                    }
                    c += wt * (own_w * a * a + joint_w * (a + ab) * (a + ab));
                }
            }
        }
        c
    }

    proptest! {
        /// The margins are the min-marginals of the courses' costs: for every frame, the cheapest
        /// course with the other sign there less the cheapest overall (every course tried).
        #[test]
        fn margins_are_what_the_other_sign_costs_at_best(
            n in 1usize..9, dim in 1usize..3, with_base in any::<bool>(),
            vals in proptest::collection::vec(0.0f64..1.0, 40),
            bits in proptest::collection::vec(0u8..6, 9),
        ) {
            let z: Vec<f64> = vals[..n * dim].to_vec();
            let base: Vec<f64> = vals[20..20 + n * dim].iter().map(|v| v - 0.5).collect();
            let base = with_base.then_some(&base[..]);
            let fixed: Vec<Option<Depth>> = bits[..n]
                .iter()
                .map(|b| match b {
                    0 => Some(Depth::Near),
                    1 => Some(Depth::Far),
                    _ => None,
                })
                .collect();
            prop_assume!(fixed.iter().any(|b| b.is_none()));
            let prior: Vec<[f64; 2]> = (0..n).map(|f| [0.0, 0.1 * vals[f + 10]]).collect();
            let (signs, margins) =
                infer(&z, dim, base, 0.7, OrderWeights::JERK, &fixed, &prior, true);
            let margins = margins.unwrap();
            let mut best = vec![[f64::INFINITY; 2]; n];
            for m in 0..(1usize << n) {
                let s: Vec<usize> = (0..n).map(|i| (m >> i) & 1).collect();
                let c = course_cost(&z, dim, base, 0.7, &prior, &fixed, &s);
                for f in 0..n {
                    best[f][s[f]] = best[f][s[f]].min(c);
                }
            }
            for f in 0..n {
                let k = signs[f] as usize;
                prop_assert!(best[f][k] <= best[f][1 - k] + 1e-9, "frame {} not the best sign", f);
                let want = best[f][1 - k] - best[f][k];
                if want.is_infinite() {
                    prop_assert!(margins[f].is_infinite(), "frame {}: {}", f, margins[f]);
                } else {
                    prop_assert!((margins[f] - want).abs() <= 1e-9 * (1.0 + want), "frame {}: {} against {}", f, margins[f], want);
                }
            }
        }
    }

    #[test]
    fn a_first_frames_bit_is_not_undone_by_a_jump_after_it() {
        // A bone held far out of the plane on the user's side, a prior against that side on
        // every frame: in all (6.0) less than a jump of 1.8 through the plane anywhere (6 x 1.8^2
        // = 19.4), more than a jump after a free first frame (1.8^2 = 3.2).
        let z = vec![0.9; 20];
        let mut fixed = vec![None; 20];
        fixed[0] = Some(Depth::Far);
        let prior = vec![[0.0, 0.3]; 20];
        let (signs, _) = infer(&z, 1, None, 1.0, OrderWeights::JERK, &fixed, &prior, false);
        assert!(signs.iter().all(|&s| s == Depth::Far), "{signs:?}");
        // The same at the run's end.
        let mut fixed = vec![None; 20];
        fixed[19] = Some(Depth::Far);
        let (signs, _) = infer(&z, 1, None, 1.0, OrderWeights::JERK, &fixed, &prior, false);
        assert!(signs.iter().all(|&s| s == Depth::Far), "{signs:?}");
    }

    #[test]
    fn a_pass_near_the_plane_is_less_sure_than_a_run_clear_of_it() {
        // Clear of the plane, then through it slowly (a crossing and a touch both fit), then
        // clear again on the other side.
        let z: Vec<f64> = (0..40)
            .map(|f| (0.02 + ((f as f64 - 20.0) / 20.0).abs()).min(1.0))
            .collect();
        let mut fixed = vec![None; 40];
        fixed[0] = Some(Depth::Near);
        let (signs, m) = infer(&z, 1, None, 1.0, OrderWeights::JERK, &fixed, &[], true);
        let m = m.unwrap();
        assert!(m[0].is_infinite());
        assert!(m.iter().all(|&x| x >= 0.0));
        // The frames after the pass are decided by the pass alone: all equally (un)sure, and
        // less sure than frames before it, which the user's bit at frame 0 anchors.
        assert!(m[30] < m[10], "{m:?}");
        assert_eq!(signs[30], Depth::Far);
    }

    #[test]
    fn a_group_keeps_its_side_when_one_of_its_bones_bounces_off_the_plane() {
        // Component 0 bounces off the plane (a V: read alone, a crossing), component 1 stays
        // well clear of it and decides for both.
        let n = 21;
        let mut z = Vec::new();
        for f in 0..n {
            let t = f as f64 - 10.0;
            z.push(0.003 + 0.05 * t.abs());
            z.push(0.8 - 0.001 * t * t);
        }
        let mut fixed = vec![None; n];
        fixed[0] = Some(Depth::Near);
        let alone: Vec<f64> = z.iter().step_by(2).copied().collect();
        let s1 = infer_signs(&alone, &fixed, &vec![[0.0; 2]; n]);
        assert!(s1.contains(&Depth::Far), "read alone it crosses: {s1:?}");
        let s = infer(&z, 2, None, 1.0, OrderWeights::JERK, &fixed, &[], false).0;
        assert!(s.iter().all(|&d| d == Depth::Near), "{s:?}");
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
