//! The orthographic scale: from three points on a rigid part (eq. 6-11) and the bound from every
//! bone (Taylor 2000).
//!
//! In pixels per unit (ppu): a bone of length r cannot be drawn longer than r * ppu, so
//! ppu >= |Δuv| / r for every bone of every frame: a lower bound on ppu, reached by any bone that
//! lies parallel to the image plane.

use glam::DVec2;

use super::{FrameObs, Scales};
use crate::skeleton::Skeleton;

/// Candidate ppu values from three clicked points on a rigid part. `uv` are the pixels of the
/// triple (a, b, c), `r` the rest distances (a-b, b-c, c-a). With exact clicks the true scale is one
/// of the (usually two) candidates; with noisy clicks whose quadratic has no real root the vertex
/// (the least-violating value) is returned. Candidates are sorted, smallest ppu first.
pub fn scale_candidates_from_triple(uv: [DVec2; 3], r: [f64; 3]) -> Candidates {
    let a2 = (uv[0] - uv[1]).length_squared();
    let b2 = (uv[1] - uv[2]).length_squared();
    let c2 = (uv[2] - uv[0]).length_squared();
    let (r1, r2, r3) = (r[0] * r[0], r[1] * r[1], r[2] * r[2]);
    if !(a2.is_finite() && b2.is_finite() && c2.is_finite()) || r1 <= 0.0 || r2 <= 0.0 {
        return Candidates::default();
    }
    let k = r3 - r1 - r2;
    let m = a2 + b2 - c2;
    // (4AB - M^2) t^2 - (4(A r2^2 + B r1^2) + 2KM) t + (4 r1^2 r2^2 - K^2) = 0, t = s^2 = 1/ppu^2.
    let qa = 4.0 * a2 * b2 - m * m;
    let qb = -(4.0 * (a2 * r2 + b2 * r1) + 2.0 * k * m);
    let qc = 4.0 * r1 * r2 - k * k;
    let scale = (a2 * b2).sqrt().max(1e-300);
    // A triangle seen edge-on (qa ~ 0 relative to its size) gives no answer.
    if qa.abs() <= 1e-9 * scale * scale {
        return Candidates::default();
    }
    let disc = qb * qb - 4.0 * qa * qc;
    let ts = if disc >= 0.0 {
        let sq = disc.sqrt();
        // Numerically stable roots.
        let q = -0.5 * (qb + qb.signum() * sq);
        if q != 0.0 {
            [Some(q / qa), Some(qc / q)]
        } else {
            [Some(-qb / (2.0 * qa)), None]
        }
    } else {
        [Some(-qb / (2.0 * qa)), None]
    };
    let mut out = Candidates::default();
    for t in ts.into_iter().flatten() {
        let p = 1.0 / t.sqrt();
        if t.is_finite() && t > 0.0 && p.is_finite() {
            out.vals[out.len] = p;
            out.len += 1;
        }
    }
    if out.len == 2 {
        let [a, b] = out.vals;
        if b.total_cmp(&a).is_lt() {
            out.vals = [b, a];
        }
        let [a, b] = out.vals;
        if (a - b).abs() <= 1e-12 * b.abs() {
            out.len = 1;
        }
    }
    out
}

/// The ppu candidates of [`scale_candidates_from_triple`]: at most two, smallest first (a slice).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Candidates {
    vals: [f64; 2],
    len: usize,
}

impl std::ops::Deref for Candidates {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        &self.vals[..self.len]
    }
}

/// How much a candidate `ppu` of [`scale_candidates_from_triple`] on the clicks `uv` moves with
/// click noise: the variance of its relative error per unit variance of each click coordinate
/// (first order, the quadratic's root differentiated through its coefficients). Infinite where
/// the candidate is a double root or the vertex (no real root): the clicks do not fix it. A
/// small triangle, one nearly straight, or one seen nearly edge-on has a large variance.
pub fn candidate_variance(uv: [DVec2; 3], r: [f64; 3], ppu: f64) -> f64 {
    let (e_a, e_b, e_c) = (uv[0] - uv[1], uv[1] - uv[2], uv[2] - uv[0]);
    let (a2, b2, c2) = (
        e_a.length_squared(),
        e_b.length_squared(),
        e_c.length_squared(),
    );
    let (r1, r2, r3) = (r[0] * r[0], r[1] * r[1], r[2] * r[2]);
    let k = r3 - r1 - r2;
    let m = a2 + b2 - c2;
    let qa = 4.0 * a2 * b2 - m * m;
    let qb = -(4.0 * (a2 * r2 + b2 * r1) + 2.0 * k * m);
    let t = 1.0 / (ppu * ppu);
    // dt = -(dqa t^2 + dqb t) / (2 qa t + qb), the coefficients' partials by the drawn squared
    // sides a2, b2, c2.
    let slope = 2.0 * qa * t + qb;
    let steep = slope.abs() > 1e-9 * (2.0 * (qa * t).abs() + qb.abs());
    if !steep {
        return f64::INFINITY;
    }
    let dt = |dqa: f64, dqb: f64| -(dqa * t * t + dqb * t) / slope;
    let (da, db, dc) = (
        dt(4.0 * b2 - 2.0 * m, -(4.0 * r2 + 2.0 * k)),
        dt(4.0 * a2 - 2.0 * m, -(4.0 * r1 + 2.0 * k)),
        dt(2.0 * m, 2.0 * k),
    );
    // Each point's gradient through the two sides it is on (d|e|^2 = 2 e . de).
    let g = [
        2.0 * (da * e_a - dc * e_c),
        2.0 * (db * e_b - da * e_a),
        2.0 * (dc * e_c - db * e_b),
    ];
    // ppu = t^(-1/2): its relative change is half t's.
    let v = 0.25 * g.iter().map(|g| g.length_squared()).sum::<f64>() / (t * t);
    if v.is_finite() {
        v
    } else {
        f64::INFINITY
    }
}

/// The lower bound on the global ppu from one frame: max over clicked bones of |Δuv| / (r k),
/// k the bone's segment factor (so the bound is on the global scale). `None` if no bone with a
/// non-zero length has both ends clicked.
pub fn scale_bound(skeleton: &Skeleton, obs: &FrameObs, segment_factors: &[f64]) -> Option<f64> {
    let mut best: Option<f64> = None;
    for j in skeleton.bones() {
        if let Some(b) = bone_ratio(skeleton, obs, segment_factors, j) {
            best = Some(best.map_or(b, |x: f64| x.max(b)));
        }
    }
    best
}

/// |Δuv| / (r k) for one bone, when both its ends are clicked and it has a length.
pub fn bone_ratio(
    skeleton: &Skeleton,
    obs: &FrameObs,
    segment_factors: &[f64],
    joint: usize,
) -> Option<f64> {
    let p = skeleton.joints[joint].parent?;
    let a = obs.points.get(joint).copied().flatten()?;
    let b = obs.points.get(p).copied().flatten()?;
    let r = skeleton.bone_length(joint);
    let k = skeleton.joints[joint]
        .segment
        .and_then(|s| segment_factors.get(s).copied())
        .unwrap_or(1.0);
    if r <= 0.0 || k <= 0.0 {
        return None;
    }
    let v = (a - b).length() / (r * k);
    v.is_finite().then_some(v)
}

/// What the shot says about its scale.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ScaleEstimate {
    /// The estimate of the global ppu (none if nothing was clicked).
    pub pixels_per_unit: Option<f64>,
    /// The bound over the whole shot.
    pub bound: Option<f64>,
    /// Per frame: the bound from that frame.
    pub frame_bounds: Vec<Option<f64>>,
    /// Per frame: the three-point estimate (candidates chosen with the shot's bound), if any.
    pub frame_triples: Vec<Option<f64>>,
    /// Per segment: the estimated factor (1 where nothing says otherwise).
    pub segments: Vec<f64>,
}

/// The median (sorts `v`); `None` when empty.
pub(crate) fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// The weighted median of `(value, weight)` pairs (weights not negative): the value where the
/// weights below and above it balance, the mean of the two values either side when they
/// balance exactly between them (so equal weights give [`median`]). `None` when empty or the
/// weights sum to nothing.
pub(crate) fn weighted_median(v: &mut [(f64, f64)]) -> Option<f64> {
    let total: f64 = v.iter().map(|x| x.1).sum();
    if v.is_empty() || !(total > 0.0 && total.is_finite()) {
        return None;
    }
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let half = 0.5 * total;
    let mut below = 0.0;
    for (i, &(x, w)) in v.iter().enumerate() {
        below += w;
        if below > half * (1.0 + 1e-12) {
            return Some(x);
        }
        if below >= half * (1.0 - 1e-12) {
            // Balanced between this value and the next one with any weight.
            let next = v[i + 1..].iter().find(|y| y.1 > 0.0).map_or(x, |y| y.0);
            return Some(0.5 * (x + next));
        }
    }
    v.last().map(|x| x.0)
}

/// Picks one candidate: those not below `bound` (with a tolerance for noise), the one closest to
/// it; else the largest.
pub fn choose_candidate(cands: &[f64], bound: Option<f64>, tol: f64) -> Option<f64> {
    match bound {
        Some(b) => cands
            .iter()
            .copied()
            .filter(|&c| c >= b * (1.0 - tol))
            .min_by(|x, y| (x - b).abs().total_cmp(&(y - b).abs()))
            .or_else(|| cands.iter().copied().reduce(f64::max)),
        None => cands.iter().copied().reduce(f64::max),
    }
}

/// A group of bones that share one scale: 0 the global scale's (no segment), `i + 1` segment i's.
pub(crate) fn group_index(segment: Option<usize>) -> usize {
    segment.map_or(0, |s| s + 1)
}

/// The group a rigid triple measures: that of its two bones (from its first point), `None` when
/// they are in different groups.
pub(crate) fn triple_group(skeleton: &Skeleton, t: [usize; 3]) -> Option<usize> {
    let seg = skeleton.joints[t[1]].segment;
    (skeleton.joints[t[2]].segment == seg).then(|| group_index(seg))
}

/// How many bones of non-zero length group `g` has.
pub(crate) fn group_bones(skeleton: &Skeleton, g: usize) -> usize {
    skeleton
        .bones()
        .filter(|&j| {
            skeleton.joints[j].parent.is_some()
                && group_index(skeleton.joints[j].segment) == g
                && skeleton.bone_length(j) > 0.0
        })
        .count()
}

/// What one group of bones ([`group_index`]) says of its scale (pixels per unit times its factor).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct GroupScale {
    /// Its rigid triples' candidates, each with its weight.
    pub cands: Vec<(f64, f64)>,
    /// Their weighted median.
    pub triples: Option<f64>,
    /// The longest any of its bones is drawn, over its length (a lower bound).
    pub bound: Option<f64>,
    /// Its bones.
    pub bones: usize,
}

impl GroupScale {
    /// A group with these candidates, bound and bones.
    pub(crate) fn new(mut cands: Vec<(f64, f64)>, bound: Option<f64>, bones: usize) -> GroupScale {
        let triples = weighted_median(&mut cands);
        GroupScale {
            cands,
            triples,
            bound,
            bones,
        }
    }
}

/// The global scale from the groups' triples, and the bound it cannot be below: the weighted
/// median of the candidates of the global scale's own triples and of the segments the user gave
/// a factor (`user_segments`, each measured through it); else, with every bone in a segment whose
/// factor is left to the estimate, of the segments' whose estimate is within 3 % of the median of
/// the segments' (weighed by their bones): a head drawn larger than the model's is then that
/// segment's factor, not the whole figure's scale. The bound is `None` without such bones.
pub(crate) fn global_from_groups(
    groups: &[GroupScale],
    user_segments: &[Option<f64>],
) -> (Option<f64>, Option<f64>) {
    let user = |g: usize| -> Option<f64> {
        if g == 0 {
            return Some(1.0);
        }
        user_segments
            .get(g - 1)
            .copied()
            .flatten()
            .filter(|k| k.is_finite() && *k > 0.0)
    };
    let mut direct = Vec::new();
    let mut floor: Option<f64> = None;
    for (g, gs) in groups.iter().enumerate() {
        let Some(k) = user(g) else {
            continue;
        };
        direct.extend(gs.cands.iter().map(|&(c, w)| (c / k, w)));
        if let Some(b) = gs.bound {
            floor = Some(floor.map_or(b / k, |f| f.max(b / k)));
        }
    }
    if !direct.is_empty() {
        return (weighted_median(&mut direct), floor);
    }
    let mut each: Vec<(f64, f64)> = groups
        .iter()
        .filter_map(|g| Some((g.triples?, g.bones as f64)))
        .collect();
    let Some(typical) = weighted_median(&mut each) else {
        return (None, floor);
    };
    let mut pool: Vec<(f64, f64)> = groups
        .iter()
        .filter(|g| g.triples.is_some_and(|t| (t / typical - 1.0).abs() <= 0.03))
        .flat_map(|g| g.cands.iter().copied())
        .collect();
    (weighted_median(&mut pool).or(Some(typical)), floor)
}

/// A segment's factor at the global scale `ppu` from what its group says, within `tol` of 1 taken
/// as drawn to scale: its bound (a lower bound) raises it above 1; its triples set it below 1
/// (and, for exact clicks, `either_way`, above it too) only where its bound agrees with them
/// within 5 % (the segment is seen at that size somewhere). Triples that say otherwise are left
/// out: a drawing need not keep a triangle rigid (a pelvis retargeted from another skeleton's
/// hips), and one such triangle is all a segment often has.
pub(crate) fn segment_factor(g: &GroupScale, ppu: f64, tol: f64, either_way: bool) -> f64 {
    let b = g.bound.map(|b| b / ppu);
    let off = |k: f64| (k - 1.0).abs() > tol;
    match (g.triples.map(|t| t / ppu), b) {
        (Some(t), Some(b))
            if (b - t).abs() <= 0.05 * t && off(t.max(b)) && (either_way || t < 1.0) =>
        {
            t.max(b)
        }
        (_, Some(b)) if b > 1.0 + tol => b,
        _ => 1.0,
    }
}

/// Estimates the global scale and the segment factors from a whole shot: the three-point rule on
/// every rigid triple of every frame, each root chosen with its group's bound, then the median
/// per group ([`global_from_groups`]: the segments the user gave a factor, `user_segments`, are
/// measured through it); without triples, the bound itself. A segment's factor is raised above
/// 1 when its bones are drawn longer than the global scale allows, and follows its triples where
/// its bound agrees with them ([`segment_factor`]).
pub fn estimate_scales(
    skeleton: &Skeleton,
    frames: &[FrameObs],
    user_segments: &[Option<f64>],
) -> ScaleEstimate {
    // Each bone's drawn length over its length ([`bone_ratio`] at segment factors of 1), once
    // per frame: the frame's bound, and the longest of each segment's bones.
    let bones: Vec<(usize, usize, f64)> = skeleton
        .bones()
        .filter_map(|j| {
            let p = skeleton.joints[j].parent?;
            let r = skeleton.bone_length(j);
            (r > 0.0).then_some((j, p, r))
        })
        .collect();
    let mut ratio: Vec<Option<f64>> = vec![None; skeleton.len()];
    // Per group ([`group_index`]): the longest any of its bones is drawn.
    let mut group_worst: Vec<Option<f64>> = vec![None; skeleton.segments.len() + 1];
    let frame_bounds: Vec<Option<f64>> = frames
        .iter()
        .map(|f| {
            let mut best: Option<f64> = None;
            for &(j, p, r) in &bones {
                let (Some(Some(a)), Some(Some(b))) = (f.points.get(j), f.points.get(p)) else {
                    ratio[j] = None;
                    continue;
                };
                let v = (*a - *b).length() / r;
                ratio[j] = v.is_finite().then_some(v);
                if let Some(v) = ratio[j] {
                    best = Some(best.map_or(v, |x: f64| x.max(v)));
                }
            }
            for &(j, _, _) in &bones {
                if let Some(v) = ratio[j] {
                    let worst = &mut group_worst[group_index(skeleton.joints[j].segment)];
                    *worst = Some(worst.map_or(v, |w: f64| w.max(v)));
                }
            }
            best
        })
        .collect();
    let bound = frame_bounds.iter().flatten().copied().reduce(f64::max);
    let triples = skeleton.all_rigid_triples();
    let lengths: Vec<[f64; 3]> = triples
        .iter()
        .map(|&t| skeleton.triple_lengths(t))
        .collect();
    let ng = group_worst.len();
    let mut frame_triples = Vec::with_capacity(frames.len());
    // Per group, each frame's median.
    let mut all: Vec<Vec<f64>> = vec![Vec::new(); ng];
    let mut mine: Vec<Vec<f64>> = vec![Vec::new(); ng];
    let mut frame = Vec::new();
    let grouped: Vec<([usize; 3], [f64; 3], usize)> = triples
        .iter()
        .zip(&lengths)
        .filter_map(|(&t, &r)| Some((t, r, triple_group(skeleton, t)?)))
        .collect();
    for f in frames {
        frame.clear();
        for m in &mut mine {
            m.clear();
        }
        for &(t, r, g) in &grouped {
            let pts = [f.points[t[0]], f.points[t[1]], f.points[t[2]]];
            let (Some(a), Some(b), Some(c)) = (pts[0], pts[1], pts[2]) else {
                continue;
            };
            let cands = scale_candidates_from_triple([a, b, c], r);
            let shot = choose_candidate(&cands, bound, 0.02);
            if let Some(c) = shot {
                frame.push(c);
            }
            // (Without segments the group's bound is the shot's.)
            let own = if group_worst[g] == bound {
                shot
            } else {
                choose_candidate(&cands, group_worst[g], 0.02)
            };
            if let Some(c) = own {
                mine[g].push(c);
            }
        }
        for (m, a) in mine.iter_mut().zip(&mut all) {
            if let Some(m) = median(m) {
                a.push(m);
            }
        }
        frame_triples.push(median(&mut frame));
    }
    let groups: Vec<GroupScale> = all
        .iter()
        .enumerate()
        .map(|(g, a)| {
            let each = a.iter().map(|&m| (m, 1.0)).collect();
            GroupScale::new(each, group_worst[g], group_bones(skeleton, g))
        })
        .collect();
    let (from_triples, floor) = global_from_groups(&groups, user_segments);
    let pixels_per_unit = match (from_triples, floor) {
        // The bound is a hard floor for exact clicks; a triple estimate below it is noise.
        (Some(t), Some(b)) => Some(t.max(b)),
        (t, b) => t.or(b).or(bound),
    }
    // Bones all drawn with zero length say nothing about the scale.
    .filter(|p| p.is_finite() && *p > 0.0);
    let mut segments = vec![1.0; skeleton.segments.len()];
    if let Some(ppu) = pixels_per_unit {
        for (k, g) in segments.iter_mut().zip(&groups[1..]) {
            // Drawn to scale within the rounding of the clicks.
            *k = segment_factor(g, ppu, 1e-6, true);
        }
    }
    ScaleEstimate {
        pixels_per_unit,
        bound,
        frame_bounds,
        frame_triples,
        segments,
    }
}

impl ScaleEstimate {
    /// The scales to solve with: the user's values where given, else the estimate. `None` when
    /// there is no global scale, or it is not a positive number.
    pub fn scales(&self, user_ppu: Option<f64>, user_segments: &[Option<f64>]) -> Option<Scales> {
        let ppu = user_ppu
            .or(self.pixels_per_unit)
            .filter(|p| p.is_finite() && *p > 0.0)?;
        let segments = self
            .segments
            .iter()
            .enumerate()
            .map(|(i, &e)| user_segments.get(i).copied().flatten().unwrap_or(e))
            .collect();
        Some(Scales {
            pixels_per_unit: ppu,
            segments,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn a_weighted_median_with_equal_weights_is_the_median_and_weight_pulls_it() {
        for n in 1..8 {
            let vals: Vec<f64> = (0..n).map(|i| ((i * 7) % n) as f64 * 1.5 - 2.0).collect();
            let mut plain = vals.clone();
            let mut weighted: Vec<(f64, f64)> = vals.iter().map(|&v| (v, 2.0)).collect();
            assert_eq!(weighted_median(&mut weighted), median(&mut plain), "{n}");
        }
        // Ten light values below one heavy one: the heavy one wins.
        let mut v: Vec<(f64, f64)> = (0..10).map(|i| (i as f64, 0.1)).collect();
        v.push((50.0, 1.5));
        assert_eq!(weighted_median(&mut v), Some(50.0));
        assert_eq!(weighted_median(&mut []), None);
        assert_eq!(weighted_median(&mut [(1.0, 0.0)]), None);
        // A value with no weight does not count: the weights balance between 1 and 3.
        assert_eq!(
            weighted_median(&mut [(1.0, 1.0), (2.5, 0.0), (3.0, 1.0)]),
            Some(2.0)
        );
    }

    #[test]
    fn triple_recovers_the_scale_of_a_tilted_triangle() {
        let p = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(0.3, 0.5, 0.4),
            DVec3::new(-0.2, 0.9, -0.3),
        ];
        let ppu = 37.5;
        let uv = p.map(|q| DVec2::new(q.x * ppu + 100.0, -q.y * ppu + 200.0));
        let r = [
            p[0].distance(p[1]),
            p[1].distance(p[2]),
            p[2].distance(p[0]),
        ];
        let c = scale_candidates_from_triple(uv, r);
        assert!(
            c.iter().any(|&x| (x - ppu).abs() < 1e-6 * ppu),
            "{c:?} should contain {ppu}"
        );
    }
}
