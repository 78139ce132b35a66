//! Synthetic clicks from a known 3D motion: an orthographic view of 3D joints, with optional
//! Gaussian click noise. Tests, the accuracy benchmark and the demo use it; no I/O.

use glam::{DMat3, DVec2, DVec3};

use crate::skeleton::Skeleton;
use crate::solve::{Depth, FrameObs, OrbitCamera};

/// How to look at a motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    pub camera: OrbitCamera,
    /// Pixels per skeleton unit.
    pub pixels_per_unit: f64,
    /// Pixel where the view-frame origin lands.
    pub center: DVec2,
}

/// The turn that stands a motion upright, its vertical axis on +y as the orbit camera expects
/// (motion capture comes y-up or z-up): the world axis along which the figure is tallest over the
/// frames (joint 0 the root), pointing the way the `trunk` joint is from the root over the
/// frames (the root's bone carrying the most joints, [`Skeleton::main_child`]: the spine), else
/// to where most joints are above the root. (Counting joints alone turned a figure with fingers
/// upside down: its hands, at the hips, carry thirty joints.)
pub fn upright(frames: &[Vec<DVec3>], trunk: Option<usize>) -> DMat3 {
    let mut extent = [0.0f64; 3];
    let mut above = [0i64; 3];
    for f in frames {
        let Some(&root) = f.first() else { continue };
        for (a, e) in extent.iter_mut().enumerate() {
            let (lo, hi) = f
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(p[a]), hi.max(p[a]))
                });
            if hi - lo > 0.0 && (hi - lo).is_finite() {
                *e += hi - lo;
            }
            above[a] += f
                .iter()
                .map(|p| (p[a] - root[a]).signum() as i64)
                .sum::<i64>();
        }
    }
    let a = (0..3)
        .max_by(|&i, &j| extent[i].total_cmp(&extent[j]))
        .unwrap_or(1);
    let rise: f64 = trunk.map_or(0.0, |t| {
        frames
            .iter()
            .filter_map(|f| Some(f.get(t)?[a] - f.first()?[a]))
            .filter(|d| d.is_finite())
            .sum()
    });
    let down = if rise != 0.0 {
        rise < 0.0
    } else {
        above[a] < 0
    };
    match (a, down) {
        (0, false) => DMat3::from_cols(DVec3::Y, -DVec3::X, DVec3::Z),
        (0, true) => DMat3::from_cols(-DVec3::Y, DVec3::X, DVec3::Z),
        (2, false) => DMat3::from_cols(DVec3::X, -DVec3::Z, DVec3::Y),
        (2, true) => DMat3::from_cols(DVec3::X, DVec3::Z, -DVec3::Y),
        (_, true) => DMat3::from_cols(DVec3::X, -DVec3::Y, -DVec3::Z),
        _ => DMat3::IDENTITY,
    }
}

/// Turns a motion's frames (of `skel`'s joints) by [`upright`].
pub fn stand_upright(skel: &Skeleton, frames: &mut [Vec<DVec3>]) {
    let up = upright(frames, skel.main_child(0));
    frames.iter_mut().flatten().for_each(|p| *p = up * *p);
}

/// The view frame of a point, in the camera's coordinates (x right, y up, z toward the viewer).
pub fn to_view(view: &View, p: DVec3) -> DVec3 {
    view.camera.view(p)
}

/// Projects a view-frame point to pixels (v down).
pub fn to_pixel(view: &View, q: DVec3) -> DVec2 {
    DVec2::new(
        view.center.x + q.x * view.pixels_per_unit,
        view.center.y - q.y * view.pixels_per_unit,
    )
}

/// Clicks for one pose: every joint's pixel and every non-root joint's exact bit (from the
/// noiseless view). `noise_px` is the standard deviation of the click error.
pub fn observe(
    skeleton: &Skeleton,
    world: &[DVec3],
    view: &View,
    noise_px: f64,
    rng: &mut Rng,
) -> FrameObs {
    let q: Vec<DVec3> = world.iter().map(|&p| to_view(view, p)).collect();
    let mut o = FrameObs::empty(skeleton.len());
    for j in 0..skeleton.len() {
        let mut uv = to_pixel(view, q[j]);
        if noise_px > 0.0 {
            uv += DVec2::new(rng.gauss(), rng.gauss()) * noise_px;
        }
        o.points[j] = Some(uv);
        if let Some(p) = skeleton.joints[j].parent {
            o.depth[j] = Some(Depth::from_dz(q[j].z - q[p].z));
        }
    }
    o
}

/// A small deterministic random generator (splitmix64), so tests and benchmarks repeat exactly.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box-Muller).
    pub fn gauss(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_z_up_figure_is_stood_on_y() {
        // A stick figure, z up: feet at z 0, hips at 1, four joints above.
        let f: Vec<DVec3> = [
            [0.0, 0.0, 1.0],
            [0.1, 0.0, 0.0],
            [-0.1, 0.0, 0.0],
            [0.0, 0.0, 1.3],
            [0.0, 0.0, 1.6],
            [0.2, 0.0, 1.5],
            [-0.2, 0.0, 1.5],
        ]
        .iter()
        .map(|p| DVec3::from_array(*p))
        .collect();
        let r = upright(std::slice::from_ref(&f), None);
        assert!((r * DVec3::Z - DVec3::Y).length() < 1e-12);
        assert!((r.determinant() - 1.0).abs() < 1e-12);
        let y_up: Vec<DVec3> = f.iter().map(|&p| r * p).collect();
        assert_eq!(upright(&[y_up], None), DMat3::IDENTITY);
        let upside_down: Vec<DVec3> = f.iter().map(|p| DVec3::new(p.x, p.y, -p.z)).collect();
        assert!((upright(&[upside_down], None) * -DVec3::Z - DVec3::Y).length() < 1e-12);
        // Hands with many fingers held below the hips outnumber the joints above them: the
        // spine says which way is up.
        let mut fingers = f.clone();
        fingers.extend((0..8).map(|k| DVec3::new(0.3, 0.01 * k as f64, 0.8)));
        assert!(
            (upright(std::slice::from_ref(&fingers), None) * -DVec3::Z - DVec3::Y).length() < 1e-12
        );
        let r = upright(std::slice::from_ref(&fingers), Some(3));
        assert!((r * DVec3::Z - DVec3::Y).length() < 1e-12);
    }
}
