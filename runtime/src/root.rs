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
    let f = f.clamp(0.0, end);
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
