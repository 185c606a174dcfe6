//! Shape + velocity distance between two poses (paper sections IV and V-B):
//! `d = (||X_i - X_j||^2 + lambda ||V_i - V_j||^2) / N_v`, compared after removing the root's
//! ground-plane translation and heading.
//!
//! Poses are root-relative (the pack convention: positions are relative to the root), so the
//! translation is already gone; the heading is removed by the best rotation about +Y, found in
//! closed form. That rotation is also the `align_yaw` a transition applies to its target.

use crate::character::RootKey;
use surfpack_runtime::root;

/// Default weight of the velocity term, in seconds squared: with velocities in m/s this weighs a
/// velocity difference like the displacement it causes over one 30 fps frame.
pub const DEFAULT_VELOCITY_WEIGHT: f32 = 1.0 / 900.0;

/// A pose prepared for comparison: root-relative positions and velocities (units per second,
/// root motion included, expressed in the pose's own root frame).
#[derive(Debug, Clone, PartialEq)]
pub struct PoseFeature {
    pub positions: Vec<[f32; 3]>,
    pub velocities: Vec<[f32; 3]>,
}

impl PoseFeature {
    /// The pose `now`, with velocity from `previous`, `dt` seconds earlier; `step` is the root's
    /// movement from the previous frame to this one (`relative(root_prev, root_now)`).
    pub fn new(now: &[[f32; 3]], previous: &[[f32; 3]], step: RootKey, dt: f32) -> PoseFeature {
        let back = root::inverse(step);
        let inv_dt = 1.0 / dt.max(1e-6);
        let velocities = now
            .iter()
            .zip(previous)
            .map(|(p, q)| {
                let q = root::transform_point(back, *q);
                core::array::from_fn(|a| (p[a] - q[a]) * inv_dt)
            })
            .collect();
        PoseFeature {
            positions: now.to_vec(),
            velocities,
        }
    }
}

/// The distance between two poses after the best heading change, and that heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Distance {
    /// Mean squared difference per vertex (shape + weighted velocity), 0 = identical.
    pub distance: f32,
    /// Heading (radians about +Y) that, applied to `b`, lines it up with `a`.
    pub yaw: f32,
}

/// `d(a, R(yaw) b)` minimised over `yaw` (when `align_heading`), with velocity weight `lambda`.
pub fn pose_distance(a: &PoseFeature, b: &PoseFeature, lambda: f32, align_heading: bool) -> Distance {
    // |a - R b|^2 = |a|^2 + |b|^2 - 2 a.Rb, and a.Rb = c*C + s*S + Y for a rotation about +Y
    // (rotate_y convention), so the best yaw is atan2(S, C).
    let (mut norms, mut c, mut s, mut y) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut accumulate = |pa: &[[f32; 3]], pb: &[[f32; 3]], w: f64| {
        for (p, q) in pa.iter().zip(pb) {
            let (p, q) = (p.map(f64::from), q.map(f64::from));
            norms += w * (p[0] * p[0] + p[1] * p[1] + p[2] * p[2] + q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
            c += w * (p[0] * q[0] + p[2] * q[2]);
            s += w * (p[0] * q[2] - p[2] * q[0]);
            y += w * p[1] * q[1];
        }
    };
    accumulate(&a.positions, &b.positions, 1.0);
    accumulate(&a.velocities, &b.velocities, lambda as f64);
    let (yaw, aligned) = if align_heading {
        (s.atan2(c), (c * c + s * s).sqrt())
    } else {
        (0.0, c)
    };
    let n = a.positions.len().max(1) as f64;
    Distance {
        distance: ((norms - 2.0 * (aligned + y)).max(0.0) / n) as f32,
        yaw: yaw as f32,
    }
}

/// Features of every frame of a captured sequence. Velocities use the previous frame (a looping
/// sequence wraps; the first frame of a non-looping one uses the step to the second frame).
pub fn sequence_features(seq: &crate::Sequence) -> Vec<PoseFeature> {
    let n = seq.frames.len();
    let dt = 1.0 / seq.fps;
    let key = |f: usize| seq.root_motion.as_ref().map_or(RootKey::default(), |r| r[f]);
    (0..n)
        .map(|f| {
            if n < 2 {
                return PoseFeature::new(&seq.frames[f], &seq.frames[f], RootKey::default(), dt);
            }
            let (now, prev, step) = if f > 0 {
                (f, f - 1, root::relative(key(f - 1), key(f)))
            } else if seq.looping {
                // The step into frame 0 of the next cycle repeats the last step.
                (0, n - 1, root::relative(key(n - 2), key(n - 1)))
            } else {
                (1, 0, root::relative(key(0), key(1)))
            };
            let mut feature = PoseFeature::new(&seq.frames[now], &seq.frames[prev], step, dt);
            if now != f {
                feature.positions = seq.frames[f].clone();
            }
            feature
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(points: &[[f32; 3]]) -> PoseFeature {
        PoseFeature {
            positions: points.to_vec(),
            velocities: vec![[0.0; 3]; points.len()],
        }
    }

    #[test]
    fn heading_is_removed_and_recovered() {
        let a = [[1.0, 0.0, 0.0], [0.0, 1.0, 2.0], [-0.5, 0.3, 0.1]];
        let yaw = 0.7f32;
        let b: Vec<[f32; 3]> = a.iter().map(|p| root::rotate_y(-yaw, *p)).collect();
        let d = pose_distance(&pose(&a), &pose(&b), 0.0, true);
        assert!(d.distance < 1e-10, "{d:?}");
        assert!((d.yaw - yaw).abs() < 1e-5, "{d:?}");
        let plain = pose_distance(&pose(&a), &pose(&b), 0.0, false);
        assert!(plain.distance > 0.1, "{plain:?}");
        // Same answer as the brute-force mean squared distance.
        let brute: f32 = a
            .iter()
            .zip(&b)
            .map(|(p, q)| (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f32>())
            .sum::<f32>()
            / 3.0;
        assert!((plain.distance - brute).abs() < 1e-5);
    }

    #[test]
    fn velocity_includes_root_motion() {
        let p = [[0.0, 1.0, 0.0]];
        // Root moved 0.1 forward in one 1/10 s frame: the point moved at 1 unit/s in the world.
        let step = RootKey {
            translation: [0.0, 0.0, 0.1],
            yaw: 0.0,
        };
        let f = PoseFeature::new(&p, &p, step, 0.1);
        assert!((f.velocities[0][2] - 1.0).abs() < 1e-5, "{:?}", f.velocities);
        let still = PoseFeature::new(&p, &p, RootKey::default(), 0.1);
        let d = pose_distance(&f, &still, 1.0, false);
        assert!((d.distance - 1.0).abs() < 1e-5);
    }
}
