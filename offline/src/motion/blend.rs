//! Nonlinear mesh blending (paper section IV): per triangle, the transform
//! from a reference mesh to each source is split into rotation and scale/shear (polar
//! decomposition); rotations are averaged on the sphere of rotations (slerp for two sources, the
//! weighted geodesic mean for more), scale/shear linearly; the blended transforms are applied to
//! the reference's triangle gradients and stitched back into one mesh by a Poisson solve.
//!
//! A triangle's rotation is not taken from its own transform alone but from the area-weighted
//! sum of the transforms over its one-ring (the triangles sharing a corner), and its
//! scale/shear is what remains (`R^T T`, not symmetric in general; `R S` still gives the source
//! back exactly). Real captures and skinned characters have triangles that fold over or collapse
//! at creases: such a triangle alone turns by close to 180 degrees between sources, where slerp's
//! shortest path switches sides as the pose changes, so the blend would jump from one phase to
//! the next (and a collapsed reference triangle has no well-defined rotation at all). Its
//! neighbours' rotation is well defined and varies smoothly, so the blend does too.
//!
//! The reference is the first source at the same phase, so its factorisation is shared by every
//! weight at that phase. Translation is fixed per connected piece of the mesh: its mean equals
//! the linear blend's, so root motion and placement stay those of the linear blend.

use crate::edit::laplacian_edit::{triangle_frames, ConstrainedSystem, Constraints, SystemKind};
use crate::error::{Error, Result};
use crate::geometry::laplacian::{to_dvec3, TriangleGradients};
use crate::geometry::polar;
use crate::motion::blend_table::{NonlinearBlend, PreparedBlend};
use glam::{DMat3, DQuat, DVec3};

/// Nonlinear blending for one topology.
#[derive(Debug, Clone)]
pub struct PoissonBlend {
    triangles: Vec<[u32; 3]>,
    vertex_count: usize,
    /// Connected piece of each vertex, and the number of pieces.
    piece: Vec<usize>,
    pieces: usize,
    /// One pinned vertex per piece.
    pins: Vec<usize>,
    /// Per triangle, the triangles sharing a corner with it (itself included), as
    /// `ring[ring_start[j]..ring_start[j + 1]]`.
    ring_start: Vec<usize>,
    ring: Vec<u32>,
}

impl PoissonBlend {
    pub fn new(vertex_count: usize, triangles: &[[u32; 3]]) -> Result<PoissonBlend> {
        if let Some(t) = triangles.iter().find(|t| t.iter().any(|&v| v as usize >= vertex_count)) {
            return Err(Error::solve(format!(
                "triangle {t:?} indexes past {vertex_count} vertices"
            )));
        }
        // Union-find over the triangles' edges.
        let mut parent: Vec<usize> = (0..vertex_count).collect();
        fn find(parent: &mut [usize], mut v: usize) -> usize {
            while parent[v] != v {
                parent[v] = parent[parent[v]];
                v = parent[v];
            }
            v
        }
        for t in triangles {
            for k in 0..3 {
                let (a, b) = (
                    find(&mut parent, t[k] as usize),
                    find(&mut parent, t[(k + 1) % 3] as usize),
                );
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
        let mut label = vec![usize::MAX; vertex_count];
        let mut piece = vec![0; vertex_count];
        let mut pins = Vec::new();
        for (v, piece) in piece.iter_mut().enumerate() {
            let r = find(&mut parent, v);
            if label[r] == usize::MAX {
                label[r] = pins.len();
                pins.push(v);
            }
            *piece = label[r];
        }
        let (ring_start, ring) = one_rings(vertex_count, triangles);
        Ok(PoissonBlend {
            triangles: triangles.to_vec(),
            vertex_count,
            pieces: pins.len(),
            piece,
            pins,
            ring_start,
            ring,
        })
    }

    /// The nonlinear blend of `sources` with `weights` (source index, weight), in one call.
    pub fn blend(&self, sources: &[Vec<[f32; 3]>], weights: &[(usize, f32)]) -> Result<Vec<[f32; 3]>> {
        self.prepare(sources)?.blend(weights)
    }
}

/// Per triangle, the triangles that share a corner with it (itself included), in CSR form.
fn one_rings(vertex_count: usize, triangles: &[[u32; 3]]) -> (Vec<usize>, Vec<u32>) {
    let mut at_vertex = vec![Vec::new(); vertex_count];
    for (j, t) in triangles.iter().enumerate() {
        for &v in t {
            at_vertex[v as usize].push(j as u32);
        }
    }
    let mut start = Vec::with_capacity(triangles.len() + 1);
    let mut ring = Vec::new();
    start.push(0);
    for t in triangles {
        let mut around: Vec<u32> = t.iter().flat_map(|&v| at_vertex[v as usize].iter().copied()).collect();
        around.sort_unstable();
        around.dedup();
        ring.extend(around);
        start.push(ring.len());
    }
    (start, ring)
}

struct Prepared<'a> {
    owner: &'a PoissonBlend,
    sources: Vec<Vec<DVec3>>,
    gradients: TriangleGradients,
    /// Per triangle, the reference's coordinate gradients.
    rest: Vec<DMat3>,
    /// Per source, per triangle: rotation and scale/shear from the reference.
    transforms: Vec<Vec<(DQuat, DMat3)>>,
    system: ConstrainedSystem,
}

impl NonlinearBlend for PoissonBlend {
    fn prepare(&self, sources: &[Vec<[f32; 3]>]) -> Result<Box<dyn PreparedBlend + '_>> {
        let Some(first) = sources.first() else {
            return Err(Error::solve("nothing to blend"));
        };
        if let Some(s) = sources.iter().find(|s| s.len() != self.vertex_count) {
            return Err(Error::solve(format!(
                "a source has {} vertices, the topology {}",
                s.len(),
                self.vertex_count
            )));
        }
        let sources: Vec<Vec<DVec3>> = sources.iter().map(|s| to_dvec3(s)).collect();
        let reference = to_dvec3(first);
        let gradients = TriangleGradients::new(&reference, &self.triangles);
        let rest: Vec<DMat3> = self
            .triangles
            .iter()
            .enumerate()
            .map(|(j, t)| gradients.coordinate_gradients(j, t.map(|v| reference[v as usize])))
            .collect();
        let reference_frames = triangle_frames(&reference, &self.triangles);
        let transforms = sources
            .iter()
            .map(|s| {
                let frames = triangle_frames(s, &self.triangles);
                // Deformation gradients; a degenerate reference triangle carries no gradient
                // (and no weight in its neighbours' rotation).
                let full: Vec<DMat3> = reference_frames
                    .iter()
                    .zip(&frames)
                    .zip(&gradients.areas)
                    .map(|((r, f), &area)| {
                        if area <= 0.0 {
                            DMat3::IDENTITY
                        } else {
                            polar::deformation_gradient(r, f)
                        }
                    })
                    .collect();
                (0..self.triangles.len())
                    .map(|j| {
                        if gradients.areas[j] <= 0.0 {
                            return (DQuat::IDENTITY, DMat3::IDENTITY);
                        }
                        let around = &self.ring[self.ring_start[j]..self.ring_start[j + 1]];
                        let mut sum = DMat3::ZERO;
                        for &k in around {
                            sum += full[k as usize] * gradients.areas[k as usize];
                        }
                        // The nearest proper rotation, continuous even where folded triangles
                        // outweigh the rest of the ring (det <= 0, no polar rotation).
                        let rot = polar::closest_rotation(&sum);
                        (rot, DMat3::from_quat(rot).transpose() * full[j])
                    })
                    .collect()
            })
            .collect();
        let laplacian = gradients.laplacian(&self.triangles, self.vertex_count);
        let constraints = Constraints::new(&self.pins, 1.0, &[], 1.0);
        let system = ConstrainedSystem::new(laplacian, &constraints, SystemKind::Poisson)
            .map_err(|e| Error::solve(format!("nonlinear blend: {e}")))?;
        Ok(Box::new(Prepared {
            owner: self,
            sources,
            gradients,
            rest,
            transforms,
            system,
        }))
    }
}

/// Weighted geodesic mean of unit quaternions (slerp for two).
fn mean_rotation(rotations: &[(DQuat, f64)]) -> DQuat {
    let start = rotations
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(DQuat::IDENTITY, |r| r.0);
    let mut q = start;
    for _ in 0..4 {
        let mut delta = DVec3::ZERO;
        for &(r, w) in rotations {
            let mut d = q.inverse() * r;
            if d.w < 0.0 {
                d = -d;
            }
            delta += d.to_scaled_axis() * w;
        }
        if delta.length_squared() < 1e-24 {
            break;
        }
        q = (q * DQuat::from_scaled_axis(delta)).normalize();
    }
    q
}

impl PreparedBlend for Prepared<'_> {
    fn blend(&self, weights: &[(usize, f32)]) -> Result<Vec<[f32; 3]>> {
        let owner = self.owner;
        if let Some(&(s, _)) = weights.iter().find(|(s, _)| *s >= self.sources.len()) {
            return Err(Error::solve(format!(
                "weight for source {s}, but there are {}",
                self.sources.len()
            )));
        }
        let total: f64 = weights.iter().map(|w| w.1 as f64).sum();
        if total.is_nan() || total <= 0.0 {
            return Err(Error::solve(format!("blend weights sum to {total}")));
        }
        let weights: Vec<(usize, f64)> = weights.iter().map(|&(s, w)| (s, w as f64 / total)).collect();
        let g: Vec<DMat3> = (0..owner.triangles.len())
            .map(|j| {
                let rotations: Vec<(DQuat, f64)> = weights.iter().map(|&(s, w)| (self.transforms[s][j].0, w)).collect();
                let mut stretch = DMat3::ZERO;
                for &(s, w) in &weights {
                    stretch += self.transforms[s][j].1 * w;
                }
                let t = DMat3::from_quat(mean_rotation(&rotations)) * stretch;
                self.rest[j] * t.transpose()
            })
            .collect();
        let divergence = self.gradients.divergence(&owner.triangles, &g, owner.vertex_count);
        let linear = |v: usize| -> DVec3 { weights.iter().map(|&(s, w)| self.sources[s][v] * w).sum() };
        let targets: Vec<DVec3> = owner.pins.iter().map(|&v| linear(v)).collect();
        let mut x = self
            .system
            .solve(&divergence, &targets)
            .map_err(|e| Error::solve(format!("nonlinear blend: {e}")))?;
        // Each piece keeps the linear blend's mean position.
        let mut shift = vec![DVec3::ZERO; owner.pieces];
        let mut count = vec![0usize; owner.pieces];
        for (v, p) in x.iter().enumerate() {
            shift[owner.piece[v]] += linear(v) - *p;
            count[owner.piece[v]] += 1;
        }
        for (v, p) in x.iter_mut().enumerate() {
            let k = owner.piece[v];
            *p += shift[k] / count[k] as f64;
        }
        Ok(x.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::limb::{limb_positions, limb_triangles, LimbSpec};
    use crate::geometry::measures::{edge_length_change, vertex_error};

    fn f32s(p: &[DVec3]) -> Vec<[f32; 3]> {
        p.iter().map(|v| [v.x as f32, v.y as f32, v.z as f32]).collect()
    }

    #[test]
    fn reproduces_each_source_and_keeps_limbs_long() {
        let spec = LimbSpec::with_vertex_count(600, 1);
        let triangles = limb_triangles(&spec);
        let straight = limb_positions(&spec, 0.0, 0.0, 0.0);
        let bent = limb_positions(&spec, 150f64.to_radians(), 0.0, 0.0);
        let sources = vec![f32s(&straight), f32s(&bent)];
        let blender = PoissonBlend::new(straight.len(), &triangles).unwrap();
        let prepared = blender.prepare(&sources).unwrap();
        for (s, source) in sources.iter().enumerate() {
            let out = prepared.blend(&[(s, 1.0)]).unwrap();
            let err = out
                .iter()
                .zip(source)
                .map(|(a, b)| (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f32>().sqrt())
                .fold(0.0, f32::max);
            assert!(err < 1e-4, "source {s}: {err}");
        }
        let half = to_dvec3(&prepared.blend(&[(0, 0.5), (1, 0.5)]).unwrap());
        let linear: Vec<DVec3> = straight.iter().zip(&bent).map(|(a, b)| (*a + *b) * 0.5).collect();
        // Against the limb truly bent halfway (75 degrees): edge lengths and vertex error.
        let truth = limb_positions(&spec, 75f64.to_radians(), 0.0, 0.0);
        let (mean_nl, max_nl) = edge_length_change(&truth, &half, &triangles);
        let (mean_lin, max_lin) = edge_length_change(&truth, &linear, &triangles);
        let (_, rms_nl) = vertex_error(&half, &truth);
        let (_, rms_lin) = vertex_error(&linear, &truth);
        println!(
            "0/150 degree bend blended halfway vs the 75 degree limb: relative edge-length change nonlinear mean {mean_nl:.4} max {max_nl:.4}, linear mean {mean_lin:.4} max {max_lin:.4}; RMS vertex error (of the diagonal) nonlinear {rms_nl:.4}, linear {rms_lin:.4}"
        );
        assert!(
            mean_nl < 0.5 * mean_lin && max_nl < max_lin,
            "nonlinear {mean_nl} {max_nl}, linear {mean_lin} {max_lin}"
        );
        assert!(rms_nl < 0.7 * rms_lin, "{rms_nl} vs {rms_lin}");
    }

    type Sheet = (Vec<[u32; 3]>, Vec<[f32; 3]>, Vec<[f32; 3]>);

    /// A flat sheet and the same sheet with one vertex pushed past its neighbours, so that the
    /// triangles around it fold over, lifted by `lift` out of the plane.
    fn folded_sheet(lift: f64) -> Sheet {
        let side = 7u32;
        let mut triangles = Vec::new();
        for y in 0..side - 1 {
            for x in 0..side - 1 {
                let v = y * side + x;
                triangles.push([v, v + 1, v + side + 1]);
                triangles.push([v, v + side + 1, v + side]);
            }
        }
        let flat: Vec<[f32; 3]> = (0..side * side)
            .map(|v| [(v % side) as f32, (v / side) as f32, 0.0])
            .collect();
        let mut folded = flat.clone();
        let centre = (3 * side + 3) as usize;
        folded[centre] = [4.3, 3.6, lift as f32];
        (triangles, flat, folded)
    }

    #[test]
    fn blend_is_continuous_through_a_fold() {
        // Each folded triangle alone turns by almost exactly 180 degrees about an axis in the
        // sheet, and which way round depends on the sign of the lift: blended halfway from its
        // own rotation, it would tip up or down depending on that sign, a jump of about a
        // triangle's size for an infinitesimal change of the source. Its one-ring's rotation is
        // well defined, so the blend moves with the lift.
        let blend_at = |lift: f64| {
            let (triangles, flat, folded) = folded_sheet(lift);
            let blender = PoissonBlend::new(flat.len(), &triangles).unwrap();
            blender.blend(&[flat, folded], &[(0, 0.5), (1, 0.5)]).unwrap()
        };
        let gap = |a: &[[f32; 3]], b: &[[f32; 3]]| {
            a.iter()
                .zip(b)
                .map(|(p, q)| (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f32>().sqrt())
                .fold(0.0, f32::max)
        };
        let (triangles, flat, folded) = folded_sheet(0.0);
        let normal = |p: &[[f32; 3]], t: &[u32; 3]| {
            let [a, b, c] = t.map(|v| DVec3::from_array(p[v as usize].map(f64::from)));
            (b - a).cross(c - a).z
        };
        let flipped = triangles
            .iter()
            .filter(|t| normal(&folded, t) * normal(&flat, t) < 0.0)
            .count();
        assert!(flipped >= 1, "the sheet must fold");
        let h = 1e-3;
        let across = gap(&blend_at(-h), &blend_at(h));
        let beside = gap(&blend_at(h), &blend_at(3.0 * h));
        println!("{flipped} folded triangles; halfway blend moves {across:.2e} as the lift crosses zero by {:.0e}, {beside:.2e} for the same change beside it (grid spacing 1)", 2.0 * h);
        assert!(
            across < 10.0 * 2.0 * h as f32,
            "the blend jumps by {across} across the fold"
        );
        assert!(across < 5.0 * beside.max(1e-5), "across {across} vs beside {beside}");
    }

    #[test]
    fn rotation_mean_is_slerp_for_two() {
        let a = DQuat::from_rotation_y(0.2);
        let b = DQuat::from_rotation_x(1.3) * DQuat::from_rotation_z(0.4);
        let m = mean_rotation(&[(a, 0.7), (b, 0.3)]);
        let s = a.slerp(b, 0.3);
        assert!(m.dot(s).abs() > 1.0 - 1e-9, "{m:?} vs {s:?}");
    }
}
