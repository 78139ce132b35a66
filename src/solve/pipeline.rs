//! The default whole-shot solve every front end uses (CLI, sessions, exports, the terminal UI):
//! scales estimated where the user gave none, bits chosen where the user gave none, root depth by
//! plan.

use super::root::RootPlan;
use super::scale::{estimate_scales, ScaleEstimate};
use super::shot::{solve_shot, ShotInput, ShotSolution};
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
}

/// A solved shot with the scales it used and what the shot said about them.
#[derive(Debug, Clone, PartialEq)]
pub struct Solved {
    pub solution: ShotSolution,
    pub scales: Scales,
    pub estimate: ScaleEstimate,
}

/// Solves a shot. `None` when no scale can be had (nothing clicked and none given).
pub fn solve_observations(
    skeleton: &Skeleton,
    frames: &[FrameObs],
    times: &[f64],
    options: &SolveOptions,
) -> Option<Solved> {
    let estimate = estimate_scales(skeleton, frames);
    let scales = estimate.scales(options.pixels_per_unit, &options.segment_scales)?;
    let input = ShotInput {
        skeleton,
        frames,
        times,
        scales: std::slice::from_ref(&scales),
        root: &options.root,
    };
    let solution = solve_shot(&input);
    Some(Solved {
        solution,
        scales,
        estimate,
    })
}
