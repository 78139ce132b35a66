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
    /// The input: a celcap-keypoints/1 JSON file (`-`: read from standard input), or a
    /// celcap-session/1 .yaml session (every frame, in-betweens included; the session names its
    /// skeleton).
    pub input: PathBuf,
    /// The skeleton: a plugin id (human, cartoon, pikachu, ...) or a .yaml/.bvh/.gltf/.glb
    /// file. Required for keypoints files.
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
    /// For a session: write the bits the solve chose (where the user set none) back into the
    /// session as proposed bits (`near?`/`far?`) and save it.
    #[arg(long)]
    pub write_proposed: bool,
    /// List on stderr the N proposed near/far bits most worth checking by eye (where the solve
    /// is least sure and a wrong guess moves the most), one line each: frame index, joint, the
    /// bit proposed. Give those bits in the input and solve again. (In a session, only joints
    /// placed on their frame, as the annotator's `b`: an in-between takes its keys' bits.)
    #[arg(long, value_name = "N")]
    pub ask: Option<usize>,
}

pub fn run(a: &SolveArgs) -> Result<()> {
    let mut shot = a.shot.load()?;
    shot.options.doubts = a.ask.is_some();
    let solved = shot.solve()?;
    report(&solved, &shot, a.verbose);
    if let Some(n) = a.ask {
        ask_report(&solved, &shot, n);
    }
    if shot.session.is_some() {
        session_report(&solved, &shot);
    }
    if a.write_proposed {
        write_proposed(&solved, &shot)?;
    }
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
    if !solved.slips.is_empty() {
        // Far off their joint's track for one frame: left out, the frames beside them bridge.
        const LISTED: usize = 20;
        let list: Vec<String> = solved
            .slips
            .iter()
            .take(LISTED)
            .map(|&(f, j)| {
                let frame = shot.indices.get(f).copied().unwrap_or(f);
                format!("frame {frame} {}", skeleton.name(j))
            })
            .collect();
        let more = solved.slips.len().saturating_sub(LISTED);
        eprintln!(
            "celcap: {} clicks far off their joint's track for one frame (slips?) left out of the solve, bridged from the frames beside them: {}{}",
            solved.slips.len(),
            list.join(", "),
            if more > 0 { format!(" and {more} more") } else { String::new() }
        );
    }
    if verbose {
        for (i, p) in sol.poses.iter().enumerate() {
            let missing = p.joints.iter().filter(|j| j.is_none()).count();
            let worst = p
                .clamped
                .iter()
                .map(|c| {
                    format!(
                        "{} +{:.1}px ({})",
                        skeleton.name(c.joint),
                        c.excess_px,
                        c.excess_text(1)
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

/// The `n` proposed bits most worth checking, on stderr.
fn ask_report(solved: &Solved, shot: &Shot, n: usize) {
    let sk = &shot.skeleton;
    let sol = &solved.solution;
    // In a session, only where the animator can give the bit (as `b` in the annotator).
    let can_give = |f: usize, j: usize| {
        shot.session.as_ref().is_none_or(|s| {
            s.bits_to_give
                .get(f)
                .and_then(|row| row.get(j))
                .copied()
                .unwrap_or(false)
        })
    };
    let list: Vec<_> = crate::solve::ask::doubtful_bits(sk, sol)
        .into_iter()
        .filter(|d| can_give(d.frame, d.joint))
        .collect();
    eprintln!(
        "celcap: {} proposed bits worth checking (of {} stretches a guess covers)",
        list.len().min(n),
        list.len()
    );
    for d in list.iter().take(n) {
        let parent = sk.joints[d.joint].parent.map_or("", |p| sk.name(p));
        let bit = sol.bits[d.frame][d.joint].name();
        eprintln!(
            "  frame {:>5}: {} (against {parent}) proposed {bit}",
            shot.indices.get(d.frame).copied().unwrap_or(d.frame),
            sk.name(d.joint)
        );
    }
}

/// Per-frame diagnostics of a session on stderr: how each frame got its joints, clamped bones,
/// the frame's scale estimates, residuals; then the frames lacking clicks.
pub fn session_report(solved: &Solved, shot: &Shot) {
    use crate::session::FrameStatus;
    let Some(info) = &shot.session else {
        return;
    };
    for w in &info.warnings {
        eprintln!("celcap: {}: {w}", shot.source.display());
    }
    let skeleton = &shot.skeleton;
    if !skeleton.segments.is_empty() {
        let segs: Vec<String> = skeleton
            .segments
            .iter()
            .enumerate()
            .map(|(i, seg)| {
                let est = solved.estimate.segments.get(i).copied().unwrap_or(1.0);
                let used = solved.scales.segments.get(i).copied().unwrap_or(1.0);
                match shot.options.segment_scales.get(i).copied().flatten() {
                    Some(u) => format!("{} {used:.3} (user {u:.3}, estimate {est:.3})", seg.name),
                    None => format!("{} {used:.3} (estimate)", seg.name),
                }
            })
            .collect();
        eprintln!("celcap: segment scales: {}", segs.join(", "));
    }
    let diags = crate::session::diagnose::diagnose(skeleton, &shot.frames, solved);
    let n = skeleton.len();
    let mut lacking: Vec<usize> = Vec::new();
    for (f, d) in diags.iter().enumerate() {
        let status = info.status.get(f).copied().unwrap_or(FrameStatus::Empty);
        let kind = match status {
            FrameStatus::Key => "key",
            FrameStatus::Own => "own",
            FrameStatus::Inbetween => "in-between",
            FrameStatus::Empty => "NO CLICKS",
        };
        if status == FrameStatus::Empty {
            lacking.push(f);
            eprintln!("  frame {f:>5}: {kind}");
            continue;
        }
        let clamped = if d.clamped.is_empty() {
            "none".to_string()
        } else {
            d.clamped
                .iter()
                .map(|(j, px)| format!("{} +{px:.1}px", skeleton.name(*j)))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let num = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.2}"));
        eprintln!(
            "  frame {f:>5}: {kind:<10} {}/{n} joints given, {} solved; clamped: {clamped}; scale: triple {} bound {}; residual: reprojection {:.3}px, bone length {:.3}px",
            d.given,
            d.solved,
            num(d.scale_triple),
            num(d.scale_bound),
            d.reprojection_px,
            d.length_px
        );
    }
    if lacking.is_empty() {
        eprintln!("celcap: every frame has clicks (own or in-between)");
    } else {
        eprintln!(
            "celcap: {} frames lack clicks (before the first key frame, after the last, or nothing clicked): {}",
            lacking.len(),
            ranges(&lacking)
        );
    }
}

/// `0-3, 7, 9-12`.
fn ranges(v: &[usize]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < v.len() {
        let mut j = i;
        while j + 1 < v.len() && v[j + 1] == v[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            v[i].to_string()
        } else {
            format!("{}-{}", v[i], v[j])
        });
        i = j + 1;
    }
    out.join(", ")
}

/// Writes the solve's proposed bits into the session (locked, journaled, saved).
fn write_proposed(solved: &Solved, shot: &Shot) -> Result<()> {
    if shot.session.is_none() {
        return Err(InputError::new(
            "--write-proposed needs a session (.yaml), not a keypoints file",
        )
        .in_file(&shot.source)
        .into());
    }
    let (mut store, _) = crate::session::SessionStore::open(&shot.source)?;
    if store.session.frame_count != solved.solution.poses.len() {
        return Err(crate::Error::Other(format!(
            "{}: the session changed while solving; solve again",
            shot.source.display()
        )));
    }
    let edit = store.session.edit_proposed_bits(solved);
    let n = match &edit {
        crate::session::Edit::Batch { edits } => edits.len(),
        _ => 1,
    };
    store.apply(edit)?;
    store.save()?;
    eprintln!("celcap: {}: wrote {n} proposed bits", shot.source.display());
    Ok(())
}
