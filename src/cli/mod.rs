//! The command line (clap). Each subcommand lives in its own module; this one parses and
//! dispatches. Exit codes: 0 success, 2 bad input or usage, 1 anything else.

mod annotate_cmd;
mod bench_accuracy_cmd;
mod demo_cmd;
mod export_cmd;
mod render_cmd;
mod session_cmd;
mod skeleton_cmd;
mod solve_cmd;
mod synth_cmd;

use std::ffi::OsString;
use std::path::Path;

use clap::{Parser, Subcommand};

use crate::error::{Error, InputError, Result};
use crate::solve::{RootDepth, RootPlan};

#[derive(Debug, Parser)]
#[command(
    name = "celcap",
    version,
    about = "Hand-drawn (cel) animation to 3D skeletal motion"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Solve 2D keypoints into 3D joint positions (celcap-positions/1).
    Solve(solve_cmd::SolveArgs),
    /// Make 2D keypoints from a BVH motion seen from a chosen angle (tests, benchmarks, examples).
    Synth(synth_cmd::SynthArgs),
    /// Export a shot as BVH, glTF (+ .bin), GLB (skinned and animated) or positions.
    Export(export_cmd::ExportArgs),
    /// Draw the solved motion from a new angle (cel look) to PNG frames or an animated GIF.
    Render(render_cmd::RenderArgs),
    /// Create an empty annotation session over a folder (or glob) of PNG/JPEG frames.
    New(session_cmd::NewArgs),
    /// Make an annotation session from 2D joints (celcap-keypoints/1, COCO, OpenPose,
    /// AnimatedDrawings char_cfg.yaml).
    Import(session_cmd::ImportArgs),
    /// The terminal UI on a bundled, partly annotated demo shot (a working copy in your data dir).
    Demo(demo_cmd::DemoArgs),
    /// List, show and check skeleton plugins.
    #[command(subcommand)]
    Skeleton(skeleton_cmd::SkeletonCmd),
    /// Accuracy benchmark of the default solve on real motions (see docs/accuracy.md).
    #[command(hide = true)]
    BenchAccuracy(bench_accuracy_cmd::BenchAccuracyArgs),
    /// Annotate a session in the terminal: place joints, near/far, root depth, scales, 3D preview.
    Annotate(annotate_cmd::AnnotateArgs),
    /// List the annotate keys (merged with the user's key file).
    Keymap(annotate_cmd::KeymapArgs),
    /// Speed figures of the terminal UI (docs/performance.md).
    BenchTui(annotate_cmd::BenchTuiArgs),
}

/// Parses the arguments and runs the command.
pub fn run<I, T>(args: I) -> Result<()>
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                print!("{e}");
                return Ok(());
            }
            // clap's own message names the argument; exit 2 as for any usage error.
            let msg = e.to_string();
            let msg = msg.trim_start_matches("error: ").trim_end();
            return Err(InputError::new(msg.to_string()).into());
        }
    };
    match cli.command {
        Command::Solve(a) => solve_cmd::run(&a),
        Command::Skeleton(c) => skeleton_cmd::run(&c),
        Command::Synth(a) => synth_cmd::run(&a),
        Command::Demo(a) => demo_cmd::run(&a),
        Command::Export(a) => export_cmd::run(&a),
        Command::Render(a) => render_cmd::run(&a),
        Command::Annotate(a) => annotate_cmd::run(&a),
        Command::Keymap(a) => annotate_cmd::keymap(&a),
        Command::BenchTui(a) => annotate_cmd::bench(&a),
        Command::New(a) => session_cmd::run_new(&a),
        Command::Import(a) => session_cmd::run_import(&a),
        Command::BenchAccuracy(a) => bench_accuracy_cmd::run(&a),
    }
}

/// Parses a root-depth strategy: `manual[:Z]`, `contact:JOINT`, `velocity`, `scale[:DISTANCE]`.
pub fn parse_root_depth(
    spec: &str,
    skeleton: &crate::skeleton::Skeleton,
) -> Result<RootPlan, InputError> {
    let (name, arg) = match spec.split_once(':') {
        Some((n, a)) => (n, Some(a)),
        None => (spec, None),
    };
    let number = |a: Option<&str>, default: f64| -> Result<f64, InputError> {
        match a {
            None => Ok(default),
            Some(s) => s
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| InputError::new(format!("--root-depth: '{s}' is not a number"))),
        }
    };
    let strategy = match name {
        "manual" => RootDepth::Manual {
            z: number(arg, 0.0)?,
        },
        "velocity" => RootDepth::Velocity,
        "scale" => RootDepth::Scale {
            distance: number(arg, 10.0 * skeleton.rest_span().max(1e-9))?,
        },
        "contact" => {
            let joint = match arg {
                Some(j) => skeleton.index_of(j).ok_or_else(|| {
                    InputError::new(format!(
                        "--root-depth contact:{j}: the skeleton '{}' has no joint '{j}'",
                        skeleton.id
                    ))
                })?,
                None => *skeleton.contacts.first().ok_or_else(|| {
                    InputError::new("--root-depth contact: name a joint (contact:JOINT); the skeleton declares no contacts")
                })?,
            };
            RootDepth::Contact { joint }
        }
        other => {
            return Err(InputError::new(format!(
                "--root-depth: unknown strategy '{other}' (manual[:Z], contact[:JOINT], velocity, scale[:DISTANCE])"
            )))
        }
    };
    Ok(RootPlan::uniform(strategy))
}

/// Writes a file atomically: a temporary file beside it, flushed and synced, then renamed over.
/// What was there stays intact if anything fails. A target that is not a regular file (a
/// terminal, `/dev/null`, a pipe) is written into, never replaced.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write;
    // Not a regular file (a terminal, /dev/null, a pipe): write into it; never rename over it.
    if let Ok(meta) = std::fs::metadata(path) {
        if meta.is_dir() {
            return Err(InputError::new("is a folder, not a file")
                .in_file(path)
                .into());
        }
        if !meta.is_file() {
            return std::fs::OpenOptions::new()
                .write(true)
                .open(path)
                .and_then(|mut f| f.write_all(bytes))
                .map_err(|e| Error::io(path, e));
        }
    }
    crate::session::store::write_atomic(path, bytes, false)
}

/// Writes to a file, or to stdout for `-`/none.
pub fn write_output(out: Option<&Path>, text: &str) -> Result<()> {
    match out {
        Some(p) if p != Path::new("-") => write_atomic(p, text.as_bytes()),
        _ => {
            use std::io::Write;
            let mut so = std::io::stdout().lock();
            so.write_all(text.as_bytes())
                .and_then(|_| so.flush())
                .map_err(|e| Error::io("<stdout>", e))
        }
    }
}
