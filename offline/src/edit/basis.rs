//! The learned deformation space of a character relative to one reference frame (paper section III-B,
//! eq. 5-6).
//!
//! With `L_i` the Laplacian of reference frame i, every example frame f contributes the row
//! `[L_i x_f; L_i y_f; L_i z_f]` (3n) to the data matrix M. After centring, the leading right
//! singular vectors of M holding a fraction of the variance (default 0.95) form E (3n x l), and
//! `delta(r) = delta_bar + E r`. The examples are few (F frames, F << 3n), so the basis comes
//! from the eigenvectors U of the F x F Gram matrix `M_c M_c^T`: `E = M_c^T U D^-1`.
//!
//! Bases are built lazily, only for frames that are edited, and cached ([`BasisCache`]).

use std::collections::HashMap;
use std::sync::Arc;

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par, Side};
use glam::DVec3;

use crate::character::Character;
use crate::geometry::laplacian::{self, SparseMatrix};

/// Default fraction of the example variance the basis keeps (the paper's 95%).
pub const DEFAULT_VARIANCE: f64 = 0.95;

/// A learned space of differential coordinates, `delta_bar + E r`, relative to one reference
/// frame. Vectors are "stacked": entry `c * n + v` is coordinate c of vertex v.
#[derive(Debug, Clone)]
pub struct LearnedBasis {
    vertex_count: usize,
    /// The mean differential coordinates `delta_bar` (3n).
    pub mean: Vec<f64>,
    /// E, 3n x l, column-major and contiguous: column k is `vectors[k * 3n..(k + 1) * 3n]`.
    /// The columns are orthonormal.
    pub vectors: Vec<f64>,
    /// Singular values of the centred data matrix for the kept components, largest first
    /// (empty for a basis read back from a pack, which does not store them).
    pub singular_values: Vec<f64>,
    /// Fraction of the total variance the kept components hold.
    pub kept_variance: f64,
    /// How many example frames the basis was learned from (0 when read from a pack).
    pub example_count: usize,
}

/// Errors while learning a basis.
#[derive(Debug, thiserror::Error)]
pub enum BasisError {
    #[error("no example frames to learn a deformation space from")]
    NoExamples,
    #[error("example frame {frame} has {found} vertices, the reference has {expected}")]
    VertexCount {
        frame: usize,
        found: usize,
        expected: usize,
    },
    #[error("variance fraction {0} is not in (0, 1]")]
    Variance(f64),
    #[error("eigen-decomposition of the Gram matrix failed: {0}")]
    Eigen(String),
}

impl LearnedBasis {
    /// Learns the space of `examples` relative to `reference`, keeping `variance` of it.
    pub fn learn<'a>(
        reference: &[DVec3],
        triangles: &[[u32; 3]],
        examples: impl IntoIterator<Item = &'a [[f32; 3]]>,
        variance: f64,
    ) -> Result<Self, BasisError> {
        let lap = laplacian::laplacian(reference, triangles);
        Self::learn_with_laplacian(&lap, examples, variance)
    }

    /// As [`learn`](Self::learn), with the reference frame's Laplacian already built.
    pub fn learn_with_laplacian<'a>(
        lap: &SparseMatrix,
        examples: impl IntoIterator<Item = &'a [[f32; 3]]>,
        variance: f64,
    ) -> Result<Self, BasisError> {
        Self::learn_mapped(lap, examples, variance, |_, delta| delta)
    }

    /// As [`learn_with_laplacian`](Self::learn_with_laplacian), with each example's differential
    /// coordinates passed through `map(positions, coordinates)` before they are learned (e.g.
    /// turned into per-vertex local frames, as the skeleton-driven space is).
    pub fn learn_mapped<'a>(
        lap: &SparseMatrix,
        examples: impl IntoIterator<Item = &'a [[f32; 3]]>,
        variance: f64,
        mut map: impl FnMut(&[DVec3], Vec<DVec3>) -> Vec<DVec3>,
    ) -> Result<Self, BasisError> {
        if !(variance > 0.0 && variance <= 1.0) {
            return Err(BasisError::Variance(variance));
        }
        let n = lap.nrows();
        // Rows of M: the differential coordinates of every example w.r.t. the reference.
        let mut rows: Vec<Vec<f64>> = Vec::new();
        for (f, frame) in examples.into_iter().enumerate() {
            if frame.len() != n {
                return Err(BasisError::VertexCount {
                    frame: f,
                    found: frame.len(),
                    expected: n,
                });
            }
            let positions = laplacian::to_dvec3(frame);
            let delta = laplacian::differential_coordinates(lap, &positions);
            rows.push(stack(&map(&positions, delta)));
        }
        Self::from_coordinates(n, rows, variance)
    }

    /// The space of given stacked differential coordinates (one 3n row per example), keeping
    /// `variance` of it.
    pub fn from_coordinates(n: usize, rows: Vec<Vec<f64>>, variance: f64) -> Result<Self, BasisError> {
        if !(variance > 0.0 && variance <= 1.0) {
            return Err(BasisError::Variance(variance));
        }
        let dim = 3 * n;
        if let Some((frame, row)) = rows.iter().enumerate().find(|(_, r)| r.len() != dim) {
            return Err(BasisError::VertexCount {
                frame,
                found: row.len() / 3,
                expected: n,
            });
        }
        let frames = rows.len();
        if frames == 0 {
            return Err(BasisError::NoExamples);
        }
        let mut mean = vec![0.0; dim];
        for row in &rows {
            for (m, x) in mean.iter_mut().zip(row) {
                *m += x;
            }
        }
        mean.iter_mut().for_each(|m| *m /= frames as f64);
        let centred = Mat::<f64>::from_fn(frames, dim, |f, i| rows[f][i] - mean[i]);
        drop(rows);

        let par = Par::Seq;
        let mut gram = Mat::<f64>::zeros(frames, frames);
        matmul(
            gram.as_mut(),
            Accum::Replace,
            centred.as_ref(),
            centred.transpose(),
            1.0,
            par,
        );
        let eigen = gram
            .self_adjoint_eigen(Side::Lower)
            .map_err(|e| BasisError::Eigen(format!("{e:?}")))?;
        // Eigenvalues ascend; walk them from the largest.
        let values: Vec<f64> = (0..frames)
            .rev()
            .map(|k| eigen.S().column_vector()[k].max(0.0))
            .collect();
        let total: f64 = values.iter().sum();
        let largest = values.first().copied().unwrap_or(0.0);
        let mut kept = 0;
        let mut held = 0.0;
        if total > 0.0 {
            while kept < frames && held < variance * total * (1.0 - 1e-12) {
                // Components at rounding level carry no shape; stop before dividing by them.
                if values[kept] <= largest * 1e-12 {
                    break;
                }
                held += values[kept];
                kept += 1;
            }
        }
        // E = M_c^T U D^-1 for the kept components.
        let u = eigen.U();
        let scaled = Mat::<f64>::from_fn(frames, kept, |f, k| u[(f, frames - 1 - k)] / values[k].sqrt());
        let mut vectors = vec![0.0; dim * kept];
        if kept > 0 {
            let e = MatMut::from_column_major_slice_mut(&mut vectors, dim, kept);
            matmul(e, Accum::Replace, centred.transpose(), scaled.as_ref(), 1.0, par);
        }
        Ok(Self {
            vertex_count: n,
            mean,
            vectors,
            singular_values: values[..kept].iter().map(|v| v.sqrt()).collect(),
            kept_variance: if total > 0.0 { held / total } else { 1.0 },
            example_count: frames,
        })
    }

    /// A basis from stored parts (`vectors` orthonormal, 3n x l column-major).
    pub fn from_parts(vertex_count: usize, mean: Vec<f64>, vectors: Vec<f64>, kept_variance: f64) -> Self {
        assert_eq!(mean.len(), 3 * vertex_count, "mean must have 3n values");
        assert_eq!(vectors.len() % mean.len().max(1), 0, "components must be 3n long");
        Self {
            vertex_count,
            mean,
            vectors,
            singular_values: Vec::new(),
            kept_variance,
            example_count: 0,
        }
    }

    /// Number of vertices of the meshes the basis describes.
    pub fn vertex_count(&self) -> usize {
        self.vertex_count
    }

    /// Number of kept components l.
    pub fn len(&self) -> usize {
        self.vectors.len() / (3 * self.vertex_count).max(1)
    }

    /// Whether no component was kept (all examples have the same differential coordinates).
    pub fn is_empty(&self) -> bool {
        self.vectors.is_empty()
    }

    /// E as a 3n x l matrix view.
    pub fn matrix(&self) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(&self.vectors, 3 * self.vertex_count, self.len())
    }

    /// Projects stacked differential coordinates onto the space: `delta_bar + E E^T (d - delta_bar)`.
    pub fn project(&self, delta: &[f64]) -> Vec<f64> {
        let dim = 3 * self.vertex_count;
        let mut out = self.mean.clone();
        for k in 0..self.len() {
            let e = &self.vectors[k * dim..(k + 1) * dim];
            let r: f64 = e
                .iter()
                .zip(delta.iter().zip(&self.mean))
                .map(|(e, (d, m))| e * (d - m))
                .sum();
            out.iter_mut().zip(e).for_each(|(o, e)| *o += r * e);
        }
        out
    }
}

/// Stacks per-vertex vectors into `[x; y; z]` (3n).
pub fn stack(points: &[DVec3]) -> Vec<f64> {
    let n = points.len();
    let mut out = vec![0.0; 3 * n];
    for (v, p) in points.iter().enumerate() {
        out[v] = p.x;
        out[n + v] = p.y;
        out[2 * n + v] = p.z;
    }
    out
}

/// Inverse of [`stack`].
pub fn unstack(stacked: &[f64]) -> Vec<DVec3> {
    let n = stacked.len() / 3;
    (0..n)
        .map(|v| DVec3::new(stacked[v], stacked[n + v], stacked[2 * n + v]))
        .collect()
}

/// Lazily built bases of one character, one per reference frame, learned from all the frames
/// of all its sequences.
#[derive(Debug)]
pub struct BasisCache {
    variance: f64,
    bases: HashMap<(usize, usize), Arc<LearnedBasis>>,
}

impl BasisCache {
    /// An empty cache whose bases keep `variance` of the example variance.
    pub fn new(variance: f64) -> Self {
        Self {
            variance,
            bases: HashMap::new(),
        }
    }

    /// The variance fraction the bases keep.
    pub fn variance(&self) -> f64 {
        self.variance
    }

    /// The basis with frame `frame` of sequence `sequence` as reference, learning it on first use.
    pub fn get(
        &mut self,
        character: &Character,
        sequence: usize,
        frame: usize,
    ) -> Result<Arc<LearnedBasis>, BasisError> {
        if let Some(b) = self.bases.get(&(sequence, frame)) {
            return Ok(b.clone());
        }
        let reference = laplacian::to_dvec3(&character.sequences[sequence].frames[frame]);
        let examples = character
            .sequences
            .iter()
            .flat_map(|s| s.frames.iter().map(|f| f.as_slice()));
        let basis = Arc::new(LearnedBasis::learn(
            &reference,
            &character.triangles,
            examples,
            self.variance,
        )?);
        self.bases.insert((sequence, frame), basis.clone());
        Ok(basis)
    }

    /// Stores a basis built elsewhere (for example read back from a pack).
    pub fn insert(&mut self, sequence: usize, frame: usize, basis: Arc<LearnedBasis>) {
        self.bases.insert((sequence, frame), basis);
    }

    /// The bases built so far, keyed by (sequence, frame).
    pub fn iter(&self) -> impl Iterator<Item = (&(usize, usize), &Arc<LearnedBasis>)> {
        self.bases.iter()
    }
}
