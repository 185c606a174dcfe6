//! The rANS coder of predictive clips and displacement modes (with `alloc`; the decoder is
//! `surfpack-runtime`'s `codec.rs`): static
//! frequency tables normalized to `1 << SCALE_BITS`, and one stream per frame with
//! [`STATES`] interleaved states, written backwards so the decoder reads forwards.

use crate::coding::{symbol_of, EXTRA_CHUNK_BITS, RANS_L, SCALE_BITS, STATES, SYMBOLS};
use alloc::vec::Vec;

/// A frequency table and the cumulative starts the coder needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub frequencies: [u16; SYMBOLS],
    start: [u32; SYMBOLS],
}

impl Table {
    /// The table of symbol counts `counts`, every used symbol kept at frequency 1 or more. No
    /// counts at all gives a valid table that codes only symbol 0.
    pub fn from_counts(counts: &[u64; SYMBOLS]) -> Table {
        let total: u64 = counts.iter().sum();
        let scale = 1u64 << SCALE_BITS;
        let mut frequencies = [0u16; SYMBOLS];
        for (f, &c) in frequencies.iter_mut().zip(counts) {
            if let Some(share) = (c * scale).checked_div(total).filter(|_| c > 0) {
                *f = (share as u16).max(1);
            }
        }
        if total == 0 {
            frequencies[0] = scale as u16;
        } else {
            // Rounding: take from or give to the most frequent symbols until the sum is exact.
            let mut sum: i64 = frequencies.iter().map(|&f| f as i64).sum();
            while sum != scale as i64 {
                let (most, _) = frequencies
                    .iter()
                    .enumerate()
                    .filter(|(_, &f)| sum < scale as i64 || f > 1)
                    .max_by_key(|(s, &f)| (f, core::cmp::Reverse(*s)))
                    .expect("a symbol above frequency 1 exists while the sum is too large");
                let delta = if sum < scale as i64 { 1 } else { -1 };
                let room = if delta > 0 {
                    scale as i64 - sum
                } else {
                    (sum - scale as i64).min(frequencies[most] as i64 - 1)
                };
                frequencies[most] = (frequencies[most] as i64 + delta * room) as u16;
                sum += delta * room;
            }
        }
        let mut start = [0u32; SYMBOLS];
        let mut at = 0;
        for s in 0..SYMBOLS {
            start[s] = at;
            at += frequencies[s] as u32;
        }
        Table { frequencies, start }
    }

    /// Bits to code zigzag value `z` with this table (the entropy estimate of one coordinate).
    pub fn cost_bits(&self, z: u32) -> f64 {
        let (symbol, count, _) = symbol_of(z);
        let f = self.frequencies[symbol as usize].max(1) as f64;
        SCALE_BITS as f64 - f.log2() + count as f64
    }
}

/// Counts the symbols of zigzag values `values` into `counts`.
pub fn count(values: &[u32], counts: &mut [u64; SYMBOLS]) {
    for &z in values {
        counts[symbol_of(z).0 as usize] += 1;
    }
}

/// Codes one frame's zigzag values (coordinate `c` with state `c % STATES`) into 16-bit words:
/// the states first (state `j` as low word, high word), then the renormalization words in the
/// order the decoder reads them.
pub fn encode_frame(values: &[u32], table: &Table, out: &mut Vec<u16>) {
    encode_each(values, |_| table, out);
}

/// Codes zigzag values `values` like [`encode_frame`], value `i` with its own table
/// `tables[kinds[i]]` (a triangle-coded index list's ops, rotations and vertices; the decoder
/// is `crate::coding::ReferenceDecoder::value_with`).
pub fn encode_with_tables(values: &[u32], kinds: &[u8], tables: &[Table], out: &mut Vec<u16>) {
    debug_assert_eq!(values.len(), kinds.len());
    encode_each(values, |c| &tables[kinds[c] as usize], out);
}

/// The coder of [`encode_frame`] and [`encode_with_tables`]: value `c` with `table_of(c)`.
fn encode_each<'t>(values: &[u32], table_of: impl Fn(usize) -> &'t Table, out: &mut Vec<u16>) {
    let mut states = [RANS_L; STATES];
    let mut words: Vec<u16> = Vec::with_capacity(values.len() / 4 + 2 * STATES);
    for (c, &z) in values.iter().enumerate().rev() {
        let table = table_of(c);
        let x = &mut states[c % STATES];
        let (symbol, count, bits) = symbol_of(z);
        // The decoder reads the symbol, then the extra bits lowest chunk first: code them in
        // the reverse order.
        let chunks = count.div_ceil(EXTRA_CHUNK_BITS);
        for i in (0..chunks).rev() {
            let shift = i * EXTRA_CHUNK_BITS;
            let k = (count - shift).min(EXTRA_CHUNK_BITS);
            put_bits(x, k, (bits >> shift) & ((1 << k) - 1), &mut words);
        }
        let s = symbol as usize;
        put_symbol(x, table.frequencies[s] as u32, table.start[s], &mut words);
    }
    for x in states.iter().rev() {
        words.push((x >> 16) as u16);
        words.push(*x as u16);
    }
    words.reverse();
    out.extend_from_slice(&words);
}

fn put_symbol(x: &mut u32, frequency: u32, start: u32, words: &mut Vec<u16>) {
    debug_assert!(frequency > 0, "coding a symbol of frequency 0");
    // In u64: a table of one symbol has frequency 1 << SCALE_BITS, and x_max is then 2^32.
    let x_max = (((RANS_L >> SCALE_BITS) as u64) << 16) * frequency as u64;
    if *x as u64 >= x_max {
        words.push(*x as u16);
        *x >>= 16;
    }
    *x = ((*x / frequency) << SCALE_BITS) + (*x % frequency) + start;
}

/// `k` (at most 16) uniform bits.
fn put_bits(x: &mut u32, k: u32, bits: u32, words: &mut Vec<u16>) {
    let x_max = ((RANS_L as u64 >> k) << 16) as u32;
    if *x >= x_max {
        words.push(*x as u16);
        *x >>= 16;
    }
    *x = (*x << k) | bits;
}
