//! Vertex parents (format 10): for each vertex, the earlier mesh neighbour its values are
//! predicted from, shared by the displacement modes and the predictive clips with
//! [`surfpack_formats::coding::FLAG_PARENTS`] (`PackContents::vertex_parents`). Predicting from a
//! neighbour instead of the vertex before is what a mesh codec's spanning tree does (a
//! parallelogram would predict better, but needs the triangles at decode time).
//!
//! The choice is greedy per vertex: among its earlier neighbours, the one whose values predict
//! its own in the fewest bits over every field given ([`ParentCosts::add`]), the sum of
//! `log2(1 + |residual|)` standing in for the coded bits.

/// The cost of each candidate parent of each vertex, summed over the fields added so far.
#[derive(Debug, Clone, PartialEq)]
pub struct ParentCosts {
    /// Per vertex, its earlier neighbours and their costs.
    candidates: Vec<Vec<(u32, f64)>>,
}

impl ParentCosts {
    /// The candidates of a mesh of `vertex_count` vertices: every earlier vertex sharing an edge,
    /// and the vertex before (always within a byte's reach, see [`choose`](Self::choose)).
    pub fn new(vertex_count: usize, triangles: &[[u32; 3]]) -> ParentCosts {
        let mut earlier: Vec<Vec<u32>> = vec![Vec::new(); vertex_count];
        for t in triangles {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                let (lo, hi) = (a.min(b), a.max(b));
                if lo != hi && (hi as usize) < vertex_count {
                    earlier[hi as usize].push(lo);
                }
            }
        }
        for (v, e) in earlier.iter_mut().enumerate().skip(1) {
            e.push(v as u32 - 1);
        }
        let candidates = earlier
            .into_iter()
            .map(|mut e| {
                e.sort_unstable();
                e.dedup();
                e.into_iter().map(|u| (u, 0.0)).collect()
            })
            .collect();
        ParentCosts { candidates }
    }

    /// Adds what predicting `field` (`3 * vertex_count` values, xyz interleaved) from each
    /// candidate would cost.
    pub fn add(&mut self, field: &[i32]) {
        for (v, candidates) in self.candidates.iter_mut().enumerate() {
            let Some(own) = field.get(3 * v..3 * v + 3) else { return };
            for (u, cost) in candidates.iter_mut() {
                let theirs = &field[3 * *u as usize..3 * *u as usize + 3];
                *cost += (0..3)
                    .map(|a| ((own[a] as f64 - theirs[a] as f64).abs() + 1.0).log2())
                    .sum::<f64>();
            }
        }
    }

    /// The cheapest candidate per vertex (the later one on a tie), 0 for vertex 0. The pack stores how far back each
    /// parent is in the fewest bytes that hold the farthest
    /// ([`surfpack_formats::compact::ParentDeltas`]): where keeping every parent within 255 (or
    /// 65,535) back costs fewer estimated bits than the byte per vertex it saves, parents
    /// farther back give way to the cheapest within reach.
    pub fn choose(&self) -> Vec<u32> {
        let (mut parents, mut cost) = self.choose_within(usize::MAX);
        for reach in [65_535, 255] {
            let farthest = parents
                .iter()
                .enumerate()
                .map(|(v, &p)| v - p as usize)
                .max()
                .unwrap_or(0);
            if farthest <= reach {
                continue;
            }
            let (near, near_cost) = self.choose_within(reach);
            // One byte less per vertex (8 bits) against the costs' estimated bits.
            if near_cost - cost < 8.0 * parents.len() as f64 {
                (parents, cost) = (near, near_cost);
            }
        }
        parents
    }

    /// [`choose`](Self::choose) among the candidates at most `reach` (at least 1) back, and the
    /// chosen candidates' summed cost.
    fn choose_within(&self, reach: usize) -> (Vec<u32>, f64) {
        let mut total = 0.0;
        let parents = self
            .candidates
            .iter()
            .enumerate()
            .map(|(v, candidates)| {
                if v == 0 {
                    return 0;
                }
                let near = candidates.iter().filter(|(u, _)| v - *u as usize <= reach);
                let (u, c) = near
                    .min_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
                    .map_or((v as u32 - 1, 0.0), |&(u, c)| (u, c));
                total += c;
                u
            })
            .collect();
        (parents, total)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_parent_is_the_earlier_neighbour_that_predicts_best() {
        // A fan around vertex 3: its earlier neighbours are 0, 1 and 2; vertex 1's field is
        // closest to vertex 3's.
        let triangles = [[0, 1, 3], [1, 2, 3], [2, 0, 3], [4, 5, 6]];
        let mut costs = ParentCosts::new(7, &triangles);
        let field = [0, 0, 0, 10, 10, 10, 50, 50, 50, 11, 9, 10, 0, 0, 0, 1, 1, 1, 2, 2, 2];
        costs.add(&field);
        let parents = costs.choose();
        assert_eq!(parents[0], 0);
        assert_eq!(parents[3], 1);
        // Vertex 4 has no earlier neighbour: the vertex before.
        assert_eq!(parents[4], 3);
        assert!(parents.iter().enumerate().skip(1).all(|(v, &p)| (p as usize) < v));
    }

    #[test]
    fn parents_stay_within_a_byte_unless_a_far_one_saves_more_than_the_bytes() {
        // A strip 0-1-2-...-299, and vertex 299 also a neighbour of vertex 0, 299 back, which
        // predicts it exactly.
        let n = 300;
        let mut triangles: Vec<[u32; 3]> = (0..n as u32 - 2).map(|v| [v, v + 1, v + 2]).collect();
        triangles.push([0, 1, n as u32 - 1]);
        let mut field: Vec<i32> = (0..3 * n as i32).collect();
        field[3 * (n - 1)..].copy_from_slice(&[0, 1, 2]);
        let far = |fields: usize| {
            let mut costs = ParentCosts::new(n, &triangles);
            (0..fields).for_each(|_| costs.add(&field));
            costs.choose()[n - 1]
        };
        // One field: the far parent saves about 30 bits, the second byte costs 8 a vertex (297
        // or 298, whichever predicts best, is within a byte).
        assert!(n as u32 - 1 - far(1) <= 255, "parent {}", far(1));
        // Enough fields that the far parent saves more than 300 bytes.
        assert_eq!(far(200), 0);
    }
}
