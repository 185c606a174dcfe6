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
    /// Vertex i's one-ring is `ring[ring_start[i]..ring_start[i + 1]]`, with the reference's
    /// edges to it in `rest_edges` (the same order): flat, for the per-frame fit.
    ring_start: Vec<usize>,
    ring: Vec<u32>,
    rest_edges: Vec<DVec3>,
    /// The space of turned-back coordinates (`delta_bar'`, `E'`).
    pub basis: LearnedBasis,
    /// The same space vertex by vertex, which [`turned_rows`](Self::turned_rows) turns.
    rows: SpaceRows,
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
        let neighbours = vertex_neighbours(n, triangles);
        let mut ring_start = Vec::with_capacity(n + 1);
        ring_start.push(0);
        let (mut ring, mut rest_edges) = (Vec::new(), Vec::new());
        for (i, around) in neighbours.iter().enumerate() {
            for &j in around {
                ring.push(j);
                rest_edges.push(reference[j as usize] - reference[i]);
            }
            ring_start.push(ring.len());
        }
        let mut local = LocalFrameBasis {
            ring_start,
            ring,
            rest_edges,
            basis: LearnedBasis::from_parts(n, vec![0.0; 3 * n], Vec::new(), 1.0),
            rows: SpaceRows::new(n, 0, vec![0.0; 3 * n], Vec::new()),
        };
        // Each example's coordinates turned back by its one-ring rotations.
        let basis = LearnedBasis::learn_mapped(&lap, examples, variance, |positions, delta| {
            let rotations = local.vertex_rotations(positions);
            delta.iter().zip(&rotations).map(|(d, r)| r.transpose() * *d).collect()
        })?;
        local.rows = SpaceRows::from_basis(&basis);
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
                let (from, to) = (self.ring_start[i], self.ring_start[i + 1]);
                let mut m = DMat3::ZERO;
                for (&j, rest) in self.ring[from..to].iter().zip(&self.rest_edges[from..to]) {
                    m += outer(positions[j as usize] - positions[i], *rest);
                }
                closest_rotation_matrix_near(&m, near.get(i).unwrap_or(&DMat3::IDENTITY))
            })
            .collect()
    }

    /// The space turned into `rotations` (one per vertex): `R delta_bar'` and `R E'`, a world
    /// space for eq. 7 (its columns stay orthonormal), laid out vertex by vertex for
    /// [`crate::edit::learned_edit::solve_in_space`].
    pub fn turned_rows(&self, rotations: &[DMat3]) -> SpaceRows {
        let mut turned = self.rows.clone();
        self.turn_into(rotations, &mut turned);
        turned
    }

    /// [`turned_rows`](Self::turned_rows) written over `turned`, a space of this one's shape
    /// (an earlier frame's), so a clip's frames reuse one buffer.
    pub fn turn_into(&self, rotations: &[DMat3], turned: &mut SpaceRows) {
        let l = self.rows.len();
        let w = SpaceRows::width(l);
        assert_eq!(turned.rows().len(), self.rows.rows().len(), "a space of this shape");
        assert_eq!(turned.len(), l, "a space of this shape");
        for ((r, from), to) in rotations
            .iter()
            .zip(self.rows.rows().chunks_exact(w))
            .zip(turned.rows_mut().chunks_exact_mut(w))
        {
            for k in 0..l {
                let p = *r * DVec3::new(from[k], from[l + k], from[2 * l + k]);
                to[k] = p.x;
                to[l + k] = p.y;
                to[2 * l + k] = p.z;
            }
            let p = *r * DVec3::new(from[3 * l], from[3 * l + 1], from[3 * l + 2]);
            to[3 * l..].copy_from_slice(&[p.x, p.y, p.z]);
        }
        // Turning each vertex's coordinates by a rotation keeps every dot product, so the mean
        // weights stay.
    }
}

/// `a b^T`.
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}
