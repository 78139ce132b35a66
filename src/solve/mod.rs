//! The paper's maths: from 2D clicks, near/far bits and bone lengths to 3D joints. No file or
//! terminal I/O here.
//!
//! Conventions, stated once:
//! - Pixels: origin at the image's top-left, u to the right, v DOWN (as in the keypoints file).
//! - Camera frame (the solution): right-handed, y UP, z TOWARD the viewer; the orthographic camera
//!   looks down -z. A joint [`Depth::Near`] its parent has a larger z than the parent.
//! - Scale: `pixels_per_unit` (ppu) pixels per skeleton unit (the paper's s is 1/ppu). A segment
//!   scale `k` multiplies it for the bones of that segment: a head drawn 1.5 times too big has
//!   k = 1.5, so its bones' 2D displacements map to 3D with ppu * 1.5 while keeping their lengths.
//! - Everything is f64: near d = r the square root amplifies rounding, and the positions must
//!   come back within 1e-6 of the figure's span.

pub mod ask;
pub mod camera;
pub mod contact;
pub mod depth_fit;
pub mod frame;
pub mod holds;
pub mod infer;
mod par;
pub mod pipeline;
pub mod prior;
pub mod rigid;
pub mod robust;
pub mod root;
pub mod scale;
pub mod shot;
pub mod slips;
pub mod smooth;
pub mod temporal;
pub mod upright;

pub use camera::{OrbitCamera, Viewport};
pub use frame::{solve_frame, Clamp, FramePose};
pub use pipeline::{solve_observations, SolveOptions, Solved};
pub use root::{RootDepth, RootPlan};
pub use scale::{scale_bound, scale_candidates_from_triple, ScaleEstimate};
pub use shot::{solve_shot, ShotInput, ShotSolution};
pub use temporal::{shot_noise, solve_shot_temporal, TemporalParams};

use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::skeleton::Skeleton;

/// Whether a joint is nearer to the camera than its parent or farther.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Depth {
    Near,
    Far,
}

impl Depth {
    /// The sign of the child's z minus the parent's z (z toward the viewer).
    pub fn sign(self) -> f64 {
        match self {
            Depth::Near => 1.0,
            Depth::Far => -1.0,
        }
    }

    /// Its name in files and messages (`near`, `far`; as serialized).
    pub fn name(self) -> &'static str {
        match self {
            Depth::Near => "near",
            Depth::Far => "far",
        }
    }

    pub fn flipped(self) -> Depth {
        match self {
            Depth::Near => Depth::Far,
            Depth::Far => Depth::Near,
        }
    }

    /// The bit whose sign `dz` has (ties: near).
    pub fn from_dz(dz: f64) -> Depth {
        if dz < 0.0 {
            Depth::Far
        } else {
            Depth::Near
        }
    }
}

/// The orthographic scale: global pixels per unit and one factor per segment.
#[derive(Debug, Clone, PartialEq)]
pub struct Scales {
    pub pixels_per_unit: f64,
    /// One factor per skeleton segment (1 = drawn to scale).
    pub segments: Vec<f64>,
}

impl Scales {
    /// The same scale for every bone.
    pub fn uniform(pixels_per_unit: f64, skeleton: &Skeleton) -> Scales {
        Scales {
            pixels_per_unit,
            segments: vec![1.0; skeleton.segments.len()],
        }
    }

    /// Pixels per unit for the bone ending at `joint`.
    pub fn bone_ppu(&self, skeleton: &Skeleton, joint: usize) -> f64 {
        let k = skeleton.joints[joint]
            .segment
            .and_then(|s| self.segments.get(s).copied())
            .unwrap_or(1.0);
        self.pixels_per_unit * k
    }
}

/// What the user gave for one frame: a pixel per clicked joint and a bit per joint (root's
/// ignored); `None` is "not clicked" / "unknown".
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameObs {
    pub points: Vec<Option<DVec2>>,
    pub depth: Vec<Option<Depth>>,
}

impl FrameObs {
    /// An empty frame for a skeleton of `n` joints.
    pub fn empty(n: usize) -> FrameObs {
        FrameObs {
            points: vec![None; n],
            depth: vec![None; n],
        }
    }

    /// Whether this joint and all its ancestors are clicked (so it can be reconstructed).
    pub fn reachable(&self, skeleton: &Skeleton, joint: usize) -> bool {
        let mut j = Some(joint);
        while let Some(k) = j {
            if self.points.get(k).copied().flatten().is_none() {
                return false;
            }
            j = skeleton.joints[k].parent;
        }
        true
    }
}
