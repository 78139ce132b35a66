//! One frame: the depth of every joint from its parent with the near/far bit (eq. 3).

use glam::{DVec2, DVec3};

use super::{Depth, FrameObs, Scales};
use crate::skeleton::Skeleton;

/// A bone whose drawn length exceeds its scaled 3D length: its depth was clamped to 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clamp {
    /// The bone, named by its end joint.
    pub joint: usize,
    /// How much too long it is drawn, in pixels.
    pub excess_px: f64,
    /// The same as a fraction of the longest possible drawn length (0.1 = 10 % too long).
    pub excess_frac: f64,
}

impl Clamp {
    /// The excess as a percentage with `decimals` decimals ("12.5%"), or, for a bone of zero
    /// length (two joints at one point clicked apart), "zero-length bone".
    pub fn excess_text(&self, decimals: usize) -> String {
        if self.excess_frac.is_finite() && self.excess_frac < 1e9 {
            format!("{:.*}%", decimals, 100.0 * self.excess_frac)
        } else {
            "zero-length bone".to_string()
        }
    }
}

/// The solved 3D joints of one frame (camera frame, skeleton units), `None` for joints that could
/// not be reconstructed, and the bones that were clamped.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FramePose {
    pub joints: Vec<Option<DVec3>>,
    pub clamped: Vec<Clamp>,
}

impl FramePose {
    pub fn absent(n: usize) -> FramePose {
        FramePose {
            joints: vec![None; n],
            clamped: Vec::new(),
        }
    }
}

/// Relative excess below which a negative radicand is rounding, not a problem worth reporting.
const CLAMP_REPORT_FRAC: f64 = 1e-6;
/// Excess in pixels below which a clamp is sub-click precision, not a problem worth reporting.
const CLAMP_REPORT_PX: f64 = 0.05;

/// The report of a bone of length `r` drawn `d` units long (plane units, at `bppu` pixels per
/// unit), when it is drawn too long by more than rounding and sub-click precision.
pub fn clamp_report(joint: usize, r: f64, d: f64, bppu: f64) -> Option<Clamp> {
    let frac = bone_depth(r, d).1?;
    let excess_px = (d - r) * bppu;
    // A drawing too large for f64 leaves the bone unsolved; there is nothing to report.
    (frac > CLAMP_REPORT_FRAC && excess_px >= CLAMP_REPORT_PX && excess_px.is_finite()).then_some(
        Clamp {
            joint,
            excess_px,
            excess_frac: if frac.is_finite() { frac } else { 1e9 },
        },
    )
}

/// Depth magnitude |dz| of a bone of length `r` whose end is `d` units from its start in the
/// image plane: sqrt(r^2 - d^2), clamped at 0. Returns the magnitude and, when clamped, the
/// excess as a fraction of r.
pub fn bone_depth(r: f64, d: f64) -> (f64, Option<f64>) {
    let rad = r * r - d * d;
    if rad >= 0.0 {
        (rad.sqrt(), None)
    } else if r > 0.0 {
        (0.0, Some(d / r - 1.0))
    } else {
        (0.0, Some(f64::INFINITY))
    }
}

/// Pixel to the camera-frame plane offset: u right, v down -> x right, y up.
pub fn pixel_delta_to_plane(delta_px: DVec2, ppu: f64) -> DVec2 {
    DVec2::new(delta_px.x, -delta_px.y) / ppu
}

/// Solves one frame. `bits[j]` is the resolved near/far bit of joint j (the root's is ignored);
/// `root_z` places the root along the view axis. A joint not clicked, and everything below it,
/// is `None`; so is a joint whose position overflows f64 (clicks or scales so extreme that
/// pixels over pixels-per-unit is not a finite number).
pub fn solve_frame(
    skeleton: &Skeleton,
    obs: &FrameObs,
    bits: &[Depth],
    scales: &Scales,
    root_z: f64,
) -> FramePose {
    let n = skeleton.len();
    let mut pose = FramePose::absent(n);
    let ppu = scales.pixels_per_unit;
    if !(ppu.is_finite() && ppu > 0.0 && root_z.is_finite()) {
        return pose;
    }
    for j in 0..n {
        let Some(uv) = obs.points.get(j).copied().flatten() else {
            continue;
        };
        if !uv.is_finite() {
            continue;
        }
        match skeleton.joints[j].parent {
            None => {
                let p = pixel_delta_to_plane(uv, ppu);
                pose.joints[j] = Some(DVec3::new(p.x, p.y, root_z)).filter(|p| p.is_finite());
            }
            Some(par) => {
                let (Some(pp), Some(puv)) = (pose.joints[par], obs.points[par]) else {
                    continue;
                };
                let bppu = scales.bone_ppu(skeleton, j);
                if !(bppu.is_finite() && bppu > 0.0) {
                    continue;
                }
                let delta = pixel_delta_to_plane(uv - puv, bppu);
                let r = skeleton.bone_length(j);
                let d = delta.length();
                let (dz, _) = bone_depth(r, d);
                pose.clamped.extend(clamp_report(j, r, d, bppu));
                let sign = bits.get(j).copied().unwrap_or(Depth::Near).sign();
                let p = pp + DVec3::new(delta.x, delta.y, sign * dz);
                if !p.is_finite() {
                    continue;
                }
                pose.joints[j] = Some(p);
            }
        }
    }
    pose
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::Skeleton;

    fn chain() -> Skeleton {
        Skeleton::from_tree(
            "c",
            &[
                ("a".into(), None, DVec3::ZERO),
                ("b".into(), Some("a".into()), DVec3::new(0.0, 1.0, 0.0)),
                ("c".into(), Some("b".into()), DVec3::new(0.0, 1.0, 0.0)),
            ],
        )
        .unwrap()
    }

    #[test]
    fn near_is_toward_the_viewer() {
        let s = chain();
        // b drawn 0.6 units above a (v down), so |dz| = 0.8.
        let obs = FrameObs {
            points: vec![
                Some(DVec2::new(0.0, 0.0)),
                Some(DVec2::new(0.0, -6.0)),
                None,
            ],
            depth: vec![None; 3],
        };
        let near = solve_frame(&s, &obs, &[Depth::Near; 3], &Scales::uniform(10.0, &s), 0.0);
        let b = near.joints[1].unwrap();
        assert!((b - DVec3::new(0.0, 0.6, 0.8)).length() < 1e-12, "{b}");
        assert_eq!(near.joints[2], None);
        let far = solve_frame(&s, &obs, &[Depth::Far; 3], &Scales::uniform(10.0, &s), 0.0);
        assert!((far.joints[1].unwrap().z + 0.8).abs() < 1e-12);
    }

    #[test]
    fn too_long_bones_are_clamped_and_reported() {
        let s = chain();
        let obs = FrameObs {
            points: vec![
                Some(DVec2::new(0.0, 0.0)),
                Some(DVec2::new(12.0, 0.0)),
                Some(DVec2::new(12.0, -5.0)),
            ],
            depth: vec![None; 3],
        };
        let p = solve_frame(&s, &obs, &[Depth::Near; 3], &Scales::uniform(10.0, &s), 0.0);
        assert_eq!(p.clamped.len(), 1);
        assert_eq!(p.clamped[0].joint, 1);
        assert!((p.clamped[0].excess_px - 2.0).abs() < 1e-9);
        assert!((p.clamped[0].excess_frac - 0.2).abs() < 1e-9);
        assert_eq!(p.joints[1].unwrap().z, 0.0);
        assert!(p.joints.iter().all(|j| j.unwrap().is_finite()));
    }

    #[test]
    fn a_missing_parent_hides_the_subtree() {
        let s = chain();
        let obs = FrameObs {
            points: vec![Some(DVec2::ZERO), None, Some(DVec2::new(0.0, -5.0))],
            depth: vec![None; 3],
        };
        let p = solve_frame(&s, &obs, &[Depth::Near; 3], &Scales::uniform(10.0, &s), 0.0);
        assert!(p.joints[0].is_some());
        assert_eq!(p.joints[1], None);
        assert_eq!(p.joints[2], None);
    }

    #[test]
    fn a_clamp_says_its_excess_as_a_percentage_or_that_the_bone_has_no_length() {
        let c = |f: f64| Clamp {
            joint: 1,
            excess_px: 1.5,
            excess_frac: f,
        };
        assert_eq!(c(0.125).excess_text(1), "12.5%");
        assert_eq!(c(0.125).excess_text(0), "12%");
        // A zero-length bone clicked 1.5 px apart ([`clamp_report`] gives it 1e9).
        let zero = clamp_report(1, 0.0, 0.15, 10.0).unwrap();
        assert_eq!(zero.excess_text(1), "zero-length bone");
        assert_eq!(c(f64::INFINITY).excess_text(1), "zero-length bone");
    }
}
