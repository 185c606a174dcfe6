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
use glam::{DMat3, DQuat, DVec3};

use crate::edit::basis::{stack, unstack, BasisError, LearnedBasis};
use crate::geometry::laplacian::{self, SparseMatrix};
use crate::geometry::polar::closest_rotation;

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
        (0..positions.len())
            .map(|i| {
                let mut m = DMat3::ZERO;
                for &j in &self.neighbours[i] {
                    let e = positions[j as usize] - positions[i];
                    let rest = self.reference[j as usize] - self.reference[i];
                    m += outer(e, rest);
                }
                let q: DQuat = closest_rotation(&m);
                DMat3::from_quat(q)
            })
            .collect()
    }

    /// The space turned into `rotations` (one per vertex): `R delta_bar'` and `R E'`, a world
    /// space for eq. 7. Its columns stay orthonormal.
    pub fn turned(&self, rotations: &[DMat3]) -> LearnedBasis {
        let n = self.reference.len();
        let turn = |stacked: &[f64]| {
            let points = unstack(stacked);
            let turned: Vec<DVec3> = points.iter().zip(rotations).map(|(p, r)| *r * *p).collect();
            stack(&turned)
        };
        let dim = 3 * n;
        let mean = turn(&self.basis.mean);
        let mut vectors = Vec::with_capacity(self.basis.vectors.len());
        for k in 0..self.basis.len() {
            vectors.extend(turn(&self.basis.vectors[k * dim..(k + 1) * dim]));
        }
        LearnedBasis::from_parts(n, mean, vectors, self.basis.kept_variance)
    }
}

/// `a b^T`.
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}
