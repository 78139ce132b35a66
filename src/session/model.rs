//! The session model: one shot being annotated, exactly as it is stored (`celcap-session/1`,
//! documented in `docs/session-format.md`). Human-readable and diff-friendly: one line per clicked
//! joint, e.g. `LeftKnee: 655.2 371.9 near`.

use std::collections::BTreeMap;
use std::fmt;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::solve::Depth;

pub const FORMAT: &str = "celcap-session/1";

/// The whole session file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionFile {
    pub format: String,
    /// A plugin id or a skeleton file path (relative to the session file).
    pub skeleton: String,
    #[serde(default)]
    pub source: FrameSource,
    #[serde(default)]
    pub scale: ScaleSettings,
    /// Root-depth strategy per frame range; later entries win; frames in none use manual z = 0.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub root_depth: Vec<RootRange>,
    /// How frames between key frames get their joints.
    #[serde(default)]
    pub interpolation: Interpolation,
    /// Per frame (0-based), what the user gave.
    #[serde(default)]
    pub frames: BTreeMap<usize, FrameAnnotation>,
}

/// Where the pictures come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameSource {
    /// A folder of PNG/JPEG frames, or a glob (`frames/*.png`), relative to the session file.
    /// `None`: no pictures (e.g. imported keypoints).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frames: Option<String>,
    /// Frames per second of the shot.
    #[serde(default = "default_fps")]
    pub fps: f64,
    /// Number of frames when there are no pictures (else the pictures count).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame_count: Option<usize>,
    /// Held drawings: each picture is shown for this many frames ("on twos" = 2).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub hold: usize,
    /// Per-picture holds that differ from `hold`: picture index -> frames shown.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub holds: BTreeMap<usize, usize>,
}

impl FrameSource {
    /// The number of frames picture `picture` (0-based) is shown for: its `holds` entry, else
    /// `hold`; at least 1.
    pub fn shown_for(&self, picture: usize) -> usize {
        self.holds
            .get(&picture)
            .copied()
            .unwrap_or(self.hold)
            .max(1)
    }

    /// For each of the first `n` frames, the first frame of the picture shown on it (itself when
    /// the picture is not held, or with no pictures).
    pub fn picture_starts(&self, n: usize) -> Vec<usize> {
        let mut out: Vec<usize> = (0..n).collect();
        if self.frames.is_none() {
            return out;
        }
        let (mut at, mut picture) = (0usize, 0usize);
        while at < n {
            let len = self.shown_for(picture);
            for s in out.iter_mut().take((at + len).min(n)).skip(at) {
                *s = at;
            }
            at += len;
            picture += 1;
        }
        out
    }
}

impl Default for FrameSource {
    /// No pictures, 24 fps, every drawing shown once.
    fn default() -> Self {
        FrameSource {
            frames: None,
            fps: default_fps(),
            frame_count: None,
            hold: 1,
            holds: BTreeMap::new(),
        }
    }
}

fn default_fps() -> f64 {
    24.0
}
fn one() -> usize {
    1
}
fn is_one(v: &usize) -> bool {
    *v == 1
}

/// The global scale and the per-segment scales, estimate and user override kept apart.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScaleSettings {
    /// Pixels per skeleton unit the program estimated (informative; recomputed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimated: Option<f64>,
    /// The user's pixels per unit: wins over the estimate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pixels_per_unit: Option<f64>,
    /// Per segment name.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub segments: BTreeMap<String, SegmentScale>,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentScale {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimated: Option<f64>,
    /// The user's factor: wins over the estimate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub user: Option<f64>,
}

/// A root-depth strategy over frames `start..=end`. (No `deny_unknown_fields`: serde cannot
/// combine it with the flattened strategy.)
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RootRange {
    pub start: usize,
    pub end: usize,
    #[serde(flatten)]
    pub strategy: RootStrategy,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "strategy", rename_all = "snake_case")]
pub enum RootStrategy {
    /// The user's root z (skeleton units, toward the viewer).
    Manual { z: f64 },
    /// This joint keeps its depth from the previous frame.
    Contact { joint: String },
    /// Extrapolated from the two previous frames (eq. 4).
    Velocity,
    /// Follows the change of scale (eq. 5); `distance` from the camera at the range's start.
    Scale { distance: f64 },
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    Linear,
    /// A smooth spline through the key frames (Catmull-Rom).
    #[default]
    Spline,
}

/// What the user gave on one frame.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameAnnotation {
    /// A key frame: its own clicks, the anchors of the in-betweens.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub key: bool,
    #[serde(default)]
    pub joints: BTreeMap<String, JointMark>,
}

/// Who set a near/far bit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BitSource {
    User,
    Proposed,
}

/// One joint on one frame: `u v [near|far|near?|far?] [occluded]`, or just `occluded`.
/// A `?` marks a bit the program proposed rather than one the user set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointMark {
    /// Pixel position (u right, v down); `None` for an occluded joint with no guess.
    pub at: Option<[f64; 2]>,
    pub depth: Option<(Depth, BitSource)>,
    /// Hidden in the drawing (behind the body, off the frame).
    pub occluded: bool,
}

impl JointMark {
    pub fn at(u: f64, v: f64) -> JointMark {
        JointMark {
            at: Some([u, v]),
            depth: None,
            occluded: false,
        }
    }

    /// The bit the user set (not a proposed one).
    pub fn user_depth(&self) -> Option<Depth> {
        match self.depth {
            Some((d, BitSource::User)) => Some(d),
            _ => None,
        }
    }
}

impl fmt::Display for JointMark {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut parts: Vec<String> = Vec::new();
        if let Some([u, v]) = self.at {
            parts.push(fmt_num(u));
            parts.push(fmt_num(v));
        }
        if let Some((d, src)) = self.depth {
            let q = if src == BitSource::Proposed { "?" } else { "" };
            parts.push(format!("{}{q}", d.name()));
        }
        if self.occluded {
            parts.push("occluded".into());
        }
        write!(f, "{}", parts.join(" "))
    }
}

/// Shortest text that reads back as the same f64.
fn fmt_num(x: f64) -> String {
    let s = format!("{x}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

impl std::str::FromStr for JointMark {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let toks: Vec<&str> = s.split_whitespace().collect();
        let mut mark = JointMark {
            at: None,
            depth: None,
            occluded: false,
        };
        let mut rest = &toks[..];
        if let (Some(a), Some(b)) = (toks.first(), toks.get(1)) {
            if let (Ok(u), Ok(v)) = (a.parse::<f64>(), b.parse::<f64>()) {
                if !(u.is_finite() && v.is_finite()) {
                    return Err(format!("'{s}': coordinates must be finite numbers"));
                }
                mark.at = Some([u, v]);
                rest = &toks[2..];
            }
        }
        for t in rest {
            match *t {
                "near" => mark.depth = Some((Depth::Near, BitSource::User)),
                "far" => mark.depth = Some((Depth::Far, BitSource::User)),
                "near?" => mark.depth = Some((Depth::Near, BitSource::Proposed)),
                "far?" => mark.depth = Some((Depth::Far, BitSource::Proposed)),
                "occluded" => mark.occluded = true,
                other => {
                    return Err(format!(
                        "'{s}': unexpected '{other}' (a joint is 'U V [near|far|near?|far?] [occluded]' or 'occluded')"
                    ))
                }
            }
        }
        if mark.at.is_none() && !mark.occluded {
            return Err(format!(
                "'{s}': a joint needs a position 'U V' (or the word 'occluded')"
            ));
        }
        Ok(mark)
    }
}

impl Serialize for JointMark {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

impl<'de> Deserialize<'de> for JointMark {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        // Accept a plain string; numbers alone would be a mistake worth naming.
        let v = serde_yaml::Value::deserialize(d)?;
        match v {
            serde_yaml::Value::String(s) => s.parse().map_err(serde::de::Error::custom),
            other => Err(serde::de::Error::custom(format!(
                "a joint is a line 'U V [near|far] [occluded]', not {}",
                match other {
                    serde_yaml::Value::Sequence(_) => "a list",
                    serde_yaml::Value::Mapping(_) => "a mapping",
                    serde_yaml::Value::Number(_) => "a single number",
                    _ => "that",
                }
            ))),
        }
    }
}

impl SessionFile {
    /// A new, empty session.
    pub fn new(skeleton: &str, source: FrameSource) -> SessionFile {
        SessionFile {
            format: FORMAT.into(),
            skeleton: skeleton.into(),
            source,
            scale: ScaleSettings::default(),
            root_depth: Vec::new(),
            interpolation: Interpolation::default(),
            frames: BTreeMap::new(),
        }
    }

    /// The mark of a joint on a frame.
    pub fn mark(&self, frame: usize, joint: &str) -> Option<&JointMark> {
        self.frames.get(&frame).and_then(|f| f.joints.get(joint))
    }

    pub fn is_key(&self, frame: usize) -> bool {
        self.frames.get(&frame).is_some_and(|f| f.key)
    }

    /// Key frames in order.
    pub fn key_frames(&self) -> Vec<usize> {
        self.frames
            .iter()
            .filter(|(_, f)| f.key)
            .map(|(&i, _)| i)
            .collect()
    }

    /// Drops empty, non-key frame entries (keeps the file tidy and the model canonical).
    pub fn tidy(&mut self, frame: usize) {
        if self
            .frames
            .get(&frame)
            .is_some_and(|f| !f.key && f.joints.is_empty())
        {
            self.frames.remove(&frame);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_marks_read_back() {
        for s in [
            "640.0 360.5",
            "1.0 2.0 near",
            "1.5 -2.0 far? occluded",
            "occluded",
            "3.25 4.0 occluded",
        ] {
            let m: JointMark = s.parse().unwrap();
            assert_eq!(m.to_string(), s);
            assert_eq!(m.to_string().parse::<JointMark>().unwrap(), m);
        }
        assert!("1.0".parse::<JointMark>().is_err());
        assert!("1.0 2.0 sideways".parse::<JointMark>().is_err());
        assert!("".parse::<JointMark>().is_err());
    }
}
