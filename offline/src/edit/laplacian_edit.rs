//! Plain Laplacian editing (paper section III-A, eq. 4) with the iterative rotation update,
//! and the factored constrained system both editors share.
//!
//! `min ||L x - delta||^2 + ||Wc (x - xc)||^2` has the normal equations
//! `(L^2 + Wc^2) x = L delta + Wc^2 xc`: one n x n matrix for x, y and z, factored once per
//! constraint set (sparse Cholesky, AMD ordering) and reused for every right-hand side.

use faer::sparse::linalg::matmul::sparse_sparse_matmul;
use faer::{MatMut, Par};
use glam::{DMat3, DVec3};

use crate::edit::basis::{stack, unstack};
use crate::geometry::cholesky::{SparseCholesky, SymbolicFactor};
use std::collections::HashMap;

use crate::geometry::laplacian::{self, LaplacianPattern, SparseMatrix, TriangleGradients};
use crate::geometry::polar;

/// Errors of the editing solvers.
#[derive(Debug, thiserror::Error)]
pub enum EditError {
    #[error("no constrained vertices: an edit needs fixed or handle vertices")]
    NoConstraints,
    #[error("constrained vertex {vertex} is out of range (the mesh has {vertex_count} vertices)")]
    VertexOutOfRange { vertex: usize, vertex_count: usize },
    #[error("constraint weight {0} must be positive and finite")]
    Weight(f64),
    #[error("{expected} constraint targets expected, {found} given")]
    TargetCount { expected: usize, found: usize },
    #[error("the constraints do not determine the shape (factorisation failed: {0}); add fixed vertices")]
    Singular(String),
    #[error("basis has {found} vertices, the mesh {expected}")]
    BasisSize { expected: usize, found: usize },
}

/// The constrained vertices of an edit and their weights (the diagonal of Wc).
#[derive(Debug, Clone, PartialEq)]
pub struct Constraints {
    pub vertices: Vec<usize>,
    pub weights: Vec<f64>,
}

impl Constraints {
    /// Fixed vertices and handles with one weight each. A vertex in both sets is a handle.
    pub fn new(fixed: &[usize], fixed_weight: f64, handles: &[usize], handle_weight: f64) -> Self {
        let handle_set: std::collections::HashSet<usize> = handles.iter().copied().collect();
        let mut vertices = Vec::new();
        let mut weights = Vec::new();
        let mut seen = std::collections::HashSet::new();
        for &v in fixed.iter().filter(|v| !handle_set.contains(v)) {
            if seen.insert(v) {
                vertices.push(v);
                weights.push(fixed_weight);
            }
        }
        for &v in handles {
            if seen.insert(v) {
                vertices.push(v);
                weights.push(handle_weight);
            }
        }
        Self { vertices, weights }
    }

    /// Number of constrained vertices.
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// Whether there are no constraints.
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    fn check(&self, vertex_count: usize) -> Result<(), EditError> {
        if self.vertices.is_empty() {
            return Err(EditError::NoConstraints);
        }
        if let Some(&v) = self.vertices.iter().find(|&&v| v >= vertex_count) {
            return Err(EditError::VertexOutOfRange {
                vertex: v,
                vertex_count,
            });
        }
        if let Some(&w) = self.weights.iter().find(|w| !(w.is_finite() && **w > 0.0)) {
            return Err(EditError::Weight(w));
        }
        Ok(())
    }
}

/// Which normal equations a [`ConstrainedSystem`] holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SystemKind {
    /// `L^2 + Wc^2`: eq. 4 and eq. 7.
    Biharmonic,
    /// `L + Wc^2`: the Poisson stitching of per-triangle gradients (nonlinear propagation).
    Poisson,
}

/// A factored `L^2 + Wc^2` (or `L + Wc^2`) for one geometry and one constraint set.
#[derive(Debug, Clone)]
pub struct ConstrainedSystem {
    pub laplacian: SparseMatrix,
    pub constraints: Constraints,
    kind: SystemKind,
    factor: SparseCholesky,
}

impl ConstrainedSystem {
    /// Builds and factors the system matrix.
    pub fn new(laplacian: SparseMatrix, constraints: &Constraints, kind: SystemKind) -> Result<Self, EditError> {
        Self::build(laplacian, constraints, kind, None)
    }

    /// As [`new`](Self::new), reusing the symbolic factorisation (ordering and fill pattern) of a
    /// system of the same topology and kind (any constraint set): only the numbers change.
    pub fn with_symbolic_of(
        other: &Self,
        laplacian: SparseMatrix,
        constraints: &Constraints,
    ) -> Result<Self, EditError> {
        Self::build(
            laplacian,
            constraints,
            other.kind,
            Some(other.factor.symbolic().clone()),
        )
    }

    /// Which normal equations this is.
    pub fn kind(&self) -> SystemKind {
        self.kind
    }

    fn build(
        laplacian: SparseMatrix,
        constraints: &Constraints,
        kind: SystemKind,
        symbolic: Option<SymbolicFactor>,
    ) -> Result<Self, EditError> {
        constraints.check(laplacian.nrows())?;
        let mut matrix = match kind {
            SystemKind::Biharmonic => sparse_sparse_matmul(laplacian.as_ref(), laplacian.as_ref(), 1.0, Par::Seq)
                .map_err(|e| EditError::Singular(format!("{e:?}")))?,
            SystemKind::Poisson => laplacian.clone(),
        };
        for (&v, &w) in constraints.vertices.iter().zip(&constraints.weights) {
            // The diagonal is always in the pattern (every vertex has a triangle or is isolated
            // with an explicit zero); a vertex in no triangle cannot be edited anyway.
            match matrix.get_mut(v, v) {
                Some(d) => *d += w * w,
                None => return Err(EditError::Singular(format!("vertex {v} is in no triangle"))),
            }
        }
        let symbolic = match symbolic {
            Some(s) if s.fits(&matrix) => s,
            _ => SymbolicFactor::analyse(&matrix).map_err(EditError::Singular)?,
        };
        let factor = SparseCholesky::factor(&symbolic, &matrix).map_err(EditError::Singular)?;
        Ok(Self {
            laplacian,
            constraints: constraints.clone(),
            kind,
            factor,
        })
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.laplacian.nrows()
    }

    /// [`forward_ordered_in_place`](Self::forward_ordered_in_place) of right-hand sides kept row
    /// by row ([`SparseCholesky::forward_ordered_rows_in_place`]).
    pub fn forward_ordered_rows_in_place(&self, rhs: &mut [f64], stride: usize) {
        self.factor.forward_ordered_rows_in_place(rhs, stride);
    }

    /// The backward half for three right-hand sides as rows of four, in the factor's order
    /// ([`SparseCholesky::backward_ordered_narrow_in_place`]).
    pub fn backward_ordered_narrow_in_place(&self, rhs: &mut [[f64; 4]]) {
        self.factor.backward_ordered_narrow_in_place(rhs);
    }

    /// Where the factor's ordering puts each vertex's row ([`SparseCholesky::order`]).
    pub fn order(&self) -> Option<&[usize]> {
        self.factor.order()
    }

    /// The first half of [`solve_in_place`](Self::solve_in_place), for right-hand sides already
    /// in [`order`](Self::order) (see [`SparseCholesky::forward_ordered_in_place`]).
    pub fn forward_ordered_in_place(&self, rhs: &mut [f64], columns: usize) {
        let n = self.vertex_count();
        self.factor
            .forward_ordered_in_place(MatMut::from_column_major_slice_mut(rhs, n, columns));
    }

    /// The second half of [`solve_in_place`](Self::solve_in_place).
    pub fn backward_in_place(&self, rhs: &mut [f64], columns: usize) {
        let n = self.vertex_count();
        self.factor
            .backward_in_place(MatMut::from_column_major_slice_mut(rhs, n, columns));
    }

    /// Solves in place for `columns` stacked right-hand sides of n entries each.
    pub fn solve_in_place(&self, rhs: &mut [f64], columns: usize) {
        let n = self.vertex_count();
        self.factor
            .solve_in_place(MatMut::from_column_major_slice_mut(rhs, n, columns));
    }

    /// The right-hand side for target differential coordinates (biharmonic: `L delta`; Poisson:
    /// `delta` itself, a divergence) and constraint targets: adds `Wc^2 xc`.
    pub fn rhs(&self, delta: &[DVec3], targets: &[DVec3]) -> Result<Vec<f64>, EditError> {
        if targets.len() != self.constraints.len() {
            return Err(EditError::TargetCount {
                expected: self.constraints.len(),
                found: targets.len(),
            });
        }
        let n = self.vertex_count();
        let mut rhs = match self.kind {
            SystemKind::Biharmonic => stack(&laplacian::differential_coordinates(&self.laplacian, delta)),
            SystemKind::Poisson => stack(delta),
        };
        for ((&v, &w), t) in self
            .constraints
            .vertices
            .iter()
            .zip(&self.constraints.weights)
            .zip(targets)
        {
            let w2 = w * w;
            rhs[v] += w2 * t.x;
            rhs[n + v] += w2 * t.y;
            rhs[2 * n + v] += w2 * t.z;
        }
        Ok(rhs)
    }

    /// Solves for positions given target differential coordinates and constraint targets.
    pub fn solve(&self, delta: &[DVec3], targets: &[DVec3]) -> Result<Vec<DVec3>, EditError> {
        let mut rhs = self.rhs(delta, targets)?;
        self.solve_in_place(&mut rhs, 3);
        Ok(unstack(&rhs))
    }
}

/// Analysis shared by every frame and every edit of one topology: the Laplacian's pattern and
/// the symbolic factorisations (ordering, fill) per system kind. The constraint weights only
/// add to the diagonal, which is always in the pattern, so one analysis serves every constraint
/// set, and editing only refactors numbers.
#[derive(Debug, Clone)]
pub struct SharedAnalysis {
    pattern: LaplacianPattern,
    symbolic: HashMap<SystemKind, SymbolicFactor>,
}

impl SharedAnalysis {
    /// Analyses a topology.
    pub fn new(triangles: &[[u32; 3]], vertex_count: usize) -> Self {
        Self {
            pattern: LaplacianPattern::new(triangles, vertex_count),
            symbolic: HashMap::new(),
        }
    }

    /// `L = G^T A G` of one geometry.
    pub fn laplacian(&self, gradients: &TriangleGradients) -> SparseMatrix {
        self.pattern.assemble(gradients)
    }

    /// Builds and factors a system, reusing the symbolic factorisation of an earlier system of
    /// the same kind.
    pub fn system(
        &mut self,
        laplacian: SparseMatrix,
        constraints: &Constraints,
        kind: SystemKind,
    ) -> Result<ConstrainedSystem, EditError> {
        let system = ConstrainedSystem::build(laplacian, constraints, kind, self.symbolic.get(&kind).cloned())?;
        self.symbolic
            .entry(kind)
            .or_insert_with(|| system.factor.symbolic().clone());
        Ok(system)
    }
}

/// Default number of rotation updates after the first solve.
pub const DEFAULT_ROTATION_ITERATIONS: usize = 4;

/// Plain Laplacian editing of one mesh (eq. 4) with the iterative rotation update (paper ref. 41).
#[derive(Debug, Clone)]
pub struct LaplacianEditor {
    triangles: Vec<[u32; 3]>,
    gradients: TriangleGradients,
    rest_frames: Vec<DMat3>,
    rest_coordinate_gradients: Vec<DMat3>,
    delta: Vec<DVec3>,
    system: ConstrainedSystem,
    /// Rotation updates after the first solve (0: the purely linear eq. 4).
    pub rotation_iterations: usize,
}

impl LaplacianEditor {
    /// Factors the system of mesh `rest` for one constraint set.
    pub fn new(rest: &[DVec3], triangles: &[[u32; 3]], constraints: &Constraints) -> Result<Self, EditError> {
        Self::new_shared(
            rest,
            triangles,
            constraints,
            &mut SharedAnalysis::new(triangles, rest.len()),
        )
    }

    /// As [`new`](Self::new), reusing the analysis of other frames of the same topology.
    pub fn new_shared(
        rest: &[DVec3],
        triangles: &[[u32; 3]],
        constraints: &Constraints,
        analysis: &mut SharedAnalysis,
    ) -> Result<Self, EditError> {
        let gradients = TriangleGradients::new(rest, triangles);
        let lap = analysis.laplacian(&gradients);
        let delta = laplacian::differential_coordinates(&lap, rest);
        let system = analysis.system(lap, constraints, SystemKind::Biharmonic)?;
        let rest_frames = triangle_frames(rest, triangles);
        let rest_coordinate_gradients = triangles
            .iter()
            .enumerate()
            .map(|(j, t)| gradients.coordinate_gradients(j, t.map(|v| rest[v as usize])))
            .collect();
        Ok(Self {
            triangles: triangles.to_vec(),
            gradients,
            rest_frames,
            rest_coordinate_gradients,
            delta,
            system,
            rotation_iterations: DEFAULT_ROTATION_ITERATIONS,
        })
    }

    /// The factored system (shared with propagation and benchmarks).
    pub fn system(&self) -> &ConstrainedSystem {
        &self.system
    }

    /// Deforms the rest mesh so the constrained vertices move toward `targets` (one per
    /// constrained vertex, in the order of [`Constraints::vertices`]).
    pub fn solve(&self, targets: &[DVec3]) -> Result<Vec<DVec3>, EditError> {
        let mut x = self.system.solve(&self.delta, targets)?;
        for _ in 0..self.rotation_iterations {
            // Keep each triangle's rotation relative to the rest mesh, drop its stretch, and ask
            // for the rotated rest gradients.
            let frames = triangle_frames(&x, &self.triangles);
            let rotated: Vec<DMat3> = (0..self.triangles.len())
                .map(|j| {
                    let t = polar::deformation_gradient(&self.rest_frames[j], &frames[j]);
                    let (r, _) = polar::polar_decomposition(&t);
                    self.rest_coordinate_gradients[j] * r.transpose()
                })
                .collect();
            let delta = self.gradients.divergence(&self.triangles, &rotated, x.len());
            x = self.system.solve(&delta, targets)?;
        }
        Ok(x)
    }
}

/// `triangle_frame` of every triangle.
pub fn triangle_frames(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<DMat3> {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| positions[v as usize]);
            laplacian::triangle_frame(a, b, c)
        })
        .collect()
}

impl From<EditError> for crate::error::Error {
    fn from(e: EditError) -> crate::error::Error {
        crate::error::Error::wrap(crate::error::ErrorKind::Solve, e)
    }
}
