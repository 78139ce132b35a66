//! OpenPose per-frame JSON (`{"people": [{"pose_keypoints_2d": [x, y, c, ...]}]}`), BODY_25 (25
//! points) or COCO-18 (18 points) by the list's length. A folder of such files is a shot (files in
//! natural order: OpenPose numbers them `name_000000000012_keypoints.json`); one file is a single
//! frame. A point of confidence 0 is absent; of several people the most confident is taken.

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::Value;

use super::imported::{finite, Imported, ImportedFrame, Point2};
use crate::error::{line_of, Error, InputError};

pub const BODY25: [&str; 25] = [
    "Nose",
    "Neck",
    "RShoulder",
    "RElbow",
    "RWrist",
    "LShoulder",
    "LElbow",
    "LWrist",
    "MidHip",
    "RHip",
    "RKnee",
    "RAnkle",
    "LHip",
    "LKnee",
    "LAnkle",
    "REye",
    "LEye",
    "REar",
    "LEar",
    "LBigToe",
    "LSmallToe",
    "LHeel",
    "RBigToe",
    "RSmallToe",
    "RHeel",
];

pub const COCO18: [&str; 18] = [
    "Nose",
    "Neck",
    "RShoulder",
    "RElbow",
    "RWrist",
    "LShoulder",
    "LElbow",
    "LWrist",
    "RHip",
    "RKnee",
    "RAnkle",
    "LHip",
    "LKnee",
    "LAnkle",
    "REye",
    "LEye",
    "REar",
    "LEar",
];

/// Whether a parsed JSON value looks like an OpenPose frame.
pub fn looks_like(v: &Value) -> bool {
    v.get("people").is_some_and(Value::is_array)
}

/// One parsed frame: the points of the chosen person, the model (`openpose-body25` or
/// `openpose-coco18`, none without people), and how many people there were.
pub type ParsedFrame = (BTreeMap<String, Point2>, Option<&'static str>, usize);

/// Parses one OpenPose frame.
pub fn parse_frame(src: &str) -> Result<ParsedFrame, InputError> {
    let v: Value = serde_json::from_str(src).map_err(|e| InputError::from_json(&e))?;
    let people = v.get("people").and_then(Value::as_array).ok_or_else(|| {
        InputError::new("OpenPose: expected an object with a 'people' list")
            .at(line_of(src, "\"people\"").or(Some(1)), None)
    })?;
    let at = || line_of(src, "\"pose_keypoints_2d\"");
    let mut best: Option<(f64, BTreeMap<String, Point2>, &'static str)> = None;
    for (i, p) in people.iter().enumerate() {
        let Some(kp) = p.get("pose_keypoints_2d") else {
            continue;
        };
        let kp = kp.as_array().ok_or_else(|| {
            InputError::new(format!(
                "OpenPose: person {i}: 'pose_keypoints_2d' must be a list"
            ))
            .at(at(), None)
        })?;
        if kp.is_empty() {
            continue;
        }
        let (names, kind): (&[&str], &'static str) = match kp.len() {
            75 => (&BODY25, "openpose-body25"),
            54 => (&COCO18, "openpose-coco18"),
            n => {
                return Err(InputError::new(format!(
                    "OpenPose: person {i}: 'pose_keypoints_2d' has {n} numbers; expected 75 (BODY_25) or 54 (COCO-18)"
                ))
                .at(at(), None))
            }
        };
        let mut pts = BTreeMap::new();
        let mut total = 0.0;
        for (k, t) in kp.chunks(3).enumerate() {
            let what = format!("OpenPose: person {i}, point {k}");
            let x = finite(&t[0], &what).map_err(|m| InputError::new(m).at(at(), None))?;
            let y = finite(&t[1], &what).map_err(|m| InputError::new(m).at(at(), None))?;
            let c = finite(&t[2], &what).map_err(|m| InputError::new(m).at(at(), None))?;
            if c <= 0.0 {
                continue;
            }
            total += c;
            pts.insert(names[k].to_string(), Point2::visible(x, y));
        }
        if best.as_ref().is_none_or(|b| total > b.0) {
            best = Some((total, pts, kind));
        }
    }
    Ok(match best {
        Some((_, pts, kind)) => (pts, Some(kind), people.len()),
        None => (BTreeMap::new(), None, people.len()),
    })
}

/// Reads an OpenPose file or folder of per-frame files.
pub fn read(path: &Path) -> Result<Imported, Error> {
    let files: Vec<std::path::PathBuf> = if path.is_dir() {
        let mut v: Vec<_> = std::fs::read_dir(path)
            .map_err(|e| Error::io(path, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.is_file()
                    && p.extension()
                        .and_then(|e| e.to_str())
                        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
            })
            .collect();
        v.sort_by(|a, b| {
            crate::session::source::natural_cmp(
                &a.file_name().unwrap_or_default().to_string_lossy(),
                &b.file_name().unwrap_or_default().to_string_lossy(),
            )
        });
        if v.is_empty() {
            return Err(InputError::new("no OpenPose .json files in this folder")
                .in_file(path)
                .into());
        }
        v
    } else {
        vec![path.to_path_buf()]
    };
    let mut out = Imported {
        kind: "openpose-body25".into(),
        ..Default::default()
    };
    let mut kinds = std::collections::BTreeSet::new();
    let mut crowded = 0;
    for (index, f) in files.iter().enumerate() {
        let src = super::read_text(f)?;
        let (joints, kind, people) = parse_frame(&src).map_err(|e| e.in_file(f))?;
        if let Some(k) = kind {
            kinds.insert(k);
        }
        if people > 1 {
            crowded += 1;
        }
        out.frames.push(ImportedFrame {
            index,
            image: None,
            joints,
        });
    }
    if kinds.len() > 1 {
        return Err(
            InputError::new("OpenPose: the frames mix BODY_25 and COCO-18 keypoints")
                .in_file(path)
                .into(),
        );
    }
    if let Some(k) = kinds.into_iter().next() {
        out.kind = k.into();
    }
    if crowded > 0 {
        out.warnings.push(format!(
            "{crowded} frames have several people; kept the most confident on each"
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(n: usize, people: usize) -> String {
        let mut kp = vec![0.0; n * 3];
        kp[0] = 10.0;
        kp[1] = 20.0;
        kp[2] = 0.9;
        let p = serde_json::json!({"person_id": [-1], "pose_keypoints_2d": kp});
        serde_json::json!({"version": 1.3, "people": vec![p; people]}).to_string()
    }

    #[test]
    fn reads_body25_and_coco18() {
        let (pts, kind, _) = parse_frame(&frame(25, 1)).unwrap();
        assert_eq!(kind, Some("openpose-body25"));
        assert_eq!(pts["Nose"].at, [10.0, 20.0]);
        assert_eq!(pts.len(), 1);
        let (_, kind, _) = parse_frame(&frame(18, 2)).unwrap();
        assert_eq!(kind, Some("openpose-coco18"));
        let (pts, kind, _) = parse_frame(r#"{"people": []}"#).unwrap();
        assert!(pts.is_empty() && kind.is_none());
    }

    #[test]
    fn reads_a_folder_in_natural_order() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("s_10_keypoints.json"), frame(25, 1)).unwrap();
        std::fs::write(
            d.path().join("s_2_keypoints.json"),
            frame(25, 1).replace("10.0", "99.0"),
        )
        .unwrap();
        let im = read(d.path()).unwrap();
        assert_eq!(im.frames.len(), 2);
        assert_eq!(im.frames[0].joints["Nose"].at[0], 99.0);
    }

    #[test]
    fn malformed_input_is_refused() {
        assert!(parse_frame("{}").is_err());
        let e = parse_frame(r#"{"people": [{"pose_keypoints_2d": [1, 2, 3, 4]}]}"#).unwrap_err();
        assert!(e.message.contains("75"), "{e}");
        let e = parse_frame("{\"people\": [").unwrap_err();
        assert!(e.location.line.is_some());
        let bad = frame(25, 1).replacen("10.0", "\"x\"", 1);
        assert!(parse_frame(&bad).is_err());
        let d = tempfile::tempdir().unwrap();
        assert!(read(d.path()).is_err());
        std::fs::write(d.path().join("a.json"), "{").unwrap();
        let e = read(d.path()).unwrap_err();
        assert!(e.to_string().contains("a.json"), "{e}");
    }
}
