//! Root depth per frame. An orthographic image does not show how far the root is from the camera;
//! these strategies choose it per frame range (the paper's section on root depth).

use std::ops::Range;

use super::FramePose;

/// How the root's z is chosen over a range of frames.
#[derive(Debug, Clone, PartialEq)]
pub enum RootDepth {
    /// The user's value.
    Manual { z: f64 },
    /// A planted joint (a foot) keeps its z from the previous frame.
    Contact { joint: usize },
    /// Extrapolated from the two previous frames (eq. 4).
    Velocity,
    /// The root's distance from the camera changes with the inverse of the scale (eq. 5):
    /// `distance` is the camera distance at the range's first frame, in skeleton units.
    Scale { distance: f64 },
}

/// The strategy for every frame: a default and ranges over it (later ranges win).
#[derive(Debug, Clone, PartialEq)]
pub struct RootPlan {
    pub default: RootDepth,
    pub ranges: Vec<(Range<usize>, RootDepth)>,
}

impl Default for RootPlan {
    fn default() -> Self {
        RootPlan {
            default: RootDepth::Manual { z: 0.0 },
            ranges: Vec::new(),
        }
    }
}

impl RootPlan {
    pub fn uniform(strategy: RootDepth) -> RootPlan {
        RootPlan {
            default: strategy,
            ranges: Vec::new(),
        }
    }

    /// The strategy of frame `f` and where its range starts.
    pub fn at(&self, f: usize) -> (&RootDepth, usize) {
        self.ranges
            .iter()
            .rev()
            .find(|(r, _)| r.contains(&f))
            .map(|(r, s)| (s, r.start))
            .unwrap_or((&self.default, 0))
    }
}

/// Root z per frame. `rel` are the poses solved with the root at z = 0; `times` in seconds;
/// `ppu` the global scale per frame (for [`RootDepth::Scale`]).
pub fn root_depths(rel: &[FramePose], times: &[f64], ppu: &[f64], plan: &RootPlan) -> Vec<f64> {
    let n = rel.len();
    let mut z = vec![0.0; n];
    let mut last_start = usize::MAX;
    let mut start_z = 0.0;
    for f in 0..n {
        let (strategy, start) = plan.at(f);
        if start != last_start || f == 0 {
            last_start = start;
            start_z = if f > 0 { z[f - 1] } else { 0.0 };
        }
        let prev = if f > 0 { z[f - 1] } else { 0.0 };
        let v = match *strategy {
            RootDepth::Manual { z } => z,
            RootDepth::Contact { joint } => {
                let a = f
                    .checked_sub(1)
                    .and_then(|p| rel[p].joints.get(joint).copied().flatten());
                let b = rel[f].joints.get(joint).copied().flatten();
                match (a, b) {
                    (Some(a), Some(b)) => prev + a.z - b.z,
                    _ => prev,
                }
            }
            RootDepth::Velocity => {
                if f >= 2 {
                    let dt0 = times[f - 1] - times[f - 2];
                    let dt1 = times[f] - times[f - 1];
                    if dt0.abs() > 1e-12 {
                        prev + (z[f - 1] - z[f - 2]) / dt0 * dt1
                    } else {
                        prev
                    }
                } else {
                    prev
                }
            }
            RootDepth::Scale { distance } => {
                let (p0, p1) = (ppu[start.min(n - 1)], ppu[f]);
                if p0 > 0.0 && p1 > 0.0 {
                    let d = distance * p0 / p1;
                    start_z + (distance - d)
                } else {
                    prev
                }
            }
        };
        z[f] = if v.is_finite() { v } else { prev };
    }
    z
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn pose(root: f64, foot: f64) -> FramePose {
        FramePose {
            joints: vec![
                Some(DVec3::new(0.0, 0.0, root)),
                Some(DVec3::new(0.0, -1.0, foot)),
            ],
            clamped: Vec::new(),
        }
    }

    #[test]
    fn contact_keeps_the_foot_planted() {
        let rel = vec![pose(0.0, 0.3), pose(0.0, 0.1), pose(0.0, -0.2)];
        let z = root_depths(
            &rel,
            &[0.0, 1.0, 2.0],
            &[1.0; 3],
            &RootPlan::uniform(RootDepth::Contact { joint: 1 }),
        );
        let foot: Vec<f64> = (0..3).map(|f| z[f] + rel[f].joints[1].unwrap().z).collect();
        assert!((foot[1] - foot[0]).abs() < 1e-12 && (foot[2] - foot[0]).abs() < 1e-12);
    }

    #[test]
    fn velocity_extrapolates_and_scale_follows_size() {
        let rel = vec![pose(0.0, 0.0); 4];
        let plan = RootPlan {
            default: RootDepth::Manual { z: 0.0 },
            ranges: vec![
                (0..1, RootDepth::Manual { z: 1.0 }),
                (1..2, RootDepth::Manual { z: 2.0 }),
                (2..4, RootDepth::Velocity),
            ],
        };
        let z = root_depths(&rel, &[0.0, 0.5, 1.0, 2.0], &[1.0; 4], &plan);
        assert_eq!(z, vec![1.0, 2.0, 3.0, 5.0]);
        // Twice as big on screen: half as far from the camera.
        let z = root_depths(
            &rel[..2],
            &[0.0, 1.0],
            &[10.0, 20.0],
            &RootPlan::uniform(RootDepth::Scale { distance: 8.0 }),
        );
        assert!((z[1] - 4.0).abs() < 1e-12);
    }
}
