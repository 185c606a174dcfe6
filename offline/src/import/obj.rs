//! OBJ sequences: one Wavefront OBJ file per frame, every file with the same faces.
//!
//! Only geometry is read: `v` (positions, with a colour as `v x y z r g b`, the common
//! extension), `vt` (texture coordinates) and `f` (polygons, fan triangulated). Normals, groups, materials and smoothing are ignored; anything else that does
//! not parse is an error naming the file and line.
//!
//! Texture coordinates belong to face corners in OBJ (`f v/vt`), so a position on a UV seam has
//! several. They become render vertices, one per distinct (position, texture coordinate) pair,
//! with `v` flipped to the pack's glTF convention (`v = 0` at the image's top).

use super::natural_cmp;
use crate::character::{Character, RenderLayout, Sequence};
use crate::error::{Context, Error, IoContext, Result};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// One OBJ file's geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjMesh {
    pub positions: Vec<[f32; 3]>,
    /// Counter-clockwise triangles (polygons fan-triangulated in file order).
    pub triangles: Vec<[u32; 3]>,
    /// The corners' texture coordinates as render vertices, when the file has any `vt`.
    pub render: Option<RenderLayout>,
}

/// Reads one OBJ file.
pub fn load_frame(path: &Path) -> Result<ObjMesh> {
    let text = super::read_text(path)?;
    parse(&text).with_context(|| path.display().to_string())
}

/// Parses OBJ text. Errors name the (1-based) line.
pub fn parse(text: &str) -> Result<ObjMesh> {
    let mut positions = Vec::new();
    let mut tex = Vec::new();
    let mut triangles = Vec::new();
    // Per triangle corner: the texture coordinate it uses.
    let mut corner_tex: Vec<[Option<usize>; 3]> = Vec::new();
    let mut any_uv = false;
    let mut colors: Vec<[f32; 4]> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = line.split('#').next().unwrap_or("").trim();
        let mut words = line.split_ascii_whitespace();
        let Some(keyword) = words.next() else { continue };
        let at = || format!("line {line_no}");
        match keyword {
            "v" => {
                let rest: Vec<&str> = words.collect();
                if rest.len() == 6 {
                    let c = parse_floats::<3>(&mut rest[3..].iter().copied(), 3).with_context(at)?;
                    if c.iter().any(|v| !(0.0..=1.0).contains(v)) {
                        return Err(Error::malformed(format!(
                            "line {line_no}: vertex colour {c:?} is outside 0..1"
                        )));
                    }
                    colors.resize(positions.len(), [1.0; 4]);
                    colors.push([c[0], c[1], c[2], 1.0]);
                }
                let p = parse_floats::<3>(&mut rest.iter().copied(), 3).with_context(at)?;
                if let Some(a) = p.iter().position(|c| !c.is_finite()) {
                    return Err(Error::malformed(format!(
                        "line {line_no}: vertex {} has a non-finite coordinate ({} = {})",
                        positions.len(),
                        ["x", "y", "z"][a],
                        p[a]
                    )));
                }
                positions.push(p);
            }
            "vt" => {
                let t = parse_floats::<2>(&mut words, 1).with_context(at)?;
                tex.push(t);
            }
            "f" => {
                let mut corners = Vec::new();
                for word in words {
                    let corner = parse_corner(word, positions.len(), tex.len()).with_context(at)?;
                    corners.push(corner);
                }
                if corners.len() < 3 {
                    return Err(Error::malformed(format!(
                        "line {line_no}: a face needs at least 3 vertices, found {}",
                        corners.len()
                    )));
                }
                any_uv |= corners.iter().any(|c| c.1.is_some());
                for k in 1..corners.len() - 1 {
                    let [a, b, c] = [corners[0], corners[k], corners[k + 1]];
                    triangles.push([a.0 as u32, b.0 as u32, c.0 as u32]);
                    corner_tex.push([a.1, b.1, c.1]);
                }
            }
            "vn" | "vp" | "o" | "g" | "s" | "usemtl" | "mtllib" | "l" | "p" => {}
            other => {
                return Err(Error::malformed(format!(
                    "line {line_no}: unknown OBJ statement '{other}'"
                )))
            }
        }
    }
    if positions.is_empty() {
        return Err(Error::malformed("no vertices ('v' lines)"));
    }
    if triangles.is_empty() {
        return Err(Error::malformed("no faces ('f' lines)"));
    }
    let render = (any_uv || !colors.is_empty()).then(|| {
        let mut layout = render_layout(&triangles, &corner_tex, &tex, any_uv);
        if !colors.is_empty() {
            colors.resize(positions.len(), [1.0; 4]);
            layout.colors = Some(layout.position.iter().map(|&v| colors[v as usize]).collect());
        }
        layout
    });
    Ok(ObjMesh {
        positions,
        triangles,
        render,
    })
}

/// One render vertex per distinct (position, texture coordinate) corner, in order of first use;
/// a corner without `vt` gets `(0, 0)`.
fn render_layout(
    triangles: &[[u32; 3]],
    corner_tex: &[[Option<usize>; 3]],
    tex: &[[f32; 2]],
    any_uv: bool,
) -> RenderLayout {
    let mut index: HashMap<(u32, Option<usize>), u32> = HashMap::new();
    let mut position = Vec::new();
    let mut uvs = Vec::new();
    let render_triangles = triangles
        .iter()
        .zip(corner_tex)
        .map(|(t, ct)| {
            std::array::from_fn(|k| {
                *index.entry((t[k], ct[k])).or_insert_with(|| {
                    position.push(t[k]);
                    // OBJ's v runs up from the image's bottom; the pack's (glTF's) down from its top.
                    uvs.push(ct[k].map_or([0.0, 0.0], |i| [tex[i][0], 1.0 - tex[i][1]]));
                    position.len() as u32 - 1
                })
            })
        })
        .collect();
    RenderLayout {
        position,
        triangles: render_triangles,
        uvs: any_uv.then_some(uvs),
        colors: None,
        base_color: [1.0; 4],
        texture: None,
    }
}

fn parse_floats<'a, const N: usize>(words: &mut impl Iterator<Item = &'a str>, required: usize) -> Result<[f32; N]> {
    let mut out = [0.0f32; N];
    for (k, slot) in out.iter_mut().enumerate() {
        match words.next() {
            Some(w) => {
                *slot = w
                    .parse()
                    .map_err(|_| Error::malformed(format!("'{w}' is not a number")))?
            }
            None if k >= required => break,
            None => return Err(Error::malformed(format!("expected {N} numbers, found {k}"))),
        }
    }
    Ok(out)
}

/// `v`, `v/t`, `v//n` or `v/t/n`, 1-based or negative (relative to the end).
fn parse_corner(word: &str, positions: usize, tex: usize) -> Result<(usize, Option<usize>)> {
    let mut parts = word.split('/');
    let v = resolve_index(parts.next().unwrap_or(""), positions, "vertex", word)?;
    let t = match parts.next() {
        Some("") | None => None,
        Some(t) => Some(resolve_index(t, tex, "texture coordinate", word)?),
    };
    Ok((v, t))
}

fn resolve_index(s: &str, count: usize, what: &str, word: &str) -> Result<usize> {
    let i: i64 = s
        .parse()
        .map_err(|_| Error::malformed(format!("face corner '{word}': '{s}' is not an index")))?;
    let resolved = if i > 0 { i - 1 } else { count as i64 + i };
    if i == 0 || resolved < 0 || resolved >= count as i64 {
        return Err(Error::malformed(format!(
            "face corner '{word}': {what} index {i} is out of range (defined so far: {count})"
        )));
    }
    Ok(resolved as usize)
}

/// The frame files of a sequence: every `*.obj` in `source` when it is a folder, otherwise the
/// files matching the glob `source`, in natural order (`frame2` before `frame10`).
pub fn list_frames(source: &Path) -> Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = if source.is_dir() {
        // Read the folder directly: its name may hold glob metacharacters such as `[`.
        std::fs::read_dir(source)
            .at("cannot list", source)?
            .filter_map(|entry| entry.ok().map(|e| e.path()))
            .filter(|p| p.is_file() && p.extension().is_some_and(|e| e.eq_ignore_ascii_case("obj")))
            .collect()
    } else {
        let pattern = source.to_string_lossy().into_owned();
        glob::glob(&pattern)
            .map_err(|e| Error::invalid(format!("bad glob pattern '{pattern}': {e}")))?
            .filter_map(|entry| entry.ok())
            .filter(|p| p.is_file())
            .collect()
    };
    files.sort_by(|a, b| natural_cmp(&a.to_string_lossy(), &b.to_string_lossy()));
    if files.is_empty() {
        return Err(Error::malformed(format!("no OBJ files match {}", source.display())));
    }
    Ok(files)
}

/// Loads an OBJ sequence (see [`list_frames`]) as a character with one sequence `name`. Every
/// frame must have the same vertex count and faces as the first; the first that differs is
/// reported with how.
pub fn load_sequence(source: &Path, name: &str, fps: f32, looping: bool) -> Result<Character> {
    load_sequence_with_progress(source, name, fps, looping, &mut |_, _| {})
}

/// [`load_sequence`], calling `on_frame(done, total)` after each file.
pub fn load_sequence_with_progress(
    source: &Path,
    name: &str,
    fps: f32,
    looping: bool,
    on_frame: &mut dyn FnMut(usize, usize),
) -> Result<Character> {
    let files = list_frames(source)?;
    let first = load_frame(&files[0]).context("frame 0")?;
    let mut frames = Vec::with_capacity(files.len());
    frames.push(first.positions.clone());
    on_frame(1, files.len());
    for (f, file) in files.iter().enumerate().skip(1) {
        let mesh = load_frame(file).with_context(|| format!("frame {f}"))?;
        check_same_topology(&first, &mesh).with_context(|| {
            format!(
                "frame {f} ({}) differs from frame 0 ({})",
                file.display(),
                files[0].display()
            )
        })?;
        frames.push(mesh.positions);
        on_frame(f + 1, files.len());
    }
    Ok(Character {
        skinning: None,
        name: name.to_string(),
        vertex_count: first.positions.len(),
        triangles: first.triangles,
        render: first.render,
        sequences: vec![Sequence {
            joints: None,
            name: name.to_string(),
            fps,
            looping,
            frames,
            root_motion: None,
        }],
    })
}

fn check_same_topology(first: &ObjMesh, other: &ObjMesh) -> Result<()> {
    if other.positions.len() != first.positions.len() {
        return Err(Error::malformed(format!(
            "it has {} vertices, frame 0 has {}",
            other.positions.len(),
            first.positions.len()
        )));
    }
    if other.triangles.len() != first.triangles.len() {
        return Err(Error::malformed(format!(
            "it has {} triangles, frame 0 has {}",
            other.triangles.len(),
            first.triangles.len()
        )));
    }
    if let Some((t, (a, b))) = first
        .triangles
        .iter()
        .zip(&other.triangles)
        .enumerate()
        .find(|(_, (a, b))| a != b)
    {
        return Err(Error::malformed(format!(
            "triangle {t} is {:?}, in frame 0 it is {:?} (1-based OBJ indices)",
            b.map(|v| v + 1),
            a.map(|v| v + 1)
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_triangulates_polygons() {
        let m =
            parse("# quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n")
                .unwrap();
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        let render = m.render.unwrap();
        assert_eq!(render.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(
            render.uvs.unwrap()[2],
            [1.0, 0.0],
            "v flipped to the top-down convention"
        );
    }

    #[test]
    fn vertex_colours_follow_their_position() {
        let m = parse("v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n").unwrap();
        let render = m.render.unwrap();
        assert!(render.uvs.is_none());
        assert_eq!(render.colors.unwrap()[1], [0.0, 1.0, 0.0, 1.0]);
        let err = parse("v 0 0 0 2 0 0\n").unwrap_err().to_string();
        assert!(err.contains("line 1") && err.contains("outside"), "{err}");
    }

    #[test]
    fn uv_seams_split_render_vertices() {
        // Two triangles share the edge 1-3; position 1 has a different vt on each side.
        let m = parse("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 0.5 0\nvt 0.5 1\nvt 0.75 0.25\nvt 1 1\nf 1/1 2/2 4/3\nf 2/4 3/5 4/3\n")
            .unwrap();
        assert_eq!(m.positions.len(), 4);
        let render = m.render.unwrap();
        assert_eq!(render.position, vec![0, 1, 3, 1, 2]);
        assert_eq!(render.triangles, vec![[0, 1, 2], [3, 4, 2]]);
        let uvs = render.uvs.unwrap();
        assert_eq!(uvs[1], [0.5, 1.0]);
        assert_eq!(uvs[3], [0.75, 0.75]);
    }

    #[test]
    fn negative_indices_and_normals() {
        let m = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf -3//1 -2//1 -1//1\n").unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        assert!(m.render.is_none());
    }

    #[test]
    fn folders_list_obj_files_in_natural_order() {
        let dir = tempfile::tempdir().unwrap();
        let folder = dir.path().join("take [2]");
        std::fs::create_dir(&folder).unwrap();
        for name in ["f10.obj", "f2.OBJ", "f1.obj", "notes.txt"] {
            std::fs::write(folder.join(name), "").unwrap();
        }
        let names: Vec<String> = list_frames(&folder)
            .unwrap()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["f1.obj", "f2.OBJ", "f10.obj"]);
        let err = list_frames(&dir.path().join("*.obj")).unwrap_err().to_string();
        assert!(err.contains("no OBJ files match"), "{err}");
    }

    #[test]
    fn errors_name_the_line() {
        let err = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n").unwrap_err();
        assert_eq!(err.kind(), crate::ErrorKind::Malformed);
        let err = err.to_string();
        assert!(err.contains("line 4") && err.contains("index 7"), "{err}");
        let err = format!("{:#}", parse("v 0 0 0\nv 1 zero 0\n").unwrap_err());
        assert!(err.contains("line 2") && err.contains("'zero'"), "{err}");
        let err = format!("{:#}", parse("v 0 0 0\nv 1 nan 0\n").unwrap_err());
        assert!(
            err.contains("line 2") && err.contains("vertex 1") && err.contains("non-finite"),
            "{err}"
        );
        let err = format!("{:#}", parse("v 0 0 0\ncurv 1 2\n").unwrap_err());
        assert!(err.contains("line 2") && err.contains("'curv'"), "{err}");
    }
}
