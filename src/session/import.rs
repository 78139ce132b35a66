//! Turning imported 2D joints (COCO, OpenPose, AnimatedDrawings, celcap-keypoints/1) into a
//! session: the source's joint names mapped onto the skeleton's, every frame with joints a key.
//!
//! A joint-name map says, per skeleton joint, which source points give it: `Hips=MidHip`, or a
//! mean `Hips=left_hip+right_hip`, or weights `Chest=0.63*Neck+0.37*MidHip`. Skeleton joints the
//! map does not name take a source joint of the same name. Without a map, the names are taken as
//! they are when any match; else a built-in map for the source (COCO-17, OpenPose BODY_25 and
//! COCO-18, AnimatedDrawings) onto the `human` skeleton's names is used.

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{line_of, InputError, Result};
use crate::formats::imported::{Imported, ImportedFrame, Point2};
use crate::formats::{char_cfg, coco, keypoints, openpose, read_text};
use crate::skeleton::Skeleton;

use super::model::{BitSource, FrameAnnotation, FrameSource, JointMark, SessionFile};

/// Skeleton joint -> weighted source joints.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointMap {
    pub entries: BTreeMap<String, Vec<(String, f64)>>,
}

impl JointMap {
    /// Parses one `Target=expr` entry.
    pub fn add_entry(&mut self, entry: &str) -> Result<(), InputError> {
        let (t, e) = entry.split_once('=').ok_or_else(|| {
            InputError::new(format!(
                "--map '{entry}': expected SKELETON_JOINT=SOURCE (e.g. Hips=left_hip+right_hip)"
            ))
        })?;
        self.add(t.trim(), e.trim())
    }

    /// Adds `target = expr` where expr is `a`, `a+b`, `0.3*a+0.7*b`.
    pub fn add(&mut self, target: &str, expr: &str) -> Result<(), InputError> {
        let bad = |m: &str| InputError::new(format!("map entry '{target}: {expr}': {m}"));
        if target.is_empty() {
            return Err(bad("no skeleton joint named"));
        }
        let mut terms = Vec::new();
        for term in expr.split('+') {
            let term = term.trim();
            let (w, name) = match term.split_once('*') {
                Some((w, n)) => (
                    w.trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|w| w.is_finite() && *w > 0.0)
                        .ok_or_else(|| bad(&format!("'{w}' is not a positive weight")))?,
                    n.trim(),
                ),
                None => (1.0, term),
            };
            if name.is_empty() {
                return Err(bad("a term names no source joint"));
            }
            terms.push((name.to_string(), w));
        }
        self.entries.insert(target.to_string(), terms);
        Ok(())
    }

    /// Reads a map file: YAML `SKELETON_JOINT: SOURCE_EXPR` lines.
    pub fn read(path: &Path) -> Result<JointMap> {
        let src = read_text(path)?;
        let m: BTreeMap<String, String> =
            serde_yaml::from_str(&src).map_err(|e| InputError::from_yaml(&e).in_file(path))?;
        let mut map = JointMap::default();
        for (t, e) in m {
            map.add(&t, &e)
                .map_err(|err| err.at(line_of(&src, &t), None).in_file(path))?;
        }
        Ok(map)
    }

    fn from_pairs(pairs: &[(&str, &str)]) -> JointMap {
        let mut m = JointMap::default();
        for (t, e) in pairs {
            m.add(t, e).expect("built-in maps parse");
        }
        m
    }

    /// The built-in map of a source kind onto the `human` skeleton's joint names.
    pub fn builtin(kind: &str) -> Option<JointMap> {
        const LIMBS_COCO: [(&str, &str); 12] = [
            ("LeftShoulder", "left_shoulder"),
            ("LeftElbow", "left_elbow"),
            ("LeftWrist", "left_wrist"),
            ("RightShoulder", "right_shoulder"),
            ("RightElbow", "right_elbow"),
            ("RightWrist", "right_wrist"),
            ("LeftHip", "left_hip"),
            ("LeftKnee", "left_knee"),
            ("LeftAnkle", "left_ankle"),
            ("RightHip", "right_hip"),
            ("RightKnee", "right_knee"),
            ("RightAnkle", "right_ankle"),
        ];
        const LIMBS_OP: [(&str, &str); 12] = [
            ("LeftShoulder", "LShoulder"),
            ("LeftElbow", "LElbow"),
            ("LeftWrist", "LWrist"),
            ("RightShoulder", "RShoulder"),
            ("RightElbow", "RElbow"),
            ("RightWrist", "RWrist"),
            ("LeftHip", "LHip"),
            ("LeftKnee", "LKnee"),
            ("LeftAnkle", "LAnkle"),
            ("RightHip", "RHip"),
            ("RightKnee", "RKnee"),
            ("RightAnkle", "RAnkle"),
        ];
        let mut pairs: Vec<(&str, &str)> = Vec::new();
        match kind {
            "coco" => {
                pairs.extend(LIMBS_COCO);
                pairs.extend([
                    ("Nose", "nose"),
                    ("Hips", "left_hip+right_hip"),
                    ("Neck", "left_shoulder+right_shoulder"),
                    // Along the line from the neck to the hips, at the human skeleton's ratios.
                    (
                        "Chest",
                        "0.315*left_shoulder+0.315*right_shoulder+0.185*left_hip+0.185*right_hip",
                    ),
                    (
                        "Spine",
                        "0.11*left_shoulder+0.11*right_shoulder+0.39*left_hip+0.39*right_hip",
                    ),
                ]);
            }
            "openpose-body25" => {
                pairs.extend(LIMBS_OP);
                pairs.extend([
                    ("Nose", "Nose"),
                    ("Neck", "Neck"),
                    ("Hips", "MidHip"),
                    ("Chest", "0.63*Neck+0.37*MidHip"),
                    ("Spine", "0.22*Neck+0.78*MidHip"),
                    ("LeftToe", "LBigToe"),
                    ("RightToe", "RBigToe"),
                ]);
            }
            "openpose-coco18" => {
                pairs.extend(LIMBS_OP);
                pairs.extend([
                    ("Nose", "Nose"),
                    ("Neck", "Neck"),
                    ("Hips", "LHip+RHip"),
                    ("Chest", "0.63*Neck+0.185*LHip+0.185*RHip"),
                    ("Spine", "0.22*Neck+0.39*LHip+0.39*RHip"),
                ]);
            }
            "char_cfg" => pairs.extend([
                ("Hips", "root"),
                ("Spine", "hip+torso"),
                ("Chest", "torso"),
                ("Neck", "neck"),
                ("LeftShoulder", "left_shoulder"),
                ("LeftElbow", "left_elbow"),
                ("LeftWrist", "left_hand"),
                ("RightShoulder", "right_shoulder"),
                ("RightElbow", "right_elbow"),
                ("RightWrist", "right_hand"),
                ("LeftHip", "left_hip"),
                ("LeftKnee", "left_knee"),
                ("LeftAnkle", "left_foot"),
                ("RightHip", "right_hip"),
                ("RightKnee", "right_knee"),
                ("RightAnkle", "right_foot"),
            ]),
            _ => return None,
        }
        Some(JointMap::from_pairs(&pairs))
    }

    /// The point of a skeleton joint on a frame: the weighted mean of its sources when all are
    /// there (occluded if any is; a bit only from a single source).
    fn point(&self, target: &str, frame: &ImportedFrame) -> Option<Point2> {
        match self.entries.get(target) {
            None => frame.joints.get(target).copied(),
            Some(terms) => {
                let mut sum = [0.0, 0.0];
                let mut wsum = 0.0;
                let mut occluded = false;
                for (name, w) in terms {
                    let p = frame.joints.get(name)?;
                    sum[0] += w * p.at[0];
                    sum[1] += w * p.at[1];
                    wsum += w;
                    occluded |= p.occluded;
                }
                Some(Point2 {
                    at: [sum[0] / wsum, sum[1] / wsum],
                    occluded,
                    depth: if terms.len() == 1 {
                        frame.joints.get(&terms[0].0).and_then(|p| p.depth)
                    } else {
                        None
                    },
                })
            }
        }
    }
}

/// The kinds of input `celcap import` reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKind {
    Keypoints,
    Coco,
    OpenPose,
    CharCfg,
}

impl std::str::FromStr for InputKind {
    type Err = InputError;
    fn from_str(s: &str) -> Result<Self, InputError> {
        Ok(match s {
            "keypoints" | "celcap-keypoints" => InputKind::Keypoints,
            "coco" => InputKind::Coco,
            "openpose" => InputKind::OpenPose,
            "char_cfg" | "char-cfg" | "animated-drawings" => InputKind::CharCfg,
            other => {
                return Err(InputError::new(format!(
                    "unknown input kind '{other}' (keypoints, coco, openpose, char_cfg)"
                )))
            }
        })
    }
}

/// Guesses what a file or folder is.
pub fn detect(path: &Path) -> Result<InputKind> {
    if path.is_dir() {
        return Ok(InputKind::OpenPose);
    }
    let src = read_text(path)?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if ext == "yaml" || ext == "yml" {
        return Ok(InputKind::CharCfg);
    }
    let v: serde_json::Value =
        serde_json::from_str(&src).map_err(|e| InputError::from_json(&e).in_file(path))?;
    if v.get("format").and_then(|f| f.as_str()) == Some(keypoints::FORMAT)
        || v.get("format").is_some()
    {
        Ok(InputKind::Keypoints)
    } else if coco::looks_like(&v) {
        Ok(InputKind::Coco)
    } else if openpose::looks_like(&v) {
        Ok(InputKind::OpenPose)
    } else {
        Err(InputError::new(
            "cannot tell what this is: not celcap-keypoints/1, COCO keypoints, OpenPose or a char_cfg.yaml (give --from)",
        )
        .in_file(path)
        .into())
    }
}

/// Reads any importable input.
pub fn read_input(path: &Path, kind: Option<InputKind>) -> Result<Imported> {
    let kind = match kind {
        Some(k) => k,
        None => detect(path)?,
    };
    match kind {
        InputKind::OpenPose => openpose::read(path),
        InputKind::Coco => {
            let src = read_text(path)?;
            coco::parse(&src).map_err(|e| e.in_file(path).into())
        }
        InputKind::CharCfg => {
            let src = read_text(path)?;
            Ok(char_cfg::parse(&src)
                .map_err(|e| e.in_file(path))?
                .imported())
        }
        InputKind::Keypoints => {
            let kp = crate::formats::read_keypoints(path)?;
            Ok(Imported {
                kind: "keypoints".into(),
                fps: kp.fps,
                pixels_per_unit: kp.pixels_per_unit,
                image_size: kp.image_size,
                frames: kp
                    .sorted_frames()
                    .into_iter()
                    .map(|f| ImportedFrame {
                        index: f.index,
                        image: None,
                        joints: f
                            .joints
                            .iter()
                            .map(|(n, uv)| {
                                (
                                    n.clone(),
                                    Point2 {
                                        at: *uv,
                                        occluded: false,
                                        depth: f.depth.get(n).copied(),
                                    },
                                )
                            })
                            .collect(),
                    })
                    .collect(),
                warnings: Vec::new(),
            })
        }
    }
}

/// Builds a session from imported joints. `skeleton_field` is what the session's `skeleton:`
/// says (an id, or a path relative to the session file). Returns the session and warnings.
pub fn to_session(
    imported: &Imported,
    skeleton: &Skeleton,
    skeleton_field: &str,
    map: Option<&JointMap>,
) -> Result<(SessionFile, Vec<String>)> {
    let mut warnings = imported.warnings.clone();
    let names = imported.names();
    // How many skeleton joints a map (or none: same names) gives on some frame.
    let coverage = |m: Option<&JointMap>| -> usize {
        skeleton
            .joints
            .iter()
            .filter(|j| {
                imported.frames.iter().any(|f| match m {
                    Some(m) => m.point(&j.name, f).is_some(),
                    None => f.joints.contains_key(&j.name),
                })
            })
            .count()
    };
    let builtin = JointMap::builtin(&imported.kind);
    let map: Option<&JointMap> = match map {
        Some(m) => Some(m),
        None => match &builtin {
            Some(b) if coverage(Some(b)) > coverage(None) => {
                warnings.push(format!(
                    "used the built-in {} joint-name map onto the skeleton '{}' (give --map to choose)",
                    imported.kind, skeleton.id
                ));
                Some(b)
            }
            _ => None,
        },
    };
    if let Some(m) = map {
        let unknown: Vec<&str> = m
            .entries
            .keys()
            .filter(|t| skeleton.index_of(t).is_none())
            .map(String::as_str)
            .collect();
        if !unknown.is_empty() && unknown.len() == m.entries.len() {
            return Err(InputError::new(format!(
                "the joint map names no joint of the skeleton '{}' ({}...)",
                skeleton.id,
                unknown
                    .iter()
                    .take(3)
                    .copied()
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
            .into());
        }
    }
    let mut file = SessionFile::new(skeleton_field, FrameSource::default());
    if let Some(fps) = imported.fps {
        file.source.fps = fps;
    }
    file.scale.pixels_per_unit = imported.pixels_per_unit;
    let mut used = 0usize;
    for f in &imported.frames {
        let mut ann = FrameAnnotation::default();
        for j in &skeleton.joints {
            let p = match map {
                Some(m) => m.point(&j.name, f),
                None => f.joints.get(&j.name).copied(),
            };
            if let Some(p) = p {
                ann.joints.insert(
                    j.name.clone(),
                    JointMark {
                        at: Some(p.at),
                        depth: p.depth.map(|d| (d, BitSource::User)),
                        occluded: p.occluded,
                    },
                );
            }
        }
        if !ann.joints.is_empty() {
            ann.key = true;
            used += ann.joints.len();
            file.frames.insert(f.index, ann);
        }
    }
    if used == 0 {
        return Err(InputError::new(format!(
            "no joint of the input maps onto the skeleton '{}' (the input has {}; the skeleton has {}): give --map SKELETON_JOINT=SOURCE",
            skeleton.id,
            names.iter().take(6).cloned().collect::<Vec<_>>().join(", "),
            skeleton.joints.iter().take(6).map(|j| j.name.as_str()).collect::<Vec<_>>().join(", ")
        ))
        .into());
    }
    let count = imported
        .frames
        .iter()
        .map(|f| f.index + 1)
        .max()
        .unwrap_or(1);
    file.source.frame_count = Some(count);
    let missing: Vec<&str> = skeleton
        .joints
        .iter()
        .filter(|j| !file.frames.values().any(|f| f.joints.contains_key(&j.name)))
        .map(|j| j.name.as_str())
        .collect();
    if !missing.is_empty() {
        warnings.push(format!(
            "joints never given (click them, or give --map): {}",
            missing.join(", ")
        ));
    }
    Ok((file, warnings))
}

/// A path as seen from a folder (for the paths a session stores), falling back to an absolute
/// path when no relative one exists.
pub fn relative_to(target: &Path, base: &Path) -> std::path::PathBuf {
    let abs = |p: &Path| -> Option<std::path::PathBuf> {
        let p = if p.is_absolute() {
            p.to_path_buf()
        } else {
            std::env::current_dir().ok()?.join(p)
        };
        // Normalise . and .. without touching the file system (the target may not exist yet).
        let mut out = std::path::PathBuf::new();
        for c in p.components() {
            match c {
                std::path::Component::ParentDir => {
                    out.pop();
                }
                std::path::Component::CurDir => {}
                other => out.push(other),
            }
        }
        Some(out)
    };
    let (Some(t), Some(b)) = (abs(target), abs(base)) else {
        return target.to_path_buf();
    };
    let tc: Vec<_> = t.components().collect();
    let bc: Vec<_> = b.components().collect();
    let common = tc.iter().zip(&bc).take_while(|(a, b)| a == b).count();
    if common == 0 {
        return t;
    }
    let mut out = std::path::PathBuf::new();
    for _ in common..bc.len() {
        out.push("..");
    }
    for c in &tc[common..] {
        out.push(c);
    }
    if out.as_os_str().is_empty() {
        out.push(".");
    }
    out
}

/// What a session's `skeleton:` should say for a `--skeleton` argument: an id as it is, a file
/// relative to the session's folder.
pub fn skeleton_field(spec: &str, session_path: &Path) -> String {
    let p = Path::new(spec);
    let is_file = p.is_file()
        || spec.contains('/')
        || spec.contains('\\')
        || matches!(
            p.extension().and_then(|e| e.to_str()),
            Some("yaml" | "yml" | "bvh")
        );
    if !is_file {
        return spec.to_string();
    }
    let rel = relative_to(p, &super::file::base_dir(session_path));
    let s = rel.to_string_lossy().replace('\\', "/");
    // A bare file name would read as an id if the file went missing; keep it a path.
    if !s.contains('/') && !rel.is_absolute() {
        format!("./{s}")
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::load_skeleton;

    #[test]
    fn map_entries_parse_and_weight() {
        let mut m = JointMap::default();
        m.add_entry("Hips=a+b").unwrap();
        m.add_entry("Chest = 3*a + 1*b").unwrap();
        assert!(m.add_entry("Hips").is_err());
        assert!(m.add_entry("Hips=x*a").is_err());
        assert!(m.add_entry("Hips=a+").is_err());
        let mut f = ImportedFrame::default();
        f.joints.insert("a".into(), Point2::visible(0.0, 0.0));
        f.joints.insert("b".into(), Point2::visible(4.0, 8.0));
        assert_eq!(m.point("Hips", &f).unwrap().at, [2.0, 4.0]);
        assert_eq!(m.point("Chest", &f).unwrap().at, [1.0, 2.0]);
        f.joints.remove("b");
        assert!(m.point("Hips", &f).is_none());
    }

    #[test]
    fn builtin_maps_name_human_joints() {
        let human = load_skeleton("human").unwrap();
        for k in ["coco", "openpose-body25", "openpose-coco18", "char_cfg"] {
            let m = JointMap::builtin(k).unwrap();
            for t in m.entries.keys() {
                assert!(human.index_of(t).is_some(), "{k}: {t}");
            }
        }
    }

    #[test]
    fn relative_paths() {
        assert_eq!(
            relative_to(Path::new("/a/b/c.yaml"), Path::new("/a/d")),
            Path::new("../b/c.yaml")
        );
        assert_eq!(
            relative_to(Path::new("/a/b/c.yaml"), Path::new("/a/b")),
            Path::new("c.yaml")
        );
    }
}
