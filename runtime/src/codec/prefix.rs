//! Prefix-coded frames (format version 15, `coding::FLAG_PREFIX`, docs/FORMAT.md "Prefix-coded
//! frames"): a frame's residuals from its [`PREFIX_PARTS`] bit streams, several codes
//! a table lookup.
//!
//! The table has an entry per [`PREFIX_BITS`]-bit window of a stream: the residuals of
//! the whole codes (with their extra bits) that start the window, up to six, each in
//! `-128..=127`, and the bits they take. A rANS symbol costs a lookup, a multiply and a
//! renormalization; here most lookups give four or more residuals (docs/BENCHMARKS.md). A window
//! whose first code does not fit (a long code with its extra bits, or a large residual) takes
//! the slow path, one value decoded from the code's symbol. Four parts decode side by side, so
//! their chains of dependent lookups overlap.

use crate::storage::{words_as_bytes, Paged, Stream};
use crate::SampleError;
use surfpack_formats::coding::{
    canonical_codes, extra_bits, pair_values, prefix_lengths, prefix_part_len, unzigzag, value_of, PREFIX_BITS,
    PREFIX_HEADER_WORDS, PREFIX_PARTS, SYMBOLS,
};
use surfpack_formats::rkyv::rend::u16_le;

/// Entries of a decoding table, one per window of [`PREFIX_BITS`] bits.
const ENTRIES: usize = 1 << PREFIX_BITS;
/// A decoding table as the loops read it: each entry's eight bytes ([`build_table`]).
type Table = [[u8; 8]; ENTRIES];
/// Lookups a refill while a part has room (five windows of 11 bits fit the 56 a refill holds; 4
/// measured 1% slower on the bench walk); a slow value refills before it reads its own up to 42.
const LOOKUPS: usize = 5;
const _: () = assert!(LOOKUPS as u32 * PREFIX_BITS <= 56);
/// Words a decoding table takes: two a entry (`lo`, `hi`).
pub(crate) const TABLE_WORDS: usize = 2 * ENTRIES;
const WINDOW_MASK: u64 = ENTRIES as u64 - 1;
/// Most residuals one entry holds.
const MOST_PER_ENTRY: u32 = 6;
/// The symbol of a slow entry whose window starts no code (none in a valid stream).
const NO_CODE: u32 = 0x1ff;

/// Fills `table` ([`TABLE_WORDS`]) for the code lengths `lengths`. Entry `i` is the `u64` of
/// words `2 i` (low half) and `2 i + 1`:
/// - bits 0-3: the bits the residuals take, so the shift that consumes them is by the entry
///   itself (a shift takes its count's low six bits): nothing between the entry's load and
///   the next window on the chain from one lookup to the next;
/// - bits 8-55: the residuals of the whole codes the window starts with, up to six (`i8` each,
///   in the order they decode), stored as eight values at once (the last two lanes written
///   over later);
/// - bits 61-63: how many (0: a slow entry), one shift from the entry.
///
/// A slow entry holds the first code's symbol in bits 0-8 ([`NO_CODE`] for none) and its
/// length in bits 9-12. Lengths that are no usable code (refused at open) fill the table with
/// slow entries of no code: a stream then decodes to zeros.
pub(crate) fn build_table(packed: &[u16_le], table: &mut [u32]) {
    let table = &mut table[..TABLE_WORDS];
    for e in table.chunks_exact_mut(2) {
        e[0] = NO_CODE;
        e[1] = 0;
    }
    let lengths = prefix_lengths(packed.iter().map(|w| w.to_native()));
    let Some((lengths, codes)) = lengths.and_then(|l| Some((l, canonical_codes(l)?))) else {
        return;
    };
    // First, each window's first code alone: its symbol and length, as a slow entry.
    for (s, (&l, &code)) in lengths.iter().zip(&codes).enumerate() {
        if l == 0 {
            continue;
        }
        // The stream holds the code most significant bit first, from a window's lowest bit.
        let low = (code as u32).reverse_bits() >> (32 - l as u32);
        for high in 0..1u32 << (PREFIX_BITS - l as u32) {
            let i = (low | high << l) as usize;
            table[2 * i] = s as u32 | (l as u32) << 9;
        }
    }
    // Then the whole codes each window starts with. A window's later codes are read from the
    // first-code entries of lower windows (the window shifted down), so go from the top down:
    // those are still first-code entries.
    for i in (0..ENTRIES).rev() {
        let (mut taken, mut count, mut residuals) = (0u32, 0u32, 0u64);
        while count < MOST_PER_ENTRY {
            let rest = (i >> taken) as u32;
            let first = table[2 * rest as usize];
            let (s, l) = (first & NO_CODE, (first >> 9) & 15);
            if s == NO_CODE {
                break;
            }
            if s as usize >= SYMBOLS {
                // A pair of direct values.
                if taken + l > PREFIX_BITS || count + 2 > MOST_PER_ENTRY {
                    break;
                }
                for z in <[u32; 2]>::from(pair_values(s)) {
                    residuals |= ((unzigzag(z) as u8) as u64) << (8 * count);
                    count += 1;
                }
                taken += l;
                continue;
            }
            let k = extra_bits(s);
            if taken + l + k > PREFIX_BITS {
                break;
            }
            let r = unzigzag(value_of(s, (rest >> l) & ((1 << k) - 1)));
            if !(-128..=127).contains(&r) {
                break;
            }
            residuals |= ((r as u8) as u64) << (8 * count);
            taken += l + k;
            count += 1;
        }
        if count > 0 {
            let entry = taken as u64 | residuals << 8 | (count as u64) << 61;
            table[2 * i] = entry as u32;
            table[2 * i + 1] = (entry >> 32) as u32;
        }
    }
}

/// The bit reader of one part: `buffer` holds the stream's next bits, lowest first, 56 of them
/// after a refill with a marker bit above them, so how many were consumed since is the
/// marker's fall (its leading zeros less 7) and the lookups keep no count; `pos` is the stream
/// bit of the buffer's lowest bit at the last refill. At most 56 bits are consumed between
/// refills.
#[derive(Clone, Copy)]
struct Bits {
    pos: usize,
    buffer: u64,
}

/// The bit above a refilled buffer's 56.
const MARKER: u64 = 1 << 56;

impl Bits {
    /// A reader at stream byte `byte` (past any stream when far off: the bits read are 0).
    fn at(byte: usize) -> Self {
        Bits {
            pos: byte.min(usize::MAX >> 4) * 8,
            buffer: MARKER,
        }
    }

    /// The stream bit of the buffer's lowest bit.
    #[inline(always)]
    fn position(&self) -> usize {
        self.pos + (self.buffer.leading_zeros() as usize - 7)
    }

    /// The next 56 bits in the buffer, from `bytes` (0 past its end).
    #[inline(always)]
    fn refill(&mut self, bytes: &[u8]) {
        self.refill_from(&mut |i| eight_at(bytes, i));
    }

    /// [`Bits::refill`] from a source of the eight bytes at a stream byte (0 past the end).
    #[inline(always)]
    fn refill_from(&mut self, eight: &mut impl FnMut(usize) -> u64) {
        self.pos = self.position();
        // The word's bits from `pos & 7` on, the top eight cleared: shifted up, then down by 8.
        self.buffer = (eight(self.pos >> 3) << (8 - (self.pos & 7))) >> 8 | MARKER;
    }

    #[inline(always)]
    fn consume(&mut self, n: u32) {
        self.buffer >>= n;
    }
}

/// The eight bytes of `bytes` from `i` on, 0 past its end.
#[inline(always)]
fn eight_at(bytes: &[u8], i: usize) -> u64 {
    match bytes.get(i..i.saturating_add(8)) {
        Some(b) => u64::from_le_bytes(b.try_into().expect("8 bytes")),
        None => u64::from_le_bytes(core::array::from_fn(|k| {
            bytes.get(i.wrapping_add(k)).copied().unwrap_or(0)
        })),
    }
}

/// The entry of the buffer's next window ([`build_table`]).
#[inline(always)]
fn lookup(table: &Table, bits: &Bits) -> u64 {
    u64::from_le_bytes(table[(bits.buffer & WINDOW_MASK) as usize])
}

/// How many residuals entry `e` gives (0: a slow entry).
#[inline(always)]
fn count_of(e: u64) -> usize {
    (e >> 61) as usize
}

/// The bits the residuals of a fast entry `e` take.
#[inline(always)]
fn taken_of(e: u64) -> u32 {
    // The shift's own mask: the compiler shifts by the entry itself.
    e as u32 & 63
}

/// One value from a slow entry `e` (the window's first code alone): its residual, after the
/// bits it takes are consumed. A window of no code gives 0 and consumes the whole window.
#[cold]
#[inline(never)]
fn slow(e: u64, bits: &mut Bits) -> i32 {
    slow_value(e, bits)
}

/// [`slow`] in line (in [`slow_refilled`], itself out of line: one call, not two).
#[inline(always)]
fn slow_value(e: u64, bits: &mut Bits) -> i32 {
    let (s, l) = (e as u32 & NO_CODE, (e as u32 >> 9) & 15);
    if s == NO_CODE || s as usize >= SYMBOLS {
        bits.consume(PREFIX_BITS);
        return 0;
    }
    // A refilled buffer holds 56 bits: the longest code (11) and extra bits (31) fit.
    let k = extra_bits(s);
    let extra = ((bits.buffer >> l) & ((1u64 << k) - 1)) as u32;
    bits.consume(l + k);
    unzigzag(value_of(s, extra))
}

/// The residuals `out` (a frame's `out.len()` values) from the prefix-coded frame `stream`
/// with the decoding table `table` ([`build_table`]).
pub(crate) fn residuals(stream: Stream<'_, '_>, table: &[u32], out: &mut [i32]) -> Result<(), SampleError> {
    let table = &table[..TABLE_WORDS];
    // SAFETY: `[u8; 8]` has alignment 1 and every bit pattern is valid; `TABLE_WORDS` words
    // are `ENTRIES` entries of eight bytes. Little-endian, as the pack (the entry's `u64`).
    let table: &Table = unsafe { &*table.as_ptr().cast::<Table>() };
    match stream {
        Stream::Mapped(words) => {
            decode(Source::Bytes(words_as_bytes(words)), table, out);
            Ok(())
        }
        Stream::Paged(mut paged) => {
            if paged.no_page() {
                return Err(SampleError::PageTooSmall {
                    found: 0,
                    needed: crate::codec::MIN_PAGE_WORDS,
                });
            }
            // A frame that fits the page is read at once and decodes as in memory, its four
            // parts side by side; a larger one a part at a time through the page.
            match paged.whole() {
                Some(words) => decode(Source::Bytes(words_as_bytes(words)), table, out),
                None => decode(Source::Paged(&mut paged), table, out),
            }
            paged.result()
        }
    }
}

/// Byte offset of part `j` in the frame, from the header (`word(i)` the frame's word `i`).
fn part_start(j: usize, word: &mut impl FnMut(usize) -> u16) -> usize {
    let data = 2 * PREFIX_HEADER_WORDS;
    match j {
        0 => data,
        j => {
            let offset = word(2 * (j - 1)) as usize | (word(2 * (j - 1) + 1) as usize) << 16;
            data.saturating_add(offset)
        }
    }
}

/// The value range of part `j` of a frame of `len` values.
fn part_range(j: usize, len: usize) -> core::ops::Range<usize> {
    let p = prefix_part_len(len);
    (j * p).min(len)..((j + 1) * p).min(len)
}

/// Where a frame's bytes are: in memory, or paged in from storage.
enum Source<'s, 'a, 'p> {
    Bytes(&'s [u8]),
    Paged(&'s mut Paged<'a, 'p>),
}

/// The frame from `source` ([`in_memory`] or [`paged_parts`]), compiled for AVX2 and BMI2 where
/// the CPU has them (the same values).
fn decode(source: Source<'_, '_, '_>, table: &Table, out: &mut [i32]) {
    #[cfg(target_arch = "x86_64")]
    if crate::decode::has_avx2_bmi2() {
        // SAFETY: the CPU has AVX2 and BMI2 (checked just above).
        return unsafe { decode_avx2(source, table, out) };
    }
    decode_in::<false>(source, table, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,bmi1,bmi2")]
fn decode_avx2(source: Source<'_, '_, '_>, table: &Table, out: &mut [i32]) {
    decode_in::<true>(source, table, out)
}

#[inline(always)]
fn decode_in<const AVX2: bool>(source: Source<'_, '_, '_>, table: &Table, out: &mut [i32]) {
    match source {
        Source::Bytes(bytes) => in_memory::<AVX2>(bytes, table, out),
        Source::Paged(paged) => paged_parts::<AVX2>(paged, table, out),
    }
}

/// A frame in memory: the four parts side by side while each has room for the eight values of
/// a whole entry, then each to its end.
#[inline(always)]
fn in_memory<const AVX2: bool>(bytes: &[u8], table: &Table, out: &mut [i32]) {
    let mut word = |i: usize| {
        bytes
            .get(2 * i..2 * i + 2)
            .map_or(0, |w| u16::from_le_bytes([w[0], w[1]]))
    };
    let len = out.len();
    let bits: [Bits; PREFIX_PARTS] = core::array::from_fn(|j| Bits::at(part_start(j, &mut word)));
    let at: [usize; PREFIX_PARTS] = core::array::from_fn(|j| part_range(j, len).start);
    let end: [usize; PREFIX_PARTS] = core::array::from_fn(|j| part_range(j, len).end);
    const _: () = assert!(PREFIX_PARTS == 4);
    // Each part's reader and place in locals (registers) while they go side by side.
    let [mut b0, mut b1, mut b2, mut b3] = bits;
    let [mut a0, mut a1, mut a2, mut a3] = at;
    loop {
        // Room for the values only: a refill past the stream's end reads zeros (more slowly).
        let room = |at: usize, end: usize| at + 8 * LOOKUPS <= end;
        if !(room(a0, end[0]) && room(a1, end[1]) && room(a2, end[2]) && room(a3, end[3])) {
            break;
        }
        b0.refill(bytes);
        b1.refill(bytes);
        b2.refill(bytes);
        b3.refill(bytes);
        // Unrolled by hand: a loop counter would be one register too many (the readers and
        // places of the four parts, the table and the output take them).
        macro_rules! four {
            () => {
                step::<AVX2>(table, bytes, &mut b0, &mut a0, out);
                step::<AVX2>(table, bytes, &mut b1, &mut a1, out);
                step::<AVX2>(table, bytes, &mut b2, &mut a2, out);
                step::<AVX2>(table, bytes, &mut b3, &mut a3, out);
            };
        }
        const _: () = assert!(LOOKUPS == 5);
        four!();
        four!();
        four!();
        four!();
        four!();
    }
    // The parts run out of room at different lookups (their values take different bits): the
    // others go on side by side, three, then two, then one (a part alone is a single chain of
    // lookups: about a seventh of a frame's lookups, a third of its time, when they went on one
    // by one), then each to its end. (The four go in the loop above rather than in
    // `side_by_side::<4>`: with the arrays its readers lived in, the decode measured 4% slower.)
    let mut parts = [(b0, a0, end[0]), (b1, a1, end[1]), (b2, a2, end[2]), (b3, a3, end[3])];
    loop {
        let mut live = [0; PREFIX_PARTS];
        let mut n = 0;
        for (j, &(_, at, end)) in parts.iter().enumerate() {
            if at + 8 * LOOKUPS <= end {
                live[n] = j;
                n += 1;
            }
        }
        match n {
            0 => break,
            1 => side_by_side::<1, AVX2>(table, bytes, &mut parts, [live[0]], out),
            2 => side_by_side::<2, AVX2>(table, bytes, &mut parts, [live[0], live[1]], out),
            _ => side_by_side::<3, AVX2>(table, bytes, &mut parts, [live[0], live[1], live[2]], out),
        }
    }
    for (mut b, at, end) in parts {
        finish(table, &mut b, &mut |i| eight_at(bytes, i), at, end, out);
    }
}

/// Parts `which` of `parts` (reader, place, end) side by side while each has room, a refill
/// of each then [`LOOKUPS`] lookups of each in turn.
#[inline(always)]
fn side_by_side<const N: usize, const AVX2: bool>(
    table: &Table,
    bytes: &[u8],
    parts: &mut [(Bits, usize, usize); PREFIX_PARTS],
    which: [usize; N],
    out: &mut [i32],
) {
    let mut bits: [Bits; N] = which.map(|j| parts[j].0);
    let mut at: [usize; N] = which.map(|j| parts[j].1);
    let end: [usize; N] = which.map(|j| parts[j].2);
    while (0..N).all(|k| at[k] + 8 * LOOKUPS <= end[k]) {
        for b in &mut bits {
            b.refill(bytes);
        }
        for _ in 0..LOOKUPS {
            for k in 0..N {
                step::<AVX2>(table, bytes, &mut bits[k], &mut at[k], out);
            }
        }
    }
    for (k, &j) in which.iter().enumerate() {
        (parts[j].0, parts[j].1) = (bits[k], at[k]);
    }
}

/// A refill of a part from `bytes`, then its [`LOOKUPS`] lookups ([`step`]: the caller checked
/// `at + 8 * LOOKUPS <= out.len()`).
#[inline(always)]
fn group<const AVX2: bool>(table: &Table, bytes: &[u8], bits: &mut Bits, at: &mut usize, out: &mut [i32]) {
    bits.refill(bytes);
    for _ in 0..LOOKUPS {
        step::<AVX2>(table, bytes, bits, at, out);
    }
}

/// One lookup of a part with room for a whole entry: `at + 8 <= out.len()`, which the
/// callers' room keeps for their [`LOOKUPS`] lookups after checking
/// `at + 8 * LOOKUPS` (a lookup moves `at` by at most 7).
#[inline(always)]
fn step<const AVX2: bool>(table: &Table, bytes: &[u8], bits: &mut Bits, at: &mut usize, out: &mut [i32]) {
    let e = lookup(table, bits);
    let count = count_of(e);
    if count == 0 {
        let value;
        (*bits, value) = slow_refilled(e, bytes, *bits);
        if let Some(o) = out.get_mut(*at) {
            *o = value;
        }
        *at += 1;
        return;
    }
    debug_assert!(*at + 8 <= out.len());
    // SAFETY: `at + 8 <= out.len()` (above: the callers' room, and at most 7 a lookup).
    let o = unsafe { &mut *out.as_mut_ptr().add(*at).cast::<[i32; 8]>() };
    store8::<AVX2>(e >> 8, o);
    *at += count;
    bits.consume(taken_of(e));
}

/// [`slow`] refilled before and after (the lookups that follow this refill's share count on
/// its 56 bits), out of the loop: the readers stay in registers.
#[cold]
#[inline(never)]
fn slow_refilled(e: u64, bytes: &[u8], mut bits: Bits) -> (Bits, i32) {
    bits.refill(bytes);
    let value = slow_value(e, &mut bits);
    bits.refill(bytes);
    (bits, value)
}

/// The eight bytes of `residuals` as `i32`s into `out`: one sign extension with AVX2 (the
/// caller is compiled for it when `AVX2`), four SSE2 operations on any other x86-64 (the
/// eight scalar extensions and stores the compiler makes of the portable form took the decode
/// from 12 to 22 us a frame there; BENCHMARKS.md), three NEON widenings on AArch64.
#[inline(always)]
fn store8<const AVX2: bool>(residuals: u64, out: &mut [i32; 8]) {
    #[cfg(target_arch = "x86_64")]
    {
        use core::arch::x86_64::{
            __m128i, __m256i, _mm256_cvtepi8_epi32, _mm256_storeu_si256, _mm_cvtsi64_si128, _mm_srai_epi32,
            _mm_storeu_si128, _mm_unpackhi_epi16, _mm_unpacklo_epi16, _mm_unpacklo_epi8,
        };
        // SAFETY: SSE2 is part of x86-64.
        let v = unsafe { _mm_cvtsi64_si128(residuals as i64) };
        if AVX2 {
            // SAFETY: only called with AVX2 from code compiled for it (`decode_avx2`); the
            // store writes the 32 bytes of `out`.
            unsafe { _mm256_storeu_si256(out.as_mut_ptr().cast::<__m256i>(), _mm256_cvtepi8_epi32(v)) };
            return;
        }
        // Each byte spread to the top of its lane, then shifted down with its sign.
        // SAFETY: SSE2 is part of x86-64; the two stores write the 32 bytes of `out`.
        unsafe {
            let w = _mm_unpacklo_epi8(v, v);
            let (lo, hi) = (_mm_unpacklo_epi16(w, w), _mm_unpackhi_epi16(w, w));
            _mm_storeu_si128(out.as_mut_ptr().cast::<__m128i>(), _mm_srai_epi32(lo, 24));
            _mm_storeu_si128(out.as_mut_ptr().add(4).cast::<__m128i>(), _mm_srai_epi32(hi, 24));
        }
    }
    #[cfg(target_arch = "aarch64")]
    {
        use core::arch::aarch64::{vcreate_s8, vget_low_s16, vmovl_high_s16, vmovl_s16, vmovl_s8, vst1q_s32};
        // Bytes to halves, then each half to words, with NEON (every AArch64): three widenings
        // where the compiler's form of the portable loop takes a dozen instructions.
        // SAFETY: NEON is part of AArch64; the two stores write the 32 bytes of `out`.
        unsafe {
            let w = vmovl_s8(vcreate_s8(residuals));
            vst1q_s32(out.as_mut_ptr(), vmovl_s16(vget_low_s16(w)));
            vst1q_s32(out.as_mut_ptr().add(4), vmovl_high_s16(w));
        }
    }
    #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
    {
        let r = residuals.to_le_bytes();
        *out = core::array::from_fn(|k| r[k] as i8 as i32);
    }
}

/// A part from value `at` to `end`, every write and read checked (a part's last entries, and a
/// paged stream's).
fn finish(
    table: &Table,
    bits: &mut Bits,
    eight: &mut impl FnMut(usize) -> u64,
    mut at: usize,
    end: usize,
    out: &mut [i32],
) {
    let end = end.min(out.len());
    while at < end {
        bits.refill_from(eight);
        let e = lookup(table, bits);
        let count = count_of(e);
        if count == 0 {
            out[at] = slow(e, bits);
            at += 1;
            continue;
        }
        if let Some(o) = out[..end].get_mut(at..at + 8).and_then(|o| o.first_chunk_mut()) {
            // Room for the whole entry (a paged part, away from its end).
            store8::<false>(e >> 8, o);
        } else {
            let r = (e >> 8).to_le_bytes();
            let n = count.min(end - at);
            for (o, &r) in out[at..at + n].iter_mut().zip(&r) {
                *o = r as i8 as i32;
            }
        }
        at += count;
        bits.consume(taken_of(e));
    }
}

/// A frame paged in from storage: each part in turn, so the page loads in order once a part,
/// its bytes copied from the page [`PAGED_BYTES`] at a time. While the part has room, the
/// lookups go five a refill from the copy as in memory ([`group`]); then [`finish`].
/// Bytes of the stream a group of [`LOOKUPS`] lookups may read from its
/// first byte: five slow values' 42 bits each and a refill's eight bytes, rounded up.
const GROUP_BYTES: usize = 40;

#[inline(always)]
fn paged_parts<const AVX2: bool>(paged: &mut Paged<'_, '_>, table: &Table, out: &mut [i32]) {
    const _: () = assert!(LOOKUPS * 42 / 8 + 8 < GROUP_BYTES && GROUP_BYTES + 8 <= PAGED_BYTES);
    let len = out.len();
    for j in 0..PREFIX_PARTS {
        let start = part_start(j, &mut |i| paged.word(i));
        let mut bits = Bits::at(start);
        let range = part_range(j, len);
        let (mut at, end) = (range.start, range.end);
        let mut copy = Copied {
            bytes: [0; PAGED_BYTES],
            // No byte is within a copy from here.
            first: usize::MAX / 2,
        };
        while at + 8 * LOOKUPS <= end {
            // The group's reader on the copy, from its own byte: positions relative to the copy.
            let position = bits.position();
            copy.hold(paged, position >> 3, GROUP_BYTES);
            let mut local = Bits {
                pos: position - 8 * copy.first,
                buffer: MARKER,
            };
            group::<AVX2>(table, &copy.bytes, &mut local, &mut at, out);
            bits = Bits {
                pos: local.pos + 8 * copy.first,
                buffer: local.buffer,
            };
        }
        let mut eight = |i: usize| {
            copy.hold(paged, i, 8);
            let at = i - copy.first;
            u64::from_le_bytes(copy.bytes[at..at + 8].try_into().expect("8 bytes"))
        };
        finish(table, &mut bits, &mut eight, at, end, out);
    }
}

/// A copy of [`PAGED_BYTES`] of a paged stream, from its byte `first` (even).
struct Copied {
    bytes: [u8; PAGED_BYTES],
    first: usize,
}

impl Copied {
    /// Holds the stream's bytes `i..i + ahead` (`ahead < PAGED_BYTES`), copied from the page
    /// (from `i` on) when it did not.
    #[inline(always)]
    fn hold(&mut self, paged: &mut Paged<'_, '_>, i: usize, ahead: usize) {
        if i.wrapping_sub(self.first) > PAGED_BYTES - ahead {
            self.first = i & !1;
            for (k, pair) in self.bytes.chunks_exact_mut(2).enumerate() {
                pair.copy_from_slice(&paged.word(self.first / 2 + k).to_le_bytes());
            }
        }
    }
}

/// Bytes of a paged frame [`paged_parts`] holds at once.
const PAGED_BYTES: usize = 256;

#[cfg(test)]
mod tests {
    use super::*;
    use surfpack_formats::coding::{PrefixReference, PREFIX_SYMBOLS, PREFIX_TABLE_WORDS};
    use surfpack_formats::prefix::{count_symbols, encode_frame, PrefixTable};

    fn rng(seed: &mut u64) -> u64 {
        *seed ^= *seed >> 12;
        *seed ^= *seed << 25;
        *seed ^= *seed >> 27;
        seed.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn archived(words: &[u16]) -> std::vec::Vec<u16_le> {
        words.iter().map(|&l| u16_le::from_native(l)).collect()
    }

    #[test]
    fn frames_decode_to_the_reference_decoders_values() {
        let mut seed = 0xc0de_u64;
        let mut table = std::vec![0u32; TABLE_WORDS];
        for case in 0..200 {
            let n = [0, 1, 5, 12, 31, 32, 33, 100, 3000][case % 9];
            let spread = [2, 8, 40, 300][case / 9 % 4];
            let values: std::vec::Vec<u32> = (0..n)
                .map(|_| match rng(&mut seed) % 20 {
                    0 => (rng(&mut seed) >> (rng(&mut seed) % 64)) as u32,
                    _ => (rng(&mut seed) % spread) as u32,
                })
                .collect();
            let limit = [0, 4, 16][case % 3];
            let mut counts = [0u64; PREFIX_SYMBOLS];
            count_symbols(&values, limit, &mut counts);
            let code = PrefixTable::from_counts(&counts);
            let mut words = std::vec::Vec::new();
            encode_frame(&values, &code, limit, &mut words);
            build_table(&archived(&code.packed_lengths()), &mut table);
            let mut out = std::vec![0i32; n];
            residuals(Stream::Mapped(&words), &table, &mut out).unwrap();
            // The portable build (where the dispatch took AVX2) and the paged decoder, with
            // AVX2 and without, through pages of several sizes, give the same values.
            // SAFETY: as in `residuals`: TABLE_WORDS words are ENTRIES entries of eight bytes.
            let entries: &Table = unsafe { &*table.as_ptr().cast::<Table>() };
            let bytes: std::vec::Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
            let mut portable = std::vec![7i32; n];
            in_memory::<false>(&bytes, entries, &mut portable);
            assert_eq!(portable, out, "case {case}: portable");
            for page_words in [crate::codec::MIN_PAGE_WORDS, 37, 8192] {
                let mut page = std::vec![0u16; page_words];
                let store: &[u8] = &bytes;
                let mut paged = std::vec![7i32; n];
                residuals(
                    Stream::Paged(Paged::of(&store, words.len(), &mut page)),
                    &table,
                    &mut paged,
                )
                .unwrap();
                assert_eq!(paged, out, "case {case}: paged, {page_words} words");
                let mut paged = std::vec![7i32; n];
                paged_parts::<false>(&mut Paged::of(&store, words.len(), &mut page), entries, &mut paged);
                assert_eq!(paged, out, "case {case}: paged, portable, {page_words} words");
            }
            let p = prefix_part_len(n).max(1);
            for j in 0..PREFIX_PARTS {
                let mut reference = PrefixReference::new(words.as_slice(), j, code.lengths).unwrap();
                let part = (j * p).min(n)..((j + 1) * p).min(n);
                for (i, &got) in out[part.clone()].iter().enumerate() {
                    let z = reference.value().unwrap();
                    assert_eq!(got, unzigzag(z), "case {case}: value {} of {n}", part.start + i);
                }
            }
        }
    }

    #[test]
    fn damaged_streams_and_tables_decode_in_bounds() {
        let mut seed = 0xbad_u64;
        let mut table = std::vec![0u32; TABLE_WORDS];
        for case in 0..300 {
            let mut packed: std::vec::Vec<u16> = (0..PREFIX_TABLE_WORDS).map(|_| rng(&mut seed) as u16).collect();
            if case % 3 == 0 {
                // A usable code.
                let counts = core::array::from_fn(|s| rng(&mut seed) % (s as u64 % 7 + 1));
                packed = PrefixTable::from_counts(&counts).packed_lengths();
            }
            build_table(&archived(&packed), &mut table);
            let words: std::vec::Vec<u16> = (0..rng(&mut seed) % 200).map(|_| rng(&mut seed) as u16).collect();
            let mut out = std::vec![7i32; (rng(&mut seed) % 400) as usize];
            residuals(Stream::Mapped(&words), &table, &mut out).unwrap();
        }
    }
}
