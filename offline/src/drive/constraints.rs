//! Which vertices constrain a skeleton-driven frame (paper section V-A, step 3): where linear
//! blend skinning is trustworthy, spread over the body.
//!
//! The paper selects them by hand. The rule here: a vertex qualifies when one bone moves it with
//! at least [`ConstraintRule::min_weight`] of its skinning weight (skinning is rigid there, so
//! exact) and it lies along the middle of that bone, at least [`ConstraintRule::bone_margin`] of
//! the bone's length from either end (skinning collapses and stretches around joints; measured
//! per bone, so short bones such as feet and hands get constraints too). From those,
//! farthest-point sampling over the rest mesh picks [`ConstraintRule::fraction`] of the vertex
//! count, so every limb gets its share and none crowds. Deterministic.

use crate::geometry::selection::farthest_points;
use crate::rig::Rig;

/// The automatic constraint rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstraintRule {
    /// Smallest weight of the heaviest bone.
    pub min_weight: f64,
    /// Smallest distance from either end of the bone, along it, as a fraction of its length.
    pub bone_margin: f64,
    /// How many vertices to constrain, as a fraction of the vertex count.
    pub fraction: f64,
}

impl Default for ConstraintRule {
    fn default() -> Self {
        ConstraintRule {
            min_weight: 0.9,
            bone_margin: 0.2,
            fraction: 0.15,
        }
    }
}

/// Vertices the rule accepts, before sampling.
pub fn trustworthy_vertices(rig: &Rig, rule: &ConstraintRule) -> Vec<usize> {
    (0..rig.reference.len())
        .filter(|&v| {
            let (bone, weight) = rig.weights.influences[v][0];
            let joint = &rig.skeleton.joints[bone as usize];
            let axis = joint.tail - joint.rest;
            let length2 = axis.length_squared();
            if weight < rule.min_weight || length2 < 1e-12 {
                return false;
            }
            let along = (rig.reference[v] - joint.rest).dot(axis) / length2;
            (rule.bone_margin..=1.0 - rule.bone_margin).contains(&along)
        })
        .collect()
}

/// The constraint vertices by the rule: trustworthy vertices, farthest-point sampled from the
/// one nearest the root joint. Fewer when fewer qualify.
pub fn select_constraints(rig: &Rig, rule: &ConstraintRule) -> Vec<usize> {
    let candidates = trustworthy_vertices(rig, rule);
    let count = (rule.fraction * rig.reference.len() as f64).round() as usize;
    farthest_points(&rig.reference, &candidates, count, rig.skeleton.joints[0].rest)
}
