//! Laplacian editing in a learned deformation space (paper section III-B, eq. 7), solved
//! exactly.
//!
//! `min over r, X of ||L X - delta_bar - E r||^2 + ||Wc (X - Xc)||^2`. The best r for a given X
//! is `E^T (L X - delta_bar)`; substituting it leaves `(S - B B^T) X = L P delta_bar + Wc^2 Xc`
//! with `S = blockdiag(L^2 + Wc^2)`, `B = L E` and `P = I - E E^T`. S is factored once (sparse
//! Cholesky) and the rank-l term goes through Woodbury:
//! `(S - B B^T)^-1 = S^-1 + Z C^-1 Z^T`, `Z = S^-1 B`, `C = I - B^T Z` (l x l).
//! Z and the factor of C are computed once per constraint set; moving the handles then costs one
//! sparse solve with three right-hand sides and a few small dense products.

use std::sync::Arc;

use faer::linalg::matmul::matmul;
use faer::linalg::solvers::Solve;
use faer::{Accum, Mat, MatMut, MatRef, Par, Side};
use glam::DVec3;

use crate::edit::basis::{unstack, LearnedBasis};
use crate::edit::laplacian_edit::{ConstrainedSystem, Constraints, EditError, SharedAnalysis, SystemKind};
use crate::geometry::laplacian::{self, SparseMatrix, TriangleGradients};

/// A learned-space editor for one reference geometry, basis and constraint set.
#[derive(Debug)]
pub struct LearnedEditor {
    system: ConstrainedSystem,
    basis: Arc<LearnedBasis>,
    /// `B = L E`, 3n x l, contiguous column-major.
    b: Vec<f64>,
    /// `Z = S^-1 B`, same layout.
    z: Vec<f64>,
    /// Cholesky factor of the capacitance matrix `C = I - B^T Z`.
    capacitance: faer::linalg::solvers::Llt<f64>,
    /// `L P delta_bar` (3n), the constant part of the right-hand side.
    constant_rhs: Vec<f64>,
}

impl LearnedEditor {
    /// Factors the system for `reference` (the frame the basis was learned relative to).
    pub fn new(
        reference: &[DVec3],
        triangles: &[[u32; 3]],
        basis: Arc<LearnedBasis>,
        constraints: &Constraints,
    ) -> Result<Self, EditError> {
        Self::new_shared(
            reference,
            triangles,
            basis,
            constraints,
            &mut SharedAnalysis::new(triangles, reference.len()),
        )
    }

    /// As [`new`](Self::new), reusing the analysis of other frames of the same topology.
    pub fn new_shared(
        reference: &[DVec3],
        triangles: &[[u32; 3]],
        basis: Arc<LearnedBasis>,
        constraints: &Constraints,
        analysis: &mut SharedAnalysis,
    ) -> Result<Self, EditError> {
        let lap = analysis.laplacian(&TriangleGradients::new(reference, triangles));
        let system = analysis.system(lap, constraints, SystemKind::Biharmonic)?;
        Self::with_system(system, basis)
    }

    /// Builds the Woodbury terms over an already factored `L^2 + Wc^2` of the reference frame.
    pub fn with_system(system: ConstrainedSystem, basis: Arc<LearnedBasis>) -> Result<Self, EditError> {
        let n = system.vertex_count();
        if basis.vertex_count() != n {
            return Err(EditError::BasisSize {
                expected: n,
                found: basis.vertex_count(),
            });
        }
        let l = basis.len();
        let dim = 3 * n;
        let lap = &system.laplacian;

        // B = L E: viewed as n x 3l, every column is one coordinate block of one basis vector.
        let mut b = vec![0.0; dim * l];
        if l > 0 {
            let e = MatRef::from_column_major_slice(&basis.vectors, n, 3 * l);
            let dst = MatMut::from_column_major_slice_mut(&mut b, n, 3 * l);
            faer::sparse::linalg::matmul::sparse_dense_matmul(dst, Accum::Replace, lap.as_ref(), e, 1.0, Par::Seq);
        }
        let mut z = b.clone();
        if l > 0 {
            system.solve_in_place(&mut z, 3 * l);
        }
        // C = I - B^T Z.
        let mut c = Mat::<f64>::identity(l, l);
        if l > 0 {
            let bm = MatRef::from_column_major_slice(&b, dim, l);
            let zm = MatRef::from_column_major_slice(&z, dim, l);
            matmul(c.as_mut(), Accum::Add, bm.transpose(), zm, -1.0, Par::Seq);
        }
        let capacitance = c
            .llt(Side::Lower)
            .map_err(|e| EditError::Singular(format!("capacitance: {e:?}")))?;

        // L P delta_bar = L (delta_bar - E E^T delta_bar).
        let mut projected = basis.mean.clone();
        for k in 0..l {
            let e = &basis.vectors[k * dim..(k + 1) * dim];
            let r: f64 = e.iter().zip(&basis.mean).map(|(e, m)| e * m).sum();
            projected.iter_mut().zip(e).for_each(|(p, e)| *p -= r * e);
        }
        let constant_rhs = apply_blocks(lap, &projected);
        Ok(Self {
            system,
            basis,
            b,
            z,
            capacitance,
            constant_rhs,
        })
    }

    /// The factored `L^2 + Wc^2`.
    pub fn system(&self) -> &ConstrainedSystem {
        &self.system
    }

    /// The basis the editor uses.
    pub fn basis(&self) -> &Arc<LearnedBasis> {
        &self.basis
    }

    /// Solves eq. 7 for new constraint targets (one per constrained vertex, in the order of
    /// [`Constraints::vertices`]).
    pub fn solve(&self, targets: &[DVec3]) -> Result<Vec<DVec3>, EditError> {
        let constraints = &self.system.constraints;
        if targets.len() != constraints.len() {
            return Err(EditError::TargetCount {
                expected: constraints.len(),
                found: targets.len(),
            });
        }
        let n = self.system.vertex_count();
        let mut y = self.constant_rhs.clone();
        for ((&v, &w), t) in constraints.vertices.iter().zip(&constraints.weights).zip(targets) {
            let w2 = w * w;
            y[v] += w2 * t.x;
            y[n + v] += w2 * t.y;
            y[2 * n + v] += w2 * t.z;
        }
        // y = S^-1 rhs, then x = y + Z C^-1 B^T y.
        self.system.solve_in_place(&mut y, 3);
        let l = self.basis.len();
        if l > 0 {
            let dim = 3 * n;
            let bm = MatRef::from_column_major_slice(&self.b, dim, l);
            let zm = MatRef::from_column_major_slice(&self.z, dim, l);
            let mut w = Mat::<f64>::zeros(l, 1);
            matmul(
                w.as_mut(),
                Accum::Replace,
                bm.transpose(),
                MatRef::from_column_major_slice(&y, dim, 1),
                1.0,
                Par::Seq,
            );
            self.capacitance.solve_in_place(w.as_mut());
            matmul(
                MatMut::from_column_major_slice_mut(&mut y, dim, 1),
                Accum::Add,
                zm,
                w.as_ref(),
                1.0,
                Par::Seq,
            );
        }
        Ok(unstack(&y))
    }

    /// The weights r of the solution in the learned space, `E^T (L X - delta_bar)`.
    pub fn coefficients(&self, positions: &[DVec3]) -> Vec<f64> {
        let delta = crate::edit::basis::stack(&laplacian::differential_coordinates(&self.system.laplacian, positions));
        let dim = delta.len();
        (0..self.basis.len())
            .map(|k| {
                let e = &self.basis.vectors[k * dim..(k + 1) * dim];
                e.iter()
                    .zip(delta.iter().zip(&self.basis.mean))
                    .map(|(e, (d, m))| e * (d - m))
                    .sum()
            })
            .collect()
    }
}

/// Applies L to each n-block of a stacked 3n vector.
fn apply_blocks(lap: &SparseMatrix, stacked: &[f64]) -> Vec<f64> {
    let n = lap.nrows();
    let mut out = Vec::with_capacity(stacked.len());
    for c in 0..3 {
        out.extend(laplacian::apply(lap, &stacked[c * n..(c + 1) * n]));
    }
    out
}
