//! Pose-dependent shape: what linear blend skinning cannot produce.
//!
//! Skinning blends rigid bone transforms, so a bent knee or elbow loses volume (the inside of the
//! joint collapses, the outside thins) and no muscle ever bulges. The performer's body is an
//! implicit solid carried by its skeleton ([`BodyShape::posed`]): capsules stretched between
//! posed joints stay round through a bend, their smooth union fills the crease, and the biceps,
//! thigh and calf swell as their joint folds. Each captured frame starts from the skinned
//! positions and moves every vertex back onto that posed solid along its skinned normal (Newton
//! steps on the field), before the secondary dynamics run.
//!
//! A vertex is projected onto the primitives of the bones that move it (plus those near it at
//! rest), not onto the whole solid: a hand brushing a thigh does not jump onto the thigh. It is
//! projected onto the level of the field it had at rest, so the rest pose reproduces the rest
//! mesh exactly. The coat tail (garment share g) keeps `g` of its skinned position.

use super::skeleton::{Pose, Skeleton};
use super::surface::BodyShape;
use crate::geometry::laplacian::vertex_neighbours;
use crate::rig::weights::{SkinWeights, MAX_INFLUENCES};
use glam::DVec3;

/// Newton steps per vertex and frame.
const STEPS: usize = 3;
/// Rounds of neighbour averaging of the corrections.
const SMOOTHING: usize = 2;
/// Largest distance a vertex moves off its skinned position, metres.
pub const MAX_CORRECTION: f64 = 0.05;
/// Bones that move a vertex by less than this weight do not shape it (a waist vertex with a
/// little upper-arm weight is not pulled onto an arm hanging beside it).
const MIN_WEIGHT: f64 = 0.15;
/// Primitives within this distance of a rest vertex take part in its projection, metres.
const NEAR: f64 = 0.07;

/// Per-vertex projection data, computed once from the rest mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseShape {
    /// Primitives each vertex is projected onto (bit i = primitive i of the [`BodyShape`]).
    masks: Vec<u64>,
    /// The field value of each vertex at rest (the level it is projected onto).
    levels: Vec<f64>,
    /// How much of the projection each vertex takes (1 on the body, 0 on the loose garment).
    amount: Vec<f64>,
    /// Unit rest normals and skinning influences: a posed vertex moves along its rest normal
    /// turned by the blend of its bones' rotations.
    rest_normals: Vec<DVec3>,
    influences: Vec<[(u32, f64); MAX_INFLUENCES]>,
    /// Mesh neighbours of every vertex, to smooth the corrections.
    neighbours: Vec<Vec<u32>>,
}

impl PoseShape {
    /// Projection data for `rest` (on the surface of `shape`), skinned by `weights`; `garment[v]`
    /// is vertex v's garment share.
    pub fn new(
        shape: &BodyShape,
        rest: &[DVec3],
        triangles: &[[u32; 3]],
        weights: &SkinWeights,
        garment: &[f64],
    ) -> PoseShape {
        assert!(shape.primitive_count() <= 64, "primitive masks are 64 bits");
        let masks: Vec<u64> = rest
            .iter()
            .zip(&weights.influences)
            .map(|(&p, influences)| {
                let bones = influences.iter().filter(|e| e.1 >= MIN_WEIGHT).map(|e| e.0 as usize);
                shape.primitives_following(bones) | shape.primitives_near(p, NEAR)
            })
            .collect();
        let levels = rest.iter().zip(&masks).map(|(&p, &m)| shape.field_of(p, m)).collect();
        let amount = garment.iter().map(|g| 1.0 - g.clamp(0.0, 1.0)).collect();
        let rest_normals = vertex_normals(rest, triangles)
            .into_iter()
            .map(|n| n.normalize_or_zero())
            .collect();
        PoseShape {
            masks,
            levels,
            amount,
            rest_normals,
            influences: weights.influences.clone(),
            neighbours: vertex_neighbours(rest.len(), triangles),
        }
    }

    /// Moves `positions` (skinned into `pose`) onto the posed solid, each vertex along its
    /// skinned rest normal. (Along the field gradient, neighbours in a crease would all fall onto
    /// the crease line; the normals of the skinned mesh itself fold where skinning collapses.)
    pub fn apply(&self, shape: &BodyShape, skeleton: &Skeleton, pose: &Pose, positions: &mut [DVec3]) {
        let posed = shape.posed(skeleton, pose);
        let h = 1e-4;
        let mut corrections = vec![DVec3::ZERO; positions.len()];
        for (v, (p, correction)) in positions.iter().zip(&mut corrections).enumerate() {
            if self.amount[v] <= 0.0 {
                continue;
            }
            let turned: DVec3 = self.influences[v]
                .iter()
                .map(|&(j, w)| pose.rotations[j as usize] * self.rest_normals[v] * w)
                .sum();
            let Some(n) = turned.try_normalize() else {
                continue;
            };
            let (mask, level) = (self.masks[v], self.levels[v]);
            let f = |t: f64| posed.field_of(*p + n * t, mask) - level;
            // Newton steps along the normal on a near-distance field.
            let mut t = 0.0;
            for _ in 0..STEPS {
                let value = f(t);
                if value.abs() < 1e-7 {
                    break;
                }
                let slope = (f(t + h) - f(t - h)) / (2.0 * h);
                if slope < 0.2 {
                    break; // the normal grazes the surface: no reliable crossing along it
                }
                t = (t - value / slope).clamp(-MAX_CORRECTION, MAX_CORRECTION);
            }
            *correction = n * (t * self.amount[v]);
        }
        // Where a joint folds deeply, vertices from both sides land in the crease; averaging the
        // corrections with the neighbours' spreads them instead of collapsing triangles.
        for _ in 0..SMOOTHING {
            corrections = (0..corrections.len())
                .map(|v| {
                    let ring = &self.neighbours[v];
                    let mean = ring.iter().map(|&u| corrections[u as usize]).sum::<DVec3>() / ring.len().max(1) as f64;
                    (corrections[v] + mean) * 0.5
                })
                .collect();
        }
        for (p, c) in positions.iter_mut().zip(&corrections) {
            *p += *c;
        }
    }
}

/// Area-weighted vertex normals (not normalised).
pub fn vertex_normals(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<DVec3> {
    let mut normals = vec![DVec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|v| positions[v as usize]);
        let n = (b - a).cross(c - a);
        for &v in t {
            normals[v as usize] += n;
        }
    }
    normals
}

/// The triangles around a joint: those whose three corners lie within `radius` of `centre` in
/// the rest mesh `rest`.
pub fn joint_region(rest: &[DVec3], triangles: &[[u32; 3]], centre: DVec3, radius: f64) -> Vec<usize> {
    (0..triangles.len())
        .filter(|&t| triangles[t].iter().all(|&v| rest[v as usize].distance(centre) < radius))
        .collect()
}

/// Volume swept from `centre` to the surface patch `region` (signed tetrahedra, positive for
/// outward-facing triangles): the flesh around a joint when `centre` is the joint. Skinning's
/// collapse at a bent joint shows as a loss of it.
pub fn region_volume(positions: &[DVec3], triangles: &[[u32; 3]], region: &[usize], centre: DVec3) -> f64 {
    region
        .iter()
        .map(|&t| {
            let [a, b, c] = triangles[t].map(|v| positions[v as usize] - centre);
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}
