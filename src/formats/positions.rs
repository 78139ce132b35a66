//! celcap-positions/1: 3D joints out (fixed by the interchange spec). Camera frame, y up, z toward
//! the viewer, skeleton units; `null` for joints that could not be reconstructed; one entry per
//! input frame with its `index`.

use glam::DVec3;
use serde_json::{json, Map, Value};

use crate::error::InputError;
use crate::skeleton::Skeleton;
use crate::solve::FramePose;

pub const FORMAT: &str = "celcap-positions/1";

/// One output frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PositionsFrame {
    pub index: usize,
    pub time: Option<f64>,
    /// One per skeleton joint.
    pub joints: Vec<Option<DVec3>>,
}

fn num(x: f64) -> Value {
    // Never NaN or infinity in the output: such a value is a joint that could not be solved.
    serde_json::Number::from_f64(x)
        .map(Value::Number)
        .unwrap_or(Value::Null)
}

/// Writes the file. Joints appear in skeleton order.
pub fn to_json(skeleton: &Skeleton, frames: &[PositionsFrame]) -> String {
    let frames: Vec<Value> = frames
        .iter()
        .map(|f| {
            let mut joints = Map::new();
            for (j, p) in f.joints.iter().enumerate() {
                let v = match p {
                    Some(p) if p.is_finite() => json!([num(p.x), num(p.y), num(p.z)]),
                    _ => Value::Null,
                };
                joints.insert(skeleton.name(j).to_string(), v);
            }
            let mut o = Map::new();
            o.insert("index".into(), json!(f.index));
            if let Some(t) = f.time.filter(|t| t.is_finite()) {
                o.insert("time".into(), num(t));
            }
            o.insert("joints".into(), Value::Object(joints));
            Value::Object(o)
        })
        .collect();
    // One line per frame: compact, and a diff shows which frames changed.
    let mut s =
        format!("{{\n  \"format\": \"{FORMAT}\",\n  \"units\": \"skeleton\",\n  \"frames\": [");
    for (i, f) in frames.iter().enumerate() {
        s.push_str(if i == 0 { "\n    " } else { ",\n    " });
        s.push_str(&serde_json::to_string(f).unwrap_or_else(|_| "null".into()));
    }
    s.push_str(if frames.is_empty() {
        "]\n}\n"
    } else {
        "\n  ]\n}\n"
    });
    s
}

/// Builds output frames from solved poses.
pub fn frames_from_poses(
    poses: &[FramePose],
    indices: &[usize],
    times: &[Option<f64>],
) -> Vec<PositionsFrame> {
    poses
        .iter()
        .enumerate()
        .map(|(i, p)| PositionsFrame {
            index: indices.get(i).copied().unwrap_or(i),
            time: times.get(i).copied().flatten(),
            joints: p.joints.clone(),
        })
        .collect()
}

/// Reads a positions file for a skeleton (exporters and tests read what `solve` wrote).
pub fn parse(src: &str, skeleton: &Skeleton) -> Result<Vec<PositionsFrame>, InputError> {
    let v: Value = serde_json::from_str(src).map_err(|e| InputError::from_json(&e))?;
    if v.get("format").and_then(Value::as_str) != Some(FORMAT) {
        return Err(InputError::new(format!(
            "not a {FORMAT} file (its format field)"
        )));
    }
    let frames = v
        .get("frames")
        .and_then(Value::as_array)
        .ok_or_else(|| InputError::new("'frames' must be a list"))?;
    frames
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let index = f.get("index").and_then(Value::as_u64).ok_or_else(|| {
                InputError::new(format!("frame {i}: 'index' must be a whole number"))
            })? as usize;
            let time = f.get("time").and_then(Value::as_f64);
            let mut joints = vec![None; skeleton.len()];
            if let Some(m) = f.get("joints").and_then(Value::as_object) {
                for (name, p) in m {
                    let Some(j) = skeleton.index_of(name) else {
                        continue;
                    };
                    if p.is_null() {
                        continue;
                    }
                    let a = p.as_array().filter(|a| a.len() == 3).ok_or_else(|| {
                        InputError::new(format!(
                            "frame {index}: joint '{name}' must be [x, y, z] or null"
                        ))
                    })?;
                    let c: Vec<f64> = a.iter().filter_map(Value::as_f64).collect();
                    if c.len() != 3 {
                        return Err(InputError::new(format!(
                            "frame {index}: joint '{name}' must hold numbers"
                        )));
                    }
                    joints[j] = Some(DVec3::new(c[0], c[1], c[2]));
                }
            }
            Ok(PositionsFrame {
                index,
                time,
                joints,
            })
        })
        .collect()
}
