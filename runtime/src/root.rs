//! Root placements on the ground: translation plus heading (yaw about +Y). Composition, inverse
//! and interpolation, for root motion and for keeping the world root continuous.

use surfpack_formats::RootKey;

/// Rotates `v` by `yaw` radians about +Y.
#[inline]
pub fn rotate_y(yaw: f32, v: [f32; 3]) -> [f32; 3] {
    let (s, c) = libm::sincosf(yaw);
    [c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2]]
}

/// `b` expressed in `a`'s frame, placed in the world: first `a`, then `b`.
pub fn compose(a: RootKey, b: RootKey) -> RootKey {
    let t = rotate_y(a.yaw, b.translation);
    RootKey {
        translation: [
            a.translation[0] + t[0],
            a.translation[1] + t[1],
            a.translation[2] + t[2],
        ],
        yaw: a.yaw + b.yaw,
    }
}

/// The placement that undoes `a`.
pub fn inverse(a: RootKey) -> RootKey {
    let t = rotate_y(-a.yaw, a.translation);
    RootKey {
        translation: [-t[0], -t[1], -t[2]],
        yaw: -a.yaw,
    }
}

/// `to` as seen from `from`: `compose(from, relative(from, to)) == to`.
pub fn relative(from: RootKey, to: RootKey) -> RootKey {
    compose(inverse(from), to)
}

/// Applies placement `a` to point `p`.
#[inline]
pub fn transform_point(a: RootKey, p: [f32; 3]) -> [f32; 3] {
    let r = rotate_y(a.yaw, p);
    [
        r[0] + a.translation[0],
        r[1] + a.translation[1],
        r[2] + a.translation[2],
    ]
}

/// Linear interpolation of translation and heading.
pub fn lerp(a: RootKey, b: RootKey, t: f32) -> RootKey {
    RootKey {
        translation: core::array::from_fn(|i| a.translation[i] + (b.translation[i] - a.translation[i]) * t),
        yaw: a.yaw + (b.yaw - a.yaw) * t,
    }
}

/// Placement at fractional frame `f` of a path of `n` keys (`key(i)` for `i < n`), linear
/// between keys and clamped to the path. A looping path continues past its last key by
/// repeating its last step, so one cycle ends at `f = n` without a seam; a held one ends at
/// `n - 1`.
pub fn path_at(n: usize, looping: bool, key: impl Fn(usize) -> RootKey, f: f64) -> RootKey {
    let end = if looping { n } else { n - 1 } as f64;
    let f = if f.is_nan() { 0.0 } else { f.clamp(0.0, end) };
    let i0 = (libm::floor(f) as usize).min(n - 1);
    let t = (f - i0 as f64) as f32;
    let next = if i0 + 1 < n {
        key(i0 + 1)
    } else if n >= 2 {
        compose(key(n - 1), relative(key(n - 2), key(n - 1)))
    } else {
        key(0)
    };
    lerp(key(i0), next, t)
}

/// Root placement of a clip at fractional frame `f` relative to its first frame ([`path_at`]
/// over its root keys); the origin for a clip without root motion.
pub fn clip_root(clip: &crate::ClipView<'_>, f: f64) -> RootKey {
    let Some(first) = clip.root_key(0) else {
        return RootKey::default();
    };
    let key = |i: usize| clip.root_key(i).unwrap_or(first);
    relative(first, path_at(clip.frame_count(), clip.looping(), key, f))
}

/// `yaw` wrapped into `[-pi, pi)`.
pub fn wrap_angle(yaw: f64) -> f64 {
    use core::f64::consts::{PI, TAU};
    let w = yaw - TAU * libm::floor((yaw + PI) / TAU);
    if !w.is_finite() {
        0.0
    } else if (-PI..PI).contains(&w) {
        w
    } else {
        -PI // rounding at the seam
    }
}

/// A world placement kept in `f64` with its heading wrapped into `[-pi, pi)`, so that a
/// character that walks for weeks (millions of units from where it started) still moves by
/// every frame's few millimetres and turns smoothly: `f32` would round a 2.5 cm step away at
/// 4e5 units, and its `sin`/`cos` lose the heading after thousands of turns.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct World {
    pub translation: [f64; 3],
    /// Radians about +Y, in `[-pi, pi)`.
    pub yaw: f64,
}

impl World {
    /// This placement moved on by `local`, a placement in its own frame (as [`compose`]).
    pub fn then(self, local: RootKey) -> World {
        let (s, c) = libm::sincos(self.yaw);
        let t = local.translation.map(f64::from);
        World {
            translation: [
                self.translation[0] + c * t[0] + s * t[2],
                self.translation[1] + t[1],
                self.translation[2] - s * t[0] + c * t[2],
            ],
            yaw: wrap_angle(self.yaw + local.yaw as f64),
        }
    }

    /// Interpolates translation linearly and heading the short way round.
    pub fn lerp(a: World, b: World, t: f32) -> World {
        let t = t as f64;
        World {
            translation: core::array::from_fn(|i| a.translation[i] + (b.translation[i] - a.translation[i]) * t),
            yaw: wrap_angle(a.yaw + wrap_angle(b.yaw - a.yaw) * t),
        }
    }

    /// The placement in `f32` (exact near the origin; see [`World::relative_to`] far away).
    pub fn to_root_key(self) -> RootKey {
        self.relative_to([0.0; 3])
    }

    /// The placement seen from `origin` (a point in the world, e.g. where a camera's frame of
    /// reference was last rebased), in `f32`: precise as long as the character is near `origin`
    /// however far both are from the world's origin.
    pub fn relative_to(self, origin: [f64; 3]) -> RootKey {
        RootKey {
            translation: core::array::from_fn(|i| (self.translation[i] - origin[i]) as f32),
            yaw: self.yaw as f32,
        }
    }
}
