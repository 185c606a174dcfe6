//! A synthetic bending limb: a closed tube (an arm) that flexes at an elbow while a "biceps"
//! bulges on the inner side. Its frames play the role of a captured sequence in tests and
//! benchmarks of the editing algorithms: the deformation is natural (centre line keeps its
//! length, the muscle grows with the bend) and not reproducible by plain Laplacian editing.

use std::f64::consts::PI;

use glam::{DQuat, DVec3};

use crate::character::{Character, Sequence};

/// Shape and resolution of the limb.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimbSpec {
    /// Rings of vertices along the limb.
    pub rings: usize,
    /// Vertices around each ring.
    pub segments: usize,
    /// Frames of the flex cycle.
    pub frames: usize,
    /// Largest elbow angle of the cycle, radians.
    pub max_angle: f64,
}

impl LimbSpec {
    /// About `vertices` vertices with near-square quads.
    pub fn with_vertex_count(vertices: usize, frames: usize) -> Self {
        // rings * segments ~ vertices, rings / segments ~ length / circumference (2 / 1.26).
        let segments = ((vertices as f64 / 1.6).sqrt().round() as usize).max(6);
        let rings = ((vertices - 2) / segments).max(4);
        Self {
            rings,
            segments,
            frames,
            max_angle: 0.6 * PI,
        }
    }

    /// Vertex count of the generated mesh.
    pub fn vertex_count(&self) -> usize {
        self.rings * self.segments + 2
    }
}

impl Default for LimbSpec {
    fn default() -> Self {
        Self {
            rings: 60,
            segments: 32,
            frames: 24,
            max_angle: 0.6 * PI,
        }
    }
}

const LENGTH: f64 = 2.0;
const RADIUS: f64 = 0.2;
/// Where the elbow's arc starts along the centre line, and its length.
const ELBOW_START: f64 = 0.8;
const ELBOW_ARC: f64 = 0.45;

/// The elbow angle at frame f of the looping flex cycle (0 at frame 0).
pub fn elbow_angle(spec: &LimbSpec, frame: usize) -> f64 {
    spec.max_angle * 0.5 * (1.0 - (2.0 * PI * frame as f64 / spec.frames as f64).cos())
}

/// Centre of the centre line at arc length s, and the rotation of the cross-section there, for
/// an elbow bent by `angle` toward the horizontal direction `bend` (unit, perpendicular to +Y).
fn centre_line(s: f64, angle: f64, bend: DVec3) -> (DVec3, DQuat) {
    if s <= ELBOW_START || angle.abs() < 1e-9 {
        return (DVec3::new(0.0, s, 0.0), DQuat::IDENTITY);
    }
    // The elbow is an arc of radius rho in the plane of +Y and `bend`.
    let rho = ELBOW_ARC / angle;
    let axis = DVec3::Y.cross(bend).normalize();
    let arc = |phi: f64| {
        (
            bend * (rho * (1.0 - phi.cos())) + DVec3::Y * (ELBOW_START + rho * phi.sin()),
            DQuat::from_axis_angle(axis, phi),
        )
    };
    if s <= ELBOW_START + ELBOW_ARC {
        return arc(angle * (s - ELBOW_START) / ELBOW_ARC);
    }
    let (end, rotation) = arc(angle);
    (end + rotation * DVec3::Y * (s - ELBOW_START - ELBOW_ARC), rotation)
}

/// Vertex positions of the limb with the elbow bent by `angle` toward the horizontal direction
/// at `direction` radians about +Y from +X; `bulge` in [0, 1] scales the muscle.
pub fn limb_positions(spec: &LimbSpec, angle: f64, direction: f64, bulge: f64) -> Vec<DVec3> {
    let bend = DVec3::new(direction.cos(), 0.0, -direction.sin());
    let mut out = Vec::with_capacity(spec.vertex_count());
    for i in 0..spec.rings {
        let s = LENGTH * i as f64 / (spec.rings - 1) as f64;
        let (c, rotation) = centre_line(s, angle, bend);
        // Ends are rounded a little so the caps are not flat discs.
        let end_taper = (1.0 - ((s - LENGTH / 2.0).abs() / (LENGTH / 2.0)).powi(8))
            .max(0.0)
            .sqrt()
            .max(0.35);
        // The muscle sits on the inner side of the upper arm.
        let muscle = 0.45 * bulge * (-((s - 0.55) / 0.2).powi(2)).exp();
        for a in 0..spec.segments {
            let alpha = 2.0 * PI * a as f64 / spec.segments as f64;
            let radial = DVec3::new(alpha.cos(), 0.0, alpha.sin());
            let inner = radial.dot(bend).max(0.0).powi(2);
            let r = RADIUS * end_taper * (1.0 + muscle * inner);
            out.push(c + rotation * radial * r);
        }
    }
    let (first, _) = centre_line(0.0, angle, bend);
    let (last, rotation) = centre_line(LENGTH, angle, bend);
    out.push(first - DVec3::Y * 0.02);
    out.push(last + rotation * DVec3::Y * 0.02);
    out
}

/// Closed, consistently oriented triangles (outward normals).
pub fn limb_triangles(spec: &LimbSpec) -> Vec<[u32; 3]> {
    let (rings, seg) = (spec.rings as u32, spec.segments as u32);
    let v = |i: u32, a: u32| i * seg + a % seg;
    let mut tris = Vec::new();
    for i in 0..rings - 1 {
        for a in 0..seg {
            tris.push([v(i, a), v(i + 1, a), v(i + 1, a + 1)]);
            tris.push([v(i, a), v(i + 1, a + 1), v(i, a + 1)]);
        }
    }
    let (bottom, top) = (rings * seg, rings * seg + 1);
    for a in 0..seg {
        tris.push([bottom, v(0, a), v(0, a + 1)]);
        tris.push([top, v(rings - 1, a + 1), v(rings - 1, a)]);
    }
    // Orient outward whatever the winding convention above produced.
    let rest = limb_positions(spec, 0.0, 0.0, 0.0);
    if crate::measures::volume(&rest, &tris) < 0.0 {
        tris.iter_mut().for_each(|t| t.swap(1, 2));
    }
    tris
}

/// A character with two looping sequences: `flex` bends the elbow from 0 to `max_angle` toward
/// +X and back, `reach` bends it to 0.7 of that toward a direction that turns from +Z to -X.
/// The muscle bulges with the bend.
pub fn limb_character(spec: &LimbSpec) -> Character {
    let flex = (0..spec.frames)
        .map(|f| {
            let angle = elbow_angle(spec, f);
            crate::laplacian::to_f32_frame(&limb_positions(spec, angle, 0.0, angle / spec.max_angle))
        })
        .collect();
    let reach = (0..spec.frames)
        .map(|f| {
            let angle = 0.7 * elbow_angle(spec, f);
            let direction = 0.5 * PI + 0.5 * PI * f as f64 / spec.frames as f64;
            crate::laplacian::to_f32_frame(&limb_positions(spec, angle, direction, angle / spec.max_angle))
        })
        .collect();
    let sequence = |name: &str, frames| Sequence {
        name: name.into(),
        fps: 24.0,
        looping: true,
        frames,
        root_motion: None,
    };
    Character {
        name: "limb".into(),
        vertex_count: spec.vertex_count(),
        triangles: limb_triangles(spec),
        uvs: None,
        source_vertices: None,
        sequences: vec![sequence("flex", flex), sequence("reach", reach)],
    }
}

/// Vertices whose ring lies within [from, to] of the limb's length (0 base, 1 tip), including
/// the cap centres at the ends.
pub fn ring_vertices(spec: &LimbSpec, from: f64, to: f64) -> Vec<usize> {
    let mut out = Vec::new();
    for i in 0..spec.rings {
        let s = i as f64 / (spec.rings - 1) as f64;
        if s >= from && s <= to {
            out.extend((0..spec.segments).map(|a| i * spec.segments + a));
        }
    }
    if from <= 0.0 {
        out.push(spec.rings * spec.segments);
    }
    if to >= 1.0 {
        out.push(spec.rings * spec.segments + 1);
    }
    out
}
