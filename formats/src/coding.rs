//! The definitions the predictive position coder and its decoder share (format version 4):
//! residuals, their alphabet and the rANS stream. The encoder lives in the builder
//! (`offline/src/codec/`), the decoder in the runtime (`runtime/src/codec.rs`).
//!
//! Positions sit on a uniform grid, `value = origin[a] + q * step`. Frame `f`'s integer
//! coordinates `q_f[v][a]` become one residual per coordinate, in the order `c = 3 v + a`:
//!
//! - key frame (`f % key_interval == 0`): `r = q_f[v][a] - q_f[v - 1][a]` (0 for `v = 0`);
//! - other frames: the motion `m = q_{f-1}[v][a] - q_{f-2}[v][a]` is predicted to continue when
//!   [`FLAG_ORDER2`] is set and `f % key_interval >= 2` (else `m = 0`); with
//!   `d[v][a] = q_f[v][a] - q_{f-1}[v][a] - m`, `r = d[v][a] - d[v - 1][a]` when
//!   [`FLAG_NEIGHBOUR`] is set (0 for `v = 0`), else `r = d[v][a]`.
//!
//! All arithmetic is on wrapping 32-bit integers. A residual is zigzag mapped (`z = 2r` for
//! `r >= 0`, `-2r - 1` otherwise) and coded as a symbol plus extra bits ([`symbol_of`]). Each
//! frame is one rANS stream of 16-bit words with [`STATES`] interleaved 32-bit states: the
//! symbol and extra bits of coordinate `c` use state `c % STATES`.

/// Symbols below this are zigzag values themselves.
pub const DIRECT_SYMBOLS: u32 = 16;
/// Alphabet size: the direct symbols, then one per bit length 5..=32 of larger values.
pub const SYMBOLS: usize = DIRECT_SYMBOLS as usize + 28;
/// Frequencies of a table sum to `1 << SCALE_BITS`.
pub const SCALE_BITS: u32 = 12;
/// Interleaved rANS states per frame stream.
pub const STATES: usize = 4;
/// Lower bound of a normalized rANS state; states live in `[RANS_L, 2^32)`.
pub const RANS_L: u32 = 1 << 16;
/// Extra bits are coded in chunks of at most this many bits, the lowest chunk first.
pub const EXTRA_CHUNK_BITS: u32 = 16;
/// Flag bit of [`crate::PredictivePositions::flags`]: inter frames predict a vertex's motion
/// from the motion of the vertex before it.
pub const FLAG_NEIGHBOUR: u32 = 1;
/// Flag bit of [`crate::PredictivePositions::flags`]: inter frames two or more after their key
/// frame predict each vertex to keep its previous motion (constant velocity).
pub const FLAG_ORDER2: u32 = 2;
/// Flag bit of [`crate::PredictivePositions::flags`] (format version 10): "the vertex before"
/// of key frames and of [`FLAG_NEIGHBOUR`] is the vertex's parent
/// ([`crate::PackContents::vertex_parents`], an earlier mesh neighbour) instead of `v - 1`.
pub const FLAG_PARENTS: u32 = 4;
/// Flag bit of [`crate::PredictivePositions::flags`] (format version 14): the frames from a key
/// frame to the next share one stream (a run), so `frame_offsets` has one entry per run and one
/// more; value `i` of a run's stream (its frames' coordinates in order) uses state
/// `i % STATES`. Small frames (a skinned clip's joints, its only user) then pay the states once
/// a run, not once a frame.
pub const FLAG_RUNS: u32 = 8;
/// Flag bit of [`crate::PredictivePositions::flags`] (format version 15): frames are coded with
/// prefix codes (canonical Huffman codes, [`canonical_codes`]) in [`PREFIX_PARTS`] parts instead
/// of rANS, and `key_frequencies` / `inter_frequencies` hold the symbols' code lengths. A
/// decoder reads several symbols from one table lookup ([`PREFIX_BITS`] bits of the stream),
/// where rANS takes a lookup and a multiply per symbol: the predictive clips' frames decode
/// about twice as fast for 1-2% more bytes (docs/BENCHMARKS.md). Not with [`FLAG_RUNS`].
pub const FLAG_PREFIX: u32 = 16;
/// Every flag bit defined.
pub const FLAGS: u32 = FLAG_NEIGHBOUR | FLAG_ORDER2 | FLAG_PARENTS | FLAG_RUNS | FLAG_PREFIX;
/// The longest prefix code, in bits ([`FLAG_PREFIX`]): a decoder's lookup of this many bits
/// always holds a whole code.
pub const PREFIX_BITS: u32 = 11;
/// Parts a prefix-coded frame's values are split into, each its own bit stream, so that a
/// decoder can follow several at once.
pub const PREFIX_PARTS: usize = 4;
/// Words before a prefix-coded frame's bit data: the byte offsets of parts `1..PREFIX_PARTS`
/// in it, a `u32` each (low word first).
pub const PREFIX_HEADER_WORDS: usize = 2 * (PREFIX_PARTS - 1);
/// Symbols of a prefix code ([`FLAG_PREFIX`]): the [`SYMBOLS`] of one value each (with their
/// extra bits), then one per pair of direct values (`SYMBOLS + 16 a + b` is the zigzag values
/// `a, b`, both below [`DIRECT_SYMBOLS`]). Pairs make the most common symbols rarer, so a
/// whole number of bits a code fits them better (a value of 0 is half a frame's values in calm
/// clips, which one value a code cannot take in less than a bit).
pub const PREFIX_SYMBOLS: usize = SYMBOLS + (DIRECT_SYMBOLS * DIRECT_SYMBOLS) as usize;
/// Words a prefix code's lengths take in `key_frequencies` / `inter_frequencies`: four bits a
/// symbol, the lowest nibble first.
pub const PREFIX_TABLE_WORDS: usize = PREFIX_SYMBOLS / 4;
const _: () = assert!(PREFIX_SYMBOLS.is_multiple_of(4) && PREFIX_BITS < 16);

/// The zigzag values of a pair symbol (`symbol >= SYMBOLS`), [`PREFIX_SYMBOLS`].
#[inline]
pub fn pair_values(symbol: u32) -> (u32, u32) {
    let p = symbol - SYMBOLS as u32;
    (p / DIRECT_SYMBOLS, p % DIRECT_SYMBOLS)
}

/// The code lengths stored in `words` ([`PREFIX_TABLE_WORDS`] of them, four bits a symbol),
/// `None` for another count of words.
pub fn prefix_lengths(words: impl IntoIterator<Item = u16>) -> Option<[u16; PREFIX_SYMBOLS]> {
    let mut lengths = [0u16; PREFIX_SYMBOLS];
    let mut count = 0;
    for (i, w) in words.into_iter().enumerate() {
        if i >= PREFIX_TABLE_WORDS {
            return None;
        }
        for k in 0..4 {
            lengths[4 * i + k] = (w >> (4 * k)) & 15;
        }
        count = i + 1;
    }
    (count == PREFIX_TABLE_WORDS).then_some(lengths)
}

/// Values in each part of a prefix-coded frame of `values` values ([`FLAG_PREFIX`]): part `j`
/// holds values `j * P .. min((j + 1) * P, values)`.
#[inline]
pub fn prefix_part_len(values: usize) -> usize {
    values.div_ceil(PREFIX_PARTS)
}

/// The canonical prefix codes of code lengths `lengths` (one per symbol, 0 for an unused one),
/// each code's value read most significant bit first: codes are given in order of length, then
/// of symbol, counting up from 0 and doubling at each longer length (as DEFLATE's). `None`
/// when the lengths are not a usable code: more than [`PREFIX_SYMBOLS`] entries, a length above
/// [`PREFIX_BITS`], none used, or more codes than the lengths leave room for (the sum of
/// `2^-length` above 1).
pub fn canonical_codes(lengths: impl IntoIterator<Item = u16>) -> Option<[u16; PREFIX_SYMBOLS]> {
    let mut len = [0u16; PREFIX_SYMBOLS];
    for (s, l) in lengths.into_iter().enumerate() {
        if s >= PREFIX_SYMBOLS || l as u32 > PREFIX_BITS {
            return None;
        }
        len[s] = l;
    }
    let room: u32 = len
        .iter()
        .filter(|&&l| l > 0)
        .map(|&l| 1u32 << (PREFIX_BITS - l as u32))
        .sum();
    if room == 0 || room > 1 << PREFIX_BITS {
        return None;
    }
    let mut codes = [0u16; PREFIX_SYMBOLS];
    let mut code = 0u32;
    for l in 1..=PREFIX_BITS as u16 {
        for s in 0..PREFIX_SYMBOLS {
            if len[s] == l {
                codes[s] = code as u16;
                code += 1;
            }
        }
        code <<= 1;
    }
    Some(codes)
}

/// The plain decoder of one part of a prefix-coded frame as docs/FORMAT.md describes it
/// ("Prefix-coded frames"): bit `k` of the part is bit `k % 8` of its byte `k / 8`; a symbol's
/// code comes most significant bit first, then its extra bits, lowest first; a pair symbol's
/// code gives two values. Bits past the
/// frame's words read as 0. The runtime's decoder is the fast one (`surfpack-runtime`
/// `codec/prefix.rs`).
pub struct PrefixReference<W: StreamWords> {
    words: W,
    /// The next bit, counted from the frame's first word.
    bit: u64,
    lengths: [u16; PREFIX_SYMBOLS],
    codes: [u16; PREFIX_SYMBOLS],
    /// The second value of a pair just read.
    pending: Option<u32>,
}

impl<W: StreamWords> PrefixReference<W> {
    /// A decoder of part `part` of the prefix-coded frame `words` with the code lengths
    /// `lengths` ([`canonical_codes`]; `None` when they are not a usable code).
    pub fn new(words: W, part: usize, lengths: [u16; PREFIX_SYMBOLS]) -> Option<Self> {
        let codes = canonical_codes(lengths)?;
        let start = match part {
            0 => 0,
            j => (words.word(2 * (j - 1)) | words.word(2 * (j - 1) + 1) << 16) as u64,
        };
        Some(PrefixReference {
            words,
            bit: 16 * PREFIX_HEADER_WORDS as u64 + 8 * start,
            lengths,
            codes,
            pending: None,
        })
    }

    fn bit(&mut self) -> u32 {
        let b = self.bit;
        self.bit += 1;
        self.words.word((b / 16) as usize) >> (b % 16) & 1
    }

    /// The next zigzag value, or `None` where the bits are no symbol's code.
    pub fn value(&mut self) -> Option<u32> {
        if let Some(z) = self.pending.take() {
            return Some(z);
        }
        let mut code = 0u32;
        for l in 1..=PREFIX_BITS as u16 {
            code = code << 1 | self.bit();
            if let Some(s) = (0..PREFIX_SYMBOLS).find(|&s| self.lengths[s] == l && self.codes[s] as u32 == code) {
                if s >= SYMBOLS {
                    let (a, b) = pair_values(s as u32);
                    self.pending = Some(b);
                    return Some(a);
                }
                let count = extra_bits(s as u32);
                let bits = (0..count).fold(0u32, |bits, i| bits | self.bit() << i);
                return Some(value_of(s as u32, bits));
            }
        }
        None
    }
}
/// Most modes a pack's [`crate::DisplacementModes`] may have (bounds the scratch they decode
/// into).
pub const MAX_MODES: u32 = 256;
/// Most joints a [`crate::Skin`] may have.
pub const MAX_JOINTS: u32 = 1024;
/// Most influences per vertex of a [`crate::Skin`].
pub const MAX_INFLUENCES: u32 = 4;
/// Words of a source's scratch (of its `9 * vertex_count` besides the tables) a skinned clip
/// of `joints` joints decodes in: three frames of points (four a joint, or with `shifts`, a
/// turn a joint and a shift per translated joint), the joints' maps (16 words each), for turns
/// a second set of maps and two frames' values, and when run-coded ([`FLAG_RUNS`]) a reader's
/// next word and states per frame.
pub fn skinned_words(joints: u64, shifts: Option<u64>, runs: bool) -> u64 {
    let coords = shifts.map_or(12 * joints, |t| 3 * (joints + t));
    3 * coords
        + 16 * joints
        + if shifts.is_some() { 16 * joints + 2 * coords } else { 0 }
        + if runs { 3 * (1 + STATES as u64) } else { 0 }
}

/// Mode integers lie in `[-MODE_LIMIT, MODE_LIMIT]` (they are kept as `i16`).
pub const MODE_LIMIT: i32 = 32767;
/// Weight streams (format version 6) are the key-frame stream of predictive positions with a
/// stride: value `i` is `value[i - stride] + r[i]` (`0 + r[i]` for `i < stride`), `r` the
/// residuals of one stream (value `i` with state `i % STATES`); weights use the pack's rank (the
/// same mode in the row before). This is the reference decoder (the runtime's is faster); it
/// clamps value `i` to `[-limit(i), limit(i)]` as the runtime does, predictions included.
pub fn strided_values(
    residuals: impl IntoIterator<Item = i32>,
    stride: usize,
    limit: impl Fn(usize) -> i32,
    out: &mut [i32],
) {
    for (i, r) in residuals.into_iter().enumerate().take(out.len()) {
        let predicted = if i >= stride { out[i - stride] } else { 0 };
        let l = limit(i);
        out[i] = predicted.wrapping_add(r).clamp(-l, l);
    }
}

/// The prediction of mode integer `i` (mode `i / 3n`, vertex `i % 3n / 3`, axis `i % 3`) from
/// the modes decoded so far (format version 8): the same mode and axis at the vertex's parent
/// (`parents[v] < v`), 0 for vertex 0.
#[inline]
pub fn mode_prediction(decoded: &[i32], i: usize, n3: usize, parents: impl Fn(usize) -> usize) -> i32 {
    let (mode, c) = (i / n3, i % n3);
    let (v, axis) = (c / 3, c % 3);
    if v == 0 {
        0
    } else {
        decoded[mode * n3 + 3 * parents(v) + axis]
    }
}

/// The reference decoder of a modes stream: value `i` is [`mode_prediction`] plus residual
/// `i`, clamped to `[-limit(i), limit(i)]` as the runtime does (docs/FORMAT.md, "Displacement
/// modes").
pub fn parented_modes(
    residuals: impl IntoIterator<Item = i32>,
    n3: usize,
    parents: impl Fn(usize) -> usize,
    limit: impl Fn(usize) -> i32,
    out: &mut [i32],
) {
    for (i, r) in residuals.into_iter().enumerate().take(out.len()) {
        let predicted = mode_prediction(out, i, n3, &parents);
        let l = limit(i);
        out[i] = predicted.wrapping_add(r).clamp(-l, l);
    }
}

/// Zigzag: 0, -1, 1, -2, 2, ... to 0, 1, 2, 3, 4, ...
#[inline]
pub fn zigzag(r: i32) -> u32 {
    ((r << 1) ^ (r >> 31)) as u32
}

/// The inverse of [`zigzag`].
#[inline]
pub fn unzigzag(z: u32) -> i32 {
    ((z >> 1) as i32) ^ -((z & 1) as i32)
}

/// The symbol of zigzag value `z` and its extra bits `(symbol, count, bits)`: values below
/// [`DIRECT_SYMBOLS`] are their own symbol with no extra bits; a larger value of bit length `b`
/// is symbol `DIRECT_SYMBOLS + b - 5` followed by its `b - 1` low bits (the top bit is implied).
#[inline]
pub fn symbol_of(z: u32) -> (u32, u32, u32) {
    if z < DIRECT_SYMBOLS {
        (z, 0, 0)
    } else {
        let b = 32 - z.leading_zeros();
        (DIRECT_SYMBOLS + b - 5, b - 1, z & ((1u32 << (b - 1)) - 1))
    }
}

/// Number of extra bits after `symbol`.
#[inline]
pub fn extra_bits(symbol: u32) -> u32 {
    if symbol < DIRECT_SYMBOLS {
        0
    } else {
        symbol - DIRECT_SYMBOLS + 4
    }
}

/// The zigzag value of `symbol` with extra bits `bits`.
#[inline]
pub fn value_of(symbol: u32, bits: u32) -> u32 {
    if symbol < DIRECT_SYMBOLS {
        symbol
    } else {
        let count = extra_bits(symbol);
        (1u32 << count) | bits
    }
}

/// Where a [`ReferenceDecoder`] reads its 16-bit words: word `i` of the stream, 0 past its end.
pub trait StreamWords {
    fn word(&self, i: usize) -> u32;
}

impl StreamWords for &[u16] {
    fn word(&self, i: usize) -> u32 {
        self.get(i).map_or(0, |&w| w as u32)
    }
}

impl StreamWords for &[rkyv::rend::u16_le] {
    fn word(&self, i: usize) -> u32 {
        self.get(i).map_or(0, |w| w.to_native() as u32)
    }
}

/// Words stored as little-endian byte pairs (a coded index list's, `crate::compact`).
#[derive(Clone, Copy)]
pub struct LeWords<'a>(pub &'a [u8]);

impl StreamWords for LeWords<'_> {
    fn word(&self, i: usize) -> u32 {
        self.0
            .get(2 * i..2 * i + 2)
            .map_or(0, |w| u16::from_le_bytes([w[0], w[1]]) as u32)
    }
}

/// The cumulative starts of a frequency table (`start[s]`, then the sum at `start[SYMBOLS]`),
/// when it is a usable one: at most [`SYMBOLS`] entries (the rest 0) summing to
/// `1 << SCALE_BITS`.
pub fn table_starts(frequencies: impl IntoIterator<Item = u16>) -> Option<[u32; SYMBOLS + 1]> {
    let mut start = [0u32; SYMBOLS + 1];
    let mut count = 0;
    for (s, f) in frequencies.into_iter().enumerate() {
        if s >= SYMBOLS {
            return None;
        }
        start[s + 1] = start[s] + f as u32;
        count = s + 1;
    }
    for s in count..SYMBOLS {
        start[s + 1] = start[s];
    }
    (start[SYMBOLS] == 1 << SCALE_BITS).then_some(start)
}

/// The plain decoder of one rANS stream as docs/FORMAT.md describes it ("The rANS stream"):
/// value `i` with state `i % STATES`, a symbol then its extra bits, lowest chunk first. The
/// runtime's decoder is the fast one (`surfpack-runtime` `codec.rs`); this one reads coded index
/// lists and checks the builder's streams.
pub struct ReferenceDecoder<W: StreamWords> {
    words: W,
    start: [u32; SYMBOLS + 1],
    next: usize,
    states: [u32; STATES],
    at: usize,
}

impl<W: StreamWords> ReferenceDecoder<W> {
    /// A decoder of `words` with the table of cumulative starts `start` ([`table_starts`]).
    pub fn new(words: W, start: [u32; SYMBOLS + 1]) -> Self {
        let states = core::array::from_fn(|j| words.word(2 * j) | words.word(2 * j + 1) << 16);
        ReferenceDecoder {
            words,
            start,
            next: 2 * STATES,
            states,
            at: 0,
        }
    }

    fn renormalized(&mut self, x: u32) -> u32 {
        if x < RANS_L {
            let w = self.words.word(self.next);
            self.next += 1;
            x << 16 | w
        } else {
            x
        }
    }

    /// The next zigzag value.
    pub fn value(&mut self) -> u32 {
        let start = self.start;
        self.value_with(&start)
    }

    /// The next zigzag value, decoded with the table of cumulative starts `start` instead of
    /// the decoder's own (a stream whose values use several tables: a triangle-coded index
    /// list's, `crate::compact`). Value `i` still uses state `i % STATES`.
    pub fn value_with(&mut self, start: &[u32; SYMBOLS + 1]) -> u32 {
        let j = self.at % STATES;
        self.at += 1;
        let x = self.states[j];
        let slot = x & ((1 << SCALE_BITS) - 1);
        // The symbol whose range holds the slot (symbols of frequency 0 have empty ranges; a
        // valid table's ranges cover every slot).
        let s = (0..SYMBOLS).find(|&s| start[s + 1] > slot).unwrap_or(SYMBOLS - 1);
        let f = start[s + 1] - start[s];
        let mut x = self.renormalized(
            f.wrapping_mul(x >> SCALE_BITS)
                .wrapping_add(slot.wrapping_sub(start[s])),
        );
        let count = extra_bits(s as u32);
        let (mut bits, mut shift) = (0u32, 0);
        while shift < count {
            let k = (count - shift).min(EXTRA_CHUNK_BITS);
            bits |= (x & ((1 << k) - 1)) << shift;
            x = self.renormalized(x >> k);
            shift += k;
        }
        self.states[j] = x;
        value_of(s as u32, bits)
    }
}

/// Whether `frequencies` is a usable table: [`SYMBOLS`] entries summing to `1 << SCALE_BITS`.
pub fn valid_table(frequencies: impl IntoIterator<Item = u16>) -> bool {
    let mut count = 0usize;
    let mut sum = 0u32;
    for f in frequencies {
        count += 1;
        sum += f as u32;
    }
    count == SYMBOLS && sum == 1 << SCALE_BITS
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zigzag_round_trips_at_the_extremes() {
        for r in [0, 1, -1, 2, -2, 1000, -1000, i32::MAX, i32::MIN] {
            assert_eq!(unzigzag(zigzag(r)), r);
        }
        assert_eq!([0, -1, 1, -2].map(zigzag), [0, 1, 2, 3]);
    }

    #[test]
    fn every_value_has_a_symbol_that_gives_it_back() {
        for z in (0..70_000u32).chain([u32::MAX, u32::MAX - 1, 1 << 31, (1 << 31) - 1]) {
            let (s, count, bits) = symbol_of(z);
            assert!((s as usize) < SYMBOLS, "{z}");
            assert_eq!(count, extra_bits(s));
            assert_eq!(value_of(s, bits), z);
        }
    }
}
