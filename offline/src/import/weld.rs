//! Position welding: vertices that sit at the same place in every frame become one vertex.
//!
//! Real files split vertices at UV seams or are plain triangle soup (three vertices per
//! triangle), so neighbouring triangles do not share vertices and every surface algorithm
//! (Laplacian, gradients, normals) sees a cloud of loose triangles. Welding restores the
//! connectivity for the algorithms, while [`Character::render`] keeps the file's own vertices
//! (with their texture coordinates and colours) mapped to the welded ones, so exports give the
//! file's layout and attributes back exactly.
//!
//! Two vertices weld only when they are within the tolerance in *every* frame of every
//! sequence, so vertices that coincide at rest but move apart (lips, eyelids) stay separate.

use crate::character::Character;
use std::collections::HashMap;

/// What welding did.
#[derive(Debug, Clone, PartialEq)]
pub struct WeldReport {
    pub vertices_before: usize,
    pub vertices_after: usize,
    /// Triangles dropped because two of their corners welded together.
    pub degenerate_triangles_dropped: usize,
}

/// The default tolerance: 1e-5 of the diagonal of the first frame's bounding box.
pub fn default_tolerance(character: &Character) -> f32 {
    let Some(frame) = character.sequences.first().and_then(|s| s.frames.first()) else {
        return 0.0;
    };
    let mut min = [f32::INFINITY; 3];
    let mut max = [f32::NEG_INFINITY; 3];
    for p in frame {
        for a in 0..3 {
            min[a] = min[a].min(p[a]);
            max[a] = max[a].max(p[a]);
        }
    }
    let diag = (0..3).map(|a| (max[a] - min[a]).powi(2)).sum::<f32>().sqrt();
    if diag.is_finite() {
        diag * 1e-5
    } else {
        0.0
    }
}

/// Welds `character` in place with `tolerance` (a distance in the character's units).
///
/// The first vertex of each group (in index order) represents it. The render layout (created
/// with one render vertex per original vertex when there is none) maps every render vertex to
/// its new vertex, and drops the render triangles of dropped degenerate triangles.
pub fn weld(character: &mut Character, tolerance: f32) -> WeldReport {
    let n = character.vertex_count;
    let frames: Vec<&Vec<[f32; 3]>> = character.sequences.iter().flat_map(|s| s.frames.iter()).collect();
    let before = WeldReport {
        vertices_before: n,
        vertices_after: n,
        degenerate_triangles_dropped: 0,
    };
    let Some(rest) = frames.first() else { return before };

    // Candidates come from a grid over the first frame; each is confirmed over all frames.
    let cell = if tolerance > 0.0 { tolerance * 2.0 } else { 1.0 };
    let key = |p: [f32; 3]| -> [i64; 3] {
        if tolerance > 0.0 {
            p.map(|c| (c / cell).floor() as i64)
        } else {
            // Exact welding: bit patterns (with -0 folded into +0).
            p.map(|c| (c + 0.0).to_bits() as i64)
        }
    };
    let tol2 = tolerance * tolerance;
    let coincide_everywhere = |a: usize, b: usize| {
        frames.iter().all(|f| {
            let d: f32 = (0..3).map(|k| (f[a][k] - f[b][k]).powi(2)).sum();
            d <= tol2
        })
    };
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    let mut new_index = vec![u32::MAX; n];
    let mut representatives: Vec<usize> = Vec::new();
    for v in 0..n {
        let k = key(rest[v]);
        let mut found = None;
        let span = if tolerance > 0.0 { 1 } else { 0 };
        'search: for dx in -span..=span {
            for dy in -span..=span {
                for dz in -span..=span {
                    if let Some(list) = grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        if let Some(&r) = list.iter().find(|&&r| coincide_everywhere(r, v)) {
                            found = Some(r);
                            break 'search;
                        }
                    }
                }
            }
        }
        match found {
            Some(r) => new_index[v] = new_index[r],
            None => {
                new_index[v] = representatives.len() as u32;
                representatives.push(v);
                grid.entry(k).or_default().push(v);
            }
        }
    }

    let before_triangles = character.triangles.len();
    let mut render = character.render_or_identity();
    let welded: Vec<[u32; 3]> = character
        .triangles
        .iter()
        .map(|t| t.map(|v| new_index[v as usize]))
        .collect();
    let keep: Vec<bool> = welded
        .iter()
        .map(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect();
    character.triangles = welded
        .into_iter()
        .zip(&keep)
        .filter(|(_, &k)| k)
        .map(|(t, _)| t)
        .collect();
    render.triangles = render
        .triangles
        .into_iter()
        .zip(&keep)
        .filter(|(_, &k)| k)
        .map(|(t, _)| t)
        .collect();
    for p in &mut render.position {
        *p = new_index[*p as usize];
    }
    character.render = Some(render);
    for seq in &mut character.sequences {
        for frame in &mut seq.frames {
            *frame = representatives.iter().map(|&r| frame[r]).collect();
        }
    }
    // A representative's skinning stands for its group: they coincide in every frame.
    if let Some(skin) = &mut character.skinning {
        skin.bind = representatives.iter().map(|&r| skin.bind[r]).collect();
        skin.influences = representatives.iter().map(|&r| skin.influences[r].clone()).collect();
    }
    character.vertex_count = representatives.len();
    WeldReport {
        vertices_before: n,
        vertices_after: representatives.len(),
        degenerate_triangles_dropped: before_triangles - character.triangles.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::character::Sequence;

    /// Two triangles of a quad as soup (6 vertices), in two frames.
    fn soup(second_frame_offset: f32) -> Character {
        let quad = |dz: f32| {
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 0.0, 0.0],
                [1.0, 1.0, dz],
                [0.0, 1.0, 0.0],
            ]
        };
        Character {
            skinning: None,
            name: "soup".into(),
            vertex_count: 6,
            triangles: vec![[0, 1, 2], [3, 4, 5]],
            render: None,
            sequences: vec![Sequence {
                joints: None,
                name: "s".into(),
                fps: 30.0,
                looping: false,
                frames: vec![quad(0.0), quad(second_frame_offset)],
                root_motion: None,
            }],
        }
    }

    #[test]
    fn welds_soup_and_keeps_the_map() {
        let mut c = soup(0.0);
        let r = weld(&mut c, 1e-6);
        assert_eq!(r.vertices_after, 4);
        assert_eq!(c.vertex_count, 4);
        assert_eq!(c.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        let render = c.render.as_ref().unwrap();
        assert_eq!(render.position, vec![0, 1, 2, 0, 2, 3]);
        assert_eq!(render.triangles, vec![[0, 1, 2], [3, 4, 5]], "the file's corners stay");
        let original = soup(0.0);
        for (s, &w) in render.position.iter().enumerate() {
            assert_eq!(c.sequences[0].frames[1][w as usize], original.sequences[0].frames[1][s]);
        }
    }

    #[test]
    fn uvs_and_colours_survive_welding_per_corner() {
        let mut c = soup(0.0);
        let uvs: Vec<[f32; 2]> = (0..6).map(|i| [i as f32 / 8.0, 1.0 - i as f32 / 8.0]).collect();
        let colors: Vec<[f32; 4]> = (0..6).map(|i| [i as f32 / 6.0, 0.5, 0.25, 1.0]).collect();
        let mut layout = crate::character::identity_layout(6, &c.triangles);
        layout.uvs = Some(uvs.clone());
        layout.colors = Some(colors.clone());
        c.render = Some(layout);
        weld(&mut c, 1e-6);
        let render = c.render.as_ref().unwrap();
        for (t, rt) in c.triangles.iter().zip(&render.triangles) {
            for k in 0..3 {
                assert_eq!(render.position[rt[k] as usize], t[k]);
            }
        }
        // Vertex 3 welded into 0 but keeps its own attributes on its corner.
        assert_eq!(render.uvs.as_ref().unwrap(), &uvs);
        assert_eq!(render.colors.as_ref().unwrap(), &colors);
        assert_eq!(render.triangles[1], [3, 4, 5]);
    }

    #[test]
    fn vertices_that_separate_in_a_later_frame_stay_apart() {
        let mut c = soup(0.5);
        let r = weld(&mut c, 1e-6);
        assert_eq!(r.vertices_after, 5, "vertex 4 moves away from vertex 2 in frame 1");
    }

    #[test]
    fn exact_welding_with_zero_tolerance() {
        let mut c = soup(0.0);
        c.sequences[0].frames[0][3] = [1e-7, 0.0, 0.0];
        c.sequences[0].frames[1][3] = [1e-7, 0.0, 0.0];
        assert_eq!(weld(&mut c.clone(), 0.0).vertices_after, 5);
        assert_eq!(weld(&mut c, 1e-6).vertices_after, 4);
    }
}
