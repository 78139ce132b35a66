//! A whole shot: bits resolved for every frame, every frame solved, root depths chained.

use super::frame::{solve_frame, FramePose};
use super::root::{root_depths, RootPlan};
use super::{Depth, FrameObs, Scales};
use crate::skeleton::Skeleton;

/// Everything a shot solve needs.
#[derive(Debug, Clone, Copy)]
pub struct ShotInput<'a> {
    pub skeleton: &'a Skeleton,
    pub frames: &'a [FrameObs],
    /// Seconds, one per frame.
    pub times: &'a [f64],
    /// One scale for every frame, or one per frame.
    pub scales: &'a [Scales],
    pub root: &'a RootPlan,
}

impl<'a> ShotInput<'a> {
    pub fn scales_at(&self, f: usize) -> &'a Scales {
        if self.scales.len() == 1 {
            &self.scales[0]
        } else {
            &self.scales[f.min(self.scales.len() - 1)]
        }
    }
}

/// The solution of a shot.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ShotSolution {
    /// Per frame, the 3D joints (root depth applied) and the clamped bones.
    pub poses: Vec<FramePose>,
    /// Per frame and joint, the bit used.
    pub bits: Vec<Vec<Depth>>,
    /// Per frame and joint, whether the program chose the bit (the user gave none).
    pub proposed: Vec<Vec<bool>>,
    /// Root z per frame.
    pub root_z: Vec<f64>,
    /// When asked for ([`super::SolveOptions::doubts`]), per frame and joint how sure the
    /// near/far inference is of a proposed bit: what reading that bone (or its sibling group)
    /// the other way there would cost at best beyond the chosen reading, over the squared bone
    /// length, in the inference's units (the jerk of the depth, and the pose priors). Small is
    /// doubtful: a pass through the picture plane the drawings tell little about. Infinite for
    /// the user's bits and the root. Empty when not asked for.
    pub doubt: Vec<Vec<f64>>,
}

/// Chooses the bits the user did not give: the side of the same bone in the previous frame
/// (continuity), else the side of the rest pose (ties: near). The temporal inference replaces this
/// with a whole-shot choice where it is available.
pub fn default_bits(
    skeleton: &Skeleton,
    obs: &FrameObs,
    previous: Option<(&FramePose, &[Depth])>,
) -> (Vec<Depth>, Vec<bool>) {
    let n = skeleton.len();
    let mut bits = Vec::with_capacity(n);
    let mut proposed = Vec::with_capacity(n);
    for j in 0..n {
        if let Some(b) = obs.depth.get(j).copied().flatten() {
            bits.push(b);
            proposed.push(false);
            continue;
        }
        proposed.push(skeleton.joints[j].parent.is_some());
        let from_prev = previous.and_then(|(pose, pbits)| {
            let p = skeleton.joints[j].parent?;
            let (a, b) = (pose.joints[j]?, pose.joints[p]?);
            let dz = a.z - b.z;
            if dz.abs() > 1e-9 {
                Some(Depth::from_dz(dz))
            } else {
                pbits.get(j).copied()
            }
        });
        bits.push(from_prev.unwrap_or_else(|| Depth::from_dz(skeleton.joints[j].offset.z)));
    }
    (bits, proposed)
}

/// Solves every frame of a shot.
pub fn solve_shot(input: &ShotInput) -> ShotSolution {
    let n = input.frames.len();
    let mut poses: Vec<FramePose> = Vec::with_capacity(n);
    let mut bits: Vec<Vec<Depth>> = Vec::with_capacity(n);
    let mut proposed = Vec::with_capacity(n);
    for (f, obs) in input.frames.iter().enumerate() {
        let prev = f.checked_sub(1).map(|p| (&poses[p], bits[p].as_slice()));
        let (b, pr) = default_bits(input.skeleton, obs, prev);
        let pose = solve_frame(input.skeleton, obs, &b, input.scales_at(f), 0.0);
        poses.push(pose);
        bits.push(b);
        proposed.push(pr);
    }
    finish(input, poses, bits, proposed)
}

/// Applies the root-depth plan to poses solved with the root at z = 0.
pub fn finish(
    input: &ShotInput,
    mut poses: Vec<FramePose>,
    bits: Vec<Vec<Depth>>,
    proposed: Vec<Vec<bool>>,
) -> ShotSolution {
    let n = poses.len();
    let ppu: Vec<f64> = (0..n).map(|f| input.scales_at(f).pixels_per_unit).collect();
    let times: Vec<f64> = (0..n)
        .map(|f| input.times.get(f).copied().unwrap_or(f as f64))
        .collect();
    let root_z = root_depths(&poses, &times, &ppu, input.root);
    for (pose, &z) in poses.iter_mut().zip(&root_z) {
        for p in pose.joints.iter_mut() {
            // A joint pushed past what f64 holds is not reconstructed (never an infinity).
            *p = p
                .map(|mut q| {
                    q.z += z;
                    q
                })
                .filter(|q| q.is_finite());
        }
    }
    ShotSolution {
        poses,
        bits,
        proposed,
        root_z,
        doubt: Vec::new(),
    }
}
