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
use crate::geometry::row_solve;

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

/// A learned space laid out vertex by vertex, for [`solve_in_space`]: row `i` holds component
/// `k`'s coordinate `a` at vertex `i` (at `a * len + k`), then the mean's three coordinates, so
/// that `L` applied to every column at once reads contiguous rows.
#[derive(Debug, Clone)]
pub struct SpaceRows {
    vertex_count: usize,
    len: usize,
    rows: Vec<f64>,
    /// `e_k . delta_bar` per component (unchanged when the space is turned vertex by vertex).
    mean_weights: Vec<f64>,
}

impl SpaceRows {
    /// Rows of `width(len)` values per vertex, and `e_k . delta_bar` per component.
    pub fn new(vertex_count: usize, len: usize, rows: Vec<f64>, mean_weights: Vec<f64>) -> Self {
        assert_eq!(rows.len(), vertex_count * Self::width(len), "one row per vertex");
        assert_eq!(mean_weights.len(), len, "one mean weight per component");
        SpaceRows {
            vertex_count,
            len,
            rows,
            mean_weights,
        }
    }

    /// Values per row for a space of `len` components.
    pub fn width(len: usize) -> usize {
        3 * len + 3
    }

    /// Number of components.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the space has no components.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The rows, [`width`](Self::width) values per vertex.
    pub fn rows(&self) -> &[f64] {
        &self.rows
    }

    /// The rows to overwrite in place (a space turned into each frame's rotations reuses one).
    pub fn rows_mut(&mut self) -> &mut [f64] {
        &mut self.rows
    }

    /// `e_k . delta_bar` per component.
    pub fn mean_weights(&self) -> &[f64] {
        &self.mean_weights
    }

    /// `basis` as it is (not turned).
    pub fn from_basis(basis: &LearnedBasis) -> Self {
        let n = basis.vertex_count();
        let l = basis.len();
        let (dim, w) = (3 * n, Self::width(l));
        let mut rows = vec![0.0; n * w];
        for (k, e) in basis.vectors.chunks_exact(dim.max(1)).enumerate().take(l) {
            for a in 0..3 {
                for i in 0..n {
                    rows[i * w + a * l + k] = e[a * n + i];
                }
            }
        }
        for a in 0..3 {
            for i in 0..n {
                rows[i * w + 3 * l + a] = basis.mean[a * n + i];
            }
        }
        let mean_weights = basis
            .vectors
            .chunks_exact(dim.max(1))
            .take(l)
            .map(|e| e.iter().zip(&basis.mean).map(|(e, m)| e * m).sum())
            .collect();
        Self::new(n, l, rows, mean_weights)
    }
}

/// Eq. 7 once, in a space that changes with every frame (the local-frame space turned into a
/// driven frame's rotations, [`crate::drive::local_basis::LocalFrameBasis::turned_rows`]), over an already
/// factored `L^2 + Wc^2` of the reference.
///
/// Same solution as `LearnedEditor::with_system(system, basis).solve(targets)`, without the
/// editor's stored `Z = S^-1 B` (3l full solves) or a copy of the factor: with
/// `S = P^T G G^T P`, one forward half solve `F = G^-1 P [B | y]` gives the capacitance
/// `C = I - F_B^T F_B` and `B^T S^-1 y = F_B^T F_y`, and one backward half solve of three columns,
/// `x = P^T G^-T (F_y + F_B C^-1 F_B^T F_y)`, finishes: 3l + 3 forward columns and 3 backward
/// ones where the editor takes 3l + 3 full solves.
pub fn solve_in_space(
    system: &ConstrainedSystem,
    space: &SpaceRows,
    targets: &[DVec3],
) -> Result<Vec<DVec3>, EditError> {
    solve_in_space_with(system, space, targets, &mut SolveScratch::default())
}

/// Buffers [`solve_in_space_with`] keeps between frames (one per thread). At 8k vertices the
/// right-hand sides are 4 MB: allocated fresh each frame, the pages' first touch cost the
/// two-core run half its speed-up.
#[derive(Debug, Default)]
pub struct SolveScratch {
    rows: Vec<f64>,
    columns: Vec<[f64; 4]>,
}

/// [`solve_in_space`] with buffers kept in `scratch`: the same solution.
pub fn solve_in_space_with(
    system: &ConstrainedSystem,
    space: &SpaceRows,
    targets: &[DVec3],
    scratch: &mut SolveScratch,
) -> Result<Vec<DVec3>, EditError> {
    let constraints = &system.constraints;
    if targets.len() != constraints.len() {
        return Err(EditError::TargetCount {
            expected: constraints.len(),
            found: targets.len(),
        });
    }
    let n = system.vertex_count();
    if space.vertex_count != n {
        return Err(EditError::BasisSize {
            expected: n,
            found: space.vertex_count,
        });
    }
    let l = space.len;
    let w = SpaceRows::width(l);
    let lap = &system.laplacian;
    // [B | L delta_bar] = L [E | delta_bar], n x w kept row by row (rows `stride` apart, padded
    // for the row solve): each row of L (L is symmetric, so a column) gathers whole rows of the
    // space. Rows go straight to the factor's order, so the forward half solve needs no copy.
    let stride = w.div_ceil(row_solve::LANES) * row_solve::LANES;
    let order = system.order();
    let place = |i: usize| order.map_or(i, |o| o[i]);
    // Every row is written whole below (padding included), so the buffer needs no clearing.
    let m = &mut scratch.rows;
    m.resize(n * stride, 0.0);
    multiply_rows(lap, space, order, m, stride);
    for ((&v, &wt), t) in constraints.vertices.iter().zip(&constraints.weights).zip(targets) {
        let (w2, v) = (wt * wt, place(v));
        let y = &mut m[v * stride + 3 * l..v * stride + w];
        y[0] += w2 * t.x;
        y[1] += w2 * t.y;
        y[2] += w2 * t.z;
    }
    system.forward_ordered_rows_in_place(m, stride);
    // g = C^-1 F_B^T F_y with the capacitance C = I - F_B^T F_B (sums over the coordinates).
    let mut g = Mat::<f64>::zeros(l, 1);
    if l > 0 {
        let mut c = Mat::<f64>::identity(l, l);
        for a in 0..3 {
            let f = MatRef::from_row_major_slice_with_stride(&m[a * l..], n, l, stride);
            let fya = MatRef::from_row_major_slice_with_stride(&m[3 * l + a..], n, 1, stride);
            matmul(c.as_mut(), Accum::Add, f.transpose(), f, -1.0, Par::Seq);
            matmul(g.as_mut(), Accum::Add, f.transpose(), fya, 1.0, Par::Seq);
        }
        let capacitance = c
            .llt(Side::Lower)
            .map_err(|e| EditError::Singular(format!("capacitance: {e:?}")))?;
        capacitance.solve_in_place(g.as_mut());
    }
    // F_y + F_B g, three columns kept as rows of four for the backward half solve, which
    // leaves vertex i's position in row place(i).
    let fy = &mut scratch.columns;
    fy.clear();
    fy.extend(m.chunks_exact(stride).map(|row| {
        let mut x = [0.0; 4];
        for (a, x) in x.iter_mut().take(3).enumerate() {
            let fb = &row[a * l..(a + 1) * l];
            *x = row[3 * l + a] + fb.iter().enumerate().map(|(k, f)| f * g[(k, 0)]).sum::<f64>();
        }
        x
    }));
    system.backward_ordered_narrow_in_place(fy);
    Ok((0..n)
        .map(|i| {
            let x = fy[place(i)];
            DVec3::new(x[0], x[1], x[2])
        })
        .collect())
}

/// `[B | y] = L [E | delta_bar]` with the mean projected out of `y`, rows written in the factor's
/// order (`stride` apart). About 3.6 M multiply-adds a frame at 8k vertices: compiled for AVX2
/// where the CPU has it (four values a vector instead of baseline x86-64's two), 1.14-1.2 ->
/// 0.83 ms a frame at 8,234 vertices.
fn multiply_rows(lap: &SparseMatrix, space: &SpaceRows, order: Option<&[usize]>, m: &mut [f64], stride: usize) {
    #[cfg(target_arch = "x86_64")]
    if row_solve::Kernel::detect().has_avx2_fma() {
        // SAFETY: the CPU has AVX2 and FMA (checked just above).
        return unsafe { multiply_rows_avx2(lap, space, order, m, stride) };
    }
    multiply_rows_portable(lap, space, order, m, stride)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn multiply_rows_avx2(lap: &SparseMatrix, space: &SpaceRows, order: Option<&[usize]>, m: &mut [f64], stride: usize) {
    multiply_rows_portable(lap, space, order, m, stride)
}

#[inline(always)]
fn multiply_rows_portable(
    lap: &SparseMatrix,
    space: &SpaceRows,
    order: Option<&[usize]>,
    m: &mut [f64],
    stride: usize,
) {
    let (l, w) = (space.len, SpaceRows::width(space.len));
    let mut acc = vec![0.0; stride];
    for i in 0..lap.ncols() {
        acc.fill(0.0);
        for (j, v) in lap.row_idx_of_col(i).zip(lap.val_of_col(i)) {
            let row = &space.rows[j * w..(j + 1) * w];
            acc.iter_mut().zip(row).for_each(|(a, r)| *a += v * r);
        }
        // y = L P delta_bar + Wc^2 Xc, with L P delta_bar = L delta_bar - sum_k (e_k . delta_bar) L e_k.
        let (fb, y) = acc[..w].split_at_mut(3 * l);
        for (y, fb) in y.iter_mut().zip(fb.chunks_exact(l.max(1))) {
            *y -= fb.iter().zip(&space.mean_weights).map(|(f, r)| f * r).sum::<f64>();
        }
        let at = order.map_or(i, |o| o[i]);
        m[at * stride..(at + 1) * stride].copy_from_slice(&acc);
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
