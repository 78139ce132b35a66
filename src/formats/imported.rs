//! What every 2D importer (COCO, OpenPose, AnimatedDrawings, celcap-keypoints/1) gives: frames of
//! named 2D points in the source's own joint names, before they are mapped onto a skeleton.

use std::collections::BTreeMap;

use crate::solve::Depth;

/// One point of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point2 {
    /// Pixels, u right, v down.
    pub at: [f64; 2],
    /// Labelled but hidden in the picture.
    pub occluded: bool,
    /// A near/far bit, when the source has one.
    pub depth: Option<Depth>,
}

impl Point2 {
    pub fn visible(u: f64, v: f64) -> Point2 {
        Point2 {
            at: [u, v],
            occluded: false,
            depth: None,
        }
    }
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImportedFrame {
    /// 0-based frame number in the shot.
    pub index: usize,
    /// The picture the source names for this frame, when it names one.
    pub image: Option<String>,
    pub joints: BTreeMap<String, Point2>,
}

/// A whole imported shot.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Imported {
    /// Which importer read it (`keypoints`, `coco`, `openpose-body25`, `openpose-coco18`,
    /// `char_cfg`): picks the built-in joint-name map.
    pub kind: String,
    pub frames: Vec<ImportedFrame>,
    pub fps: Option<f64>,
    pub pixels_per_unit: Option<f64>,
    pub image_size: Option<[f64; 2]>,
    /// Things the user should know (several people in a frame, skipped files).
    pub warnings: Vec<String>,
}

impl Imported {
    /// Every source joint name used, sorted.
    pub fn names(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .frames
            .iter()
            .flat_map(|f| f.joints.keys().cloned())
            .collect();
        v.sort();
        v.dedup();
        v
    }
}

/// A finite number from a JSON value, or an error message.
pub(crate) fn finite(v: &serde_json::Value, what: &str) -> Result<f64, String> {
    v.as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| format!("{what}: expected a finite number, found {v}"))
}
