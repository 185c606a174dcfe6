//! Decoding predictive clips (format version 4, `surfpack_formats::coding`) into caller
//! scratch, and the scratch itself.
//!
//! Each source being sampled gets a slot of scratch: the rANS decoding tables of its clip (one
//! `u32` per slot of the `1 << SCALE_BITS` range: symbol, frequency and the slot's offset from
//! the symbol's start, so a symbol costs one table read) and three decoded frames (integer grid
//! coordinates). Sampling frames `i0, i0 + 1` after `i0 - 1, i0` decodes one frame; a jump
//! decodes from the key frame before it, at most `key_interval` frames. Nothing is allocated; a
//! corrupt stream decodes to wrong positions, never out of bounds.

mod prefix;
mod runs;

use crate::decode::GridWeights;
use crate::storage::{Bulk, Stream};
use crate::SampleError;
use surfpack_formats::coding::{self, unzigzag, value_of, EXTRA_CHUNK_BITS, RANS_L, SCALE_BITS, STATES};
use surfpack_formats::rkyv::rend::u16_le;
use surfpack_formats::{ArchivedClip, ArchivedIndexList, ArchivedPositionEncoding, ArchivedPredictivePositions};

/// Runs `$body` with `$reader` reading `$stream` (a [`Stream`]), once per kind of stream so each
/// decoding loop is compiled for its source; a paged stream reports a missing page or a failed
/// read as the result.
macro_rules! with_reader {
    ($stream:expr, |$reader:ident| $body:expr) => {
        match $stream {
            Stream::Mapped(words) => {
                let $reader = Reader::new(InMemory::new(words));
                $body;
                Ok(())
            }
            Stream::Paged(mut paged) => {
                if paged.no_page() {
                    Err(SampleError::PageTooSmall {
                        found: 0,
                        needed: MIN_PAGE_WORDS,
                    })
                } else {
                    let $reader = Reader::new(Buffered::new(&mut paged));
                    $body;
                    paged.result()
                }
            }
        }
    };
}

/// Runs `$body` with `$parents` the pack's vertex parents as a [`Listed`] of their width (the
/// width dispatched once, not per entry), or `$otherwise` when the list has no such width
/// (validation refuses those for a list that has users, and gives every user a parent per
/// vertex). `$list` is the validated pack's `vertex_parents`, never another list: [`Listed`]
/// relies on validation's every entry `1..=v`.
macro_rules! with_parents {
    ($list:expr, |$parents:ident| $body:expr, $otherwise:expr) => {{
        let bytes = $list.bytes.as_slice();
        match $list.width {
            // No bytes: entry `v` is `v`, every parent is vertex 0 (a fan around it).
            0 => {
                let $parents = &Listed::<0>(bytes);
                $body
            }
            1 => {
                let $parents = &Listed::<1>(bytes);
                $body
            }
            2 => {
                let $parents = &Listed::<2>(bytes);
                $body
            }
            4 => {
                let $parents = &Listed::<4>(bytes);
                $body
            }
            _ => $otherwise,
        }
    }};
}

/// Sources a [`crate::Controller`] samples at once at most: two motions (during a blend) of up
/// to four sources each. [`crate::Pack::scratch_len`] is sized for this many.
pub const MAX_SOURCES: usize = 8;

const SLOTS_PER_TABLE: usize = 1 << SCALE_BITS;
/// Slot header: clip + 1 (0 = empty), the frame in each of the three buffers (`u32::MAX` =
/// none), and the words between the header and the tables ([`bind_slot`]).
const HEADER_WORDS: usize = 5;
/// The header word of the words before the tables.
const PAD: usize = 4;
/// Words a slot keeps besides its header, tables and frames, so that the tables and frames can
/// start where the output's 64-byte lines do (at most 15 words before the tables, each frame's
/// buffer a whole number of 16 words: [`frame_stride`]).
const ALIGN_SLACK: usize = 64;
/// Decoded frames kept per source: the pair being interpolated and the one before (for
/// [`coding::FLAG_ORDER2`]).
const BUFFERS: usize = 3;
/// One decoding entry per slot (see [`build_table`]).
const TABLE_WORDS: usize = SLOTS_PER_TABLE;
// A prefix code's decoding table takes the place of a rANS one.
const _: () = assert!(prefix::TABLE_WORDS == TABLE_WORDS);
const NO_FRAME: u32 = u32::MAX;
/// The tag of a modal clip's buffer holding its mean as positions (`f32`), no frame's tag.
const MEAN_POSITIONS: u32 = u32::MAX - 1;
/// Fewest words a page buffer may have: one 4-vertex block of two u16 frames.
pub const MIN_PAGE_WORDS: usize = 24;

/// `u32` words of scratch one source needs for a pack of `vertex_count` vertices.
pub(crate) const fn slot_words(vertex_count: usize) -> usize {
    HEADER_WORDS + 2 * TABLE_WORDS + BUFFERS * 3 * vertex_count + ALIGN_SLACK
}

/// Words from one frame buffer to the next for frames of `len` words: a whole number of 64-byte
/// lines, so that the buffers all start at the same place in a line as the first.
const fn frame_stride(len: usize) -> usize {
    len.next_multiple_of(16)
}

/// Where buffer `i` of frames of `len` words lies in a slot's frames.
fn buffer_range(i: usize, len: usize) -> core::ops::Range<usize> {
    let at = i * frame_stride(len);
    at..at + len
}

/// The [`BUFFERS`] frame buffers of `len` words in a slot's `frames`, each its own borrow.
fn split_buffers(frames: &mut [u32], len: usize) -> [&mut [u32]; BUFFERS] {
    let stride = frame_stride(len);
    let (b0, rest) = frames.split_at_mut(stride);
    let (b1, b2) = rest.split_at_mut(stride);
    [&mut b0[..len], &mut b1[..len], &mut b2[..len]]
}

/// Words a slot's header, tables and three frame buffers of `len` words take, whatever their
/// alignment ([`bind_slot`]).
const fn cache_words(len: usize) -> usize {
    HEADER_WORDS + 15 + 2 * TABLE_WORDS + BUFFERS * frame_stride(len)
}
const _: () = assert!(15 + BUFFERS * 15 <= ALIGN_SLACK && (2 * TABLE_WORDS).is_multiple_of(16));

/// Words in front of the slots: the identity of the pack the cached frames belong to.
const IDENTITY_WORDS: usize = 2;

/// `u32` words of scratch for `sources` sources of a pack of `vertex_count` vertices.
pub(crate) const fn scratch_words(vertex_count: usize, sources: usize) -> usize {
    IDENTITY_WORDS + sources * slot_words(vertex_count)
}

/// Caller-owned memory the runtime decodes coded clips into: one slot per source sampled at
/// once, each holding its clip's symbol tables and three decoded frames. A view of a `u32`
/// buffer of [`crate::Pack::scratch_len`] words (fewer give fewer slots: still correct, slower
/// when sources share a slot); the cache lives in the buffer, so a new view of the same buffer
/// keeps it. A pack without coded clips needs none ([`Scratch::empty`]).
#[derive(Debug)]
pub struct Scratch<'s> {
    words: &'s mut [u32],
    /// Where a pack read from storage pages its streams in ([`Scratch::with_page`]).
    page: &'s mut [u16],
    slot_words: usize,
    /// Words at the end of `words` the pack's displacement modes and weights decode into
    /// (set by [`Scratch::bind`]; the slots come before).
    reserved: usize,
    /// Slot of source 0: a controller samples the motion it leaves from slot
    /// `MAX_SOURCES / 2` on ([`Scratch::starting_at_slot`]).
    first_slot: usize,
    /// Above 0, sampling only decodes ahead: at most this many frames of each predictive
    /// source's way to the frames sampled, and writes nothing ([`Scratch::prefetching`]).
    prefetch: usize,
}

impl<'s> Scratch<'s> {
    /// Scratch in `words` for packs of `vertex_count` vertices.
    pub fn new(vertex_count: usize, words: &'s mut [u32]) -> Scratch<'s> {
        Scratch {
            words,
            page: &mut [],
            slot_words: slot_words(vertex_count),
            reserved: 0,
            first_slot: 0,
            prefetch: 0,
        }
    }

    /// The same scratch with a page buffer, which a pack opened with
    /// [`crate::Pack::from_storage`] reads its streams through (any length of at least
    /// [`MIN_PAGE_WORDS`]; longer means fewer, larger reads). Memory-mapped packs ignore it.
    pub fn with_page(self, page: &'s mut [u16]) -> Scratch<'s> {
        Scratch { page, ..self }
    }

    /// No scratch, for packs whose clips are all on the plain grid.
    pub fn empty() -> Scratch<'static> {
        Scratch {
            words: &mut [],
            page: &mut [],
            slot_words: 0,
            reserved: 0,
            first_slot: 0,
            prefetch: 0,
        }
    }

    /// How many sources can keep their own decoded frames.
    pub fn slots(&self) -> usize {
        self.words
            .len()
            .saturating_sub(IDENTITY_WORDS + self.reserved)
            .checked_div(self.slot_words)
            .unwrap_or(0)
    }

    /// The same scratch with source 0 in slot `first` (relative to this view's), so a second
    /// motion sampled at the same time keeps its own decoded frames.
    pub(crate) fn starting_at_slot(&mut self, first: usize) -> Scratch<'_> {
        Scratch {
            words: self.words,
            page: self.page,
            slot_words: self.slot_words,
            reserved: self.reserved,
            first_slot: self.first_slot + first,
            prefetch: self.prefetch,
        }
    }

    /// The same scratch for decoding ahead: sampling through it decodes at most `frames`
    /// frames (at least 1) of each predictive source's way to the frames it would sample,
    /// from the last frame decoded towards them or from their key frame, and writes nothing
    /// else. A controller waiting for a transition point decodes the target's frames so, a
    /// few each frame, instead of all in the transition's first frame.
    pub(crate) fn prefetching(&mut self, frames: usize) -> Scratch<'_> {
        Scratch {
            prefetch: frames.max(1),
            ..self.starting_at_slot(0)
        }
    }

    /// Whether sampling only decodes ahead ([`Scratch::prefetching`]).
    pub(crate) fn is_prefetching(&self) -> bool {
        self.prefetch > 0
    }

    /// Forgets cached frames and decoded displacements if they belong to another pack, and
    /// keeps the last `reserved` words for the pack's displacements.
    pub(crate) fn bind(&mut self, pack: u64, reserved: usize) {
        self.reserved = if self.words.len() >= IDENTITY_WORDS + reserved {
            reserved
        } else {
            0
        };
        if self.words.len() < IDENTITY_WORDS {
            return;
        }
        let stored = self.words[0] as u64 | (self.words[1] as u64) << 32;
        if stored != pack {
            self.words[0] = pack as u32;
            self.words[1] = (pack >> 32) as u32;
            let end = self.words.len() - self.reserved;
            if self.slot_words > 0 {
                for slot in self.words[IDENTITY_WORDS..end].chunks_exact_mut(self.slot_words) {
                    slot[0] = 0;
                }
            }
            if self.reserved > 0 {
                self.words[end] = 0;
            }
        }
    }

    /// Basis `basis` of the pack's displacement modes and every table's and bridge's weights,
    /// decoded into the reserved words ([`crate::Pack::scratch_len`]): the weights and the
    /// bases of correction tables on first use (once per pack and scratch), a basis only
    /// bridges use when a bridge on it first plays, into one of [`BRIDGE_SLOTS`] slots (the
    /// one used least recently gives way), so the scratch holds two bridges' modes instead of
    /// every bridge's.
    pub(crate) fn displacements<'p>(
        &mut self,
        pack: &crate::Pack<'p>,
        basis: usize,
    ) -> Result<Displacements<'_, 'p>, SampleError> {
        Ok(self.split_displacements(pack, basis)?.2)
    }

    /// [`Scratch::displacements`], with the words before the reserved ones (the identity and the
    /// slots) and the page buffer, for a source that decodes into its slot with the modes.
    #[allow(clippy::type_complexity)]
    fn split_displacements<'p>(
        &mut self,
        pack: &crate::Pack<'p>,
        basis: usize,
    ) -> Result<(&mut [u32], &mut [u16], Displacements<'_, 'p>), SampleError> {
        let needed = pack.displacement_words();
        self.bind(pack.identity(), needed);
        let bases = &pack.archive().displacements;
        let Some(d) = bases.get(basis).filter(|_| needed > 0 && self.reserved == needed) else {
            return Err(SampleError::ScratchTooSmall {
                found: self.words.len(),
                expected: IDENTITY_WORDS + needed,
            });
        };
        let n3 = pack.vertex_count() * 3;
        let layout = pack.displacements();
        let at = self.words.len() - needed;
        let (front, region) = self.words.split_at_mut(at);
        let (state, rest) = region.split_at_mut(1);
        let (table, rest) = rest.split_at_mut(TABLE_WORDS);
        let (tags, rest) = rest.split_at_mut(2 * BRIDGE_SLOTS);
        let (weights, rest) = rest.split_at_mut(layout.weights);
        let (resident, slots) = rest.split_at_mut(layout.resident);
        let weights = as_i32_mut(weights);
        let table: &mut Table = table.first_chunk_mut().expect("sized by displacement_words");
        let bulk = pack.bulk();
        let parents = &pack.archive().vertex_parents;
        let page = &mut *self.page;
        if state[0] != 1 {
            tags.fill(0);
            for (b, &first) in bases.iter().zip(&layout.resident_at) {
                if first != NOT_RESIDENT {
                    let words = &mut resident[first..first + mode_words(b, n3)];
                    decode_basis(bulk, (b, n3, parents), words, table, page)?;
                }
            }
            let mut at = 0;
            for (basis, stream) in weight_streams(pack) {
                let Some(b) = bases.get(basis) else { continue };
                let rank = b.rank.to_native() as usize;
                let len = stream.rows * rank;
                build_table(b.weight_frequencies.as_slice(), table);
                let limit = b.weight_limit.to_native().min(i32::MAX as u32) as i32;
                let out = &mut weights[at..at + len];
                let stream = bulk.stream(stream.span, 0..usize::MAX, &mut *page);
                with_reader!(stream, |r| decode_weights(r, table, rank, limit, out))?;
                at += len;
            }
            state[0] = 1;
        }
        let len = mode_words(d, n3);
        let first = layout.resident_at.get(basis).copied().unwrap_or(NOT_RESIDENT);
        let words: &[u32] = if first != NOT_RESIDENT {
            &resident[first..first + len]
        } else {
            // tags[2 s] = basis + 1 held by slot s (0: empty), tags[2 s + 1] = 1 if it was
            // used last.
            let slot_len = layout.slot;
            let tag = basis as u32 + 1;
            let s = match (0..BRIDGE_SLOTS).find(|&s| tags[2 * s] == tag) {
                Some(s) => s,
                None => {
                    let s = (0..BRIDGE_SLOTS).find(|&s| tags[2 * s + 1] == 0).unwrap_or(0);
                    // Empty until decoded, so a failed read decodes again next time.
                    tags[2 * s] = 0;
                    let words = &mut slots[s * slot_len..s * slot_len + len];
                    decode_basis(bulk, (d, n3, parents), words, table, page)?;
                    tags[2 * s] = tag;
                    s
                }
            };
            for other in 0..BRIDGE_SLOTS {
                tags[2 * other + 1] = (other == s) as u32;
            }
            &slots[s * slot_len..s * slot_len + len]
        };
        let rank = d.rank.to_native() as usize;
        // SAFETY: u32 words viewed as twice as many i16 (alignment 4 >= 2, every bit pattern
        // valid), shared.
        let modes: &[i16] = unsafe { core::slice::from_raw_parts(words.as_ptr().cast(), rank * n3) };
        let displacements = Displacements {
            modes,
            weights,
            rank,
            n3,
            mode_steps: d.mode_steps.as_slice(),
            weight_step: d.weight_step.to_native(),
        };
        Ok((front, page, displacements))
    }

    /// Where source `source`'s slot lies in the words.
    fn slot_range(&self, source: usize, vertex_count: usize) -> Result<core::ops::Range<usize>, SampleError> {
        let slots = self.slots();
        if slots == 0 || self.slot_words != slot_words(vertex_count) {
            return Err(SampleError::ScratchTooSmall {
                found: self.words.len(),
                expected: scratch_words(vertex_count, 1),
            });
        }
        let at = IDENTITY_WORDS + ((self.first_slot + source) % slots) * self.slot_words;
        Ok(at..at + self.slot_words)
    }

    /// The cache of source `source` (sources beyond [`Scratch::slots`] share slots), and the
    /// page buffer.
    fn slot_and_page(&mut self, source: usize, vertex_count: usize) -> Result<(&mut [u32], &mut [u16]), SampleError> {
        let range = self.slot_range(source, vertex_count)?;
        Ok((&mut self.words[range], &mut *self.page))
    }
}

/// One block of coded weights: a correction table's, a bridge's or a modal clip's.
pub(crate) struct WeightStream<'a> {
    pub rows: usize,
    pub span: &'a surfpack_formats::ArchivedSpan,
}

/// The pack's weight streams (with their basis) in the order their weights decode: correction
/// tables by space, then bridges by transition, then modal clips by clip.
pub(crate) fn weight_streams<'a>(pack: &crate::Pack<'a>) -> impl Iterator<Item = (usize, WeightStream<'a>)> + 'a {
    let root = pack.archive();
    let tables = root.spaces.iter().filter_map(|s| {
        let c = s.corrections.as_ref()?;
        Some((
            c.basis.to_native() as usize,
            WeightStream {
                rows: correction_rows(s),
                span: &c.weights,
            },
        ))
    });
    let bridges = root.transitions.iter().filter_map(|t| {
        let b = t.bridge.as_ref()?;
        Some((
            b.basis.to_native() as usize,
            WeightStream {
                rows: b.frame_count.to_native() as usize,
                span: &b.weights,
            },
        ))
    });
    let modal = root.clips.iter().filter_map(|c| match &c.positions {
        ArchivedPositionEncoding::Modal(m) => Some((
            m.basis.to_native() as usize,
            WeightStream {
                rows: c.frame_count.to_native() as usize,
                span: &m.weights,
            },
        )),
        _ => None,
    });
    tables.chain(bridges).chain(modal)
}

/// A table, bridge or modal clip whose weights are wanted.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Block {
    Table(usize),
    Bridge(usize),
    Clip(usize),
}

/// The basis of `block` and the index of its first weight (`None` when it has none).
pub(crate) fn block_weights(pack: &crate::Pack<'_>, block: Block) -> Option<(usize, usize)> {
    let root = pack.archive();
    let rank = |basis: u32| {
        root.displacements
            .get(basis as usize)
            .map_or(0, |d| d.rank.to_native() as usize)
    };
    let mut at = 0;
    for (i, s) in root.spaces.iter().enumerate() {
        if let Some(c) = s.corrections.as_ref() {
            if block == Block::Table(i) {
                return Some((c.basis.to_native() as usize, at));
            }
            at += correction_rows(s) * rank(c.basis.to_native());
        }
    }
    for (i, t) in root.transitions.iter().enumerate() {
        if let Some(b) = t.bridge.as_ref() {
            if block == Block::Bridge(i) {
                return Some((b.basis.to_native() as usize, at));
            }
            at += b.frame_count.to_native() as usize * rank(b.basis.to_native());
        }
    }
    for (i, c) in root.clips.iter().enumerate() {
        if let ArchivedPositionEncoding::Modal(m) = &c.positions {
            if block == Block::Clip(i) {
                return Some((m.basis.to_native() as usize, at));
            }
            at += c.frame_count.to_native() as usize * rank(m.basis.to_native());
        }
    }
    None
}

/// Words one basis's modes take as `i16`.
fn mode_words(d: &surfpack_formats::ArchivedDisplacementModes, n3: usize) -> usize {
    (d.rank.to_native() as usize * n3).div_ceil(2)
}

/// Rows of space `s`'s correction table: lattice samples times phase keys.
pub(crate) fn correction_rows(s: &surfpack_formats::ArchivedParametricSpace) -> usize {
    let Some(c) = s.corrections.as_ref() else { return 0 };
    let [g0, g1] = s.grid.map(|g| g.to_native() as usize);
    let spc = c.samples_per_cell.to_native() as usize;
    ((g0 - 1) * spc + 1) * ((g1 - 1) * spc + 1) * c.phase_keys.to_native() as usize
}

/// Bridge bases (those no correction table uses) decoded at once: a controller frame plays at
/// most two bridges (the one it transitions on and the one of the motion it leaves).
pub const BRIDGE_SLOTS: usize = 2;

/// Most displacement bases whose place in scratch a pack keeps (a basis beyond these decodes
/// into the bridge slots, whoever uses it). Bounds [`DisplacementLayout`] without an allocator.
pub const MAX_RESIDENT_BASES: usize = 64;

/// [`DisplacementLayout::resident_at`] of a basis that decodes into a bridge slot.
const NOT_RESIDENT: usize = usize::MAX;

/// Where a pack's displacements lie in the reserved scratch words: after a state word, a
/// decoding table and the slots' tags, every weight (`i32`), then the bases correction tables
/// use (`i16` modes, decoded together), then [`BRIDGE_SLOTS`] slots of `slot` words for the
/// other bases. Laid out once at open ([`crate::Pack`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct DisplacementLayout {
    weights: usize,
    resident: usize,
    slot: usize,
    /// Per basis (the first [`MAX_RESIDENT_BASES`]), its first word in the resident part, or
    /// [`NOT_RESIDENT`].
    resident_at: [usize; MAX_RESIDENT_BASES],
    any: bool,
}

impl Default for DisplacementLayout {
    fn default() -> Self {
        DisplacementLayout {
            weights: 0,
            resident: 0,
            slot: 0,
            resident_at: [NOT_RESIDENT; MAX_RESIDENT_BASES],
            any: false,
        }
    }
}

impl DisplacementLayout {
    pub(crate) fn of(pack: &crate::Pack<'_>) -> Self {
        let root = pack.archive();
        let bases = &root.displacements;
        let n3 = pack.vertex_count() * 3;
        let mut layout = DisplacementLayout {
            weights: weight_streams(pack)
                .map(|(basis, s)| s.rows * bases.get(basis).map_or(0, |b| b.rank.to_native() as usize))
                .sum(),
            any: !bases.is_empty(),
            ..Default::default()
        };
        for (i, b) in bases.iter().enumerate() {
            // Resident: a correction table or a modal clip uses it (they play on every frame of
            // their space or clip, up to four at once in a blend, too many for the bridge slots).
            let table = root
                .spaces
                .iter()
                .filter_map(|s| s.corrections.as_ref())
                .any(|c| c.basis.to_native() as usize == i);
            let modal = root.clips.iter().any(
                |c| matches!(&c.positions, ArchivedPositionEncoding::Modal(m) if m.basis.to_native() as usize == i),
            );
            match layout.resident_at.get_mut(i) {
                Some(at) if table || modal => {
                    *at = layout.resident;
                    layout.resident += mode_words(b, n3);
                }
                _ => layout.slot = layout.slot.max(mode_words(b, n3)),
            }
        }
        layout
    }

    /// Words of scratch the pack's displacements take (0 without displacements).
    pub(crate) fn words(&self) -> usize {
        match self.any {
            true => 1 + TABLE_WORDS + 2 * BRIDGE_SLOTS + self.weights + self.resident + BRIDGE_SLOTS * self.slot,
            false => 0,
        }
    }
}

/// A pack's decoded displacement modes and weights (in caller scratch).
pub(crate) struct Displacements<'a, 'p> {
    modes: &'a [i16],
    weights: &'a [i32],
    rank: usize,
    n3: usize,
    mode_steps: &'p [surfpack_formats::rkyv::rend::f32_le],
    weight_step: f32,
}

impl Displacements<'_, '_> {
    /// `out += sum_j coefficients[j] * weight_step * mode_steps[j] * mode_j`, skipping zero
    /// coefficients: `coefficients` are sums of integer weights times blend factors.
    pub(crate) fn add(&self, coefficients: &[f32], out: &mut [[f32; 3]]) {
        self.sum(None, coefficients, out)
    }

    /// `out = base + sum_j ...` as [`add`](Self::add) (the same values as copying `base` into
    /// `out` and adding), in one pass where there are at most [`crate::decode::MODE_GROUP`]
    /// modes.
    pub(crate) fn add_to(&self, base: &[[f32; 3]], coefficients: &[f32], out: &mut [[f32; 3]]) {
        self.sum(Some(base), coefficients, out)
    }

    fn sum(&self, mut base: Option<&[[f32; 3]]>, coefficients: &[f32], out: &mut [[f32; 3]]) {
        // Up to `MODE_GROUP` modes a pass over `out`, so each coordinate is loaded and stored
        // once a group instead of once a mode (the same sums in the same order).
        let mut group: [(&[i16], f32); crate::decode::MODE_GROUP] = [(&[], 0.0); crate::decode::MODE_GROUP];
        let mut len = 0;
        for (j, (&c, step)) in coefficients.iter().zip(self.mode_steps).enumerate().take(self.rank) {
            if c != 0.0 {
                let factor = c * (self.weight_step * step.to_native());
                group[len] = (&self.modes[j * self.n3..(j + 1) * self.n3], factor);
                len += 1;
                if len == group.len() {
                    crate::decode::add_scaled_group(base.take(), &group, out);
                    len = 0;
                }
            }
        }
        if len > 0 || base.is_some() {
            crate::decode::add_scaled_group(base, &group[..len], out);
        }
    }

    /// `coefficients[j] += factor * weight(row, j)` for the `row`th row of the weights starting
    /// at `first` (the block of one table or bridge).
    pub(crate) fn accumulate(&self, first: usize, row: usize, factor: f32, coefficients: &mut [f32]) {
        let at = first + row * self.rank;
        if let Some(w) = self.weights.get(at..at + self.rank) {
            for (c, &w) in coefficients.iter_mut().zip(w) {
                *c += factor * w as f32;
            }
        }
    }

    pub(crate) fn rank(&self) -> usize {
        self.rank
    }
}

/// Decodes basis `b`'s modes (`rank * n3` integers) into `words` as `i16`.
fn decode_basis(
    bulk: Bulk<'_>,
    (b, n3, parents): (&surfpack_formats::ArchivedDisplacementModes, usize, &ArchivedIndexList),
    words: &mut [u32],
    table: &mut Table,
    page: &mut [u16],
) -> Result<(), SampleError> {
    let len = b.rank.to_native() as usize * n3;
    // SAFETY: u32 words viewed as twice as many i16 (alignment 4 >= 2, every bit pattern
    // valid); the borrow is unique.
    let out: &mut [i16] = unsafe { core::slice::from_raw_parts_mut(words.as_mut_ptr().cast(), len) };
    build_table(b.mode_frequencies.as_slice(), table);
    let limits = b.mode_limits.as_slice();
    let stream = bulk.stream(&b.modes, 0..usize::MAX, page);
    with_parents!(
        parents,
        |listed| with_reader!(stream, |r| decode_modes(r, table, (n3, listed), limits, out)),
        Ok(())
    )
}

/// The modes' stream: each integer predicted from the same mode and axis at the vertex's parent
/// (0 at vertex 0), clamped to its mode's limit (docs/FORMAT.md, "Displacement modes").
fn decode_modes<W: Words, P: Parents>(
    mut reader: Reader<W>,
    table: &Table,
    (n3, parents): (usize, &P),
    limits: &[u16_le],
    out: &mut [i16],
) {
    let mut i = 0;
    for (mode, values) in out.chunks_exact_mut(n3.max(1)).enumerate() {
        let limit = limits
            .get(mode)
            .map_or(0, |l| (l.to_native() as i32).min(coding::MODE_LIMIT));
        for c in 0..values.len() {
            let v = c / 3;
            // Validation: parents[v] < v, so the parent's values are decoded.
            let predicted = if v == 0 {
                0
            } else {
                values[3 * parents.of(v) + c % 3] as i32
            };
            let q = predicted.wrapping_add(reader.value_at(i, table));
            values[c] = q.clamp(-limit, limit) as i16;
            i += 1;
        }
    }
}

/// A weight stream: each integer predicted from the same mode's in the row before (stride
/// `rank`), clamped to `+-limit`.
fn decode_weights<W: Words>(mut reader: Reader<W>, table: &Table, rank: usize, limit: i32, out: &mut [i32]) {
    for i in 0..out.len() {
        let predicted = if i >= rank { out[i - rank] } else { 0 };
        out[i] = predicted.wrapping_add(reader.value_at(i, table)).clamp(-limit, limit);
    }
}

/// A scratch buffer sized for one pack ([`crate::Pack::scratch_len`]), for callers with a heap.
#[cfg(feature = "std")]
#[derive(Debug, Clone)]
pub struct ScratchBuffer {
    words: std::vec::Vec<u32>,
    page: std::vec::Vec<u16>,
    vertex_count: usize,
}

/// The page buffer [`ScratchBuffer::for_pack`] gives a pack read from storage: 16 KiB.
#[cfg(feature = "std")]
pub const DEFAULT_PAGE_WORDS: usize = 8192;

#[cfg(feature = "std")]
impl ScratchBuffer {
    /// Enough scratch to sample any motion of `pack`.
    pub fn for_pack(pack: &crate::Pack<'_>) -> ScratchBuffer {
        let page = if pack.is_streamed() { DEFAULT_PAGE_WORDS } else { 0 };
        Self::with_page_words(pack, page)
    }

    /// Enough scratch to sample any motion of `pack`, with a page buffer of `page_words` words
    /// (for a pack read from storage; [`MIN_PAGE_WORDS`] at least).
    pub fn with_page_words(pack: &crate::Pack<'_>, page_words: usize) -> ScratchBuffer {
        ScratchBuffer {
            words: std::vec![0; pack.scratch_len()],
            page: std::vec![0; page_words],
            vertex_count: pack.vertex_count(),
        }
    }

    /// Scratch for [`MAX_SOURCES`] sources of any pack of `vertex_count` vertices.
    pub fn new(vertex_count: usize) -> ScratchBuffer {
        ScratchBuffer {
            words: std::vec![0; scratch_words(vertex_count, MAX_SOURCES)],
            page: std::vec::Vec::new(),
            vertex_count,
        }
    }

    /// The scratch view (its cache persists across views).
    pub fn get(&mut self) -> Scratch<'_> {
        Scratch::new(self.vertex_count, &mut self.words).with_page(&mut self.page)
    }
}

/// `out (+)= weight * ((1 - t) * frame a + t * frame b)` of `clip`, whatever its encoding.
/// `source` picks the scratch slot.
#[allow(clippy::too_many_arguments)]
pub(crate) fn blend_clip<const ACCUMULATE: bool>(
    whole: &crate::Pack<'_>,
    clip_index: usize,
    clip: &ArchivedClip,
    (a, b, t): (usize, usize, f32),
    weight: f32,
    scratch: &mut Scratch<'_>,
    source: usize,
    out: &mut [[f32; 3]],
) -> Result<(), SampleError> {
    let (bulk, pack, vertex_count) = (whole.bulk(), whole.archive(), whole.vertex_count());
    if scratch.is_prefetching() {
        // Only predictive clips decode chains of frames (a skinned clip's points are few).
        if let ArchivedPositionEncoding::Predictive(p) = &clip.positions {
            let budget = scratch.prefetch;
            let slot = scratch.slot_and_page(source, vertex_count)?;
            let align_to = out.as_ptr() as usize;
            let mut cache = Cache::bind(
                (bulk, &pack.vertex_parents),
                clip_index,
                p,
                slot,
                (vertex_count * 3, align_to),
            );
            let left = cache.prefetch(p, a, budget)?;
            cache.prefetch(p, b, left)?;
        }
        return Ok(());
    }
    match &clip.positions {
        ArchivedPositionEncoding::QuantizedU16(q) => {
            let len = vertex_count * 3;
            let out = &mut out.as_flattened_mut()[..len];
            let (fa, fb) = (a * len..(a + 1) * len, b * len..(b + 1) * len);
            match (bulk.in_memory(&q.data, fa.clone()), bulk.in_memory(&q.data, fb.clone())) {
                (Some(fa), Some(fb)) => crate::decode::blend_frames::<ACCUMULATE>(q, fa, fb, t, weight, out),
                _ => {
                    // Both frames a chunk at a time through the page (chunks of whole
                    // 4-vertex blocks, so the kernel's lanes stay on their axes).
                    let page = &mut *scratch.page;
                    let chunk = page.len() / 2 / 12 * 12;
                    if chunk == 0 {
                        return Err(SampleError::PageTooSmall {
                            found: page.len(),
                            needed: MIN_PAGE_WORDS,
                        });
                    }
                    let (pa, pb) = page.split_at_mut(chunk);
                    for (k, out) in out.chunks_mut(chunk).enumerate() {
                        let at = k * chunk;
                        let (ca, cb) = (&mut pa[..out.len()], &mut pb[..out.len()]);
                        bulk.read_into(&q.data, fa.start + at, ca)?;
                        bulk.read_into(&q.data, fb.start + at, cb)?;
                        crate::decode::blend_frames::<ACCUMULATE>(q, ca, cb, t, weight, out);
                    }
                }
            }
        }
        ArchivedPositionEncoding::Predictive(p) => {
            let (slot, page) = scratch.slot_and_page(source, vertex_count)?;
            let out = &mut out.as_flattened_mut()[..vertex_count * 3];
            let parents = &pack.vertex_parents;
            blend_predictive::<ACCUMULATE>((bulk, parents), clip_index, p, (a, b, t), weight, (slot, page), out)?;
        }
        ArchivedPositionEncoding::Skinned(s) => {
            // A validated pack has a skin when a clip is skinned.
            let Some(skin) = pack.skin.as_ref() else {
                return Err(SampleError::NoSuchClip { clip: clip_index });
            };
            let (slot, page) = scratch.slot_and_page(source, vertex_count)?;
            blend_skinned::<ACCUMULATE>(
                (bulk, pack),
                clip_index,
                (skin, s),
                (a, b, t),
                weight,
                (slot, page),
                out,
            )?;
        }
        ArchivedPositionEncoding::Modal(m) => {
            let Some((basis, first)) = block_weights(whole, Block::Clip(clip_index)) else {
                return Err(SampleError::NoSuchClip { clip: clip_index });
            };
            let range = scratch.slot_range(source, vertex_count)?;
            let (front, page, d) = scratch.split_displacements(whole, basis)?;
            let slot = &mut front[range];
            let flat = &mut out.as_flattened_mut()[..vertex_count * 3];
            let stream = (bulk, &pack.vertex_parents, clip_index);
            blend_modal::<ACCUMULATE>(stream, m, (&d, first), (a, b, t), weight, (slot, page), flat)?;
        }
    }
    Ok(())
}

/// `out (+)= weight * ((1 - t) * frame a + t * frame b)` of skinned positions `s` through
/// `slot`: the joints' poses decode like a predictive clip (of `4 * joints` points, or turns
/// down the skin's tree: a turn a joint and a shift a translated joint) at the front of the
/// slot, the joints' maps are made after them, and the vertices are skinned once. Four points
/// blend before they make maps (the maps are linear in them); turns make each frame's maps,
/// which then blend (one frame's kept for the next sample). Validation keeps what a clip lays
/// out within the slot's `9 * vertex_count` words besides its tables: three frames of points,
/// the maps (16 words a joint), for turns a second set of maps and room for two frames' values
/// (the kept maps, their frame's tag and one frame's values take them), and for run-coded
/// points the reader's states ([`runs::RUN_STATE_WORDS`]).
#[allow(clippy::too_many_arguments)]
fn blend_skinned<const ACCUMULATE: bool>(
    (bulk, pack): (Bulk<'_>, &surfpack_formats::ArchivedPackContents),
    clip_index: usize,
    (skin, s): (
        &surfpack_formats::ArchivedSkin,
        &surfpack_formats::ArchivedSkinnedPositions,
    ),
    (a, b, t): (usize, usize, f32),
    weight: f32,
    (slot, page): (&mut [u32], &mut [u16]),
    out: &mut [[f32; 3]],
) -> Result<(), SampleError> {
    use crate::skin::MAP_WORDS;
    let joints = skin.joint_count.to_native() as usize;
    let tree = skin.tree.as_ref().zip(s.translated.as_ref());
    let points = match tree {
        Some((_, shifted)) => 3 * (joints + shifted.len().min(joints)),
        None => 12 * joints,
    };
    let missing = SampleError::NoSuchClip { clip: clip_index };
    let (cache, rest) = slot.split_at_mut(cache_words(points));
    let rest = as_f32_mut(rest);
    // The maps at the slot's end, from a cache line's start: the AVX-512 kernel loads a whole map
    // (64 bytes) at once, and a load across two lines costs two (about 8% of the kernel,
    // BENCHMARKS.md). At the end, so that what comes before stays where it was if the scratch
    // moves.
    let end = rest.as_ptr() as usize + 4 * rest.len();
    let line = (end % 64) / 4;
    let front = rest.len().checked_sub(line + MAP_WORDS * joints).ok_or(missing)?;
    let (rest, maps) = rest.split_at_mut(front);
    let maps = &mut maps[..MAP_WORDS * joints];
    let (more, saved) = rest
        .split_at_mut_checked(if tree.is_some() {
            MAP_WORDS * joints + 2 * points
        } else {
            0
        })
        .ok_or(missing)?;
    let p = &s.points;
    let runs = p.flags.to_native() & coding::FLAG_RUNS != 0;
    let (saved, spare) = saved
        .split_at_mut_checked(if runs { runs::RUN_STATE_WORDS } else { 0 })
        .ok_or(missing)?;
    let (saved, spare) = (as_u32_mut(saved), as_u32_mut(spare));
    // The skin's prepared influences after them, and a joint tree's kept maps (in `more`), are
    // still this clip's only if the slot is: every other use of the slot binds it to its own
    // clip first.
    let slot_bound = cache[0] == clip_index as u32 + 1;
    if !slot_bound {
        if let Some(tag) = spare.first_mut() {
            *tag = 0;
        }
    }
    // Joint points are not vertices: never predicted from vertex parents (validation).
    let mut decode = |frames: (usize, usize, f32), weight: f32, into: &mut [f32]| {
        if runs {
            runs::blend_runs(
                bulk,
                clip_index,
                p,
                frames,
                weight,
                (&mut *cache, &mut *page, &mut *saved),
                into,
            )
        } else {
            let stream = (bulk, &pack.vertex_parents);
            blend_predictive::<false>(stream, clip_index, p, frames, weight, (&mut *cache, &mut *page), into)
        }
    };
    match tree {
        None => {
            decode((a, b, t), weight, &mut maps[..points])?;
            crate::skin::points_to_maps(skin, maps);
        }
        Some((tree, shifted)) => {
            // One frame's maps at weight 1, kept with the frame's tag (`frame + 1`, 0 for none)
            // for the next sample, then room for a frame's values.
            let (kept, rest) = more.split_at_mut(MAP_WORDS * joints);
            let (kept_tag, values) = rest.split_at_mut(1);
            let (kept_tag, values) = (&mut as_u32_mut(kept_tag)[0], &mut values[..points]);
            if !slot_bound {
                *kept_tag = 0;
            }
            // Each frame's maps at weight 1, then `(1 - t) * weight` of frame a's plus
            // `t * weight` of frame b's: the same operations whichever frame's maps were kept,
            // so the same bits. Playing on, the frame kept is the next sample's `a` (or, at a
            // higher output rate than the clip's, its `b`): each frame's turns make maps once.
            let tag = |f: usize| f as u32 + 1;
            let (wa, wb) = ((1.0 - t) * weight, t * weight);
            // Frame `f`'s maps into `into`. (Into the kept ones, the tag is cleared first, so that
            // a failed read keeps none.)
            let mut make = |f: usize, into: &mut [f32]| -> Result<(), SampleError> {
                decode((f, f, 0.0), 1.0, &mut *values)?;
                crate::skin::tree_maps(skin, tree, shifted, values, 1.0, into);
                Ok(())
            };
            if *kept_tag != tag(a) && t != 0.0 && *kept_tag == tag(b) {
                // Frame b's are kept: frame a's straight into `maps`.
                make(a, maps)?;
                for m in maps.iter_mut() {
                    *m *= wa;
                }
            } else {
                if *kept_tag != tag(a) {
                    *kept_tag = 0;
                    make(a, kept)?;
                    *kept_tag = tag(a);
                }
                for (m, k) in maps.iter_mut().zip(&*kept) {
                    *m = wa * *k;
                }
            }
            if t != 0.0 {
                if *kept_tag != tag(b) {
                    *kept_tag = 0;
                    make(b, kept)?;
                    *kept_tag = tag(b);
                }
                for (m, k) in maps.iter_mut().zip(&*kept) {
                    *m += wb * *k;
                }
            }
        }
    }
    crate::skin::skin_maps::<ACCUMULATE>(skin, s, weight, maps, spare, out);
    Ok(())
}

/// `out (+)= weight * ((1 - t) * frame a + t * frame b)` of modal positions `m` (weights from
/// row `first` of `d`), through `slot`: the mean decodes as a one-frame predictive clip into a
/// buffer once and is turned into positions there (`f32`, tagged [`MEAN_POSITIONS`]); a frame
/// is the mean plus its weights times the modes, in one pass, in one of the other two buffers
/// (`f32`, its header word holding `frame + 1`), so sampling the same pair again, or the next
/// pair at a higher output rate than the clip's, applies no modes.
fn blend_modal<const ACCUMULATE: bool>(
    (bulk, parents, clip_index): (Bulk<'_>, &ArchivedIndexList, usize),
    m: &surfpack_formats::ArchivedModalPositions,
    (d, first): (&Displacements<'_, '_>, usize),
    (a, b, t): (usize, usize, f32),
    weight: f32,
    (slot, page): (&mut [u32], &mut [u16]),
    out: &mut [f32],
) -> Result<(), SampleError> {
    let n3 = out.len();
    let p = &m.mean;
    let (header, tables, frames) = bind_slot(slot, p, clip_index, out.as_ptr() as usize);
    // A decoded frame's tag: never 0 (the mean's grid integers, frame 0 of its predictive clip)
    // nor MEAN_POSITIONS.
    let tag = |f: usize| f as u32 + 1;
    let mut buffer_of = [0usize; 2];
    for (k, f) in [a, b].into_iter().enumerate() {
        if let Some(i) = (0..BUFFERS).find(|&i| header[1 + i] == tag(f)) {
            buffer_of[k] = i;
            continue;
        }
        // The mean as positions (decoded and turned once), then the frame into a buffer that
        // holds neither it nor frame `a`.
        let mean = match (0..BUFFERS).find(|&i| header[1 + i] == MEAN_POSITIONS) {
            Some(i) => i,
            None => {
                let mut cache = Cache {
                    header: &mut *header,
                    tables: &mut *tables,
                    frames: &mut *frames,
                    len: n3,
                    bulk,
                    parents,
                    page: &mut *page,
                };
                let i = cache.ensure(p, 0, None)?;
                crate::decode::grid_to_positions_in_place(&mut frames[buffer_range(i, n3)], &grid_weights(p, 0.0, 1.0));
                header[1 + i] = MEAN_POSITIONS;
                i
            }
        };
        let Some(i) = (0..BUFFERS).find(|&i| i != mean && (k == 0 || i != buffer_of[0])) else {
            return Err(SampleError::NoSuchClip { clip: clip_index });
        };
        header[1 + i] = NO_FRAME;
        let mut buffers = split_buffers(frames, n3);
        let into = core::mem::take(&mut buffers[i]);
        let mean = &*buffers[mean];
        let mut coefficients = [0.0f32; coding::MAX_MODES as usize];
        let coefficients = &mut coefficients[..d.rank()];
        d.accumulate(first, f, 1.0, coefficients);
        d.add_to(
            as_f32(mean).as_chunks::<3>().0,
            coefficients,
            as_f32_mut(into).as_chunks_mut::<3>().0,
        );
        header[1 + i] = tag(f);
        buffer_of[k] = i;
    }
    let fa = as_f32(&frames[buffer_range(buffer_of[0], n3)]);
    let fb = as_f32(&frames[buffer_range(buffer_of[1], n3)]);
    let (wa, wb) = (weight * (1.0 - t), weight * t);
    for ((o, &x), &y) in out.iter_mut().zip(fa).zip(fb) {
        let v = wa * x + wb * y;
        *o = if ACCUMULATE { *o + v } else { v };
    }
    Ok(())
}

/// `out (+)= weight * ((1 - t) * frame a + t * frame b)` of predictive positions `p`
/// (`out.len()` coordinates a frame), decoding through `slot` (its header, tables and three
/// frame buffers of `out.len()` words each) and `page`.
fn blend_predictive<const ACCUMULATE: bool>(
    (bulk, parents): (Bulk<'_>, &ArchivedIndexList),
    clip_index: usize,
    p: &ArchivedPredictivePositions,
    (a, b, t): (usize, usize, f32),
    weight: f32,
    slot: (&mut [u32], &mut [u16]),
    out: &mut [f32],
) -> Result<(), SampleError> {
    let mut cache = Cache::bind((bulk, parents), clip_index, p, slot, (out.len(), out.as_ptr() as usize));
    let ia = cache.ensure(p, a, None)?;
    let weights = grid_weights(p, t, weight);
    // Playing on, `b = a + 1` is new: decode it and blend in the same pass.
    if cache.find(b).is_none() && b == a + 1 {
        if let Some((prev, prev2)) = cache.predecessors(p, b) {
            let into = Cache::free([Some(prev), prev2, None]);
            let mut sink = BlendInto::<ACCUMULATE> { out, weights };
            return cache.decode(p, b, Some(prev), prev2, into, &mut sink);
        }
    }
    let ib = cache.ensure(p, b, Some(ia))?;
    // Decoding `b` from its key frame (when `a` was cached but the frame before it was
    // not) decodes `a` again on the way, possibly into another buffer.
    let ia = cache.find(a).unwrap_or(ia);
    let (fa, fb) = (cache.buffer(ia), cache.buffer(ib));
    crate::decode::blend_grid::<ACCUMULATE>(fa, fb, &weights, out);
    Ok(())
}

/// The slot's header, tables and frame buffers for predictive positions `p` of clip
/// `clip_index`: the tables built and every frame forgotten when the slot held another clip.
/// The frames (`frame_stride(len)` words apart, the first at `frames[0]`) and the tables before
/// them start where `align_to` (the output's address) does in a 64-byte line, so that the passes
/// over a frame load and store whole lines; where is chosen when the slot is bound and kept in
/// the header ([`PAD`], at most 15 words: a slot whose scratch moved since still decodes the
/// same, its lines split).
fn bind_slot<'s>(
    slot: &'s mut [u32],
    p: &ArchivedPredictivePositions,
    clip_index: usize,
    align_to: usize,
) -> (&'s mut [u32], &'s mut [u32], &'s mut [u32]) {
    let (header, rest) = slot.split_at_mut(HEADER_WORDS);
    let bound = header[0] == clip_index as u32 + 1;
    if !bound {
        // The words to skip for the tables (and so the frames, a whole number of lines after
        // them) to start where the output does in a line.
        header[PAD] = (align_to.wrapping_sub(rest.as_ptr() as usize) % 64 / 4) as u32;
    }
    let pad = (header[PAD] as usize).min(15);
    let (tables, frames) = rest[pad..].split_at_mut(2 * TABLE_WORDS);
    if !bound {
        let (key, inter) = tables.split_at_mut(TABLE_WORDS);
        if p.flags.to_native() & coding::FLAG_PREFIX != 0 {
            prefix::build_table(p.key_frequencies.as_slice(), key);
            prefix::build_table(p.inter_frequencies.as_slice(), inter);
        } else {
            build_table(p.key_frequencies.as_slice(), key);
            build_table(p.inter_frequencies.as_slice(), inter);
        }
        header[0] = clip_index as u32 + 1;
        header[1..1 + BUFFERS].fill(NO_FRAME);
    }
    (header, tables, frames)
}

/// How grid integers of `p` become positions, `weight * ((1 - t) a + t b)`: grid coordinates
/// clamp to the clip's bounds (one step of slack), so a stream that decodes to garbage still
/// gives positions inside them (docs/FORMAT.md).
fn grid_weights(p: &ArchivedPredictivePositions, t: f32, weight: f32) -> GridWeights {
    let (origin, step) = (p.origin.map(|o| o.to_native()), p.step.to_native());
    let range = GridRange {
        lo: core::array::from_fn(|a| libm::floorf((p.min[a].to_native() - origin[a]) / step) - 1.0),
        hi: core::array::from_fn(|a| libm::ceilf((p.max[a].to_native() - origin[a]) / step) + 1.0),
    };
    GridWeights::new(origin, step, range, t, weight)
}

/// The grid coordinates a clip's positions may take, per axis (as `f32`).
#[derive(Clone, Copy)]
pub(crate) struct GridRange {
    pub lo: [f32; 3],
    pub hi: [f32; 3],
}

/// A slot's tables and three frame buffers, and where the clip's streams are read from.
struct Cache<'a, 'b> {
    header: &'a mut [u32],
    tables: &'a mut [u32],
    frames: &'a mut [u32],
    len: usize,
    bulk: Bulk<'b>,
    /// The pack's vertex parents ([`coding::FLAG_PARENTS`]).
    parents: &'b ArchivedIndexList,
    page: &'a mut [u16],
}

impl<'a, 'b> Cache<'a, 'b> {
    /// The cache in `slot` (and its page) of predictive positions `p` of clip `clip_index`,
    /// frames of `len` words ([`bind_slot`]).
    fn bind(
        (bulk, parents): (Bulk<'b>, &'b ArchivedIndexList),
        clip_index: usize,
        p: &ArchivedPredictivePositions,
        (slot, page): (&'a mut [u32], &'a mut [u16]),
        (len, align_to): (usize, usize),
    ) -> Self {
        let (header, tables, frames) = bind_slot(slot, p, clip_index, align_to);
        Cache {
            header,
            tables,
            frames,
            len,
            bulk,
            parents,
            page,
        }
    }

    fn buffer(&self, i: usize) -> &[i32] {
        as_i32(&self.frames[buffer_range(i, self.len)])
    }

    /// The buffer holding frame `f`, if any.
    fn find(&self, f: usize) -> Option<usize> {
        buffer_of(self.header, f)
    }

    /// A buffer none of `used` names.
    fn free(used: [Option<usize>; 3]) -> usize {
        (0..BUFFERS).find(|&i| !used.contains(&Some(i))).unwrap_or(0)
    }

    /// The buffers of the frames inter frame `f` is predicted from, when they are cached:
    /// `f - 1`, and `f - 2` unless `f - 1` is the key frame (order 2 only). `None` for a key
    /// frame.
    fn predecessors(&self, p: &ArchivedPredictivePositions, f: usize) -> Option<(usize, Option<usize>)> {
        let key = f - f % p.key_interval.to_native() as usize;
        if f == key {
            return None;
        }
        let prev = self.find(f - 1)?;
        let order2 = p.flags.to_native() & coding::FLAG_ORDER2 != 0;
        if order2 && f - 1 != key {
            Some((prev, Some(self.find(f - 2)?)))
        } else {
            Some((prev, None))
        }
    }

    /// Makes frame `f` one of the buffers and returns which. With `keep` (the buffer of the
    /// pair's first frame `a`), `f` is `a + 1` or a key frame, as [`crate::playback`]'s frame
    /// pairs are, and frame `a` stays in some buffer (`keep`, or the one before the last when
    /// `f` had to be decoded from its key frame).
    fn ensure(&mut self, p: &ArchivedPredictivePositions, f: usize, keep: Option<usize>) -> Result<usize, SampleError> {
        if let Some(i) = self.find(f) {
            return Ok(i);
        }
        Ok(self.walk(p, f, keep, usize::MAX)?.0)
    }

    /// Decodes at most `budget` frames of the way to frame `f` ([`Cache::ensure`]'s), and
    /// returns what is left of the budget: 0 when `f` is still not decoded.
    fn prefetch(&mut self, p: &ArchivedPredictivePositions, f: usize, budget: usize) -> Result<usize, SampleError> {
        if budget == 0 || self.find(f).is_some() {
            return Ok(budget);
        }
        Ok(self.walk(p, f, None, budget)?.1)
    }

    /// Decodes at most `budget` (at least 1) frames of the way to frame `f`, not yet decoded:
    /// from the latest frame the way can go on from ([`Cache::resume`]: the frame before `f`
    /// when playing on, or one decoded ahead), else from `f`'s key frame, so at most
    /// `key_interval` frames. The buffer of the last frame decoded and what is left of the
    /// budget. With `keep` (frame `a` = `f - 1`, whose predecessor is gone) a way from the key
    /// frame passes through `a` again and leaves it in the buffer before the last.
    fn walk(
        &mut self,
        p: &ArchivedPredictivePositions,
        f: usize,
        keep: Option<usize>,
        budget: usize,
    ) -> Result<(usize, usize), SampleError> {
        let key = f - f % p.key_interval.to_native() as usize;
        let order2 = p.flags.to_native() & coding::FLAG_ORDER2 != 0;
        let (mut last, mut before, from, mut left) = match self.resume(p, f) {
            Some((last, before, g)) => (last, before, g, budget),
            None => {
                let last = Self::free([keep, None, None]);
                self.decode(p, key, None, None, last, &mut Keep)?;
                (last, None, key, budget - 1)
            }
        };
        for g in from + 1..=f {
            if left == 0 {
                break;
            }
            let into = Self::free([Some(last), before, None]);
            self.decode(p, g, Some(last), before.filter(|_| order2), into, &mut Keep)?;
            (before, last, left) = (Some(last), into, left - 1);
        }
        Ok((last, left))
    }

    /// [`resume_point`] of the slot.
    fn resume(&self, p: &ArchivedPredictivePositions, f: usize) -> Option<(usize, Option<usize>, usize)> {
        resume_point(self.header, p, f)
    }

    /// Decodes frame `f` into buffer `into` from the frames before it in buffers `previous` and
    /// `before` (inter frames), handing each decoded block of an inter frame to `sink`. A failed
    /// read leaves the buffer marked empty.
    fn decode(
        &mut self,
        p: &ArchivedPredictivePositions,
        f: usize,
        previous: Option<usize>,
        before: Option<usize>,
        into: usize,
        sink: &mut impl Sink,
    ) -> Result<(), SampleError> {
        let offsets = &p.frame_offsets;
        let words = offsets[f].to_native() as usize..offsets[f + 1].to_native() as usize;
        let stream = self.bulk.stream(&p.data, words, &mut *self.page);
        self.header[1 + into] = NO_FRAME;
        let (tables, frames, len) = (&*self.tables, &mut *self.frames, self.len);
        let parents = self.parents;
        let read: Result<(), SampleError> = if p.flags.to_native() & coding::FLAG_PREFIX != 0 {
            // The residuals first, into the frame's buffer; the predictions then take them from there.
            let mut read = Ok(());
            decode_frame(
                |table, out| {
                    read = prefix::residuals(stream, table, out);
                    InPlace
                },
                (tables, frames, len, parents),
                p,
                f,
                (previous, before, into),
                sink,
            );
            read
        } else {
            with_reader!(stream, |reader| decode_frame(
                |table, _| Entropy { reader, table },
                (tables, frames, len, parents),
                p,
                f,
                (previous, before, into),
                sink
            ))
        };
        if read.is_ok() {
            self.header[1 + into] = f as u32;
        }
        read
    }
}

/// The buffer whose header word (`header[1 + i]`) names frame `f`, if any.
fn buffer_of(header: &[u32], f: usize) -> Option<usize> {
    (0..BUFFERS).find(|&i| header[1 + i] != NO_FRAME && header[1 + i] as usize == f)
}

/// The latest frame `g` between `f`'s key frame and `f` that a slot (its `header`) holds and
/// can be decoded on from (the frame before it is held too, unless `g` is the key frame or the
/// clip is not of order 2): its buffer, the buffer of the frame before it, and `g`.
fn resume_point(header: &[u32], p: &ArchivedPredictivePositions, f: usize) -> Option<(usize, Option<usize>, usize)> {
    let key = f - f % p.key_interval.to_native().max(1) as usize;
    let order2 = p.flags.to_native() & coding::FLAG_ORDER2 != 0;
    (0..BUFFERS)
        .filter_map(|i| {
            let g = header[1 + i];
            let g = (g != NO_FRAME).then_some(g as usize)?;
            if g < key || g >= f {
                return None;
            }
            let before = if g > key { buffer_of(header, g - 1) } else { None };
            (g == key || !order2 || before.is_some()).then_some((i, before, g))
        })
        .max_by_key(|&(_, _, g)| g)
}

/// [`Cache::decode`] from `reader`, with the slot's tables and frame buffers (`len` words each).
/// The reader goes by value into the decoding loops: a local reader keeps its states in registers.
#[inline(always)]
fn decode_frame<'t, R: Residuals>(
    residuals: impl FnOnce(&'t Table, &mut [i32]) -> R,
    (tables, frames, len, parents): (&'t [u32], &mut [u32], usize, &ArchivedIndexList),
    p: &ArchivedPredictivePositions,
    f: usize,
    (previous, before, into): (Option<usize>, Option<usize>, usize),
    sink: &mut impl Sink,
) {
    let is_key = f.is_multiple_of(p.key_interval.to_native() as usize);
    let table = if is_key {
        &tables[..TABLE_WORDS]
    } else {
        &tables[TABLE_WORDS..]
    };
    let table: &Table = table.first_chunk().expect("a slot holds two tables");
    let [b0, b1, b2] = split_buffers(frames, len);
    let (out, others): (&mut [u32], [(usize, &[u32]); 2]) = match into {
        0 => (b0, [(1, b1), (2, b2)]),
        1 => (b1, [(0, b0), (2, b2)]),
        _ => (b2, [(0, b0), (1, b1)]),
    };
    let view = |i: Option<usize>| {
        i.and_then(|i| others.iter().find(|(j, _)| *j == i))
            .map(|(_, s)| as_i32(s))
    };
    let out = as_i32_mut(out);
    let reader = residuals(table, out);
    let flags = p.flags.to_native();
    let (neighbour, order2) = (flags & coding::FLAG_NEIGHBOUR != 0, flags & coding::FLAG_ORDER2 != 0);
    // An inter frame: the frame before, the one before that (itself without order 2) and order 2.
    let inter = match (is_key, view(previous), view(before)) {
        (false, Some(prev), Some(prev2)) if order2 => Some((prev, prev2, true)),
        (false, Some(prev), _) => Some((prev, prev, false)),
        _ => None,
    };
    // Validation gives a clip with FLAG_PARENTS a parent per vertex (each below its vertex);
    // anything else decodes as without, never out of bounds.
    let parented = flags & coding::FLAG_PARENTS != 0 && 3 * parents.len() == out.len();
    match inter {
        // The inter frames without the neighbour predict nothing from another vertex.
        Some((prev, prev2, true)) if !neighbour => decode_inter::<R, false, true>(reader, prev, prev2, out, sink),
        Some((prev, prev2, false)) if !neighbour => decode_inter::<R, false, false>(reader, prev, prev2, out, sink),
        _ if parented => with_parents!(
            parents,
            |listed| match inter {
                Some((prev, prev2, true)) =>
                    decode_inter_parented::<R, _, true>(reader, listed, prev, prev2, out, sink),
                Some((prev, prev2, false)) =>
                    decode_inter_parented::<R, _, false>(reader, listed, prev, prev2, out, sink),
                None => decode_key_parented(reader, listed, out),
            },
            decode_key(reader, out)
        ),
        Some((prev, prev2, true)) => decode_inter::<R, true, true>(reader, prev, prev2, out, sink),
        Some((prev, prev2, false)) => decode_inter::<R, true, false>(reader, prev, prev2, out, sink),
        None => decode_key(reader, out),
    }
}

/// Where a vertex's values are predicted from ([`coding::FLAG_PARENTS`]).
trait Parents {
    /// The parent of vertex `v >= 1` (an earlier vertex in a validated pack).
    fn of(&self, v: usize) -> usize;

    /// `out`'s vertices (three values each), in order, each plus its parent's as already
    /// summed: residuals become values. Every parent is before its vertex (validation).
    fn add_parents(&self, out: &mut [i32]);
}

/// The pack's vertex parents, `WIDTH` little-endian bytes each (`v - parent`; none for width 0,
/// where entry `v` is `v`), the width dispatched once per frame rather than per entry. Only
/// ever the validated pack's ([`with_parents`]): [`Parents::add_parents`] relies on every entry
/// being `1..=v`.
struct Listed<'a, const WIDTH: usize>(&'a [u8]);

impl<const WIDTH: usize> Parents for Listed<'_, WIDTH> {
    #[inline(always)]
    fn of(&self, v: usize) -> usize {
        // Stored as how far back the parent is (validated: 1 to `v`).
        let back = match self.0[WIDTH * v..WIDTH * v + WIDTH].first_chunk::<WIDTH>() {
            Some(b) if WIDTH > 0 => back_of(b),
            _ => v,
        };
        v.wrapping_sub(back)
    }

    #[inline(always)]
    fn add_parents(&self, out: &mut [i32]) {
        let (vertices, _) = out.as_chunks_mut::<3>();
        if WIDTH == 0 {
            // Every parent is vertex 0.
            if let Some((&mut first, rest)) = vertices.split_first_mut() {
                for o in rest {
                    *o = core::array::from_fn(|a| o[a].wrapping_add(first[a]));
                }
            }
            return;
        }
        // The entries read in step with the vertices, four a round, and no index checked: this
        // loop is the bulk of the pass, so it carries nothing but the loads, the adds and the
        // stores (a parent just stored comes from the store buffer; BENCHMARKS.md).
        let (backs, _) = self.0.as_chunks::<WIDTH>();
        let n = vertices.len().min(backs.len());
        if n < 2 {
            return;
        }
        let at = vertices.as_mut_ptr();
        let add = |v: usize, b: &[u8; WIDTH]| {
            let back = back_of(b);
            debug_assert!((1..=v).contains(&back), "vertex {v}: parent {back} back");
            // SAFETY: these are the pack's vertex parents, which validation at open
            // (`surfpack_formats::read`, "vertex parents") gives an entry `1..=v` back for every
            // vertex `v >= 1`, and which stay as validated while the pack lives (as everything
            // the archive's references reach). So `v - back <= v - 1` and `v < n`: two
            // vertices of `vertices`, the parent read before the vertex is written.
            unsafe {
                let parent = *at.add(v - back);
                let o = &mut *at.add(v);
                *o = core::array::from_fn(|a| o[a].wrapping_add(parent[a]));
            }
        };
        let (rounds, rest) = backs[1..n].as_chunks::<4>();
        #[cfg(target_arch = "x86_64")]
        for (r, four) in rounds.iter().enumerate() {
            let back = |j: usize| {
                let back = back_of(&four[j]);
                debug_assert!(
                    (1..=1 + 4 * r + j).contains(&back),
                    "vertex {}: parent {back} back",
                    1 + 4 * r + j
                );
                back
            };
            // SAFETY: as in `add`: vertex `v = 1 + 4 r + j` and its parent `v - back` are
            // vertices of `vertices` (validation), and `add_parent_x86::<J>` reads the parent
            // then reads and writes the vertex, `12 J` bytes after vertex `1 + 4 r`.
            unsafe {
                let o = at.add(1 + 4 * r);
                add_parent_x86::<0>(o, back(0));
                add_parent_x86::<1>(o, back(1));
                add_parent_x86::<2>(o, back(2));
                add_parent_x86::<3>(o, back(3));
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        for (r, four) in rounds.iter().enumerate() {
            for (j, b) in four.iter().enumerate() {
                add(1 + 4 * r + j, b);
            }
        }
        for (j, b) in rest.iter().enumerate() {
            add(1 + 4 * rounds.len() + j, b);
        }
    }
}

/// How far back entry `b` of [`Listed`] (`WIDTH` little-endian bytes, `WIDTH > 0`) puts its
/// vertex's parent.
#[inline(always)]
fn back_of<const WIDTH: usize>(b: &[u8; WIDTH]) -> usize {
    match WIDTH {
        1 => b[0] as usize,
        2 => u16::from_le_bytes([b[0], b[1]]) as usize,
        _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize,
    }
}

/// The vertex `J` after `o` plus its parent `back` vertices before it, as
/// [`Parents::add_parents`] adds them, in ten instructions: written out because LLVM works out the
/// parent's address twice (six instructions where three do). Where parents are far back the
/// loop is bound by its instructions; where a parent is the vertex just summed, by the store it
/// waits on (about 11 cycles; BENCHMARKS.md, "the vertex parents' chains through memory").
///
/// # Safety
/// The vertex `o + J` and the vertex `back` before it are readable (and the first writable).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn add_parent_x86<const J: usize>(o: *mut [i32; 3], back: usize) {
    // SAFETY: the caller's; the parent's 12 bytes are at `o + 12 J - 12 back`, read before the
    // vertex's are written; the adds wrap, as `i32::wrapping_add`.
    unsafe {
        core::arch::asm!(
            "lea {b}, [{b} + 2*{b}]",
            "neg {b}",
            "movq {p}, qword ptr [{o} + 4*{b} + {d}]",
            "mov {z:e}, dword ptr [{o} + 4*{b} + {d} + 8]",
            "movq {x}, qword ptr [{o} + {d}]",
            "paddd {x}, {p}",
            "movq qword ptr [{o} + {d}], {x}",
            "add dword ptr [{o} + {d} + 8], {z:e}",
            o = in(reg) o,
            b = inout(reg) back => _,
            d = const 12 * J,
            p = out(xmm_reg) _,
            x = out(xmm_reg) _,
            z = out(reg) _,
            options(nostack),
        );
    }
}

/// Words [`Reader::values`] reads from: a group of [`STATES`] values takes at most 12 (a
/// symbol's renormalization and two extra-bits chunks' each), and a power of two lets an index
/// be masked into bounds instead of checked.
const WINDOW: usize = 16;
/// [`Reader::block`] and [`values_one_at_a_time`] are written for four states.
const _: () = assert!(STATES == 4 && 3 * STATES <= WINDOW && EXTRA_CHUNK_BITS == 16);

/// Where a [`Reader`]'s words come from: a slice in memory, or a stream paged in from storage.
trait Words {
    /// Word `i` (0 past the end).
    fn word(&mut self, i: usize) -> u32;

    /// Words `i..i + WINDOW` when they are all in the stream and at hand (`None`: read them
    /// one at a time with [`Words::word`]).
    fn window(&mut self, i: usize) -> Option<&[u16; WINDOW]>;
}

impl<W: Words> Words for &mut W {
    #[inline(always)]
    fn word(&mut self, i: usize) -> u32 {
        (**self).word(i)
    }

    #[inline(always)]
    fn window(&mut self, i: usize) -> Option<&[u16; WINDOW]> {
        (**self).window(i)
    }
}

/// The plain reading the tests compare [`InMemory`]'s padded windows with.
#[cfg(test)]
impl Words for &[u16] {
    #[inline(always)]
    fn word(&mut self, i: usize) -> u32 {
        self.get(i).map_or(0, |&w| w as u32)
    }

    #[inline(always)]
    fn window(&mut self, i: usize) -> Option<&[u16; WINDOW]> {
        self.get(i..)?.first_chunk()
    }
}

/// A stream in memory, its last words also copied into a zero-padded buffer, so that the
/// stream's last groups read one window as the others do (words past the end are 0) instead of
/// word by word.
struct InMemory<'a> {
    words: &'a [u16],
    tail: [u16; 2 * WINDOW],
    /// Stream index of `tail[0]`.
    tail_start: usize,
}

impl<'a> InMemory<'a> {
    fn new(words: &'a [u16]) -> Self {
        let tail_start = words.len().saturating_sub(WINDOW);
        let mut tail = [0; 2 * WINDOW];
        tail[..words.len() - tail_start].copy_from_slice(&words[tail_start..]);
        InMemory {
            words,
            tail,
            tail_start,
        }
    }
}

impl Words for InMemory<'_> {
    #[inline(always)]
    fn word(&mut self, i: usize) -> u32 {
        self.words.get(i).map_or(0, |&w| w as u32)
    }

    #[inline(always)]
    fn window(&mut self, i: usize) -> Option<&[u16; WINDOW]> {
        match self.words.get(i..).and_then(|w| w.first_chunk()) {
            Some(window) => Some(window),
            None => self.tail.get(i.wrapping_sub(self.tail_start)..)?.first_chunk(),
        }
    }
}

/// A stream paged in from storage, its next words copied into a buffer so that a group's
/// words are one window as in memory. Every word is read from the page once, in order (up to
/// 63 words ahead of the decoder), so the page loads at the same words as when the decoder read
/// them one at a time; past the stream's end they are 0.
struct Buffered<'r, 'a, 'p> {
    paged: &'r mut crate::storage::Paged<'a, 'p>,
    buffer: [u16; BUFFERED],
    /// Stream index of `buffer[0]`; at first [`NOTHING_BUFFERED`], which no index is within a
    /// buffer of.
    first: usize,
}

/// Words [`Buffered`] holds.
const BUFFERED: usize = 64;
/// [`Buffered::first`] before the first copy: `i - NOTHING_BUFFERED` (wrapping) is far above
/// [`BUFFERED`] for any stream index `i`.
const NOTHING_BUFFERED: usize = usize::MAX / 2;

impl<'r, 'a, 'p> Buffered<'r, 'a, 'p> {
    fn new(paged: &'r mut crate::storage::Paged<'a, 'p>) -> Self {
        Buffered {
            paged,
            buffer: [0; BUFFERED],
            first: NOTHING_BUFFERED,
        }
    }

    /// Makes the buffer start at word `i`: the words it holds from `i` on move to its front,
    /// the rest are read after them.
    #[cold]
    #[inline(never)]
    fn fill(&mut self, i: usize) {
        let kept = match i.wrapping_sub(self.first) {
            at if at < BUFFERED => {
                self.buffer.copy_within(at.., 0);
                BUFFERED - at
            }
            _ => 0,
        };
        let from = i.saturating_add(kept);
        for (k, w) in self.buffer[kept..].iter_mut().enumerate() {
            *w = self.paged.word(from.saturating_add(k));
        }
        self.first = i;
    }
}

impl Words for Buffered<'_, '_, '_> {
    #[inline(always)]
    fn word(&mut self, i: usize) -> u32 {
        match self.buffer.get(i.wrapping_sub(self.first)) {
            Some(&w) => w as u32,
            None => self.paged.word(i) as u32,
        }
    }

    #[inline(always)]
    fn window(&mut self, i: usize) -> Option<&[u16; WINDOW]> {
        if i.wrapping_sub(self.first) > BUFFERED - WINDOW {
            self.fill(i);
        }
        self.buffer[i.wrapping_sub(self.first)..].first_chunk()
    }
}

/// `body` for `i` = 0 to 11 written out: constant indices keep the four rANS states and the
/// per-axis predictions in registers (a loop indexes them in memory).
macro_rules! unrolled {
    (|$i:ident| $body:block) => {{
        unrolled!(@ $i $body; 0 1 2 3 4 5 6 7 8 9 10 11)
    }};
    (@ $i:ident $body:block; $($n:literal)*) => {{
        $({
            #[allow(non_upper_case_globals)]
            const $i: usize = $n;
            $body
        })*
    }};
}

/// A frame's stream: the states, then the renormalization words, read in order.
struct Reader<W: Words> {
    words: W,
    next: usize,
    states: [u32; STATES],
}

impl<W: Words> Reader<W> {
    fn new(mut words: W) -> Self {
        let states = core::array::from_fn(|j| words.word(2 * j) | (words.word(2 * j + 1) << 16));
        Reader {
            words,
            next: 2 * STATES,
            states,
        }
    }

    /// `x` brought back to `[RANS_L, 2^32)` with the next word if it fell below. Without a
    /// branch: whether a state renormalizes is close to random, a branch would mispredict.
    #[inline(always)]
    fn renormalized(&mut self, x: u32) -> u32 {
        let w = self.words.word(self.next);
        let low = x < RANS_L;
        self.next += low as usize;
        if low {
            (x << 16) | w
        } else {
            x
        }
    }

    /// The [`code`] of the next symbol of state `s`: one table read, one multiply.
    #[inline(always)]
    fn code(&mut self, s: usize, table: &Table) -> u32 {
        let x = self.states[s];
        let entry = table[(x & SLOT_MASK) as usize];
        let x = (entry >> FREQUENCY_SHIFT) * (x >> SCALE_BITS) + ((entry >> OFFSET_SHIFT) & SLOT_MASK);
        self.states[s] = self.renormalized(x);
        entry & CODE_MASK
    }

    /// The residual of the next coordinate (its zigzag value undone), coded with state `s`: a
    /// direct symbol's, or a symbol's and its extra bits (up to [`EXTRA_CHUNK_BITS`] at once;
    /// fine grids make them common).
    #[inline(always)]
    fn value(&mut self, s: usize, table: &Table) -> i32 {
        let code = self.code(s, table);
        if code < EXTRA_CODES {
            return direct_residual(code);
        }
        let symbol = code - (EXTRA_CODES - coding::DIRECT_SYMBOLS);
        let count = coding::extra_bits(symbol);
        if count > EXTRA_CHUNK_BITS {
            return self.escaped(s, symbol);
        }
        let x = self.states[s];
        let bits = x & ((1 << count) - 1);
        self.states[s] = self.renormalized(x >> count);
        unzigzag((1 << count) | bits)
    }

    /// [`Reader::value`] of value `i` of the stream (state `i % STATES`). A constant state per
    /// arm: indexing the states by a variable would keep them in memory in every loop that
    /// decodes with this reader, not only in this one.
    #[inline(always)]
    fn value_at(&mut self, i: usize, table: &Table) -> i32 {
        match i % STATES {
            0 => self.value(0, table),
            1 => self.value(1, table),
            2 => self.value(2, table),
            _ => self.value(3, table),
        }
    }

    /// The values of one block of 12 coordinates (three groups).
    #[inline(always)]
    fn block(&mut self, table: &Table) -> [i32; 12] {
        let (a, b, c) = (self.values(table), self.values(table), self.values(table));
        let mut out = [0i32; 12];
        out[..4].copy_from_slice(&a);
        out[4..8].copy_from_slice(&b);
        out[8..].copy_from_slice(&c);
        out
    }

    /// The next value of each state in turn (one group of coordinates), as [`Reader::value`]
    /// for states `0..STATES` gives them, reading the words from one window of the stream.
    /// A direct symbol (most of them) takes one branch-free renormalization; extra bits take
    /// a branch, which [`extra_bits`] follows (a second renormalization, after the bits).
    #[inline(always)]
    fn values(&mut self, table: &Table) -> [i32; STATES] {
        let Some(window) = self.words.window(self.next) else {
            // Near the end of the stream: word by word.
            let (values, states, next) = values_one_at_a_time(&mut self.words, self.next, self.states, table);
            (self.states, self.next) = (states, next);
            return values;
        };
        let mut at = 0;
        let mut values = [0i32; STATES];
        // Constant indices (not a loop): the states stay in registers.
        unrolled!(@ s {
            {
                let x = self.states[s];
                let entry = table[(x & SLOT_MASK) as usize];
                let x = (entry >> FREQUENCY_SHIFT) * (x >> SCALE_BITS) + ((entry >> OFFSET_SHIFT) & SLOT_MASK);
                let code = entry & CODE_MASK;
                let low = x < RANS_L;
                let x = core::hint::select_unpredictable(low, x << 16 | window[at % WINDOW] as u32, x);
                at += low as usize;
                (self.states[s], values[s], at) = if code < EXTRA_CODES {
                    (x, direct_residual(code), at)
                } else {
                    extra_bits(x, code, window, at)
                };
            }
        }; 0 1 2 3);
        self.next += at;
        values
    }

    /// A value of more than [`EXTRA_CHUNK_BITS`] extra bits, read lowest chunk first.
    #[inline(always)]
    fn escaped(&mut self, s: usize, symbol: u32) -> i32 {
        let count = coding::extra_bits(symbol);
        let mut bits = 0;
        let mut shift = 0;
        while shift < count {
            let k = (count - shift).min(EXTRA_CHUNK_BITS);
            let x = self.states[s];
            bits |= (x & ((1 << k) - 1)) << shift;
            self.states[s] = self.renormalized(x >> k);
            shift += k;
        }
        unzigzag(value_of(symbol, bits))
    }
}

/// [`Reader::values`] through [`Reader::value`], for a reader's words, next word and states
/// (rare: kept out of the decoding loop, and given the states by value so that they stay in
/// registers there). The values, then the states and next word after them.
#[cold]
#[inline(never)]
fn values_one_at_a_time<W: Words>(
    words: &mut W,
    next: usize,
    states: [u32; STATES],
    table: &Table,
) -> ([i32; STATES], [u32; STATES], usize) {
    let mut reader = Reader { words, next, states };
    let values = [
        reader.value(0, table),
        reader.value(1, table),
        reader.value(2, table),
        reader.value(3, table),
    ];
    (values, reader.states, reader.next)
}

/// The extra bits of the symbol of [`code`] `code` (at least [`EXTRA_CODES`]) from state `x`
/// (renormalized after the symbol) and the words of `window` from `at` on, as [`Reader::value`]
/// reads them: the new state, the residual and the next word.
#[inline(always)]
fn extra_bits(x: u32, code: u32, window: &[u16; WINDOW], at: usize) -> (u32, i32, usize) {
    let symbol = code - (EXTRA_CODES - coding::DIRECT_SYMBOLS);
    let count = coding::extra_bits(symbol);
    if count > EXTRA_CHUNK_BITS {
        return escaped_bits(x, symbol, window, at);
    }
    let bits = x & ((1 << count) - 1);
    let x = x >> count;
    let low = x < RANS_L;
    let x = core::hint::select_unpredictable(low, x << 16 | window[at % WINDOW] as u32, x);
    (x, unzigzag(1 << count | bits), at + low as usize)
}

/// [`extra_bits`] of more than [`EXTRA_CHUNK_BITS`] bits, lowest chunk first (rare).
#[cold]
#[inline(never)]
fn escaped_bits(mut x: u32, symbol: u32, window: &[u16; WINDOW], mut at: usize) -> (u32, i32, usize) {
    let count = coding::extra_bits(symbol);
    let mut bits = 0;
    let mut shift = 0;
    while shift < count {
        let k = (count - shift).min(EXTRA_CHUNK_BITS);
        bits |= (x & ((1 << k) - 1)) << shift;
        x >>= k;
        if x < RANS_L {
            x = x << 16 | window[at % WINDOW] as u32;
            at += 1;
        }
        shift += k;
    }
    (x, unzigzag(value_of(symbol, bits)), at)
}

/// A decoding table: entry `slot` of a symbol of frequency `f` starting at `start` is
/// `f << FREQUENCY_SHIFT | (slot - start) << OFFSET_SHIFT | code(symbol)`, so that decoding
/// state `x` becomes `f * (x >> SCALE_BITS) + slot - start` from one read.
type Table = [u32; TABLE_WORDS];
const SLOT_MASK: u32 = (1 << SCALE_BITS) - 1;
const CODE_MASK: u32 = 63;
const OFFSET_SHIFT: u32 = 6;
/// Frequencies reach `1 << SCALE_BITS` (a table of one symbol): 13 bits above the offset.
const FREQUENCY_SHIFT: u32 = OFFSET_SHIFT + SCALE_BITS;
/// Codes from here on are symbols with extra bits ([`code`]).
const EXTRA_CODES: u32 = 32;
const _: () = assert!(
    coding::DIRECT_SYMBOLS <= EXTRA_CODES
        && coding::SYMBOLS - coding::DIRECT_SYMBOLS as usize + EXTRA_CODES as usize <= CODE_MASK as usize + 1
        && FREQUENCY_SHIFT + SCALE_BITS < 32
);

/// What a table entry holds for `symbol`: a direct symbol's residual plus 8 (below
/// [`EXTRA_CODES`]: one subtraction gives the residual, where the zigzag value would take four
/// operations to undo), or the symbol moved up to [`EXTRA_CODES`] and on.
fn code(symbol: u32) -> u32 {
    if symbol < coding::DIRECT_SYMBOLS {
        (unzigzag(symbol) + DIRECT_BIAS) as u32
    } else {
        symbol - coding::DIRECT_SYMBOLS + EXTRA_CODES
    }
}

/// The largest negative direct residual's size: direct residuals are `-8..=7`.
const DIRECT_BIAS: i32 = coding::DIRECT_SYMBOLS as i32 / 2;

/// The residual of a direct symbol's [`code`].
#[inline(always)]
fn direct_residual(code: u32) -> i32 {
    code as i32 - DIRECT_BIAS
}

/// Fills the decoding table of a (validated) frequency table. Slots past the frequencies' sum
/// (none in a valid pack) get frequency 0: a corrupt stream decodes to wrong values, in bounds.
fn build_table(frequencies: &[u16_le], table: &mut [u32]) {
    let mut at = 0usize;
    for (s, f) in frequencies.iter().enumerate() {
        let f = f.to_native() as usize;
        let end = (at + f).min(table.len());
        for (offset, entry) in table[at..end].iter_mut().enumerate() {
            *entry = (f as u32) << FREQUENCY_SHIFT | (offset as u32) << OFFSET_SHIFT | code(s as u32);
        }
        at = end;
    }
    table[at..].fill(0);
}

/// Key frame: each coordinate predicted from the same axis of the vertex before.
fn decode_key<R: Residuals>(mut reader: R, out: &mut [i32]) {
    let mut previous = [0i32; 3];
    let mut blocks = out.chunks_exact_mut(12);
    for block in &mut blocks {
        let values = reader.block((&*block).try_into().expect("12 values"));
        unrolled!(|i| {
            let q = previous[i % 3].wrapping_add(values[i]);
            block[i] = q;
            previous[i % 3] = q;
        });
    }
    for (i, o) in blocks.into_remainder().iter_mut().enumerate() {
        let q = previous[i % 3].wrapping_add(reader.value_at(i, *o));
        *o = q;
        previous[i % 3] = q;
    }
}

/// Where a frame's residuals come from, in order: a rANS stream decoded as the frame is
/// ([`Entropy`]), or the frame's buffer itself, which a prefix-coded frame's residuals fill
/// first ([`InPlace`]).
trait Residuals {
    /// Whether the residuals are the frame's buffer itself ([`InPlace`]).
    const IN_PLACE: bool = false;
    /// The next 12 residuals; `current` is what the frame's buffer holds at their place.
    fn block(&mut self, current: &[i32; 12]) -> [i32; 12];
    /// Residual `i` of the frame's last values (fewer than a block, `i` counted from the first
    /// of them, which starts a group of states); `current` as for [`Residuals::block`].
    fn value_at(&mut self, i: usize, current: i32) -> i32;
}

/// A rANS stream and its table.
struct Entropy<'t, W: Words> {
    reader: Reader<W>,
    table: &'t Table,
}

impl<W: Words> Residuals for Entropy<'_, W> {
    #[inline(always)]
    fn block(&mut self, _: &[i32; 12]) -> [i32; 12] {
        self.reader.block(self.table)
    }

    #[inline(always)]
    fn value_at(&mut self, i: usize, _: i32) -> i32 {
        self.reader.value_at(i, self.table)
    }
}

/// Residuals already in the frame's buffer.
struct InPlace;

impl Residuals for InPlace {
    const IN_PLACE: bool = true;

    #[inline(always)]
    fn block(&mut self, current: &[i32; 12]) -> [i32; 12] {
        *current
    }

    #[inline(always)]
    fn value_at(&mut self, _: usize, current: i32) -> i32 {
        current
    }
}

impl<R: Residuals> Residuals for &mut R {
    const IN_PLACE: bool = R::IN_PLACE;

    #[inline(always)]
    fn block(&mut self, current: &[i32; 12]) -> [i32; 12] {
        (**self).block(current)
    }

    #[inline(always)]
    fn value_at(&mut self, i: usize, current: i32) -> i32 {
        (**self).value_at(i, current)
    }
}

/// Where an inter frame's decoded coordinates go besides their buffer: called once per block of
/// 12 coordinates (4 vertices; the last block shorter) with the previous frame's values.
trait Sink {
    fn block(&mut self, at: usize, previous: &[i32], decoded: &[i32]);
}

/// Decoding only.
struct Keep;

impl Sink for Keep {
    #[inline(always)]
    fn block(&mut self, _: usize, _: &[i32], _: &[i32]) {}
}

/// Decoding frame `a + 1` and blending it with frame `a` in the same pass
/// ([`crate::decode::blend_grid`]'s arithmetic, so the same bits).
struct BlendInto<'o, const ACCUMULATE: bool> {
    out: &'o mut [f32],
    weights: GridWeights,
}

impl<const ACCUMULATE: bool> Sink for BlendInto<'_, ACCUMULATE> {
    #[inline(always)]
    fn block(&mut self, at: usize, previous: &[i32], decoded: &[i32]) {
        let out = &mut self.out[at..at + decoded.len()];
        self.weights.blend::<ACCUMULATE>(previous, decoded, out);
    }
}

/// Inter frame: each coordinate's motion since the previous frame beyond the predicted one
/// (`ORDER2`: the motion from `prev2` to `prev` continues), itself predicted (`NEIGHBOUR`) from
/// the same axis of the vertex before.
fn decode_inter<R: Residuals, const NEIGHBOUR: bool, const ORDER2: bool>(
    mut reader: R,
    prev: &[i32],
    prev2: &[i32],
    out: &mut [i32],
    sink: &mut impl Sink,
) {
    let mut motion = [0i32; 3];
    let mut blocks = out.chunks_exact_mut(12);
    let mut before = prev.chunks_exact(12).zip(prev2.chunks_exact(12));
    for (at, (block, (old, older))) in (&mut blocks).zip(&mut before).enumerate() {
        let (block, old, older): (&mut [i32; 12], &[i32; 12], &[i32; 12]) = (
            block.try_into().unwrap(),
            old.try_into().unwrap(),
            older.try_into().unwrap(),
        );
        let values = reader.block(block);
        unrolled!(|i| {
            let r = values[i];
            let d = if NEIGHBOUR { motion[i % 3].wrapping_add(r) } else { r };
            let m = if ORDER2 { old[i].wrapping_sub(older[i]) } else { 0 };
            block[i] = old[i].wrapping_add(m).wrapping_add(d);
            motion[i % 3] = d;
        });
        sink.block(at * 12, old, block);
    }
    let done = out.len() - out.len() % 12;
    let tail = &mut out[done..];
    for (i, o) in tail.iter_mut().enumerate() {
        let r = reader.value_at(i, *o);
        let d = if NEIGHBOUR { motion[i % 3].wrapping_add(r) } else { r };
        let (old, older) = (prev[done + i], prev2[done + i]);
        let m = if ORDER2 { old.wrapping_sub(older) } else { 0 };
        *o = old.wrapping_add(m).wrapping_add(d);
        motion[i % 3] = d;
    }
    sink.block(done, &prev[done..done + tail.len()], tail);
}

/// Key frame predicted from vertex parents: each coordinate from the same axis of the vertex's
/// parent (0 for vertex 0).
fn decode_key_parented<R: Residuals, P: Parents>(mut reader: R, parents: &P, out: &mut [i32]) {
    decode_from_parents(&mut reader, parents, out);
}

/// `out` from the stream's residuals, each coordinate predicted from the same axis of its
/// vertex's parent, decoded before it (0 for vertex 0): a key frame's positions, or an inter
/// frame's motions.
#[inline(always)]
fn decode_from_parents<R: Residuals, P: Parents>(reader: &mut R, parents: &P, out: &mut [i32]) {
    if R::IN_PLACE {
        // Each vertex after its parent, read back from the buffer: no branch on where the
        // parent is (a parent just stored comes from the store buffer).
        parents.add_parents(out);
        return;
    }
    let len = out.len();
    let n = len / 3;
    let mut v = 0;
    while v + 4 <= n {
        let (done, block) = out.split_at_mut(3 * v);
        let block: &mut [i32; 12] = block.first_chunk_mut().expect("4 vertices left");
        let values = reader.block(block);
        for j in 0..4 {
            let r = [0, 1, 2].map(|a| values[3 * j + a]);
            // The parent's values: in an earlier block or earlier in this one (vertex 0 has
            // none, nor has a parent that is not earlier, which validation refuses).
            let p = if v + j == 0 { usize::MAX } else { parents.of(v + j) };
            let parent = if p < v {
                done.get(3 * p..3 * p + 3).map_or([0; 3], |m| [m[0], m[1], m[2]])
            } else {
                let k = p.wrapping_sub(v);
                if k < j {
                    [block[3 * k], block[3 * k + 1], block[3 * k + 2]]
                } else {
                    [0; 3]
                }
            };
            for a in 0..3 {
                block[3 * j + a] = parent[a].wrapping_add(r[a]);
            }
        }
        v += 4;
    }
    for (i, c) in (3 * v..len).enumerate() {
        let vertex = c / 3;
        let p = if vertex == 0 { usize::MAX } else { parents.of(vertex) };
        let predicted = if p < vertex { out[3 * p + c % 3] } else { 0 };
        out[c] = predicted.wrapping_add(reader.value_at(i, out[c]));
    }
}

/// Inter frame with the neighbour predicted from vertex parents: a coordinate's motion beyond
/// the predicted one (`ORDER2`: the motion from `prev2` to `prev` continues) is predicted from
/// the same axis of its parent's. Two passes: the motions first, in `out`
/// ([`decode_from_parents`]), then the frame from them, a block at a time into `sink`.
fn decode_inter_parented<R: Residuals, P: Parents, const ORDER2: bool>(
    mut reader: R,
    parents: &P,
    prev: &[i32],
    prev2: &[i32],
    out: &mut [i32],
    sink: &mut impl Sink,
) {
    decode_from_parents(&mut reader, parents, out);
    #[cfg(target_arch = "x86_64")]
    if crate::decode::has_avx512() {
        // SAFETY: the CPU has AVX-512F and AVX2 (checked just above).
        return unsafe { motions_to_frame_avx512::<ORDER2>(prev, prev2, out, sink) };
    }
    #[cfg(target_arch = "x86_64")]
    if crate::decode::has_avx2() {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { motions_to_frame_avx2::<ORDER2>(prev, prev2, out, sink) };
    }
    motions_to_frame::<ORDER2, 12>(prev, prev2, out, sink)
}

/// [`motions_to_frame`] compiled for AVX2 (eight lanes where baseline x86-64 has four: the same
/// integer sums and the same float operations in the same order, so the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn motions_to_frame_avx2<const ORDER2: bool>(prev: &[i32], prev2: &[i32], out: &mut [i32], sink: &mut impl Sink) {
    // Blocks of 24: three whole registers (12 takes a masked one).
    motions_to_frame::<ORDER2, 24>(prev, prev2, out, sink)
}

/// [`motions_to_frame`] compiled for AVX-512F (sixteen lanes: the same sums and float
/// operations in the same order, so the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
fn motions_to_frame_avx512<const ORDER2: bool>(prev: &[i32], prev2: &[i32], out: &mut [i32], sink: &mut impl Sink) {
    // Blocks of 48: three whole registers.
    motions_to_frame::<ORDER2, 48>(prev, prev2, out, sink)
}

/// The frame from its motions `out` (as [`decode_from_parents`] left them) and the frames
/// before (`ORDER2`: the motion from `prev2` to `prev` continues), a block at a time into `sink`.
#[inline(always)]
fn motions_to_frame<const ORDER2: bool, const BLOCK: usize>(
    prev: &[i32],
    prev2: &[i32],
    out: &mut [i32],
    sink: &mut impl Sink,
) {
    let len = out.len().min(prev.len()).min(prev2.len());
    let out = &mut out[..len];
    let one = |c: usize, out: &mut [i32]| {
        let m = if ORDER2 { prev[c].wrapping_sub(prev2[c]) } else { 0 };
        out[c] = prev[c].wrapping_add(m).wrapping_add(out[c]);
    };
    // The blocks from where the frame starts a line (the output starts where it does:
    // `bind_slot`), so that each register loads and stores one line; the coordinates before
    // one by one.
    let head = crate::decode::to_line(out.as_ptr() as usize).min(len);
    for c in 0..head {
        one(c, out);
    }
    sink.block(0, &prev[..head], &out[..head]);
    // Fixed-size blocks: no bounds checks, vectorized.
    let done = head + (len - head) / BLOCK * BLOCK;
    let blocks = out[head..done]
        .as_chunks_mut::<BLOCK>()
        .0
        .iter_mut()
        .zip(prev[head..done].as_chunks::<BLOCK>().0)
        .zip(prev2[head..done].as_chunks::<BLOCK>().0);
    for (at, ((block, old), older)) in blocks.enumerate() {
        for i in 0..BLOCK {
            let m = if ORDER2 { old[i].wrapping_sub(older[i]) } else { 0 };
            block[i] = old[i].wrapping_add(m).wrapping_add(block[i]);
        }
        sink.block(head + BLOCK * at, old, block);
    }
    for c in done..len {
        one(c, out);
    }
    sink.block(done, &prev[done..len], &out[done..len]);
}

fn as_i32(words: &[u32]) -> &[i32] {
    // SAFETY: i32 and u32 have the same size and alignment and every bit pattern is valid.
    unsafe { core::slice::from_raw_parts(words.as_ptr().cast(), words.len()) }
}

fn as_f32(words: &[u32]) -> &[f32] {
    // SAFETY: f32 and u32 have the same size and alignment and every bit pattern is valid.
    unsafe { core::slice::from_raw_parts(words.as_ptr().cast(), words.len()) }
}

fn as_f32_mut(words: &mut [u32]) -> &mut [f32] {
    // SAFETY: f32 and u32 have the same size and alignment and every bit pattern is valid.
    unsafe { core::slice::from_raw_parts_mut(words.as_mut_ptr().cast(), words.len()) }
}

fn as_u32_mut(words: &mut [f32]) -> &mut [u32] {
    // SAFETY: f32 and u32 have the same size and alignment and every bit pattern is valid.
    unsafe { core::slice::from_raw_parts_mut(words.as_mut_ptr().cast(), words.len()) }
}

fn as_i32_mut(words: &mut [u32]) -> &mut [i32] {
    // SAFETY: as for `as_i32`; the borrow is unique.
    unsafe { core::slice::from_raw_parts_mut(words.as_mut_ptr().cast(), words.len()) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pass from a frame's motions to the frame, blended into `f32`s: the AVX2 and AVX-512
    /// builds (where the CPU has them) give the portable build's bits, with constant velocity
    /// and without, accumulating and not; 1,001 vertices (whole blocks of 48, 24 and 12, and a
    /// short one), some values past the grid's range (clamped). And at every place of the
    /// frame and the output in a 64-byte line (the blocks then start at other coordinates,
    /// `to_line`), each build gives the bits it gives at a line's start.
    #[test]
    fn the_motions_pass_gives_the_portable_bits() {
        let len = 3 * 1001;
        let value = |i: usize, k: usize| ((i * 7919 + k * 104_729) % 4001) as i32 - 2000;
        let (prev, prev2, motions): (std::vec::Vec<i32>, std::vec::Vec<i32>, std::vec::Vec<i32>) = (
            (0..len).map(|i| value(i, 1)).collect(),
            (0..len).map(|i| value(i, 2)).collect(),
            (0..len).map(|i| value(i, 3) / 8).collect(),
        );
        let range = GridRange {
            lo: [-1500.0, -1800.0, -900.0],
            hi: [1500.0, 1200.0, 1900.0],
        };
        let weights = GridWeights::new([0.5, -1.25, 3.0], 1.7e-3, range, 0.375, 0.8);
        fn run<const ORDER2: bool, const ACCUMULATE: bool>(
            which: usize,
            (prev, prev2, motions): (&[i32], &[i32], &[i32]),
            weights: GridWeights,
        ) -> (std::vec::Vec<i32>, std::vec::Vec<u32>) {
            run_at::<ORDER2, ACCUMULATE>(which, (prev, prev2, motions), weights, 0)
        }
        /// [`run`] with the frame and the output `shift` words after a line's start.
        fn run_at<const ORDER2: bool, const ACCUMULATE: bool>(
            which: usize,
            (prev, prev2, motions): (&[i32], &[i32], &[i32]),
            weights: GridWeights,
            shift: usize,
        ) -> (std::vec::Vec<i32>, std::vec::Vec<u32>) {
            let len = motions.len();
            let mut frame_words = std::vec![0i32; len + 32];
            let at = frame_words.as_ptr().align_offset(64) + shift;
            let frame = &mut frame_words[at..at + len];
            frame.copy_from_slice(motions);
            let mut out_words = std::vec![0f32; len + 32];
            let at = out_words.as_ptr().align_offset(64) + shift;
            let out = &mut out_words[at..at + len];
            out.iter_mut().enumerate().for_each(|(i, o)| *o = i as f32 * 0.01);
            let mut sink = BlendInto::<ACCUMULATE> { out, weights };
            match which {
                0 => motions_to_frame::<ORDER2, 12>(prev, prev2, frame, &mut sink),
                #[cfg(target_arch = "x86_64")]
                // SAFETY: build 1 only where the CPU has AVX2 (the caller checks).
                1 => unsafe { motions_to_frame_avx2::<ORDER2>(prev, prev2, frame, &mut sink) },
                #[cfg(target_arch = "x86_64")]
                // SAFETY: build 2 only where the CPU has AVX-512F and AVX2 (the caller checks).
                _ => unsafe { motions_to_frame_avx512::<ORDER2>(prev, prev2, frame, &mut sink) },
                #[cfg(not(target_arch = "x86_64"))]
                _ => unreachable!(),
            }
            (frame.to_vec(), sink.out.iter().map(|v| v.to_bits()).collect())
        }
        let frames = (&prev[..], &prev2[..], &motions[..]);
        let mut builds = std::vec![0];
        #[cfg(target_arch = "x86_64")]
        {
            if crate::decode::has_avx2() {
                builds.push(1);
            }
            if crate::decode::has_avx512() {
                builds.push(2);
            } else {
                std::println!("skipped: the AVX-512 build (the CPU has no AVX-512F)");
            }
        }
        for &which in &builds[1..] {
            // Each of order 2 or not and accumulating or not, against the portable build.
            macro_rules! same {
                ($order2:literal, $accumulate:literal) => {
                    assert_eq!(
                        run::<$order2, $accumulate>(which, frames, weights),
                        run::<$order2, $accumulate>(0, frames, weights),
                        "build {which}, order 2 {}, accumulating {}",
                        $order2,
                        $accumulate
                    )
                };
            }
            same!(true, false);
            same!(true, true);
            same!(false, false);
            same!(false, true);
        }
        for &which in &builds {
            for shift in 1..16 {
                assert_eq!(
                    run_at::<true, true>(which, frames, weights, shift),
                    run_at::<true, true>(which, frames, weights, 0),
                    "build {which}, frame and output {shift} words into a line"
                );
            }
        }
        let (frame, _) = run::<true, false>(0, frames, weights);
        assert_eq!(frame[7], prev[7] + (prev[7] - prev2[7]) + motions[7]);
    }

    /// xorshift64*: the same pseudo-random words on every run.
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
        }

        fn below(&mut self, n: u64) -> u64 {
            self.next() % n
        }
    }

    /// A valid frequency table: a few symbols share the range, weighted towards small ones,
    /// with escapes (more than 16 extra bits) and single-symbol tables among them.
    fn frequencies(rng: &mut Rng) -> [u16; coding::SYMBOLS] {
        let mut f = [0u16; coding::SYMBOLS];
        let mut left = 1u32 << SCALE_BITS;
        let used = 1 + rng.below(coding::SYMBOLS as u64) as usize;
        for _ in 0..used {
            let s = match rng.below(3) {
                0 => rng.below(coding::DIRECT_SYMBOLS as u64) as usize,
                1 => rng.below(coding::SYMBOLS as u64) as usize,
                _ => rng.below(4) as usize,
            };
            let take = (1 + rng.below(left as u64) as u32).min(left);
            f[s] += take as u16;
            left -= take;
            if left == 0 {
                break;
            }
        }
        f[0] += left as u16;
        f
    }

    /// `n` values of a stream read group by group ([`Reader::block`] and [`Reader::values`],
    /// through [`InMemory`]'s windows, the last ones from its padded tail) and value by value
    /// ([`Reader::value`] from the plain slice) agree, and so do the readers after them.
    fn agree(words: &[u16], table: &Table, n: usize) {
        let (mut fast, mut slow) = (Reader::new(InMemory::new(words)), Reader::new(words));
        let mut i = 0;
        while i + 12 <= n {
            let block = fast.block(table);
            for (j, &v) in block.iter().enumerate() {
                assert_eq!(v, slow.value(j % STATES, table), "value {}", i + j);
            }
            i += 12;
        }
        while i + STATES <= n {
            let group = fast.values(table);
            for (s, &v) in group.iter().enumerate() {
                assert_eq!(v, slow.value(s, table), "value {}", i + s);
            }
            i += STATES;
        }
        while i < n {
            assert_eq!(fast.value_at(i, table), slow.value(i % STATES, table), "value {i}");
            i += 1;
        }
        assert_eq!((fast.states, fast.next), (slow.states, slow.next));
    }

    /// A random valid table, built into `table`, and random words in `words`: states anywhere
    /// (below `RANS_L` too, as in a corrupt stream), sometimes mostly zeros or ones. The
    /// table's frequencies, a stream length and a number of values to read.
    fn random_case(rng: &mut Rng, table: &mut Table, words: &mut [u16]) -> ([u16; coding::SYMBOLS], usize, usize) {
        let f = frequencies(rng);
        build_table(&f.map(u16_le::from_native), table);
        let kind = rng.below(4);
        for w in words.iter_mut() {
            let base = match kind {
                0 => 0,
                1 => u16::MAX,
                _ => rng.next() as u16,
            };
            let flip = (rng.below(8) == 0) as u16 * rng.next() as u16;
            *w = base ^ flip;
        }
        (f, rng.below(words.len() as u64) as usize, rng.below(800) as usize)
    }

    #[test]
    fn reading_a_group_at_once_gives_the_values_one_at_a_time_does() {
        let mut rng = Rng(0x5eed_1234_abcd_0001);
        let mut table = [0u32; TABLE_WORDS];
        let mut words = [0u16; 600];
        for round in 0..3000 {
            let (_, len, n) = random_case(&mut rng, &mut table, &mut words);
            agree(&words[..len], &table, n);
            if round % 3 == 0 {
                // Every slot at frequency 0 (a table that is all padding).
                agree(&words[..len], &[0; TABLE_WORDS], n);
            }
        }
    }

    /// A slot's frames stay right whatever order frames are decoded ahead and sampled in:
    /// tests/data/coded.pack's predictive clip, frames decoded ahead a few at a time
    /// ([`Cache::prefetch`]) and made ready ([`Cache::ensure`], which goes on from a frame
    /// decoded ahead) in a random order, every frame a buffer holds equal to that frame decoded
    /// in a new slot.
    #[test]
    #[cfg(feature = "std")]
    fn frames_decoded_ahead_and_gone_on_from_are_the_frames_decoded_afresh() {
        let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../formats/tests/data/coded.pack")).unwrap();
        let bytes = surfpack_formats::write::aligned_copy(&bytes);
        let pack = crate::Pack::from_bytes(&bytes).unwrap();
        let ArchivedPositionEncoding::Predictive(p) = pack.clip(0).unwrap().encoding() else {
            panic!("coded.pack's clip is predictive");
        };
        let (n, frames) = (pack.vertex_count(), p.frame_offsets.len() - 1);
        let parents = &pack.archive().vertex_parents;
        let with_cache = |slot: &mut [u32], run: &mut dyn FnMut(&mut Cache<'_, '_>)| {
            let mut page = [0u16; 0];
            run(&mut Cache::bind(
                (pack.bulk(), parents),
                0,
                p,
                (slot, &mut page),
                (3 * n, 0),
            ));
        };
        let afresh: std::vec::Vec<std::vec::Vec<i32>> = (0..frames)
            .map(|f| {
                let mut frame = std::vec::Vec::new();
                with_cache(&mut std::vec![0u32; slot_words(n)], &mut |c| {
                    let i = c.ensure(p, f, None).unwrap();
                    frame = c.buffer(i).to_vec();
                });
                frame
            })
            .collect();
        let mut rng = Rng(0x5eed_1234_abcd_0003);
        let mut kept = std::vec![0u32; slot_words(n)];
        for step in 0..3000 {
            let f = rng.below(frames as u64) as usize;
            let ahead = rng.below(3) != 0;
            let budget = 1 + rng.below(4) as usize;
            with_cache(&mut kept, &mut |c| {
                if ahead {
                    c.prefetch(p, f, budget).unwrap();
                } else {
                    let i = c.ensure(p, f, None).unwrap();
                    assert_eq!(c.header[1 + i] as usize, f);
                }
                for i in 0..BUFFERS {
                    let g = c.header[1 + i];
                    if g != NO_FRAME {
                        assert!(
                            c.buffer(i) == afresh[g as usize],
                            "step {step}: frame {g} in buffer {i}"
                        );
                    }
                }
            });
        }
    }

    /// The runtime's decoder gives the values of the plain one in `surfpack-formats`, written
    /// from docs/FORMAT.md, on valid tables and any words (corrupt streams included): the
    /// residual table codes and the padded tail change nothing a second implementation would
    /// see. (Skipping a direct symbol's second renormalization changes values only on slots of
    /// frequency 0, which a valid table has none of: this test does not reach that case.)
    #[test]
    fn the_decoder_gives_the_reference_decoders_values() {
        let mut rng = Rng(0x5eed_1234_abcd_0002);
        let mut table = [0u32; TABLE_WORDS];
        let mut words = [0u16; 600];
        for _ in 0..2000 {
            let (f, len, n) = random_case(&mut rng, &mut table, &mut words);
            let start = coding::table_starts(f).expect("a valid table");
            let (mut fast, mut reference) = (
                Reader::new(InMemory::new(&words[..len])),
                coding::ReferenceDecoder::new(&words[..len], start),
            );
            let mut i = 0;
            while i + 12 <= n {
                for (j, v) in fast.block(&table).into_iter().enumerate() {
                    assert_eq!(v, unzigzag(reference.value()), "value {}", i + j);
                }
                i += 12;
            }
            while i < n {
                assert_eq!(fast.value_at(i, &table), unzigzag(reference.value()), "value {i}");
                i += 1;
            }
        }
    }

    /// A skinned clip's prepared influences (`skin.rs`) are made again once another clip has
    /// held the slot, even where that clip left the tag standing; and damaged while the slot
    /// still holds the clip (the caller owns the scratch), they are read in bounds.
    #[cfg(feature = "std")]
    #[test]
    fn prepared_influences_are_remade_after_another_clip_held_the_slot_and_read_in_bounds_when_damaged() {
        let bytes = crate::skin::tests::skinned_fixture();
        let pack = crate::Pack::from_bytes(&bytes).unwrap();
        let clip = pack.clip(0).unwrap();
        let ArchivedPositionEncoding::Skinned(s) = clip.encoding() else {
            panic!("skinned.pack's clip is skinned");
        };
        let n = pack.vertex_count();
        let skin = pack.archive().skin.as_ref().expect("skinned.pack has a skin");
        let pair = (0, 1, 0.5);
        let mut scratch = ScratchBuffer::for_pack(&pack);
        let (mut first, mut again) = (std::vec![[0.0f32; 3]; n], std::vec![[0.0f32; 3]; n]);
        clip.sample_frames(pair, &mut scratch.get(), &mut first).unwrap();
        let tags: std::vec::Vec<usize> = (0..scratch.words.len())
            .filter(|&i| scratch.words[i] == crate::skin::PREPARED)
            .collect();
        let [tag] = tags[..] else {
            panic!("one slot holds prepared influences: {tags:?}");
        };
        let slot = IDENTITY_WORDS + (tag - IDENTITY_WORDS) / slot_words(n) * slot_words(n);
        let damage = |words: &mut [u32]| {
            for (i, w) in words[tag + 1..tag + crate::skin::prepared_len(skin, n)]
                .iter_mut()
                .enumerate()
            {
                *w = 0xdead_beef ^ (i as u32).wrapping_mul(0x9e37_79b9);
            }
        };
        // Another clip bound the slot (its header names that clip) and wrote over the
        // influences but not the tag.
        scratch.words[slot] = 1000;
        damage(&mut scratch.words);
        clip.sample_frames(pair, &mut scratch.get(), &mut again).unwrap();
        let bits = |o: &[[f32; 3]]| o.iter().flatten().map(|v| v.to_bits()).collect::<std::vec::Vec<_>>();
        assert_eq!(bits(&again), bits(&first), "the influences were made again");
        assert_eq!(scratch.words[tag], crate::skin::PREPARED);
        // Damaged while the slot still holds the clip: taken as they are, read in bounds, and
        // every vertex inside the clip's bounds.
        damage(&mut scratch.words);
        clip.sample_frames(pair, &mut scratch.get(), &mut again).unwrap();
        assert_ne!(bits(&again), bits(&first), "the damaged influences were read");
        for v in &again {
            for a in 0..3 {
                assert!((s.min[a].to_native()..=s.max[a].to_native()).contains(&v[a]), "{v:?}");
            }
        }
    }
}
