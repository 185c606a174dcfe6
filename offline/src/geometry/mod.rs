//! Mesh geometry the editing and motion stages share (paper section III-A): the Laplacian and
//! differential coordinates, the sparse Cholesky solver, polar decomposition, vertex
//! selections, and error measures.

pub mod cholesky;
pub mod laplacian;
pub mod measures;
pub mod polar;
pub mod row_solve;
pub mod selection;
