//! Smooth skinning weights by bone-heat diffusion (Baran and Popovic 2007), and linear blend
//! skinning with them.
//!
//! Each bone heats the vertices it is nearest to; the heat diffuses over the surface through the
//! cotangent Laplacian: `(L + A H) w_b = A H p_b`, where `L` is the cotangent stiffness matrix,
//! `A` the lumped vertex areas, `H` the heat `1/d^2` from the nearest bone at distance `d`, and
//! `p_b` marks the vertices whose nearest bone is `b`. The weights of all bones sum to one by
//! construction; we keep the four largest per vertex and renormalise.

use super::skeleton::{JointRest, Pose};
use crate::character::Skinning;
use glam::DVec3;

/// Influences per vertex kept after diffusion.
pub const MAX_INFLUENCES: usize = 4;

/// Skinning weights: per vertex up to four (joint, weight) pairs summing to one, heaviest first.
#[derive(Debug, Clone, PartialEq)]
pub struct SkinWeights {
    pub influences: Vec<[(u32, f64); MAX_INFLUENCES]>,
}

/// Bone-heat weights for a closed mesh and bone segments (`bones[j]` = (start, end) of joint j).
pub fn bone_heat_weights(positions: &[DVec3], triangles: &[[u32; 3]], bones: &[(DVec3, DVec3)]) -> SkinWeights {
    let n = positions.len();
    let (mut matrix, areas) = cotangent_laplacian(positions, triangles);
    // Nearest bone and heat per vertex.
    let mut nearest = vec![0usize; n];
    let mut ah = vec![0.0; n]; // A H, the right-hand side's scale
    for v in 0..n {
        let mut best = f64::INFINITY;
        for (b, &(s, e)) in bones.iter().enumerate() {
            let d = segment_distance(positions[v], s, e);
            if d < best {
                best = d;
                nearest[v] = b;
            }
        }
        ah[v] = areas[v] / best.max(1e-3).powi(2);
        matrix.add_diagonal(v, ah[v]);
    }
    let mut all = vec![vec![0.0; n]; bones.len()];
    for (b, w) in all.iter_mut().enumerate() {
        let rhs: Vec<f64> = (0..n).map(|v| if nearest[v] == b { ah[v] } else { 0.0 }).collect();
        if rhs.iter().all(|&r| r == 0.0) {
            continue; // a bone no vertex is near (none in the performer) gets no weight
        }
        *w = matrix.solve_cg(&rhs, 1e-9, 4 * n + 100);
    }
    let influences = (0..n)
        .map(|v| {
            let mut list: Vec<(u32, f64)> = (0..bones.len()).map(|b| (b as u32, all[b][v].max(0.0))).collect();
            // Heaviest first; ties by joint index so the order is deterministic.
            list.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
            list.truncate(MAX_INFLUENCES);
            for entry in &mut list {
                if entry.1 < 0.01 {
                    entry.1 = 0.0;
                }
            }
            let sum: f64 = list.iter().map(|e| e.1).sum();
            let mut out = [(0u32, 0.0f64); MAX_INFLUENCES];
            for (o, e) in out.iter_mut().zip(&list) {
                *o = (e.0, if sum > 0.0 { e.1 / sum } else { 0.0 });
            }
            if sum <= 0.0 {
                out[0] = (nearest[v] as u32, 1.0);
            }
            out
        })
        .collect();
    SkinWeights { influences }
}

impl SkinWeights {
    /// Weight of `joint` at vertex `v`.
    pub fn weight(&self, v: usize, joint: usize) -> f64 {
        self.influences[v]
            .iter()
            .filter(|e| e.0 as usize == joint)
            .map(|e| e.1)
            .sum()
    }

    /// Blends each vertex's weights towards `joint` alone by `amount[v]` (0 keeps, 1 replaces).
    pub fn blend_toward(&mut self, joint: usize, amount: &[f64]) {
        for (inf, &a) in self.influences.iter_mut().zip(amount) {
            if a <= 0.0 {
                continue;
            }
            let mut list: Vec<(u32, f64)> = inf.iter().map(|&(j, w)| (j, w * (1.0 - a))).collect();
            match list
                .iter_mut()
                .find(|e| e.0 as usize == joint && (e.1 > 0.0 || a > 0.0))
            {
                Some(e) => e.1 += a,
                None => {
                    // Replace the lightest influence with `joint`, then renormalise.
                    list.sort_by(|x, y| y.1.total_cmp(&x.1).then(x.0.cmp(&y.0)));
                    list[MAX_INFLUENCES - 1] = (joint as u32, a);
                }
            }
            list.sort_by(|x, y| y.1.total_cmp(&x.1).then(x.0.cmp(&y.0)));
            let sum: f64 = list.iter().map(|e| e.1).sum();
            for (o, e) in inf.iter_mut().zip(&list) {
                *o = (e.0, e.1 / sum);
            }
        }
    }

    /// Linear blend skinning of rest positions into `pose`.
    /// These weights over `rest` as a character's [`Skinning`] (zero weights left out).
    pub fn skinning(&self, rest: &[DVec3], joint_count: usize) -> Skinning {
        Skinning {
            joint_count,
            bind: rest.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect(),
            influences: self
                .influences
                .iter()
                .map(|list| {
                    list.iter()
                        .filter(|&&(_, w)| w != 0.0)
                        .map(|&(j, w)| (j, w as f32))
                        .collect()
                })
                .collect(),
        }
    }

    pub fn skin(&self, skeleton: &impl JointRest, rest: &[DVec3], pose: &Pose) -> Vec<DVec3> {
        rest.iter()
            .zip(&self.influences)
            .map(|(&p, inf)| {
                let mut out = DVec3::ZERO;
                for &(j, w) in inf {
                    if w != 0.0 {
                        out += pose.transform_point(skeleton, j as usize, p) * w;
                    }
                }
                out
            })
            .collect()
    }
}

/// Distance from `p` to the segment `a`-`b`.
pub fn segment_distance(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-24)).clamp(0.0, 1.0);
    p.distance(a + ab * t)
}

/// A symmetric sparse matrix in compressed rows, for the diffusion solves.
struct Csr {
    row_start: Vec<usize>,
    columns: Vec<u32>,
    values: Vec<f64>,
    diagonal: Vec<usize>,
}

impl Csr {
    fn add_diagonal(&mut self, row: usize, value: f64) {
        self.values[self.diagonal[row]] += value;
    }

    fn multiply(&self, x: &[f64], out: &mut [f64]) {
        for (r, o) in out.iter_mut().enumerate() {
            let mut s = 0.0;
            for k in self.row_start[r]..self.row_start[r + 1] {
                s += self.values[k] * x[self.columns[k] as usize];
            }
            *o = s;
        }
    }

    /// Jacobi-preconditioned conjugate gradients (sequential, so bit-for-bit reproducible).
    fn solve_cg(&self, b: &[f64], tolerance: f64, max_iterations: usize) -> Vec<f64> {
        let n = b.len();
        let inv_diag: Vec<f64> = self.diagonal.iter().map(|&k| 1.0 / self.values[k]).collect();
        let mut x = vec![0.0; n];
        let mut r = b.to_vec();
        let mut z: Vec<f64> = r.iter().zip(&inv_diag).map(|(r, d)| r * d).collect();
        let mut p = z.clone();
        let mut ap = vec![0.0; n];
        let mut rz: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
        let b_norm = b.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300);
        for _ in 0..max_iterations {
            self.multiply(&p, &mut ap);
            let alpha = rz / p.iter().zip(&ap).map(|(a, b)| a * b).sum::<f64>();
            for i in 0..n {
                x[i] += alpha * p[i];
                r[i] -= alpha * ap[i];
            }
            if r.iter().map(|v| v * v).sum::<f64>().sqrt() <= tolerance * b_norm {
                break;
            }
            for i in 0..n {
                z[i] = r[i] * inv_diag[i];
            }
            let rz_next: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
            let beta = rz_next / rz;
            rz = rz_next;
            for i in 0..n {
                p[i] = z[i] + beta * p[i];
            }
        }
        x
    }
}

/// Cotangent stiffness matrix (positive semi-definite: `L_ij = -(cot a + cot b)/2` off the
/// diagonal, rows summing to zero) and lumped vertex areas (a third of each adjacent triangle).
fn cotangent_laplacian(positions: &[DVec3], triangles: &[[u32; 3]]) -> (Csr, Vec<f64>) {
    let n = positions.len();
    let mut entries: Vec<(u32, u32, f64)> = Vec::with_capacity(triangles.len() * 9);
    let mut areas = vec![0.0; n];
    for t in triangles {
        let p = t.map(|i| positions[i as usize]);
        let area = (p[1] - p[0]).cross(p[2] - p[0]).length() * 0.5;
        for &i in t {
            areas[i as usize] += area / 3.0;
        }
        for k in 0..3 {
            // The angle at corner k faces the edge (k+1, k+2).
            let (i, j) = (t[(k + 1) % 3], t[(k + 2) % 3]);
            let u = p[(k + 1) % 3] - p[k];
            let v = p[(k + 2) % 3] - p[k];
            let cot = u.dot(v) / u.cross(v).length().max(1e-300);
            let w = 0.5 * cot;
            entries.push((i, j, -w));
            entries.push((j, i, -w));
            entries.push((i, i, w));
            entries.push((j, j, w));
        }
    }
    entries.sort_by_key(|e| (e.0, e.1)); // stable: equal entries keep their order
    let mut row_start = vec![0usize; n + 1];
    let mut columns = Vec::new();
    let mut values: Vec<f64> = Vec::new();
    let mut diagonal = vec![0usize; n];
    let mut last: Option<(u32, u32)> = None;
    for (r, c, v) in entries {
        if last == Some((r, c)) {
            *values.last_mut().unwrap() += v;
        } else {
            if c == r {
                diagonal[r as usize] = columns.len();
            }
            columns.push(c);
            values.push(v);
            row_start[r as usize + 1] = columns.len();
            last = Some((r, c));
        }
    }
    for r in 0..n {
        row_start[r + 1] = row_start[r + 1].max(row_start[r]);
    }
    (
        Csr {
            row_start,
            columns,
            values,
            diagonal,
        },
        areas,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::performer::surface::{surface_nets, SurfaceMesh};

    /// A capsule along Y meshed coarsely, with two bones (lower and upper half).
    fn capsule() -> SurfaceMesh {
        let field = |p: DVec3| segment_distance(p, DVec3::new(0.0, -0.5, 0.0), DVec3::new(0.0, 0.5, 0.0)) - 0.15;
        surface_nets(
            &field,
            (DVec3::new(-0.25, -0.75, -0.25), DVec3::new(0.25, 0.75, 0.25)),
            0.04,
            DVec3::ZERO,
        )
    }

    #[test]
    fn laplacian_rows_sum_to_zero() {
        let mesh = capsule();
        let (m, areas) = cotangent_laplacian(&mesh.positions, &mesh.triangles);
        let ones = vec![1.0; mesh.positions.len()];
        let mut out = vec![0.0; ones.len()];
        m.multiply(&ones, &mut out);
        assert!(out.iter().all(|v| v.abs() < 1e-9));
        let surface: f64 = areas.iter().sum();
        let exact = 2.0 * std::f64::consts::PI * 0.15 * 1.0 + 4.0 * std::f64::consts::PI * 0.15 * 0.15;
        assert!((surface - exact).abs() < 0.05 * exact, "{surface} vs {exact}");
    }

    #[test]
    fn heat_weights_are_smooth_partition_of_unity() {
        let mesh = capsule();
        let bones = [
            (DVec3::new(0.0, -0.5, 0.0), DVec3::new(0.0, 0.0, 0.0)),
            (DVec3::new(0.0, 0.0, 0.0), DVec3::new(0.0, 0.5, 0.0)),
        ];
        let w = bone_heat_weights(&mesh.positions, &mesh.triangles, &bones);
        for (v, p) in mesh.positions.iter().enumerate() {
            let sum: f64 = w.influences[v].iter().map(|e| e.1).sum();
            assert!((sum - 1.0).abs() < 1e-12);
            let upper = w.weight(v, 1);
            // Far ends belong to one bone, the middle is shared, and the weight grows with y.
            if p.y > 0.45 {
                assert!(upper > 0.97, "y {} upper {upper}", p.y);
            }
            if p.y < -0.45 {
                assert!(upper < 0.03, "y {} upper {upper}", p.y);
            }
            if p.y.abs() < 0.03 {
                assert!((upper - 0.5).abs() < 0.2, "y {} upper {upper}", p.y);
            }
        }
    }
}
