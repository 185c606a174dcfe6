//! Sparse Cholesky factorisation (faer) with the symbolic part shared between matrices of one
//! sparsity pattern, run single-threaded.
//!
//! Every frame of a character has the same Laplacian pattern, so the fill-reducing ordering
//! (AMD) and the symbolic analysis are done once and only the numbers are refactored per frame.
//! The solves here are small enough that thread start-up costs more than it saves; callers
//! parallelise over frames instead.

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, supernodal, CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw,
};
use faer::sparse::linalg::triangular_solve;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::SparseColMatRef;
use faer::{Conj, MatMut, Par, Side};

use crate::geometry::laplacian::SparseMatrix;
use crate::geometry::row_solve;

/// The symbolic analysis of one sparsity pattern, shareable between factorisations.
#[derive(Debug, Clone)]
pub struct SymbolicFactor {
    analysis: Arc<SymbolicCholesky<usize>>,
    /// The analysed pattern, to refuse a matrix of another pattern.
    pattern: Arc<(Vec<usize>, Vec<usize>)>,
}

/// A numeric factor `A = L L^T` of a symmetric positive definite sparse matrix.
#[derive(Debug, Clone)]
pub struct SparseCholesky {
    symbolic: SymbolicFactor,
    values: Vec<f64>,
}

impl SymbolicFactor {
    /// Orders (AMD) and analyses the pattern of `matrix` (its lower triangle is used), always
    /// supernodal: faer's heuristic picks the simplicial factor for the performer's mesh at
    /// 5,136 vertices, where eq. 7's 51-column forward solve then took 1.4-2.3x as long as with
    /// supernodes (2.27 -> 1.07-1.37 ms), and the factorisation 1.4-2.1x as long.
    pub fn analyse(matrix: &SparseMatrix) -> Result<Self, String> {
        Self::analyse_as(matrix, SupernodalThreshold::FORCE_SUPERNODAL)
    }

    /// [`analyse`](Self::analyse) with faer's choice between simplicial and supernodal factors
    /// (the tests keep the simplicial paths covered).
    fn analyse_as(matrix: &SparseMatrix, threshold: SupernodalThreshold) -> Result<Self, String> {
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: threshold,
            ..Default::default()
        };
        let analysis = factorize_symbolic_cholesky(matrix.symbolic(), Side::Lower, Default::default(), params)
            .map_err(|e| format!("{e:?}"))?;
        let pattern = (
            matrix.symbolic().col_ptr().to_vec(),
            matrix.symbolic().row_idx().to_vec(),
        );
        Ok(Self {
            analysis: Arc::new(analysis),
            pattern: Arc::new(pattern),
        })
    }

    /// Whether `matrix` has the pattern this analysis was made for.
    pub fn fits(&self, matrix: &SparseMatrix) -> bool {
        matrix.symbolic().col_ptr() == self.pattern.0.as_slice()
            && matrix.symbolic().row_idx() == self.pattern.1.as_slice()
    }
}

impl SparseCholesky {
    /// Factors `matrix`, which must have the pattern `symbolic` was analysed from.
    pub fn factor(symbolic: &SymbolicFactor, matrix: &SparseMatrix) -> Result<Self, String> {
        if !symbolic.fits(matrix) {
            return Err("matrix pattern differs from the analysed one".into());
        }
        let s = &symbolic.analysis;
        let mut values = vec![0.0; s.len_val()];
        let mut buffer = MemBuffer::new(s.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()));
        s.factorize_numeric_llt(
            &mut values,
            matrix.as_ref(),
            Side::Lower,
            Default::default(),
            Par::Seq,
            MemStack::new(&mut buffer),
            Default::default(),
        )
        .map_err(|e| format!("{e:?}"))?;
        Ok(Self {
            symbolic: symbolic.clone(),
            values,
        })
    }

    /// The symbolic analysis, to factor other matrices of the same pattern.
    pub fn symbolic(&self) -> &SymbolicFactor {
        &self.symbolic
    }

    /// Solves `A X = B` in place for the columns of `rhs`.
    pub fn solve_in_place(&self, rhs: MatMut<'_, f64>) {
        let s = &self.symbolic.analysis;
        let mut buffer = MemBuffer::new(s.solve_in_place_scratch::<f64>(rhs.ncols(), Par::Seq));
        LltRef::new(s, &self.values).solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut buffer));
    }

    /// The first half of a solve: with `A = P^T G G^T P`, replaces `rhs` by `G^-1 P rhs`.
    /// [`backward_in_place`](Self::backward_in_place) finishes it. Products of two forward halves
    /// are products in `A^-1`'s inner product (`b^T A^-1 c = (G^-1 P b)^T (G^-1 P c)`), which is
    /// how a Woodbury capacitance is formed with half the work of full solves.
    pub fn forward_in_place(&self, mut rhs: MatMut<'_, f64>) {
        let s = &self.symbolic.analysis;
        if let Some(perm) = s.perm() {
            gather_rows(rhs.as_mut(), perm.arrays().0);
        }
        self.forward_ordered_in_place(rhs);
    }

    /// Where the factor's ordering puts each row (`P` as an array: row `i` of `b` is row
    /// `order[i]` of `P b`); `None` for no reordering. A caller that writes its right-hand sides
    /// in this order can call [`forward_ordered_in_place`](Self::forward_ordered_in_place) and skip
    /// the copy.
    pub fn order(&self) -> Option<&[usize]> {
        self.symbolic.analysis.perm().map(|p| p.arrays().1)
    }

    /// [`forward_in_place`](Self::forward_in_place) of a right-hand side already in
    /// [`order`](Self::order): `G^-1 rhs`.
    pub fn forward_ordered_in_place(&self, rhs: MatMut<'_, f64>) {
        match self.symbolic.analysis.raw() {
            SymbolicCholeskyRaw::Simplicial(symbolic) => {
                let g = SparseColMatRef::<'_, usize, f64>::new(symbolic.factor(), &self.values);
                triangular_solve::solve_lower_triangular_in_place(g, Conj::No, rhs, Par::Seq);
            }
            SymbolicCholeskyRaw::Supernodal(symbolic) => {
                let mut buffer = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(rhs.ncols(), Par::Seq));
                supernodal::SupernodalLltRef::new(symbolic, &self.values).l_solve_with_conj(
                    Conj::No,
                    rhs,
                    Par::Seq,
                    MemStack::new(&mut buffer),
                );
            }
        }
    }

    /// [`forward_ordered_in_place`](Self::forward_ordered_in_place) of right-hand sides kept
    /// row by row: `rhs` holds n rows of `stride` values ([`row_solve::LANES`] divides `stride`),
    /// rows in [`order`](Self::order). Faster for many columns ([`row_solve`]).
    pub fn forward_ordered_rows_in_place(&self, rhs: &mut [f64], stride: usize) {
        self.forward_ordered_rows_with(row_solve::Kernel::detect(), rhs, stride);
    }

    /// [`forward_ordered_rows_in_place`](Self::forward_ordered_rows_in_place) with a given
    /// kernel (tests run each one the CPU has).
    pub fn forward_ordered_rows_with(&self, kernel: row_solve::Kernel, rhs: &mut [f64], stride: usize) {
        row_solve::forward_with(kernel, self.supernodes(), rhs, stride);
    }

    /// The second half of a solve for three right-hand sides kept as rows of four (the fourth
    /// ignored), in the factor's order as [`forward_ordered_rows_in_place`] leaves them:
    /// `G^-T x`, still in that order (vertex `i` is row [`order`](Self::order)`[i]`).
    ///
    /// [`forward_ordered_rows_in_place`]: Self::forward_ordered_rows_in_place
    pub fn backward_ordered_narrow_in_place(&self, rhs: &mut [[f64; 4]]) {
        row_solve::backward_narrow(self.supernodes(), rhs);
    }

    /// The factor as supernodes in elimination order (a simplicial factor's columns as
    /// supernodes of one; each column's first entry is its diagonal).
    fn supernodes(&self) -> Box<dyn DoubleEndedIterator<Item = row_solve::Supernode<'_>> + '_> {
        match self.symbolic.analysis.raw() {
            SymbolicCholeskyRaw::Simplicial(symbolic) => {
                let (col_ptr, row_idx) = (symbolic.col_ptr(), symbolic.row_idx());
                Box::new((0..col_ptr.len() - 1).map(move |j| {
                    let (from, to) = (col_ptr[j], col_ptr[j + 1]);
                    debug_assert_eq!(row_idx[from], j, "the diagonal comes first");
                    row_solve::Supernode {
                        start: j,
                        size: 1,
                        pattern: &row_idx[from + 1..to],
                        values: &self.values[from..to],
                    }
                }))
            }
            SymbolicCholeskyRaw::Supernodal(symbolic) => {
                let (begin, end, values) = (
                    symbolic.supernode_begin(),
                    symbolic.supernode_end(),
                    symbolic.col_ptr_for_val(),
                );
                Box::new((0..symbolic.n_supernodes()).map(move |s| row_solve::Supernode {
                    start: begin[s],
                    size: end[s] - begin[s],
                    pattern: symbolic.supernode(s).pattern(),
                    values: &self.values[values[s]..values[s + 1]],
                }))
            }
        }
    }

    /// The second half of a solve: replaces `rhs` by `P^T G^-T rhs`, so that
    /// `backward(forward(b)) = A^-1 b`.
    pub fn backward_in_place(&self, mut rhs: MatMut<'_, f64>) {
        let s = &self.symbolic.analysis;
        match s.raw() {
            SymbolicCholeskyRaw::Simplicial(symbolic) => {
                let g = SparseColMatRef::<'_, usize, f64>::new(symbolic.factor(), &self.values);
                triangular_solve::solve_lower_triangular_transpose_in_place(g, Conj::No, rhs.as_mut(), Par::Seq);
            }
            SymbolicCholeskyRaw::Supernodal(symbolic) => {
                let mut buffer = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(rhs.ncols(), Par::Seq));
                supernodal::SupernodalLltRef::new(symbolic, &self.values).l_transpose_solve_with_conj(
                    Conj::No,
                    rhs.as_mut(),
                    Par::Seq,
                    MemStack::new(&mut buffer),
                );
            }
        }
        if let Some(perm) = s.perm() {
            gather_rows(rhs, perm.arrays().1);
        }
    }
}

/// Row `i` of `rhs` becomes its row `from[i]`, in every column.
fn gather_rows(mut rhs: MatMut<'_, f64>, from: &[usize]) {
    let mut column = vec![0.0; rhs.nrows()];
    for j in 0..rhs.ncols() {
        for (c, &f) in column.iter_mut().zip(from) {
            *c = rhs[(f, j)];
        }
        for (i, v) in column.iter().enumerate() {
            rhs[(i, j)] = *v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::sparse::{SparseColMat, Triplet};
    use faer::Mat;

    /// `K^T K + I` for the 5-point grid Laplacian K of a `side x side` grid: sparse, SPD, and
    /// dense enough in its factor that faer goes supernodal for the larger sides.
    fn grid_biharmonic(side: usize) -> SparseMatrix {
        let n = side * side;
        let id = |x: usize, y: usize| y * side + x;
        let mut dense_rows: Vec<std::collections::BTreeMap<usize, f64>> = vec![Default::default(); n];
        let mut k: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        for y in 0..side {
            for x in 0..side {
                let i = id(x, y);
                let mut row = vec![(i, 4.0)];
                if x > 0 {
                    row.push((id(x - 1, y), -1.0));
                }
                if x + 1 < side {
                    row.push((id(x + 1, y), -1.0));
                }
                if y > 0 {
                    row.push((id(x, y - 1), -1.0));
                }
                if y + 1 < side {
                    row.push((id(x, y + 1), -1.0));
                }
                k[i] = row;
            }
        }
        // (K^T K)_ij = sum_r K_ri K_rj; K is symmetric.
        for row in &k {
            for &(i, a) in row {
                for &(j, b) in row {
                    *dense_rows[i].entry(j).or_insert(0.0) += a * b;
                }
            }
        }
        let mut triplets = Vec::new();
        for (i, row) in dense_rows.iter().enumerate() {
            for (&j, &v) in row {
                triplets.push(Triplet::new(i, j, v + if i == j { 1.0 } else { 0.0 }));
            }
        }
        SparseColMat::try_new_from_triplets(n, n, &triplets).unwrap()
    }

    /// [`grid_biharmonic`] factored (simplicial below side 10, supernodal from it), and its size.
    fn grid_factor(side: usize) -> (SparseCholesky, usize) {
        let a = grid_biharmonic(side);
        let threshold = if side < 10 {
            SupernodalThreshold::FORCE_SIMPLICIAL
        } else {
            SupernodalThreshold::FORCE_SUPERNODAL
        };
        let factor = SparseCholesky::factor(&SymbolicFactor::analyse_as(&a, threshold).unwrap(), &a).unwrap();
        assert_eq!(
            matches!(factor.symbolic.analysis.raw(), SymbolicCholeskyRaw::Simplicial(_)),
            side < 10
        );
        (factor, side * side)
    }

    #[test]
    fn forward_then_backward_is_a_solve_and_forward_products_are_the_inverse_inner_product() {
        for side in [6, 40] {
            let (factor, n) = grid_factor(side);
            let b = Mat::<f64>::from_fn(n, 3, |i, j| ((i * 7 + j * 13) % 17) as f64 - 8.0);
            let mut full = b.clone();
            factor.solve_in_place(full.as_mut());
            let mut halves = b.clone();
            factor.forward_in_place(halves.as_mut());
            let forward = halves.clone();
            factor.backward_in_place(halves.as_mut());
            let scale = full.norm_max();
            assert!((&halves - &full).norm_max() <= 1e-10 * scale, "side {side}");
            // b_0^T A^-1 b_1 from the forward halves alone.
            let direct: f64 = (0..n).map(|i| b[(i, 0)] * full[(i, 1)]).sum();
            let halves: f64 = (0..n).map(|i| forward[(i, 0)] * forward[(i, 1)]).sum();
            assert!(
                (direct - halves).abs() <= 1e-9 * direct.abs().max(1.0),
                "side {side}: {direct} vs {halves}"
            );
        }
    }

    #[test]
    fn the_row_solve_is_the_column_solve() {
        // Side 6 factors simplicially, 40 supernodally; 37 columns pad to a stride of 64.
        for side in [6, 40] {
            let (factor, n) = grid_factor(side);
            let w: usize = 37;
            let stride = w.div_ceil(row_solve::LANES) * row_solve::LANES;
            let b = Mat::<f64>::from_fn(n, w, |i, j| ((i * 7 + j * 13) % 17) as f64 - 8.0);
            let mut by_columns = b.clone();
            factor.forward_ordered_in_place(by_columns.as_mut());
            let mut rows = vec![0.0; n * stride];
            for i in 0..n {
                for j in 0..w {
                    rows[i * stride + j] = b[(i, j)];
                }
            }
            let scale = by_columns.norm_max();
            let kernels = [
                row_solve::Kernel::Avx512,
                row_solve::Kernel::Avx2,
                row_solve::Kernel::Portable,
            ];
            for kernel in kernels.into_iter().filter(|k| k.available()) {
                let mut rows = rows.clone();
                factor.forward_ordered_rows_with(kernel, &mut rows, stride);
                for i in 0..n {
                    for j in 0..w {
                        let gap = (rows[i * stride + j] - by_columns[(i, j)]).abs();
                        assert!(
                            gap <= 1e-12 * scale,
                            "{kernel:?}, side {side}, row {i}, column {j}: {gap}"
                        );
                    }
                    // The padding stays zero.
                    assert!(rows[i * stride + w..(i + 1) * stride].iter().all(|&v| v == 0.0));
                }
            }
        }
    }

    #[test]
    fn the_narrow_backward_is_the_column_backward_in_the_factors_order() {
        for side in [6, 40] {
            let (factor, n) = grid_factor(side);
            let b = Mat::<f64>::from_fn(n, 3, |i, j| ((i * 5 + j * 11) % 13) as f64 - 6.0);
            let mut by_columns = b.clone();
            factor.backward_in_place(by_columns.as_mut());
            let mut rows: Vec<[f64; 4]> = (0..n).map(|i| [b[(i, 0)], b[(i, 1)], b[(i, 2)], 0.0]).collect();
            factor.backward_ordered_narrow_in_place(&mut rows);
            let scale = by_columns.norm_max();
            for i in 0..n {
                let at = factor.order().map_or(i, |o| o[i]);
                for j in 0..3 {
                    let gap = (rows[at][j] - by_columns[(i, j)]).abs();
                    assert!(gap <= 1e-12 * scale, "side {side}, row {i}, column {j}: {gap}");
                }
            }
        }
    }
}
