//! The default whole-shot solve every front end uses (CLI, sessions, exports, the terminal UI):
//! scales estimated where the user gave none, bits chosen where the user gave none, root depth by
//! plan.

use std::sync::OnceLock;

use glam::DVec2;

use super::par::run_graph;
use super::robust::{bone_bound, combine, misfit, triple_median_of};
use super::root::RootPlan;
use super::scale::{estimate_scales, ScaleEstimate};
use super::shot::{ShotInput, ShotSolution};
use super::temporal::{
    root_track, shot_noise, smoothed_click, smoothed_noise, smoothed_track, smoothed_tracks,
    solve_shot_with_tracks, TemporalParams, Tracks, SCALE_XY_GAIN,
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
pub fn solve_observations(
    skeleton: &Skeleton,
    frames: &[FrameObs],
    times: &[f64],
    options: &SolveOptions,
) -> Option<Solved> {
    let user_smoothing = options.smoothing.filter(|s| s.is_finite() && *s >= 0.0);
    let scales_and_fit = || {
        let estimate = estimate_scales(skeleton, frames);
        let exact = estimate.scales(options.pixels_per_unit, &options.segment_scales);
        let fit = exact
            .as_ref()
            .filter(|_| user_smoothing.is_none())
            .map(|s| misfit(skeleton, frames, s));
        (estimate, exact, fit)
    };
    // The noise estimate needs no scale: on a long shot it is worked out beside them (in vain
    // when the clicks turn out exact).
    let ((mut estimate, exact_scales, fit), noise) = if user_smoothing.is_none() {
        let (first, noise) = (OnceLock::new(), OnceLock::new());
        let parallel = frames.len() * skeleton.len() >= 4000;
        run_graph(&[vec![], vec![]], parallel, |t| {
            if t == 0 {
                let _ = first.set(scales_and_fit());
            } else {
                let _ = noise.set(shot_noise(skeleton, frames));
            }
        });
        let first = first.into_inner().unwrap_or_else(scales_and_fit);
        (first, noise.into_inner())
    } else {
        (scales_and_fit(), None)
    };
    let exact_scales = exact_scales?;
    let smoothing = match user_smoothing {
        Some(s) => s,
        None => {
            let (tri, excess) = fit.unwrap_or_else(|| misfit(skeleton, frames, &exact_scales));
            let user = options.pixels_per_unit.is_some();
            let exact = match tri {
                Some(t) => t < EXACT_MISFIT && (!user || excess < 1e-6),
                None => user && excess < 1e-6,
            };
            if exact {
                0.0
            } else {
                let s = noise.unwrap_or_else(|| shot_noise(skeleton, frames));
                if tri.is_none() && !user && s < NOISE_DEAD_ZONE_PX {
                    0.0
                } else {
                    s
                }
            }
        }
    };
    let params = TemporalParams {
        margins: options.doubts,
        ..TemporalParams::new(smoothing)
    };
    let (tracks, scales) = if smoothing > 0.0 {
        let Smoothed {
            tracks,
            per_bone,
            scale_tracks,
        } = smoothed(skeleton, frames, smoothing, params.xy_gain);
        let smooth = |f: usize, j: usize| {
            smoothed_click(frames, f, (j > 0).then(|| scale_tracks[j].as_slice()))
        };
        // What the shot says about its scale, robust to the noise (reported even when the user
        // gave one, which wins).
        let bound = combine(&per_bone, None);
        let ppu = triple_median_of(skeleton, frames.len(), smooth, bound).or(bound);
        estimate.pixels_per_unit = ppu.or(estimate.pixels_per_unit);
        let ppu = options.pixels_per_unit.or(estimate.pixels_per_unit)?;
        for (si, seg) in skeleton.segments.iter().enumerate() {
            let b = combine(&per_bone, Some(&seg.bones));
            estimate.segments[si] = b.map_or(1.0, |b| {
                let k = b / ppu;
                // Within the noise of the bound, a segment is drawn to scale.
                if k > 1.02 {
                    k
                } else {
                    1.0
                }
            });
        }
        let scales = estimate.scales(options.pixels_per_unit, &options.segment_scales)?;
        (tracks, scales)
    } else {
        (
            smoothed_tracks(skeleton, frames, smoothing, params.xy_gain),
            exact_scales,
        )
    };
    let input = ShotInput {
        skeleton,
        frames,
        times,
        scales: std::slice::from_ref(&scales),
        root: &options.root,
    };
    let solution = solve_shot_with_tracks(&input, &params, &tracks);
    Some(Solved {
        solution,
        scales,
        estimate,
        smoothing,
    })
}

/// A piece of [`smoothed`].
#[derive(Debug, Clone, Copy, PartialEq)]
enum Piece {
    /// A joint's track for the solve.
    Track(usize),
    /// A joint's track for the scale estimate.
    ScaleTrack(usize),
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
    let nj = skeleton.len();
    let parent = |j: usize| skeleton.joints[j].parent;
    let pieces: Vec<Piece> = (1..nj)
        .map(Piece::ScaleTrack)
        .chain([Piece::Rest])
        .chain(
            skeleton
                .bones()
                .filter(|&j| parent(j).is_some())
                .map(Piece::Bound),
        )
        .chain((1..nj).map(Piece::Track))
        .collect();
    let index = |piece: Piece| pieces.iter().position(|&q| q == piece);
    let deps: Vec<Vec<usize>> = pieces
        .iter()
        .map(|&piece| match piece {
            Piece::Track(_) | Piece::ScaleTrack(_) => Vec::new(),
            Piece::Rest => (1..nj)
                .filter_map(|j| index(Piece::ScaleTrack(j)))
                .collect(),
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
        Piece::Track(j) => {
            let _ = track[j].set(smoothed_track(frames, j, noise_px, xy_gain));
        }
        Piece::ScaleTrack(j) => {
            let _ = scale_track[j].set(smoothed_track(frames, j, noise_px, SCALE_XY_GAIN));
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
