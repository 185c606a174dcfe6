//! Discrete gradient, area weights and the Laplace-Beltrami operator of a triangle mesh (paper
//! section III-A, eq. 1-3), and the differential coordinates `delta = L x`.
//!
//! Per triangle j the 3x3 block `G_j` maps the values of a function at the three corners to its
//! (constant) gradient on the triangle. Stacking the blocks gives G (3m x n); A repeats each
//! triangle area three times; `L = G^T A G` is the cotangent Laplacian, symmetric positive
//! semi-definite, with positive diagonal.

use faer::sparse::{SparseColMat, Triplet};
use glam::{DMat3, DVec3};

/// Sparse matrices use `usize` indices and `f64` values throughout the geometry code.
pub type SparseMatrix = SparseColMat<usize, f64>;

/// Triangles smaller than this (relative to the squared mean edge length) get a zero gradient
/// block instead of an inverse of a singular matrix.
const DEGENERATE_AREA: f64 = 1e-14;

/// Converts one stored frame to the f64 vectors the solvers use.
pub fn to_dvec3(frame: &[[f32; 3]]) -> Vec<DVec3> {
    frame
        .iter()
        .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        .collect()
}

/// Converts solver output back to a stored frame.
pub fn to_f32_frame(points: &[DVec3]) -> Vec<[f32; 3]> {
    points.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect()
}

/// The per-triangle gradient operators of one mesh geometry.
#[derive(Debug, Clone)]
pub struct TriangleGradients {
    /// `blocks[j] * (f1, f2, f3)` is the gradient of the linear function with corner values f.
    pub blocks: Vec<DMat3>,
    /// Triangle areas (the diagonal of A, once per triangle).
    pub areas: Vec<f64>,
}

/// The matrix whose rows are `p1 - p3`, `p2 - p3` and the unit normal: the frame of eq. 2 and
/// of the per-triangle deformation gradients.
pub fn triangle_frame(p1: DVec3, p2: DVec3, p3: DVec3) -> DMat3 {
    let e1 = p1 - p3;
    let e2 = p2 - p3;
    let n = e1.cross(e2).normalize_or_zero();
    DMat3::from_cols(e1, e2, n).transpose()
}

impl TriangleGradients {
    /// Builds `G_j` (eq. 2) and the area of every triangle.
    pub fn new(positions: &[DVec3], triangles: &[[u32; 3]]) -> Self {
        // Corner values -> differences (f1 - f3, f2 - f3, 0).
        let difference = DMat3::from_cols(DVec3::X, DVec3::Y, DVec3::new(-1.0, -1.0, 0.0));
        let scale = mean_squared_edge(positions, triangles).max(f64::MIN_POSITIVE);
        let mut blocks = Vec::with_capacity(triangles.len());
        let mut areas = Vec::with_capacity(triangles.len());
        for t in triangles {
            let [p1, p2, p3] = t.map(|v| positions[v as usize]);
            let area = 0.5 * (p1 - p3).cross(p2 - p3).length();
            if area <= DEGENERATE_AREA * scale {
                blocks.push(DMat3::ZERO);
                areas.push(0.0);
            } else {
                blocks.push(triangle_frame(p1, p2, p3).inverse() * difference);
                areas.push(area);
            }
        }
        Self { blocks, areas }
    }

    /// The 3x3 matrix whose column c is the gradient of coordinate c on triangle j, for the
    /// given vertex positions (the "triangle gradients" that nonlinear propagation rotates).
    pub fn coordinate_gradients(&self, j: usize, corners: [DVec3; 3]) -> DMat3 {
        // Rows of P are the corner positions.
        let p = DMat3::from_cols(corners[0], corners[1], corners[2]).transpose();
        self.blocks[j] * p
    }

    /// `G^T A g` for a per-triangle gradient field (`g[j]` column c is the gradient of coordinate
    /// c on triangle j): the differential coordinates of the field, n per coordinate.
    pub fn divergence(&self, triangles: &[[u32; 3]], g: &[DMat3], vertex_count: usize) -> Vec<DVec3> {
        let mut delta = vec![DVec3::ZERO; vertex_count];
        for (j, t) in triangles.iter().enumerate() {
            // Row a of (A G_j^T g_j) goes to corner a.
            let local = (self.blocks[j].transpose() * g[j]).transpose() * self.areas[j];
            for (a, &v) in t.iter().enumerate() {
                delta[v as usize] += local.col(a);
            }
        }
        delta
    }

    /// G as a sparse 3m x n matrix (eq. 3), row `3j + r` is gradient component r of triangle j.
    pub fn gradient_matrix(&self, triangles: &[[u32; 3]], vertex_count: usize) -> SparseMatrix {
        let mut entries = Vec::with_capacity(9 * triangles.len());
        for (j, t) in triangles.iter().enumerate() {
            for (a, &v) in t.iter().enumerate() {
                let col = self.blocks[j].col(a);
                for r in 0..3 {
                    entries.push(Triplet::new(3 * j + r, v as usize, col[r]));
                }
            }
        }
        SparseMatrix::try_new_from_triplets(3 * triangles.len(), vertex_count, &entries)
            .expect("gradient triplets are in range")
    }

    /// A as a sparse 3m x 3m diagonal matrix.
    pub fn area_matrix(&self) -> SparseMatrix {
        let entries: Vec<_> = (0..3 * self.areas.len())
            .map(|i| Triplet::new(i, i, self.areas[i / 3]))
            .collect();
        SparseMatrix::try_new_from_triplets(entries.len(), entries.len(), &entries).expect("diagonal in range")
    }

    /// `L = G^T A G`, assembled triangle by triangle (`A_j G_j^T G_j` scattered to the corners).
    /// The sparsity pattern depends only on the topology, so every frame of a character gives
    /// the same pattern and symbolic factorisations can be shared.
    pub fn laplacian(&self, triangles: &[[u32; 3]], vertex_count: usize) -> SparseMatrix {
        LaplacianPattern::new(triangles, vertex_count).assemble(self)
    }

    /// The local stiffness `A_j G_j^T G_j` of triangle j (3x3 over its corners).
    pub fn stiffness(&self, j: usize) -> DMat3 {
        self.blocks[j].transpose() * self.blocks[j] * self.areas[j]
    }
}

/// The sparsity pattern of the Laplacian of one topology, with the slot of every triangle
/// corner pair, so that assembling a frame's L is a scatter without sorting.
#[derive(Debug, Clone)]
pub struct LaplacianPattern {
    symbolic: faer::sparse::SymbolicSparseColMat<usize>,
    /// Per triangle, the value index of corner pair (a, b) at `3 * b + a`.
    slots: Vec<[usize; 9]>,
}

impl LaplacianPattern {
    /// Analyses the topology (every edge and every vertex of a triangle gets a slot).
    pub fn new(triangles: &[[u32; 3]], vertex_count: usize) -> Self {
        let mut entries = Vec::with_capacity(9 * triangles.len());
        for t in triangles {
            for &va in t {
                for &vb in t {
                    entries.push(Triplet::new(va as usize, vb as usize, 0.0));
                }
            }
        }
        let matrix = SparseMatrix::try_new_from_triplets(vertex_count, vertex_count, &entries)
            .expect("laplacian triplets in range");
        let symbolic = matrix.symbolic().to_owned().expect("pattern copy");
        let col_ptr = symbolic.col_ptr();
        let row_idx = symbolic.row_idx();
        let slot = |row: usize, col: usize| {
            let range = col_ptr[col]..col_ptr[col + 1];
            range.start + row_idx[range].binary_search(&row).expect("entry in pattern")
        };
        let slots = triangles
            .iter()
            .map(|t| {
                let mut s = [0; 9];
                for (a, &va) in t.iter().enumerate() {
                    for (b, &vb) in t.iter().enumerate() {
                        s[3 * b + a] = slot(va as usize, vb as usize);
                    }
                }
                s
            })
            .collect();
        Self { symbolic, slots }
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.symbolic.nrows()
    }

    /// `L = G^T A G` of one geometry of this topology.
    pub fn assemble(&self, gradients: &TriangleGradients) -> SparseMatrix {
        let mut values = vec![0.0; self.symbolic.row_idx().len()];
        for (j, slots) in self.slots.iter().enumerate() {
            let local = gradients.stiffness(j).to_cols_array();
            for (slot, value) in slots.iter().zip(local) {
                values[*slot] += value;
            }
        }
        SparseMatrix::new(self.symbolic.clone(), values)
    }
}

fn mean_squared_edge(positions: &[DVec3], triangles: &[[u32; 3]]) -> f64 {
    if triangles.is_empty() {
        return 0.0;
    }
    let sum: f64 = triangles
        .iter()
        .map(|t| positions[t[0] as usize].distance_squared(positions[t[1] as usize]))
        .sum();
    sum / triangles.len() as f64
}

/// The Laplace-Beltrami operator `L = G^T A G` of a mesh geometry.
pub fn laplacian(positions: &[DVec3], triangles: &[[u32; 3]]) -> SparseMatrix {
    TriangleGradients::new(positions, triangles).laplacian(triangles, positions.len())
}

/// The classic cotangent Laplacian, `-1/2 (cot a + cot b)` off the diagonal and minus the row
/// sum on it. Only used to check [`laplacian`]; the two must agree.
pub fn cotangent_laplacian(positions: &[DVec3], triangles: &[[u32; 3]]) -> SparseMatrix {
    let mut entries = Vec::with_capacity(12 * triangles.len());
    for t in triangles {
        for k in 0..3 {
            // The angle at corner k is opposite the edge (i, j).
            let (i, j, o) = (t[(k + 1) % 3] as usize, t[(k + 2) % 3] as usize, t[k] as usize);
            let u = positions[i] - positions[o];
            let v = positions[j] - positions[o];
            let cross = u.cross(v).length();
            if cross <= 0.0 {
                continue;
            }
            let w = 0.5 * u.dot(v) / cross;
            entries.push(Triplet::new(i, j, -w));
            entries.push(Triplet::new(j, i, -w));
            entries.push(Triplet::new(i, i, w));
            entries.push(Triplet::new(j, j, w));
        }
    }
    SparseMatrix::try_new_from_triplets(positions.len(), positions.len(), &entries)
        .expect("cotangent triplets in range")
}

/// Differential coordinates `delta = L x` (one row per vertex, x/y/z at once).
pub fn differential_coordinates(laplacian: &SparseMatrix, positions: &[DVec3]) -> Vec<DVec3> {
    let mut delta = vec![DVec3::ZERO; positions.len()];
    for (col, &p) in positions.iter().enumerate().take(laplacian.ncols()) {
        for (row, value) in laplacian.row_idx_of_col(col).zip(laplacian.val_of_col(col)) {
            delta[row] += p * *value;
        }
    }
    delta
}

/// `L v` for a column of scalars.
pub fn apply(laplacian: &SparseMatrix, values: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; values.len()];
    apply_to(laplacian, values, &mut out);
    out
}

/// [`apply`] into `out` (overwritten), without allocating.
pub fn apply_to(laplacian: &SparseMatrix, values: &[f64], out: &mut [f64]) {
    out.fill(0.0);
    for (col, &x) in values.iter().enumerate() {
        for (row, value) in laplacian.row_idx_of_col(col).zip(laplacian.val_of_col(col)) {
            out[row] += value * x;
        }
    }
}

/// Sorted, distinct one-ring neighbours of every vertex.
pub fn vertex_neighbours(vertex_count: usize, triangles: &[[u32; 3]]) -> Vec<Vec<u32>> {
    let mut ring: Vec<Vec<u32>> = vec![Vec::new(); vertex_count];
    for t in triangles {
        for e in 0..3 {
            ring[t[e] as usize].push(t[(e + 1) % 3]);
            ring[t[e] as usize].push(t[(e + 2) % 3]);
        }
    }
    for r in &mut ring {
        r.sort_unstable();
        r.dedup();
    }
    ring
}
