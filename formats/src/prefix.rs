//! The prefix coder of predictive clips (format version 15, [`crate::coding::FLAG_PREFIX`];
//! with `alloc`): code lengths from symbol counts, limited to [`PREFIX_BITS`], and a frame's
//! values in [`PREFIX_PARTS`] bit streams. The decoders are `surfpack-runtime`'s
//! `codec/prefix.rs` (fast) and [`crate::coding::PrefixReference`] (plain).

use crate::coding::{
    canonical_codes, prefix_part_len, symbol_of, DIRECT_SYMBOLS, PREFIX_BITS, PREFIX_HEADER_WORDS, PREFIX_PARTS,
    PREFIX_SYMBOLS, SYMBOLS,
};
use alloc::vec::Vec;

/// A prefix code over [`PREFIX_SYMBOLS`]: each symbol's code length (0: unused) and canonical
/// code.
#[derive(Debug, Clone, PartialEq)]
pub struct PrefixTable {
    pub lengths: [u16; PREFIX_SYMBOLS],
    codes: [u16; PREFIX_SYMBOLS],
}

/// Symbol counts of a prefix code.
pub type PrefixCounts = [u64; PREFIX_SYMBOLS];

impl PrefixTable {
    /// The code of symbol counts `counts` ([`count_symbols`]): Huffman's lengths, limited to
    /// [`PREFIX_BITS`]. No counts at all gives a code of symbol 0 alone.
    pub fn from_counts(counts: &PrefixCounts) -> PrefixTable {
        let lengths = limited_lengths(counts);
        let codes = canonical_codes(lengths).expect("limited Huffman lengths are a usable code");
        PrefixTable { lengths, codes }
    }

    /// Bits the codes of symbol counts `counts` take (without the extra bits, which are the
    /// same whatever the pair limit).
    pub fn code_bits(&self, counts: &PrefixCounts) -> u64 {
        counts.iter().zip(&self.lengths).map(|(&c, &l)| c * l as u64).sum()
    }

    /// The lengths as stored: four bits a symbol, the lowest nibble first
    /// ([`crate::coding::PREFIX_TABLE_WORDS`] words).
    pub fn packed_lengths(&self) -> Vec<u16> {
        self.lengths
            .chunks_exact(4)
            .map(|l| l[0] | l[1] << 4 | l[2] << 8 | l[3] << 12)
            .collect()
    }
}

/// Pair limits an encoder tries ([`count_symbols`]): which one codes a clip smallest depends on
/// how its values spread (measured on the demo: its idle clip 398 KB without pairs, 359 KB
/// with pairs below 8, 380 KB with any pair of direct values).
pub const PAIR_LIMITS: [u32; 7] = [0, 2, 4, 6, 8, 11, 16];

/// The symbols a part's zigzag values `values` are coded with, in order, each with the values
/// it codes: two values in a row both below `pair_limit` (at most [`DIRECT_SYMBOLS`]) are a
/// pair symbol, any other value a symbol of its own (with its extra bits).
fn symbols(values: &[u32], pair_limit: u32) -> impl Iterator<Item = (u32, &[u32])> + '_ {
    let pair_limit = pair_limit.min(DIRECT_SYMBOLS);
    let mut at = 0;
    core::iter::from_fn(move || {
        let rest = values.get(at..).filter(|r| !r.is_empty())?;
        match rest {
            [a, b, ..] if *a < pair_limit && *b < pair_limit => {
                at += 2;
                Some((SYMBOLS as u32 + a * DIRECT_SYMBOLS + b, &rest[..2]))
            }
            _ => {
                at += 1;
                Some((symbol_of(rest[0]).0, &rest[..1]))
            }
        }
    })
}

/// Adds the symbols of a frame's zigzag values `values` (in its parts, as [`encode_frame`] codes
/// them with `pair_limit`) to `counts`.
pub fn count_symbols(values: &[u32], pair_limit: u32, counts: &mut PrefixCounts) {
    let part = prefix_part_len(values.len()).max(1);
    for chunk in values.chunks(part) {
        for (symbol, _) in symbols(chunk, pair_limit) {
            counts[symbol as usize] += 1;
        }
    }
}

/// Huffman code lengths of `counts`, then any above [`PREFIX_BITS`] brought down to it and the
/// code made to fit again by lengthening the codes whose extra bit costs least; then, while
/// there is room, shortening the most used codes. Symbols never counted get no code.
fn limited_lengths(counts: &PrefixCounts) -> [u16; PREFIX_SYMBOLS] {
    let used: Vec<usize> = (0..PREFIX_SYMBOLS).filter(|&s| counts[s] > 0).collect();
    let mut lengths = [0u16; PREFIX_SYMBOLS];
    match used.as_slice() {
        [] => {
            lengths[0] = 1;
            return lengths;
        }
        [s] => {
            lengths[*s] = 1;
            return lengths;
        }
        _ => {}
    }
    // Huffman's merges over (count, node): leaves 0..SYMBOLS, inner nodes after them.
    let mut parent = [usize::MAX; 2 * PREFIX_SYMBOLS];
    let mut heap: alloc::collections::BinaryHeap<core::cmp::Reverse<(u64, usize)>> =
        used.iter().map(|&s| core::cmp::Reverse((counts[s], s))).collect();
    let mut next = PREFIX_SYMBOLS;
    while heap.len() > 1 {
        let core::cmp::Reverse((a, i)) = heap.pop().expect("two nodes");
        let core::cmp::Reverse((b, j)) = heap.pop().expect("two nodes");
        (parent[i], parent[j]) = (next, next);
        heap.push(core::cmp::Reverse((a + b, next)));
        next += 1;
    }
    for &s in &used {
        let (mut depth, mut node) = (0u16, s);
        while parent[node] != usize::MAX {
            node = parent[node];
            depth += 1;
        }
        lengths[s] = depth.min(PREFIX_BITS as u16);
    }
    // Room a length takes, in units of 2^-PREFIX_BITS; the code fits when the sum is at most 1.
    let room = |l: u16| 1u64 << (PREFIX_BITS - l as u32);
    let full = 1u64 << PREFIX_BITS;
    let mut taken: u64 = used.iter().map(|&s| room(lengths[s])).sum();
    while taken > full {
        let s = *used
            .iter()
            .filter(|&&s| (lengths[s] as u32) < PREFIX_BITS)
            .min_by_key(|&&s| (counts[s], core::cmp::Reverse(lengths[s])))
            .expect("a code below the limit while the code does not fit");
        taken -= room(lengths[s]) - room(lengths[s] + 1);
        lengths[s] += 1;
    }
    let mut by_use = used.clone();
    by_use.sort_by_key(|&s| core::cmp::Reverse(counts[s]));
    for &s in &by_use {
        while lengths[s] > 1 && taken + room(lengths[s] - 1) - room(lengths[s]) <= full {
            taken += room(lengths[s] - 1) - room(lengths[s]);
            lengths[s] -= 1;
        }
    }
    lengths
}

/// Bits written from the lowest bit of each byte up.
struct BitWriter {
    bytes: Vec<u8>,
    buffer: u64,
    count: u32,
}

impl BitWriter {
    fn new() -> Self {
        BitWriter {
            bytes: Vec::new(),
            buffer: 0,
            count: 0,
        }
    }

    /// The low `n` bits of `bits` (at most 32), lowest first.
    fn put(&mut self, bits: u64, n: u32) {
        debug_assert!(n <= 32);
        self.buffer |= (bits & ((1u64 << n) - 1)) << self.count;
        self.count += n;
        while self.count >= 8 {
            self.bytes.push(self.buffer as u8);
            self.buffer >>= 8;
            self.count -= 8;
        }
    }

    fn finish(mut self) -> Vec<u8> {
        if self.count > 0 {
            self.bytes.push(self.buffer as u8);
        }
        self.bytes
    }
}

/// `v`'s low `n` bits in reverse order.
fn reversed(v: u32, n: u32) -> u32 {
    v.reverse_bits() >> (32 - n)
}

/// Codes one frame's zigzag values with `table` into 16-bit words: the byte offsets of parts
/// `1..PREFIX_PARTS` in the bit data ([`PREFIX_HEADER_WORDS`] words), then the parts' bytes,
/// padded with a zero byte to whole words. Pairs below `pair_limit` as [`count_symbols`].
pub fn encode_frame(values: &[u32], table: &PrefixTable, pair_limit: u32, out: &mut Vec<u16>) {
    let part = prefix_part_len(values.len()).max(1);
    let mut bytes = Vec::new();
    let mut starts = [0u32; PREFIX_PARTS];
    for (j, start) in starts.iter_mut().enumerate() {
        *start = bytes.len() as u32;
        let mut bits = BitWriter::new();
        let chunk = values.get(j * part..).map_or(&[][..], |v| &v[..v.len().min(part)]);
        for (symbol, of) in symbols(chunk, pair_limit) {
            let l = table.lengths[symbol as usize] as u32;
            assert!(l > 0, "coding a symbol without a code");
            // The code most significant bit first: its value reversed, lowest bit first.
            bits.put(reversed(table.codes[symbol as usize] as u32, l) as u64, l);
            if let [z] = of {
                let (_, count, extra) = symbol_of(*z);
                bits.put(extra as u64, count);
            }
        }
        bytes.extend_from_slice(&bits.finish());
    }
    for start in &starts[1..] {
        out.push(*start as u16);
        out.push((start >> 16) as u16);
    }
    debug_assert_eq!(PREFIX_HEADER_WORDS, 2 * (PREFIX_PARTS - 1));
    if bytes.len() % 2 == 1 {
        bytes.push(0);
    }
    out.extend(bytes.chunks_exact(2).map(|b| u16::from_le_bytes([b[0], b[1]])));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coding::{extra_bits, PrefixReference};

    /// xorshift64*.
    fn rng(seed: &mut u64) -> u64 {
        *seed ^= *seed >> 12;
        *seed ^= *seed << 25;
        *seed ^= *seed >> 27;
        seed.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    #[test]
    fn limited_lengths_fit_the_limit_and_a_skewed_code_still_decodes() {
        // Counts falling by half per symbol: Huffman's lengths would reach 43 bits.
        let mut counts = [0u64; PREFIX_SYMBOLS];
        for (s, c) in counts.iter_mut().enumerate().take(SYMBOLS) {
            *c = 1u64 << (SYMBOLS - s).min(60);
        }
        let table = PrefixTable::from_counts(&counts);
        assert!(table.lengths[..SYMBOLS]
            .iter()
            .all(|&l| (1..=PREFIX_BITS as u16).contains(&l)));
        let room: u64 = table
            .lengths
            .iter()
            .filter(|&&l| l > 0)
            .map(|&l| 1u64 << (PREFIX_BITS - l as u32))
            .sum();
        assert!(room <= 1 << PREFIX_BITS);
        assert_eq!(table.lengths[0], 1, "the most common symbol gets one bit");
    }

    #[test]
    fn frames_decode_back_with_the_reference_decoder() {
        let mut seed = 0x5eed_u64;
        for case in 0..60 {
            let n = [0, 1, 3, 7, 8, 33, 1000][case % 7];
            let values: Vec<u32> = (0..n)
                .map(|_| match rng(&mut seed) % 10 {
                    0 => (rng(&mut seed) >> (rng(&mut seed) % 64)) as u32,
                    1..=3 => (rng(&mut seed) % 40) as u32,
                    _ => (rng(&mut seed) % 4) as u32,
                })
                .collect();
            let limit = PAIR_LIMITS[case % PAIR_LIMITS.len()];
            let mut counts = [0u64; PREFIX_SYMBOLS];
            count_symbols(&values, limit, &mut counts);
            let table = PrefixTable::from_counts(&counts);
            let mut words = Vec::new();
            encode_frame(&values, &table, limit, &mut words);
            let part = prefix_part_len(n).max(1);
            for j in 0..PREFIX_PARTS {
                let mut decoder = PrefixReference::new(words.as_slice(), j, table.lengths).unwrap();
                for (i, &z) in values.iter().enumerate().skip(j * part).take(part) {
                    assert_eq!(decoder.value(), Some(z), "case {case}, value {i}");
                }
            }
            // No more bytes than the codes and extra bits take, each part to a whole byte.
            let extra: u64 = values
                .chunks(part)
                .flat_map(|chunk| symbols(chunk, limit))
                .filter_map(|(_, of)| match of {
                    [z] => Some(symbol_of(*z).1 as u64),
                    _ => None,
                })
                .sum();
            let bits = table.code_bits(&counts) + extra;
            assert!(
                2 * words.len() as u64 <= 2 * PREFIX_HEADER_WORDS as u64 + bits.div_ceil(8) + PREFIX_PARTS as u64 + 1,
                "case {case}: {} words for {bits} bits",
                words.len()
            );
            assert!(values.iter().all(|&z| extra_bits(symbol_of(z).0) == symbol_of(z).1));
            assert_eq!(
                crate::coding::prefix_lengths(table.packed_lengths()),
                Some(table.lengths)
            );
        }
    }
}
