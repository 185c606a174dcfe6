//! The learned deformation space in per-vertex local frames, for skeleton-driven frames.
//!
//! Eq. 5-7 learn differential coordinates in world orientation: `L x_f` of a captured frame
//! records where each limb pointed in that frame. A MoCap clip puts limbs where no capture had
//! them (an arm raised, a leg kicked), and a world-oriented space cannot describe those
//! orientations, so eq. 7 then drags the surface toward captured orientations, against the
//! constraints. Here each example's differential coordinate at vertex i is first turned back by
//! the rotation of i's neighbourhood relative to the reference mesh (the rotation that best maps
//! the reference one-ring's edges onto the frame's, as in as-rigid-as-possible modelling), so the
//! space holds shape, not orientation. For a driven frame the rotations come from the skinned
//! mesh, and the space is turned into them: `delta(r) = R (delta_bar' + E' r)`, still linear in
//! r, so eq. 7 keeps its exact solution; only its Woodbury terms change per frame (the sparse
//! factor does not).

use crate::geometry::laplacian::vertex_neighbours;
use glam::{DMat3, DVec3};

use crate::edit::basis::{BasisError, LearnedBasis};
use crate::edit::learned_edit::SpaceRows;
use crate::geometry::laplacian::{self, SparseMatrix};
use crate::geometry::polar::closest_rotation_matrix_near;

/// A learned space of rotation-free differential coordinates relative to one reference mesh.
#[derive(Debug, Clone)]
pub struct LocalFrameBasis {
    reference: Vec<DVec3>,
    neighbours: Vec<Vec<u32>>,
    /// The space of turned-back coordinates (`delta_bar'`, `E'`).
    pub basis: LearnedBasis,
}

impl LocalFrameBasis {
    /// Learns the space of `examples` relative to `reference`, keeping `variance` of it.
    pub fn learn<'a>(
        reference: &[DVec3],
        triangles: &[[u32; 3]],
        examples: impl IntoIterator<Item = &'a [[f32; 3]]>,
        variance: f64,
    ) -> Result<Self, BasisError> {
        let lap: SparseMatrix = laplacian::laplacian(reference, triangles);
        let n = reference.len();
        let mut local = LocalFrameBasis {
            reference: reference.to_vec(),
            neighbours: vertex_neighbours(n, triangles),
            basis: LearnedBasis::from_parts(n, vec![0.0; 3 * n], Vec::new(), 1.0),
        };
        // Each example's coordinates turned back by its one-ring rotations.
        let basis = LearnedBasis::learn_mapped(&lap, examples, variance, |positions, delta| {
            let rotations = local.vertex_rotations(positions);
            delta.iter().zip(&rotations).map(|(d, r)| r.transpose() * *d).collect()
        })?;
        local.basis = basis;
        Ok(local)
    }

    /// Per vertex, the rotation that best maps the reference one-ring's edges onto those of
    /// `positions` (least squares; a proper rotation even for a folded ring).
    pub fn vertex_rotations(&self, positions: &[DVec3]) -> Vec<DMat3> {
        self.vertex_rotations_near(positions, &[])
    }

    /// [`vertex_rotations`](Self::vertex_rotations), faster given rotations near the answer
    /// (the previous frame's, one per vertex; empty for none): the same rotations.
    pub fn vertex_rotations_near(&self, positions: &[DVec3], near: &[DMat3]) -> Vec<DMat3> {
        (0..positions.len())
            .map(|i| {
                let mut m = DMat3::ZERO;
                for &j in &self.neighbours[i] {
                    let e = positions[j as usize] - positions[i];
                    let rest = self.reference[j as usize] - self.reference[i];
                    m += outer(e, rest);
                }
                closest_rotation_matrix_near(&m, near.get(i).unwrap_or(&DMat3::IDENTITY))
            })
            .collect()
    }

    /// The space turned into `rotations` (one per vertex): `R delta_bar'` and `R E'`, a world
    /// space for eq. 7 (its columns stay orthonormal), laid out vertex by vertex for
    /// [`crate::edit::learned_edit::solve_in_space`].
    pub fn turned_rows(&self, rotations: &[DMat3]) -> SpaceRows {
        let n = self.reference.len();
        let l = self.basis.len();
        let (dim, w) = (3 * n, SpaceRows::width(l));
        let vectors: Vec<&[f64]> = self.basis.vectors.chunks_exact(dim).take(l).collect();
        let mut rows = vec![0.0; n * w];
        for (i, (r, row)) in rotations.iter().zip(rows.chunks_exact_mut(w)).enumerate() {
            for (k, e) in vectors.iter().enumerate() {
                let p = *r * DVec3::new(e[i], e[n + i], e[2 * n + i]);
                row[k] = p.x;
                row[l + k] = p.y;
                row[2 * l + k] = p.z;
            }
            let mean = &self.basis.mean;
            let p = *r * DVec3::new(mean[i], mean[n + i], mean[2 * n + i]);
            row[3 * l..].copy_from_slice(&[p.x, p.y, p.z]);
        }
        // Turning each vertex's coordinates by a rotation keeps every dot product.
        let mean_weights = vectors
            .iter()
            .map(|e| e.iter().zip(&self.basis.mean).map(|(e, m)| e * m).sum())
            .collect();
        SpaceRows::new(n, l, rows, mean_weights)
    }
}

/// `a b^T`.
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}
