//! The default whole-shot solve every front end uses (CLI, sessions, exports, the terminal UI):
//! scales estimated where the user gave none, bits chosen where the user gave none, root depth by
//! plan.

use std::sync::OnceLock;

use glam::DVec2;

use super::holds::{expand, held_runs, merge, merge_times};
use super::par::{join, run_graph};
use super::robust::{bone_bound, combine, exactness, triple_candidates_of};
use super::root::RootPlan;
use super::scale::{
    estimate_scales, global_from_groups, group_bones, segment_factor, GroupScale, ScaleEstimate,
};
use super::shot::{ShotInput, ShotSolution};
use super::slips::{find_slips, without};
use super::temporal::{
    root_track, shot_noise, smoothed_click, smoothed_noise, smoothed_track_each, smoothed_tracks,
    solve_shot_beside, solve_shot_with_tracks, Motion, TemporalParams, Tracks, SCALE_XY_GAIN,
};
use super::{FrameObs, Scales};
use crate::skeleton::Skeleton;

/// What the user chose; everything else is estimated.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SolveOptions {
    /// Global pixels per unit, when known.
    pub pixels_per_unit: Option<f64>,
    /// Per segment, the user's factor (overrides the estimate).
    pub segment_scales: Vec<Option<f64>>,
    pub root: RootPlan,
    /// Smoothing strength: the click noise to assume, in pixels (standard deviation). `None`:
    /// estimated from the shot; `Some(0.0)`: the paper's per-frame answer.
    pub smoothing: Option<f64>,
    /// Also work out how sure each proposed near/far bit is ([`ShotSolution::doubt`]; about
    /// 0.4 ms more on 1000 frames of 31 joints, `benches/solver.rs`).
    pub doubts: bool,
}

/// A solved shot with the scales it used and what the shot said about them.
#[derive(Debug, Clone, PartialEq)]
pub struct Solved {
    pub solution: ShotSolution,
    pub scales: Scales,
    pub estimate: ScaleEstimate,
    /// The smoothing strength used: the click noise assumed, pixels (the user's, else estimated).
    pub smoothing: f64,
    /// The clicks taken for slips and left out of the solve, bridged from the frames beside
    /// them ([`super::slips`]), as (frame, joint) in frame order; the pose there is still given.
    pub slips: Vec<(usize, usize)>,
}

/// Below this median triple misfit (relative) the clicks are taken as exact.
const EXACT_MISFIT: f64 = 1e-6;
/// Without triples or a user scale to check the clicks against, an estimated click noise below
/// this (pixels) is taken as the motion's own fine detail, not noise.
const NOISE_DEAD_ZONE_PX: f64 = 0.35;

/// Solves a shot. `None` when no scale can be had (nothing clicked and none given).
///
/// The defaults: the click noise is estimated from the shot (0 when the clicks fit the rigid
/// skeleton exactly), the scale is estimated robustly to that noise, near/far bits the user did
/// not give are inferred over time, and the 3D pose is the temporal estimate of
/// [`super::solve_shot_temporal`] (the per-frame answer when the noise is 0). A user's scale, segment
/// factors, bits and smoothing strength always win.
///
/// A joint left unclicked for a few frames ([`BRIDGE_FRAMES`] at most) between clicks is
/// bridged for the solve ([`bridge_gaps`]): the near/far inference and the smoothing follow the
/// bone through the gap, where a broken track would start again with no memory of its side.
/// The answer still gives no position there for the joint nor the joints below it.
pub fn solve_observations(
    skeleton: &Skeleton,
    frames: &[FrameObs],
    times: &[f64],
    options: &SolveOptions,
) -> Option<Solved> {
    let Some((bridged, filled)) = bridge_gaps(skeleton, frames) else {
        return solve_clicks(skeleton, frames, frames, times, options, true);
    };
    let mut solved = solve_clicks(skeleton, &bridged, frames, times, options, true)?;
    let solution = &mut solved.solution;
    for (f, row) in filled.iter().enumerate() {
        let Some(pose) = solution.poses.get_mut(f).filter(|_| row.contains(&true)) else {
            continue;
        };
        // A joint bridged here, or below one, has no position (as when nothing bridged it);
        // parents come before their children.
        let mut gone = row.clone();
        for j in 1..gone.len() {
            if let Some(p) = skeleton.joints[j].parent {
                gone[j] |= gone[p];
            }
        }
        for (j, p) in pose.joints.iter_mut().enumerate() {
            if gone[j] {
                *p = None;
            }
        }
        pose.clamped
            .retain(|c| !gone.get(c.joint).copied().unwrap_or(false));
        if let Some(doubt) = solution.doubt.get_mut(f) {
            for (j, d) in doubt.iter_mut().enumerate() {
                if row[j] {
                    *d = f64::INFINITY;
                }
            }
        }
    }
    Some(solved)
}

/// Longest gap in a joint's clicks (frames) that [`bridge_gaps`] bridges: a quarter of a second
/// at 24 frames a second. Longer, the joint is taken as hidden.
pub const BRIDGE_FRAMES: usize = 6;

/// The clicks with every gap of at most [`BRIDGE_FRAMES`] frames in a joint's clicks, between
/// two frames where it is clicked, filled in on the straight line between them (the root's
/// clicks as they are on screen, every other joint's relative to the root), and per frame and
/// joint whether it was filled. `None` when there is no such gap. A joint whose click is not a
/// number is not a gap.
pub fn bridge_gaps(
    skeleton: &Skeleton,
    frames: &[FrameObs],
) -> Option<(Vec<FrameObs>, Vec<Vec<bool>>)> {
    let (nf, nj) = (frames.len(), skeleton.len());
    // A gap is a joint left out of a frame: none, nothing to bridge (one cheap pass).
    if frames
        .iter()
        .all(|o| o.points.len() >= nj && o.points[..nj].iter().all(Option::is_some))
    {
        return None;
    }
    let mut out: Option<(Vec<FrameObs>, Vec<Vec<bool>>)> = None;
    for j in 0..nj {
        let clicked = |obs: &[FrameObs], f: usize, k: usize| {
            obs[f]
                .points
                .get(k)
                .copied()
                .flatten()
                .filter(|p| p.is_finite())
        };
        let at = |obs: &[FrameObs], f: usize| {
            let p = clicked(obs, f, j)?;
            if j == 0 {
                Some(p)
            } else {
                Some(p - clicked(obs, f, 0)?)
            }
        };
        let mut last: Option<(usize, DVec2)> = None;
        for f in 0..nf {
            let obs = out.as_ref().map_or(frames, |o| o.0.as_slice());
            let Some(here) = at(obs, f) else {
                continue;
            };
            if let Some((a, from)) = last.filter(|&(a, _)| f > a + 1 && f - a - 1 <= BRIDGE_FRAMES)
            {
                let gap = a + 1..f;
                let fillable = gap.clone().all(|g| {
                    matches!(obs[g].points.get(j), Some(None))
                        && (j == 0 || clicked(obs, g, 0).is_some())
                });
                if fillable {
                    let (filled_frames, filled) =
                        out.get_or_insert_with(|| (frames.to_vec(), vec![vec![false; nj]; nf]));
                    for g in gap {
                        let t = (g - a) as f64 / (f - a) as f64;
                        let rel = from + (here - from) * t;
                        let base = if j == 0 {
                            DVec2::ZERO
                        } else {
                            filled_frames[g].points[0].unwrap_or(DVec2::ZERO)
                        };
                        filled_frames[g].points[j] = Some(base + rel);
                        filled[g][j] = true;
                    }
                }
            }
            last = Some((f, here));
        }
    }
    out
}

/// [`solve_observations`] on `frames`; `clicked` are the clicks as given, which the click noise,
/// the first scale estimate and the check for exact clicks read (a bridged stretch is smoother
/// than clicks, and not rigid). Held drawings ([`super::holds`]) in clicks that are not exact
/// are solved as one frame each.
fn solve_clicks(
    skeleton: &Skeleton,
    frames: &[FrameObs],
    clicked: &[FrameObs],
    times: &[f64],
    options: &SolveOptions,
    look_for_slips: bool,
) -> Option<Solved> {
    let user_smoothing = options.smoothing.filter(|s| s.is_finite() && *s >= 0.0);
    let user = options.pixels_per_unit.is_some();
    let check = |s: &Scales| exactness(skeleton, clicked, s, EXACT_MISFIT, user);
    let scales_and_fit = || {
        let estimate = estimate_scales(skeleton, clicked, &options.segment_scales);
        let exact = estimate.scales(options.pixels_per_unit, &options.segment_scales);
        let fit = exact
            .as_ref()
            .filter(|_| user_smoothing.is_none())
            .map(check);
        (estimate, exact, fit)
    };
    // The noise estimate needs no scale: on a long shot it is worked out beside them (in vain
    // when the clicks turn out exact).
    let ((estimate, exact_scales, fit), noise) = if user_smoothing.is_none() {
        let noise = || Some(shot_noise(skeleton, clicked));
        if frames.len() * skeleton.len() >= 4000 {
            join(scales_and_fit, noise)
        } else {
            (scales_and_fit(), noise())
        }
    } else {
        (scales_and_fit(), None)
    };
    let exact_scales = exact_scales?;
    let mut no_triples = false;
    let smoothing = match user_smoothing {
        Some(s) => s,
        None => {
            let fit = fit.unwrap_or_else(|| check(&exact_scales));
            no_triples = fit.no_triples;
            if fit.exact {
                0.0
            } else {
                let s = noise.unwrap_or_else(|| shot_noise(skeleton, clicked));
                noise_smoothing(s, no_triples, user)
            }
        }
    };
    if smoothing > 0.0 {
        let runs = held_runs(clicked, smoothing);
        if look_for_slips {
            // A held drawing's frames are left alone: animation on twos steps from one drawing
            // to the next as a slip leaves and comes back.
            let mut held = vec![false; clicked.len()];
            for &(s, e) in runs.iter().filter(|r| r.1 - r.0 > 1) {
                held[s..e].fill(true);
            }
            if let Some((cleaned, bridged, slips)) =
                without_slips(skeleton, clicked, smoothing, &held)
            {
                // Solved again without them: the noise, the scale and the held drawings too.
                let solve_on = bridged.as_deref().unwrap_or(&cleaned);
                let mut solved = solve_clicks(skeleton, solve_on, &cleaned, times, options, false)?;
                solved.slips = slips;
                return Some(solved);
            }
        }
        if runs.len() < clicked.len() {
            return solve_held(
                skeleton,
                (frames, clicked, times),
                options,
                estimate,
                (&runs, no_triples, user_smoothing, smoothing),
            );
        }
    }
    solve_smoothed(
        skeleton,
        frames,
        times,
        options,
        estimate,
        exact_scales,
        (smoothing, false),
    )
}

/// How many times [`without_slips`] looks, each time on the clicks with the slips found before
/// bridged (a slip beside another, in time or in the figure, shows only once the other is gone).
const SLIP_ROUNDS: usize = 3;

/// The clicks without the slips of [`find_slips`] for click noise `noise_px` (none looked for
/// in the frames `held`), the same bridged ([`bridge_gaps`]; `None` when nothing needed it) and
/// the slips in frame order; `None` without a slip.
#[allow(clippy::type_complexity)]
fn without_slips(
    skeleton: &Skeleton,
    clicked: &[FrameObs],
    noise_px: f64,
    held: &[bool],
) -> Option<(Vec<FrameObs>, Option<Vec<FrameObs>>, Vec<(usize, usize)>)> {
    let find = |frames: &[FrameObs]| {
        let mut found = find_slips(skeleton, frames, noise_px);
        found.retain(|&(f, _)| !held[f]);
        found
    };
    let mut slips: Vec<(usize, usize)> = Vec::new();
    // The clicks without the slips found so far, and those bridged.
    let mut now: Option<(Vec<FrameObs>, Option<Vec<FrameObs>>)> = None;
    for _ in 0..SLIP_ROUNDS {
        let looked = now.as_ref().map_or(clicked, |(cleaned, bridged)| {
            bridged.as_deref().unwrap_or(cleaned)
        });
        let more: Vec<(usize, usize)> = find(looked)
            .into_iter()
            .filter(|s| slips.binary_search(s).is_err())
            .collect();
        if more.is_empty() {
            break;
        }
        slips.extend(more);
        slips.sort_unstable();
        let cleaned = without(clicked, &slips);
        let bridged = bridge_gaps(skeleton, &cleaned).map(|b| b.0);
        now = Some((cleaned, bridged));
    }
    now.map(|(cleaned, bridged)| (cleaned, bridged, slips))
}

/// The smoothing strength for an estimated click noise of `noise_px`: none below
/// [`NOISE_DEAD_ZONE_PX`] when neither rigid triples nor a user's scale can tell noise from the
/// motion's fine detail.
fn noise_smoothing(noise_px: f64, no_triples: bool, user_scale: bool) -> f64 {
    if no_triples && !user_scale && noise_px < NOISE_DEAD_ZONE_PX {
        0.0
    } else {
        noise_px
    }
}

/// [`solve_clicks`] with the held drawings of `runs` solved as one frame each: `estimate` is
/// what every click said of the scale (its per-frame figures stay those of every frame), and the
/// clicks were found not exact, with `noise_px` per coordinate (the user's strength when
/// `user_smoothing`), and without rigid triples to measure when `no_triples`.
fn solve_held(
    skeleton: &Skeleton,
    (frames, clicked, times): (&[FrameObs], &[FrameObs], &[f64]),
    options: &SolveOptions,
    estimate: ScaleEstimate,
    (runs, no_triples, user_smoothing, noise_px): (&[(usize, usize)], bool, Option<f64>, f64),
) -> Option<Solved> {
    // The scale as the frames say it, each on its own: the bound is the longest a bone is drawn,
    // and fewer frames reach it less often (on threes, one view's estimate 15 % off).
    let shot_ppu = if options.pixels_per_unit.is_none() {
        track_scale(
            skeleton,
            frames,
            &smoothed_for(skeleton, frames, noise_px, None),
            &options.segment_scales,
        )
        .0
        .or(estimate.pixels_per_unit)
    } else {
        None
    };
    let merged_options = SolveOptions {
        pixels_per_unit: options.pixels_per_unit.or(shot_ppu),
        ..options.clone()
    };
    let nj = skeleton.len();
    let merged_clicks = merge(clicked, runs, nj);
    // Nothing bridged: the frames are the clicks, merged once.
    let merged_frames = if std::ptr::eq(frames, clicked) {
        None
    } else {
        Some(merge(frames, runs, nj))
    };
    // The merged clicks' own noise (a drawing's clicks averaged have less).
    let smoothing = user_smoothing.unwrap_or_else(|| {
        let user = merged_options.pixels_per_unit.is_some();
        noise_smoothing(shot_noise(skeleton, &merged_clicks), no_triples, user)
    });
    let exact_scales = estimate.scales(merged_options.pixels_per_unit, &options.segment_scales)?;
    // The shot's own scale is the one reported: the merged frames' is not measured again unless
    // segments' factors need it.
    let settled = shot_ppu.is_some() && skeleton.segments.is_empty();
    let mut solved = solve_smoothed(
        skeleton,
        merged_frames.as_deref().unwrap_or(&merged_clicks),
        &merge_times(times, runs),
        &merged_options,
        // Its per-frame figures pass through untouched: what each frame's clicks say.
        estimate,
        exact_scales,
        (smoothing, settled),
    )?;
    solved.solution = expand(solved.solution, runs, clicked);
    if shot_ppu.is_some() {
        solved.estimate.pixels_per_unit = shot_ppu;
    }
    Some(solved)
}

/// The solve of `frames` with the click noise `smoothing` (pixels per coordinate), from the first
/// scale estimate and the scales it gives (those used when `smoothing` is 0). Of the estimate it
/// reports, only the global scale and the segments' factors are its own, measured on the smoothed
/// clicks unless `settled` (a skeleton without segments whose scale the options give and the
/// caller reports: the tracks are then smoothed for the solve alone).
fn solve_smoothed(
    skeleton: &Skeleton,
    frames: &[FrameObs],
    times: &[f64],
    options: &SolveOptions,
    mut estimate: ScaleEstimate,
    exact_scales: Scales,
    (smoothing, settled): (f64, bool),
) -> Option<Solved> {
    let params = TemporalParams {
        margins: options.doubts,
        ..TemporalParams::new(smoothing)
    };
    let sm = (smoothing > 0.0 && !settled)
        .then(|| smoothed(skeleton, frames, smoothing, params.xy_gain));
    // What the shot says about its scale, robust to the noise (reported even when the user gave
    // one, which wins): when the options give every scale, measured beside the solve.
    let measure = || {
        sm.as_ref()
            .map(|sm| track_scale(skeleton, frames, sm, &options.segment_scales))
    };
    let given = scale_given(skeleton, options);
    if !given {
        if let Some((ppu, groups)) = measure() {
            report_scale(&mut estimate, ppu, &groups, options)?;
        }
    }
    let scales = if smoothing > 0.0 {
        estimate.scales(options.pixels_per_unit, &options.segment_scales)?
    } else {
        exact_scales
    };
    let own;
    let tracks = match &sm {
        Some(sm) => &sm.tracks,
        None => {
            own = smoothed_tracks(skeleton, frames, smoothing, params.xy_gain);
            &own
        }
    };
    let input = ShotInput {
        skeleton,
        frames,
        times,
        scales: std::slice::from_ref(&scales),
        root: &options.root,
    };
    let solution = if given {
        let (solution, measured) = solve_shot_beside(&input, &params, tracks, measure);
        if let Some((ppu, groups)) = measured {
            report_scale(&mut estimate, ppu, &groups, options)?;
        }
        solution
    } else {
        solve_shot_with_tracks(&input, &params, tracks)
    };
    Some(Solved {
        solution,
        scales,
        estimate,
        smoothing,
        slips: Vec::new(),
    })
}

/// Whether `options` give the scale of every bone of `skeleton` (the global one and every
/// segment's factor): the shot's own measure of it is then for the report alone.
fn scale_given(skeleton: &Skeleton, options: &SolveOptions) -> bool {
    options.pixels_per_unit.is_some()
        && (0..skeleton.segments.len())
            .all(|i| options.segment_scales.get(i).copied().flatten().is_some())
}

/// `estimate` with the shot's scale of [`track_scale`] (`ppu`, and per group of bones `groups`)
/// put in: its global scale, and each segment's factor at the scale the solve uses. `None`
/// without a scale at all.
fn report_scale(
    estimate: &mut ScaleEstimate,
    ppu: Option<f64>,
    groups: &[GroupScale],
    options: &SolveOptions,
) -> Option<()> {
    estimate.pixels_per_unit = ppu.or(estimate.pixels_per_unit);
    let ppu = options.pixels_per_unit.or(estimate.pixels_per_unit)?;
    for (k, g) in estimate.segments.iter_mut().zip(groups.iter().skip(1)) {
        // Within the noise of the bound, a segment is drawn to scale.
        *k = segment_factor(g, ppu, 0.02, false);
    }
    Some(())
}

/// The scale (pixels per unit) the smoothed clicks of [`smoothed`] say, robust to the noise: the
/// rigid triangles' weighted median ([`global_from_groups`], the segments the user gave a factor,
/// `user_segments`, measured through it), else the bones' bound; and what each group of bones
/// ([`super::scale::group_index`]) says of its own.
fn track_scale(
    skeleton: &Skeleton,
    frames: &[FrameObs],
    sm: &Smoothed,
    user_segments: &[Option<f64>],
) -> (Option<f64>, Vec<GroupScale>) {
    let smooth = |f: usize, j: usize| {
        smoothed_click(frames, f, (j > 0).then(|| sm.scale_tracks[j].as_slice()))
    };
    let global_bones: Vec<usize> = (0..skeleton.len())
        .filter(|&j| skeleton.joints[j].segment.is_none())
        .collect();
    let bounds: Vec<Option<f64>> = std::iter::once(combine(&sm.per_bone, Some(&global_bones)))
        .chain(
            skeleton
                .segments
                .iter()
                .map(|seg| combine(&sm.per_bone, Some(&seg.bones))),
        )
        .collect();
    let groups: Vec<GroupScale> = triple_candidates_of(skeleton, frames.len(), smooth, &bounds)
        .into_iter()
        .zip(&bounds)
        .enumerate()
        .map(|(g, (cands, &bound))| GroupScale::new(cands, bound, group_bones(skeleton, g)))
        .collect();
    let (global, floor) = global_from_groups(&groups, user_segments);
    let bound = floor.or_else(|| combine(&sm.per_bone, None));
    (global.or(bound), groups)
}

/// A piece of [`smoothed`].
#[derive(Debug, Clone, Copy, PartialEq)]
enum Piece {
    /// A joint's track for the scale estimate, and for the solve (when it is wanted).
    Tracks(usize),
    /// The noise left in the scale estimate's tracks.
    Rest,
    /// The bound of the bone ending at a joint.
    Bound(usize),
}

/// What [`smoothed`] gives.
struct Smoothed {
    /// The solve's tracks ([`smoothed_tracks`] with its gain).
    tracks: Tracks,
    /// Per joint, the bound of [`super::robust::bone_bounds`] on the clicks smoothed
    /// ([`super::temporal::smoothed_click`]) with [`SCALE_XY_GAIN`].
    per_bone: Vec<Option<(f64, bool)>>,
    /// Per joint, the scale estimate's tracks (the root's empty).
    scale_tracks: Vec<Vec<Option<DVec2>>>,
}

/// The solve's tracks and the scale estimate's, and the bones' bounds, without building the
/// smoothed frames: every joint's tracks and every bone's bound are pieces shared by two
/// threads when the shot is long enough to pay (a bound waits for the noise the scale
/// estimate's tracks leave, so for all of them).
fn smoothed(skeleton: &Skeleton, frames: &[FrameObs], noise_px: f64, xy_gain: f64) -> Smoothed {
    smoothed_for(skeleton, frames, noise_px, Some(xy_gain))
}

/// [`smoothed`], the solve's tracks left empty when `xy_gain` is `None` (for the scale alone).
fn smoothed_for(
    skeleton: &Skeleton,
    frames: &[FrameObs],
    noise_px: f64,
    xy_gain: Option<f64>,
) -> Smoothed {
    let nj = skeleton.len();
    let parent = |j: usize| skeleton.joints[j].parent;
    let pieces: Vec<Piece> = (1..nj)
        .map(Piece::Tracks)
        .chain([Piece::Rest])
        .chain(
            skeleton
                .bones()
                .filter(|&j| parent(j).is_some())
                .map(Piece::Bound),
        )
        .collect();
    let index = |piece: Piece| pieces.iter().position(|&q| q == piece);
    let deps: Vec<Vec<usize>> = pieces
        .iter()
        .map(|&piece| match piece {
            Piece::Tracks(_) => Vec::new(),
            Piece::Rest => (1..nj).filter_map(|j| index(Piece::Tracks(j))).collect(),
            Piece::Bound(_) => index(Piece::Rest).into_iter().collect(),
        })
        .collect();
    let cells = |n: usize| -> Vec<OnceLock<(Vec<Option<DVec2>>, f64)>> {
        (0..n).map(|_| OnceLock::new()).collect()
    };
    let (track, scale_track) = (cells(nj), cells(nj));
    let rest = OnceLock::new();
    let bound: Vec<OnceLock<Option<(f64, bool)>>> = (0..nj).map(|_| OnceLock::new()).collect();
    run_graph(&deps, frames.len() * nj >= 4000, |t| match pieces[t] {
        Piece::Tracks(j) => {
            let scale = (SCALE_XY_GAIN, Motion::Scale);
            let t = match xy_gain {
                None => {
                    let [t] = smoothed_track_each(frames, j, noise_px, [scale]);
                    t
                }
                Some(gain) => {
                    let [t, solve] =
                        smoothed_track_each(frames, j, noise_px, [scale, (gain, Motion::Pose)]);
                    let _ = track[j].set(solve);
                    t
                }
            };
            let _ = scale_track[j].set(t);
        }
        Piece::Rest => {
            let lam: Vec<f64> = scale_track
                .iter()
                .map(|c| c.get().map_or(0.0, |t| t.1))
                .collect();
            let _ = rest.set(smoothed_noise(noise_px, &lam));
        }
        Piece::Bound(j) => {
            let p = parent(j).unwrap_or(0);
            let at = |k: usize| (k > 0).then(|| finished_track(&scale_track[k]));
            let (tj, tp) = (at(j), at(p));
            let drawn =
                |f: usize| Some(smoothed_click(frames, f, tj)? - smoothed_click(frames, f, tp)?);
            let sigma = *rest.get().expect("the noise is finished before the bounds");
            let _ = bound[j].set(bone_bound(skeleton, j, frames.len(), drawn, sigma));
        }
    });
    let owned =
        |cells: Vec<OnceLock<(Vec<Option<DVec2>>, f64)>>| -> (Vec<Vec<Option<DVec2>>>, Vec<f64>) {
            cells
                .into_iter()
                .map(|c| c.into_inner().unwrap_or((Vec::new(), 0.0)))
                .unzip()
        };
    let (mut rel, lam) = owned(track);
    if let Some(r) = rel.first_mut() {
        *r = root_track(frames);
    }
    let per_bone = bound
        .into_iter()
        .map(|b| b.into_inner().flatten())
        .collect();
    Smoothed {
        tracks: Tracks { rel, lam },
        per_bone,
        scale_tracks: owned(scale_track).0,
    }
}

/// A track another piece waits for.
fn finished_track(cell: &OnceLock<(Vec<Option<DVec2>>, f64)>) -> &[Option<DVec2>] {
    &cell
        .get()
        .expect("a track is finished before the bounds on it")
        .0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::load_skeleton;

    fn frames_with(
        n: usize,
        nj: usize,
        at: impl Fn(usize, usize) -> Option<DVec2>,
    ) -> Vec<FrameObs> {
        (0..n)
            .map(|f| FrameObs {
                points: (0..nj).map(|j| at(f, j)).collect(),
                depth: vec![None; nj],
            })
            .collect()
    }

    #[test]
    fn short_gaps_are_bridged_on_the_straight_line_relative_to_the_root() {
        let skel = load_skeleton("human").unwrap();
        let nj = skel.len();
        // The root walks right; joint 1 circles it; joint 2 is left out in frames 3..=5 (a
        // gap of 3), joint 3 in frames 2..=8 (7: too long), joint 4 from frame 7 on (no end),
        // the root in frame 9, joint 5 is not a number in frame 4.
        let root = |f: usize| DVec2::new(100.0 + 10.0 * f as f64, 200.0);
        let rel = |f: usize, j: usize| DVec2::new(j as f64 * 3.0, f as f64 * f as f64);
        let frames = frames_with(12, nj, |f, j| match (f, j) {
            (3..=5, 2) | (2..=8, 3) | (7.., 4) | (9, 0) => None,
            (4, 5) => Some(DVec2::NAN),
            (_, 0) => Some(root(f)),
            _ => Some(root(f) + rel(f, j)),
        });
        let (out, filled) = bridge_gaps(&skel, &frames).expect("a gap to bridge");
        // The root's gap: on its own straight line.
        assert!(filled[9][0]);
        assert!(out[9].points[0].unwrap().distance(root(9)) < 1e-9);
        // Joint 2: the relative track's chord between frames 2 and 6, on the root.
        for f in 3..=5 {
            assert!(filled[f][2], "{f}");
            let t = (f - 2) as f64 / 4.0;
            let want = root(f) + rel(2, 2) + (rel(6, 2) - rel(2, 2)) * t;
            assert!(out[f].points[2].unwrap().distance(want) < 1e-9, "{f}");
        }
        // Too long, unended and not-a-number gaps stay as they were.
        for f in 0..12 {
            assert!(!filled[f][3] && !filled[f][4] && !filled[f][5], "{f}");
            assert_eq!(out[f].points[3], frames[f].points[3]);
            assert_eq!(out[f].points[4], frames[f].points[4]);
        }
        assert!(out[4].points[5].unwrap().is_nan());
        // Nothing to bridge: nothing copied.
        let whole = frames_with(12, nj, |f, j| Some(root(f) + rel(f, j)));
        assert!(bridge_gaps(&skel, &whole).is_none());
    }

    #[test]
    fn a_bridged_joint_and_the_joints_below_it_have_no_position_there() {
        let skel = load_skeleton("human").unwrap();
        let rest = skel.rest_positions();
        let elbow = skel.index_of("LeftElbow").unwrap();
        let frames = frames_with(30, skel.len(), |f, j| {
            let wave = DVec2::new(0.0, (f as f64 * 0.3).sin() * 0.1);
            (!(j == elbow && (10..13).contains(&f)))
                .then(|| DVec2::new(rest[j].x, -rest[j].y) * 100.0 + wave * 100.0 * j as f64)
        });
        let times: Vec<f64> = (0..30).map(|f| f as f64 / 24.0).collect();
        let solved = solve_observations(&skel, &frames, &times, &SolveOptions::default()).unwrap();
        for (f, pose) in solved.solution.poses.iter().enumerate() {
            for j in 0..skel.len() {
                let below = skel.is_descendant(j, elbow);
                let gone = below && (10..13).contains(&f);
                assert_eq!(pose.joints[j].is_none(), gone, "frame {f} joint {j}");
            }
        }
    }
}
