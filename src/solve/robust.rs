//! The scale from a whole shot with noisy clicks, and whether the clicks are exact.
//!
//! With exact clicks the bound over all bones and frames (a bone lying in the picture plane is
//! drawn at its full length) and the three-point rule are exact. With click noise the plain bound
//! is a maximum of noisy values and comes out far too large (20-60 % at 1-2 px on a 500 px
//! figure): here each bone's drawn length is first smoothed over time, its largest value is
//! corrected for the noise left after smoothing, and only bones long enough on screen for that
//! noise to be small take part. The rigid triples' candidates are then chosen against this bound.

use glam::DVec2;

use super::scale::{
    candidate_variance, choose_candidate, median, scale_candidates_from_triple, triple_group,
};
use super::smooth::smooth_pair;
use super::temporal::{strength, variance_ratio, Motion};
use super::{FrameObs, Scales};
use crate::skeleton::Skeleton;

fn click(obs: &FrameObs, j: usize) -> Option<DVec2> {
    obs.points
        .get(j)
        .copied()
        .flatten()
        .filter(|p| p.is_finite())
}

/// How many standard deviations of the remaining noise the largest smoothed length is lowered by
/// (the largest of many noisy values overshoots by more than two: on the accuracy benchmark at
/// 1 px, 10 seeds x 12 runs, the worst scale error is 1.30 % with 2, 0.94 % with 3, 1.06 % with
/// 3.5; the mean +0.25 %, +0.13 %, +0.07 %).
const EDGE_SIGMAS: f64 = 3.0;
/// Bones whose remaining noise exceeds this fraction of their longest drawn length are left out
/// (when any bone is below it).
const MAX_REL_NOISE: f64 = 0.005;

/// A lower bound on the global ppu from a whole shot whose clicks (already smoothed over time)
/// keep a noise of `sigma_px` (pixels per coordinate), robust to that noise; `bones` limits the
/// bones used (`None`: all). Equal to the plain bound when `sigma_px` is 0.
pub fn robust_bound(
    skeleton: &Skeleton,
    frames: &[FrameObs],
    sigma_px: f64,
    bones: Option<&[usize]>,
) -> Option<f64> {
    let per = bone_bounds(skeleton, frames, sigma_px);
    combine(&per, bones)
}

/// The robust bound from per-bone values ([`bone_bounds`]) over `bones` (`None`: all).
pub fn combine(per: &[Option<(f64, bool)>], bones: Option<&[usize]>) -> Option<f64> {
    let pick = |j: usize| per.get(j).copied().flatten();
    let list: Vec<(f64, bool)> = match bones {
        Some(b) => b.iter().filter_map(|&j| pick(j)).collect(),
        None => (0..per.len()).filter_map(pick).collect(),
    };
    let good = list.iter().filter(|x| x.1).map(|x| x.0).reduce(f64::max);
    good.or_else(|| list.iter().map(|x| x.0).reduce(f64::max))
}

/// Per joint, the robust bound of the bone ending there and whether the bone is long enough on
/// screen for it to be trusted (`None`: root, zero length, never drawn).
pub fn bone_bounds(
    skeleton: &Skeleton,
    frames: &[FrameObs],
    sigma_px: f64,
) -> Vec<Option<(f64, bool)>> {
    let mut out = vec![None; skeleton.len()];
    for j in skeleton.bones() {
        let Some(p) = skeleton.joints[j].parent else {
            continue;
        };
        let drawn = |f: usize| Some(click(&frames[f], j)? - click(&frames[f], p)?);
        out[j] = bone_bound(skeleton, j, frames.len(), drawn, sigma_px);
    }
    out
}

/// The value of [`bone_bounds`] for the bone ending at joint `j`, drawn `drawn(f)` (pixels) at
/// frame f of `nf`.
pub(crate) fn bone_bound(
    skeleton: &Skeleton,
    j: usize,
    nf: usize,
    drawn: impl Fn(usize) -> Option<DVec2>,
    sigma_px: f64,
) -> Option<(f64, bool)> {
    let nv = 2.0 * sigma_px * sigma_px;
    let r = skeleton.bone_length(j);
    if r <= 0.0 {
        return None;
    }
    // Each frame's drawing once.
    let drawn: Vec<Option<DVec2>> = (0..nf).map(drawn).collect();
    let drawn = |f: usize| drawn[f];
    let mut f = 0;
    let (mut best, mut best_noise) = (0.0f64, 0.0f64);
    while f < nf {
        if drawn(f).is_none() {
            f += 1;
            continue;
        }
        let s = f;
        while f < nf && drawn(f).is_some() {
            f += 1;
        }
        // Smoothed once more per bone: what is left of the noise at a bone's longest drawing
        // is what biases the bound.
        let mut xs: Vec<f64> = (s..f).map(|k| drawn(k).unwrap().x).collect();
        let mut ys: Vec<f64> = (s..f).map(|k| drawn(k).unwrap().y).collect();
        let lam = strength(&xs, &ys, nv, 1.0, Motion::Scale);
        if lam > 0.0 {
            smooth_pair(&mut xs, &mut ys, lam);
        }
        let rest = (nv * variance_ratio(lam)).sqrt();
        for k in 0..f - s {
            let l = (xs[k] * xs[k] + ys[k] * ys[k]).sqrt();
            if l - EDGE_SIGMAS * rest > best - EDGE_SIGMAS * best_noise {
                best = l;
                best_noise = rest;
            }
        }
    }
    if best <= 0.0 {
        return None;
    }
    let v = (best - EDGE_SIGMAS * best_noise).max(0.0) / r;
    Some((v, best_noise <= MAX_REL_NOISE * best))
}

/// Per group of bones ([`super::scale::group_index`]), over frames and its rigid triples
/// ([`triple_group`]), the three-point estimates on the clicks `click(f, j)` (frame f of `nf`,
/// joint j), each chosen against the group's bound (`bounds[g]`) and weighed by the inverse of
/// its variance under click noise ([`candidate_variance`]): a small triangle (the fingers of a
/// hand, a few pixels a side), one nearly straight (a neck beside the collar bones' common point)
/// or one seen nearly edge-on says little, and one frame's such candidates would outvote the
/// pelvis and chest in a plain median ([`super::scale::weighted_median`] of them is the estimate).
pub(crate) fn triple_candidates_of(
    skeleton: &Skeleton,
    nf: usize,
    click: impl Fn(usize, usize) -> Option<DVec2>,
    bounds: &[Option<f64>],
) -> Vec<Vec<(f64, f64)>> {
    let triples: Vec<([usize; 3], [f64; 3], usize)> = skeleton
        .all_rigid_triples()
        .into_iter()
        .filter_map(|t| Some((t, skeleton.triple_lengths(t), triple_group(skeleton, t)?)))
        .collect();
    let mut all = vec![Vec::new(); bounds.len()];
    for f in 0..nf {
        for &(t, sides, g) in &triples {
            let (Some(a), Some(b), Some(c)) = (click(f, t[0]), click(f, t[1]), click(f, t[2]))
            else {
                continue;
            };
            let cands = scale_candidates_from_triple([a, b, c], sides);
            if let Some(ppu) = choose_candidate(&cands, bounds.get(g).copied().flatten(), 0.02) {
                let var = candidate_variance([a, b, c], sides, ppu);
                if var > 0.0 && var.is_finite() {
                    all[g].push((ppu, 1.0 / var));
                }
            }
        }
    }
    all
}

/// Whether clicks are exact at some scales, and whether they show any rigid triple
/// ([`exactness`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Exactness {
    /// No rigid triple is clicked whole in any frame.
    pub no_triples: bool,
    pub exact: bool,
}

/// How far the clicks are from a rigid skeleton at these scales, against `limit`: exact when the
/// median over rigid triples and frames of the misfit of the third side once the depths of the
/// first two follow from their lengths (relative to the triple's size; 0 for exact clicks) is
/// below `limit` and, with `user_scale` (a scale the user gave) or no triple clicked, no drawn
/// bone is longer than its length by more than a millionth of it (no triple and no user scale:
/// never exact). Noisy clicks are told as soon as more than half of every triple's frames are
/// off by `limit` or more (the median is then too, whatever the rest), the bones' lengths only
/// read where they decide.
pub fn exactness(
    skeleton: &Skeleton,
    frames: &[FrameObs],
    scales: &Scales,
    limit: f64,
    user_scale: bool,
) -> Exactness {
    let rest = skeleton.rest_positions();
    let triples: Vec<([usize; 3], [f64; 3], f64, f64)> = skeleton
        .all_rigid_triples()
        .into_iter()
        .filter_map(|t| {
            let seg = skeleton.joints[t[1]].segment;
            if skeleton.joints[t[2]].segment != seg {
                return None;
            }
            let ppu = scales.bone_ppu(skeleton, t[1]);
            if !(ppu.is_finite() && ppu > 0.0) {
                return None;
            }
            let r1 = rest[t[0]].distance_squared(rest[t[1]]);
            let r2 = rest[t[1]].distance_squared(rest[t[2]]);
            let r3 = rest[t[2]].distance_squared(rest[t[0]]);
            let size = r1.max(r2).max(r3);
            (size > 0.0).then_some((t, [r1, r2, r3], size, ppu))
        })
        .collect();
    let most = triples.len() * frames.len();
    let mut res = Vec::new();
    let mut off = 0usize;
    for (t, [r1, r2, r3], size, ppu) in triples {
        for f in frames {
            let (Some(a), Some(b), Some(c)) = (click(f, t[0]), click(f, t[1]), click(f, t[2]))
            else {
                continue;
            };
            let a2 = (a - b).length_squared() / (ppu * ppu);
            let b2 = (b - c).length_squared() / (ppu * ppu);
            let c2 = (c - a).length_squared() / (ppu * ppu);
            let z1 = (r1 - a2).max(0.0).sqrt();
            let z2 = (r2 - b2).max(0.0).sqrt();
            let want = r3 - c2;
            let over = (a2 - r1).max(0.0) + (b2 - r2).max(0.0) + (-want).max(0.0);
            let e = ((z1 + z2).powi(2) - want)
                .abs()
                .min(((z1 - z2).powi(2) - want).abs())
                + over;
            let e = e / size;
            // At or above the limit in the order the median sorts them by.
            if e.total_cmp(&limit).is_ge() {
                off += 1;
                if 2 * off > most {
                    return Exactness {
                        no_triples: false,
                        exact: false,
                    };
                }
            }
            res.push(e);
        }
    }
    let lengths_kept = || {
        let mut excess: f64 = 0.0;
        for f in frames {
            for j in skeleton.bones() {
                let p = skeleton.joints[j].parent.unwrap_or(0);
                let (Some(a), Some(b)) = (click(f, j), click(f, p)) else {
                    continue;
                };
                let r = skeleton.bone_length(j) * scales.bone_ppu(skeleton, j);
                if r > 0.0 {
                    excess = excess.max((a - b).length() / r - 1.0);
                }
            }
        }
        excess < 1e-6
    };
    let tri = median(&mut res);
    Exactness {
        no_triples: tri.is_none(),
        exact: match tri {
            Some(t) => t < limit && (!user_scale || lengths_kept()),
            None => user_scale && lengths_kept(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::scale::weighted_median;
    use crate::synth::Rng;
    use glam::{DQuat, DVec3};

    /// Clicks of the rest pose turned at random (draws from `seed`) and drawn at `ppu`, with
    /// `noise` px in the frames `noisy(f)` says.
    fn turned_clicks(
        skel: &Skeleton,
        (n, seed): (usize, u64),
        ppu: f64,
        noise: f64,
        noisy: impl Fn(usize) -> bool,
    ) -> Vec<FrameObs> {
        let mut rng = Rng::new(seed);
        let rest = skel.rest_positions();
        (0..n)
            .map(|f| {
                let q = DQuat::from_euler(
                    glam::EulerRot::YXZ,
                    rng.uniform() * std::f64::consts::TAU,
                    rng.uniform() - 0.5,
                    rng.uniform() - 0.5,
                );
                let s = if noisy(f) { noise } else { 0.0 };
                let points = rest
                    .iter()
                    .map(|&p| {
                        let w = q * p * ppu;
                        Some(DVec2::new(w.x + s * rng.gauss(), -w.y + s * rng.gauss()))
                    })
                    .collect();
                FrameObs {
                    points,
                    depth: vec![None; skel.len()],
                }
            })
            .collect()
    }

    /// A pelvis of three short bones (0.5 long, at right angles: rigid triangles) from the root,
    /// and the joints of `above` (name, parent, offset).
    fn pelvis(name: &str, above: &[(&str, &str, DVec3)]) -> Skeleton {
        let v = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
        let tree: Vec<(String, Option<String>, DVec3)> = [
            ("root", None, v(0.0, 0.0, 0.0)),
            ("a", Some("root"), v(0.5, 0.0, 0.0)),
            ("b", Some("root"), v(0.0, 0.0, 0.5)),
            ("s", Some("root"), v(0.0, 0.5, 0.0)),
        ]
        .into_iter()
        .chain(above.iter().map(|&(n, p, o)| (n, Some(p), o)))
        .map(|(n, p, o)| (n.to_string(), p.map(str::to_string), o))
        .collect();
        Skeleton::from_tree(name, &tree).unwrap()
    }

    /// Exact clicks are told from noisy ones by the median of the triples' misfits, however the
    /// noisy frames are placed (the check stops once more than half of them are off), and
    /// without triples by the bones' lengths at a user's scale.
    #[test]
    fn exact_clicks_are_those_whose_triples_keep_their_shape_in_most_frames() {
        let v = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
        let skel = pelvis("pelvis", &[]);
        let ppu = 100.0;
        let scales = Scales::uniform(ppu, &skel);
        let check = |frames: &[FrameObs], user| exactness(&skel, frames, &scales, 1e-6, user);
        let exact = Exactness {
            no_triples: false,
            exact: true,
        };
        let noisy = Exactness {
            no_triples: false,
            exact: false,
        };
        for user in [false, true] {
            assert_eq!(
                check(&turned_clicks(&skel, (100, 5), ppu, 1.0, |_| false), user),
                exact
            );
            // Off in 40 of 100 frames: the first 40, the last 40, every other of the first 80 (at a
            // user's scale their bones are drawn too long for exact clicks, though).
            for off in [|f| f < 40, |f| f >= 60, |f| f < 80 && f % 2 == 0] as [fn(usize) -> bool; 3]
            {
                assert_eq!(
                    check(&turned_clicks(&skel, (100, 5), ppu, 1.0, off), user),
                    if user { noisy } else { exact }
                );
            }
            for off in [|f| f < 60, |f| f >= 40, |f| f % 5 != 0] as [fn(usize) -> bool; 3] {
                assert_eq!(
                    check(&turned_clicks(&skel, (100, 5), ppu, 1.0, off), user),
                    noisy
                );
            }
        }
        // A chain has no triple: exact only at a user's scale, with no bone drawn too long.
        let tree = [
            ("root", None, v(0.0, 0.0, 0.0)),
            ("a", Some("root"), v(0.0, 0.5, 0.0)),
            ("b", Some("a"), v(0.0, 0.5, 0.0)),
        ]
        .map(|(n, p, o)| (n.to_string(), p.map(str::to_string), o));
        let chain = Skeleton::from_tree("chain", &tree).unwrap();
        let frames = turned_clicks(&chain, (50, 5), ppu, 1.0, |_| false);
        let scales = Scales::uniform(ppu, &chain);
        let at = |scales: &Scales, user| exactness(&chain, &frames, scales, 1e-6, user);
        let told = |exact| Exactness {
            no_triples: true,
            exact,
        };
        assert_eq!(at(&scales, true), told(true));
        assert_eq!(at(&scales, false), told(false));
        // Drawn 1 % longer than the scale says.
        assert_eq!(at(&Scales::uniform(ppu / 1.01, &chain), true), told(false));
    }

    /// A pelvis of three short bones (triangles 0.5 a side) and, above it, a joint with two
    /// children nearly in line (a triangle 1 and 2 long, 0.6 degrees from straight): by its size
    /// it would carry most of each frame's weight, but its three-point candidate swings with
    /// every click's noise.
    #[test]
    fn a_nearly_straight_triangle_does_not_outvote_the_pelvis() {
        let skel = pelvis(
            "fan",
            &[
                ("c", "s", DVec3::new(0.0, 1.0, 0.0)),
                ("d", "s", DVec3::new(0.02, 2.0, 0.0)),
            ],
        );
        let ppu = 100.0;
        let frames = turned_clicks(&skel, (200, 3), ppu, 0.5, |_| true);
        let click = |f: usize, j: usize| frames[f].points[j];
        let mut cands = triple_candidates_of(&skel, frames.len(), click, &[Some(ppu)]).remove(0);
        let est = weighted_median(&mut cands).unwrap();
        assert!((est / ppu - 1.0).abs() < 0.003, "{est} against {ppu}");
    }
}
