//! In-betweens: a frame without its own click of a joint, between two key frames that have it,
//! gets the joint interpolated from the key frames (linear, or a Catmull-Rom spline through them),
//! and the near/far bit of the nearer key (the earlier on a tie; the other key's when the nearer
//! has none).

use glam::DVec2;

use super::model::{Interpolation, SessionFile};
use crate::skeleton::Skeleton;
use crate::solve::Depth;

/// The key frames of one joint: the frames (ascending) where a key frame has its position.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointKeys {
    pub frames: Vec<usize>,
    pub points: Vec<DVec2>,
    /// The user's bit on each key.
    pub depth: Vec<Option<Depth>>,
}

/// The key frames of every joint of the skeleton.
pub fn joint_keys(file: &SessionFile, skeleton: &Skeleton) -> Vec<JointKeys> {
    let mut out = vec![JointKeys::default(); skeleton.len()];
    for (&frame, ann) in &file.frames {
        if !ann.key {
            continue;
        }
        for (name, m) in &ann.joints {
            let (Some(j), Some([u, v])) = (skeleton.index_of(name), m.at) else {
                continue;
            };
            let k = &mut out[j];
            k.frames.push(frame);
            k.points.push(DVec2::new(u, v));
            k.depth.push(m.user_depth());
        }
    }
    out
}

impl JointKeys {
    /// The interpolated position and bit at `frame`, strictly between two keys; `None` outside
    /// the keys or on a key.
    pub fn at(&self, frame: usize, how: Interpolation) -> Option<(DVec2, Option<Depth>)> {
        // i: the first key after `frame`.
        let i = match self.frames.binary_search(&frame) {
            Ok(_) => return None,
            Err(i) => i,
        };
        if i == 0 || i >= self.frames.len() {
            return None;
        }
        let (a, b) = (i - 1, i);
        let (t1, t2) = (self.frames[a] as f64, self.frames[b] as f64);
        let t = frame as f64;
        let s = (t - t1) / (t2 - t1);
        let (p1, p2) = (self.points[a], self.points[b]);
        let p = match how {
            Interpolation::Linear => p1 + (p2 - p1) * s,
            Interpolation::Spline => {
                let h = t2 - t1;
                let m1 = self.tangent(a);
                let m2 = self.tangent(b);
                let (s2, s3) = (s * s, s * s * s);
                let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
                let h10 = s3 - 2.0 * s2 + s;
                let h01 = -2.0 * s3 + 3.0 * s2;
                let h11 = s3 - s2;
                p1 * h00 + m1 * (h10 * h) + p2 * h01 + m2 * (h11 * h)
            }
        };
        let (near, far) = if t - t1 <= t2 - t { (a, b) } else { (b, a) };
        let depth = self.depth[near].or(self.depth[far]);
        Some((p, depth))
    }

    /// Catmull-Rom tangent at key `i` (pixels per frame) for keys at uneven spacing; one-sided at
    /// the ends.
    fn tangent(&self, i: usize) -> DVec2 {
        let n = self.frames.len();
        let (lo, hi) = (i.saturating_sub(1), (i + 1).min(n - 1));
        if lo == hi {
            return DVec2::ZERO;
        }
        (self.points[hi] - self.points[lo]) / (self.frames[hi] as f64 - self.frames[lo] as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keys(frames: &[usize], pts: &[(f64, f64)]) -> JointKeys {
        JointKeys {
            frames: frames.to_vec(),
            points: pts.iter().map(|&(u, v)| DVec2::new(u, v)).collect(),
            depth: vec![None; frames.len()],
        }
    }

    #[test]
    fn linear_and_spline_pass_through_and_between_keys() {
        let k = keys(&[0, 4, 8], &[(0.0, 0.0), (40.0, 0.0), (80.0, 0.0)]);
        for how in [Interpolation::Linear, Interpolation::Spline] {
            let (p, _) = k.at(2, how).unwrap();
            assert!((p - DVec2::new(20.0, 0.0)).length() < 1e-9, "{how:?} {p}");
            assert!(k.at(4, how).is_none());
            assert!(k.at(9, how).is_none());
        }
        // A curve: the spline bends where the line does not.
        let k = keys(&[0, 4, 8], &[(0.0, 0.0), (40.0, 40.0), (80.0, 0.0)]);
        let (l, _) = k.at(2, Interpolation::Linear).unwrap();
        let (s, _) = k.at(2, Interpolation::Spline).unwrap();
        assert!((l - DVec2::new(20.0, 20.0)).length() < 1e-9);
        assert!(s.y > l.y, "{s} vs {l}");
        // Continuous at the key: just before and just after are close.
        let k = keys(&[0, 100, 200], &[(0.0, 0.0), (40.0, 40.0), (80.0, 0.0)]);
        let (a, _) = k.at(99, Interpolation::Spline).unwrap();
        let (b, _) = k.at(101, Interpolation::Spline).unwrap();
        assert!((a - b).length() < 1.0);
    }

    #[test]
    fn bits_come_from_the_nearer_key() {
        let mut k = keys(&[0, 10], &[(0.0, 0.0), (10.0, 0.0)]);
        k.depth = vec![Some(Depth::Near), Some(Depth::Far)];
        assert_eq!(k.at(3, Interpolation::Linear).unwrap().1, Some(Depth::Near));
        assert_eq!(k.at(5, Interpolation::Linear).unwrap().1, Some(Depth::Near));
        assert_eq!(k.at(6, Interpolation::Linear).unwrap().1, Some(Depth::Far));
        k.depth = vec![None, Some(Depth::Far)];
        assert_eq!(k.at(1, Interpolation::Linear).unwrap().1, Some(Depth::Far));
    }
}
