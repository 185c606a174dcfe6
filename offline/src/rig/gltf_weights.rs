//! Skinning weights given with the skeleton (a glTF skin's, `weights = "gltf"`), carried onto the
//! reference mesh by position.
//!
//! The reference is welded and may list its vertices in another order than the file, whose UV
//! and normal seams split vertices; so each reference vertex takes the influences of a skin-mesh
//! vertex at its position (within [`MATCH_TOLERANCE`] of the reference's bounding-box diagonal,
//! found through a hash grid of that cell size). A reference vertex with none is an error: the
//! reference is then not the skin's bind-pose mesh.

use super::weights::{SkinWeights, MAX_INFLUENCES};
use super::RigError;
use glam::DVec3;
use std::collections::HashMap;

/// How far (in units of the reference's bounding-box diagonal) a reference vertex may lie from
/// the skin-mesh vertex whose weights it takes: float round-off of the same mesh written through
/// different files (f32 glTF, OBJ text), not a different mesh.
pub const MATCH_TOLERANCE: f64 = 1e-5;

/// Most distinct skin-mesh vertices one matching cell (a cube of the tolerance's side) may hold:
/// a real mesh has one or two there; a file with thousands would make matching quadratic.
pub const MAX_PER_CELL: usize = 64;

/// Largest cell coordinate (cells of the tolerance's side from the reference's corner).
const CELL_LIMIT: f64 = (1u64 << 40) as f64;

/// The weights of the skin mesh (`positions`, per vertex `(joint, weight)` influences) on every
/// vertex of `reference`: the heaviest [`MAX_INFLUENCES`] of the matched skin vertex, renormalised
/// (non-positive and non-finite weights dropped, a joint listed twice summed).
pub fn weights_by_position(
    reference: &[DVec3],
    positions: &[DVec3],
    influences: &[Vec<(u32, f64)>],
) -> Result<SkinWeights, RigError> {
    if influences.len() != positions.len() {
        return Err(RigError::WeightCount {
            expected: positions.len(),
            found: influences.len(),
        });
    }
    let (lo, hi) = reference
        .iter()
        .fold((DVec3::MAX, DVec3::MIN), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let diagonal = if reference.is_empty() { 0.0 } else { (hi - lo).length() };
    let tolerance = (MATCH_TOLERANCE * diagonal).max(1e-12);
    // Cells counted from the reference's corner and clamped, so a skin vertex however far away
    // (or not finite) gets a cell whose neighbours can still be named without overflow.
    let cell = |p: DVec3| {
        let c = ((p - lo) / tolerance)
            .floor()
            .clamp(DVec3::splat(-CELL_LIMIT), DVec3::splat(CELL_LIMIT));
        (c.x as i64, c.y as i64, c.z as i64)
    };
    let mut grid: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::with_capacity(positions.len());
    for (i, &p) in positions.iter().enumerate() {
        let list = grid.entry(cell(p)).or_default();
        // A vertex at exactly the place of an earlier one (a seam) could never be chosen: ties
        // go to the lower index.
        if list.iter().any(|&j| positions[j as usize] == p) {
            continue;
        }
        if list.len() >= MAX_PER_CELL {
            return Err(RigError::CrowdedSkinMesh {
                position: p,
                limit: MAX_PER_CELL,
                tolerance,
            });
        }
        list.push(i as u32);
    }
    let mut out = Vec::with_capacity(reference.len());
    for (v, &p) in reference.iter().enumerate() {
        let (cx, cy, cz) = cell(p);
        let mut best: Option<(f64, u32)> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    for &i in grid.get(&(cx + dx, cy + dy, cz + dz)).into_iter().flatten() {
                        let d = positions[i as usize].distance(p);
                        if d <= tolerance && best.is_none_or(|(bd, bi)| d < bd || (d == bd && i < bi)) {
                            best = Some((d, i));
                        }
                    }
                }
            }
        }
        let Some((_, found)) = best else {
            let nearest = positions.iter().map(|q| q.distance(p)).fold(f64::INFINITY, f64::min);
            return Err(RigError::NotSkinMesh {
                vertex: v,
                position: p,
                nearest,
                tolerance,
            });
        };
        out.push(top_influences(&influences[found as usize]).ok_or(RigError::NoWeight { vertex: found as usize })?);
    }
    Ok(SkinWeights { influences: out })
}

/// The heaviest [`MAX_INFLUENCES`] positive weights, summing to one, heaviest first (ties by
/// joint index); `None` without any positive weight.
fn top_influences(list: &[(u32, f64)]) -> Option<[(u32, f64); MAX_INFLUENCES]> {
    let mut merged: Vec<(u32, f64)> = Vec::with_capacity(list.len());
    for &(j, w) in list {
        if !(w.is_finite() && w > 0.0) {
            continue;
        }
        match merged.iter_mut().find(|e| e.0 == j) {
            Some(e) => e.1 += w,
            None => merged.push((j, w)),
        }
    }
    merged.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    merged.truncate(MAX_INFLUENCES);
    let sum: f64 = merged.iter().map(|e| e.1).sum();
    if merged.is_empty() || sum <= 0.0 {
        return None;
    }
    let mut out = [(0u32, 0.0f64); MAX_INFLUENCES];
    for (o, e) in out.iter_mut().zip(&merged) {
        *o = (e.0, e.1 / sum);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reordered_and_split_vertices_find_their_weights() {
        // The skin mesh: a unit square's corners, corner 1 split in two (a seam) with the same
        // weights; the reference lists them in another order, slightly off (round-off).
        let skin = [DVec3::ZERO, DVec3::X, DVec3::X, DVec3::Y, DVec3::new(1.0, 1.0, 0.0)];
        let influences = vec![
            vec![(0, 1.0)],
            vec![(1, 0.3), (0, 0.3), (2, 0.0), (1, 0.2)],
            vec![(1, 0.3), (0, 0.3), (1, 0.2)],
            vec![(2, 2.0)],
            vec![(0, 0.1), (1, 0.2), (2, 0.3), (3, 0.4), (4, 0.5)],
        ];
        let reference = [DVec3::new(1.0, 1.0, 1e-7), DVec3::X, DVec3::Y, DVec3::ZERO];
        let w = weights_by_position(&reference, &skin, &influences).unwrap();
        // Five influences: the heaviest four, renormalised (0.5 + 0.4 + 0.3 + 0.2 = 1.4).
        assert_eq!(w.influences[0][0].0, 4);
        assert!((w.influences[0][0].1 - 0.5 / 1.4).abs() < 1e-12);
        assert_eq!(w.influences[0][3].0, 1);
        // A joint listed twice is summed: joint 1 has 0.5 of 0.8.
        assert_eq!((w.influences[1][0].0, w.influences[1][1].0), (1, 0));
        assert!((w.influences[1][0].1 - 0.625).abs() < 1e-12 && (w.influences[1][1].1 - 0.375).abs() < 1e-12);
        assert_eq!(w.influences[2][0], (2, 1.0));
        assert_eq!(w.influences[3][0], (0, 1.0));
        // A vertex the skin mesh does not have.
        let e = weights_by_position(&[DVec3::ZERO, DVec3::splat(0.5)], &skin, &influences).unwrap_err();
        assert!(
            matches!(e, RigError::NotSkinMesh { vertex: 1, nearest, .. } if (nearest - 0.75f64.sqrt()).abs() < 1e-12),
            "{e}"
        );
        assert!(e.to_string().contains("bind-pose mesh"), "{e}");
        // Vertices far outside the reference (or not finite) are simply not matched (the fuzzer
        // found `i64::MAX + 1` here), and a mesh crowded into one spot is refused by name.
        let far = [
            DVec3::ZERO,
            DVec3::splat(1e300),
            DVec3::splat(f64::NAN),
            DVec3::splat(-1e300),
        ];
        let one = vec![vec![(0, 1.0)]; far.len()];
        let w = weights_by_position(&[DVec3::ZERO, DVec3::splat(1e-300)], &far, &one).unwrap();
        assert_eq!(w.influences.len(), 2);
        let crowd: Vec<DVec3> = (0..200).map(|k| DVec3::new(k as f64 * 1e-9, 0.0, 0.0)).collect();
        let e = weights_by_position(&[DVec3::ZERO, DVec3::X], &crowd, &vec![vec![(0, 1.0)]; 200]).unwrap_err();
        assert!(matches!(e, RigError::CrowdedSkinMesh { .. }), "{e}");
    }
}
