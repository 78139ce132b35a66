//! `celcap solve`: keypoints in, positions out, diagnostics on stderr.

use std::path::PathBuf;

use clap::Args;

use crate::error::{InputError, Result};
use crate::formats::positions;
use crate::shot::{load_shot, Shot};
use crate::solve::Solved;

/// Options every solving command shares.
#[derive(Debug, Args, Clone)]
pub struct ShotArgs {
    /// The input: a celcap-keypoints/1 JSON file.
    pub input: PathBuf,
    /// The skeleton: a plugin id (human, cartoon, pikachu, ...) or a .yaml/.bvh file. Required
    /// for keypoints files.
    #[arg(short, long)]
    pub skeleton: Option<String>,
    /// Pixels per skeleton unit (overrides the file's value and the estimate).
    #[arg(long)]
    pub pixels_per_unit: Option<f64>,
    /// Root depth for every frame: manual[:Z], contact[:JOINT], velocity, scale[:DISTANCE].
    #[arg(long)]
    pub root_depth: Option<String>,
    /// Temporal smoothing strength: the click noise to assume, in pixels (0: the paper's
    /// per-frame answer; default: estimated from the shot).
    #[arg(long)]
    pub smoothing: Option<f64>,
}

impl ShotArgs {
    /// Loads the shot and applies the command-line overrides.
    pub fn load(&self) -> Result<Shot> {
        let mut shot = load_shot(&self.input, self.skeleton.as_deref())?;
        if let Some(p) = self.pixels_per_unit {
            if !(p.is_finite() && p > 0.0) {
                return Err(InputError::new("--pixels-per-unit must be a positive number").into());
            }
            shot.options.pixels_per_unit = Some(p);
        }
        if let Some(sm) = self.smoothing {
            if !(sm.is_finite() && sm >= 0.0) {
                return Err(
                    InputError::new("--smoothing must be a number of pixels, 0 or more").into(),
                );
            }
            shot.options.smoothing = Some(sm);
        }
        if let Some(r) = &self.root_depth {
            shot.options.root = super::parse_root_depth(r, &shot.skeleton)?;
        }
        Ok(shot)
    }
}

#[derive(Debug, Args)]
pub struct SolveArgs {
    #[command(flatten)]
    pub shot: ShotArgs,
    /// Output celcap-positions/1 JSON file (stdout if absent or `-`).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Print one diagnostic line per frame on stderr.
    #[arg(short, long)]
    pub verbose: bool,
}

pub fn run(a: &SolveArgs) -> Result<()> {
    let shot = a.shot.load()?;
    let solved = shot.solve()?;
    report(&solved, &shot, a.verbose);
    let out =
        positions::frames_from_poses(&solved.solution.poses, &shot.indices, &shot.output_times());
    super::write_output(
        a.output.as_deref(),
        &positions::to_json(&shot.skeleton, &out),
    )
}

/// The diagnostics on stderr: scale, clamped bones, missing joints.
pub fn report(solved: &Solved, shot: &Shot, verbose: bool) {
    let skeleton = &shot.skeleton;
    let sol = &solved.solution;
    let clamped: usize = sol.poses.iter().map(|p| p.clamped.len()).sum();
    let frames_clamped = sol.poses.iter().filter(|p| !p.clamped.is_empty()).count();
    let est = &solved.estimate;
    eprintln!(
        "celcap: {} frames; scale {:.4} px/unit (estimate {}, bound {}); {} bones clamped in {} frames",
        sol.poses.len(),
        solved.scales.pixels_per_unit,
        est.pixels_per_unit.map_or("none".into(), |v| format!("{v:.4}")),
        est.bound.map_or("none".into(), |v| format!("{v:.4}")),
        clamped,
        frames_clamped
    );
    if verbose {
        for (i, p) in sol.poses.iter().enumerate() {
            let missing = p.joints.iter().filter(|j| j.is_none()).count();
            let worst = p
                .clamped
                .iter()
                .map(|c| {
                    format!(
                        "{} +{:.1}px ({:.1}%)",
                        skeleton.name(c.joint),
                        c.excess_px,
                        100.0 * c.excess_frac
                    )
                })
                .collect::<Vec<_>>()
                .join(", ");
            eprintln!(
                "  frame {:>5}: {} joints absent; clamped: {}",
                shot.indices.get(i).copied().unwrap_or(i),
                missing,
                if worst.is_empty() {
                    "none".into()
                } else {
                    worst
                }
            );
        }
    }
}
