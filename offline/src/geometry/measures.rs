//! Measures for editing results (as the paper reports them in section VI): vertex error against a reference in units
//! of the bounding-box diagonal, relative edge-length change, enclosed volume.

use glam::DVec3;

/// Length of the bounding-box diagonal.
pub fn bbox_diagonal(points: &[DVec3]) -> f64 {
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for p in points {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    if points.is_empty() {
        0.0
    } else {
        (hi - lo).length()
    }
}

/// Vertex distances between two meshes: (max, rms), divided by the reference's bbox diagonal.
pub fn vertex_error(result: &[DVec3], reference: &[DVec3]) -> (f64, f64) {
    let diag = bbox_diagonal(reference).max(f64::MIN_POSITIVE);
    let mut max: f64 = 0.0;
    let mut sum = 0.0;
    for (a, b) in result.iter().zip(reference) {
        let d = a.distance(*b);
        max = max.max(d);
        sum += d * d;
    }
    (max / diag, (sum / reference.len().max(1) as f64).sqrt() / diag)
}

/// Relative change of every edge length from `original` to `edited`: (mean, max) of
/// `| |e'| / |e| - 1 |` over the undirected edges.
pub fn edge_length_change(original: &[DVec3], edited: &[DVec3], triangles: &[[u32; 3]]) -> (f64, f64) {
    let mut edges: Vec<(u32, u32)> = triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]))))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let mut sum = 0.0;
    let mut max: f64 = 0.0;
    let mut count = 0usize;
    for (a, b) in edges {
        let rest = original[a as usize].distance(original[b as usize]);
        if rest <= 0.0 {
            continue;
        }
        let change = (edited[a as usize].distance(edited[b as usize]) / rest - 1.0).abs();
        sum += change;
        max = max.max(change);
        count += 1;
    }
    (sum / count.max(1) as f64, max)
}

/// Signed enclosed volume of a closed mesh (positive for outward-facing triangles).
pub fn volume(points: &[DVec3], triangles: &[[u32; 3]]) -> f64 {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| points[v as usize]);
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

/// Relative volume change `|V'/V - 1|`.
pub fn volume_change(original: &[DVec3], edited: &[DVec3], triangles: &[[u32; 3]]) -> f64 {
    (volume(edited, triangles) / volume(original, triangles) - 1.0).abs()
}
