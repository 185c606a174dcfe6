//! The orbit camera: turns around a target that follows the character's root.

use glam::camera::rh::{proj::directx::perspective, view::look_at_mat4};
use glam::{Mat4, Vec3};

/// A camera on a sphere around `target`, looking at it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitCamera {
    /// Where the camera looks (the app keeps it on the character).
    pub target: Vec3,
    /// Angle around +Y, radians (0 looks along -Z, from +Z).
    pub yaw: f32,
    /// Angle above the ground plane, radians.
    pub pitch: f32,
    /// Distance from the target, metres.
    pub distance: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

const MIN_PITCH: f32 = -0.2;
const MAX_PITCH: f32 = 1.5;
/// How quickly a followed point catches up (1/s).
const FOLLOW_RATE: f32 = 6.0;

impl OrbitCamera {
    /// A camera framing a bounding sphere (`center`, `radius`) from the front, a little above.
    pub fn framing(center: Vec3, radius: f32) -> OrbitCamera {
        let fov_y = 50f32.to_radians();
        let radius = if radius.is_finite() && radius > 0.0 {
            radius
        } else {
            1.0
        };
        OrbitCamera {
            target: center,
            yaw: 0.5,
            pitch: 0.3,
            distance: radius / (fov_y * 0.5).sin() * 1.35,
            fov_y,
        }
    }

    /// The camera position in the world.
    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.target + self.distance * Vec3::new(cp * sy, sp, cp * cy)
    }

    /// The view-projection matrix for an image of `aspect` = width / height (depth 0..1).
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        let near = (self.distance * 0.02).max(1e-3);
        let far = self.distance * 20.0 + 50.0;
        perspective(self.fov_y, aspect, near, far) * look_at_mat4(self.eye(), self.target, Vec3::Y)
    }

    /// Turns the camera by `yaw` and `pitch` degrees (pitch kept between just below the
    /// ground and almost straight down).
    pub fn orbit(&mut self, yaw_degrees: f32, pitch_degrees: f32) {
        if yaw_degrees.is_finite() && pitch_degrees.is_finite() {
            self.yaw = (self.yaw + yaw_degrees.to_radians()).rem_euclid(core::f32::consts::TAU);
            self.pitch = (self.pitch + pitch_degrees.to_radians()).clamp(MIN_PITCH, MAX_PITCH);
        }
    }

    /// Moves closer (positive `steps`, one wheel notch each) or further away.
    pub fn zoom(&mut self, steps: f32) {
        if steps.is_finite() {
            self.distance = (self.distance * 0.9f32.powf(steps)).clamp(0.05, 1000.0);
        }
    }
}

/// Moves `current` towards `goal` over `dt` seconds (exponential smoothing, so a followed
/// point changes without jitter or jumps).
pub fn smooth_towards(current: Vec3, goal: Vec3, dt: f32) -> Vec3 {
    let k = 1.0 - (-FOLLOW_RATE * dt.max(0.0)).exp();
    current + (goal - current) * k
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn target_projects_to_the_image_centre() {
        let mut cam = OrbitCamera::framing(Vec3::new(1.0, 2.0, 3.0), 1.0);
        cam.orbit(73.0, 20.0);
        let p = cam.view_proj(1.5).project_point3(cam.target);
        assert!(p.x.abs() < 1e-5 && p.y.abs() < 1e-5, "{p}");
        assert!((cam.eye() - cam.target).length() - cam.distance < 1e-4);
    }

    #[test]
    fn pitch_is_clamped_and_follow_converges() {
        let mut cam = OrbitCamera::framing(Vec3::ZERO, 1.0);
        cam.orbit(0.0, 1000.0);
        assert_eq!(cam.pitch, MAX_PITCH);
        let mut p = Vec3::ZERO;
        for _ in 0..300 {
            p = smooth_towards(p, Vec3::new(5.0, 0.0, 0.0), 1.0 / 60.0);
        }
        assert!((p.x - 5.0).abs() < 1e-3);
    }
}
