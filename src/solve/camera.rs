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

#[cfg(test)]
mod tests {
    use super::*;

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
