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
use crate::geometry::row_solve;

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
        assert_eq!(turned.rows().len(), self.rows.rows().len(), "a space of this shape");
        assert_eq!(turned.len(), l, "a space of this shape");
        turn_rows_on_this_cpu(rotations, l, self.rows.rows(), turned.rows_mut());
        // Turning each vertex's coordinates by a rotation keeps every dot product, so the mean
        // weights stay.
    }
}

/// [`turn_rows`], compiled for AVX2 where the CPU has it (the same values).
fn turn_rows_on_this_cpu(rotations: &[DMat3], l: usize, from: &[f64], to: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if row_solve::Kernel::detect().has_avx2_fma() {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { turn_rows_avx2(rotations, l, from, to) };
    }
    turn_rows(rotations, l, from, to)
}

/// Each row of `from` (a vertex's `l` x, `l` y and `l` z coordinates, then the mean's three)
/// turned by its vertex's rotation into `to`, coordinate block by block so that the loops over
/// the components vectorize (with AVX2, 0.24 -> 0.20 ms a frame at 8,234 vertices against a
/// 3-vector per component).
#[inline(always)]
fn turn_rows(rotations: &[DMat3], l: usize, from: &[f64], to: &mut [f64]) {
    let w = SpaceRows::width(l);
    for ((r, from), to) in rotations.iter().zip(from.chunks_exact(w)).zip(to.chunks_exact_mut(w)) {
        let (fx, rest) = from.split_at(l);
        let (fy, rest) = rest.split_at(l);
        let (fz, mean) = rest.split_at(l);
        let (tx, rest) = to.split_at_mut(l);
        let (ty, rest) = rest.split_at_mut(l);
        let (tz, to_mean) = rest.split_at_mut(l);
        // glam's r * v, (c0 v.x + c1 v.y) + c2 v.z, one coordinate at a time: the same values.
        let (c0, c1, c2) = (r.x_axis, r.y_axis, r.z_axis);
        for (a, t) in [tx, ty, tz].into_iter().enumerate() {
            let (r0, r1, r2) = (c0[a], c1[a], c2[a]);
            for (((t, x), y), z) in t.iter_mut().zip(fx).zip(fy).zip(fz) {
                *t = r0 * x + r1 * y + r2 * z;
            }
        }
        let p = *r * DVec3::new(mean[0], mean[1], mean[2]);
        to_mean.copy_from_slice(&[p.x, p.y, p.z]);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn turn_rows_avx2(rotations: &[DMat3], l: usize, from: &[f64], to: &mut [f64]) {
    turn_rows(rotations, l, from, to)
}

/// `a b^T`.
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turning_rows_block_by_block_gives_glams_products() {
        let l = 7;
        let w = SpaceRows::width(l);
        let rotations: Vec<DMat3> = (0..5)
            .map(|i| DMat3::from_axis_angle(DVec3::new(1.0, i as f64, -0.5).normalize(), 0.3 + i as f64))
            .collect();
        let from: Vec<f64> = (0..5 * w).map(|i| ((i * 7919) % 1013) as f64 * 1e-3 - 0.5).collect();
        let mut to = vec![0.0; from.len()];
        turn_rows(&rotations, l, &from, &mut to);
        let mut dispatched = vec![0.0; from.len()];
        turn_rows_on_this_cpu(&rotations, l, &from, &mut dispatched);
        for (i, r) in rotations.iter().enumerate() {
            let (f, t, d) = (&from[i * w..], &to[i * w..], &dispatched[i * w..]);
            for k in 0..=l {
                let v = if k < l {
                    DVec3::new(f[k], f[l + k], f[2 * l + k])
                } else {
                    DVec3::new(f[3 * l], f[3 * l + 1], f[3 * l + 2])
                };
                let p = *r * v;
                let got = if k < l {
                    [t[k], t[l + k], t[2 * l + k]]
                } else {
                    [t[3 * l], t[3 * l + 1], t[3 * l + 2]]
                };
                assert_eq!(got, p.to_array(), "vertex {i}, component {k}");
            }
            assert_eq!(t[..w], d[..w], "vertex {i}: the AVX2 build gives the same values");
        }
    }
}
