//! Frames back out as files for other tools: OBJ sequences ([`obj`]), glTF 2.0 binaries with one
//! morph target per frame ([`glb`]) and PC2 point caches ([`pc2`]).
//!
//! Every writer takes an [`ExportClip`]: the welded topology the pack plays, the source's render
//! layout (its vertices split at seams, with texture coordinates and colours) and the clip's
//! frames. Files are written atomically ([`surfpack_formats::write::write_atomic`]).

pub mod glb;
pub mod obj;
pub mod pc2;

use crate::character::{Character, RenderLayout, RootKey, Sequence};

/// One clip of a character, ready to write.
#[derive(Debug, Clone, Copy)]
pub struct ExportClip<'a> {
    /// The character's name.
    pub character: &'a str,
    /// The clip's name.
    pub name: &'a str,
    pub fps: f32,
    pub looping: bool,
    /// Counter-clockwise triangles over the positions of `frames`.
    pub triangles: &'a [[u32; 3]],
    /// Render vertices and attributes; its triangles parallel `triangles`.
    pub render: &'a RenderLayout,
    /// `frames[f][v]`: vertex `v` at frame `f`, relative to the root when there is root motion.
    pub frames: &'a [Vec<[f32; 3]>],
    /// Root placement per frame.
    pub root_motion: Option<&'a [RootKey]>,
}

impl<'a> ExportClip<'a> {
    /// `sequence` of `character` with `render` (e.g. [`Character::render_or_identity`]).
    pub fn of(character: &'a Character, sequence: &'a Sequence, render: &'a RenderLayout) -> ExportClip<'a> {
        ExportClip {
            character: &character.name,
            name: &sequence.name,
            fps: sequence.fps,
            looping: sequence.looping,
            triangles: &character.triangles,
            render,
            frames: &sequence.frames,
            root_motion: sequence.root_motion.as_deref(),
        }
    }

    /// Frame `f` in world space: the root's yaw about +Y, then its translation.
    pub fn world_frame(&self, f: usize) -> Vec<[f32; 3]> {
        let root = self.root_motion.map(|r| r[f]).unwrap_or_default();
        self.frames[f].iter().map(|&p| place(root, p)).collect()
    }
}

/// `root` applied to a root-relative position (yaw about +Y, then translation).
pub fn place(root: RootKey, p: [f32; 3]) -> [f32; 3] {
    let (s, c) = root.yaw.sin_cos();
    [
        root.translation[0] + c * p[0] + s * p[2],
        root.translation[1] + p[1],
        root.translation[2] - s * p[0] + c * p[2],
    ]
}

/// Which vertices a file lists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VertexLayout {
    /// One vertex per position of the pack (seams closed; attributes per corner where the format
    /// allows it, as OBJ's `vt` does).
    Welded,
    /// One vertex per render vertex, as the source file had them (glTF always is).
    Render,
}

/// Area-weighted unit normals of `positions` (one per position).
pub fn normals(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut out = vec![[0.0; 3]; positions.len()];
    surfpack_runtime::vertex_normals(positions, triangles.iter().copied(), &mut out);
    out
}

/// A pack's clip decoded for export (owned, so an [`ExportClip`] can borrow it).
#[derive(Debug, Clone, PartialEq)]
pub struct DecodedClip {
    pub character: String,
    pub name: String,
    pub fps: f32,
    pub looping: bool,
    pub triangles: Vec<[u32; 3]>,
    /// The pack's render layout, or one render vertex per vertex when it has none.
    pub render: RenderLayout,
    /// `true` when the pack stores a render layout.
    pub has_render_layout: bool,
    pub frames: Vec<Vec<[f32; 3]>>,
    pub root_motion: Option<Vec<RootKey>>,
}

impl DecodedClip {
    /// Decodes frames `frames` of clip `index` of `pack`. A partial range does not loop.
    pub fn decode(
        pack: &surfpack_runtime::Pack,
        index: usize,
        frames: std::ops::Range<usize>,
    ) -> crate::error::Result<DecodedClip> {
        use crate::error::Error;
        use surfpack_formats::rkyv;
        let clip = pack
            .clip(index)
            .ok_or_else(|| Error::invalid(format!("the pack has no clip {index}")))?;
        if frames.end > clip.frame_count() || frames.start >= frames.end {
            return Err(Error::invalid(format!(
                "frames {frames:?} of clip '{}', which has frames 0..{}",
                clip.name(),
                clip.frame_count()
            )));
        }
        let triangles: Vec<[u32; 3]> = pack.triangles().collect();
        let stored = pack.archive().topology.render.as_ref();
        let render = match stored {
            Some(r) => rkyv::deserialize::<RenderLayout, rkyv::rancor::Error>(r)
                .map_err(|e| Error::invalid(format!("the render layout does not read back: {e}")))?,
            None => crate::character::identity_layout(pack.vertex_count(), &triangles),
        };
        let mut scratch = surfpack_runtime::ScratchBuffer::for_pack(pack);
        let mut decoded = Vec::with_capacity(frames.len());
        for f in frames.clone() {
            let mut positions = vec![[0.0f32; 3]; pack.vertex_count()];
            clip.decode_frame(f, &mut scratch.get(), &mut positions)
                .map_err(|e| Error::invalid(format!("clip '{}' frame {f}: {e}", clip.name())))?;
            decoded.push(positions);
        }
        let root_motion = clip
            .has_root_motion()
            .then(|| frames.clone().filter_map(|f| clip.root_key(f)).collect());
        Ok(DecodedClip {
            character: pack.name().to_string(),
            name: clip.name().to_string(),
            fps: clip.fps(),
            looping: clip.looping() && frames.len() == clip.frame_count(),
            triangles,
            render,
            has_render_layout: stored.is_some(),
            frames: decoded,
            root_motion,
        })
    }

    /// The clip as the writers take it.
    pub fn as_export(&self) -> ExportClip<'_> {
        ExportClip {
            character: &self.character,
            name: &self.name,
            fps: self.fps,
            looping: self.looping,
            triangles: &self.triangles,
            render: &self.render,
            frames: &self.frames,
            root_motion: self.root_motion.as_deref(),
        }
    }
}
