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
    /// The candidates of a mesh of `vertex_count` vertices: every earlier vertex sharing an edge.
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

    /// The cheapest candidate per vertex (the later one on a tie); the vertex before for a
    /// vertex with no earlier neighbour, 0 for vertex 0.
    pub fn choose(&self) -> Vec<u32> {
        self.candidates
            .iter()
            .enumerate()
            .map(|(v, candidates)| match v {
                0 => 0,
                _ => candidates
                    .iter()
                    .min_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
                    .map_or(v as u32 - 1, |&(u, _)| u),
            })
            .collect()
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
}
