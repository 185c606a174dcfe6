//! The pack's contents, version 1. The owned types here are what the builder fills in; rkyv
//! derives the `Archived*` twins the runtime reads in place.
//!
//! Versioning rule: a change to any type in this file changes the archive layout, so it bumps
//! [`crate::FORMAT_VERSION`]. Later sections (learned bases, parametric spaces, the transition
//! graph) arrive as new optional fields of [`PackV1`]'s successor; a reader refuses versions it
//! does not know, naming both.

use alloc::string::String;
use alloc::vec::Vec;
use rkyv::{Archive, Deserialize, Serialize};

/// The root of a version-1 pack.
#[derive(Archive, Serialize, Deserialize, Debug, Clone, PartialEq)]
#[rkyv(derive(Debug))]
pub struct PackV1 {
    /// The character's name.
    pub name: String,
    pub topology: Topology,
    pub clips: Vec<Clip>,
}

/// The triangle topology shared by every frame of every clip.
#[derive(Archive, Serialize, Deserialize, Debug, Clone, PartialEq)]
#[rkyv(derive(Debug))]
pub struct Topology {
    pub vertex_count: u32,
    /// Counter-clockwise triangles, indices below `vertex_count`.
    pub triangles: Vec<[u32; 3]>,
    /// Optional texture coordinates, one per vertex.
    pub uvs: Option<Vec<[f32; 2]>>,
    /// Optional map from the source file's vertices (before welding) to pack vertices, so an
    /// export can restore the original layout. Entries are below `vertex_count`.
    pub source_vertices: Option<Vec<u32>>,
}

/// One playable clip.
#[derive(Archive, Serialize, Deserialize, Debug, Clone, PartialEq)]
#[rkyv(derive(Debug))]
pub struct Clip {
    pub name: String,
    /// Frames per second, finite and positive.
    pub fps: f32,
    /// Number of stored frames, at least 1.
    pub frame_count: u32,
    /// Whether the last frame flows back into the first.
    pub looping: bool,
    /// Optional root placement per frame (`frame_count` entries). Positions are relative to it.
    pub root_motion: Option<Vec<RootKey>>,
    pub positions: PositionEncoding,
}

/// Where the character's root is at one frame: ground-plane translation and heading (radians
/// about +Y).
#[derive(Archive, Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Default)]
#[rkyv(derive(Debug))]
pub struct RootKey {
    pub translation: [f32; 3],
    pub yaw: f32,
}

/// How a clip's vertex positions are stored. New encodings are new variants (and a new format
/// version).
#[derive(Archive, Serialize, Deserialize, Debug, Clone, PartialEq)]
#[rkyv(derive(Debug))]
pub enum PositionEncoding {
    /// Each coordinate quantized to u16 against the clip's bounds.
    QuantizedU16(QuantizedPositions),
}

/// `value = min[axis] + q * step[axis]`, `q` in `0..=65535`. Frame-major: frame `f`, vertex `v`,
/// axis `a` is `data[(f * vertex_count + v) * 3 + a]`.
#[derive(Archive, Serialize, Deserialize, Debug, Clone, PartialEq)]
#[rkyv(derive(Debug))]
pub struct QuantizedPositions {
    pub min: [f32; 3],
    /// `(max - min) / 65535` per axis; finite and non-negative.
    pub step: [f32; 3],
    pub data: Vec<u16>,
}

impl Clip {
    /// Largest quantization step of the clip's positions.
    pub fn max_step(&self) -> f32 {
        match &self.positions {
            PositionEncoding::QuantizedU16(q) => q.max_step(),
        }
    }
}

impl QuantizedPositions {
    /// Largest quantization step of the three axes: the decoding error is at most half of it.
    pub fn max_step(&self) -> f32 {
        self.step[0].max(self.step[1]).max(self.step[2])
    }
}

impl ArchivedQuantizedPositions {
    /// Decodes one position.
    #[inline]
    pub fn decode(&self, index: usize) -> [f32; 3] {
        let d = &self.data[index * 3..index * 3 + 3];
        core::array::from_fn(|a| self.min[a].to_native() + d[a].to_native() as f32 * self.step[a].to_native())
    }
}

impl ArchivedClip {
    /// Duration in seconds as played: a looping clip includes the step from the last frame back
    /// to the first.
    pub fn duration(&self) -> f32 {
        let n = self.frame_count.to_native() as f32;
        let fps = self.fps.to_native();
        if self.looping {
            n / fps
        } else {
            (n - 1.0) / fps
        }
    }

    /// The quantized positions (the only encoding of version 1).
    pub fn quantized(&self) -> &ArchivedQuantizedPositions {
        match &self.positions {
            ArchivedPositionEncoding::QuantizedU16(q) => q,
        }
    }

    /// The root placement at `frame`, when the clip has root motion.
    pub fn root_key(&self, frame: usize) -> Option<RootKey> {
        let keys = self.root_motion.as_ref()?;
        let k = keys.get(frame)?;
        Some(RootKey {
            translation: k.translation.map(|v| v.to_native()),
            yaw: k.yaw.to_native(),
        })
    }
}
