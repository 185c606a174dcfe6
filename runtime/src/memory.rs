//! The runtime memory a pack needs next to its bytes: what a player keeps (state), what it
//! lends the decoder (scratch), the vertex buffers it samples into, and how many pack bytes one
//! frame reads at most (what a streaming reader pages in).

use crate::codec::MAX_SOURCES;
use crate::{ClipPlayer, Controller, Pack};
use surfpack_formats::ArchivedPositionEncoding;

/// Bytes of memory playing a pack takes, besides the pack itself ([`Pack::footprint`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Footprint {
    /// The pack's size.
    pub pack_bytes: usize,
    /// The archive (index): what [`Pack::from_storage`] keeps in memory besides the page buffer;
    /// a mapped pack reads it in place.
    pub index_bytes: usize,
    /// A [`Controller`] (motions, spaces and transitions); a lone [`ClipPlayer`] is less.
    pub controller_bytes: usize,
    /// A [`ClipPlayer`].
    pub clip_player_bytes: usize,
    /// [`Pack::scratch_len`] in bytes: coded clips' decoding tables and frames.
    pub scratch_bytes: usize,
    /// The two vertex buffers [`Controller::sample`] writes (output and the motion being left).
    pub vertex_buffer_bytes: usize,
    /// Pack bytes one controller frame reads at most in steady playback (read through the page
    /// buffer when streamed) (output rate at least
    /// the clips' rate, so at most one new stored frame per source): per source its two u16
    /// frames or one coded frame's stream, a space's eight correction rows of weights, a
    /// bridge's two; twice that during a transition's blend. A jump back to a key frame reads up to
    /// `key_interval` coded frames per source once.
    pub touched_per_frame: usize,
    /// Scratch bytes of decoded displacement modes one controller frame reads at most: every
    /// mode (i16) for the correction table and the bridge of each of the two motions.
    pub displacement_bytes_per_frame: usize,
}

impl Footprint {
    /// State, scratch and vertex buffers: the runtime's own memory (the pack aside).
    pub fn runtime_bytes(&self) -> usize {
        self.controller_bytes + self.scratch_bytes + self.vertex_buffer_bytes
    }

    /// All the memory playing from storage takes ([`Pack::from_storage`]): the runtime's own,
    /// the index and a page buffer of `page_bytes`.
    pub fn streamed_bytes(&self, page_bytes: usize) -> usize {
        self.runtime_bytes() + self.index_bytes + page_bytes
    }
}

impl Pack<'_> {
    /// The memory playing this pack takes ([`Footprint`]).
    pub fn footprint(&self) -> Footprint {
        let n = self.vertex_count();
        let root = self.archive();
        // The largest basis bounds what one table or bridge reads.
        let rank = root
            .displacements
            .iter()
            .map(|d| d.rank.to_native() as usize)
            .max()
            .unwrap_or(0);
        let frame_bytes = |clip: usize| -> usize {
            match root.clips.get(clip).map(|c| &c.positions) {
                Some(ArchivedPositionEncoding::QuantizedU16(_)) => 2 * 6 * n,
                Some(ArchivedPositionEncoding::Predictive(p)) => 2 * largest_stream(p),
                // The points' stream, and the whole skin (read every frame).
                Some(ArchivedPositionEncoding::Skinned(s)) => {
                    2 * largest_stream(&s.points) + root.skin.as_ref().map_or(0, |k| k.list_bytes())
                }
                // The mean decodes once into scratch and the weights with the tables: per
                // frame, two rows of weights.
                Some(ArchivedPositionEncoding::Modal(_)) => 2 * 4 * rank,
                None => 0,
            }
        };
        let clips = (0..root.clips.len()).map(frame_bytes).max().unwrap_or(0);
        let spaces = root
            .spaces
            .iter()
            .map(|s| {
                // The bilinear blend samples at most four sources: the four largest bound it.
                let mut largest = [0usize; MAX_SOURCES / 2];
                for &c in s.sources.iter() {
                    let bytes = frame_bytes(c.to_native() as usize);
                    if let Some(smallest) = largest.iter_mut().min().filter(|m| **m < bytes) {
                        *smallest = bytes;
                    }
                }
                let blended: usize = largest.iter().sum();
                // Corrections are decoded once into scratch: per frame, eight rows of weights.
                let corrections = s.corrections.as_ref().map_or(0, |_| 8 * 4 * rank);
                blended + corrections
            })
            .max()
            .unwrap_or(0);
        let bridge = root
            .transitions
            .iter()
            .filter_map(|t| t.bridge.as_ref())
            .map(|_| 2 * 4 * rank)
            .max()
            .unwrap_or(0);
        // Scratch (not pack bytes) a frame reads for displacements: every mode (i16) once per
        // correction table and bridge applied, and per modal source (up to four a blend) once
        // per new frame, two after a jump, for each of the two motions of a blend.
        let modal = root
            .clips
            .iter()
            .any(|c| matches!(c.positions, ArchivedPositionEncoding::Modal(_)));
        let modes = 2 * (2 + if modal { MAX_SOURCES } else { 0 }) * rank * 3 * n * 2;
        Footprint {
            pack_bytes: self.byte_len(),
            index_bytes: self.index_len(),
            controller_bytes: core::mem::size_of::<Controller>(),
            clip_player_bytes: core::mem::size_of::<ClipPlayer>(),
            scratch_bytes: self.scratch_len() * 4,
            vertex_buffer_bytes: 2 * 12 * n,
            touched_per_frame: 2 * (clips.max(spaces) + bridge),
            displacement_bytes_per_frame: modes,
        }
    }
}

/// Words of the longest frame stream of `p`.
fn largest_stream(p: &surfpack_formats::ArchivedPredictivePositions) -> usize {
    p.frame_offsets
        .as_slice()
        .windows(2)
        .map(|w| w[1].to_native().saturating_sub(w[0].to_native()) as usize)
        .max()
        .unwrap_or(0)
}
