//! Space-time propagation of key-frame edits over a window `t_k +/- T_k` (paper section III-C,
//! eq. 8-13 and the constraint interpolation of III-C2c).
//!
//! Weights `lambda` are 1 at the key frame and fall smoothly (smoothstep) to 0 just past the
//! window, so frames outside every window are untouched (bit for bit) and key frames are exactly
//! their edited meshes. Several key frames combine: linear sums (eq. 9), products of slerped
//! rotations and sums of scale/shear changes (eq. 12-13).
//!
//! - [`Propagation::Linear`] (eq. 8-9): add the weighted key-frame displacement.
//! - [`Propagation::Nonlinear`] (eq. 10-13): per triangle, the key edit's transform `T = R S`
//!   (polar decomposition) is interpolated (slerp of R from identity, linear blend of S from I),
//!   applied to that triangle in frame i, and the triangles are stitched back with a Poisson
//!   solve (weights of the key frame, factored once per window). The edit's fixed vertices (or, with none, the least
//!   moved vertex) are pinned at their linearly propagated positions to fix the translation.
//! - [`Propagation::Constraint`] (III-C2c): the constrained vertices follow their nonlinearly
//!   propagated paths, and every frame of the window is re-solved with those positions as
//!   constraints and that frame as reference (eq. 7, through a caller-given solver).

use std::collections::HashMap;

use glam::{DMat3, DQuat, DVec3};

use crate::edit::laplacian_edit::{triangle_frames, ConstrainedSystem, Constraints, EditError, SystemKind};
use crate::geometry::laplacian::{self, TriangleGradients};
use crate::geometry::polar;

/// How an edit spreads over its window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Propagation {
    Linear,
    #[default]
    Nonlinear,
    Constraint,
}

/// A key frame after its edit, as propagation needs it.
#[derive(Debug, Clone)]
pub struct EditedKey {
    pub frame: usize,
    /// T_k: frames each side that the edit reaches.
    pub window: usize,
    /// The key frame after the edit.
    pub edited: Vec<DVec3>,
    /// The edit's fixed vertices (pinned by nonlinear propagation).
    pub fixed: Vec<usize>,
    /// All constrained vertices (fixed and handles) and their weights, for constraint
    /// interpolation.
    pub constraints: Constraints,
}

/// Solves one frame of the window for a constraint set and targets (constraint interpolation).
pub type FrameSolver<'a> = dyn FnMut(usize, &Constraints, &[DVec3]) -> Result<Vec<DVec3>, EditError> + 'a;

/// The propagation weight at `distance` frames from a key frame with window `window`.
pub fn weight(distance: usize, window: usize) -> f64 {
    let u = distance as f64 / (window + 1) as f64;
    if u >= 1.0 {
        0.0
    } else {
        1.0 - u * u * (3.0 - 2.0 * u)
    }
}

/// Frame distance, wrapping around for looping sequences.
pub fn frame_distance(a: usize, b: usize, frame_count: usize, looping: bool) -> usize {
    let d = a.abs_diff(b);
    if looping {
        d.min(frame_count - d)
    } else {
        d
    }
}

/// Per frame, the (key index, lambda) pairs with lambda > 0, for frames that are not key frames.
fn influences(keys: &[EditedKey], frame_count: usize, looping: bool) -> Vec<Vec<(usize, f64)>> {
    (0..frame_count)
        .map(|f| {
            if keys.iter().any(|k| k.frame == f) {
                return Vec::new();
            }
            keys.iter()
                .enumerate()
                .filter_map(|(k, key)| {
                    let w = weight(frame_distance(f, key.frame, frame_count, looping), key.window);
                    (w > 0.0).then_some((k, w))
                })
                .collect()
        })
        .collect()
}

/// Propagates the key edits over `frames`. Returns every frame: untouched frames are copies,
/// key frames are the edited meshes. `solve_frame(frame, constraints, targets)` runs eq. 7 (or
/// eq. 4) on a frame for [`Propagation::Constraint`]; the other methods never call it.
pub fn propagate(
    frames: &[Vec<[f32; 3]>],
    triangles: &[[u32; 3]],
    looping: bool,
    keys: &[EditedKey],
    method: Propagation,
    pin_weight: f64,
    solve_frame: &mut FrameSolver<'_>,
) -> Result<Vec<Vec<[f32; 3]>>, EditError> {
    let frame_count = frames.len();
    let mut out: Vec<Vec<[f32; 3]>> = frames.to_vec();
    for key in keys {
        out[key.frame] = laplacian::to_f32_frame(&key.edited);
    }
    let influence = influences(keys, frame_count, looping);
    let displacements: Vec<Vec<DVec3>> = keys
        .iter()
        .map(|k| {
            let original = laplacian::to_dvec3(&frames[k.frame]);
            k.edited.iter().zip(&original).map(|(e, o)| *e - *o).collect()
        })
        .collect();
    let linear = |f: usize| -> Vec<DVec3> {
        let mut x = laplacian::to_dvec3(&frames[f]);
        for &(k, w) in &influence[f] {
            x.iter_mut().zip(&displacements[k]).for_each(|(p, d)| *p += *d * w);
        }
        x
    };
    match method {
        Propagation::Linear => {
            for f in 0..frame_count {
                if !influence[f].is_empty() {
                    out[f] = laplacian::to_f32_frame(&linear(f));
                }
            }
        }
        Propagation::Nonlinear | Propagation::Constraint => {
            let transforms: Vec<Vec<(DQuat, DMat3)>> = keys
                .iter()
                .map(|k| key_transforms(&laplacian::to_dvec3(&frames[k.frame]), &k.edited, triangles))
                .collect();
            let mut stitchers: HashMap<(usize, Vec<usize>), Stitcher> = HashMap::new();
            for f in 0..frame_count {
                if influence[f].is_empty() {
                    continue;
                }
                let base = laplacian::to_dvec3(&frames[f]);
                let lin = linear(f);
                let pins = pin_set(keys, &influence[f], &displacements, pin_weight);
                let targets: Vec<DVec3> = pins.vertices.iter().map(|&v| lin[v]).collect();
                // The most influential key frame lends its cotangent weights to the stitch.
                let &(k, _) = influence[f]
                    .iter()
                    .max_by(|a, b| a.1.total_cmp(&b.1))
                    .expect("influenced");
                let stitcher = match stitchers.entry((k, pins.vertices.clone())) {
                    std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
                    std::collections::hash_map::Entry::Vacant(e) => e.insert(Stitcher::new(
                        &laplacian::to_dvec3(&frames[keys[k].frame]),
                        triangles,
                        &pins,
                    )?),
                };
                let x = stitcher.stitch(&base, triangles, &transforms, &influence[f], &targets)?;
                if method == Propagation::Nonlinear {
                    out[f] = laplacian::to_f32_frame(&x);
                } else {
                    let constraints = union_constraints(keys, &influence[f]);
                    let targets: Vec<DVec3> = constraints.vertices.iter().map(|&v| x[v]).collect();
                    out[f] = laplacian::to_f32_frame(&solve_frame(f, &constraints, &targets)?);
                }
            }
        }
    }
    Ok(out)
}

/// Per triangle, the polar parts (rotation as a quaternion, scale/shear) of the transform from
/// the original key frame to the edited one.
pub fn key_transforms(original: &[DVec3], edited: &[DVec3], triangles: &[[u32; 3]]) -> Vec<(DQuat, DMat3)> {
    let before = triangle_frames(original, triangles);
    let after = triangle_frames(edited, triangles);
    before
        .iter()
        .zip(&after)
        .map(|(b, a)| {
            let (r, s) = polar::polar_decomposition(&polar::deformation_gradient(b, a));
            (DQuat::from_mat3(&r).normalize(), s)
        })
        .collect()
}

/// Eq. 12-13: the interpolated transform of one triangle at one frame.
fn blended_transform(transforms: &[Vec<(DQuat, DMat3)>], influence: &[(usize, f64)], j: usize) -> DMat3 {
    let mut q = DQuat::IDENTITY;
    let mut s = DMat3::IDENTITY;
    for &(k, w) in influence {
        let (qk, sk) = transforms[k][j];
        q = DQuat::IDENTITY.slerp(qk, w) * q;
        s += (sk - DMat3::IDENTITY) * w;
    }
    DMat3::from_quat(q.normalize()) * s
}

/// Stitches transformed triangles back into a mesh: `min sum_j A_j |G_j x - G_j (T_j p_j)|^2`
/// plus soft pins, a Poisson solve. The weights (cotangent weights, areas) come from one key
/// frame for the whole window, so the system is factored once; the targets `T_j p_j` are frame
/// i's triangles transformed, so a compatible target is reproduced exactly whatever the weights.
struct Stitcher {
    gradients: TriangleGradients,
    system: ConstrainedSystem,
}

impl Stitcher {
    fn new(weights_from: &[DVec3], triangles: &[[u32; 3]], pins: &Constraints) -> Result<Self, EditError> {
        let gradients = TriangleGradients::new(weights_from, triangles);
        let lap = gradients.laplacian(triangles, weights_from.len());
        let system = ConstrainedSystem::new(lap, pins, SystemKind::Poisson)?;
        Ok(Self { gradients, system })
    }

    /// Applies the blended transforms to frame `base`'s triangles and stitches them, pinning the
    /// pins at `targets`.
    fn stitch(
        &self,
        base: &[DVec3],
        triangles: &[[u32; 3]],
        transforms: &[Vec<(DQuat, DMat3)>],
        influence: &[(usize, f64)],
        targets: &[DVec3],
    ) -> Result<Vec<DVec3>, EditError> {
        // Right-hand side: every triangle's stiffness times its transformed corners.
        let mut divergence = vec![DVec3::ZERO; base.len()];
        for (j, t) in triangles.iter().enumerate() {
            let transform = blended_transform(transforms, influence, j);
            let corners = t.map(|v| transform * base[v as usize]);
            let k = self.gradients.stiffness(j);
            for (a, &va) in t.iter().enumerate() {
                divergence[va as usize] +=
                    corners[0] * k.col(0)[a] + corners[1] * k.col(1)[a] + corners[2] * k.col(2)[a];
            }
        }
        self.system.solve(&divergence, targets)
    }
}

/// The fixed vertices of the influencing keys; with none, the least displaced vertex of the
/// most influential key.
fn pin_set(keys: &[EditedKey], influence: &[(usize, f64)], displacements: &[Vec<DVec3>], weight: f64) -> Constraints {
    let mut fixed: Vec<usize> = influence
        .iter()
        .flat_map(|&(k, _)| keys[k].fixed.iter().copied())
        .collect();
    fixed.sort_unstable();
    fixed.dedup();
    if fixed.is_empty() {
        let &(k, _) = influence
            .iter()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .expect("frame has influences");
        let v = (0..displacements[k].len())
            .min_by(|&a, &b| {
                displacements[k][a]
                    .length_squared()
                    .total_cmp(&displacements[k][b].length_squared())
            })
            .unwrap_or(0);
        fixed.push(v);
    }
    Constraints::new(&fixed, weight, &[], weight)
}

/// The constrained vertices of every influencing key (a vertex keeps its first weight).
fn union_constraints(keys: &[EditedKey], influence: &[(usize, f64)]) -> Constraints {
    let mut seen = std::collections::HashSet::new();
    let mut out = Constraints {
        vertices: Vec::new(),
        weights: Vec::new(),
    };
    for &(k, _) in influence {
        for (&v, &w) in keys[k].constraints.vertices.iter().zip(&keys[k].constraints.weights) {
            if seen.insert(v) {
                out.vertices.push(v);
                out.weights.push(w);
            }
        }
    }
    out
}
