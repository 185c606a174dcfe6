//! A synthetic walking tube: an inextensible rod with rings around it that bends back and forth
//! (a "walk" and a "run" with root motion, the run starting a quarter cycle later) and hops (a
//! "jump"). Its clips play the role of captured locomotion in tests and benchmarks of the motion
//! stage: large per-triangle rotations between the sources, known speeds, a cycle offset that
//! alignment must find. [`crate::limb`] is the editing counterpart.

use std::f32::consts::{PI, TAU};

use surfpack_formats::RootKey;

use crate::character::{Character, Sequence};

/// Frames per second of every tube clip.
pub const FPS: f32 = 30.0;
/// Length of the rod (m).
pub const LENGTH: f32 = 1.8;

/// Resolution of the tube.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tube {
    /// Rings along the rod.
    pub rings: usize,
    /// Vertices around each ring.
    pub segments: usize,
}

impl Tube {
    pub fn vertex_count(&self) -> usize {
        self.rings * self.segments
    }

    /// The tube bent by `amplitude * sin(phase)` (radians at the top), rings perpendicular to
    /// the centre line, lifted by `lift`.
    pub fn frame(&self, amplitude: f32, phase: f32, lift: f32) -> Vec<[f32; 3]> {
        let bend = amplitude * phase.sin();
        let dh = LENGTH / (self.rings - 1) as f32;
        let mut centre = [0.0f32, lift];
        let mut out = Vec::with_capacity(self.vertex_count());
        for r in 0..self.rings {
            let angle = bend * r as f32 / (self.rings - 1) as f32;
            if r > 0 {
                centre[0] += angle.sin() * dh;
                centre[1] += angle.cos() * dh;
            }
            // Ring in the plane perpendicular to the tangent (sin a, cos a, 0).
            let normal = [angle.cos(), -angle.sin()];
            for s in 0..self.segments {
                let t = s as f32 / self.segments as f32 * TAU;
                let (c, z) = (0.15 * t.cos(), 0.15 * t.sin());
                out.push([centre[0] + normal[0] * c, centre[1] + normal[1] * c, z]);
            }
        }
        out
    }

    pub fn triangles(&self) -> Vec<[u32; 3]> {
        let mut t = Vec::new();
        for r in 0..self.rings - 1 {
            for s in 0..self.segments {
                let a = (r * self.segments + s) as u32;
                let b = (r * self.segments + (s + 1) % self.segments) as u32;
                let (c, d) = (a + self.segments as u32, b + self.segments as u32);
                t.push([a, b, d]);
                t.push([a, d, c]);
            }
        }
        t
    }

    /// One looping gait cycle: `frames` frames, bend `amplitude`, forward `speed` m/s, starting
    /// at gait phase `offset` (in cycles).
    pub fn gait(&self, name: &str, frames: usize, amplitude: f32, speed: f32, offset: f32) -> Sequence {
        Sequence {
            name: name.into(),
            fps: FPS,
            looping: true,
            frames: (0..frames)
                .map(|f| self.frame(amplitude, (f as f32 / frames as f32 + offset) * TAU, 0.0))
                .collect(),
            root_motion: Some(forward(speed, frames)),
        }
    }

    /// A 24-frame hop forward at 1.5 m/s, 0.4 m high, that does not loop.
    pub fn jump(&self) -> Sequence {
        let frames = 24;
        Sequence {
            name: "jump".into(),
            fps: FPS,
            looping: false,
            frames: (0..frames)
                .map(|f| {
                    let t = f as f32 / (frames - 1) as f32;
                    self.frame(0.3, t * TAU, 0.4 * (t * PI).sin())
                })
                .collect(),
            root_motion: Some(forward(1.5, frames)),
        }
    }

    /// Walk (1.2 m/s), run (3.5 m/s, a quarter cycle later) and jump.
    pub fn character(&self, name: &str) -> Character {
        Character {
            name: name.into(),
            vertex_count: self.vertex_count(),
            triangles: self.triangles(),
            uvs: None,
            source_vertices: None,
            sequences: vec![
                self.gait("walk", 30, 0.5, 1.2, 0.0),
                self.gait("run", 20, 1.2, 3.5, 0.25),
                self.jump(),
            ],
        }
    }
}

/// Root keys moving along +Z at `speed` m/s.
fn forward(speed: f32, frames: usize) -> Vec<RootKey> {
    (0..frames)
        .map(|f| RootKey {
            translation: [0.0, 0.0, speed * f as f32 / FPS],
            yaw: 0.0,
        })
        .collect()
}
