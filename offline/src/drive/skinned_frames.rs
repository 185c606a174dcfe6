//! Eq. 7 in the local-frame learned space ([`super::local_basis`]) with the frames that linear
//! blend skinning itself gives each vertex: `A_i = sum_j w_ij R_j`, the linear part of the
//! skinning transform (paper section V-A, steps 4 and 5).
//!
//! The per-vertex ring rotations of [`super::local_basis`] change the Woodbury terms every frame
//! (3l solves with the sparse factor per frame). Skinning's frames are linear in the bones'
//! rotations, so those solves can be made once per clip instead: with `E_f = A E'` (the space in
//! the frame's local frames), `S^-1 L E_f` has, in coordinate block a, the columns
//! `sum_{j,b} R_j[a][b] W_{jbk}` with `W_{jbk} = S^-1 L (w_j o E'^b_k)` (bone j's weights times
//! block b of basis vector k), which are solved once. Per frame that leaves dense products
//! (n x 3J times 3J x 3 per basis vector) and one solve with three right-hand sides.
//!
//! `A_i` is a blend of rotations, not a rotation, so `E_f`'s columns are not orthonormal; eq. 7's
//! exact solution then reads, with `U = L E_f`, `G = E_f^T E_f`, `S = L^2 + Wc^2`:
//! `(S - U G^-1 U^T) X = L P delta_bar_f + Wc^2 Xc`, `P = I - E_f G^-1 E_f^T`, solved by Woodbury
//! with the capacitance `G - U^T S^-1 U`.

use faer::linalg::matmul::matmul;
use faer::linalg::solvers::Solve;
use faer::{Accum, Mat, MatMut, MatRef, Par, Side};
use glam::{DMat3, DVec3};

use super::local_basis::LocalFrameBasis;
use crate::edit::laplacian_edit::{ConstrainedSystem, Constraints, EditError, SystemKind};
use crate::geometry::laplacian::{self, SparseMatrix};
use crate::rig::skeleton::Pose;
use crate::rig::Rig;

/// A factored skeleton-driven solver for one rig, space and constraint set, with the per-bone
/// solves made.
pub struct SkinnedFrameSolver {
    system: ConstrainedSystem,
    /// Rotation-free mean coordinates `delta_bar'` (stacked 3n) and basis `E'` (l x 3n).
    mean: Vec<f64>,
    vectors: Vec<f64>,
    components: usize,
    /// The bones that skin any vertex.
    bones: Vec<usize>,
    /// Per vertex: (index into `bones`, weight).
    influences: Vec<Vec<(usize, f64)>>,
    /// `W`, n x (l 3J) column-major, column `(k 3J + 3 j + b)`.
    solved: Vec<f64>,
}

impl SkinnedFrameSolver {
    /// Factors `L^2 + Wc^2` of the rig's reference mesh and makes the 3Jl per-bone solves.
    pub fn new(rig: &Rig, space: &LocalFrameBasis, constraints: &Constraints) -> Result<Self, EditError> {
        let n = rig.reference.len();
        let lap: SparseMatrix = laplacian::laplacian(&rig.reference, &rig.triangles);
        let system = ConstrainedSystem::new(lap, constraints, SystemKind::Biharmonic)?;
        let l = space.basis.len();
        let mut bones: Vec<usize> = Vec::new();
        let mut influences = Vec::with_capacity(n);
        for inf in &rig.weights.influences {
            let mut v = Vec::new();
            for &(j, w) in inf {
                if w != 0.0 {
                    let j = j as usize;
                    let at = match bones.iter().position(|&b| b == j) {
                        Some(at) => at,
                        None => {
                            bones.push(j);
                            bones.len() - 1
                        }
                    };
                    v.push((at, w));
                }
            }
            influences.push(v);
        }
        let nb = bones.len();
        // Columns w_j o E'^b_k, then L, then S^-1.
        let columns = l * 3 * nb;
        let mut masked = vec![0.0; n * columns];
        for k in 0..l {
            let e = &space.basis.vectors[k * 3 * n..(k + 1) * 3 * n];
            for (i, inf) in influences.iter().enumerate() {
                for &(j, w) in inf {
                    for b in 0..3 {
                        masked[(k * 3 * nb + 3 * j + b) * n + i] = w * e[b * n + i];
                    }
                }
            }
        }
        let mut solved = vec![0.0; n * columns];
        if columns > 0 {
            let src = MatRef::from_column_major_slice(&masked, n, columns);
            let dst = MatMut::from_column_major_slice_mut(&mut solved, n, columns);
            faer::sparse::linalg::matmul::sparse_dense_matmul(
                dst,
                Accum::Replace,
                system.laplacian.as_ref(),
                src,
                1.0,
                Par::Seq,
            );
            system.solve_in_place(&mut solved, columns);
        }
        Ok(SkinnedFrameSolver {
            system,
            mean: space.basis.mean.clone(),
            vectors: space.basis.vectors.clone(),
            components: l,
            bones,
            influences,
            solved,
        })
    }

    /// The deformed reference mesh in `pose`, constrained vertices at `targets` (in the order
    /// of the constraints the solver was made with).
    pub fn solve(&self, pose: &Pose, targets: &[DVec3]) -> Result<Vec<DVec3>, EditError> {
        let constraints = &self.system.constraints;
        if targets.len() != constraints.len() {
            return Err(EditError::TargetCount {
                expected: constraints.len(),
                found: targets.len(),
            });
        }
        let n = self.system.vertex_count();
        let (l, nb, dim) = (self.components, self.bones.len(), 3 * n);
        let rotations: Vec<DMat3> = self
            .bones
            .iter()
            .map(|&j| DMat3::from_quat(pose.rotations[j]))
            .collect();
        // Skinning's linear part per vertex.
        let frames: Vec<DMat3> = self
            .influences
            .iter()
            .map(|inf| inf.iter().fold(DMat3::ZERO, |a, &(j, w)| a + rotations[j] * w))
            .collect();
        let turn = |stacked: &[f64], out: &mut [f64]| {
            for (i, a) in frames.iter().enumerate() {
                let p = *a * DVec3::new(stacked[i], stacked[n + i], stacked[2 * n + i]);
                out[i] = p.x;
                out[n + i] = p.y;
                out[2 * n + i] = p.z;
            }
        };
        // E_f (3n x l) and delta_bar_f.
        let mut e = vec![0.0; dim * l];
        for k in 0..l {
            turn(&self.vectors[k * dim..(k + 1) * dim], &mut e[k * dim..(k + 1) * dim]);
        }
        let mut mean = vec![0.0; dim];
        turn(&self.mean, &mut mean);
        // Z = S^-1 L E_f from the per-bone solves: per k, W_k (n x 3J) times M (3J x 3),
        // M[(j, b), a] = R_j[a][b].
        let m = Mat::<f64>::from_fn(3 * nb, 3, |r, a| rotations[r / 3].col(r % 3)[a]);
        let mut z = vec![0.0; dim * l];
        for k in 0..l {
            let w = MatRef::from_column_major_slice(&self.solved[k * 3 * nb * n..(k + 1) * 3 * nb * n], n, 3 * nb);
            let dst = MatMut::from_column_major_slice_mut(&mut z[k * dim..(k + 1) * dim], n, 3);
            matmul(dst, Accum::Replace, w, m.as_ref(), 1.0, Par::Seq);
        }
        // U = L E_f.
        let mut u = vec![0.0; dim * l];
        if l > 0 {
            let src = MatRef::from_column_major_slice(&e, n, 3 * l);
            let dst = MatMut::from_column_major_slice_mut(&mut u, n, 3 * l);
            faer::sparse::linalg::matmul::sparse_dense_matmul(
                dst,
                Accum::Replace,
                self.system.laplacian.as_ref(),
                src,
                1.0,
                Par::Seq,
            );
        }
        let em = MatRef::from_column_major_slice(&e, dim, l);
        let um = MatRef::from_column_major_slice(&u, dim, l);
        let zm = MatRef::from_column_major_slice(&z, dim, l);
        // G = E_f^T E_f; P delta_bar_f = delta_bar_f - E_f G^-1 E_f^T delta_bar_f.
        let mut g = Mat::<f64>::zeros(l, l);
        matmul(g.as_mut(), Accum::Replace, em.transpose(), em, 1.0, Par::Seq);
        let g_factor = g
            .llt(Side::Lower)
            .map_err(|err| EditError::Singular(format!("the turned space: {err:?}")))?;
        let mut coefficients = Mat::<f64>::zeros(l, 1);
        matmul(
            coefficients.as_mut(),
            Accum::Replace,
            em.transpose(),
            MatRef::from_column_major_slice(&mean, dim, 1),
            1.0,
            Par::Seq,
        );
        g_factor.solve_in_place(coefficients.as_mut());
        matmul(
            MatMut::from_column_major_slice_mut(&mut mean, dim, 1),
            Accum::Add,
            em,
            coefficients.as_ref(),
            -1.0,
            Par::Seq,
        );
        // Capacitance G - U^T Z.
        let mut c = g.clone();
        matmul(c.as_mut(), Accum::Add, um.transpose(), zm, -1.0, Par::Seq);
        let capacitance = c
            .llt(Side::Lower)
            .map_err(|err| EditError::Singular(format!("capacitance: {err:?}")))?;
        // Right-hand side L P delta_bar_f + Wc^2 Xc; y = S^-1 rhs; x = y + Z C^-1 U^T y.
        let mut y = Vec::with_capacity(dim);
        for c in 0..3 {
            y.extend(laplacian::apply(&self.system.laplacian, &mean[c * n..(c + 1) * n]));
        }
        for ((&v, &w), t) in constraints.vertices.iter().zip(&constraints.weights).zip(targets) {
            let w2 = w * w;
            y[v] += w2 * t.x;
            y[n + v] += w2 * t.y;
            y[2 * n + v] += w2 * t.z;
        }
        self.system.solve_in_place(&mut y, 3);
        if l > 0 {
            let mut r = Mat::<f64>::zeros(l, 1);
            matmul(
                r.as_mut(),
                Accum::Replace,
                um.transpose(),
                MatRef::from_column_major_slice(&y, dim, 1),
                1.0,
                Par::Seq,
            );
            capacitance.solve_in_place(r.as_mut());
            matmul(
                MatMut::from_column_major_slice_mut(&mut y, dim, 1),
                Accum::Add,
                zm,
                r.as_ref(),
                1.0,
                Par::Seq,
            );
        }
        Ok((0..n).map(|i| DVec3::new(y[i], y[n + i], y[2 * n + i])).collect())
    }
}
