//! `celcap solve`: keypoints in, positions out, diagnostics on stderr.

use std::path::PathBuf;

use clap::Args;

use crate::error::{InputError, Result};
use crate::formats::{positions, read_keypoints};
use crate::skeleton::load_skeleton;
use crate::solve::{solve_observations, SolveOptions, Solved};

#[derive(Debug, Args)]
pub struct SolveArgs {
    /// A celcap-keypoints/1 JSON file.
    pub input: PathBuf,
    /// The skeleton: a plugin id (human, cartoon, pikachu, ...) or a .yaml/.bvh file.
    #[arg(short, long)]
    pub skeleton: String,
    /// Output celcap-positions/1 JSON file (stdout if absent or `-`).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Pixels per skeleton unit, when the file gives none (overrides the estimate).
    #[arg(long)]
    pub pixels_per_unit: Option<f64>,
    /// Root depth: manual[:Z], contact[:JOINT], velocity, scale[:DISTANCE].
    #[arg(long, default_value = "manual:0")]
    pub root_depth: String,
    /// Print one diagnostic line per frame on stderr.
    #[arg(short, long)]
    pub verbose: bool,
}

pub fn run(a: &SolveArgs) -> Result<()> {
    let skeleton = load_skeleton(&a.skeleton)?;
    let kp = read_keypoints(&a.input)?;
    let obs = kp
        .observations(&skeleton)
        .map_err(|e| e.in_file(&a.input))?;
    let unknown = kp.unknown_joints(&skeleton);
    if !unknown.is_empty() {
        eprintln!(
            "celcap: {}: ignoring joints the skeleton '{}' does not have: {}",
            a.input.display(),
            skeleton.id,
            unknown.join(", ")
        );
    }
    if let Some(p) = a.pixels_per_unit {
        if !(p.is_finite() && p > 0.0) {
            return Err(InputError::new("--pixels-per-unit must be a positive number").into());
        }
    }
    let frames = kp.sorted_frames();
    let times: Vec<f64> = frames.iter().map(|f| kp.time_of(f)).collect();
    let options = SolveOptions {
        pixels_per_unit: a.pixels_per_unit.or(kp.pixels_per_unit),
        segment_scales: Vec::new(),
        root: super::parse_root_depth(&a.root_depth, &skeleton)?,
    };
    let solved = solve_observations(&skeleton, &obs, &times, &options).ok_or_else(|| {
        InputError::new("no scale: the file has no pixels_per_unit and no clicked bone to estimate it from (give --pixels-per-unit)")
            .in_file(&a.input)
    })?;
    let indices: Vec<usize> = frames.iter().map(|f| f.index).collect();
    let out_times: Vec<Option<f64>> = frames
        .iter()
        .map(|f| f.time.or(kp.fps.map(|r| f.index as f64 / r)))
        .collect();
    report(&solved, &skeleton, &indices, a.verbose);
    let out = positions::frames_from_poses(&solved.solution.poses, &indices, &out_times);
    super::write_output(a.output.as_deref(), &positions::to_json(&skeleton, &out))
}

/// The diagnostics on stderr: scale, clamped bones, missing joints.
pub fn report(
    solved: &Solved,
    skeleton: &crate::skeleton::Skeleton,
    indices: &[usize],
    verbose: bool,
) {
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
                indices.get(i).copied().unwrap_or(i),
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
