//! From solved 3D joints to a skeletal motion: per frame the root translation and every joint's
//! rotation relative to its parent (the rest pose has every rotation the identity). No I/O.
//!
//! - A joint with one child bone (or several pointing the same way) gets the smallest rotation
//!   that turns the rest bone, as carried by the parent, onto the solved one: a pure swing in the
//!   parent's frame, so the twist is minimal and follows the parent continuously. When the solved
//!   bone points straight back (no unique swing) the previous frame's rotation is kept.
//! - A joint with several child bones in different directions (hips, chest) gets the best-fit
//!   rotation of its rest child offsets onto the solved ones (Horn's quaternion method).
//! - A joint whose children all have zero rest length, or that has no children, keeps the parent's
//!   orientation (identity local rotation): nothing in the solve says how it turns.
//! - A joint that could not be solved in a frame (not clicked) keeps its previous local rotation
//!   (the identity before the first frame that has it); a frame without a root keeps the previous
//!   root position.
//! - Quaternions keep the sign of the previous frame's, so interpolating consecutive frames takes
//!   the short way.

use glam::{DMat3, DQuat, DVec3};

use crate::skeleton::Skeleton;
use crate::solve::FramePose;

/// A skeletal motion sampled at given times.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// Number of joints (the skeleton's).
    pub joints: usize,
    /// Seconds of each sample, increasing.
    pub times: Vec<f64>,
    /// Per sample, the root joint's position (its node translation).
    pub root: Vec<DVec3>,
    /// Per sample and joint (`sample * joints + joint`), the rotation relative to the parent.
    pub local: Vec<DQuat>,
}

/// Rest bones shorter than this fraction of the figure's span do not orient their parent.
const MIN_BONE_FRAC: f64 = 1e-9;

impl Motion {
    pub fn frames(&self) -> usize {
        self.times.len()
    }

    /// The local rotations of one sample.
    pub fn rotations(&self, frame: usize) -> &[DQuat] {
        &self.local[frame * self.joints..(frame + 1) * self.joints]
    }

    /// World positions of every joint in one sample (forward kinematics over the rest offsets).
    pub fn world_positions(&self, skeleton: &Skeleton, frame: usize) -> Vec<DVec3> {
        let rot = self.rotations(frame);
        let n = skeleton.len();
        let mut world = vec![DQuat::IDENTITY; n];
        let mut pos = vec![DVec3::ZERO; n];
        for j in 0..n {
            match skeleton.joints[j].parent {
                None => {
                    world[j] = rot[j];
                    pos[j] = self.root[frame];
                }
                Some(p) => {
                    world[j] = world[p] * rot[j];
                    pos[j] = pos[p] + world[p] * skeleton.joints[j].offset;
                }
            }
        }
        pos
    }

    /// Builds the motion from solved poses, one sample per pose at `times`. Samples whose time is
    /// not after the previous one are dropped (times must increase).
    pub fn from_poses(skeleton: &Skeleton, poses: &[FramePose], times: &[f64]) -> Motion {
        let n = skeleton.len();
        let min_len = MIN_BONE_FRAC * skeleton.rest_span().max(1e-300);
        // Per joint: the children whose rest bone can orient it.
        let kids: Vec<Vec<usize>> = (0..n)
            .map(|j| {
                skeleton
                    .children(j)
                    .filter(|&c| skeleton.joints[c].offset.length() > min_len)
                    .collect()
            })
            .collect();
        let mut out = Motion {
            joints: n,
            times: Vec::with_capacity(poses.len()),
            root: Vec::with_capacity(poses.len()),
            local: Vec::with_capacity(poses.len() * n),
        };
        let mut prev_local = vec![DQuat::IDENTITY; n];
        let mut prev_root = DVec3::ZERO;
        let mut world = vec![DQuat::IDENTITY; n];
        let mut dirs: Vec<(DVec3, DVec3)> = Vec::new();
        for (f, pose) in poses.iter().enumerate() {
            let t = times.get(f).copied().unwrap_or(f as f64);
            if !t.is_finite() || out.times.last().is_some_and(|&last| t <= last) {
                continue;
            }
            let at = |j: usize| {
                pose.joints
                    .get(j)
                    .copied()
                    .flatten()
                    .filter(|p| p.is_finite())
            };
            if let Some(r) = at(0) {
                prev_root = r;
            }
            for j in 0..n {
                let parent_world = skeleton.joints[j]
                    .parent
                    .map_or(DQuat::IDENTITY, |p| world[p]);
                let local = match at(j) {
                    None => prev_local[j],
                    Some(pj) => {
                        dirs.clear();
                        for &c in &kids[j] {
                            if let Some(pc) = at(c) {
                                let d = pc - pj;
                                if d.length() > min_len {
                                    dirs.push((
                                        skeleton.joints[c].offset.normalize(),
                                        d.normalize(),
                                    ));
                                }
                            }
                        }
                        orient(parent_world, &dirs, prev_local[j], kids[j].is_empty())
                    }
                };
                let local = if local.dot(prev_local[j]) < 0.0 {
                    -local
                } else {
                    local
                };
                prev_local[j] = local;
                world[j] = (parent_world * local).normalize();
            }
            out.times.push(t);
            out.root.push(prev_root);
            out.local.extend_from_slice(&prev_local);
        }
        out
    }

    /// Samples the motion every `1 / fps` seconds from its first time to its last (the
    /// in-betweens of key frames): rotations by spherical interpolation, the root linearly.
    /// `max_frames` bounds the output; `None` when it would exceed it.
    pub fn resample(&self, fps: f64, max_frames: usize) -> Option<Motion> {
        let n = self.joints;
        let (Some(&t0), Some(&t1)) = (self.times.first(), self.times.last()) else {
            return Some(self.clone());
        };
        if !(fps.is_finite() && fps > 0.0) {
            return None;
        }
        let count = ((t1 - t0) * fps + 1e-6).floor() + 1.0;
        if !(count.is_finite() && count >= 1.0 && count <= max_frames as f64) {
            return None;
        }
        let count = count as usize;
        let mut out = Motion {
            joints: n,
            times: Vec::with_capacity(count),
            root: Vec::with_capacity(count),
            local: Vec::with_capacity(count * n),
        };
        let mut seg = 0;
        for k in 0..count {
            let t = t0 + k as f64 / fps;
            while seg + 1 < self.times.len() && self.times[seg + 1] <= t + 1e-9 {
                seg += 1;
            }
            out.times.push(t);
            if seg + 1 >= self.times.len() {
                out.root.push(self.root[seg]);
                out.local.extend_from_slice(self.rotations(seg));
                continue;
            }
            let (ta, tb) = (self.times[seg], self.times[seg + 1]);
            let s = ((t - ta) / (tb - ta)).clamp(0.0, 1.0);
            out.root.push(self.root[seg].lerp(self.root[seg + 1], s));
            let (a, b) = (self.rotations(seg), self.rotations(seg + 1));
            for j in 0..n {
                out.local.push(if s <= 1e-12 {
                    a[j]
                } else {
                    a[j].slerp(b[j], s).normalize()
                });
            }
        }
        Some(out)
    }
}

/// The local rotation of a joint whose parent's world rotation is `parent_world`, from pairs of
/// (rest bone direction, solved bone direction), both unit, the rest one in the rest frame.
fn orient(parent_world: DQuat, dirs: &[(DVec3, DVec3)], previous: DQuat, leaf: bool) -> DQuat {
    if leaf || dirs.is_empty() {
        return if leaf { DQuat::IDENTITY } else { previous };
    }
    let spread = dirs.iter().any(|(r, _)| r.cross(dirs[0].0).length() > 1e-6);
    if !spread {
        // One direction: the swing from the rest bone (carried by the parent) to the solved one.
        let mean: DVec3 = dirs.iter().map(|d| d.1).sum();
        if mean.length() < 1e-12 {
            return previous;
        }
        let a = (parent_world * dirs[0].0).normalize();
        let b = mean.normalize();
        if a.dot(b) < -1.0 + 1e-9 {
            return previous;
        }
        let swing = DQuat::from_rotation_arc(a, b);
        return (parent_world.inverse() * swing * parent_world).normalize();
    }
    let world = best_fit_rotation(dirs);
    (parent_world.inverse() * world).normalize()
}

/// The rotation R minimising the sum of |R a - b|^2 over the pairs (Horn 1987): the eigenvector of
/// the largest eigenvalue of a symmetric 4x4 matrix, found by Jacobi sweeps.
#[allow(clippy::needless_range_loop)]
pub fn best_fit_rotation(pairs: &[(DVec3, DVec3)]) -> DQuat {
    let mut s = DMat3::ZERO;
    for (a, b) in pairs {
        // s[i][k] = sum a_i b_k, stored column-major: column k holds b_k * a.
        s += DMat3::from_cols(*a * b.x, *a * b.y, *a * b.z);
    }
    let m = |i: usize, k: usize| s.col(k)[i];
    let (sxx, sxy, sxz) = (m(0, 0), m(0, 1), m(0, 2));
    let (syx, syy, syz) = (m(1, 0), m(1, 1), m(1, 2));
    let (szx, szy, szz) = (m(2, 0), m(2, 1), m(2, 2));
    let mut n = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let mut v = [[0.0f64; 4]; 4];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _sweep in 0..50 {
        let off: f64 = (0..4)
            .flat_map(|p| (p + 1..4).map(move |q| (p, q)))
            .map(|(p, q)| n[p][q] * n[p][q])
            .sum();
        if off < 1e-30 {
            break;
        }
        for p in 0..4 {
            for q in p + 1..4 {
                if n[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (n[q][q] - n[p][p]) / (2.0 * n[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let sn = t * c;
                for k in 0..4 {
                    let (a, b) = (n[k][p], n[k][q]);
                    n[k][p] = c * a - sn * b;
                    n[k][q] = sn * a + c * b;
                }
                for k in 0..4 {
                    let (a, b) = (n[p][k], n[q][k]);
                    n[p][k] = c * a - sn * b;
                    n[q][k] = sn * a + c * b;
                }
                for row in v.iter_mut() {
                    let (a, b) = (row[p], row[q]);
                    row[p] = c * a - sn * b;
                    row[q] = sn * a + c * b;
                }
            }
        }
    }
    let best = (0..4)
        .max_by(|&a, &b| n[a][a].total_cmp(&n[b][b]))
        .unwrap_or(0);
    // Eigenvector (w, x, y, z) is column `best` of v.
    let q = DQuat::from_xyzw(v[1][best], v[2][best], v[3][best], v[0][best]);
    if q.length() < 1e-12 {
        DQuat::IDENTITY
    } else {
        q.normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn best_fit_recovers_a_rotation() {
        let r = DQuat::from_euler(glam::EulerRot::ZXY, 0.7, -1.2, 2.5);
        let a = [
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.3).normalize(),
            DVec3::new(-0.5, -0.2, 1.0).normalize(),
        ];
        let pairs: Vec<(DVec3, DVec3)> = a.iter().map(|&a| (a, r * a)).collect();
        let q = best_fit_rotation(&pairs);
        assert!(q.dot(r).abs() > 1.0 - 1e-12, "{q:?} vs {r:?}");
        // Two non-collinear pairs are enough.
        let q = best_fit_rotation(&pairs[..2]);
        assert!(q.dot(r).abs() > 1.0 - 1e-12, "{q:?} vs {r:?}");
    }

    #[test]
    fn unsolved_joints_keep_their_previous_rotation() {
        let s = Skeleton::from_tree(
            "chain",
            &[
                ("a".into(), None, DVec3::ZERO),
                ("b".into(), Some("a".into()), DVec3::Y),
                ("c".into(), Some("b".into()), DVec3::Y),
            ],
        )
        .unwrap();
        let pose = |c: Option<DVec3>, root: Option<DVec3>| FramePose {
            joints: vec![root, root.map(|r| r + DVec3::Y), c],
            clamped: Vec::new(),
        };
        let poses = [
            pose(Some(DVec3::new(1.0, 1.0, 0.0)), Some(DVec3::ZERO)),
            pose(None, Some(DVec3::X)),
            pose(None, None),
        ];
        let m = Motion::from_poses(&s, &poses, &[0.0, 1.0, 2.0]);
        assert_eq!(m.frames(), 3);
        // Frame 1: c not clicked, b keeps its bend; frame 2: no root, the root stays put.
        assert!(m.rotations(1)[1].dot(m.rotations(0)[1]) > 1.0 - 1e-12);
        assert_eq!(m.root[2], DVec3::X);
        let p = m.world_positions(&s, 0);
        assert!((p[2] - DVec3::new(1.0, 1.0, 0.0)).length() < 1e-12);
        // Times that do not increase are dropped.
        let m = Motion::from_poses(&s, &poses, &[0.0, 0.0, 2.0]);
        assert_eq!(m.frames(), 2);
    }

    #[test]
    fn swing_is_minimal_and_reproduces_the_bone() {
        let w = DQuat::from_rotation_y(0.4);
        let rest = DVec3::Y;
        let target = DVec3::new(1.0, 1.0, 0.0).normalize();
        let l = orient(w, &[(rest, target)], DQuat::IDENTITY, false);
        assert!(((w * l) * rest - target).length() < 1e-12);
        // A pure swing: its axis is perpendicular to the bone as carried by the parent.
        let (axis, _) = l.to_axis_angle();
        assert!(axis.dot(rest).abs() < 1e-9);
    }
}
