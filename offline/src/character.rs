//! The builder's in-memory form of a character: one triangle topology shared by every frame of
//! every sequence. Importers produce it, the synthetic performer produces it, the algorithms of
//! the method consume and produce it, and `pack` turns it into a pack file.

/// Placement of the character's root in the world at one frame (ground-plane translation and
/// heading). Positions stored in a [`Sequence`] with root motion are relative to this root.
pub use surfpack_formats::RootKey;

/// A character: topology plus named sequences of frames.
#[derive(Debug, Clone, PartialEq)]
pub struct Character {
    pub name: String,
    pub vertex_count: usize,
    /// Counter-clockwise triangles (indices into the vertex arrays).
    pub triangles: Vec<[u32; 3]>,
    /// Optional per-vertex texture coordinates.
    pub uvs: Option<Vec<[f32; 2]>>,
    /// For each vertex of the source files before welding, the vertex it was welded into. Lets
    /// exports restore the original vertex layout.
    pub source_vertices: Option<Vec<u32>>,
    pub sequences: Vec<Sequence>,
}

/// One captured or generated motion of a character.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequence {
    pub name: String,
    /// Frames per second of `frames`.
    pub fps: f32,
    /// Whether the last frame flows back into the first.
    pub looping: bool,
    /// `frames[f][v]` is vertex `v` at frame `f`; every frame has `vertex_count` vertices.
    pub frames: Vec<Vec<[f32; 3]>>,
    /// Optional root placement per frame (same length as `frames`).
    pub root_motion: Option<Vec<RootKey>>,
}

impl Character {
    /// Finds a sequence by name.
    pub fn sequence(&self, name: &str) -> Option<&Sequence> {
        self.sequences.iter().find(|s| s.name == name)
    }
}

impl Sequence {
    /// Duration in seconds as played: a looping clip includes the step from the last frame back
    /// to the first.
    pub fn duration(&self) -> f32 {
        let n = self.frames.len() as f32;
        if self.looping {
            n / self.fps
        } else {
            (n - 1.0).max(0.0) / self.fps
        }
    }
}
