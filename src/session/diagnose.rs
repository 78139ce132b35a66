//! Per-frame diagnostics of a solved shot: what was clicked, which bones were clamped, the scale
//! each frame suggests, and residuals (how far the 3D result is from the drawing and from the
//! skeleton's bone lengths, in pixels).

use crate::skeleton::Skeleton;
use crate::solve::{FrameObs, Solved};

#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameDiag {
    /// Joints with a 2D position (own or interpolated).
    pub given: usize,
    /// Joints the solve reconstructed.
    pub solved: usize,
    /// Clamped bones: (joint the bone ends at, pixels too long).
    pub clamped: Vec<(usize, f64)>,
    /// Largest distance between a drawn bone and the 3D bone projected back, pixels.
    pub reprojection_px: f64,
    /// Largest difference between a reconstructed bone's length and the skeleton's, pixels.
    pub length_px: f64,
    /// This frame's three-point scale estimate and its bound (pixels per unit).
    pub scale_triple: Option<f64>,
    pub scale_bound: Option<f64>,
}

pub fn diagnose(skeleton: &Skeleton, frames: &[FrameObs], solved: &Solved) -> Vec<FrameDiag> {
    let sol = &solved.solution;
    frames
        .iter()
        .enumerate()
        .map(|(f, o)| {
            let mut d = FrameDiag {
                given: o.points.iter().filter(|p| p.is_some()).count(),
                scale_triple: solved.estimate.frame_triples.get(f).copied().flatten(),
                scale_bound: solved.estimate.frame_bounds.get(f).copied().flatten(),
                ..Default::default()
            };
            let Some(pose) = sol.poses.get(f) else {
                return d;
            };
            d.solved = pose.joints.iter().filter(|p| p.is_some()).count();
            d.clamped = pose
                .clamped
                .iter()
                .map(|c| (c.joint, c.excess_px))
                .collect();
            for j in skeleton.bones() {
                let p = skeleton.joints[j].parent.unwrap_or(0);
                let (Some(a), Some(b), Some(ua), Some(ub)) =
                    (pose.joints[j], pose.joints[p], o.points[j], o.points[p])
                else {
                    continue;
                };
                let ppu = solved.scales.bone_ppu(skeleton, j);
                let bone = a - b;
                let proj = glam::DVec2::new(bone.x, -bone.y) * ppu;
                d.reprojection_px = d.reprojection_px.max((proj - (ua - ub)).length());
                d.length_px = d
                    .length_px
                    .max((bone.length() - skeleton.bone_length(j)).abs() * ppu);
            }
            d
        })
        .collect()
}
