//! Where the character stands in the world: the clip's root motion, interpolated between
//! stored frames and carried on across loops and clip changes so the world root never jumps.

use glam::{Mat4, Quat, Vec3};
use surfpack_runtime::{ClipPlayer, ClipView};

/// A rigid placement on the ground: heading about +Y, then translation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    pub yaw: f32,
    pub translation: Vec3,
}

impl Placement {
    pub const IDENTITY: Placement = Placement {
        yaw: 0.0,
        translation: Vec3::ZERO,
    };

    fn rotate(&self, v: Vec3) -> Vec3 {
        Quat::from_rotation_y(self.yaw) * v
    }

    /// `self` after `inner`: first place by `inner`, then by `self`.
    pub fn then(&self, inner: &Placement) -> Placement {
        Placement {
            yaw: self.yaw + inner.yaw,
            translation: self.rotate(inner.translation) + self.translation,
        }
    }

    pub fn inverse(&self) -> Placement {
        let yaw = -self.yaw;
        Placement {
            yaw,
            translation: Quat::from_rotation_y(yaw) * -self.translation,
        }
    }

    pub fn transform_point(&self, p: Vec3) -> Vec3 {
        self.rotate(p) + self.translation
    }

    pub fn to_mat4(&self) -> Mat4 {
        Mat4::from_rotation_translation(Quat::from_rotation_y(self.yaw), self.translation)
    }

    fn lerp(&self, other: &Placement, t: f32) -> Placement {
        // Turn the short way round.
        let d =
            (other.yaw - self.yaw + core::f32::consts::PI).rem_euclid(core::f32::consts::TAU) - core::f32::consts::PI;
        Placement {
            yaw: self.yaw + d * t,
            translation: self.translation.lerp(other.translation, t),
        }
    }
}

fn key(clip: &ClipView<'_>, frame: usize) -> Placement {
    clip.root_key(frame).map_or(Placement::IDENTITY, |k| Placement {
        yaw: k.yaw,
        translation: Vec3::from_array(k.translation),
    })
}

/// The clip's root at its first frame.
pub fn clip_start(clip: &ClipView<'_>) -> Placement {
    key(clip, 0)
}

/// Where a looping clip's root would be one step after its last frame (the last step
/// repeated), which is where the first frame continues from.
pub fn clip_end(clip: &ClipView<'_>) -> Placement {
    let n = clip.frame_count();
    let last = key(clip, n - 1);
    if n < 2 {
        return last;
    }
    let step = key(clip, n - 2).inverse().then(&last);
    last.then(&step)
}

/// The clip's root at the player's current time.
pub fn clip_root(clip: &ClipView<'_>, player: &ClipPlayer) -> Placement {
    if !clip.has_root_motion() {
        return Placement::IDENTITY;
    }
    let (i0, i1, t) = player.frame_pair();
    let a = key(clip, i0);
    let b = if i1 < i0 { clip_end(clip) } else { key(clip, i1) };
    a.lerp(&b, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placement_inverse_and_composition() {
        let a = Placement {
            yaw: 0.7,
            translation: Vec3::new(1.0, 0.0, -2.0),
        };
        let b = Placement {
            yaw: -1.9,
            translation: Vec3::new(0.5, 0.0, 3.0),
        };
        let p = Vec3::new(0.3, 1.0, 0.2);
        let composed = a.then(&b).transform_point(p);
        assert!((composed - a.transform_point(b.transform_point(p))).length() < 1e-5);
        assert!((a.inverse().then(&a).transform_point(p) - p).length() < 1e-5);
        assert!((a.to_mat4().transform_point3(p) - a.transform_point(p)).length() < 1e-5);
    }
}
