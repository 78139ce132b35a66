//! `celcap render`: the solved motion drawn from a new angle, to numbered PNG frames or an
//! animated GIF, with a progress bar on a terminal.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::mpsc;

use clap::Args;
use glam::{DVec2, DVec3};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use super::solve_cmd::ShotArgs;
use crate::error::{Error, InputError, Result};
use crate::render::output::{encode_png, gif_delays, GifPalette, GifWriter};
use crate::render::{CapsuleFigure, Figure, Framing, OriginalPanel, RenderJob, Style, View};
use crate::solve::OrbitCamera;

#[derive(Debug, Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub shot: ShotArgs,
    /// View yaw in degrees: the figure turns about the vertical axis (90: what faced the camera
    /// faces right).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub yaw: f64,
    /// View pitch in degrees (positive looks down from above).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub pitch: f64,
    /// The frames to draw, by the input's frame index: A..B (B left out), A..=B, A.., ..B or N.
    /// Default: all.
    #[arg(long)]
    pub frames: Option<String>,
    /// Size of the new view in pixels, WxH (side by side doubles the width).
    #[arg(long, default_value = "512x512")]
    pub size: String,
    /// Framing: `shot` keeps one fixed view (the figure's travel shows), `follow` keeps the root
    /// in the middle, `auto` follows only when a fixed view would draw the figure less than half
    /// as big.
    #[arg(long, value_enum, default_value_t = FramingArg::Auto)]
    pub framing: FramingArg,
    /// Side by side: the original frame (its picture when the input has one, else the solved
    /// pose from the original camera) on the left, the new view on the right.
    #[arg(long)]
    pub side_by_side: bool,
    /// Output: a directory for numbered PNG frames (made if missing), a .gif file for an
    /// animation at the shot's frame rate, or a .png file when one frame is drawn.
    #[arg(short, long)]
    pub output: PathBuf,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FramingArg {
    Auto,
    Shot,
    Follow,
}

impl From<FramingArg> for Framing {
    fn from(f: FramingArg) -> Framing {
        match f {
            FramingArg::Auto => Framing::Auto,
            FramingArg::Shot => Framing::Shot,
            FramingArg::Follow => Framing::Follow,
        }
    }
}

/// Where the frames go.
enum Target {
    Dir(PathBuf),
    Gif(PathBuf),
    Png(PathBuf),
}

/// Largest side accepted, pixels (a GIF's limit is 65535; this keeps memory sane).
const MAX_SIDE: u32 = 8192;

pub fn run(a: &RenderArgs) -> Result<()> {
    let (width, height) = parse_size(&a.size)?;
    if !(a.yaw.is_finite() && a.pitch.is_finite()) {
        return Err(InputError::new("--yaw and --pitch must be numbers (degrees)").into());
    }
    let target = target(&a.output)?;
    let shot = a.shot.load()?;
    let solved = shot.solve()?;
    super::solve_cmd::report(&solved, &shot, false);

    let selected: Vec<usize> = match &a.frames {
        None => (0..shot.indices.len()).collect(),
        Some(spec) => {
            let (lo, hi) = parse_frames(spec)?;
            (0..shot.indices.len())
                .filter(|&k| shot.indices[k] >= lo && shot.indices[k] < hi)
                .collect()
        }
    };
    if selected.is_empty() {
        return Err(InputError::new(format!(
            "no frame to draw: the input has {} frames{}",
            shot.indices.len(),
            match (&a.frames, shot.indices.first(), shot.indices.last()) {
                (Some(_), Some(f), Some(l)) => format!(", numbered {f} to {l}"),
                _ => String::new(),
            }
        ))
        .in_file(&shot.source)
        .into());
    }
    if let Target::Png(p) = &target {
        if selected.len() != 1 {
            return Err(InputError::new(format!(
                "{}: a .png output holds one frame and {} are selected: give a directory for numbered frames, a .gif, or --frames N",
                p.display(),
                selected.len()
            ))
            .into());
        }
    }

    let figure = CapsuleFigure::new(&shot.skeleton);
    if let Some(mesh) = &shot.skeleton.mesh {
        eprintln!("celcap: drawing per-bone capsules: the bound mesh '{mesh}' is not drawn yet");
    }
    let poses: Vec<&[Option<DVec3>]> = solved
        .solution
        .poses
        .iter()
        .map(|p| p.joints.as_slice())
        .collect();
    let style = Style::for_size(width, height);
    let size = DVec2::new(width as f64, height as f64);
    let margin = 0.04 * width.min(height) as f64 + style.outline_px as f64;
    let camera = OrbitCamera::new(a.yaw, a.pitch);
    let (views, framing) = View::fit_shot(&figure, &poses, camera, size, margin, a.framing.into());
    if a.framing == FramingArg::Auto && framing == Framing::Follow {
        eprintln!(
            "celcap: the figure travels far: the view follows its root (--framing shot keeps one fixed view)"
        );
    }
    let original = a.side_by_side.then(|| {
        if shot.images.iter().all(|i| i.is_none()) {
            eprintln!(
                "celcap: the input has no frame pictures: the left panel shows the solved pose from the original camera"
            );
        }
        OriginalPanel {
            images: shot.images.clone(),
            clicks: shot.frames.clone(),
            views: View::fit_shot(&figure, &poses, OrbitCamera::default(), size, margin, framing).0,
        }
    });
    let job = RenderJob {
        figure: &figure,
        poses,
        views,
        style,
        width,
        height,
        original,
    };
    let (ow, oh) = job.output_size();
    if let Target::Gif(_) = &target {
        if ow > u16::MAX as u32 || oh > u16::MAX as u32 {
            return Err(InputError::new("a GIF is at most 65535 pixels wide").into());
        }
    }

    let bar = progress(selected.len() as u64);
    let result = match &target {
        Target::Dir(dir) => write_frames(&job, &selected, &shot.indices, dir, &bar),
        Target::Png(path) => job
            .render(selected[0])
            .and_then(|img| encode_png(&img))
            .and_then(|png| {
                bar.inc(1);
                super::write_atomic(path, &png)
            }),
        Target::Gif(path) => {
            let times: Vec<f64> = selected.iter().map(|&k| shot.times[k]).collect();
            let (delays, clamped) = gif_delays(&times, shot.fps);
            if clamped {
                eprintln!(
                    "celcap: a GIF shows at most 50 frames a second: some frames are held for 2/100 s"
                );
            }
            write_gif(&job, &figure, &selected, &delays, path, &bar)
        }
    };
    bar.finish_and_clear();
    result?;
    let what = match &target {
        Target::Dir(d) => format!("{} PNG frames to {}", selected.len(), d.display()),
        Target::Gif(p) => format!("a {}-frame GIF to {}", selected.len(), p.display()),
        Target::Png(p) => format!("1 frame to {}", p.display()),
    };
    eprintln!(
        "celcap: wrote {what} ({ow}x{oh}, yaw {} pitch {})",
        a.yaw, a.pitch
    );
    Ok(())
}

/// A progress bar on stderr, hidden when stderr is not a terminal.
fn progress(n: u64) -> ProgressBar {
    let target = if std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let bar = ProgressBar::with_draw_target(Some(n), target);
    if let Ok(s) = ProgressStyle::with_template(
        "rendering {bar:40} {pos}/{len} frames, {elapsed} ({eta} left)",
    ) {
        bar.set_style(s);
    }
    bar
}

/// A folder of this run's frames inside the output folder, removed when dropped.
struct Staging(PathBuf);

impl Staging {
    fn new(dir: &Path) -> Result<Staging> {
        let stamp = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let p = dir.join(format!(".celcap-render-{}-{stamp}", std::process::id()));
        std::fs::create_dir(&p).map_err(|e| Error::io(&p, e))?;
        Ok(Staging(p))
    }
    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The PNG frames, rendered and encoded on every core, each written atomically.
fn write_frames(
    job: &RenderJob,
    selected: &[usize],
    indices: &[usize],
    dir: &Path,
    bar: &ProgressBar,
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let digits = indices
        .iter()
        .max()
        .map_or(1, |m| m.to_string().len())
        .max(5);
    let name = |k: usize| format!("frame_{:0digits$}.png", indices[k]);
    // Every frame goes to a staging folder inside `dir` first and is moved into place only when
    // all of them rendered: a bad picture at frame 900 leaves the folder as it was, not half of
    // this run over half of the last one. (Dropping the staging folder removes it.)
    let staging = Staging::new(dir)?;
    selected.par_iter().try_for_each(|&k| -> Result<()> {
        let img = job.render(k)?;
        let png = encode_png(&img)?;
        super::write_atomic(&staging.path().join(name(k)), &png)?;
        bar.inc(1);
        Ok(())
    })?;
    for &k in selected {
        let to = dir.join(name(k));
        std::fs::rename(staging.path().join(name(k)), &to).map_err(|e| Error::io(&to, e))?;
    }
    // Frames of an earlier run stay (nothing of the user's is deleted), but say so.
    let ours: std::collections::HashSet<String> = selected.iter().map(|&k| name(k)).collect();
    let others = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .filter_map(|e| e.file_name().into_string().ok())
                .filter(|n| n.starts_with("frame_") && n.ends_with(".png") && !ours.contains(n))
                .count()
        })
        .unwrap_or(0);
    if others > 0 {
        eprintln!(
            "celcap: {} also holds {others} other frame_*.png files, not from this run",
            dir.display()
        );
    }
    Ok(())
}

/// The animated GIF: frames drawn, indexed into one palette and compressed on every core in
/// batches, while another thread writes the previous batch in order; written atomically at the
/// end.
fn write_gif(
    job: &RenderJob,
    figure: &dyn Figure,
    selected: &[usize],
    delays: &[u32],
    path: &Path,
    bar: &ProgressBar,
) -> Result<()> {
    let mut keep = vec![job.style.background, job.style.ink, [0xff, 0xe0, 0x40]];
    keep.extend(figure.colours());
    let palette = GifPalette::new(&keep);
    let (w, h) = job.output_size();
    let batch = 8 * rayon::current_num_threads().max(1);
    let (tx, rx) = mpsc::sync_channel::<Vec<gif::Frame<'static>>>(1);
    std::thread::scope(|s| -> Result<()> {
        let palette = &palette;
        let writer = s.spawn(move || -> Result<Vec<u8>> {
            let mut gif = GifWriter::new(Vec::new(), w, h, palette)?;
            for frames in rx {
                for f in &frames {
                    gif.push(f)?;
                    bar.inc(1);
                }
            }
            gif.finish()
        });
        let mut failed = None;
        for (chunk, delays) in selected.chunks(batch).zip(delays.chunks(batch)) {
            let frames: Result<Vec<_>> = chunk
                .par_iter()
                .zip(delays.par_iter())
                .map(|(&k, &cs)| palette.frame(&job.render(k)?, cs))
                .collect();
            match frames {
                Ok(f) => {
                    if tx.send(f).is_err() {
                        break; // the writer failed: its error is reported below
                    }
                }
                Err(e) => {
                    failed = Some(e);
                    break;
                }
            }
        }
        drop(tx);
        let bytes = writer
            .join()
            .map_err(|_| Error::Other("the GIF writer stopped".into()))??;
        if let Some(e) = failed {
            return Err(e);
        }
        super::write_atomic(path, &bytes)
    })
}

fn target(out: &Path) -> Result<Target> {
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("gif") => Ok(Target::Gif(out.to_path_buf())),
        Some("png") => Ok(Target::Png(out.to_path_buf())),
        Some(e @ ("jpg" | "jpeg" | "webp" | "bmp" | "tif" | "tiff" | "apng" | "mp4" | "avi" | "mov" | "webm")) => {
            Err(InputError::new(format!(
                "{}: cannot write .{e}: give a directory for numbered PNG frames, a .gif, or a .png for one frame",
                out.display()
            ))
            .into())
        }
        _ => {
            if out.exists() && !out.is_dir() {
                return Err(InputError::new(format!(
                    "{}: exists and is not a directory (give a directory for PNG frames, or a .gif or .png file)",
                    out.display()
                ))
                .into());
            }
            Ok(Target::Dir(out.to_path_buf()))
        }
    }
}

/// `WxH`, each side 1 to 8192 pixels.
pub fn parse_size(s: &str) -> Result<(u32, u32), InputError> {
    let bad = || {
        InputError::new(format!(
            "--size '{s}': expected WxH in pixels, e.g. 512x512"
        ))
    };
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
        return Err(InputError::new(format!(
            "--size '{s}': each side must be 1 to {MAX_SIDE} pixels"
        )));
    }
    Ok((w, h))
}

/// A frame range as a half-open `[lo, hi)` of frame indices: `A..B`, `A..=B`, `A..`, `..B`, `N`.
pub fn parse_frames(s: &str) -> Result<(usize, usize), InputError> {
    let bad = || {
        InputError::new(format!(
            "--frames '{s}': expected A..B (B left out), A..=B, A.., ..B or a frame number"
        ))
    };
    let num = |t: &str| t.trim().parse::<usize>().map_err(|_| bad());
    let s = s.trim();
    let (lo, hi) = if let Some((a, b)) = s.split_once("..=") {
        let lo = if a.trim().is_empty() { 0 } else { num(a)? };
        (lo, num(b)?.checked_add(1).ok_or_else(bad)?)
    } else if let Some((a, b)) = s.split_once("..") {
        let lo = if a.trim().is_empty() { 0 } else { num(a)? };
        let hi = if b.trim().is_empty() {
            usize::MAX
        } else {
            num(b)?
        };
        (lo, hi)
    } else {
        let n = num(s)?;
        (n, n.checked_add(1).ok_or_else(bad)?)
    };
    if lo >= hi {
        return Err(InputError::new(format!(
            "--frames '{s}': the range is empty"
        )));
    }
    Ok((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_ranges() {
        assert_eq!(parse_frames("3..7").unwrap(), (3, 7));
        assert_eq!(parse_frames("3..=7").unwrap(), (3, 8));
        assert_eq!(parse_frames("..7").unwrap(), (0, 7));
        assert_eq!(parse_frames("4..").unwrap(), (4, usize::MAX));
        assert_eq!(parse_frames("5").unwrap(), (5, 6));
        assert!(parse_frames("7..3").is_err());
        assert!(parse_frames("a..b").is_err());
        assert!(parse_frames("").is_err());
    }

    #[test]
    fn sizes() {
        assert_eq!(parse_size("640x480").unwrap(), (640, 480));
        assert!(parse_size("0x10").is_err());
        assert!(parse_size("640").is_err());
        assert!(parse_size("99999x10").is_err());
    }
}
