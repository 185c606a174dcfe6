//! Triangle order for the pack's edge codec (format 13, docs/FORMAT.md "Triangle-coded
//! IndexList"): the codec codes a triangle that shares an edge with one of the last 15 in a few
//! bits, and any other in three vertices. A source's order rarely walks the surface that way (the
//! three.js Horse: 45% of its triangles share no recent edge), so the builder reorders the
//! triangles, as meshoptimizer's vertex-cache optimisation does for gltfpack: a greedy walk that
//! takes next a not yet taken triangle across the most recent edge it can, each triangle turned
//! (its winding kept) so that the shared edge comes first. Nothing a frame shows changes; only
//! the order the triangles are drawn in, and where each starts.

use std::collections::HashMap;

/// Edges the walk remembers, as the codec's FIFO does (`surfpack_formats::compact::EDGES`).
const EDGES: usize = surfpack_formats::compact::EDGES;

/// The walk's order of `triangles`: per place, the source triangle and how far to turn it (its
/// corners start at corner `turn`). Deterministic.
pub fn edge_walk(triangles: &[[u32; 3]]) -> Vec<(usize, usize)> {
    // Directed edge (x, y) -> the triangles with corners x then y, and at which corner.
    let mut by_edge: HashMap<[u32; 2], Vec<(usize, usize)>> = HashMap::with_capacity(3 * triangles.len());
    for (t, c) in triangles.iter().enumerate() {
        for k in 0..3 {
            by_edge.entry([c[k], c[(k + 1) % 3]]).or_default().push((t, k));
        }
    }
    let mut taken = vec![false; triangles.len()];
    let mut order = Vec::with_capacity(triangles.len());
    // The edges a next triangle of the same winding would hold, most recent first.
    let mut recent: Vec<[u32; 2]> = Vec::with_capacity(EDGES + 2);
    // Triangles beside taken ones, for when no recent edge leads anywhere (most recent last).
    let mut beside: Vec<usize> = Vec::new();
    let mut first_free = 0;
    let untaken = |taken: &[bool], e: &[u32; 2]| {
        by_edge
            .get(e)
            .and_then(|ts| ts.iter().find(|(t, _)| !taken[*t]).copied())
    };
    while order.len() < triangles.len() {
        let across = recent.iter().find_map(|e| untaken(&taken, e));
        let (t, turn) = match across {
            Some(found) => found,
            None => {
                while beside.last().is_some_and(|&t| taken[t]) {
                    beside.pop();
                }
                match beside.pop() {
                    Some(t) => (t, 0),
                    None => {
                        while taken[first_free] {
                            first_free += 1;
                        }
                        (first_free, 0)
                    }
                }
            }
        };
        taken[t] = true;
        order.push((t, turn));
        let c = triangles[t];
        let [p, q, x] = [c[turn], c[(turn + 1) % 3], c[(turn + 2) % 3]];
        // The codec's FIFO after this triangle: from a shared edge (p, q) it adds (x, q) and
        // then (p, x); otherwise all three edges reversed.
        let added: &[[u32; 2]] = if across.is_some() {
            &[[p, x], [x, q]]
        } else {
            &[[p, x], [x, q], [q, p]]
        };
        for e in added.iter().rev() {
            recent.insert(0, *e);
        }
        recent.truncate(EDGES);
        for k in 0..3 {
            if let Some(ts) = by_edge.get(&[c[(k + 1) % 3], c[k]]) {
                beside.extend(ts.iter().map(|&(u, _)| u).filter(|&u| !taken[u]));
            }
        }
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_walk_takes_every_triangle_once_and_crosses_shared_edges() {
        // A 10 x 10 grid of quads, its triangles shuffled and turned.
        let w = 11u32;
        let mut triangles = Vec::new();
        for y in 0..10 {
            for x in 0..10 {
                let v = y * w + x;
                triangles.push([v, v + 1, v + w + 1]);
                triangles.push([v, v + w + 1, v + w]);
            }
        }
        let shuffled: Vec<[u32; 3]> = (0..triangles.len())
            .map(|i| {
                let t = triangles[(i * 37) % triangles.len()];
                [t[i % 3], t[(i + 1) % 3], t[(i + 2) % 3]]
            })
            .collect();
        let order = edge_walk(&shuffled);
        let mut seen: Vec<usize> = order.iter().map(|&(t, _)| t).collect();
        seen.sort_unstable();
        assert!(seen.iter().copied().eq(0..shuffled.len()), "each triangle once");
        // Turned triangles keep their winding (a turn of their corners).
        let walked: Vec<[u32; 3]> = order
            .iter()
            .map(|&(t, k)| {
                let c = shuffled[t];
                [c[k], c[(k + 1) % 3], c[(k + 2) % 3]]
            })
            .collect();
        let shares =
            |a: [u32; 3], b: [u32; 3]| (0..3).any(|i| (0..3).any(|j| a[i] == b[(j + 1) % 3] && a[(i + 1) % 3] == b[j]));
        let crossing = walked.windows(2).filter(|w| shares(w[0], w[1])).count();
        assert!(
            crossing * 10 >= 8 * walked.len(),
            "{crossing} of {} cross an edge",
            walked.len()
        );
        let before = shuffled.windows(2).filter(|w| shares(w[0], w[1])).count();
        assert!(before * 10 < walked.len(), "the shuffle crossed {before}");
        // The codec takes the walk in fewer bytes than the shuffle.
        let walked_bytes = surfpack_formats::IndexList::triangles(&walked).bytes.len();
        let shuffled_bytes = surfpack_formats::IndexList::triangles(&shuffled).bytes.len();
        assert!(
            2 * walked_bytes < shuffled_bytes,
            "{walked_bytes} against {shuffled_bytes} bytes"
        );
    }
}
