//! The triangle codec of [`IndexList::triangles`] (format 13, `width = 5`, "coded by edges";
//! docs/FORMAT.md "Triangle-coded IndexList"): per triangle an op says which of the last
//! [`EDGES`] directed edges it shares with a recent triangle (then a turn keeps its corner
//! order, and only its third vertex is coded) or that it shares none (then three vertices); a
//! vertex is the next new one, one of the last [`VERTICES`], or a difference. Ops, turns and
//! vertices each have their own frequency table. The state is bounded and decoding allocates
//! nothing; a corrupt list decodes to `u32::MAX` entries.

use super::{ArchivedIndexList, EDGES, VERTICES};
#[cfg(feature = "alloc")]
use super::{IndexList, TRIANGLES};
#[cfg(feature = "alloc")]
use alloc::vec::Vec;

/// The op of a triangle that shares no edge of the edge FIFO (ops below it are FIFO slots).
const NO_EDGE: u32 = EDGES as u32;
/// The kinds of values of a triangle-coded list, each with its own frequency table, in the
/// order the tables are stored.
const OP: u8 = 0;
const ROTATION: u8 = 1;
const VERTEX: u8 = 2;
const KINDS: usize = 3;

#[cfg(feature = "alloc")]
impl IndexList {
    /// The list of triangles `triangles` (corners flattened, read only in order): the smallest
    /// of [`IndexList::sequential`]'s and the triangle-coded one ([`TRIANGLES`]): per
    /// triangle, whether it shares an edge with a recent triangle (and which, and how its
    /// corners turn), and its other vertices as new, recent or a difference (docs/FORMAT.md,
    /// "Triangle-coded IndexList").
    pub fn triangles(triangles: &[[u32; 3]]) -> Self {
        let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
        let best = IndexList::sequential(&flat);
        if best.width == 0 {
            return best;
        }
        match triangle_bytes(triangles) {
            Some(bytes) if bytes.len() < best.bytes.len() => IndexList {
                width: TRIANGLES,
                count: best.count,
                bytes,
            },
            _ => best,
        }
    }
}

/// The values of a triangle-coded list's stream for `triangles` and each one's kind ([`OP`],
/// [`ROTATION`], [`VERTEX`]), or `None` when a vertex's difference does not fit the alphabet.
#[cfg(feature = "alloc")]
fn triangle_values(triangles: &[[u32; 3]]) -> Option<(Vec<u32>, Vec<u8>)> {
    let mut state = EdgeState::default();
    let mut values = Vec::with_capacity(2 * triangles.len());
    let mut kinds = Vec::with_capacity(2 * triangles.len());
    for &[a, b, c] in triangles {
        // The corners as (p, q, t) turned by r: r = 0 is (p, q, t), 1 is (q, t, p), 2 is
        // (t, p, q). The most recent shared edge is the likeliest, so the cheapest.
        let shared = [(a, b, c), (c, a, b), (b, c, a)]
            .into_iter()
            .enumerate()
            .filter_map(|(r, (p, q, t))| state.slot_of(p, q).map(|e| (e, r as u32, p, q, t)))
            .min_by_key(|&(e, ..)| e);
        match shared {
            Some((e, r, p, q, t)) => {
                values.extend([e as u32, r]);
                kinds.extend([OP, ROTATION]);
                let z = state.vertex_code(t)?;
                state.take_vertex(z, t);
                values.push(z);
                kinds.push(VERTEX);
                state.after_shared(p, q, t);
            }
            None => {
                values.push(NO_EDGE);
                kinds.push(OP);
                for v in [a, b, c] {
                    let z = state.vertex_code(v)?;
                    state.take_vertex(z, v);
                    values.push(z);
                    kinds.push(VERTEX);
                }
                state.after_unshared(a, b, c);
            }
        }
    }
    Some((values, kinds))
}

/// A triangle-coded list's bytes: the tables of ops, rotations and vertices, then the rANS
/// words ([`super::coded_list_bytes`]).
#[cfg(feature = "alloc")]
fn triangle_bytes(triangles: &[[u32; 3]]) -> Option<Vec<u8>> {
    let (values, kinds) = triangle_values(triangles)?;
    let mut counts = [[0u64; crate::coding::SYMBOLS]; KINDS];
    for (&z, &k) in values.iter().zip(&kinds) {
        counts[k as usize][crate::coding::symbol_of(z).0 as usize] += 1;
    }
    let tables = counts.map(|c| crate::rans::Table::from_counts(&c));
    let mut words = Vec::new();
    crate::rans::encode_with_tables(&values, &kinds, &tables, &mut words);
    Some(super::coded_list_bytes(&tables, &words))
}

/// The state a triangle-coded list's decoder and encoder share: the last [`EDGES`] directed
/// edges a next triangle of the same winding would hold, most recent first; the last
/// [`VERTICES`] vertices coded new or by difference, most recent first; one past the largest
/// entry so far; and the last vertex coded by difference (differences are taken from the one
/// after it: a mesh's rows come back in order).
#[derive(Clone, Copy)]
struct EdgeState {
    edges: [[u32; 2]; EDGES],
    edge_len: usize,
    vertices: [u32; VERTICES],
    vertex_len: usize,
    next_new: u64,
    last: u32,
}

impl Default for EdgeState {
    fn default() -> Self {
        EdgeState {
            edges: [[0; 2]; EDGES],
            edge_len: 0,
            vertices: [0; VERTICES],
            vertex_len: 0,
            next_new: 0,
            last: u32::MAX,
        }
    }
}

impl EdgeState {
    /// The FIFO slot of edge `(p, q)`.
    #[cfg(feature = "alloc")]
    fn slot_of(&self, p: u32, q: u32) -> Option<usize> {
        self.edges[..self.edge_len].iter().position(|&e| e == [p, q])
    }

    /// The value that codes vertex `v` (`None`: a difference the alphabet cannot hold).
    #[cfg(feature = "alloc")]
    fn vertex_code(&self, v: u32) -> Option<u32> {
        if v as u64 == self.next_new {
            return Some(0);
        }
        if let Some(k) = self.vertices[..self.vertex_len].iter().position(|&u| u == v) {
            return Some(1 + k as u32);
        }
        let d = v.wrapping_sub(self.last.wrapping_add(1)) as i32;
        (VERTICES as u32 + 1).checked_add(crate::coding::zigzag(d))
    }

    /// The vertex value `z` codes (`None`: only in a corrupt list).
    fn vertex(&mut self, z: u32) -> Option<u32> {
        let v = match z as usize {
            0 => u32::try_from(self.next_new).ok()?,
            k @ 1..=VERTICES => *self.vertices[..self.vertex_len].get(k - 1)?,
            _ => {
                let d = crate::coding::unzigzag(z - VERTICES as u32 - 1);
                self.last.wrapping_add(1).wrapping_add(d as u32)
            }
        };
        self.take_vertex(z, v);
        Some(v)
    }

    /// Vertex `v`, coded as `z`, is decoded: a new or differenced one joins the vertex FIFO.
    fn take_vertex(&mut self, z: u32, v: u32) {
        if z == 0 || z as usize > VERTICES {
            self.vertices.copy_within(0..VERTICES - 1, 1);
            self.vertices[0] = v;
            self.vertex_len = (self.vertex_len + 1).min(VERTICES);
        }
        if z as usize > VERTICES {
            self.last = v;
        }
        self.next_new = self.next_new.max(v as u64 + 1);
    }

    fn push_edge(&mut self, p: u32, q: u32) {
        self.edges.copy_within(0..EDGES - 1, 1);
        self.edges[0] = [p, q];
        self.edge_len = (self.edge_len + 1).min(EDGES);
    }

    /// Triangle `(p, q, t)` came from edge `(p, q)`: its two other edges, reversed, join the
    /// FIFO (`(p, t)` last, so most recent).
    fn after_shared(&mut self, p: u32, q: u32, t: u32) {
        self.push_edge(t, q);
        self.push_edge(p, t);
    }

    /// Triangle `(a, b, c)` shared no edge: its three edges, reversed, join the FIFO.
    fn after_unshared(&mut self, a: u32, b: u32, c: u32) {
        self.push_edge(b, a);
        self.push_edge(c, b);
        self.push_edge(a, c);
    }
}

impl ArchivedIndexList {
    /// A triangle-coded list's cumulative frequencies of ops, rotations and vertices and its
    /// words, when its tables are valid and its count is whole triangles.
    pub(super) fn triangle_tables(&self) -> Option<([[u32; crate::coding::SYMBOLS + 1]; KINDS], &[u8])> {
        if !self.len().is_multiple_of(3) {
            return None;
        }
        let b = self.bytes.as_slice();
        let mut tables = [[0u32; crate::coding::SYMBOLS + 1]; KINDS];
        let mut at = 0;
        for table in &mut tables {
            (*table, at) = super::read_table(b, at)?;
        }
        Some((tables, &b[at..]))
    }
}

/// The sequential decoder of a triangle-coded list: its rANS stream (the words after the
/// tables, each value with its kind's table) and [`EdgeState`]. After a corrupt value every
/// corner is `u32::MAX`.
pub(super) struct TriangleDecoder<'a> {
    stream: crate::coding::ReferenceDecoder<crate::coding::LeWords<'a>>,
    tables: [[u32; crate::coding::SYMBOLS + 1]; KINDS],
    state: EdgeState,
    triangle: [u32; 3],
    broken: bool,
}

impl<'a> TriangleDecoder<'a> {
    pub(super) fn new(tables: [[u32; crate::coding::SYMBOLS + 1]; KINDS], words: &'a [u8]) -> Self {
        TriangleDecoder {
            stream: crate::coding::ReferenceDecoder::new(crate::coding::LeWords(words), tables[OP as usize]),
            tables,
            state: EdgeState::default(),
            triangle: [u32::MAX; 3],
            broken: false,
        }
    }

    /// Corner `c` of the current triangle; corner 0 decodes the next triangle.
    pub(super) fn corner(&mut self, c: usize) -> u32 {
        if c == 0 {
            self.triangle = match self.next_triangle() {
                Some(t) => t,
                None => {
                    self.broken = true;
                    [u32::MAX; 3]
                }
            };
        }
        self.triangle[c]
    }

    fn value(&mut self, kind: u8) -> u32 {
        self.stream.value_with(&self.tables[kind as usize])
    }

    /// The next triangle (`None`: a corrupt list).
    fn next_triangle(&mut self) -> Option<[u32; 3]> {
        if self.broken {
            return None;
        }
        let op = self.value(OP);
        if op < NO_EDGE {
            let [p, q] = *self.state.edges[..self.state.edge_len].get(op as usize)?;
            let r = self.value(ROTATION);
            let z = self.value(VERTEX);
            let t = self.state.vertex(z)?;
            self.state.after_shared(p, q, t);
            match r {
                0 => Some([p, q, t]),
                1 => Some([q, t, p]),
                2 => Some([t, p, q]),
                _ => None,
            }
        } else if op == NO_EDGE {
            let mut corners = [0; 3];
            for c in &mut corners {
                let z = self.value(VERTEX);
                *c = self.state.vertex(z)?;
            }
            let [a, b, c] = corners;
            self.state.after_unshared(a, b, c);
            Some(corners)
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec;

    fn archived(list: &IndexList) -> rkyv::util::AlignedVec {
        rkyv::to_bytes::<rkyv::rancor::Error>(list).unwrap()
    }

    /// A `w` x `h` grid of quads, row by row, each quad's two triangles sharing their diagonal
    /// and each quad sharing an edge with the one before (a strip-like order).
    fn grid(w: u32, h: u32) -> Vec<[u32; 3]> {
        let mut triangles = Vec::new();
        for r in 0..h {
            for c in 0..w {
                let (a, b) = (r * (w + 1) + c, r * (w + 1) + c + 1);
                let (d, e) = (a + w + 1, b + w + 1);
                triangles.extend([[a, b, d], [b, e, d]]);
            }
        }
        triangles
    }

    /// A xorshift generator of numbers below `n`.
    fn rng(seed: u64) -> impl FnMut(u64) -> u64 {
        let mut x = seed;
        move |n| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x % n
        }
    }

    /// `triangles` in a random order, each turned by a random rotation.
    fn shuffled(triangles: &[[u32; 3]], seed: u64) -> Vec<[u32; 3]> {
        let mut random = rng(seed);
        let mut t = triangles.to_vec();
        for i in (1..t.len()).rev() {
            t.swap(i, random(i as u64 + 1) as usize);
        }
        t.iter_mut().for_each(|x| x.rotate_left(random(3) as usize));
        t
    }

    /// `triangles` through [`IndexList::triangles`] and back, checked.
    fn round_trip(triangles: &[[u32; 3]]) -> IndexList {
        let list = IndexList::triangles(triangles);
        let bytes = archived(&list);
        let a = rkyv::access::<ArchivedIndexList, rkyv::rancor::Error>(&bytes).unwrap();
        assert!(a.is_well_formed(), "width {}", list.width);
        let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
        assert_eq!(a.iter().collect::<Vec<_>>(), flat, "width {}", list.width);
        assert_eq!(a.iter().len(), flat.len());
        if let Some(&mid) = flat.get(flat.len() / 2) {
            assert_eq!(a.get(flat.len() / 2), mid);
        }
        assert_eq!(a.largest(), flat.iter().copied().max().unwrap_or(0));
        // The triangle codec itself gives them back, chosen or not.
        if let Some(bytes) = triangle_bytes(triangles) {
            let forced = IndexList {
                width: TRIANGLES,
                count: flat.len() as u32,
                bytes,
            };
            let archived = archived(&forced);
            let a = rkyv::access::<ArchivedIndexList, rkyv::rancor::Error>(&archived).unwrap();
            assert!(a.is_well_formed() && a.is_coded());
            assert_eq!(a.iter().collect::<Vec<_>>(), flat);
        }
        list
    }

    #[test]
    fn triangle_coded_lists_give_back_every_triangle_with_its_corner_order() {
        let mut random = rng(0x2545_f491_4f6c_dd1d);
        let big = u32::MAX - 20;
        let lists: Vec<Vec<[u32; 3]>> = vec![
            grid(20, 15),
            shuffled(&grid(20, 15), 7),
            (0..400).map(|_| [0; 3].map(|_| random(50) as u32)).collect(),
            (0..300).map(|_| [0; 3].map(|_| random(1 << 32) as u32)).collect(),
            vec![[3, 3, 3], [3, 3, 3], [3, 4, 3], [4, 3, 3], [0, 0, 1], [1, 0, 0]],
            grid(4, 4).iter().map(|t| t.map(|v| big + v % 20)).collect(),
            vec![[u32::MAX, 0, u32::MAX - 1], [0, u32::MAX, 7], [u32::MAX; 3]],
            vec![[5, 9, 2]],
            vec![],
        ];
        for triangles in &lists {
            round_trip(triangles);
        }
        // Every rotation and both windings of shared edges.
        let rotations: Vec<[u32; 3]> = grid(6, 6)
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                let mut t = t;
                t.rotate_left(i % 3);
                if i % 5 == 0 {
                    t.swap(0, 1);
                }
                t
            })
            .collect();
        round_trip(&rotations);
    }

    #[test]
    fn the_triangle_codec_is_chosen_only_when_smaller() {
        let g = grid(30, 30);
        let list = round_trip(&g);
        assert_eq!(list.width, TRIANGLES);
        let flat: Vec<u32> = g.iter().flatten().copied().collect();
        assert!(list.bytes.len() < IndexList::sequential(&flat).bytes.len());
        // A soup's identity takes no bytes; a single triangle is plain; random triangles code
        // no edges and stay as the other widths pick.
        assert_eq!(round_trip(&[[0, 1, 2], [3, 4, 5]]).width, 0);
        assert_eq!(round_trip(&[[5, 9, 2]]).width, 1);
        let mut random = rng(99);
        let noise: Vec<[u32; 3]> = (0..500).map(|_| [0; 3].map(|_| random(60_000) as u32)).collect();
        let list = round_trip(&noise);
        let flat: Vec<u32> = noise.iter().flatten().copied().collect();
        let other = IndexList::sequential(&flat);
        assert!(list.bytes.len() <= other.bytes.len());
        if list.width == TRIANGLES {
            assert!(list.bytes.len() < other.bytes.len());
        }
    }

    #[test]
    fn a_corrupt_triangle_coded_list_gives_out_of_range_entries_and_never_panics() {
        let triangles = grid(12, 8);
        let list = IndexList::triangles(&triangles);
        assert_eq!(list.width, TRIANGLES);
        let count = list.count as usize;
        let mut random = rng(0xdead_beef);
        for round in 0..4000 {
            let mut broken = list.clone();
            match round % 4 {
                0 => broken.bytes.truncate(random(list.bytes.len() as u64) as usize),
                1 => {
                    let at = random(list.bytes.len() as u64) as usize;
                    broken.bytes[at] ^= 1 << random(8);
                }
                2 => {
                    for _ in 0..1 + random(8) {
                        let at = random(list.bytes.len() as u64) as usize;
                        broken.bytes[at] = random(256) as u8;
                    }
                }
                _ => broken.count = random(3 * count as u64) as u32,
            }
            let bytes = archived(&broken);
            let a = rkyv::access::<ArchivedIndexList, rkyv::rancor::Error>(&bytes).unwrap();
            let entries: Vec<u32> = a.iter().collect();
            assert_eq!(entries.len(), broken.count as usize);
            if !a.is_well_formed() {
                assert!(entries.iter().all(|&v| v == u32::MAX));
            }
            let _ = (a.largest(), a.get(a.len().saturating_sub(1)));
        }
    }

    #[test]
    fn a_strip_ordered_grid_takes_a_few_bits_a_triangle() {
        // The grid's 2,000 triangles: about 2.5 bits each triangle-coded, 10 as a coded list of
        // corners; shuffled and turned, both lose most of what they had.
        let strip = grid(40, 25);
        let flat: Vec<u32> = strip.iter().flatten().copied().collect();
        let (edges, corners) = (round_trip(&strip), IndexList::sequential(&flat));
        assert!(edges.bytes.len() * 8 < 3 * strip.len(), "{} bytes", edges.bytes.len());
        assert!(
            4 * edges.bytes.len() < corners.bytes.len(),
            "{} against {}",
            edges.bytes.len(),
            corners.bytes.len()
        );
        let shuffled = shuffled(&strip, 3);
        assert!(round_trip(&shuffled).bytes.len() > 5 * edges.bytes.len());
    }
}
