//! Reading and writing session files: parse with line and column in every error, refuse other
//! formats and newer versions, detect truncation (a saved file ends with [`END_MARK`]), check the
//! values, and write the canonical text.

use std::path::{Path, PathBuf};

use crate::error::{line_of, Error, InputError, Result};
use crate::formats::read_text;
use crate::skeleton::{load_skeleton, Skeleton};

use super::model::{RootStrategy, SessionFile, FORMAT};

/// The last line of every saved session: a file without it was cut short (or the line was
/// deleted by hand: add it back).
pub const END_MARK: &str = "# end of celcap session";

/// Parses a session from text. Errors carry line and column; the caller names the file.
pub fn parse(src: &str) -> Result<SessionFile, InputError> {
    // A syntax error first (it has the most precise location), then the format, then the fields.
    let value: serde_yaml::Value =
        serde_yaml::from_str(src).map_err(|e| unclosed_bracket(src, InputError::from_yaml(&e)))?;
    let format = value.get("format").and_then(|f| f.as_str());
    match format {
        Some(FORMAT) => {}
        Some(f) if f.starts_with("celcap-session/") => {
            return Err(InputError::new(format!(
                "this session is '{f}', written by a newer celcap; this one reads '{FORMAT}' only (the file was left as it is)"
            ))
            .at(line_of(src, "format:"), Some(1)))
        }
        Some(f) => {
            return Err(InputError::new(format!(
                "format is '{f}', expected '{FORMAT}'"
            ))
            .at(line_of(src, "format:"), Some(1)))
        }
        None => {
            return Err(InputError::new(format!(
                "not a celcap session: no 'format: {FORMAT}' line"
            ))
            .at(Some(1), Some(1)))
        }
    }
    check_root_fields(&value, src)?;
    let file: SessionFile = serde_yaml::from_str(src).map_err(|e| InputError::from_yaml(&e))?;
    check_end(src)?;
    validate(&file, src)?;
    Ok(file)
}

/// The YAML parser notices an unclosed `[` or `{` only on a later line: point at the line that
/// opened it.
fn unclosed_bracket(src: &str, e: InputError) -> InputError {
    let Some(at) = e.location.line else {
        return e;
    };
    if !(e.message.contains("expected ',' or ']'") || e.message.contains("expected ',' or '}'")) {
        return e;
    }
    let mut depth = 0i32;
    let mut opened: Option<(usize, usize)> = None;
    for (i, line) in src.lines().enumerate().take(at) {
        for (c, ch) in line.chars().enumerate() {
            match ch {
                '[' | '{' => {
                    if depth == 0 {
                        opened = Some((i + 1, c + 1));
                    }
                    depth += 1;
                }
                ']' | '}' => depth -= 1,
                _ => {}
            }
        }
        if i + 1 < at && depth > 0 {
            // Still open at the end of a line before the error: that is the culprit.
            let (l, c) = opened.unwrap_or((i + 1, 1));
            return InputError {
                location: crate::error::Location {
                    line: Some(l),
                    column: Some(c),
                    ..e.location
                },
                message: format!("{} (the bracket opened here is never closed)", e.message),
            };
        }
        depth = depth.max(0);
    }
    e
}

/// serde cannot deny unknown fields in a root-depth range (its strategy is flattened): check here.
fn check_root_fields(value: &serde_yaml::Value, src: &str) -> Result<(), InputError> {
    let Some(ranges) = value.get("root_depth").and_then(|r| r.as_sequence()) else {
        return Ok(());
    };
    const KNOWN: [&str; 6] = ["start", "end", "strategy", "z", "joint", "distance"];
    let from = line_col(src, "root_depth:").0.unwrap_or(1);
    for (i, r) in ranges.iter().enumerate() {
        let Some(m) = r.as_mapping() else { continue };
        for k in m.keys() {
            let k = k.as_str().unwrap_or("?");
            if !KNOWN.contains(&k) {
                let tail: String = src.lines().skip(from).collect::<Vec<_>>().join("\n");
                let (l, c) = line_col(&tail, &format!("{k}:"));
                return Err(InputError::new(format!(
                    "root_depth[{i}]: unknown field `{k}`, expected one of {}",
                    KNOWN.join(", ")
                ))
                .at(l.map(|l| l + from), c));
            }
        }
    }
    Ok(())
}

/// A saved file's last non-blank line is the end mark.
fn check_end(src: &str) -> Result<(), InputError> {
    let lines: Vec<&str> = src.lines().collect();
    let last = lines.iter().rposition(|l| !l.trim().is_empty());
    match last {
        Some(i) if lines[i].trim() == END_MARK => Ok(()),
        _ => {
            let (line, col) = match last {
                Some(i) => (i + 1, lines[i].chars().count() + 1),
                None => (1, 1),
            };
            Err(InputError::new(format!(
                "the file ends here without its last line '{END_MARK}': it looks cut short (truncated); if you removed that line by hand, add it back"
            ))
            .at(Some(line), Some(col)))
        }
    }
}

fn validate(f: &SessionFile, src: &str) -> Result<(), InputError> {
    let bad = |msg: String, needle: &str| {
        let (l, c) = line_col(src, needle);
        Err(InputError::new(msg).at(l, c))
    };
    let s = &f.source;
    if !(s.fps.is_finite() && s.fps > 0.0) {
        return bad(
            format!("fps must be a positive number, not {}", s.fps),
            "fps",
        );
    }
    if s.hold == 0 {
        return bad("hold must be at least 1 frame".into(), "hold");
    }
    for (pic, n) in &s.holds {
        if *n == 0 {
            return bad(
                format!("holds: picture {pic} is held for 0 frames (at least 1)"),
                "holds",
            );
        }
    }
    let positive = |v: Option<f64>| v.is_none_or(|x| x.is_finite() && x > 0.0);
    if !positive(f.scale.estimated) || !positive(f.scale.pixels_per_unit) {
        return bad(
            "scale: pixels per unit must be positive numbers".into(),
            "pixels_per_unit",
        );
    }
    for (name, seg) in &f.scale.segments {
        if !positive(seg.estimated) || !positive(seg.user) {
            return bad(
                format!("scale of segment '{name}' must be a positive number"),
                &format!("{name}:"),
            );
        }
    }
    for r in &f.root_depth {
        if r.start > r.end {
            return bad(
                format!(
                    "root_depth: range starts at frame {} after it ends ({})",
                    r.start, r.end
                ),
                "root_depth",
            );
        }
        match &r.strategy {
            RootStrategy::Manual { z } if !z.is_finite() => {
                return bad("root_depth: z must be a finite number".into(), "root_depth")
            }
            RootStrategy::Scale { distance } if !(distance.is_finite() && *distance > 0.0) => {
                return bad(
                    "root_depth: distance must be a positive number".into(),
                    "distance",
                )
            }
            _ => {}
        }
    }
    Ok(())
}

/// Line and column (1-based) of the first occurrence of `needle`.
pub fn line_col(src: &str, needle: &str) -> (Option<usize>, Option<usize>) {
    for (i, l) in src.lines().enumerate() {
        if let Some(b) = l.find(needle) {
            return (Some(i + 1), Some(l[..b].chars().count() + 1));
        }
    }
    (None, None)
}

/// The canonical text of a session (ends with [`END_MARK`]).
pub fn to_yaml(file: &SessionFile) -> String {
    let body = serde_yaml::to_string(file).expect("a session always serialises");
    format!("# celcap annotation session (docs/session-format.md)\n{body}{END_MARK}\n")
}

/// Reads a session file, naming it in every error.
pub fn read(path: &Path) -> Result<SessionFile> {
    let src = read_text(path)?;
    parse(&src).map_err(|e| e.in_file(path).into())
}

/// Whether a file is a session (by its first lines), for commands that take several kinds.
pub fn looks_like_session(path: &Path) -> bool {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if ext != "yaml" && ext != "yml" {
        return false;
    }
    use std::io::Read;
    let mut head = String::new();
    if let Ok(f) = std::fs::File::open(path) {
        let _ = f.take(4096).read_to_string(&mut head);
    }
    head.lines().any(|l| {
        let l = l.trim();
        l.starts_with("format:") && l.contains("celcap-session/")
    })
}

/// The folder relative paths in a session are taken from.
pub fn base_dir(session_path: &Path) -> PathBuf {
    match session_path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// The skeleton spec a session names, with a file path made relative to the session's folder.
pub fn skeleton_spec(session_path: &Path, spec: &str) -> String {
    let p = Path::new(spec);
    let looks_like_file = spec.contains('/')
        || spec.contains('\\')
        || matches!(
            p.extension()
                .and_then(|e| e.to_str())
                .map(|e| e.to_ascii_lowercase())
                .as_deref(),
            Some("yaml" | "yml" | "bvh")
        );
    let joined = base_dir(session_path).join(p);
    if p.is_absolute() {
        spec.to_string()
    } else if joined.is_file() || looks_like_file {
        joined.to_string_lossy().into_owned()
    } else {
        spec.to_string()
    }
}

/// Loads the skeleton a session names (a path relative to the session file, or a plugin id).
/// `src` is the session's text, to point at its `skeleton:` line (else the canonical text's).
pub fn load_session_skeleton(
    session_path: &Path,
    file: &SessionFile,
    src: Option<&str>,
) -> Result<Skeleton> {
    load_skeleton(&skeleton_spec(session_path, &file.skeleton)).map_err(|e| match e {
        Error::Input(ie) => Error::Input(InputError {
            message: format!("skeleton '{}': {}", file.skeleton, ie.message),
            location: if ie.location.file.is_some() {
                ie.location
            } else {
                {
                    let canonical;
                    let text = match src {
                        Some(t) => t,
                        None => {
                            canonical = to_yaml(file);
                            &canonical
                        }
                    };
                    let (line, column) = line_col(text, "skeleton:");
                    crate::error::Location {
                        file: Some(session_path.display().to_string()),
                        line,
                        column,
                    }
                }
            },
        }),
        other => other,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::model::FrameSource;

    #[test]
    fn saved_text_parses_back() {
        let f = SessionFile::new("human", FrameSource::default());
        let t = to_yaml(&f);
        assert_eq!(parse(&t).unwrap(), f);
    }

    #[test]
    fn newer_version_and_other_formats_are_refused() {
        let t = to_yaml(&SessionFile::new("human", FrameSource::default()));
        let newer = t.replace("celcap-session/1", "celcap-session/2");
        let e = parse(&newer).unwrap_err();
        assert!(e.message.contains("newer"), "{e}");
        assert_eq!(e.location.line, Some(2));
        let other = t.replace("celcap-session/1", "celcap-keypoints/1");
        assert!(parse(&other).is_err());
    }

    #[test]
    fn unknown_root_depth_fields_are_refused() {
        let mut f = SessionFile::new("human", FrameSource::default());
        f.root_depth.push(crate::session::RootRange {
            start: 0,
            end: 3,
            strategy: RootStrategy::Manual { z: 1.0 },
        });
        let t = to_yaml(&f).replace("  z: 1.0", "  zz: 1.0");
        let e = parse(&t).unwrap_err();
        assert!(e.message.contains("zz"), "{e}");
        let line = t.lines().position(|l| l.contains("zz:")).unwrap() + 1;
        assert_eq!(e.location.line, Some(line), "{e}");
        assert_eq!(e.location.column, Some(3));
    }

    #[test]
    fn a_file_cut_short_is_refused_with_its_last_line() {
        let t = to_yaml(&SessionFile::new("human", FrameSource::default()));
        let cut = &t[..t.len() - END_MARK.len() - 1];
        let e = parse(cut).unwrap_err();
        assert!(e.message.contains("truncated"), "{e}");
        assert!(e.location.line.is_some() && e.location.column.is_some());
    }
}

#[cfg(test)]
mod round_trip {
    use std::collections::BTreeMap;

    use super::*;
    use crate::session::model::*;
    use crate::solve::Depth;

    /// A session with every field set to a non-default value.
    pub fn full() -> SessionFile {
        let mut f = SessionFile::new("skeletons/rig.yaml", FrameSource::default());
        f.source = FrameSource {
            frames: Some("frames/shot_*.png".into()),
            fps: 12.5,
            frame_count: Some(40),
            hold: 2,
            holds: BTreeMap::from([(3, 1), (7, 4)]),
        };
        f.scale = ScaleSettings {
            estimated: Some(101.25),
            pixels_per_unit: Some(0.1 + 0.2),
            segments: BTreeMap::from([
                (
                    "head".into(),
                    SegmentScale {
                        estimated: Some(1.4),
                        user: Some(1.5),
                    },
                ),
                (
                    "arms".into(),
                    SegmentScale {
                        estimated: Some(0.9),
                        user: None,
                    },
                ),
            ]),
        };
        f.root_depth = vec![
            RootRange {
                start: 0,
                end: 9,
                strategy: RootStrategy::Manual { z: -0.25 },
            },
            RootRange {
                start: 10,
                end: 19,
                strategy: RootStrategy::Contact {
                    joint: "LeftFoot".into(),
                },
            },
            RootRange {
                start: 20,
                end: 29,
                strategy: RootStrategy::Velocity,
            },
            RootRange {
                start: 30,
                end: 39,
                strategy: RootStrategy::Scale { distance: 17.5 },
            },
        ];
        f.interpolation = Interpolation::Linear;
        let mut a = FrameAnnotation {
            key: true,
            ..Default::default()
        };
        a.joints.insert(
            "Hips".into(),
            JointMark {
                at: Some([655.2, 371.9]),
                depth: Some((Depth::Near, BitSource::User)),
                occluded: false,
            },
        );
        a.joints.insert(
            "LeftKnee".into(),
            JointMark {
                at: Some([1.0 / 3.0, -2.5e-7]),
                depth: Some((Depth::Far, BitSource::Proposed)),
                occluded: true,
            },
        );
        a.joints.insert(
            "mixamorig:Left Toe #1".into(),
            JointMark {
                at: Some([-0.0, 12.0]),
                depth: None,
                occluded: false,
            },
        );
        a.joints.insert(
            "RightHand".into(),
            JointMark {
                at: None,
                depth: None,
                occluded: true,
            },
        );
        f.frames.insert(0, a);
        let mut b = FrameAnnotation::default();
        b.joints.insert(
            "Hips".into(),
            JointMark {
                at: Some([1e6, 0.0]),
                depth: Some((Depth::Far, BitSource::User)),
                occluded: false,
            },
        );
        f.frames.insert(12, b);
        f
    }

    #[test]
    fn every_field_round_trips() {
        let f = full();
        let t = to_yaml(&f);
        let back = parse(&t).unwrap_or_else(|e| panic!("{e}\n{t}"));
        assert_eq!(back, f, "{t}");
        assert_eq!(to_yaml(&back), t);
        assert!(t.contains("Hips: 655.2 371.9 near\n"), "{t}");
    }
}
