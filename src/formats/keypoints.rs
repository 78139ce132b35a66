//! celcap-keypoints/1: 2D joints in (see `docs/formats.md`, fixed by the interchange spec).

use std::collections::BTreeMap;

use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::error::{line_of, InputError};
use crate::skeleton::Skeleton;
use crate::solve::{Depth, FrameObs};

pub const FORMAT: &str = "celcap-keypoints/1";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KeypointsFile {
    pub format: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_size: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fps: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pixels_per_unit: Option<f64>,
    pub frames: Vec<KeyFrame>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KeyFrame {
    pub index: usize,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<f64>,
    #[serde(default)]
    pub joints: BTreeMap<String, [f64; 2]>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub depth: BTreeMap<String, Depth>,
}

/// Parses and checks a keypoints file (no skeleton needed). Errors carry line and column; the
/// caller names the file.
pub fn parse(src: &str) -> Result<KeypointsFile, InputError> {
    let file: KeypointsFile = serde_json::from_str(src).map_err(|e| InputError::from_json(&e))?;
    if file.format != FORMAT {
        return Err(
            InputError::new(format!("format is '{}', expected '{FORMAT}'", file.format))
                .at(line_of(src, "\"format\""), None),
        );
    }
    let positive = |v: Option<f64>, what: &str| -> Result<(), InputError> {
        match v {
            Some(x) if !(x.is_finite() && x > 0.0) => Err(InputError::new(format!(
                "{what} must be a positive number, not {x}"
            ))
            .at(line_of(src, &format!("\"{what}\"")), None)),
            _ => Ok(()),
        }
    };
    positive(file.fps, "fps")?;
    positive(file.pixels_per_unit, "pixels_per_unit")?;
    if let Some([w, h]) = file.image_size {
        if !(w.is_finite() && w > 0.0 && h.is_finite() && h > 0.0) {
            return Err(InputError::new(format!(
                "image_size must be a positive width and height, not [{w}, {h}]"
            ))
            .at(line_of(src, "\"image_size\""), None));
        }
    }
    let mut seen = std::collections::HashSet::new();
    for f in &file.frames {
        let here = || {
            line_of(src, &format!("\"index\": {}", f.index))
                .or_else(|| line_of(src, &format!("\"index\":{}", f.index)))
        };
        if !seen.insert(f.index) {
            return Err(
                InputError::new(format!("frame index {} appears twice", f.index)).at(here(), None),
            );
        }
        if let Some(t) = f.time {
            if !t.is_finite() {
                return Err(
                    InputError::new(format!("frame {}: time is not finite", f.index))
                        .at(here(), None),
                );
            }
        }
        for (name, uv) in &f.joints {
            if !(uv[0].is_finite() && uv[1].is_finite()) {
                return Err(InputError::new(format!(
                    "frame {}: joint '{name}' has a non-finite coordinate",
                    f.index
                ))
                .at(here(), None));
            }
        }
    }
    Ok(file)
}

impl KeypointsFile {
    /// Frames sorted by index (the file may list them in any order).
    pub fn sorted_frames(&self) -> Vec<&KeyFrame> {
        let mut v: Vec<&KeyFrame> = self.frames.iter().collect();
        v.sort_by_key(|f| f.index);
        v
    }

    /// Seconds of a frame: its own time, else index / fps, else index / 24.
    pub fn time_of(&self, f: &KeyFrame) -> f64 {
        f.time
            .unwrap_or_else(|| f.index as f64 / self.fps.unwrap_or(24.0))
    }

    /// Joint names used in the file that the skeleton does not have.
    pub fn unknown_joints(&self, skeleton: &Skeleton) -> Vec<String> {
        let mut out: Vec<String> = self
            .frames
            .iter()
            .flat_map(|f| f.joints.keys().chain(f.depth.keys()))
            .filter(|n| skeleton.index_of(n).is_none())
            .cloned()
            .collect();
        out.sort();
        out.dedup();
        out
    }

    /// The observations of every frame (in index order) for a skeleton. Names the skeleton lacks
    /// are an error when none of the file's names match (the wrong skeleton), else ignored.
    pub fn observations(&self, skeleton: &Skeleton) -> Result<Vec<FrameObs>, InputError> {
        let unknown = self.unknown_joints(skeleton);
        let any_known = self
            .frames
            .iter()
            .any(|f| f.joints.keys().any(|n| skeleton.index_of(n).is_some()));
        if !unknown.is_empty() && !any_known {
            return Err(InputError::new(format!(
                "no joint name matches the skeleton '{}' (the file has {}; the skeleton has {})",
                skeleton.id,
                unknown
                    .iter()
                    .take(5)
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", "),
                skeleton
                    .joints
                    .iter()
                    .take(5)
                    .map(|j| j.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        Ok(self
            .sorted_frames()
            .into_iter()
            .map(|f| {
                let mut o = FrameObs::empty(skeleton.len());
                for (name, uv) in &f.joints {
                    if let Some(j) = skeleton.index_of(name) {
                        o.points[j] = Some(DVec2::new(uv[0], uv[1]));
                    }
                }
                for (name, d) in &f.depth {
                    if let Some(j) = skeleton.index_of(name) {
                        o.depth[j] = Some(*d);
                    }
                }
                o
            })
            .collect())
    }

    /// Builds a file from observations (tests, converters, the accuracy benchmark).
    pub fn from_observations(
        skeleton: &Skeleton,
        frames: &[FrameObs],
        fps: Option<f64>,
        pixels_per_unit: Option<f64>,
    ) -> KeypointsFile {
        KeypointsFile {
            format: FORMAT.into(),
            image_size: None,
            fps,
            pixels_per_unit,
            frames: frames
                .iter()
                .enumerate()
                .map(|(i, o)| KeyFrame {
                    index: i,
                    time: fps.map(|r| i as f64 / r),
                    joints: o
                        .points
                        .iter()
                        .enumerate()
                        .filter_map(|(j, p)| p.map(|p| (skeleton.name(j).to_string(), [p.x, p.y])))
                        .collect(),
                    depth: o
                        .depth
                        .iter()
                        .enumerate()
                        .filter_map(|(j, d)| d.map(|d| (skeleton.name(j).to_string(), d)))
                        .collect(),
                })
                .collect(),
        }
    }

    /// The file as JSON: the header fields on their own lines, one line per frame.
    pub fn to_json(&self) -> String {
        let mut head = serde_json::Map::new();
        head.insert("format".into(), self.format.clone().into());
        if let Some(v) = self.image_size {
            head.insert("image_size".into(), serde_json::json!(v));
        }
        if let Some(v) = self.fps {
            head.insert("fps".into(), serde_json::json!(v));
        }
        if let Some(v) = self.pixels_per_unit {
            head.insert("pixels_per_unit".into(), serde_json::json!(v));
        }
        let mut s = String::from("{\n");
        for (k, v) in &head {
            s.push_str(&format!("  \"{k}\": {v},\n"));
        }
        s.push_str("  \"frames\": [");
        for (i, f) in self.frames.iter().enumerate() {
            s.push_str(if i == 0 { "\n    " } else { ",\n    " });
            s.push_str(&serde_json::to_string(f).unwrap_or_default());
        }
        s.push_str(if self.frames.is_empty() {
            "]\n}"
        } else {
            "\n  ]\n}"
        });
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_spec_example_and_ignores_unknown_fields() {
        let src = r#"{
  "format": "celcap-keypoints/1",
  "image_size": [1280, 720],
  "fps": 30,
  "pixels_per_unit": 32.16,
  "tool": "someone else's",
  "frames": [
    { "index": 0, "time": 0.0,
      "joints": { "Hips": [640.0, 360.0], "LeftUpLeg": [655.2, 371.9] },
      "depth":  { "LeftUpLeg": "near" }, "extra": 1 }
  ]
}"#;
        let k = parse(src).unwrap();
        assert_eq!(k.frames[0].depth["LeftUpLeg"], Depth::Near);
        assert_eq!(k.pixels_per_unit, Some(32.16));
    }

    #[test]
    fn written_files_read_back() {
        let k = parse(r#"{"format":"celcap-keypoints/1","fps":24,"frames":[{"index":0,"joints":{"Hips":[1.5,2]},"depth":{"Spine":"far"}},{"index":1}]}"#).unwrap();
        assert_eq!(parse(&k.to_json()).unwrap(), k);
    }

    #[test]
    fn wrong_type_has_line_and_column() {
        let src =
            "{\n \"format\": \"celcap-keypoints/1\",\n \"frames\": [ {\"index\": \"zero\"} ]\n}";
        let e = parse(src).unwrap_err();
        assert_eq!(e.location.line, Some(3), "{e}");
        let e = parse(
            &src.replace("\"zero\"", "0")
                .replace("-keypoints/1", "-keypoints/2"),
        )
        .unwrap_err();
        assert!(e.message.contains("expected 'celcap-keypoints/1'"), "{e}");
    }
}
