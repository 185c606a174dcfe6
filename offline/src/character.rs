//! The builder's in-memory form of a character: one triangle topology shared by every frame of
//! every sequence. Importers produce it, the synthetic performer produces it, the algorithms of
//! the method consume and produce it, and `pack` turns it into a pack file.

/// Placement of the character's root in the world at one frame (ground-plane translation and
/// heading). Positions stored in a [`Sequence`] with root motion are relative to this root.
pub use surfpack_formats::RootKey;

/// The source's render vertices and their attributes (see [`Character::render`]).
pub use surfpack_formats::{RenderLayout, Texture};

/// A character: topology plus named sequences of frames.
#[derive(Debug, Clone, PartialEq)]
pub struct Character {
    pub name: String,
    pub vertex_count: usize,
    /// Counter-clockwise triangles (indices into the vertex arrays).
    pub triangles: Vec<[u32; 3]>,
    /// How the source drew the surface: its vertices as split at UV and colour seams, each
    /// showing one of the (welded) vertices above, with texture coordinates, colours and a
    /// base-colour texture. Welding keeps it in step, so exports give the source's attributes
    /// back exactly. `None` when the source had none and was not welded.
    pub render: Option<RenderLayout>,
    pub sequences: Vec<Sequence>,
    /// How the source placed the vertices when it was skinned (a glTF skin): sequences that
    /// still carry their [`Sequence::joints`] can be stored as joints per frame instead of
    /// vertices. `None` for every other source.
    pub skinning: Option<Skinning>,
}

/// Linear blend skinning as a skinned source has it: vertex `v` at frame `f` of a sequence with
/// [`Sequence::joints`] is `sum over (j, w) in influences[v] of w * joints[f][j] * bind[v]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Skinning {
    pub joint_count: usize,
    /// Each vertex before skinning.
    pub bind: Vec<[f32; 3]>,
    /// Each vertex's joints and weights (as the source gave them, zero weights left out).
    pub influences: Vec<Vec<(u32, f32)>>,
}

/// A joint's affine map at one frame, column-major 3 x 4: the images of the x, y and z axes,
/// then the translation.
pub type JointPose = [f32; 12];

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
    /// The skinned source's joints per frame ([`Character::skinning`]; same length as
    /// `frames`). A stage that changes the frames drops them; the encoder uses them only where
    /// skinning reproduces the frames within the tolerance.
    pub joints: Option<Vec<Vec<JointPose>>>,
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

impl Character {
    /// The render layout, or one render vertex per vertex without attributes when the character
    /// has none (what an export writes for a synthetic character).
    pub fn render_or_identity(&self) -> RenderLayout {
        self.render
            .clone()
            .unwrap_or_else(|| identity_layout(self.vertex_count, &self.triangles))
    }
}

impl Character {
    /// Numbers the vertices in the order the render layout's vertices first show them (those
    /// none shows keep their order, after), so that the pack's position map is mostly "the next
    /// vertex" (docs/FORMAT.md "First-use lists") and nearby vertices get nearby numbers (the
    /// vertex parents then fit a byte). Every per-vertex array is permuted with them; nothing
    /// a frame shows changes. A no-op without a render layout. Returns each vertex's new
    /// number.
    pub fn number_vertices_by_first_use(&mut self) -> Vec<u32> {
        let n = self.vertex_count;
        let Some(render) = self.render.as_mut() else {
            return (0..n as u32).collect();
        };
        let mut new_of = vec![u32::MAX; n];
        let mut old_of = Vec::with_capacity(n);
        for v in render.position.iter().map(|&v| v as usize).chain(0..n) {
            if v < n && new_of[v] == u32::MAX {
                new_of[v] = old_of.len() as u32;
                old_of.push(v);
            }
        }
        if old_of.iter().copied().eq(0..n) {
            return new_of;
        }
        let renumber = |v: &mut u32| *v = new_of.get(*v as usize).copied().unwrap_or(*v);
        render.position.iter_mut().for_each(renumber);
        self.triangles.iter_mut().flatten().for_each(renumber);
        for seq in &mut self.sequences {
            for frame in &mut seq.frames {
                *frame = old_of.iter().map(|&v| frame[v]).collect();
            }
        }
        if let Some(skin) = &mut self.skinning {
            skin.bind = old_of.iter().map(|&v| skin.bind[v]).collect();
            skin.influences = old_of
                .iter()
                .map(|&v| std::mem::take(&mut skin.influences[v]))
                .collect();
        }
        new_of
    }
}

/// One render vertex per vertex, no attributes, base colour white.
pub fn identity_layout(vertex_count: usize, triangles: &[[u32; 3]]) -> RenderLayout {
    RenderLayout {
        position: (0..vertex_count as u32).collect(),
        triangles: triangles.to_vec(),
        uvs: None,
        colors: None,
        base_color: [1.0; 4],
        texture: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbering_by_first_use_moves_every_per_vertex_array_and_shows_the_same_corners() {
        // Four vertices; the render layout shows 3, 1, 3 (a seam), 0, 2 in that order.
        let position = vec![3, 1, 3, 0, 2];
        let render_triangles = vec![[0, 1, 3], [2, 3, 4]];
        let triangles: Vec<[u32; 3]> = render_triangles
            .iter()
            .map(|t: &[u32; 3]| t.map(|r| position[r as usize]))
            .collect();
        let frame = |f: f32| (0..4).map(|v| [v as f32, f, 0.0]).collect::<Vec<_>>();
        let mut character = Character {
            name: "quad".into(),
            vertex_count: 4,
            triangles,
            render: Some(RenderLayout {
                position,
                triangles: render_triangles,
                ..identity_layout(4, &[])
            }),
            sequences: vec![Sequence {
                name: "a".into(),
                fps: 30.0,
                looping: false,
                frames: vec![frame(0.0), frame(1.0)],
                root_motion: None,
                joints: None,
            }],
            skinning: Some(Skinning {
                joint_count: 4,
                bind: frame(2.0),
                influences: (0..4).map(|v| vec![(v, 1.0)]).collect(),
            }),
        };
        let before = character.clone();
        let new_of = character.number_vertices_by_first_use();
        assert_eq!(new_of, [2, 1, 3, 0]);
        let render = character.render.as_ref().unwrap();
        assert_eq!(render.position, [0, 1, 0, 2, 3], "first uses take the next number");
        let shown = |c: &Character, t: usize, k: usize| {
            let v = c.triangles[t][k] as usize;
            let r = c.render.as_ref().unwrap().triangles[t][k] as usize;
            assert_eq!(c.render.as_ref().unwrap().position[r] as usize, v);
            let s = c.skinning.as_ref().unwrap();
            (c.sequences[0].frames[1][v], s.bind[v], s.influences[v].clone())
        };
        for t in 0..2 {
            for k in 0..3 {
                assert_eq!(shown(&character, t, k), shown(&before, t, k), "triangle {t} corner {k}");
            }
        }
    }
}
