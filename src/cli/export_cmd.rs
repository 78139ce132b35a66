//! `celcap export`: a shot to BVH, glTF (+ .bin), GLB or celcap-positions/1.

use std::path::{Path, PathBuf};

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use super::solve_cmd::ShotArgs;
use crate::error::{InputError, Result};
use crate::export::{self, gltf, mesh, Format, Motion};
use crate::formats::positions;
use crate::skeleton::find_plugin;

#[derive(Debug, Args)]
pub struct ExportArgs {
    #[command(flatten)]
    pub shot: ShotArgs,
    /// Output format (default: from the output's extension).
    #[arg(short, long, value_enum)]
    pub format: Option<Format>,
    /// Output file (.bvh, .gltf with a .bin beside it, .glb, .json).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Mesh for glTF/GLB (.obj bound by proximity, or a skinned .gltf/.glb); default: the one
    /// the skeleton names, else a generated box per bone.
    #[arg(long, conflicts_with = "generated_mesh")]
    pub mesh: Option<PathBuf>,
    /// Use the generated box-per-bone mesh even when the skeleton names one.
    #[arg(long)]
    pub generated_mesh: bool,
    /// BVH frame rate (default: the shot's fps); key frames are filled with in-betweens.
    #[arg(long)]
    pub fps: Option<f64>,
    /// No progress bar.
    #[arg(short, long)]
    pub quiet: bool,
}

/// The BVH frame rates an export takes: the frame time `1 / fps` is written with 7 decimals.
const MIN_BVH_FPS: f64 = 1e-3;
const MAX_BVH_FPS: f64 = 1000.0;

fn bvh_fps_ok(fps: f64) -> bool {
    (MIN_BVH_FPS..=MAX_BVH_FPS).contains(&fps)
}

/// Frames from which an export shows a progress bar.
const PROGRESS_FROM: usize = 2000;

fn bar(total: usize, what: &str, quiet: bool) -> ProgressBar {
    if quiet || total < PROGRESS_FROM {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::new(total as u64);
    b.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    b.set_message(what.to_string());
    b
}

/// The mesh file to drive: --mesh, else the skeleton's own, resolved beside its plugin file (or
/// the input when the plugin is not a file).
fn mesh_path(a: &ExportArgs, skeleton: &crate::skeleton::Skeleton) -> Option<PathBuf> {
    if a.generated_mesh {
        return None;
    }
    if let Some(m) = &a.mesh {
        return Some(m.clone());
    }
    let name = skeleton.mesh.as_deref().filter(|m| !m.trim().is_empty())?;
    let base = a
        .shot
        .skeleton
        .as_deref()
        .and_then(|spec| find_plugin(spec).ok())
        .map(|p| PathBuf::from(p.origin()))
        .filter(|p| p.is_file())
        .or_else(|| Some(a.shot.input.clone()));
    let dir = base
        .as_deref()
        .and_then(Path::parent)
        .map(Path::to_path_buf)
        .unwrap_or_default();
    Some(dir.join(name))
}

pub fn run(a: &ExportArgs) -> Result<()> {
    let format = match a.format {
        Some(f) => f,
        None => a
            .output
            .extension()
            .and_then(|e| e.to_str())
            .and_then(Format::from_extension)
            .ok_or_else(|| {
                InputError::new(format!(
                    "{}: give --format bvh|gltf|glb|positions (the extension does not say)",
                    a.output.display()
                ))
            })?,
    };
    if let Some(f) = a.fps {
        if !bvh_fps_ok(f) {
            return Err(InputError::new(format!(
                "--fps must be a number from {MIN_BVH_FPS} to {MAX_BVH_FPS}"
            ))
            .into());
        }
    }
    let shot = a.shot.load()?;
    let spinner = if a.quiet || shot.frames.len() < PROGRESS_FROM {
        ProgressBar::hidden()
    } else {
        ProgressBar::new_spinner().with_message(format!("solving {} frames", shot.frames.len()))
    };
    spinner.enable_steady_tick(std::time::Duration::from_millis(100));
    let solved = shot.solve();
    spinner.finish_and_clear();
    let solved = solved?;
    super::solve_cmd::report(&solved, &shot, false);
    let skeleton = &shot.skeleton;
    let poses = &solved.solution.poses;
    if format == Format::Positions {
        let out = positions::frames_from_poses(poses, &shot.indices, &shot.output_times());
        return super::write_output(Some(&a.output), &positions::to_json(skeleton, &out));
    }
    let motion = Motion::from_poses(skeleton, poses, &shot.times);
    if motion.frames() == 0 {
        return Err(InputError::new("the shot has no frames to export")
            .in_file(&shot.source)
            .into());
    }
    match format {
        Format::Bvh => {
            let fps = a.fps.unwrap_or(shot.fps);
            if !bvh_fps_ok(fps) {
                // A frame time of 0 or infinity is no BVH.
                return Err(InputError::new(format!(
                    "the shot's frame rate ({fps:e} fps) is outside what a BVH export takes ({MIN_BVH_FPS} to {MAX_BVH_FPS}): give --fps"
                ))
                .in_file(&shot.source)
                .into());
            }
            let frames = ((motion.times[motion.frames() - 1] - motion.times[0]) * fps).min(1e15)
                as usize
                + 1;
            let pb = bar(frames, "BVH", a.quiet);
            let text = export::bvh_text(skeleton, &motion, fps, &mut |k| pb.set_position(k as u64))
                .ok_or_else(|| {
                    InputError::new(format!(
                        "the shot's times span {frames} frames at {fps} fps: more than a BVH of {} joints should hold ({} values)",
                        skeleton.len(),
                        export::MAX_BVH_VALUES
                    ))
                    .in_file(&shot.source)
                })?;
            pb.finish_and_clear();
            super::write_atomic(&a.output, text.as_bytes())
        }
        Format::Gltf | Format::Glb => {
            if skeleton.len() > u16::MAX as usize {
                return Err(InputError::new(format!(
                    "the skeleton has {} joints: a glTF skin holds at most {}",
                    skeleton.len(),
                    u16::MAX
                ))
                .into());
            }
            let mesh = mesh::for_skeleton(skeleton, mesh_path(a, skeleton).as_deref())?;
            let pb = bar(
                if motion.frames() >= PROGRESS_FROM {
                    skeleton.len()
                } else {
                    0
                },
                "glTF",
                a.quiet,
            );
            let bin_name = format!(
                "{}.bin",
                a.output
                    .file_stem()
                    .and_then(|s| s.to_str())
                    .unwrap_or("motion")
            );
            let uri = if format == Format::Glb {
                gltf::BufferUri::Glb
            } else {
                gltf::BufferUri::File(&bin_name)
            };
            let (root, bin) = gltf::try_build(skeleton, &motion, &mesh, uri, &mut |k| {
                pb.set_position(k as u64)
            })
            .map_err(|e| InputError::new(e).in_file(&shot.source))?;
            pb.finish_and_clear();
            if format == Format::Glb {
                let bytes = gltf::to_glb(&root, bin).map_err(crate::Error::Other)?;
                super::write_atomic(&a.output, &bytes)
            } else {
                let text = gltf::to_gltf_text(&root).map_err(crate::Error::Other)?;
                let bin_path = a
                    .output
                    .parent()
                    .map(|d| d.join(&bin_name))
                    .unwrap_or_else(|| PathBuf::from(&bin_name));
                super::write_atomic(&bin_path, &bin)?;
                super::write_atomic(&a.output, text.as_bytes())
            }
        }
        // Written above, before the rotations.
        Format::Positions => Ok(()),
    }
}
