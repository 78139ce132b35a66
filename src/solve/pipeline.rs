//! The default whole-shot solve every front end uses (CLI, sessions, exports, the terminal UI):
//! scales estimated where the user gave none, bits chosen where the user gave none, root depth by
//! plan.

use super::robust::{bone_bounds, combine, misfit, triple_median};
use super::root::RootPlan;
use super::scale::{estimate_scales, ScaleEstimate};
use super::shot::{ShotInput, ShotSolution};
use super::temporal::{
    shot_noise, smoothed_frames, smoothed_tracks, solve_shot_with_tracks, TemporalParams,
    SCALE_XY_GAIN,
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
/// [`solve_shot_temporal`] (the per-frame answer when the noise is 0). A user's scale, segment
/// factors, bits and smoothing strength always win.
pub fn solve_observations(
    skeleton: &Skeleton,
    frames: &[FrameObs],
    times: &[f64],
    options: &SolveOptions,
) -> Option<Solved> {
    let mut estimate = estimate_scales(skeleton, frames);
    let exact_scales = estimate.scales(options.pixels_per_unit, &options.segment_scales)?;
    let smoothing = match options.smoothing.filter(|s| s.is_finite() && *s >= 0.0) {
        Some(s) => s,
        None => {
            let (tri, excess) = misfit(skeleton, frames, &exact_scales);
            let user = options.pixels_per_unit.is_some();
            let exact = match tri {
                Some(t) => t < EXACT_MISFIT && (!user || excess < 1e-6),
                None => user && excess < 1e-6,
            };
            if exact {
                0.0
            } else {
                let s = shot_noise(skeleton, frames);
                if tri.is_none() && !user && s < NOISE_DEAD_ZONE_PX {
                    0.0
                } else {
                    s
                }
            }
        }
    };
    let params = TemporalParams::new(smoothing);
    let tracks = smoothed_tracks(skeleton, frames, smoothing, params.xy_gain);
    let scales = if smoothing > 0.0 {
        let scale_tracks = smoothed_tracks(skeleton, frames, smoothing, SCALE_XY_GAIN);
        let (smooth, rest) = smoothed_frames(frames, smoothing, &scale_tracks);
        // What the shot says about its scale, robust to the noise (reported even when the user
        // gave one, which wins).
        let per_bone = bone_bounds(skeleton, &smooth, rest);
        let bound = combine(&per_bone, None);
        let ppu = triple_median(skeleton, &smooth, bound).or(bound);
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
        estimate.scales(options.pixels_per_unit, &options.segment_scales)?
    } else {
        exact_scales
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
