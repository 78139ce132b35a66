//! COCO keypoints JSON: either a dataset file (`images`, `annotations`, `categories` with the
//! keypoint names) or a results list (`[{"image_id", "keypoints", "score"}]`, the 17 standard
//! names). `keypoints` is `[x1, y1, v1, x2, ...]` with v = 0 not labelled, 1 labelled but not
//! visible, 2 visible. Frames are the images in natural order of their file names (else of their
//! ids); of several people on one image the one with the most labelled points (then the highest
//! score) is taken.

use std::collections::BTreeMap;

use serde_json::Value;

use super::imported::{finite, Imported, ImportedFrame, Point2};
use crate::error::{line_of, InputError};

/// The 17 COCO person keypoints, in order.
pub const COCO17: [&str; 17] = [
    "nose",
    "left_eye",
    "right_eye",
    "left_ear",
    "right_ear",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
];

/// Whether a parsed JSON value looks like COCO keypoints.
pub fn looks_like(v: &Value) -> bool {
    match v {
        Value::Object(m) => m.contains_key("annotations"),
        Value::Array(a) => a
            .first()
            .and_then(|x| x.as_object())
            .is_some_and(|o| o.contains_key("keypoints") && o.contains_key("image_id")),
        _ => false,
    }
}

fn err(src: &str, needle: &str, msg: String) -> InputError {
    InputError::new(msg).at(line_of(src, needle), None)
}

/// Parses COCO keypoints text. Errors carry a line where one can be found.
pub fn parse(src: &str) -> Result<Imported, InputError> {
    let v: Value = serde_json::from_str(src).map_err(|e| InputError::from_json(&e))?;
    let (anns, images, names): (&Vec<Value>, Option<&Vec<Value>>, Vec<String>) = match &v {
        Value::Array(a) => (a, None, COCO17.iter().map(|s| s.to_string()).collect()),
        Value::Object(m) => {
            let anns = m
                .get("annotations")
                .and_then(Value::as_array)
                .ok_or_else(|| {
                    err(
                        src,
                        "\"annotations\"",
                        "COCO: 'annotations' must be a list".into(),
                    )
                })?;
            let images = m.get("images").and_then(Value::as_array);
            let names = match m
                .get("categories")
                .and_then(Value::as_array)
                .and_then(|c| c.iter().find_map(|c| c.get("keypoints")?.as_array()))
            {
                Some(k) => k
                    .iter()
                    .map(|n| {
                        n.as_str().map(str::to_string).ok_or_else(|| {
                            err(
                                src,
                                "\"keypoints\"",
                                "COCO: category keypoint names must be strings".into(),
                            )
                        })
                    })
                    .collect::<Result<Vec<_>, _>>()?,
                None => COCO17.iter().map(|s| s.to_string()).collect(),
            };
            (anns, images, names)
        }
        _ => {
            return Err(InputError::new(
                "COCO: expected an object with 'annotations' or a list of results",
            )
            .at(Some(1), Some(1)))
        }
    };
    // Image id -> file name.
    let mut files: BTreeMap<i64, Option<String>> = BTreeMap::new();
    if let Some(imgs) = images {
        for im in imgs {
            let id = im.get("id").and_then(Value::as_i64).ok_or_else(|| {
                err(
                    src,
                    "\"images\"",
                    "COCO: every image needs an integer 'id'".into(),
                )
            })?;
            let name = im
                .get("file_name")
                .and_then(Value::as_str)
                .map(str::to_string);
            files.insert(id, name);
        }
    }
    // Per image, the best annotation: (labelled count, score, points).
    let mut best: BTreeMap<i64, (usize, f64, BTreeMap<String, Point2>)> = BTreeMap::new();
    let mut crowded = 0usize;
    for (i, a) in anns.iter().enumerate() {
        let where_ = format!("COCO: annotation {i}");
        let image_id = a.get("image_id").and_then(Value::as_i64).ok_or_else(|| {
            err(
                src,
                "\"image_id\"",
                format!("{where_}: needs an integer 'image_id'"),
            )
        })?;
        let Some(kp) = a.get("keypoints") else {
            continue; // a box-only annotation
        };
        let kp = kp.as_array().ok_or_else(|| {
            err(
                src,
                "\"keypoints\"",
                format!("{where_}: 'keypoints' must be a list of numbers"),
            )
        })?;
        if kp.len() % 3 != 0 {
            return Err(err(
                src,
                "\"keypoints\"",
                format!(
                    "{where_}: 'keypoints' has {} numbers, not a multiple of 3 (x, y, visibility)",
                    kp.len()
                ),
            ));
        }
        if kp.len() / 3 > names.len() {
            return Err(err(
                src,
                "\"keypoints\"",
                format!(
                    "{where_}: {} keypoints but only {} names",
                    kp.len() / 3,
                    names.len()
                ),
            ));
        }
        let mut pts = BTreeMap::new();
        for (k, t) in kp.chunks(3).enumerate() {
            let x = finite(&t[0], &where_).map_err(|m| err(src, "\"keypoints\"", m))?;
            let y = finite(&t[1], &where_).map_err(|m| err(src, "\"keypoints\"", m))?;
            let vis = finite(&t[2], &where_).map_err(|m| err(src, "\"keypoints\"", m))?;
            if vis <= 0.0 {
                continue;
            }
            pts.insert(
                names[k].clone(),
                Point2 {
                    at: [x, y],
                    // Results files put a confidence here; dataset files 1 or 2.
                    occluded: images.is_some() && vis < 1.5,
                    depth: None,
                },
            );
        }
        let score = a.get("score").and_then(Value::as_f64).unwrap_or(0.0);
        let entry = (pts.len(), score, pts);
        match best.get(&image_id) {
            Some(b) => {
                crowded += 1;
                if (entry.0, entry.1) > (b.0, b.1) {
                    best.insert(image_id, entry);
                }
            }
            None => {
                best.insert(image_id, entry);
            }
        }
        files.entry(image_id).or_insert(None);
    }
    let mut order: Vec<(i64, Option<String>)> = files.into_iter().collect();
    order.sort_by(|a, b| match (&a.1, &b.1) {
        (Some(x), Some(y)) => crate::session::source::natural_cmp(x, y).then(a.0.cmp(&b.0)),
        _ => a.0.cmp(&b.0),
    });
    let frames = order
        .into_iter()
        .enumerate()
        .map(|(index, (id, image))| ImportedFrame {
            index,
            image,
            joints: best.remove(&id).map(|b| b.2).unwrap_or_default(),
        })
        .collect();
    let mut warnings = Vec::new();
    if crowded > 0 {
        warnings.push(format!(
            "{crowded} images have several people; kept the one with the most keypoints on each"
        ));
    }
    Ok(Imported {
        kind: "coco".into(),
        frames,
        warnings,
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const DATASET: &str = r#"{
  "images": [{"id": 7, "file_name": "f10.png"}, {"id": 3, "file_name": "f2.png"}],
  "annotations": [
    {"image_id": 7, "keypoints": [1, 2, 2, 3, 4, 1, 0, 0, 0]},
    {"image_id": 3, "keypoints": [5, 6, 2, 0, 0, 0, 0, 0, 0]},
    {"image_id": 3, "keypoints": [0, 0, 0, 0, 0, 0, 0, 0, 0]}
  ],
  "categories": [{"id": 1, "name": "person", "keypoints": ["a", "b", "c"]}]
}"#;

    #[test]
    fn reads_a_dataset_file_in_natural_image_order() {
        let im = parse(DATASET).unwrap();
        assert_eq!(im.frames.len(), 2);
        assert_eq!(im.frames[0].image.as_deref(), Some("f2.png"));
        assert_eq!(im.frames[0].joints["a"].at, [5.0, 6.0]);
        assert!(!im.frames[1].joints["a"].occluded);
        assert!(im.frames[1].joints["b"].occluded);
        assert!(!im.frames[1].joints.contains_key("c"));
        assert_eq!(im.warnings.len(), 1);
    }

    #[test]
    fn reads_a_results_list_with_the_standard_names() {
        let mut kp = vec![0.0; 51];
        kp[15] = 10.0;
        kp[16] = 20.0;
        kp[17] = 0.9;
        let src =
            serde_json::json!([{"image_id": 1, "category_id": 1, "keypoints": kp, "score": 0.8}])
                .to_string();
        let v: Value = serde_json::from_str(&src).unwrap();
        assert!(looks_like(&v));
        let im = parse(&src).unwrap();
        assert_eq!(im.frames[0].joints["left_shoulder"].at, [10.0, 20.0]);
    }

    #[test]
    fn malformed_input_is_refused_with_a_line() {
        let e = parse(&DATASET.replace("[1, 2, 2, 3, 4, 1, 0, 0, 0]", "[1, 2]")).unwrap_err();
        assert!(e.message.contains("multiple of 3"), "{e}");
        assert!(e.location.line.is_some());
        let e = parse(&DATASET.replace("\"image_id\": 7", "\"image_id\": \"x\"")).unwrap_err();
        assert!(e.message.contains("image_id"), "{e}");
        let e = parse("{\"annotations\": 3}").unwrap_err();
        assert!(e.message.contains("list"), "{e}");
        let e = parse("{\"annotations\": [").unwrap_err();
        assert!(e.location.line.is_some());
        let e = parse(&DATASET.replace("[1, 2, 2, 3", "[1, \"y\", 2, 3")).unwrap_err();
        assert!(e.message.contains("number"), "{e}");
    }
}
