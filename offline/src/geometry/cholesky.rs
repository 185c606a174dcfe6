//! Sparse Cholesky factorisation (faer) with the symbolic part shared between matrices of one
//! sparsity pattern, run single-threaded.
//!
//! Every frame of a character has the same Laplacian pattern, so the fill-reducing ordering
//! (AMD) and the symbolic analysis are done once and only the numbers are refactored per frame.
//! The solves here are small enough that thread start-up costs more than it saves; callers
//! parallelise over frames instead.

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, LltRef, SymbolicCholesky};
use faer::{Conj, MatMut, Par, Side};

use crate::geometry::laplacian::SparseMatrix;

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
    /// Orders (AMD) and analyses the pattern of `matrix` (its lower triangle is used).
    pub fn analyse(matrix: &SparseMatrix) -> Result<Self, String> {
        let analysis =
            factorize_symbolic_cholesky(matrix.symbolic(), Side::Lower, Default::default(), Default::default())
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
}
