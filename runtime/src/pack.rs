//! A validated, zero-copy view of a pack.

use crate::codec::{blend_clip, scratch_words, Scratch, MAX_SOURCES};
use crate::storage::Bulk;
use crate::{MotionView, SampleError, SpaceView};
use surfpack_formats::{
    ArchivedClip, ArchivedMotion, ArchivedPackContents, ArchivedPositionEncoding, ArchivedTransition, Checksum, Motion,
    PackError, RootKey,
};

/// A pack whose bytes passed validation. Cheap to copy; borrows the bytes (or, opened with
/// [`Pack::from_storage`], the archive and the storage).
#[derive(Clone, Copy)]
pub struct Pack<'a> {
    root: &'a ArchivedPackContents,
    bulk: Bulk<'a>,
    byte_len: usize,
    /// Bytes of the archive (the index a streaming reader keeps in memory).
    index_len: usize,
    /// The header's payload checksum (with the root's address it tells packs apart).
    checksum: u64,
    /// Where the decoded displacement modes and weights lie in scratch (laid out once at open:
    /// every frame that applies a table or bridge needs it, and laying out walks every table
    /// and bridge).
    displacements: crate::codec::DisplacementLayout,
}

impl<'a> Pack<'a> {
    /// Validates `bytes` (header, checksum, archive, semantics). The slice must be 16-byte
    /// aligned; a memory map is.
    pub fn from_bytes(bytes: &'a [u8]) -> Result<Self, PackError> {
        Self::from_bytes_with(bytes, Checksum::Verify)
    }

    /// Like [`Pack::from_bytes`], choosing whether to hash the payload.
    pub fn from_bytes_with(bytes: &'a [u8], checksum: Checksum) -> Result<Self, PackError> {
        let (root, bulk) = surfpack_formats::validate_parts(bytes, checksum)?;
        let header = surfpack_formats::Header::parse(bytes)?;
        // The bulk section starts at a multiple of 16 from the (16-byte aligned) archive.
        let words = bulk_words(bulk);
        Ok(Pack::new(
            root,
            Bulk::Mapped(words),
            bytes.len(),
            header.checksum,
            header.archive_len as usize,
        ))
    }

    pub(crate) fn new(
        root: &'a ArchivedPackContents,
        bulk: Bulk<'a>,
        byte_len: usize,
        checksum: u64,
        index_len: usize,
    ) -> Self {
        let mut pack = Pack {
            root,
            bulk,
            byte_len,
            index_len,
            checksum,
            displacements: Default::default(),
        };
        pack.displacements = crate::codec::DisplacementLayout::of(&pack);
        pack
    }

    /// Where the bulk streams are read from.
    pub(crate) fn bulk(&self) -> Bulk<'a> {
        self.bulk
    }

    /// Whether the pack reads its streams from storage ([`Pack::from_storage`]) rather than memory.
    pub fn is_streamed(&self) -> bool {
        matches!(self.bulk, Bulk::Streamed { .. })
    }

    /// Bytes of the archive: what [`Pack::from_storage`] keeps in memory.
    pub fn index_len(&self) -> usize {
        self.index_len
    }

    /// Where the decoded displacement modes and weights lie in scratch.
    pub(crate) fn displacements(&self) -> &crate::codec::DisplacementLayout {
        &self.displacements
    }

    /// Scratch words of the decoded displacement modes and weights ([`Pack::scratch_len`]).
    pub(crate) fn displacement_words(&self) -> usize {
        self.displacements.words()
    }

    /// The archived root, for tools that need every field.
    pub fn archive(&self) -> &'a ArchivedPackContents {
        self.root
    }

    /// The character's name.
    pub fn name(&self) -> &'a str {
        self.root.name.as_str()
    }

    /// Size of the pack file in bytes.
    pub fn byte_len(&self) -> usize {
        self.byte_len
    }

    pub fn vertex_count(&self) -> usize {
        self.root.topology.vertex_count.to_native() as usize
    }

    pub fn triangle_count(&self) -> usize {
        let t = &self.root.topology;
        match t.render.as_ref() {
            Some(r) if t.triangles.is_empty() => r.triangles.len() / 3,
            _ => t.triangles.len() / 3,
        }
    }

    /// All triangles as vertex indices (all below [`Pack::vertex_count`]), decoded in order
    /// (the list may be coded). A pack with a render layout stores its triangles once, in render
    /// vertices; they are mapped back here.
    pub fn triangles(&self) -> crate::render::Triangles<'a> {
        let t = &self.root.topology;
        match t.render.as_ref() {
            Some(r) if t.triangles.is_empty() => crate::render::Triangles::new(&r.triangles, Some(&r.position)),
            _ => crate::render::Triangles::new(&t.triangles, None),
        }
    }

    /// The source's render layout (split vertices with texture coordinates and colours), when
    /// the pack keeps one.
    pub fn render(&self) -> Option<crate::RenderView<'a>> {
        let layout = self.root.topology.render.as_ref()?;
        Some(crate::RenderView { layout })
    }

    pub fn clip_count(&self) -> usize {
        self.root.clips.len()
    }

    /// Clip `index`, if there is one.
    pub fn clip(&self, index: usize) -> Option<ClipView<'a>> {
        self.root.clips.get(index).map(|clip| ClipView {
            clip,
            index,
            pack: *self,
        })
    }

    /// `u32` words of [`Scratch`] to sample any motion of this pack, transitions included
    /// ([`MAX_SOURCES`] sources at once, the displacement modes of its correction tables, every
    /// weight, and two slots for bridge bases, which decode when a bridge on them first plays);
    /// 0 when every clip is on the plain u16 grid and there are no tables or bridges.
    pub fn scratch_len(&self) -> usize {
        let coded = self
            .root
            .clips
            .iter()
            .any(|c| !matches!(c.positions, ArchivedPositionEncoding::QuantizedU16(_)));
        let displacements = self.displacement_words();
        match (coded, displacements) {
            (true, d) => scratch_words(self.vertex_count(), MAX_SOURCES) + d,
            (false, 0) => 0,
            (false, d) => scratch_words(self.vertex_count(), 0) + d,
        }
    }

    /// Identifies the archive, so scratch caches of another pack are not reused.
    pub(crate) fn identity(&self) -> u64 {
        (self.root as *const ArchivedPackContents as usize as u64) ^ self.checksum
    }

    /// The index of the clip called `name`.
    pub fn find_clip(&self, name: &str) -> Option<usize> {
        self.root.clips.iter().position(|c| c.name.as_str() == name)
    }

    pub fn space_count(&self) -> usize {
        self.root.spaces.len()
    }

    /// Parametric space `index`, if there is one.
    pub fn space(&self, index: usize) -> Option<SpaceView<'a>> {
        self.root.spaces.get(index).map(|space| SpaceView {
            space,
            pack: *self,
            index,
        })
    }

    /// Motion `motion` (a clip or a space), if the pack has it.
    pub fn motion(&self, motion: Motion) -> Option<MotionView<'a>> {
        match motion {
            Motion::Clip(i) => self.clip(i as usize).map(MotionView::Clip),
            Motion::Space(i) => self.space(i as usize).map(MotionView::Space),
        }
    }

    /// The motion called `name`: a parametric space first, then a clip.
    pub fn find_motion(&self, name: &str) -> Option<Motion> {
        if let Some(i) = self.root.spaces.iter().position(|s| s.name.as_str() == name) {
            return Some(Motion::Space(i as u32));
        }
        self.find_clip(name).map(|i| Motion::Clip(i as u32))
    }

    /// The name of a motion of this pack.
    pub fn motion_name(&self, motion: Motion) -> &'a str {
        self.motion(motion).map_or("?", |m| m.name())
    }

    /// Every motion of the pack: spaces, then clips.
    pub fn motions(&self) -> impl Iterator<Item = Motion> + 'a {
        let (s, c) = (self.root.spaces.len() as u32, self.root.clips.len() as u32);
        (0..s).map(Motion::Space).chain((0..c).map(Motion::Clip))
    }

    /// The motions a user steps between: those the transition graph joins (a transition leaves
    /// or enters them), in [`Pack::motions`] order. A space's source clips that no transition
    /// reaches are left out. Without transitions, every motion.
    pub fn graph_motions(&self) -> impl Iterator<Item = Motion> + 'a {
        let transitions = &self.root.transitions;
        self.motions().filter(move |&m| {
            transitions.is_empty()
                || transitions
                    .iter()
                    .any(|t| motion_of(&t.from) == m || motion_of(&t.to) == m)
        })
    }

    pub fn transition_count(&self) -> usize {
        self.root.transitions.len()
    }

    /// Transition `index` (the archived record; `from`/`to` convert with [`motion_of`]).
    pub fn transition(&self, index: usize) -> Option<&'a ArchivedTransition> {
        self.root.transitions.get(index)
    }
}

/// The bulk section's bytes as `u16` words (little-endian targets only, see `decode.rs`).
fn bulk_words(bytes: &[u8]) -> &[u16] {
    // `validate_parts` gives a section that starts 16-byte aligned and has an even length; should
    // a caller's slice not be aligned, `align_to` gives no words and every stream reads empty.
    // SAFETY: every bit pattern is a valid u16; `align_to` keeps alignment and bounds.
    let (head, words, _) = unsafe { bytes.align_to::<u16>() };
    if head.is_empty() {
        words
    } else {
        &[]
    }
}

/// The owned [`Motion`] of an archived one.
pub fn motion_of(m: &ArchivedMotion) -> Motion {
    match m {
        ArchivedMotion::Clip(i) => Motion::Clip(i.to_native()),
        ArchivedMotion::Space(i) => Motion::Space(i.to_native()),
    }
}

/// One clip of a validated pack.
#[derive(Clone, Copy)]
pub struct ClipView<'a> {
    clip: &'a ArchivedClip,
    index: usize,
    pack: Pack<'a>,
}

impl<'a> ClipView<'a> {
    pub fn name(&self) -> &'a str {
        self.clip.name.as_str()
    }
    pub fn fps(&self) -> f32 {
        self.clip.fps.to_native()
    }
    pub fn frame_count(&self) -> usize {
        self.clip.frame_count.to_native() as usize
    }
    pub fn looping(&self) -> bool {
        self.clip.looping
    }
    /// Seconds as played (a looping clip includes the wrap from the last frame to the first).
    pub fn duration(&self) -> f32 {
        self.clip.duration()
    }
    /// Stored frames one pass over the clip covers: all `n` of a looping clip (its last frame
    /// blends back into the first), `n - 1` of one that holds its last frame.
    pub fn span(&self) -> usize {
        let n = self.frame_count();
        if self.looping() {
            n
        } else {
            n - 1
        }
    }
    /// The fractional stored frame at `phase` in `[0, 1]` of the clip.
    pub fn frame_at(&self, phase: f64) -> f64 {
        phase * self.span() as f64
    }
    /// Root placement at a stored frame, when the clip has root motion.
    pub fn root_key(&self, frame: usize) -> Option<RootKey> {
        self.clip.root_key(frame)
    }
    pub fn has_root_motion(&self) -> bool {
        self.clip.root_motion.is_some()
    }
    /// How the positions are stored (for tools; sampling goes through `ClipView::blend`).
    pub fn encoding(&self) -> &'a ArchivedPositionEncoding {
        &self.clip.positions
    }
    /// Largest grid step of the positions: the decoding error is at most half of it per
    /// coordinate.
    pub fn max_step(&self) -> f32 {
        self.clip.max_step()
    }
    /// Bounds of the clip's positions: (min, max) per axis.
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        match &self.clip.positions {
            ArchivedPositionEncoding::QuantizedU16(q) => {
                let min = q.min.map(|v| v.to_native());
                let step = q.step.map(|v| v.to_native());
                (min, core::array::from_fn(|a| min[a] + step[a] * 65535.0))
            }
            ArchivedPositionEncoding::Predictive(p) => (p.min.map(|v| v.to_native()), p.max.map(|v| v.to_native())),
            ArchivedPositionEncoding::Skinned(s) => (s.min.map(|v| v.to_native()), s.max.map(|v| v.to_native())),
            ArchivedPositionEncoding::Modal(m) => (m.min.map(|v| v.to_native()), m.max.map(|v| v.to_native())),
        }
    }
    /// Decodes stored frame `frame` into `out` (one entry per vertex).
    pub fn decode_frame(
        &self,
        frame: usize,
        scratch: &mut Scratch<'_>,
        out: &mut [[f32; 3]],
    ) -> Result<(), SampleError> {
        self.blend::<false>((frame, frame, 0.0), 1.0, scratch, 0, out)
    }
    /// `(1 - t) * frame a + t * frame b` for `(a, b, t)` into `out` (one entry per vertex): what
    /// playing between two stored frames shows.
    pub fn sample_frames(
        &self,
        frames: (usize, usize, f32),
        scratch: &mut Scratch<'_>,
        out: &mut [[f32; 3]],
    ) -> Result<(), SampleError> {
        self.blend::<false>(frames, 1.0, scratch, 0, out)
    }
    /// `out (+)= weight * ((1 - t) * frame a + t * frame b)` for `(a, b, t)`, decoding through
    /// scratch slot `source` when the clip is coded.
    pub(crate) fn blend<const ACCUMULATE: bool>(
        &self,
        frames: (usize, usize, f32),
        weight: f32,
        scratch: &mut Scratch<'_>,
        source: usize,
        out: &mut [[f32; 3]],
    ) -> Result<(), SampleError> {
        let n = self.pack.vertex_count();
        if out.len() != n {
            return Err(SampleError::WrongBufferLength {
                found: out.len(),
                expected: n,
            });
        }
        let count = self.frame_count();
        if frames.0 >= count || frames.1 >= count {
            return Err(SampleError::NoSuchFrame {
                frame: frames.0.max(frames.1),
                frames: count,
            });
        }
        scratch.bind(self.pack.identity(), self.pack.displacement_words());
        blend_clip::<ACCUMULATE>(&self.pack, self.index, self.clip, frames, weight, scratch, source, out)
    }
}
