//! Skinned clips as turns down a tree of joints (format 14, docs/FORMAT.md "Joint trees").
//!
//! A skeleton's joint maps are rigid, and a bone mostly turns about its joint while its parent
//! carries it: relative to its parent's map, joint `j`'s is a turn `R_j` about a fixed pivot
//! `c_j` (plus, for a root or a bone that slides, a shift `e_j`):
//! `M_j x = M_parent (R_j (x - c_j) + c_j + e_j)`. So a frame stores three numbers a joint (the
//! turn's axis times its angle, scaled by the joint's lever so that one grid step moves its
//! farthest vertex about one step) and three per shifted joint, against the twelve of the four
//! reference points (`super::skin`). The builder does not need the source's hierarchy: it
//! finds the tree from the motion, each joint under the joint (or the world) it turns least
//! against, a minimum spanning tree over the joints that share vertices, costed in the bits its
//! turns would take.

use crate::character::JointPose;
use glam::{DMat3, DQuat, DVec3};

/// A joint map's columns must be orthonormal within this for the joint to count as rigid.
const RIGID: f64 = 1e-3;

/// Frames the tree search looks at, spread over the clips (every frame for the final pivots).
const SEARCH_FRAMES: usize = 256;

/// A joint map as `A x + t`.
#[derive(Debug, Clone, Copy)]
struct Rigid {
    a: DMat3,
    t: DVec3,
}

impl Rigid {
    fn of(pose: &JointPose) -> Option<Rigid> {
        let p = pose.map(f64::from);
        let a = DMat3::from_cols(
            DVec3::new(p[0], p[1], p[2]),
            DVec3::new(p[3], p[4], p[5]),
            DVec3::new(p[6], p[7], p[8]),
        );
        let off = (a.transpose() * a - DMat3::IDENTITY).to_cols_array();
        if !p.iter().all(|v| v.is_finite()) || off.iter().any(|v| v.abs() > RIGID) || a.determinant() <= 0.0 {
            return None;
        }
        Some(Rigid {
            a,
            t: DVec3::new(p[9], p[10], p[11]),
        })
    }

    /// `self^-1 other`: `other` as seen from `self`.
    fn relative(&self, other: &Rigid) -> Rigid {
        let inv = self.a.transpose();
        Rigid {
            a: inv * other.a,
            t: inv * (other.t - self.t),
        }
    }
}

/// Per frame, the points a clip stores.
pub type Frames = Vec<Vec<[f32; 3]>>;

/// A joint's map as the runtime composes it: `A x + b`, `A` by columns.
#[derive(Debug, Clone, Copy)]
struct Placed {
    b: [f32; 3],
    columns: [[f32; 3]; 3],
}

/// The rotation vector (axis times angle, angle in `0..=pi`) of a rotation matrix.
fn log(a: &DMat3) -> DVec3 {
    let mut q = DQuat::from_mat3(a).normalize();
    if q.w < 0.0 {
        q = -q;
    }
    let xyz = DVec3::new(q.x, q.y, q.z);
    let s = xyz.length();
    if s < 1e-12 {
        return 2.0 * xyz;
    }
    xyz * (2.0 * s.atan2(q.w) / s)
}

/// The same turn as `v` closest to `previous` (`v` or its angle less a full turn), so that a
/// turn through half a turn does not jump.
fn unwrapped(v: DVec3, previous: DVec3) -> DVec3 {
    let angle = v.length();
    if angle < 1e-9 {
        return v;
    }
    let other = v * (1.0 - std::f64::consts::TAU / angle);
    if other.distance_squared(previous) < v.distance_squared(previous) {
        other
    } else {
        v
    }
}

/// The tree the builder found, in the pack's joint order (parents first).
#[derive(Debug, Clone, PartialEq)]
pub struct Tree {
    /// `order[k]` is the source joint that is the pack's joint `k`.
    pub order: Vec<usize>,
    /// Per pack joint its parent, a pack joint before it, or `None` for a root.
    pub parents: Vec<Option<usize>>,
    /// Per pack joint its pivot in bind coordinates (`u16`, as stored).
    pub pivots: Vec<[u16; 3]>,
    /// Per pack joint its lever (`surfpack_formats::JointTree::levers`).
    pub levers: Vec<f32>,
    /// The bind pose's box.
    pub corner: [f32; 3],
    pub extent: [f32; 3],
}

impl Tree {
    /// The tree for joints moving the vertices `bind` (their `influences` in source joints), from
    /// their poses in every clip (`clips[c][f][j]`, source joints), with `corner, extent` the bind
    /// pose's box and `step` a typical grid step (what the search costs turns against). `None`
    /// when a joint is not rigid in some frame.
    pub fn find(
        bind: &[[f32; 3]],
        influences: &[Vec<(u32, f32)>],
        clips: &[&[Vec<JointPose>]],
        (corner, extent): ([f32; 3], [f32; 3]),
        step: f64,
    ) -> Option<Tree> {
        let joints = clips.iter().flat_map(|c| c.first()).map(Vec::len).next()?;
        let rigid: Vec<Vec<Vec<Rigid>>> = clips
            .iter()
            .map(|c| {
                c.iter()
                    .map(|pose| pose.iter().map(Rigid::of).collect::<Option<Vec<_>>>())
                    .collect()
            })
            .collect::<Option<_>>()?;
        if rigid.iter().flatten().any(|pose| pose.len() != joints) {
            return None;
        }
        // The vertices each joint moves, and the joints that share a vertex (the candidates
        // for each other's parent).
        let mut moved: Vec<Vec<DVec3>> = vec![Vec::new(); joints];
        let mut shares = vec![std::collections::BTreeSet::new(); joints];
        for (b, list) in bind.iter().zip(influences) {
            let b = DVec3::from(b.map(f64::from));
            for &(j, w) in list {
                if w != 0.0 && (j as usize) < joints {
                    moved[j as usize].push(b);
                    for &(k, v) in list {
                        if v != 0.0 && k != j && (k as usize) < joints {
                            shares[j as usize].insert(k as usize);
                        }
                    }
                }
            }
        }
        let centroid = |j: usize| {
            let m = &moved[j];
            if m.is_empty() {
                DVec3::ZERO
            } else {
                m.iter().sum::<DVec3>() / m.len() as f64
            }
        };
        // A first lever: how far the joint's own vertices reach from their middle.
        let reach: Vec<f64> = (0..joints)
            .map(|j| {
                let c = centroid(j);
                moved[j].iter().map(|v| v.distance(c)).fold(0.0, f64::max).max(step)
            })
            .collect();
        // Frames for the search: at most SEARCH_FRAMES, spread over every clip, as runs (the
        // differences between neighbours are what is coded).
        let total: usize = rigid.iter().map(Vec::len).sum();
        let stride = total.div_ceil(SEARCH_FRAMES).max(1);
        let sampled: Vec<Vec<&Vec<Rigid>>> = rigid.iter().map(|c| c.iter().step_by(stride).collect()).collect();
        let cost = |parent: Option<usize>, j: usize| -> f64 {
            let relative = |pose: &Vec<Rigid>| match parent {
                Some(p) => pose[p].relative(&pose[j]),
                None => pose[j],
            };
            let runs: Vec<Vec<Rigid>> = sampled
                .iter()
                .map(|c| c.iter().map(|p| relative(p)).collect())
                .collect();
            let pivot = fit_pivot(runs.iter().flatten().copied(), centroid(j));
            let bits = |x: f64| (1.0 + x.abs() / step).log2();
            let (mut turns, mut shifts, mut shifted) = (0.0, 0.0, false);
            for run in &runs {
                let mut previous: Option<(DVec3, DVec3)> = None;
                for d in run {
                    let v = log(&d.a) * reach[j];
                    let e = d.a * pivot + d.t - pivot;
                    shifted |= e.length() > 0.05 * step;
                    if let Some((pv, pe)) = previous {
                        let v = unwrapped(v / reach[j], pv / reach[j]) * reach[j];
                        turns += (v - pv).to_array().map(bits).iter().sum::<f64>();
                        shifts += (e - pe).to_array().map(bits).iter().sum::<f64>();
                        previous = Some((v, e));
                    } else {
                        previous = Some((v, e));
                    }
                }
            }
            // A shifted joint pays for its shifts and a bit a value for the zeros otherwise.
            turns
                + if shifted {
                    shifts + 3.0 * runs.iter().map(Vec::len).sum::<usize>() as f64
                } else {
                    0.0
                }
        };
        // Prim's minimum spanning tree from the world: each step adds the joint cheapest to
        // reach from the tree (the world, or a joint in it it shares vertices with).
        let mut best: Vec<(f64, Option<usize>)> = (0..joints).map(|j| (cost(None, j), None)).collect();
        let mut added = vec![false; joints];
        let (mut order, mut source_parent) = (Vec::with_capacity(joints), Vec::with_capacity(joints));
        for _ in 0..joints {
            let j = (0..joints)
                .filter(|&j| !added[j])
                .min_by(|&a, &b| best[a].0.total_cmp(&best[b].0))
                .expect("a joint left");
            added[j] = true;
            order.push(j);
            source_parent.push(best[j].1);
            for &k in &shares[j] {
                if !added[k] {
                    let c = cost(Some(j), k);
                    if c < best[k].0 {
                        best[k] = (c, Some(j));
                    }
                }
            }
        }
        let mut pack_index = vec![0usize; joints];
        for (k, &j) in order.iter().enumerate() {
            pack_index[j] = k;
        }
        let parents: Vec<Option<usize>> = source_parent.iter().map(|p| p.map(|p| pack_index[p])).collect();
        // Pivots from every frame, stored as bind coordinates.
        let quantize = |c: DVec3| -> [u16; 3] {
            core::array::from_fn(|a| {
                let x = (c[a] - corner[a] as f64) / extent[a] as f64;
                (x * 65535.0).round().clamp(0.0, 65535.0) as u16
            })
        };
        let pivots: Vec<[u16; 3]> = order
            .iter()
            .zip(&source_parent)
            .map(|(&j, &p)| {
                let all = rigid.iter().flatten().map(|pose| match p {
                    Some(p) => pose[p].relative(&pose[j]),
                    None => pose[j],
                });
                quantize(fit_pivot(all, centroid(j)))
            })
            .collect();
        let mut tree = Tree {
            order,
            parents,
            pivots,
            levers: vec![0.0; joints],
            corner,
            extent,
        };
        // A joint's lever: the farthest any vertex it or a joint under it moves is from its
        // pivot (a turn error `d` moves them at most `d` times that).
        let pivot_points: Vec<DVec3> = (0..joints).map(|k| DVec3::from(tree.pivot(k).map(f64::from))).collect();
        let mut reach = vec![0.0f64; joints];
        for k in 0..joints {
            for x in &moved[tree.order[k]] {
                let mut up = Some(k);
                while let Some(i) = up {
                    reach[i] = reach[i].max(x.distance(pivot_points[i]));
                    up = tree.parents[i];
                }
            }
        }
        let floor = (step as f32).max(surfpack_formats::MIN_LEVER);
        tree.levers = reach
            .iter()
            .map(|&r| (r as f32).clamp(floor, surfpack_formats::MAX_MAGNITUDE))
            .collect();
        Some(tree)
    }

    /// Pack joint `k`'s pivot as the runtime decodes it.
    pub fn pivot(&self, k: usize) -> [f32; 3] {
        core::array::from_fn(|a| self.corner[a] + self.extent[a] * (self.pivots[k][a] as f32 * (1.0 / 65535.0)))
    }

    /// A clip's frames as turns (`poses[f][j]` in source joints): per frame the points the pack
    /// stores, each joint's `lever * angle * axis` and then the shifts of the joints returned
    /// (those whose shift ever exceeds `still`). `None` when a joint is not rigid.
    pub fn turns(&self, poses: &[Vec<JointPose>], still: f64) -> Option<(Frames, Vec<u32>)> {
        let joints = self.order.len();
        let mut turns: Vec<Vec<DVec3>> = Vec::with_capacity(poses.len());
        let mut shifts: Vec<Vec<DVec3>> = Vec::with_capacity(poses.len());
        for pose in poses {
            let rigid: Vec<Rigid> = pose.iter().map(Rigid::of).collect::<Option<_>>()?;
            if rigid.len() != joints {
                return None;
            }
            let (mut t, mut s) = (Vec::with_capacity(joints), Vec::with_capacity(joints));
            for k in 0..joints {
                let j = self.order[k];
                let d = match self.parents[k] {
                    Some(p) => rigid[self.order[p]].relative(&rigid[j]),
                    None => rigid[j],
                };
                let pivot = DVec3::from(self.pivot(k).map(f64::from));
                let v = log(&d.a);
                t.push(match turns.last() {
                    Some(previous) => unwrapped(v, previous[k]),
                    None => v,
                });
                s.push(d.a * pivot + d.t - pivot);
            }
            turns.push(t);
            shifts.push(s);
        }
        let shifted: Vec<u32> = (0..joints)
            .filter(|&k| shifts.iter().any(|s| s[k].length() > still))
            .map(|k| k as u32)
            .collect();
        let points = turns
            .iter()
            .zip(&shifts)
            .map(|(t, s)| {
                let mut frame: Vec<[f32; 3]> = t
                    .iter()
                    .zip(&self.levers)
                    .map(|(v, &l)| (*v * l as f64).as_vec3().to_array())
                    .collect();
                frame.extend(shifted.iter().map(|&k| s[k as usize].as_vec3().to_array()));
                frame
            })
            .collect();
        Some((points, shifted))
    }

    /// Each joint's map of bind coordinates (`base, col_0, col_1, col_2`, three each) for one
    /// frame of decoded points: `runtime/src/skin.rs::tree_maps`, the same arithmetic in the
    /// same order.
    pub fn maps(&self, points: &[f32], shifted: &[u32]) -> Vec<[f32; 12]> {
        let joints = self.order.len();
        let value = |i: usize| points.get(i).copied().unwrap_or(0.0);
        let mut placed: Vec<Placed> = Vec::with_capacity(joints);
        let mut shift = 0usize;
        for k in 0..joints {
            let turn = core::array::from_fn(|a| value(3 * k + a));
            let mut e = [0.0f32; 3];
            if shifted.get(shift) == Some(&(k as u32)) {
                e = core::array::from_fn(|a| value(3 * (joints + shift) + a));
                shift += 1;
            }
            let parent = self.parents[k].map(|p| placed[p]);
            placed.push(self.place(k, turn, e, parent));
        }
        placed.iter().map(|p| self.bind_map(p)).collect()
    }

    /// Joint `k`'s map after its decoded point `turn` (its lever times the rotation vector) and
    /// shift `e`, below its parent's map (the runtime's arithmetic).
    fn place(&self, k: usize, turn: [f32; 3], e: [f32; 3], parent: Option<Placed>) -> Placed {
        let lever = self.levers[k];
        let turn = surfpack_runtime::turn(core::array::from_fn(|a| turn[a] / lever));
        let pivot = self.pivot(k);
        let d: [f32; 3] = core::array::from_fn(|a| {
            pivot[a] + e[a] - (turn[0][a] * pivot[0] + turn[1][a] * pivot[1] + turn[2][a] * pivot[2])
        });
        match parent {
            None => Placed { b: d, columns: turn },
            Some(Placed { b: bp, columns: ap }) => {
                let columns: [[f32; 3]; 3] = core::array::from_fn(|i| {
                    core::array::from_fn(|a| ap[0][a] * turn[i][0] + ap[1][a] * turn[i][1] + ap[2][a] * turn[i][2])
                });
                let b = core::array::from_fn(|a| ap[0][a] * d[0] + ap[1][a] * d[1] + ap[2][a] * d[2] + bp[a]);
                Placed { b, columns }
            }
        }
    }

    /// A placed joint's map of bind coordinates, `M (corner + extent * c)`.
    fn bind_map(&self, p: &Placed) -> [f32; 12] {
        let mut m = [0.0f32; 12];
        for a in 0..3 {
            m[a] = p.b[a]
                + p.columns[0][a] * self.corner[0]
                + p.columns[1][a] * self.corner[1]
                + p.columns[2][a] * self.corner[2];
            for i in 0..3 {
                m[3 * (i + 1) + a] = p.columns[i][a] * self.extent[i];
            }
        }
        m
    }

    /// [`Tree::turns`] quantized on the grid `value = origin + q * step` in closed loop: each
    /// joint's turn and shift are taken against its parent's map as decoded, so a parent's
    /// rounding does not add to its children's (only where its pivot lands does). Returns the
    /// points on the grid (the values the pack stores, exactly).
    pub fn quantized_turns(
        &self,
        poses: &[Vec<JointPose>],
        shifted: &[u32],
        (origin, step): ([f32; 3], f32),
    ) -> Option<Frames> {
        let joints = self.order.len();
        let on_grid = |v: DVec3| -> [f32; 3] {
            core::array::from_fn(|a| {
                let q = ((v[a] as f32 - origin[a]) / step).round();
                origin[a] + q * step
            })
        };
        let mut previous: Option<Vec<DVec3>> = None;
        let mut frames = Vec::with_capacity(poses.len());
        for pose in poses {
            let rigid: Vec<Rigid> = pose.iter().map(Rigid::of).collect::<Option<_>>()?;
            let mut placed: Vec<Placed> = Vec::with_capacity(joints);
            let mut turns = Vec::with_capacity(joints);
            let mut frame = vec![[0.0f32; 3]; joints + shifted.len()];
            for k in 0..joints {
                let target = rigid[self.order[k]];
                let parent = self.parents[k].map(|p| placed[p]);
                // The source's map as seen from the parent's decoded one.
                let d = match parent {
                    None => target,
                    Some(p) => {
                        let a = DMat3::from_cols_array_2d(&p.columns.map(|c| c.map(f64::from)));
                        let inv = a.inverse();
                        Rigid {
                            a: inv * target.a,
                            t: inv * (target.t - DVec3::from(p.b.map(f64::from))),
                        }
                    }
                };
                let pivot = DVec3::from(self.pivot(k).map(f64::from));
                let lever = self.levers[k] as f64;
                let mut v = log(&d.a);
                if let Some(prev) = &previous {
                    v = unwrapped(v, prev[k]);
                }
                let turn = on_grid(v * lever);
                turns.push(DVec3::from(turn.map(f64::from)) / lever);
                let mut e = [0.0f32; 3];
                if let Some(s) = shifted.iter().position(|&j| j as usize == k) {
                    // Where the pivot must land: the source's map of it, from the parent's.
                    e = on_grid(d.a * pivot + d.t - pivot);
                    frame[joints + s] = e;
                }
                frame[k] = turn;
                placed.push(self.place(k, turn, e, parent));
            }
            previous = Some(turns);
            frames.push(frame);
        }
        Some(frames)
    }

    /// The tree as the pack stores it.
    pub fn stored(&self) -> surfpack_formats::JointTree {
        surfpack_formats::JointTree {
            parents: self
                .parents
                .iter()
                .enumerate()
                .map(|(k, p)| p.map_or(0, |p| (k - p) as u32))
                .collect(),
            pivots: self.pivots.iter().flatten().copied().collect(),
            levers: self.levers.clone(),
            corner: self.corner,
            extent: self.extent,
        }
    }

    /// Bytes the tree takes in a pack (its lists and fields).
    pub fn bytes(&self) -> usize {
        let n = self.order.len();
        n + 6 * n + 4 * n + 24 + 48
    }
}

/// The point a joint's relative maps `d` (over frames) move least: least squares of
/// `(A - I) c + t = 0`, pulled a little towards `prior` (where the turns leave it free: a joint
/// that never turns, or turns about one axis).
fn fit_pivot(d: impl Iterator<Item = Rigid>, prior: DVec3) -> DVec3 {
    let (mut normal, mut rhs) = (DMat3::ZERO, DVec3::ZERO);
    for r in d {
        let m = r.a - DMat3::IDENTITY;
        normal += m.transpose() * m;
        rhs -= m.transpose() * r.t;
    }
    let lambda = 1e-9 * (normal.x_axis.x + normal.y_axis.y + normal.z_axis.z) + 1e-12;
    let system = normal + DMat3::from_diagonal(DVec3::splat(lambda));
    if system.determinant().abs() < 1e-300 {
        return prior;
    }
    let c = system.inverse() * (rhs + lambda * prior);
    if c.is_finite() {
        c
    } else {
        prior
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_turn_and_its_rotation_vector_round_trip() {
        for v in [
            DVec3::new(0.3, -0.2, 0.1),
            DVec3::new(0.0, 0.0, 3.0),
            DVec3::new(1e-7, 0.0, 0.0),
            DVec3::ZERO,
        ] {
            let r = surfpack_runtime::turn(v.as_vec3().to_array());
            let m = DMat3::from_cols_array_2d(&r.map(|c| c.map(f64::from)));
            let back = log(&m);
            assert!(back.distance(v) < 1e-5, "{v} -> {back}");
            assert!((m.transpose() * m - DMat3::IDENTITY)
                .to_cols_array()
                .iter()
                .all(|e| e.abs() < 1e-5));
        }
    }

    #[test]
    fn a_pivot_is_the_point_a_turning_joint_does_not_move() {
        let c = DVec3::new(1.0, 2.0, -0.5);
        let frames = (0..10).map(|i| {
            let a = DMat3::from_axis_angle(DVec3::new(0.3, 1.0, 0.2).normalize(), 0.1 * i as f64)
                * DMat3::from_axis_angle(DVec3::X, 0.05 * i as f64);
            Rigid { a, t: c - a * c }
        });
        let got = fit_pivot(frames, DVec3::ZERO);
        // Within far less than the u16 bind coordinates it is stored in.
        assert!(got.distance(c) < 1e-4, "{got} vs {c}");
    }

    #[test]
    fn a_turn_past_half_a_turn_stays_next_to_the_one_before() {
        let before = DVec3::new(0.0, 0.0, 3.1);
        let after = log(&DMat3::from_rotation_z(3.2));
        assert!(after.z < 0.0, "the principal vector flips");
        assert!((unwrapped(after, before).z - 3.2).abs() < 1e-9);
    }
}
