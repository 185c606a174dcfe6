//! A pose-space corrective learned from the captured clips: the pose-dependent shape linear
//! blend skinning lacks (bulges where limbs fold, no collapse at knees and elbows).
//!
//! **An addition to the paper.** Section V-A drives the learned space (eq. 7) toward skinning
//! positions of the constraint vertices only; where skinning itself is wrong (around the joints)
//! eq. 7 has little to go on. Here, as SMPL's pose blend shapes do (Loper et al. 2015, eq. 3-4),
//! the residual of every captured frame against skinning of that frame's skeleton pose is
//! expressed in the rest pose and fitted, per vertex, as a linear function of the rotations of
//! the joints that move the vertex:
//!
//! `v(pose) = LBS(v_rest + sum_k B_k vec(R_k - I))`
//!
//! with `R_k` the local rotation (relative to the parent) of joint k, k over the vertex's
//! influencing bones and their children (the bend at either end of each bone). `B` is solved by
//! ridge least squares over all captured frames, regularised toward zero, so a pose far from the
//! captures gets a damped correction rather than a wild one; at the rest pose the correction is
//! zero. Since skinning is linear in the rest point, `LBS(v_rest + d) = LBS(v_rest) + M d` with
//! `M = sum_j w_j R_j`, so a residual `r` unposes exactly as `M^-1 r`.
//!
//! The captured clips are surfaces, not skeleton poses; [`fit_pose`] estimates each frame's pose
//! from the surface (per bone, the rigid fit of the vertices that bone dominates).

use glam::{DMat3, DQuat, DVec3};

use crate::geometry::polar::closest_rotation;
use crate::rig::{Pose, Rig};

/// Default ridge weight (relative to the mean squared feature): chosen by leaving one captured
/// clip out and measuring the others' fit to it (`examples/skeleton_sweep.rs`), never on the
/// MoCap clips that are judged.
pub const DEFAULT_RIDGE: f64 = 0.01;

/// Errors of learning the corrective.
#[derive(Debug, thiserror::Error)]
pub enum CorrectiveError {
    #[error("no captured frames to learn the pose corrective from")]
    NoExamples,
    #[error("captured frame {frame} has {found} vertices, the rig {expected}")]
    VertexCount {
        frame: usize,
        found: usize,
        expected: usize,
    },
    #[error("ridge weight {0} must be positive and finite")]
    Ridge(f64),
}

/// The learned corrective of one rig.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseCorrective {
    /// Per vertex, the joints whose local rotations it reads.
    joints: Vec<Vec<u16>>,
    /// Per vertex, `9 * joints.len()` rows of 3 (the rest-pose offset per feature), row-major.
    coefficients: Vec<Vec<f64>>,
    /// The ridge weight it was learned with.
    pub ridge: f64,
    /// Frames learned from.
    pub example_count: usize,
}

/// The joints that move vertex `v`: its influencing bones and their children.
fn feature_joints(rig: &Rig, v: usize) -> Vec<u16> {
    let mut joints: Vec<u16> = Vec::new();
    for &(j, w) in &rig.weights.influences[v] {
        if w <= 0.0 {
            continue;
        }
        joints.push(j as u16);
        for (c, joint) in rig.skeleton.joints.iter().enumerate() {
            if joint.parent == Some(j as usize) {
                joints.push(c as u16);
            }
        }
    }
    joints.sort_unstable();
    joints.dedup();
    joints
}

/// `vec(R_k - I)` of every joint's local rotation, 9 values per joint. The root's heading (its
/// twist about +Y) is left out: the shape does not depend on where the character faces, and
/// captured clips may be stored in world space.
fn pose_features(rig: &Rig, pose: &Pose) -> Vec<[f64; 9]> {
    rig.skeleton
        .local_rotations(pose)
        .iter()
        .zip(&rig.skeleton.joints)
        .map(|(&q, joint)| {
            let q = if joint.parent.is_none() { without_heading(q) } else { q };
            let m = DMat3::from_quat(q) - DMat3::IDENTITY;
            m.to_cols_array()
        })
        .collect()
}

/// `q` without its twist about the world's +Y (swing-twist decomposition, `q = twist * swing`).
fn without_heading(q: DQuat) -> DQuat {
    let twist = DQuat::from_xyzw(0.0, q.y, 0.0, q.w);
    if twist.length_squared() < 1e-12 {
        return q;
    }
    (twist.normalize().inverse() * q).normalize()
}

/// Per vertex, `sum_j w_j R_j`: how skinning maps a rest-pose offset of the vertex.
fn blended_rotations(rig: &Rig, pose: &Pose) -> Vec<DMat3> {
    // Each joint's matrix once, not once per vertex it skins.
    let joints: Vec<DMat3> = pose.rotations.iter().map(|&q| DMat3::from_quat(q)).collect();
    rig.weights
        .influences
        .iter()
        .map(|inf| {
            inf.iter()
                .filter(|e| e.1 != 0.0)
                .fold(DMat3::ZERO, |m, &(j, w)| m + joints[j as usize] * w)
        })
        .collect()
}

impl PoseCorrective {
    /// Learns the corrective from captured frames (root-relative, the rig's vertex order) and
    /// the skeleton pose of each (same space), with ridge weight `ridge`.
    pub fn learn<'e>(
        rig: &Rig,
        examples: impl IntoIterator<Item = (&'e [[f32; 3]], Pose)>,
        ridge: f64,
    ) -> Result<Self, CorrectiveError> {
        if !(ridge > 0.0 && ridge.is_finite()) {
            return Err(CorrectiveError::Ridge(ridge));
        }
        let n = rig.reference.len();
        let joints: Vec<Vec<u16>> = (0..n).map(|v| feature_joints(rig, v)).collect();
        // Vertices reading the same joints share their normal matrix.
        let mut groups: Vec<Vec<u16>> = Vec::new();
        let group_of: Vec<usize> = joints
            .iter()
            .map(|js| match groups.iter().position(|g| g == js) {
                Some(g) => g,
                None => {
                    groups.push(js.clone());
                    groups.len() - 1
                }
            })
            .collect();
        let mut normal: Vec<Vec<f64>> = groups.iter().map(|g| vec![0.0; (9 * g.len()).pow(2)]).collect();
        let mut rhs: Vec<Vec<f64>> = joints.iter().map(|g| vec![0.0; 9 * g.len() * 3]).collect();
        let mut count = 0usize;
        let mut gathered = Vec::new();
        for (frame, (positions, pose)) in examples.into_iter().enumerate() {
            if positions.len() != n {
                return Err(CorrectiveError::VertexCount {
                    frame,
                    found: positions.len(),
                    expected: n,
                });
            }
            count += 1;
            let features = pose_features(rig, &pose);
            let skinned = rig.skin(&pose);
            let blended = blended_rotations(rig, &pose);
            for (g, group) in groups.iter().enumerate() {
                gather(&features, group, &mut gathered);
                let m = gathered.len();
                let a = &mut normal[g];
                for r in 0..m {
                    for c in 0..m {
                        a[r * m + c] += gathered[r] * gathered[c];
                    }
                }
            }
            for v in 0..n {
                let p = positions[v];
                let residual = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) - skinned[v];
                let m = blended[v];
                // A vertex whose bones cancel (a twist of 180 degrees) has no usable rest offset.
                if m.determinant().abs() < 1e-6 {
                    continue;
                }
                let d = m.inverse() * residual;
                gather(&features, &joints[v], &mut gathered);
                let b = &mut rhs[v];
                for (r, f) in gathered.iter().enumerate() {
                    b[3 * r] += f * d.x;
                    b[3 * r + 1] += f * d.y;
                    b[3 * r + 2] += f * d.z;
                }
            }
        }
        if count == 0 {
            return Err(CorrectiveError::NoExamples);
        }
        // (F^T F / N + ridge * s I) B = F^T D / N, with s the mean squared feature of the group
        // so the ridge does not depend on the example count or on how far the joints turn.
        let factors: Vec<Vec<f64>> = normal
            .iter_mut()
            .map(|a| {
                let m = (a.len() as f64).sqrt() as usize;
                let scale = (0..m).map(|i| a[i * m + i]).sum::<f64>() / (m as f64 * count as f64);
                for x in a.iter_mut() {
                    *x /= count as f64;
                }
                for i in 0..m {
                    a[i * m + i] += ridge * scale.max(1e-12);
                }
                cholesky(a, m);
                a.clone()
            })
            .collect();
        let coefficients = rhs
            .into_iter()
            .enumerate()
            .map(|(v, mut b)| {
                for x in b.iter_mut() {
                    *x /= count as f64;
                }
                let f = &factors[group_of[v]];
                let m = 9 * joints[v].len();
                cholesky_solve(f, m, &mut b, 3);
                b
            })
            .collect();
        Ok(PoseCorrective {
            joints,
            coefficients,
            ridge,
            example_count: count,
        })
    }

    /// The rest-pose offsets of every vertex in `pose`.
    pub fn offsets(&self, rig: &Rig, pose: &Pose) -> Vec<DVec3> {
        let features = pose_features(rig, pose);
        self.joints
            .iter()
            .zip(&self.coefficients)
            .map(|(js, c)| {
                // The features of the vertex's joints in order (what `gather` lays out), each
                // with its three coefficients.
                let gathered = js.iter().flat_map(|&j| features[j as usize]);
                gathered
                    .zip(c.chunks_exact(3))
                    .fold(DVec3::ZERO, |d, (f, c)| d + DVec3::new(c[0], c[1], c[2]) * f)
            })
            .collect()
    }

    /// Corrected skinning: `LBS(v_rest + d(pose))`.
    pub fn skin(&self, rig: &Rig, pose: &Pose) -> Vec<DVec3> {
        let skinned = rig.skin(pose);
        let blended = blended_rotations(rig, pose);
        skinned
            .iter()
            .zip(&blended)
            .zip(self.offsets(rig, pose))
            .map(|((s, m), d)| *s + *m * d)
            .collect()
    }
}

fn gather(features: &[[f64; 9]], joints: &[u16], out: &mut Vec<f64>) {
    out.clear();
    for &j in joints {
        out.extend_from_slice(&features[j as usize]);
    }
}

/// In-place dense Cholesky of the symmetric positive definite `m x m` matrix `a` (row-major;
/// the lower triangle holds L afterwards).
fn cholesky(a: &mut [f64], m: usize) {
    for j in 0..m {
        let mut d = a[j * m + j];
        for k in 0..j {
            d -= a[j * m + k] * a[j * m + k];
        }
        let d = d.max(1e-300).sqrt();
        a[j * m + j] = d;
        for i in j + 1..m {
            let mut s = a[i * m + j];
            for k in 0..j {
                s -= a[i * m + k] * a[j * m + k];
            }
            a[i * m + j] = s / d;
        }
    }
}

/// Solves `L L^T x = b` for `columns` right-hand sides stored row-major in `b`.
fn cholesky_solve(l: &[f64], m: usize, b: &mut [f64], columns: usize) {
    for c in 0..columns {
        for i in 0..m {
            let mut s = b[i * columns + c];
            for k in 0..i {
                s -= l[i * m + k] * b[k * columns + c];
            }
            b[i * columns + c] = s / l[i * m + i];
        }
        for i in (0..m).rev() {
            let mut s = b[i * columns + c];
            for k in i + 1..m {
                s -= l[k * m + i] * b[k * columns + c];
            }
            b[i * columns + c] = s / l[i * m + i];
        }
    }
}

/// Estimates the skeleton pose of a captured frame (root-relative, the rig's vertex order) from
/// its surface: per bone, the rigid motion (least-squares rotation of centred points, then the
/// translation) that best maps the rest positions of the vertices it dominates onto the frame's
/// (weight at least 0.9 and along the middle 60% of the bone, else weight at least 0.8); a bone
/// dominating fewer than 4 vertices follows its parent.
pub fn fit_pose(rig: &Rig, positions: &[[f32; 3]]) -> Pose {
    let s = &rig.skeleton;
    let mut rotations: Vec<DQuat> = Vec::with_capacity(s.len());
    let mut joint_positions: Vec<DVec3> = Vec::with_capacity(s.len());
    for (j, joint) in s.joints.iter().enumerate() {
        // Mid-bone vertices first (where skinning is rigid and the pose-dependent shape least),
        // else any the bone dominates.
        let axis = joint.tail - joint.rest;
        let along = |v: usize| (rig.reference[v] - joint.rest).dot(axis) / axis.length_squared().max(1e-12);
        let mut chosen: Vec<usize> = (0..rig.reference.len())
            .filter(|&v| rig.weights.weight(v, j) >= 0.9 && (0.2..=0.8).contains(&along(v)))
            .collect();
        if chosen.len() < 4 {
            chosen = (0..rig.reference.len())
                .filter(|&v| rig.weights.weight(v, j) >= 0.8)
                .collect();
        }
        let members: Vec<(DVec3, DVec3)> = chosen
            .into_iter()
            .map(|v| {
                let p = positions[v];
                (rig.reference[v], DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
            })
            .collect();
        if members.len() >= 4 {
            let k = members.len() as f64;
            let rest_c = members.iter().map(|m| m.0).sum::<DVec3>() / k;
            let posed_c = members.iter().map(|m| m.1).sum::<DVec3>() / k;
            let cov = members.iter().fold(DMat3::ZERO, |acc, (r, p)| {
                let (a, b) = (*p - posed_c, *r - rest_c);
                acc + DMat3::from_cols(a * b.x, a * b.y, a * b.z)
            });
            let q = closest_rotation(&cov);
            rotations.push(q);
            joint_positions.push(posed_c + q * (joint.rest - rest_c));
        } else {
            match joint.parent {
                Some(p) => {
                    let q = rotations[p];
                    rotations.push(q);
                    joint_positions.push(joint_positions[p] + q * s.rest_offset(j));
                }
                None => {
                    rotations.push(DQuat::IDENTITY);
                    joint_positions.push(joint.rest);
                }
            }
        }
    }
    Pose {
        rotations,
        positions: joint_positions,
    }
}
