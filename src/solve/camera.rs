//! A viewing camera orbiting the solved skeleton: the terminal's 3D preview and the re-projection
//! renders share it. Orthographic; yaw turns about the vertical axis, pitch tilts toward looking
//! down. Yaw 0, pitch 0 is the original camera.

use glam::{DMat3, DVec2, DVec3};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitCamera {
    /// Degrees about +y: the figure turns by this much (the camera orbits the other way), so at
    /// yaw 90 what faced the original camera faces the view's right.
    pub yaw_deg: f64,
    /// Degrees; positive looks down from above.
    pub pitch_deg: f64,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera {
            yaw_deg: 0.0,
            pitch_deg: 0.0,
        }
    }
}

impl OrbitCamera {
    pub fn new(yaw_deg: f64, pitch_deg: f64) -> Self {
        OrbitCamera { yaw_deg, pitch_deg }
    }

    /// World (original camera frame) to this view's frame: x right, y up, z toward the viewer.
    pub fn rotation(&self) -> DMat3 {
        DMat3::from_rotation_x(self.pitch_deg.to_radians())
            * DMat3::from_rotation_y(self.yaw_deg.to_radians())
    }

    /// A point in the view frame: (x right, y up) on the picture plane and z toward the viewer
    /// (larger z is nearer: draw it last).
    pub fn view(&self, p: DVec3) -> DVec3 {
        self.rotation() * p
    }

    /// The picture-plane position of a point.
    pub fn project(&self, p: DVec3) -> DVec2 {
        self.view(p).truncate()
    }
}

/// Where an orthographic view lands on a picture: pixels per unit and the pixel of the view
/// frame's origin. Pixels: u right, v DOWN; the view frame: x right, y up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Viewport {
    pub pixels_per_unit: f64,
    /// The pixel where the view frame's origin lands.
    pub center: DVec2,
}

impl Viewport {
    /// The pixel of a view-frame point (its z is ignored).
    pub fn to_pixel(&self, q: DVec3) -> DVec2 {
        DVec2::new(
            self.center.x + q.x * self.pixels_per_unit,
            self.center.y - q.y * self.pixels_per_unit,
        )
    }

    /// The largest scale that shows the view-frame box `min..max` (x right, y up) whole inside a
    /// picture of `size` pixels with `margin` pixels free on every side, centred. A box of no size
    /// (or a margin that leaves no room) keeps 1 pixel per unit.
    pub fn fit(min: DVec2, max: DVec2, size: DVec2, margin: f64) -> Viewport {
        // In halves, so that a box spanning most of f64's range does not overflow.
        let half = (max * 0.5 - min * 0.5).max(DVec2::ZERO);
        let room = (size - DVec2::splat(2.0 * margin)).max(DVec2::ZERO) * 0.5;
        let mut ppu = f64::INFINITY;
        if half.x > 0.0 {
            ppu = ppu.min(room.x / half.x);
        }
        if half.y > 0.0 {
            ppu = ppu.min(room.y / half.y);
        }
        if !(ppu.is_finite() && ppu > 0.0) {
            ppu = 1.0;
        }
        let mid = min * 0.5 + max * 0.5;
        Viewport {
            pixels_per_unit: ppu,
            center: DVec2::new(size.x * 0.5 - mid.x * ppu, size.y * 0.5 + mid.y * ppu),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_centres_the_box_and_keeps_the_margin() {
        let v = Viewport::fit(
            DVec2::new(-1.0, 0.0),
            DVec2::new(1.0, 4.0),
            DVec2::new(100.0, 100.0),
            10.0,
        );
        // Height decides: 80 px for 4 units.
        assert!((v.pixels_per_unit - 20.0).abs() < 1e-12);
        let top = v.to_pixel(DVec3::new(0.0, 4.0, 0.0));
        let bottom = v.to_pixel(DVec3::new(0.0, 0.0, 0.0));
        assert!((top - DVec2::new(50.0, 10.0)).length() < 1e-9, "{top}");
        assert!(
            (bottom - DVec2::new(50.0, 90.0)).length() < 1e-9,
            "{bottom}"
        );
        let still = Viewport::fit(DVec2::ONE, DVec2::ONE, DVec2::new(10.0, 10.0), 1.0);
        assert_eq!(still.pixels_per_unit, 1.0);
        assert!((still.to_pixel(DVec3::ONE) - DVec2::splat(5.0)).length() < 1e-12);
    }

    #[test]
    fn identity_at_zero_and_side_view_at_ninety() {
        let p = DVec3::new(1.0, 2.0, 3.0);
        assert!((OrbitCamera::default().view(p) - p).length() < 1e-12);
        // At yaw 90 a point in front (+z) appears to the right.
        let v = OrbitCamera::new(90.0, 0.0).view(DVec3::new(0.0, 0.0, 1.0));
        assert!((v - DVec3::new(1.0, 0.0, 0.0)).length() < 1e-12, "{v}");
        // Looking down from above (pitch 90): a point above (+y) comes toward the viewer.
        let v = OrbitCamera::new(0.0, 90.0).view(DVec3::new(0.0, 1.0, 0.0));
        assert!((v - DVec3::new(0.0, 0.0, 1.0)).length() < 1e-12, "{v}");
    }
}
