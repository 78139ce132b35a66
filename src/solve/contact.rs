//! Held contacts: while the drawn vector between two contact joints (the feet) keeps still, the
//! 3D vector between them keeps still too (both feet planted, or moving as one), so its depth
//! keeps still. A bone on the chain between them read on the wrong side over a stretch of frames
//! moves that depth by twice its own depth as the bone moves; read the other way, the stretch
//! leaves it steady. Nothing in a single bone's drawing says this: it is a fact of the chain.
//!
//! [`held_flips`] finds, per pair of contacts, the stretches of frames where the drawn vector
//! between them is held, and then, greedily, the bones' one-sided stretches whose flip steadies
//! the depth between the contacts over those frames by more than the noise would and by more
//! than the flip costs the pose priors (a knee's hinge, in the solve).

use glam::DVec2;

use crate::skeleton::Skeleton;

/// What [`held_flips`] reads, per joint and frame: the smoothed drawing relative to the root
/// (pixels), the depth of the bone ending there (skeleton units; `None` where unsolved), and
/// whether that bone's side may change at that frame (not a bit the user set, not a bone whose
/// side a rigid group decides).
pub struct HeldInput<'a> {
    pub rel: &'a [Vec<Option<DVec2>>],
    pub z: &'a [Vec<Option<f64>>],
    pub free: &'a [Vec<bool>],
    /// How far the drawn vector between two contacts may be from its mean over a stretch for the
    /// stretch to count as held (pixels).
    pub still_px: f64,
    /// Fewest frames a held stretch lasts.
    pub min_frames: usize,
    /// How much a flip must steady the depth between the contacts (the sum over held frames of
    /// its squared deviation from its mean over the held stretch; skeleton units squared), per
    /// frame the flip turns.
    pub need_per_frame: f64,
    /// What turning the bone ending at a joint over frames `start..end` costs the pose priors,
    /// given the depths as they stand (the same units as the spread).
    pub prior: &'a PriorCost<'a>,
}

/// What turning the bone ending at a joint over frames `start..end` costs the pose priors, given
/// the depths (per joint and frame) as they stand: `(joint, start, end, depths)`.
pub type PriorCost<'a> = dyn Fn(usize, usize, usize, &[Vec<Option<f64>>]) -> f64 + 'a;

/// The stretch of frames `start..end` of the bone ending at `joint`, to be read on its other
/// side.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Flip {
    pub joint: usize,
    pub start: usize,
    pub end: usize,
}

/// The bones between joints `a` and `b` (by their end joints), +1 on `a`'s side of their
/// nearest common ancestor, -1 on `b`'s: the depth of `a` less that of `b` is the signed sum of
/// their depths.
pub fn path(skel: &Skeleton, a: usize, b: usize) -> Vec<(usize, f64)> {
    let up = |mut j: usize| {
        let mut v = vec![j];
        while let Some(p) = skel.joints[j].parent {
            v.push(p);
            j = p;
        }
        v
    };
    let (pa, pb) = (up(a), up(b));
    let common = pa.iter().find(|j| pb.contains(j)).copied();
    let mut out = Vec::new();
    for (chain, sign) in [(&pa, 1.0), (&pb, -1.0)] {
        for &j in chain.iter().take_while(|&&j| Some(j) != common) {
            out.push((j, sign));
        }
    }
    out
}

/// The pairs of contacts the cue reads: of contacts on one limb (an ankle and its toe) the
/// lowest only, and never a contact with one of its own ancestors.
pub fn contact_pairs(skel: &Skeleton) -> Vec<(usize, usize)> {
    let cs: Vec<usize> = skel
        .contacts
        .iter()
        .copied()
        .filter(|&c| {
            !skel
                .contacts
                .iter()
                .any(|&d| d != c && skel.is_descendant(d, c))
        })
        .collect();
    let mut out = Vec::new();
    for (i, &a) in cs.iter().enumerate() {
        for &b in &cs[i + 1..] {
            out.push((a, b));
        }
    }
    out
}

/// One pair of contacts: the path between them, the depth between them per frame (kept only
/// over the held stretches), and per held stretch its frames and running sums.
struct Pair {
    path: Vec<(usize, f64)>,
    depth: Vec<f64>,
    held: Vec<Held>,
}

#[derive(Clone, Copy)]
struct Held {
    start: usize,
    end: usize,
    sum: f64,
    sum_sq: f64,
}

impl Pair {
    /// The sign of the bone ending at `joint` in the depth between the contacts, when it is on
    /// the path.
    fn sign_of(&self, joint: usize) -> Option<f64> {
        self.path
            .iter()
            .find(|&&(j, _)| j == joint)
            .map(|&(_, s)| s)
    }
}

impl Held {
    /// The sum of squared deviations from the mean, from the running sums.
    fn spread(&self, sum: f64, sum_sq: f64) -> f64 {
        let n = (self.end - self.start) as f64;
        sum_sq - sum * sum / n
    }

    /// How turning `c` (a bone on the path with `sign`, its depths `z`; the depths between the
    /// contacts `depth`) changes this stretch's running sums: `(sum, sum of squares)`; `None`
    /// where they do not overlap.
    fn turned(&self, depth: &[f64], z: &[Option<f64>], sign: f64, c: &Flip) -> Option<(f64, f64)> {
        let (s, e) = (self.start.max(c.start), self.end.min(c.end));
        if s >= e {
            return None;
        }
        let (mut ds, mut dsq) = (0.0, 0.0);
        for (zf, &d) in z[s..e].iter().zip(&depth[s..e]) {
            let delta = -2.0 * sign * zf.unwrap_or(0.0);
            ds += delta;
            dsq += 2.0 * d * delta + delta * delta;
        }
        Some((ds, dsq))
    }
}

/// The held stretches of a pair: runs of at least `min` frames over which the drawn vector
/// between the contacts keeps within `still` pixels of its mean so far, every bone of the path
/// solved. (A bound on each step alone lets a foot swing out toward the camera slowly, its
/// drawing hardly moving while its depth does.)
fn held_stretches(
    input: &HeldInput,
    a: usize,
    b: usize,
    path: &[(usize, f64)],
) -> Vec<(usize, usize)> {
    let nf = input.z.first().map_or(0, Vec::len);
    let between = |f: usize| -> Option<DVec2> {
        if path.iter().all(|&(j, _)| input.z[j][f].is_some()) {
            Some(input.rel[a][f]? - input.rel[b][f]?)
        } else {
            None
        }
    };
    let mut out = Vec::new();
    let mut s = 0;
    while s < nf {
        let Some(first) = between(s) else {
            s += 1;
            continue;
        };
        let (mut sum, mut f) = (first, s + 1);
        while f < nf {
            match between(f) {
                Some(u) if (u - sum / (f - s) as f64).length() <= input.still_px => {
                    sum += u;
                    f += 1;
                }
                _ => break,
            }
        }
        if f - s >= input.min_frames.max(2) {
            out.push((s, f));
            s = f;
        } else {
            s += 1;
        }
    }
    out
}

/// The stretches to read on their other side, the flip that steadies the held depths most first,
/// while one steadies them by more than [`HeldInput::need_per_frame`] per frame it turns plus
/// what it costs the priors. Whole one-sided stretches of a bone (between the frames where it
/// changes side) are turned; of a stretch holding a bit the user set, only its part after the
/// last such frame, from the frame where the bone is nearest the picture plane (a crossing the
/// reading missed: a shin upright in the first frame, whose bit the user gave, tilting the
/// other way as the figure crouches).
pub fn held_flips(skel: &Skeleton, input: &HeldInput) -> Vec<Flip> {
    let nf = input.z.first().map_or(0, Vec::len);
    let mut z: Vec<Vec<Option<f64>>> = input.z.to_vec();
    let mut pairs: Vec<Pair> = Vec::new();
    for (a, b) in contact_pairs(skel) {
        let path = path(skel, a, b);
        let held = held_stretches(input, a, b, &path);
        if held.is_empty() {
            continue;
        }
        let mut depth = vec![0.0; nf];
        let held = held
            .into_iter()
            .map(|(start, end)| {
                let (mut sum, mut sum_sq) = (0.0, 0.0);
                for (f, d) in depth.iter_mut().enumerate().take(end).skip(start) {
                    *d = path.iter().map(|&(j, s)| s * z[j][f].unwrap_or(0.0)).sum();
                    sum += *d;
                    sum_sq += *d * *d;
                }
                Held {
                    start,
                    end,
                    sum,
                    sum_sq,
                }
            })
            .collect();
        pairs.push(Pair { path, depth, held });
    }
    if pairs.is_empty() {
        return Vec::new();
    }
    // The candidates: each path bone's one-sided stretches that meet a held stretch (of one
    // holding a user's bit, the part after it).
    let mut cands: Vec<Flip> = Vec::new();
    for pair in &pairs {
        for &(j, _) in &pair.path {
            let side = |f: usize| z[j][f].map(|v| v >= 0.0);
            let mut f = 0;
            while f < nf {
                let Some(s0) = side(f) else {
                    f += 1;
                    continue;
                };
                let start = f;
                while f < nf && side(f) == Some(s0) {
                    f += 1;
                }
                // A stretch holding the user's bit: its part after the last such frame, from
                // where the bone is nearest the picture plane (a crossing the reading missed).
                let from = match (start..f).rev().find(|&k| !input.free[j][k]) {
                    None => Some(start),
                    Some(last) if last + 1 < f => (last + 1..f).min_by(|&a, &b| {
                        let za = z[j][a].unwrap_or(0.0).abs();
                        za.total_cmp(&z[j][b].unwrap_or(0.0).abs())
                    }),
                    Some(_) => None,
                };
                let Some(start) = from else { continue };
                let c = Flip {
                    joint: j,
                    start,
                    end: f,
                };
                let meets = pair.held.iter().any(|h| h.start < f && start < h.end);
                if meets && !cands.contains(&c) {
                    cands.push(c);
                }
            }
        }
    }
    // What turning a candidate does to the spread of every held stretch it meets (its gain).
    let gain_of = |pairs: &[Pair], z: &[Vec<Option<f64>>], c: &Flip| -> f64 {
        let mut gain = 0.0;
        for pair in pairs {
            let Some(sign) = pair.sign_of(c.joint) else {
                continue;
            };
            for h in &pair.held {
                if let Some((ds, dsq)) = h.turned(&pair.depth, &z[c.joint], sign, c) {
                    gain += h.spread(h.sum, h.sum_sq) - h.spread(h.sum + ds, h.sum_sq + dsq);
                }
            }
        }
        gain
    };
    let mut chosen: Vec<Flip> = Vec::new();
    // Each candidate's prior cost, worked out when first needed and again only after a flip
    // over some of its frames.
    let mut priced: Vec<Option<f64>> = vec![None; cands.len()];
    loop {
        let mut best: Option<(f64, usize)> = None;
        for (k, c) in cands.iter().enumerate() {
            if chosen.contains(c) {
                continue;
            }
            let gain = gain_of(&pairs, &z, c);
            let over = gain - input.need_per_frame * (c.end - c.start) as f64;
            let over = if over > 0.0 {
                over - *priced[k].get_or_insert_with(|| (input.prior)(c.joint, c.start, c.end, &z))
            } else {
                over
            };
            if over > 0.0 && best.is_none_or(|(g, _)| over > g) {
                best = Some((over, k));
            }
        }
        let Some((_, k)) = best else { break };
        let c = cands[k];
        for pair in &mut pairs {
            let Some(sign) = pair.sign_of(c.joint) else {
                continue;
            };
            // The running sums from the depths before the turn, then the depths.
            for h in &mut pair.held {
                if let Some((ds, dsq)) = h.turned(&pair.depth, &z[c.joint], sign, &c) {
                    h.sum += ds;
                    h.sum_sq += dsq;
                }
            }
            let zs = &z[c.joint][c.start..c.end];
            for (d, zf) in pair.depth[c.start..c.end].iter_mut().zip(zs) {
                *d -= 2.0 * sign * zf.unwrap_or(0.0);
            }
        }
        for v in z[c.joint][c.start..c.end].iter_mut().flatten() {
            *v = -*v;
        }
        chosen.push(c);
        for (p, o) in priced.iter_mut().zip(&cands) {
            if o.start < c.end && c.start < o.end {
                *p = None;
            }
        }
    }
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// Hips with two legs of a thigh and a shin each, the feet as contacts.
    fn legs() -> Skeleton {
        let rows: Vec<(String, Option<String>, DVec3)> = [
            ("hips", None, [0.0, 0.0, 0.0]),
            ("lthigh", Some("hips"), [0.2, -1.0, 0.0]),
            ("lfoot", Some("lthigh"), [0.0, -1.0, 0.0]),
            ("rthigh", Some("hips"), [-0.2, -1.0, 0.0]),
            ("rfoot", Some("rthigh"), [0.0, -1.0, 0.0]),
        ]
        .iter()
        .map(|(n, p, o)| (n.to_string(), p.map(str::to_string), DVec3::from_array(*o)))
        .collect();
        let mut s = Skeleton::from_tree("legs", &rows).unwrap();
        s.contacts = vec![s.index_of("lfoot").unwrap(), s.index_of("rfoot").unwrap()];
        s
    }

    /// Both feet planted for `n` frames while the hips sway: the left thigh swings forward and
    /// back (its depth `a sin`), the rest in the picture plane; per joint, the root-relative
    /// drawing and the bone depths.
    /// Per joint and frame: drawings (pixels) and bone depths.
    type Tracks = (Vec<Vec<Option<DVec2>>>, Vec<Vec<Option<f64>>>);

    fn planted(skel: &Skeleton, n: usize) -> Tracks {
        let nj = skel.len();
        let mut rel = vec![vec![None; n]; nj];
        let mut z = vec![vec![None; n]; nj];
        let lt = skel.index_of("lthigh").unwrap();
        let lf = skel.index_of("lfoot").unwrap();
        for f in 0..n {
            let sway = DVec2::new(0.0, 3.0 * (f as f64 * 0.3).sin());
            for j in 0..nj {
                // The feet keep their place; the hips move, so relative to them the feet move.
                let base = match skel.joints[j].name.as_str() {
                    "hips" => DVec2::ZERO,
                    "lfoot" => DVec2::new(60.0, 200.0),
                    "rfoot" => DVec2::new(-60.0, 200.0),
                    _ => DVec2::new(0.0, 100.0),
                };
                rel[j][f] = Some(if j == 0 { base } else { base - sway });
                z[j][f] = Some(0.0);
            }
            // The thigh forward, the shin back as far: the foot stays put in depth.
            let a = 0.3 + 0.2 * (f as f64 * 0.2).sin();
            z[lt][f] = Some(a);
            z[lf][f] = Some(-a);
        }
        (rel, z)
    }

    /// No prior cost for any flip.
    fn free_prior(_: usize, _: usize, _: usize, _: &[Vec<Option<f64>>]) -> f64 {
        0.0
    }

    fn input<'a>(
        rel: &'a [Vec<Option<DVec2>>],
        z: &'a [Vec<Option<f64>>],
        free: &'a [Vec<bool>],
        prior: &'a PriorCost<'a>,
    ) -> HeldInput<'a> {
        HeldInput {
            rel,
            z,
            free,
            still_px: 2.0,
            min_frames: 6,
            need_per_frame: 0.01 * 0.01,
            prior,
        }
    }

    #[test]
    fn the_path_between_the_feet_runs_through_their_common_joint() {
        let s = legs();
        let ix = |n: &str| s.index_of(n).unwrap();
        let p = path(&s, ix("lfoot"), ix("rfoot"));
        assert_eq!(
            p,
            vec![
                (ix("lfoot"), 1.0),
                (ix("lthigh"), 1.0),
                (ix("rfoot"), -1.0),
                (ix("rthigh"), -1.0)
            ]
        );
    }

    #[test]
    fn a_steady_pair_of_planted_feet_asks_for_nothing() {
        let s = legs();
        let (rel, z) = planted(&s, 40);
        let free = vec![vec![true; 40]; s.len()];
        assert!(held_flips(&s, &input(&rel, &z, &free, &free_prior)).is_empty());
    }

    #[test]
    fn a_shin_read_the_wrong_way_while_the_feet_are_planted_is_turned() {
        let s = legs();
        let (rel, mut z) = planted(&s, 40);
        let lf = s.index_of("lfoot").unwrap();
        // The shin read forward over frames 10..25 (its own side there: a whole stretch).
        for v in z[lf][10..25].iter_mut().flatten() {
            *v = -*v;
        }
        let free = vec![vec![true; 40]; s.len()];
        let flips = held_flips(&s, &input(&rel, &z, &free, &free_prior));
        assert_eq!(
            flips,
            vec![Flip {
                joint: lf,
                start: 10,
                end: 25
            }]
        );
        // Not where the feet move apart.
        let mut moving = rel.clone();
        for (f, p) in moving[lf].iter_mut().enumerate() {
            *p = p.map(|v| v + DVec2::new(4.0 * f as f64, 0.0));
        }
        assert!(held_flips(&s, &input(&moving, &z, &free, &free_prior)).is_empty());
        // A stretch holding a bit the user set is turned, if at all, only after it, from where
        // the bone is nearest the picture plane.
        let mut fixed = free.clone();
        fixed[lf][12] = false;
        let nearest = (13..25)
            .min_by(|&a, &b| z[lf][a].unwrap().abs().total_cmp(&z[lf][b].unwrap().abs()))
            .unwrap();
        for f in held_flips(&s, &input(&rel, &z, &fixed, &free_prior)) {
            assert!(f.joint != lf || (f.start, f.end) == (nearest, 25), "{f:?}");
        }
        // Nor where the priors pay more for the flip than the contacts gain (a knee bent the
        // wrong way).
        let dear = |_: usize, _: usize, _: usize, _: &[Vec<Option<f64>>]| 1e3;
        assert!(held_flips(&s, &input(&rel, &z, &free, &dear)).is_empty());
    }

    /// The feet on one limb (an ankle and its toe) are one contact: the lowest.
    #[test]
    fn contacts_on_one_limb_pair_once() {
        let mut s = legs();
        let ix = |s: &Skeleton, n: &str| s.index_of(n).unwrap();
        s.contacts = vec![ix(&s, "lthigh"), ix(&s, "lfoot"), ix(&s, "rfoot")];
        assert_eq!(contact_pairs(&s), vec![(ix(&s, "lfoot"), ix(&s, "rfoot"))]);
    }
}
