//! `celcap new` (an empty session over a folder of pictures) and `celcap import` (a session from
//! 2D joints: celcap-keypoints/1, COCO, OpenPose, AnimatedDrawings char_cfg.yaml).

use std::path::{Path, PathBuf};

use clap::Args;

use crate::error::{InputError, Result};
use crate::session::import::{read_input, skeleton_field, to_session, InputKind, JointMap};
use crate::session::source::{is_glob, list_pictures};
use crate::session::{FrameSource, SessionFile, SessionStore};
use crate::skeleton::load_skeleton;

#[derive(Debug, Args)]
pub struct NewArgs {
    /// The session file to create (.yaml); an existing file is never overwritten.
    pub session: PathBuf,
    /// The skeleton: a plugin id or a .yaml/.bvh file.
    #[arg(short, long)]
    pub skeleton: String,
    /// The pictures: a folder of PNG/JPEG frames or a glob (`frames/*.png`).
    #[arg(long)]
    pub frames: String,
    /// Frames per second.
    #[arg(long, default_value_t = 24.0)]
    pub fps: f64,
    /// Frames each picture is shown for (2: "on twos").
    #[arg(long, default_value_t = 1)]
    pub hold: usize,
}

#[derive(Debug, Args)]
pub struct ImportArgs {
    /// celcap-keypoints/1 JSON, COCO keypoints JSON, an OpenPose JSON file or folder of them, or
    /// an AnimatedDrawings char_cfg.yaml.
    pub input: PathBuf,
    /// The skeleton: a plugin id or a .yaml/.bvh file.
    #[arg(short, long)]
    pub skeleton: String,
    /// The session file to write; an existing file is never overwritten.
    #[arg(short, long)]
    pub output: PathBuf,
    /// What the input is (default: guessed): keypoints, coco, openpose, char_cfg.
    #[arg(long)]
    pub from: Option<String>,
    /// Joint-name map: SKELETON_JOINT=SOURCE (repeatable; SOURCE may be `a+b` or `0.3*a+0.7*b`),
    /// or a YAML file of `SKELETON_JOINT: SOURCE` lines.
    #[arg(long)]
    pub map: Vec<String>,
    /// Pictures for the session: a folder or glob of PNG/JPEG frames.
    #[arg(long)]
    pub frames: Option<String>,
    /// Frames per second (overrides the input's).
    #[arg(long)]
    pub fps: Option<f64>,
}

fn check_fps(fps: f64) -> Result<()> {
    if fps.is_finite() && fps > 0.0 {
        Ok(())
    } else {
        Err(InputError::new(format!("--fps must be a positive number, not {fps}")).into())
    }
}

/// A `--frames` argument (relative to the current folder) as the session stores it (relative to
/// the session's folder); checks there are pictures.
fn frames_field(frames: &str, session: &Path) -> Result<String> {
    list_pictures(Path::new("."), frames)?;
    let base = crate::session::file::base_dir(session);
    let rel = |p: &Path| {
        crate::session::import::relative_to(p, &base)
            .to_string_lossy()
            .replace('\\', "/")
    };
    Ok(if is_glob(frames) {
        match frames.rfind('/') {
            Some(i) => format!("{}/{}", rel(Path::new(&frames[..i])), &frames[i + 1..]),
            None => {
                let d = rel(Path::new("."));
                if d == "." {
                    frames.to_string()
                } else {
                    format!("{d}/{frames}")
                }
            }
        }
    } else {
        rel(Path::new(frames))
    })
}

pub fn run_new(a: &NewArgs) -> Result<()> {
    check_fps(a.fps)?;
    if a.hold == 0 {
        return Err(InputError::new("--hold must be at least 1").into());
    }
    if a.session.exists() {
        return Err(InputError::new("already exists; not overwriting it")
            .in_file(&a.session)
            .into());
    }
    load_skeleton(&a.skeleton)?;
    let source = FrameSource {
        frames: Some(frames_field(&a.frames, &a.session)?),
        fps: a.fps,
        hold: a.hold,
        ..FrameSource::default()
    };
    let file = SessionFile::new(&skeleton_field(&a.skeleton, &a.session), source);
    let store = SessionStore::create(&a.session, file)?;
    eprintln!(
        "celcap: created {}: skeleton '{}', {} pictures, {} frames",
        a.session.display(),
        store.session.skeleton.id,
        store.pictures.pictures.len(),
        store.session.frame_count
    );
    Ok(())
}

pub fn run_import(a: &ImportArgs) -> Result<()> {
    if a.output.exists() {
        return Err(InputError::new("already exists; not overwriting it")
            .in_file(&a.output)
            .into());
    }
    let kind = a.from.as_deref().map(str::parse::<InputKind>).transpose()?;
    let skeleton = load_skeleton(&a.skeleton)?;
    let map = if a.map.is_empty() {
        None
    } else {
        let mut m = JointMap::default();
        for entry in &a.map {
            if entry.contains('=') {
                m.add_entry(entry)?;
            } else {
                let f = JointMap::read(Path::new(entry))?;
                m.entries.extend(f.entries);
            }
        }
        Some(m)
    };
    let imported = read_input(&a.input, kind)?;
    let (mut file, warnings) = to_session(
        &imported,
        &skeleton,
        &skeleton_field(&a.skeleton, &a.output),
        map.as_ref(),
    )
    .map_err(|e| match e {
        crate::Error::Input(ie) => ie.in_file(&a.input).into(),
        other => other,
    })?;
    if let Some(fps) = a.fps {
        check_fps(fps)?;
        file.source.fps = fps;
    }
    if let Some(fr) = &a.frames {
        file.source.frames = Some(frames_field(fr, &a.output)?);
    } else if imported.kind == "char_cfg" {
        // The drawing beside its char_cfg.yaml is the picture.
        let dir = a.input.parent().unwrap_or(Path::new("."));
        if dir.join("texture.png").is_file() {
            let d = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            };
            let spec = format!("{}/texture.png", d.display());
            file.source.frames = Some(frames_field(&spec, &a.output)?);
        }
    }
    if file.source.frames.is_some() {
        // The pictures count the frames.
        file.source.frame_count = None;
    }
    for w in &warnings {
        eprintln!("celcap: {}: {w}", a.input.display());
    }
    let store = SessionStore::create(&a.output, file)?;
    let keys = store.session.file.key_frames().len();
    eprintln!(
        "celcap: wrote {}: {} frames ({} key frames), skeleton '{}'",
        a.output.display(),
        store.session.frame_count,
        keys,
        store.session.skeleton.id
    );
    Ok(())
}
