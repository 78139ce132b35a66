//! A shot loaded from any input the command line takes (a celcap-keypoints/1 file today; an
//! annotation session too): the skeleton, the observations of every frame, the times and the
//! user's solve options. Every command that solves (solve, export, render) starts here.

use std::path::{Path, PathBuf};

use crate::error::{Error, InputError, Result};
use crate::formats::read_keypoints;
use crate::skeleton::{load_skeleton, Skeleton};
use crate::solve::{solve_observations, FrameObs, SolveOptions, Solved};

/// Everything needed to solve and export one shot.
#[derive(Debug, Clone)]
pub struct Shot {
    pub skeleton: Skeleton,
    /// One per output frame, in order.
    pub frames: Vec<FrameObs>,
    /// The frame numbers to write (the input's `index`).
    pub indices: Vec<usize>,
    /// Seconds per frame.
    pub times: Vec<f64>,
    /// Whether the input gave times (else they come from the fps).
    pub times_given: bool,
    pub fps: f64,
    pub options: SolveOptions,
    /// The picture of each frame, when the input has pictures (sessions).
    pub images: Vec<Option<PathBuf>>,
    /// The input file.
    pub source: PathBuf,
    /// For a session: how each frame got its joints, and what loading it found.
    pub session: Option<SessionShot>,
}

/// What a shot loaded from a session knows beyond its observations.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SessionShot {
    /// Per frame: key, own clicks, in-between, or nothing.
    pub status: Vec<crate::session::FrameStatus>,
    /// Per frame and joint, whether the animator can give the bit there
    /// ([`crate::session::Session::can_give_bit`]).
    pub bits_to_give: Vec<Vec<bool>>,
    /// Unsaved journal edits included (the session is open elsewhere or a run ended unsaved).
    pub journal_edits: usize,
    pub warnings: Vec<String>,
}

/// Default frame rate when the input gives none.
pub const DEFAULT_FPS: f64 = 24.0;

/// Loads a shot. `skeleton` is required for keypoints files (they do not name one); `-` is a
/// keypoints file on standard input.
pub fn load_shot(input: &Path, skeleton: Option<&str>) -> Result<Shot> {
    if crate::formats::is_stdin(input) {
        return load_keypoints_shot(input, skeleton);
    }
    let ext = input
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "json" => load_keypoints_shot(input, skeleton),
        "yaml" | "yml" => load_session_shot(input, skeleton),
        _ => Err(InputError::new(format!(
            "don't know how to read '.{ext}' here (expected a celcap-keypoints/1 .json file or a celcap-session/1 .yaml session)"
        ))
        .in_file(input)
        .into()),
    }
}

fn load_keypoints_shot(input: &Path, skeleton: Option<&str>) -> Result<Shot> {
    let spec = skeleton.ok_or_else(|| {
        InputError::new("a keypoints file names no skeleton: give --skeleton ID|FILE")
            .in_file(input)
    })?;
    let skeleton = load_skeleton(spec)?;
    let kp = read_keypoints(input)?;
    let frames = kp.observations(&skeleton).map_err(|e| e.in_file(input))?;
    let unknown = kp.unknown_joints(&skeleton);
    if !unknown.is_empty() {
        eprintln!(
            "celcap: {}: ignoring joints the skeleton '{}' does not have: {}",
            input.display(),
            skeleton.id,
            unknown.join(", ")
        );
    }
    let sorted = kp.sorted_frames();
    let fps = kp.fps.unwrap_or(DEFAULT_FPS);
    let times: Vec<f64> = sorted.iter().map(|f| kp.time_of(f)).collect();
    let times_given = kp.fps.is_some() || sorted.iter().all(|f| f.time.is_some());
    Ok(Shot {
        indices: sorted.iter().map(|f| f.index).collect(),
        images: vec![None; frames.len()],
        frames,
        times,
        times_given,
        fps,
        options: SolveOptions {
            pixels_per_unit: kp.pixels_per_unit,
            ..Default::default()
        },
        skeleton,
        source: input.to_path_buf(),
        session: None,
    })
}

/// A session: every frame (in-betweens interpolated), times from its fps, options from its
/// settings, pictures from its frame source. Unsaved journal edits are included. The skeleton is
/// the session's; a `--skeleton` that names another is refused.
fn load_session_shot(input: &Path, skeleton: Option<&str>) -> Result<Shot> {
    let (session, pictures, mut warnings, journal_edits) =
        crate::session::store::load_current(input)?;
    if let Some(spec) = skeleton {
        let other = load_skeleton(spec)?;
        if other.joints != session.skeleton.joints {
            return Err(InputError::new(format!(
                "the session names its skeleton ('{}'); --skeleton '{spec}' is a different one (leave --skeleton out for sessions)",
                session.file.skeleton
            ))
            .in_file(input)
            .into());
        }
    }
    if journal_edits > 0 {
        warnings.push(format!(
            "includes {journal_edits} unsaved edits from the session's journal"
        ));
    }
    let frames = session.observations();
    let n = frames.len();
    let status = session.frame_statuses();
    let bits_to_give = session.bits_to_give();
    Ok(Shot {
        indices: (0..n).collect(),
        images: (0..n)
            .map(|f| pictures.picture(f).map(Path::to_path_buf))
            .collect(),
        times: session.times(),
        times_given: true,
        fps: session.file.source.fps,
        options: session.solve_options(),
        frames,
        skeleton: session.skeleton,
        source: input.to_path_buf(),
        session: Some(SessionShot {
            status,
            bits_to_give,
            journal_edits,
            warnings,
        }),
    })
}

impl Shot {
    /// Solves the shot with its options.
    pub fn solve(&self) -> Result<Solved> {
        solve_observations(&self.skeleton, &self.frames, &self.times, &self.options).ok_or_else(|| {
            Error::from(
                InputError::new(
                    "no scale: no pixels_per_unit given and no clicked bone to estimate it from (give --pixels-per-unit)",
                )
                .in_file(&self.source),
            )
        })
    }

    /// Output times: as given, else from the fps.
    pub fn output_times(&self) -> Vec<Option<f64>> {
        self.times.iter().map(|&t| Some(t)).collect()
    }
}
