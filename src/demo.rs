//! The bundled demo shot: a cartoon character doing jumping jacks, drawn in the cel look from a
//! real motion-capture clip (bundled), partly annotated so a newcomer sees the whole loop at once.
//! Its working copy lives in the user's data directory, never in the repository.

use std::path::{Path, PathBuf};

use glam::{DMat3, DVec2, DVec3};

use crate::error::{Error, InputError, Result};
use crate::render::{render_pose, CapsuleFigure, Style, View};
use crate::retarget::{joint_map, retarget_frame};
use crate::session::store::SessionStore;
use crate::session::{BitSource, FrameAnnotation, FrameSource, JointMark, SessionFile};
use crate::skeleton::{bvh, load_skeleton, Skeleton};
use crate::solve::{Depth, OrbitCamera};

/// The motion the demo's drawings come from (real motion capture, MIT licensed).
const MOTION: &str = include_str!("../tests/data/jumping_jacks.bvh");

/// Which joint of the motion each cartoon joint follows.
const MAP: &[(&str, &str)] = &[
    ("Hips", "Hips"),
    ("Chest", "Chest2"),
    ("Neck", "Neck"),
    ("LeftShoulder", "LeftShoulder"),
    ("LeftElbow", "LeftElbow"),
    ("LeftHand", "LeftWrist"),
    ("RightShoulder", "RightShoulder"),
    ("RightElbow", "RightElbow"),
    ("RightHand", "RightWrist"),
    ("LeftHip", "LeftHip"),
    ("LeftKnee", "LeftKnee"),
    ("LeftFoot", "LeftAnkle"),
    ("LeftToe", "LeftToe"),
    ("RightHip", "RightHip"),
    ("RightKnee", "RightKnee"),
    ("RightFoot", "RightAnkle"),
    ("RightToe", "RightToe"),
];

/// The demo's shape.
pub const DRAWINGS: usize = 24;
/// Each drawing is held for two frames ("on twos").
pub const HOLD: usize = 2;
pub const FPS: f64 = 24.0;
pub const WIDTH: u32 = 640;
pub const HEIGHT: u32 = 480;
/// The angle the cartoon is drawn from (a three-quarter view reads as 3D).
pub const DRAWN_FROM: OrbitCamera = OrbitCamera {
    yaw_deg: 25.0,
    pitch_deg: 5.0,
};
/// Drawings that come annotated (key frames): the first with every near/far bit set by the user,
/// the others with clicks only (their bits are proposed). The rest is left to the newcomer.
const ANNOTATED: &[(usize, bool)] = &[(0, true), (4, false), (8, false)];

/// The default place for the demo's working copy: `$CELCAP_DATA_DIR/demo`, else
/// `$XDG_DATA_HOME/celcap/demo`, else `~/.local/share/celcap/demo`.
pub fn default_dir() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os("CELCAP_DATA_DIR") {
        return Some(PathBuf::from(d).join("demo"));
    }
    let base = std::env::var_os("XDG_DATA_HOME")
        .map(PathBuf::from)
        .filter(|p| p.is_absolute())
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")))?;
    Some(base.join("celcap").join("demo"))
}

/// The demo's cartoon poses (one per drawing), in the drawing camera's world.
pub fn poses(cartoon: &Skeleton) -> Result<Vec<Vec<DVec3>>> {
    let data = bvh::parse(MOTION, "jumping_jacks").map_err(|e| e.in_file("<bundled motion>"))?;
    let map = joint_map(cartoon, &data.skeleton, MAP);
    // The clip's skeleton is about 33 units tall; the cartoon about 2.7.
    let scale = cartoon.rest_span() / data.skeleton.rest_span().max(1e-9);
    let step = (data.frame_count() / DRAWINGS).max(1);
    Ok((0..DRAWINGS)
        .map(|d| {
            let f = (d * step).min(data.frame_count().saturating_sub(1));
            retarget_frame(
                cartoon,
                &map,
                &data.world_transforms(f),
                DMat3::IDENTITY,
                scale,
            )
        })
        .collect())
}

/// Builds the demo in `dir` (its pictures and `demo.yaml`) and returns the session's path.
/// An existing demo is kept unless `fresh`; a fresh copy moves the old one aside
/// (`demo.old-N`), so nothing the user did is lost.
pub fn prepare(dir: &Path, fresh: bool) -> Result<PathBuf> {
    let session = dir.join("demo.yaml");
    if session.exists() && !fresh {
        return Ok(session);
    }
    if dir.exists() && fresh {
        let mut n = 1;
        let aside = loop {
            let p = dir.with_file_name(format!(
                "{}.old-{n}",
                dir.file_name().and_then(|s| s.to_str()).unwrap_or("demo")
            ));
            if !p.exists() {
                break p;
            }
            n += 1;
        };
        std::fs::rename(dir, &aside).map_err(|e| Error::io(dir, e))?;
        eprintln!("celcap: the previous demo is kept in {}", aside.display());
    }
    let frames_dir = dir.join("frames");
    std::fs::create_dir_all(&frames_dir).map_err(|e| Error::io(&frames_dir, e))?;
    let cartoon = load_skeleton("cartoon")?;
    let poses = poses(&cartoon)?;
    let figure = CapsuleFigure::new(&cartoon);
    let opt: Vec<Vec<Option<DVec3>>> = poses
        .iter()
        .map(|p| p.iter().map(|&q| Some(q)).collect())
        .collect();
    let refs: Vec<&[Option<DVec3>]> = opt.iter().map(|p| p.as_slice()).collect();
    let size = DVec2::new(WIDTH as f64, HEIGHT as f64);
    let view = View::fit(&figure, &refs, DRAWN_FROM, size, 40.0);
    let style = Style::for_size(WIDTH, HEIGHT);
    for (d, pose) in refs.iter().enumerate() {
        let pm = render_pose(&figure, pose, &view, &style, WIDTH, HEIGHT)
            .ok_or_else(|| Error::Other("cannot draw the demo's pictures".into()))?;
        let path = frames_dir.join(format!("drawing_{:03}.png", d + 1));
        let png = crate::render::output::encode_png(&crate::render::to_image(pm))?;
        std::fs::write(&path, png).map_err(|e| Error::io(&path, e))?;
    }
    let mut file = SessionFile::new(
        "cartoon",
        FrameSource {
            frames: Some("frames".into()),
            fps: FPS,
            frame_count: None,
            hold: HOLD,
            holds: Default::default(),
        },
    );
    for &(d, with_bits) in ANNOTATED {
        let mut ann = FrameAnnotation {
            key: true,
            ..Default::default()
        };
        let q: Vec<DVec3> = poses[d].iter().map(|&p| DRAWN_FROM.view(p)).collect();
        for (j, joint) in cartoon.joints.iter().enumerate() {
            let uv = view.viewport.to_pixel(q[j]);
            // Clicks to a tenth of a pixel, as a careful animator would place them.
            let r = |x: f64| (x * 10.0).round() / 10.0;
            let depth = joint
                .parent
                .filter(|_| with_bits)
                .map(|p| (Depth::from_dz(q[j].z - q[p].z), BitSource::User));
            ann.joints.insert(
                joint.name.clone(),
                JointMark {
                    at: Some([r(uv.x), r(uv.y)]),
                    depth,
                    occluded: false,
                },
            );
        }
        file.frames.insert(d * HOLD, ann);
    }
    if session.exists() {
        return Err(InputError::new("already exists").in_file(&session).into());
    }
    let store = SessionStore::create(&session, file)?;
    drop(store);
    Ok(session)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_demo_is_built_and_solves_close_to_its_motion() {
        let dir = tempfile::tempdir().unwrap();
        let demo = dir.path().join("demo");
        let path = prepare(&demo, false).unwrap();
        assert_eq!(
            std::fs::read_dir(demo.join("frames")).unwrap().count(),
            DRAWINGS
        );
        // Opening it again keeps it; a fresh copy moves the old one aside.
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(prepare(&demo, false).unwrap(), path);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
        prepare(&demo, true).unwrap();
        assert!(dir.path().join("demo.old-1/demo.yaml").exists());
        let (store, _) = SessionStore::open(&path).unwrap();
        assert_eq!(store.session.frame_count, DRAWINGS * HOLD);
        let solved = store.session.solve().unwrap();
        // The first key frame, with every bit, comes back as the cartoon pose (root-relative).
        let cartoon = load_skeleton("cartoon").unwrap();
        let truth: Vec<DVec3> = poses(&cartoon).unwrap()[0]
            .iter()
            .map(|&p| DRAWN_FROM.view(p))
            .collect();
        let got = &solved.solution.poses[0].joints;
        let root = got[0].unwrap();
        let span = cartoon.rest_span();
        for j in 0..cartoon.len() {
            let e = ((got[j].unwrap() - root) - (truth[j] - truth[0])).length();
            assert!(e < 0.05 * span, "joint {}: {e}", cartoon.name(j));
        }
    }
}
