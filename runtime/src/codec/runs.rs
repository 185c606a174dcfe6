//! Run-coded predictive points (format 14, [`coding::FLAG_RUNS`]): the frames from a key frame
//! to the next share one rANS stream, so a small frame (a skinned clip's joints: a few dozen
//! values) does not pay four states and an offset of its own. A frame decodes by going on with
//! the stream where the frame before it left it: each buffer keeps, next to its frame, the
//! reader's word and states after it. A jump decodes from the run's start, at most
//! `key_interval` frames of a few dozen values each.

use super::{
    as_i32, as_i32_mut, bind_slot, buffer_of, buffer_range, grid_weights, resume_point, split_buffers, Buffered, Cache,
    InMemory, Reader, Table, Words, BUFFERS, NO_FRAME, TABLE_WORDS,
};
use crate::storage::{Bulk, Stream};
use crate::SampleError;
use surfpack_formats::coding::{self, STATES};
use surfpack_formats::ArchivedPredictivePositions;

/// Words a slot keeps per buffer for run-coded points: the stream word the next frame starts
/// at, then the states.
pub(crate) const SAVED_WORDS: usize = 1 + STATES;

/// Words of reader state a run-coded clip keeps besides its buffers ([`SAVED_WORDS`] each).
pub(crate) const RUN_STATE_WORDS: usize = BUFFERS * SAVED_WORDS;

/// `out = weight * ((1 - t) * frame a + t * frame b)` of run-coded points `p` of clip
/// `clip_index` (`out.len()` values a frame), decoding through `slot` (header, tables and three
/// frame buffers, as [`super::bind_slot`] lays them out), `saved` ([`RUN_STATE_WORDS`]) and
/// `page`.
pub(crate) fn blend_runs(
    bulk: Bulk<'_>,
    clip_index: usize,
    p: &ArchivedPredictivePositions,
    (a, b, t): (usize, usize, f32),
    weight: f32,
    (slot, page, saved): (&mut [u32], &mut [u16], &mut [u32]),
    out: &mut [f32],
) -> Result<(), SampleError> {
    let len = out.len();
    let (header, tables, frames) = bind_slot(slot, p, clip_index, out.as_ptr() as usize);
    let mut runs = Runs {
        clip_index,
        header,
        tables,
        frames,
        saved,
        len,
        bulk,
    };
    let ia = runs.ensure(p, a, None, page)?;
    let ib = runs.ensure(p, b, Some(ia), page)?;
    // Frame pairs are `a, a + 1` or `a, key frame`, which keep `a`; any other pair may have lost
    // it: decode it again (and then `b` may be gone: blend `a` alone).
    let (ia, ib) = match runs.find(a) {
        Some(ia) => (ia, ib),
        None => {
            let ia = runs.ensure(p, a, Some(ib), page)?;
            (ia, runs.find(b).unwrap_or(ia))
        }
    };
    let weights = grid_weights(p, t, weight);
    crate::decode::blend_grid::<false>(runs.buffer(ia), runs.buffer(ib), &weights, out);
    Ok(())
}

/// A slot's run-coded frames: its header (clip, then the frame in each buffer), tables, frame
/// buffers and saved reader states.
struct Runs<'a, 'b> {
    clip_index: usize,
    header: &'a mut [u32],
    tables: &'a mut [u32],
    frames: &'a mut [u32],
    saved: &'a mut [u32],
    len: usize,
    bulk: Bulk<'b>,
}

impl Runs<'_, '_> {
    fn buffer(&self, i: usize) -> &[i32] {
        as_i32(&self.frames[buffer_range(i, self.len)])
    }

    fn find(&self, f: usize) -> Option<usize> {
        buffer_of(self.header, f)
    }

    /// Makes frame `f` one of the buffers (keeping buffer `keep`) and returns which: goes on
    /// from the latest frame of `f`'s run that is decoded with what order 2 needs before it,
    /// else from the run's key frame.
    fn ensure(
        &mut self,
        p: &ArchivedPredictivePositions,
        f: usize,
        keep: Option<usize>,
        page: &mut [u16],
    ) -> Result<usize, SampleError> {
        if let Some(i) = self.find(f) {
            return Ok(i);
        }
        let k = p.key_interval.to_native().max(1) as usize;
        let (key, run) = (f - f % k, f / k);
        let order2 = p.flags.to_native() & coding::FLAG_ORDER2 != 0;
        let resume = resume_point(self.header, p, f);
        let offsets = &p.frame_offsets;
        let words = match (offsets.get(run), offsets.get(run + 1)) {
            (Some(s), Some(e)) => s.to_native() as usize..e.to_native() as usize,
            // Validation gives a run-coded clip an offset per run and one more.
            _ => return Err(SampleError::NoSuchClip { clip: self.clip_index }),
        };
        let stream = self.bulk.stream(&p.data, words, page);
        let state = resume.map(|(i, _, _)| {
            let s = &self.saved[i * SAVED_WORDS..(i + 1) * SAVED_WORDS];
            (s[0] as usize, core::array::from_fn(|j| s[1 + j]))
        });
        let walk = Walk {
            key,
            to: f,
            keep,
            from: resume,
            order2,
            neighbour: p.flags.to_native() & coding::FLAG_NEIGHBOUR != 0,
        };
        let result = match stream {
            Stream::Mapped(words) => Ok(self.walk(reader(InMemory::new(words), state), &walk)),
            Stream::Paged(mut paged) => {
                if paged.no_page() {
                    return Err(SampleError::PageTooSmall {
                        found: 0,
                        needed: super::MIN_PAGE_WORDS,
                    });
                }
                let last = self.walk(reader(Buffered::new(&mut paged), state), &walk);
                paged.result().map(|()| last)
            }
        };
        if result.is_err() {
            // A failed read decoded garbage: forget every frame.
            self.header[1..1 + BUFFERS].fill(NO_FRAME);
        }
        result
    }

    /// Decodes the frames of `walk` with `reader` (at the start of the first one), saving the
    /// reader after each; the buffer of the last.
    fn walk<W: Words>(&mut self, mut reader: Reader<W>, walk: &Walk) -> usize {
        let (mut last, mut before, mut g) = match walk.from {
            Some(from) => from,
            None => {
                let into = Cache::free([walk.keep, None, None]);
                self.decode(&mut reader, walk, walk.key, None, None, into);
                (into, None, walk.key)
            }
        };
        while g < walk.to {
            g += 1;
            let into = Cache::free([Some(last), before, None]);
            // Constant velocity from the third frame of a run on.
            let older = before.filter(|_| walk.order2 && g - 1 > walk.key);
            self.decode(&mut reader, walk, g, Some(last), older, into);
            (before, last) = (Some(last), into);
        }
        last
    }

    /// Decodes frame `g` of the walk's run into buffer `into`, predicted from the buffers
    /// `previous` and `older` (inter frames), and saves the reader after it.
    fn decode<W: Words>(
        &mut self,
        reader: &mut Reader<W>,
        walk: &Walk,
        g: usize,
        previous: Option<usize>,
        older: Option<usize>,
        into: usize,
    ) {
        let len = self.len;
        let is_key = g == walk.key;
        let table: &Table = self.tables[if is_key { 0 } else { TABLE_WORDS }..]
            .first_chunk()
            .expect("a slot holds two tables");
        let mut views = split_buffers(self.frames, len);
        let out = as_i32_mut(core::mem::take(&mut views[into]));
        let view = |i: Option<usize>| i.filter(|&i| i != into).map(|i| as_i32(&*views[i]));
        let (prev, prev2) = (view(previous), view(older));
        // Value `i` of the run's stream: its frames' values in order.
        let first = (g - walk.key) * len;
        let mut motion_before = [0i32; 3];
        for c in 0..len {
            let r = reader.value_at(first + c, table);
            let a = c % 3;
            out[c] = match prev {
                // Key frame: from the point before.
                None => r.wrapping_add(if c >= 3 { out[c - 3] } else { 0 }),
                Some(prev) => {
                    let m = prev2.map_or(0, |p2| prev[c].wrapping_sub(p2[c]));
                    let d = if walk.neighbour {
                        r.wrapping_add(motion_before[a])
                    } else {
                        r
                    };
                    motion_before[a] = d;
                    prev[c].wrapping_add(m).wrapping_add(d)
                }
            };
        }
        let s = &mut self.saved[into * SAVED_WORDS..(into + 1) * SAVED_WORDS];
        s[0] = reader.next as u32;
        s[1..].copy_from_slice(&reader.states);
        self.header[1 + into] = g as u32;
    }
}

/// One walk through a run: from the key frame `key` (or from `from`: a decoded frame's buffer,
/// the buffer of the frame before it, and the frame) to frame `to`, keeping buffer `keep`.
struct Walk {
    key: usize,
    to: usize,
    keep: Option<usize>,
    from: Option<(usize, Option<usize>, usize)>,
    order2: bool,
    neighbour: bool,
}

/// A reader of a run's stream: at its start, or where a saved reader left it.
fn reader<W: Words>(words: W, state: Option<(usize, [u32; STATES])>) -> Reader<W> {
    match state {
        Some((next, states)) => Reader { words, next, states },
        None => Reader::new(words),
    }
}
