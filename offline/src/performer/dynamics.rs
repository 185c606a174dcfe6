//! Secondary dynamics: the loose coat tail and the soft regions (belly, chest, upper arms, calves)
//! follow their skinned positions through damped springs integrated at the capture rate, so they
//! lag behind, swing and settle: motion linear blend skinning cannot produce.
//!
//! Each dynamic vertex is a unit mass pulled to its skinned position `s` by
//! `a = w^2 (s - x) - 2 zeta w (v - s') - drag v`, integrated with semi-implicit Euler in world
//! space, several substeps per frame with `s` interpolated linearly between frames. Its output is
//! `s + amount (x - s)`, so vertices blend smoothly from rigid (amount 0) to fully loose.

use super::motion::smoothstep;
use super::surface::BodyShape;
use glam::DVec3;

/// Per-vertex spring parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct SecondaryMotion {
    /// 0 = rigid (skinning only), 1 = fully dynamic.
    pub amount: Vec<f64>,
    /// Natural frequency, Hz.
    pub frequency: Vec<f64>,
    /// Damping ratio.
    pub damping: Vec<f64>,
    /// Air drag, 1/s (the garment trails when moving).
    pub drag: Vec<f64>,
    /// Largest distance from the skinned position, metres.
    pub max_offset: Vec<f64>,
    /// How much of each vertex is garment (0..1): the coat tail.
    pub garment: Vec<f64>,
}

/// Spring constants of the two kinds of non-rigid tissue.
pub const GARMENT_HZ: f64 = 1.5;
pub const GARMENT_DAMPING: f64 = 0.25;
pub const SOFT_HZ: f64 = 5.0;
pub const SOFT_DAMPING: f64 = 0.3;
/// Integration substeps per captured frame.
pub const SUBSTEPS: usize = 8;

impl SecondaryMotion {
    /// Looseness of the performer's rest vertices: garment on the coat tail (the lower, the looser:
    /// its end swings, where it grows out of the back is tight), soft tissue in a few smooth spots.
    pub fn for_performer(shape: &BodyShape, rest: &[DVec3]) -> SecondaryMotion {
        let v = DVec3::new;
        // (centre, radius, strength) of the soft spots.
        let soft_spots: [(DVec3, f64, f64); 7] = [
            (v(0.0, 1.13, 0.1), 0.13, 0.6),
            (v(0.085, 1.32, 0.09), 0.09, 0.7),
            (v(-0.085, 1.32, 0.09), 0.09, 0.7),
            (v(0.28, 1.32, -0.06), 0.07, 0.6),
            (v(-0.28, 1.32, -0.06), 0.07, 0.6),
            (v(0.09, 0.36, -0.05), 0.07, 0.5),
            (v(-0.09, 0.36, -0.05), 0.07, 0.5),
        ];
        let n = rest.len();
        let mut m = SecondaryMotion {
            amount: vec![0.0; n],
            frequency: vec![0.0; n],
            damping: vec![0.0; n],
            drag: vec![0.0; n],
            max_offset: vec![0.0; n],
            garment: vec![0.0; n],
        };
        for (i, &p) in rest.iter().enumerate() {
            let on_garment = shape.garment_field(p) < 0.02;
            // Looseness grows down the tail, the same on its front and back faces (so the tail
            // keeps its thickness when it lags), and fades where it touches the body.
            let garment = if on_garment {
                smoothstep(0.0, 0.03, shape.body_field(p)) * smoothstep(1.0, 0.55, p.y)
            } else {
                0.0
            };
            let soft = soft_spots
                .iter()
                .map(|&(c, r, strength)| {
                    let d = (p.distance(c) / r).min(1.0);
                    strength * (1.0 - d * d).powi(2)
                })
                .fold(0.0, f64::max)
                * (1.0 - garment);
            m.garment[i] = garment;
            m.amount[i] = garment + soft;
            let g = if garment + soft > 0.0 {
                garment / (garment + soft)
            } else {
                0.0
            };
            m.frequency[i] = (SOFT_HZ.ln() + (GARMENT_HZ.ln() - SOFT_HZ.ln()) * g).exp();
            m.damping[i] = SOFT_DAMPING + (GARMENT_DAMPING - SOFT_DAMPING) * g;
            m.drag[i] = 0.8 * g;
            m.max_offset[i] = 0.025 + (0.12 - 0.025) * g;
        }
        m
    }

    /// Vertices that move non-rigidly at all.
    pub fn dynamic_vertices(&self) -> usize {
        self.amount.iter().filter(|&&a| a > 0.0).count()
    }

    /// Runs the springs over `targets` (skinned world positions per frame at `fps`) and returns
    /// the dynamic positions per frame. Vertices with amount 0 are copied exactly. The springs
    /// start at rest on the first frame's targets, moving with them.
    pub fn simulate(&self, targets: &[Vec<DVec3>], fps: f64) -> Vec<Vec<DVec3>> {
        let mut out: Vec<Vec<DVec3>> = targets.to_vec();
        if targets.len() < 2 {
            return out;
        }
        let active: Vec<usize> = (0..self.amount.len()).filter(|&i| self.amount[i] > 0.0).collect();
        let dt_frame = 1.0 / fps;
        let dt = dt_frame / SUBSTEPS as f64;
        let velocity_of = |f: usize, i: usize| (targets[f + 1][i] - targets[f][i]) * fps;
        let mut x: Vec<DVec3> = active.iter().map(|&i| targets[0][i]).collect();
        let mut v: Vec<DVec3> = active.iter().map(|&i| velocity_of(0, i)).collect();
        for f in 0..targets.len() - 1 {
            for (k, &i) in active.iter().enumerate() {
                let w = std::f64::consts::TAU * self.frequency[i];
                let c = 2.0 * self.damping[i] * w;
                let target_velocity = velocity_of(f, i);
                let (mut xi, mut vi) = (x[k], v[k]);
                for s in 1..=SUBSTEPS {
                    let u = s as f64 / SUBSTEPS as f64;
                    let target = targets[f][i].lerp(targets[f + 1][i], u);
                    let a = (target - xi) * (w * w) - (vi - target_velocity) * c - vi * self.drag[i];
                    vi += a * dt;
                    xi += vi * dt;
                    // Keep the cloth and tissue within reach of the body.
                    let offset = xi - target;
                    let limit = self.max_offset[i];
                    if offset.length_squared() > limit * limit {
                        let dir = offset.normalize();
                        xi = target + dir * limit;
                        let outward = (vi - target_velocity).dot(dir);
                        if outward > 0.0 {
                            vi -= dir * outward;
                        }
                    }
                }
                x[k] = xi;
                v[k] = vi;
                let s = targets[f + 1][i];
                out[f + 1][i] = s + (xi - s) * self.amount[i];
            }
        }
        out
    }
}
