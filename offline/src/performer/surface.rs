//! The performer's body surface: an implicit surface (smooth union of tapered capsules around the
//! bones, plus a coat tail) meshed once in the rest pose with surface nets, then relaxed.
//!
//! Surface nets makes non-manifold spots wherever the grid cannot tell two sheets apart (a face
//! with a checkerboard of signs, or a cell whose inside or outside corners fall in two pieces).
//! Before meshing, such cells get their nearest outside sample moved just inside, which makes
//! the mesh a closed 2-manifold at any resolution.
//!
//! The garment is part of the one closed surface: a coat tail that grows out of the small of the
//! back and hangs behind the legs. The whole performer is therefore one connected, closed,
//! manifold triangle mesh (genus 0), which every later surface algorithm can rely on; the tail is
//! marked as the loose garment by how far it stands off the body beneath it. (A skirt closed
//! around the legs was tried first: where the legs leave its hem, the surface crumples whenever a
//! thigh swings.)

use super::skeleton::{self, Pose, Skeleton};
use crate::error::{Error, Result};
use crate::geometry::laplacian::vertex_neighbours;
use glam::{DQuat, DVec3};

/// A solid primitive of the implicit surface, attached to the skeleton so that it can be posed
/// (see [`BodyShape::posed`]).
#[derive(Debug, Clone, PartialEq)]
enum Shape {
    /// A capsule whose radius goes linearly from `ra` at `a` to `rb` at `b`. End `a` moves with
    /// joint `bones[0]`, end `b` with joint `bones[1]`; with `swell = Some((joint, gain))` both
    /// radii grow by `gain` times the flexion of `joint` (a muscle bulging as its limb folds).
    RoundCone {
        a: DVec3,
        b: DVec3,
        ra: f64,
        rb: f64,
        bones: [usize; 2],
        swell: Option<(usize, f64)>,
    },
    /// A plate with rounded edges: the segment `a`-`b` (in a plane of constant x) widened to
    /// `half_width` along X, thickened by `radius`, rigidly attached to joint `bone`. `to_rest`
    /// maps a world point into the rest-pose frame the plate is defined in.
    Plate {
        a: DVec3,
        b: DVec3,
        half_width: f64,
        radius: f64,
        bone: usize,
        to_rest: (DQuat, DVec3),
    },
}

impl Shape {
    /// Signed distance (negative inside).
    fn distance(&self, p: DVec3) -> f64 {
        match *self {
            Shape::RoundCone { a, b, ra, rb, .. } => round_cone(p, a, b, ra, rb),
            Shape::Plate {
                a,
                b,
                half_width,
                radius,
                to_rest,
                ..
            } => plate(to_rest.0 * p + to_rest.1, a, b, half_width, radius),
        }
    }

    /// Whether the primitive moves with `joint`.
    fn follows(&self, joint: usize) -> bool {
        match *self {
            Shape::RoundCone { bones, .. } => bones.contains(&joint),
            Shape::Plate { bone, .. } => bone == joint,
        }
    }

    /// The primitive in `pose` (made from the rest-pose primitive).
    fn posed(&self, skeleton: &Skeleton, pose: &Pose) -> Shape {
        match *self {
            Shape::RoundCone {
                a,
                b,
                ra,
                rb,
                bones,
                swell,
            } => {
                let scale = swell.map_or(1.0, |(joint, gain)| 1.0 + gain * flexion(skeleton, pose, joint));
                Shape::RoundCone {
                    a: pose.transform_point(skeleton, bones[0], a),
                    b: pose.transform_point(skeleton, bones[1], b),
                    ra: ra * scale,
                    rb: rb * scale,
                    bones,
                    swell,
                }
            }
            Shape::Plate {
                a,
                b,
                half_width,
                radius,
                bone,
                ..
            } => {
                let inverse = pose.rotations[bone].inverse();
                Shape::Plate {
                    a,
                    b,
                    half_width,
                    radius,
                    bone,
                    to_rest: (inverse, skeleton.joints[bone].rest - inverse * pose.positions[bone]),
                }
            }
        }
    }
}

/// How far `joint` is folded against its parent beyond its rest angle, in right angles, capped
/// at 1.5.
pub fn flexion(skeleton: &Skeleton, pose: &Pose, joint: usize) -> f64 {
    let Some(parent) = skeleton.joints[joint].parent else {
        return 0.0;
    };
    let direction = |j: usize, rotation: DQuat| rotation * skeleton.rest_direction(j);
    let rest = skeleton
        .rest_direction(parent)
        .angle_between(skeleton.rest_direction(joint));
    let posed = direction(parent, pose.rotations[parent]).angle_between(direction(joint, pose.rotations[joint]));
    ((posed - rest).max(0.0) / std::f64::consts::FRAC_PI_2).min(1.5)
}

/// The performer's solid: body primitives and garment primitives.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyShape {
    body: Vec<Shape>,
    garment: Vec<Shape>,
    /// Blend radius of the smooth union, metres.
    blend: f64,
}

impl BodyShape {
    /// The body around `skeleton`'s rest pose (made for [`Skeleton::humanoid`]).
    pub fn performer(skeleton: &Skeleton) -> BodyShape {
        use skeleton::*;
        let v = DVec3::new;
        let j = |i: usize| skeleton.joints[i].rest;
        let t = |i: usize| skeleton.joints[i].tail;
        let cone = |a: DVec3, b: DVec3, ra: f64, rb: f64, bones: [usize; 2]| Shape::RoundCone {
            a,
            b,
            ra,
            rb,
            bones,
            swell: None,
        };
        let swelling = |shape: Shape, joint: usize, gain: f64| match shape {
            Shape::RoundCone {
                a, b, ra, rb, bones, ..
            } => Shape::RoundCone {
                a,
                b,
                ra,
                rb,
                bones,
                swell: Some((joint, gain)),
            },
            plate => plate,
        };
        let mut body = Vec::new();
        for side in [1.0, -1.0] {
            let m = |p: DVec3| v(p.x * side, p.y, p.z);
            // Torso as two parallel capsule chains: an oval cross-section, wider than deep.
            body.push(cone(
                m(v(0.07, 0.88, 0.0)),
                m(v(0.055, 1.05, -0.01)),
                0.105,
                0.095,
                [HIPS, SPINE],
            ));
            body.push(cone(
                m(v(0.055, 1.05, -0.01)),
                m(v(0.065, 1.25, 0.0)),
                0.095,
                0.11,
                [SPINE, CHEST],
            ));
            body.push(cone(
                m(v(0.065, 1.25, 0.0)),
                m(v(0.07, 1.39, -0.03)),
                0.11,
                0.095,
                [CHEST, CHEST],
            ));
            let (shoulder, upper_arm, lower_arm, hand) = if side > 0.0 {
                (SHOULDER_L, UPPER_ARM_L, LOWER_ARM_L, HAND_L)
            } else {
                (SHOULDER_R, UPPER_ARM_R, LOWER_ARM_R, HAND_R)
            };
            body.push(cone(j(shoulder), j(upper_arm), 0.065, 0.055, [shoulder, upper_arm]));
            // The biceps swells as the elbow bends.
            let upper = cone(j(upper_arm), j(lower_arm), 0.055, 0.045, [upper_arm, lower_arm]);
            body.push(swelling(upper, lower_arm, 0.15));
            body.push(cone(j(lower_arm), j(hand), 0.045, 0.037, [lower_arm, hand]));
            body.push(cone(
                j(hand),
                j(hand) + (t(hand) - j(hand)) * 0.6,
                0.04,
                0.035,
                [hand, hand],
            ));
            let (upper_leg, lower_leg, foot, toes) = if side > 0.0 {
                (UPPER_LEG_L, LOWER_LEG_L, FOOT_L, TOES_L)
            } else {
                (UPPER_LEG_R, LOWER_LEG_R, FOOT_R, TOES_R)
            };
            // Thigh and calf bulge as the knee folds (muscle pressed against muscle).
            let thigh = cone(j(upper_leg), j(lower_leg), 0.08, 0.055, [upper_leg, lower_leg]);
            body.push(swelling(thigh, lower_leg, 0.06));
            let calf = cone(j(lower_leg), j(foot), 0.052, 0.038, [lower_leg, foot]);
            body.push(swelling(calf, lower_leg, 0.08));
            body.push(cone(
                j(foot) + v(0.0, -0.01, -0.03),
                j(toes),
                0.045,
                0.035,
                [foot, toes],
            ));
            body.push(cone(j(toes), t(toes), 0.036, 0.033, [toes, toes]));
        }
        body.push(cone(
            v(0.0, 1.43, -0.03),
            v(0.0, 1.58, -0.01),
            0.055,
            0.047,
            [CHEST, HEAD],
        ));
        body.push(cone(v(0.0, 1.61, 0.0), v(0.0, 1.67, 0.01), 0.09, 0.088, [HEAD, HEAD]));
        body.push(cone(v(0.0, 1.57, 0.02), v(0.0, 1.6, 0.05), 0.05, 0.045, [HEAD, HEAD])); // jaw

        // The garment: a coat tail hanging from the small of the back, resting on the seat and
        // then free behind the legs. Legs never pass through it, so the surface never folds.
        let plate = |a: DVec3, b: DVec3| Shape::Plate {
            a,
            b,
            half_width: 0.15,
            radius: 0.04,
            bone: HIPS,
            to_rest: (DQuat::IDENTITY, DVec3::ZERO),
        };
        let garment = vec![
            // Out of the small of the back at a steep angle (no thin slit against the body) ...
            plate(v(0.0, 1.06, -0.06), v(0.0, 0.94, -0.21)),
            // ... then hanging free behind the legs.
            plate(v(0.0, 0.94, -0.21), v(0.0, 0.42, -0.27)),
        ];
        BodyShape {
            body,
            garment,
            blend: 0.035,
        }
    }

    /// The solid in `pose`: every primitive carried by its joints (capsules stretch between
    /// their two joints, so limbs stay whole at bent knees and elbows), muscles swollen by how
    /// far their joint folds. The rest pose gives the rest solid back.
    pub fn posed(&self, skeleton: &Skeleton, pose: &Pose) -> BodyShape {
        BodyShape {
            body: self.body.iter().map(|s| s.posed(skeleton, pose)).collect(),
            garment: self.garment.iter().map(|s| s.posed(skeleton, pose)).collect(),
            blend: self.blend,
        }
    }

    /// Number of primitives (body, then garment); [`field_of`](Self::field_of) selects them by
    /// bit.
    pub fn primitive_count(&self) -> usize {
        self.body.len() + self.garment.len()
    }

    /// Bit mask of the primitives that move with any of `joints`.
    pub fn primitives_following(&self, joints: impl Iterator<Item = usize> + Clone) -> u64 {
        self.body
            .iter()
            .chain(&self.garment)
            .enumerate()
            .filter(|(_, s)| joints.clone().any(|j| s.follows(j)))
            .fold(0, |m, (i, _)| m | 1 << i)
    }

    /// Bit mask of the primitives nearer to `p` than `distance`.
    pub fn primitives_near(&self, p: DVec3, distance: f64) -> u64 {
        self.body
            .iter()
            .chain(&self.garment)
            .enumerate()
            .filter(|(_, s)| s.distance(p) < distance)
            .fold(0, |m, (i, _)| m | 1 << i)
    }

    /// The field of the primitives in `mask` only (bit i = primitive i, body first).
    pub fn field_of(&self, p: DVec3, mask: u64) -> f64 {
        let union = |shapes: &[Shape], first: usize| {
            shapes
                .iter()
                .enumerate()
                .filter(|(i, _)| mask >> (first + i) & 1 == 1)
                .map(|(_, s)| s.distance(p))
                .reduce(|a, b| smooth_min(a, b, self.blend))
                .unwrap_or(f64::INFINITY)
        };
        let body = union(&self.body, 0);
        let garment = union(&self.garment, self.body.len());
        if garment.is_finite() {
            smooth_min(body, garment, self.blend)
        } else {
            body
        }
    }

    /// Signed field of the whole solid (negative inside).
    pub fn field(&self, p: DVec3) -> f64 {
        smooth_min(self.body_field(p), self.garment_field(p), self.blend)
    }

    /// Signed field of the body without the garment.
    pub fn body_field(&self, p: DVec3) -> f64 {
        self.body
            .iter()
            .map(|s| s.distance(p))
            .reduce(|a, b| smooth_min(a, b, self.blend))
            .unwrap_or(f64::INFINITY)
    }

    /// Signed field of the garment alone.
    pub fn garment_field(&self, p: DVec3) -> f64 {
        self.garment
            .iter()
            .map(|s| s.distance(p))
            .reduce(|a, b| smooth_min(a, b, self.blend))
            .unwrap_or(f64::INFINITY)
    }

    /// A box that contains the solid with a margin of `margin`.
    pub fn bounds(&self, margin: f64) -> (DVec3, DVec3) {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for s in self.body.iter().chain(&self.garment) {
            let (a, b, r) = match *s {
                Shape::RoundCone { a, b, ra, rb, .. } => (a, b, ra.max(rb)),
                Shape::Plate {
                    a,
                    b,
                    half_width,
                    radius,
                    ..
                } => (a, b, half_width + radius),
            };
            lo = lo.min(a.min(b) - DVec3::splat(r));
            hi = hi.max(a.max(b) + DVec3::splat(r));
        }
        (
            lo - DVec3::splat(margin + self.blend),
            hi + DVec3::splat(margin + self.blend),
        )
    }
}

/// A triangle mesh of the surface in the rest pose.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceMesh {
    pub positions: Vec<DVec3>,
    /// Counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Grid cell size used, metres.
    pub cell_size: f64,
}

/// Meshes the performer with about `target_vertices` vertices. The result is checked to be one
/// closed manifold component without degenerate triangles; should a grid placement produce a
/// non-manifold spot (two sheets within one cell), the grid is shifted and meshed again, and
/// after twelve shifts the cells are made a little smaller.
pub fn mesh_performer(shape: &BodyShape, target_vertices: usize) -> Result<SurfaceMesh> {
    if !PERFORMER_VERTICES.contains(&target_vertices) {
        return Err(Error::solve(format!(
            "performer resolution {target_vertices} vertices is outside {}..={} (coarser cells fold the surface where the limbs are thin)",
            PERFORMER_VERTICES.start(),
            PERFORMER_VERTICES.end()
        )));
    }
    let field = |p: DVec3| shape.field(p);
    // Vertex count scales with 1/cell^2: calibrate on a coarse mesh.
    let coarse_cell = 0.045;
    let coarse = surface_nets(&field, shape.bounds(coarse_cell), coarse_cell, DVec3::ZERO);
    let cell = coarse_cell * (coarse.positions.len() as f64 / target_vertices as f64).sqrt();
    let mut last_problem = String::new();
    // Twelve deterministic shifts of the grid, a fraction of a cell each time; then, where none
    // meshed (near the smallest resolutions: 1,750, for one), the same with cells 3% and 6%
    // smaller (a few percent more vertices). The target's own size goes first, so a target that
    // meshes at it gets the mesh it always had.
    for attempt in 0..36 {
        let cell = cell * [1.0, 0.97, 0.94][attempt / 12];
        let k = (attempt % 12) as f64;
        let shift = DVec3::new((k * 0.37).fract(), (k * 0.61).fract(), (k * 0.23).fract()) * cell;
        let mut mesh = surface_nets(&field, shape.bounds(2.0 * cell), cell, shift);
        relax_onto_surface(&mut mesh, &field, 6);
        let check = MeshCheck::of(&mesh.positions, &mesh.triangles);
        let inverted = inverted_triangles(&mesh, &field);
        if check.is_closed_manifold()
            && check.components == 1
            && check.degenerate_triangles == 0
            && check.min_angle_degrees > MIN_ANGLE_DEGREES
            && inverted == 0
        {
            return Ok(mesh);
        }
        last_problem = format!("{check:?}, {inverted} triangles facing inwards");
    }
    Err(Error::solve(format!(
        "could not mesh the performer at {target_vertices} vertices as one closed manifold: {last_problem}"
    )))
}

/// The target vertex counts [`mesh_performer`] accepts. Below about 1,700 the cells are too
/// coarse for the arms and fingers: every grid shift folds triangles inwards or leaves slivers
/// (of the targets 1,000 to 1,650 in steps of 50 all failed but 1,300, 1,500 and 1,650, and
/// 500, 600 and 800 failed too; every target tried from 1,700 up meshed; docs/PERFORMER.md).
pub const PERFORMER_VERTICES: core::ops::RangeInclusive<usize> = 1_700..=200_000;

/// Smallest triangle angle [`mesh_performer`] accepts.
pub const MIN_ANGLE_DEGREES: f64 = 5.0;

/// Triangles whose normal points against the field gradient (into the solid).
pub fn inverted_triangles(mesh: &SurfaceMesh, field: &dyn Fn(DVec3) -> f64) -> usize {
    let h = mesh.cell_size * 1e-3;
    mesh.triangles
        .iter()
        .filter(|t| {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
            let centre = (a + b + c) / 3.0;
            let gradient = DVec3::new(
                field(centre + DVec3::X * h) - field(centre - DVec3::X * h),
                field(centre + DVec3::Y * h) - field(centre - DVec3::Y * h),
                field(centre + DVec3::Z * h) - field(centre - DVec3::Z * h),
            );
            (b - a).cross(c - a).dot(gradient) <= 0.0
        })
        .count()
}

/// Surface nets: one vertex per grid cell the surface crosses (the mean of the crossing points
/// on the cell's edges), one quad per crossed grid edge, split along its shorter diagonal.
pub fn surface_nets(field: &dyn Fn(DVec3) -> f64, bounds: (DVec3, DVec3), cell: f64, shift: DVec3) -> SurfaceMesh {
    let origin = bounds.0 - shift;
    let n = ((bounds.1 - origin) / cell).ceil().as_uvec3() + glam::UVec3::splat(2);
    let (nx, ny, nz) = (n.x as usize, n.y as usize, n.z as usize);
    let point = |i: usize, j: usize, k: usize| origin + DVec3::new(i as f64, j as f64, k as f64) * cell;
    let idx = |i: usize, j: usize, k: usize| (k * ny + j) * nx + i;
    let mut values = vec![0.0f64; nx * ny * nz];
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let v = field(point(i, j, k));
                // Never exactly zero: keeps every sign test strict.
                values[idx(i, j, k)] = if v == 0.0 { 1e-12 } else { v };
            }
        }
    }
    make_unambiguous(&mut values, (nx, ny, nz), cell);
    let inside = |i: usize, j: usize, k: usize| values[idx(i, j, k)] < 0.0;

    // Cell vertices.
    const NONE: u32 = u32::MAX;
    let mut cell_vertex = vec![NONE; nx * ny * nz];
    let mut positions = Vec::new();
    let corners = CORNERS;
    const EDGES: [(usize, usize); 12] = [
        (0, 1),
        (2, 3),
        (4, 5),
        (6, 7),
        (0, 2),
        (1, 3),
        (4, 6),
        (5, 7),
        (0, 4),
        (1, 5),
        (2, 6),
        (3, 7),
    ];
    for k in 0..nz - 1 {
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let vals: [f64; 8] = corners.map(|(a, b, c)| values[idx(i + a, j + b, k + c)]);
                let count = vals.iter().filter(|&&v| v < 0.0).count();
                if count == 0 || count == 8 {
                    continue;
                }
                let mut sum = DVec3::ZERO;
                let mut crossings = 0.0;
                for (e0, e1) in EDGES {
                    let (v0, v1) = (vals[e0], vals[e1]);
                    if (v0 < 0.0) != (v1 < 0.0) {
                        let t = v0 / (v0 - v1);
                        let c0 = corners[e0];
                        let c1 = corners[e1];
                        let p0 = DVec3::new(c0.0 as f64, c0.1 as f64, c0.2 as f64);
                        let p1 = DVec3::new(c1.0 as f64, c1.1 as f64, c1.2 as f64);
                        sum += p0 + (p1 - p0) * t;
                        crossings += 1.0;
                    }
                }
                cell_vertex[idx(i, j, k)] = positions.len() as u32;
                positions.push(point(i, j, k) + sum / crossings * cell);
            }
        }
    }

    // One quad per crossed edge, around the edge, facing out of the solid.
    let mut triangles = Vec::new();
    let mut emit = |q: [u32; 4], positions: &[DVec3]| {
        let d02 = positions[q[0] as usize].distance_squared(positions[q[2] as usize]);
        let d13 = positions[q[1] as usize].distance_squared(positions[q[3] as usize]);
        if d02 <= d13 {
            triangles.push([q[0], q[1], q[2]]);
            triangles.push([q[0], q[2], q[3]]);
        } else {
            triangles.push([q[0], q[1], q[3]]);
            triangles.push([q[1], q[2], q[3]]);
        }
    };
    for k in 1..nz - 1 {
        for j in 1..ny - 1 {
            for i in 1..nx - 1 {
                let here = inside(i, j, k);
                // Edge along x from (i,j,k) to (i+1,j,k): cells around it in (y, z).
                if i + 1 < nx && here != inside(i + 1, j, k) {
                    let c = |dj: usize, dk: usize| cell_vertex[idx(i, j - 1 + dj, k - 1 + dk)];
                    let q = [c(0, 0), c(1, 0), c(1, 1), c(0, 1)];
                    emit(if here { q } else { [q[3], q[2], q[1], q[0]] }, &positions);
                }
                // Edge along y: cells around it in (z, x).
                if j + 1 < ny && here != inside(i, j + 1, k) {
                    let c = |dk: usize, di: usize| cell_vertex[idx(i - 1 + di, j, k - 1 + dk)];
                    let q = [c(0, 0), c(1, 0), c(1, 1), c(0, 1)];
                    emit(if here { q } else { [q[3], q[2], q[1], q[0]] }, &positions);
                }
                // Edge along z: cells around it in (x, y).
                if k + 1 < nz && here != inside(i, j, k + 1) {
                    let c = |di: usize, dj: usize| cell_vertex[idx(i - 1 + di, j - 1 + dj, k)];
                    let q = [c(0, 0), c(1, 0), c(1, 1), c(0, 1)];
                    emit(if here { q } else { [q[3], q[2], q[1], q[0]] }, &positions);
                }
            }
        }
    }
    SurfaceMesh {
        positions,
        triangles,
        cell_size: cell,
    }
}

/// Evens out the triangles: moves each vertex towards the centre of its neighbours, then back onto
/// the surface along the field gradient, `iterations` times. Surface nets alone leaves slivers
/// where the surface grazes a cell corner.
pub fn relax_onto_surface(mesh: &mut SurfaceMesh, field: &dyn Fn(DVec3) -> f64, iterations: usize) {
    let n = mesh.positions.len();
    let neighbours = vertex_neighbours(n, &mesh.triangles);
    let h = mesh.cell_size * 1e-3;
    let gradient = |p: DVec3| {
        DVec3::new(
            field(p + DVec3::X * h) - field(p - DVec3::X * h),
            field(p + DVec3::Y * h) - field(p - DVec3::Y * h),
            field(p + DVec3::Z * h) - field(p - DVec3::Z * h),
        ) / (2.0 * h)
    };
    for _ in 0..iterations {
        let smoothed: Vec<DVec3> = (0..n)
            .map(|v| {
                let ring = &neighbours[v];
                let centre = ring.iter().map(|&u| mesh.positions[u as usize]).sum::<DVec3>() / ring.len() as f64;
                let p = mesh.positions[v] + (centre - mesh.positions[v]) * 0.5;
                // Two Newton steps back onto the zero set, each at most half a cell.
                let mut q = p;
                for _ in 0..2 {
                    let g = gradient(q);
                    let step = g * (field(q) / g.length_squared().max(1e-12));
                    q -= step.clamp_length_max(0.5 * mesh.cell_size);
                }
                q
            })
            .collect();
        mesh.positions = smoothed;
    }
}

/// Cube corners as (x, y, z) offsets, indexed by bits x=1, y=2, z=4.
const CORNERS: [(usize, usize, usize); 8] = [
    (0, 0, 0),
    (1, 0, 0),
    (0, 1, 0),
    (1, 1, 0),
    (0, 0, 1),
    (1, 0, 1),
    (0, 1, 1),
    (1, 1, 1),
];
/// The six faces of a cube as corner cycles.
const FACES: [[usize; 4]; 6] = [
    [0, 1, 3, 2],
    [4, 5, 7, 6],
    [0, 1, 5, 4],
    [2, 3, 7, 6],
    [0, 2, 6, 4],
    [1, 3, 7, 5],
];

/// Whether a cell's corner signs (bit c set = corner c inside) give one disc of surface: no face
/// with a checkerboard of signs, and inside and outside corners each connected along cube edges.
/// Only then is the surface nets mesh a manifold around the cell.
fn cell_is_simple(inside: u8) -> bool {
    if inside == 0 || inside == 0xff {
        return true;
    }
    let bit = |c: usize| inside >> c & 1 == 1;
    if FACES
        .iter()
        .any(|f| bit(f[0]) == bit(f[2]) && bit(f[1]) == bit(f[3]) && bit(f[0]) != bit(f[1]))
    {
        return false;
    }
    let connected = |set: u8| {
        let start = set.trailing_zeros() as usize;
        let mut seen = 1u8 << start;
        let mut stack = vec![start];
        while let Some(c) = stack.pop() {
            for axis in [1, 2, 4] {
                let n = c ^ axis;
                if set >> n & 1 == 1 && seen >> n & 1 == 0 {
                    seen |= 1 << n;
                    stack.push(n);
                }
            }
        }
        seen == set
    };
    connected(inside) && connected(!inside)
}

/// Moves samples just inside the surface until every cell is simple (see [`cell_is_simple`]):
/// in a cell that is not, the outside corner nearest the surface is taken in. Samples only ever
/// go from outside to inside, so this ends; it thickens features thinner than a cell and closes
/// slits narrower than one, which the grid cannot resolve anyway.
fn make_unambiguous(values: &mut [f64], (nx, ny, nz): (usize, usize, usize), cell: f64) {
    let idx = |i: usize, j: usize, k: usize| (k * ny + j) * nx + i;
    let just_inside = -1e-4 * cell;
    loop {
        let mut changed = false;
        for k in 0..nz - 1 {
            for j in 0..ny - 1 {
                for i in 0..nx - 1 {
                    loop {
                        let corners = CORNERS.map(|(a, b, c)| idx(i + a, j + b, k + c));
                        let mask = corners
                            .iter()
                            .enumerate()
                            .fold(0u8, |m, (c, &at)| if values[at] < 0.0 { m | 1 << c } else { m });
                        if cell_is_simple(mask) {
                            break;
                        }
                        let nearest = corners
                            .iter()
                            .copied()
                            .filter(|&at| values[at] >= 0.0)
                            .min_by(|&a, &b| values[a].total_cmp(&values[b]).then(a.cmp(&b)))
                            .expect("a mixed cell has an outside corner");
                        values[nearest] = just_inside;
                        changed = true;
                    }
                }
            }
        }
        if !changed {
            return;
        }
    }
}

/// Topological and geometric soundness of a triangle mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshCheck {
    pub vertices: usize,
    pub triangles: usize,
    /// Connected components (vertices joined by triangles; unused vertices count as components).
    pub components: usize,
    /// Edges used by exactly one triangle.
    pub boundary_edges: usize,
    /// Edges used by more than two triangles, or twice in the same direction.
    pub nonmanifold_edges: usize,
    /// Vertices whose triangles do not form one fan.
    pub nonmanifold_vertices: usize,
    /// Triangles with a repeated vertex or an area below 1e-6 of the mean.
    pub degenerate_triangles: usize,
    /// Smallest interior angle of any triangle, degrees.
    pub min_angle_degrees: f64,
    /// Signed enclosed volume (positive when triangles face outwards).
    pub volume: f64,
}

impl MeshCheck {
    pub fn of(positions: &[DVec3], triangles: &[[u32; 3]]) -> MeshCheck {
        let n = positions.len();
        // Directed edges, sorted, to find each undirected edge's uses without hashing.
        let mut edges: Vec<(u32, u32, bool)> = Vec::with_capacity(triangles.len() * 3);
        for t in triangles {
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                edges.push((a.min(b), a.max(b), a < b));
            }
        }
        edges.sort_unstable();
        let (mut boundary_edges, mut nonmanifold_edges) = (0, 0);
        let mut start = 0;
        while start < edges.len() {
            let mut end = start + 1;
            while end < edges.len() && edges[end].0 == edges[start].0 && edges[end].1 == edges[start].1 {
                end += 1;
            }
            match end - start {
                1 => boundary_edges += 1,
                2 if edges[start].2 != edges[start + 1].2 => {}
                _ => nonmanifold_edges += 1,
            }
            start = end;
        }
        // Components by union-find.
        let mut parent: Vec<usize> = (0..n).collect();
        fn find(parent: &mut [usize], mut x: usize) -> usize {
            while parent[x] != x {
                parent[x] = parent[parent[x]];
                x = parent[x];
            }
            x
        }
        for t in triangles {
            for e in 0..3 {
                let a = find(&mut parent, t[e] as usize);
                let b = find(&mut parent, t[(e + 1) % 3] as usize);
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
        let components = (0..n).filter(|&v| find(&mut parent, v) == v).count();
        // Vertex fans: around a manifold vertex, the opposite edges of its triangles form one cycle
        // (or one path at a boundary). Count the linked pieces.
        let mut around: Vec<Vec<(u32, u32)>> = vec![Vec::new(); n];
        for t in triangles {
            for e in 0..3 {
                around[t[e] as usize].push((t[(e + 1) % 3], t[(e + 2) % 3]));
            }
        }
        let mut nonmanifold_vertices = 0;
        for fan in &around {
            if fan.is_empty() {
                continue;
            }
            // Walk from the first triangle following shared vertices; all must be reached.
            let mut seen = vec![false; fan.len()];
            let mut stack = vec![0usize];
            seen[0] = true;
            let mut reached = 1;
            while let Some(i) = stack.pop() {
                for (j, other) in fan.iter().enumerate() {
                    if !seen[j] && (other.0 == fan[i].1 || other.1 == fan[i].0) {
                        seen[j] = true;
                        reached += 1;
                        stack.push(j);
                    }
                }
            }
            if reached != fan.len() {
                nonmanifold_vertices += 1;
            }
        }
        // Geometry.
        let area = |t: &[u32; 3]| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            (b - a).cross(c - a).length() * 0.5
        };
        let mean_area = triangles.iter().map(area).sum::<f64>() / triangles.len().max(1) as f64;
        let degenerate_triangles = triangles
            .iter()
            .filter(|t| t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || area(t) < 1e-6 * mean_area)
            .count();
        let mut min_angle: f64 = 180.0;
        let mut volume = 0.0;
        for t in triangles {
            let p = t.map(|i| positions[i as usize]);
            for e in 0..3 {
                let u = p[(e + 1) % 3] - p[e];
                let w = p[(e + 2) % 3] - p[e];
                min_angle = min_angle.min(u.angle_between(w).to_degrees());
            }
            volume += p[0].dot(p[1].cross(p[2])) / 6.0;
        }
        MeshCheck {
            vertices: n,
            triangles: triangles.len(),
            components,
            boundary_edges,
            nonmanifold_edges,
            nonmanifold_vertices,
            degenerate_triangles,
            min_angle_degrees: min_angle,
            volume,
        }
    }

    /// Every edge shared by exactly two consistently oriented triangles, every vertex one fan.
    pub fn is_closed_manifold(&self) -> bool {
        self.boundary_edges == 0 && self.nonmanifold_edges == 0 && self.nonmanifold_vertices == 0
    }
}

/// Polynomial smooth minimum: equals `min(a, b)` when they differ by more than `k`.
fn smooth_min(a: f64, b: f64, k: f64) -> f64 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// Signed distance to a capsule with radius `r1` at `a` and `r2` at `b` (Inigo Quilez).
fn round_cone(p: DVec3, a: DVec3, b: DVec3, r1: f64, r2: f64) -> f64 {
    let ba = b - a;
    let l2 = ba.length_squared();
    let rr = r1 - r2;
    let a2 = l2 - rr * rr;
    let il2 = 1.0 / l2;
    let pa = p - a;
    let y = pa.dot(ba);
    let z = y - l2;
    let x2 = (pa * l2 - ba * y).length_squared();
    let y2 = y * y * l2;
    let z2 = z * z * l2;
    let k = sign(rr) * rr * rr * x2;
    if sign(z) * a2 * z2 > k {
        return (x2 + z2).sqrt() * il2 - r2;
    }
    if sign(y) * a2 * y2 < k {
        return (x2 + y2).sqrt() * il2 - r1;
    }
    ((x2 * a2 * il2).sqrt() + y * rr) * il2 - r1
}

/// Signed distance to a rounded plate: the segment `a`-`b` (both at x = 0) swept along X over
/// `[-half_width, half_width]`, thickened by `radius`.
fn plate(p: DVec3, a: DVec3, b: DVec3, half_width: f64, radius: f64) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
    let on_segment = a + ab * t;
    let closest = DVec3::new(p.x.clamp(-half_width, half_width), on_segment.y, on_segment.z);
    p.distance(closest) - radius
}

fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_of_primitives() {
        let a = DVec3::ZERO;
        let b = DVec3::new(0.0, 1.0, 0.0);
        assert!((round_cone(DVec3::new(0.5, 0.5, 0.0), a, b, 0.2, 0.2) - 0.3).abs() < 1e-12);
        assert!((round_cone(DVec3::new(0.0, -0.5, 0.0), a, b, 0.2, 0.1) - 0.3).abs() < 1e-12);
        assert!((round_cone(DVec3::new(0.0, 1.5, 0.0), a, b, 0.2, 0.1) - 0.4).abs() < 1e-12);
        assert!(round_cone(DVec3::new(0.1, 0.5, 0.0), a, b, 0.2, 0.1) < 0.0);
        assert!((plate(DVec3::new(0.0, 0.5, 0.3), a, b, 0.2, 0.05) - 0.25).abs() < 1e-12);
        assert!((plate(DVec3::new(0.5, 0.5, 0.0), a, b, 0.2, 0.05) - 0.25).abs() < 1e-12);
        assert!((plate(DVec3::new(0.1, 0.5, 0.01), a, b, 0.2, 0.05) + 0.04).abs() < 1e-12);
    }

    #[test]
    fn sphere_meshes_closed_and_outward() {
        let field = |p: DVec3| p.length() - 0.5;
        let mesh = surface_nets(&field, (DVec3::splat(-0.6), DVec3::splat(0.6)), 0.05, DVec3::ZERO);
        let check = MeshCheck::of(&mesh.positions, &mesh.triangles);
        assert!(check.is_closed_manifold(), "{check:?}");
        assert_eq!(check.components, 1);
        let exact = 4.0 / 3.0 * std::f64::consts::PI * 0.125;
        assert!(
            (check.volume - exact).abs() < 0.03 * exact,
            "{} vs {exact}",
            check.volume
        );
    }

    #[test]
    fn simple_cells() {
        assert!(cell_is_simple(0) && cell_is_simple(0xff));
        assert!(cell_is_simple(0b0000_0001)); // one corner
        assert!(cell_is_simple(0b0000_0011)); // an edge
        assert!(cell_is_simple(0b0000_1111)); // a face
        assert!(!cell_is_simple(0b0000_1001)); // a face diagonal: checkerboard face
        assert!(!cell_is_simple(0b1000_0001)); // opposite corners: two pieces
        assert!(!cell_is_simple(!0b1000_0001u8)); // and its complement
    }

    #[test]
    fn features_thinner_than_a_cell_still_mesh_as_manifolds() {
        // Two spheres half a cell apart, and a plate 0.6 cells thick, tilted against the grid.
        let cell = 0.05;
        let spheres = |p: DVec3| {
            (p - DVec3::new(-0.2125, 0.0, 0.0))
                .length()
                .min((p - DVec3::new(0.2125, 0.01, 0.0)).length())
                - 0.2
        };
        let plate = |p: DVec3| {
            let n = DVec3::new(0.3, 1.0, 0.2).normalize();
            (p.dot(n).abs() - 0.015).max(p.length() - 0.4)
        };
        for (name, field) in [("spheres", &spheres as &dyn Fn(DVec3) -> f64), ("plate", &plate)] {
            for k in 0..5 {
                let shift = DVec3::new(0.13, 0.29, 0.41) * (k as f64 * 0.2) * cell;
                let mesh = surface_nets(field, (DVec3::splat(-0.5), DVec3::splat(0.5)), cell, shift);
                let check = MeshCheck::of(&mesh.positions, &mesh.triangles);
                assert!(check.is_closed_manifold(), "{name} shift {k}: {check:?}");
            }
        }
    }

    #[test]
    fn mesh_check_finds_holes_and_pieces() {
        let p = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z, DVec3::ONE * 5.0];
        // A tetrahedron missing one face, plus an unused vertex.
        let t = vec![[0, 2, 1], [0, 1, 3], [1, 2, 3]];
        let c = MeshCheck::of(&p, &t);
        assert_eq!(c.boundary_edges, 3);
        assert_eq!(c.components, 2);
        assert!(!c.is_closed_manifold());
        let mut closed = t.clone();
        closed.push([0, 3, 2]);
        let c = MeshCheck::of(&p[..4], &closed);
        assert!(c.is_closed_manifold() && c.components == 1 && c.volume > 0.0, "{c:?}");
        closed.push([0, 3, 2]);
        assert_eq!(MeshCheck::of(&p[..4], &closed).nonmanifold_edges, 3);
    }
}

#[cfg(test)]
mod performer_mesh_tests {
    use super::*;

    #[test]
    fn performer_mesh_is_one_closed_surface() {
        let skeleton = Skeleton::humanoid();
        let shape = BodyShape::performer(&skeleton);
        for target in [2000, 5000] {
            let mesh = mesh_performer(&shape, target).unwrap();
            let check = MeshCheck::of(&mesh.positions, &mesh.triangles);
            eprintln!("target {target}: cell {:.4} {check:?}", mesh.cell_size);
            assert!(check.is_closed_manifold() && check.components == 1 && check.degenerate_triangles == 0);
            assert!(check.volume > 0.0);
            let n = mesh.positions.len() as f64;
            assert!(
                (n - target as f64).abs() < 0.15 * target as f64,
                "{n} vertices for {target}"
            );
        }
    }
}
