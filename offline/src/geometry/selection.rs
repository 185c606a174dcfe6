//! Vertex selections for edits: lists of shapes (vertex index lists, spheres, boxes) evaluated
//! on one frame's positions, in the clip's coordinates.
//!
//! In a manifest a selection reads
//! `[{ vertices = [120, 121] }, { sphere = { center = [0, 1, 0], radius = 0.1 } }, { box = { min = [..], max = [..] } }]`.

use serde::Deserialize;

/// One shape of a selection.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum Shape {
    /// Explicit vertex indices.
    Vertices(Vec<u32>),
    /// Every vertex within `radius` of `center`.
    Sphere { center: [f32; 3], radius: f32 },
    /// Every vertex inside the axis-aligned box.
    Box { min: [f32; 3], max: [f32; 3] },
}

/// A selection that names no vertex or an index beyond the mesh, reported with the edit's name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SelectionError {
    #[error("edit '{edit}': {what} selection is empty (no shape matched a vertex)")]
    Empty { edit: String, what: String },
    #[error("edit '{edit}': {what} selection names vertex {vertex}, the mesh has {vertex_count} vertices")]
    OutOfRange {
        edit: String,
        what: String,
        vertex: u32,
        vertex_count: usize,
    },
    #[error("edit '{edit}': {what} selection has an invalid shape: {reason}")]
    InvalidShape { edit: String, what: String, reason: String },
}

/// `count` of the `candidates` (vertex indices into `points`) spread evenly over the surface by
/// farthest-point sampling: first the candidate nearest `start`, then always the one farthest
/// from those taken. Sorted; all candidates when there are no more than `count`. Deterministic.
pub fn farthest_points(points: &[glam::DVec3], candidates: &[usize], count: usize, start: glam::DVec3) -> Vec<usize> {
    let count = count.min(candidates.len());
    if count == 0 {
        return Vec::new();
    }
    let p = |i: usize| points[candidates[i]];
    let first = (0..candidates.len())
        .min_by(|&a, &b| p(a).distance(start).total_cmp(&p(b).distance(start)))
        .unwrap_or(0);
    let mut nearest: Vec<f64> = (0..candidates.len()).map(|i| p(i).distance(p(first))).collect();
    let mut chosen = vec![candidates[first]];
    while chosen.len() < count {
        let next = (0..candidates.len())
            .max_by(|&a, &b| nearest[a].total_cmp(&nearest[b]).then(b.cmp(&a)))
            .unwrap_or(0);
        chosen.push(candidates[next]);
        for (i, d) in nearest.iter_mut().enumerate() {
            *d = d.min(p(i).distance(p(next)));
        }
    }
    chosen.sort_unstable();
    chosen
}

/// The sorted, de-duplicated vertices the shapes select on `positions`. `edit` and `what`
/// (e.g. "fixed", "handle") name the selection in errors.
pub fn select(shapes: &[Shape], positions: &[[f32; 3]], edit: &str, what: &str) -> Result<Vec<usize>, SelectionError> {
    let invalid = |reason: String| SelectionError::InvalidShape {
        edit: edit.into(),
        what: what.into(),
        reason,
    };
    let mut chosen = vec![false; positions.len()];
    for shape in shapes {
        match shape {
            Shape::Vertices(list) => {
                for &v in list {
                    if v as usize >= positions.len() {
                        return Err(SelectionError::OutOfRange {
                            edit: edit.into(),
                            what: what.into(),
                            vertex: v,
                            vertex_count: positions.len(),
                        });
                    }
                    chosen[v as usize] = true;
                }
            }
            Shape::Sphere { center, radius } => {
                if !(radius.is_finite() && *radius > 0.0) || center.iter().any(|c| !c.is_finite()) {
                    return Err(invalid(format!("sphere radius {radius} / center {center:?}")));
                }
                let r2 = radius * radius;
                for (v, p) in positions.iter().enumerate() {
                    let d2: f32 = (0..3).map(|i| (p[i] - center[i]).powi(2)).sum();
                    if d2 <= r2 {
                        chosen[v] = true;
                    }
                }
            }
            Shape::Box { min, max } => {
                if (0..3).any(|i| min[i].partial_cmp(&max[i]).is_none_or(|o| o.is_gt())) {
                    return Err(invalid(format!("box min {min:?} is not below max {max:?}")));
                }
                for (v, p) in positions.iter().enumerate() {
                    if (0..3).all(|i| p[i] >= min[i] && p[i] <= max[i]) {
                        chosen[v] = true;
                    }
                }
            }
        }
    }
    let vertices: Vec<usize> = chosen.iter().enumerate().filter(|(_, c)| **c).map(|(v, _)| v).collect();
    if vertices.is_empty() {
        return Err(SelectionError::Empty {
            edit: edit.into(),
            what: what.into(),
        });
    }
    Ok(vertices)
}

impl From<SelectionError> for crate::error::Error {
    fn from(e: SelectionError) -> crate::error::Error {
        crate::error::Error::wrap(crate::error::ErrorKind::Inconsistent, e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Vec<[f32; 3]> {
        (0..10)
            .flat_map(|i| (0..10).map(move |j| [i as f32, j as f32, 0.0]))
            .collect()
    }

    #[test]
    fn shapes_union() {
        let shapes = [
            Shape::Vertices(vec![0, 99]),
            Shape::Sphere {
                center: [5.0, 5.0, 0.0],
                radius: 1.01,
            },
            Shape::Box {
                min: [8.5, -1.0, -1.0],
                max: [9.5, 0.5, 1.0],
            },
        ];
        let v = select(&shapes, &grid(), "lift", "handle").unwrap();
        // 0 and 99, the sphere's centre 55 and its 4 neighbours, the box's vertex 90.
        assert_eq!(v, vec![0, 45, 54, 55, 56, 65, 90, 99]);
    }

    #[test]
    fn errors_name_the_edit() {
        let e = select(&[Shape::Vertices(vec![100])], &grid(), "lift", "handle").unwrap_err();
        assert!(e.to_string().contains("'lift'") && e.to_string().contains("100"), "{e}");
        let e = select(
            &[Shape::Sphere {
                center: [50.0, 0.0, 0.0],
                radius: 1.0,
            }],
            &grid(),
            "lift",
            "fixed",
        )
        .unwrap_err();
        assert_eq!(
            e,
            SelectionError::Empty {
                edit: "lift".into(),
                what: "fixed".into()
            }
        );
        assert!(select(&[], &grid(), "lift", "fixed").is_err());
    }

    #[test]
    fn parses_manifest_shapes() {
        #[derive(Deserialize)]
        struct T {
            sel: Vec<Shape>,
        }
        let t: T = toml::from_str(
            "sel = [{ sphere = { center = [0.1, 0.0, 0.4], radius = 0.05 } }, { box = { min = [-1, -1, -1], max = [1, 0.02, 1] } }, { vertices = [1, 2] }]",
        )
        .unwrap();
        assert_eq!(t.sel.len(), 3);
        assert_eq!(t.sel[2], Shape::Vertices(vec![1, 2]));
    }
}
