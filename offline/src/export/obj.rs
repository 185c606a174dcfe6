//! The one OBJ writer: a frame as Wavefront OBJ text, and a sequence as numbered OBJ files
//! (`DIR/NAME_0000.obj`, ...), for other tools.
//!
//! [`clip_obj_text`] writes a clip's frame with its attributes: normals (`vn`, one per
//! position), texture coordinates per corner (`vt`, with `v` flipped back to OBJ's bottom-up
//! convention) and vertex colours as the common `v x y z r g b` extension (Blender, MeshLab and
//! others read it; OBJ has no alpha). Colours belong to `v` lines, so a clip with colours is
//! written in the render layout (one `v` per render vertex).

use super::{ExportClip, VertexLayout};
use crate::character::{Character, Sequence};
use crate::error::{IoContext, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One frame to write: positions, optional per-vertex texture coordinates, and triangles with
/// 0-based vertex indices (OBJ's are 1-based; the writer adds one).
#[derive(Debug, Clone, Copy)]
pub struct ObjFrame<'a> {
    /// Written as a `#` comment on the first line.
    pub title: &'a str,
    pub positions: &'a [[f32; 3]],
    /// One per position; written as `vt` lines and `f a/a b/b c/c` faces.
    pub uvs: Option<&'a [[f32; 2]]>,
    pub triangles: &'a [[u32; 3]],
}

/// The OBJ text of `frame`.
pub fn obj_text(frame: &ObjFrame) -> String {
    let mut s = String::with_capacity(frame.positions.len() * 40 + frame.triangles.len() * 30);
    let _ = writeln!(s, "# {}", frame.title);
    for p in frame.positions {
        let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
    }
    if let Some(uvs) = frame.uvs {
        for t in uvs {
            let _ = writeln!(s, "vt {} {}", t[0], t[1]);
        }
    }
    for t in frame.triangles {
        let [a, b, c] = t.map(|v| v + 1);
        if frame.uvs.is_some() {
            let _ = writeln!(s, "f {a}/{a} {b}/{b} {c}/{c}");
        } else {
            let _ = writeln!(s, "f {a} {b} {c}");
        }
    }
    s
}

/// The layout an OBJ export of `clip` uses: `Render` when asked for or when the clip has
/// colours (OBJ keeps them per `v` line), else `Welded`.
pub fn layout_for(clip: &ExportClip, source_layout: bool) -> VertexLayout {
    if source_layout || clip.render.colors.is_some() {
        VertexLayout::Render
    } else {
        VertexLayout::Welded
    }
}

/// The file positions of frame `f` (world space) in `layout`.
pub fn layout_positions(clip: &ExportClip, f: usize, layout: VertexLayout) -> Vec<[f32; 3]> {
    let world = clip.world_frame(f);
    match layout {
        VertexLayout::Welded => world,
        VertexLayout::Render => clip.render.position.iter().map(|&v| world[v as usize]).collect(),
    }
}

/// Frame `f` of `clip` as OBJ text in `layout` (see the module docs).
pub fn clip_obj_text(clip: &ExportClip, f: usize, layout: VertexLayout) -> String {
    let world = clip.world_frame(f);
    let normals = super::normals(&world, clip.triangles);
    let render = clip.render;
    let (positions, normals, triangles) = match layout {
        VertexLayout::Welded => (world, normals, clip.triangles),
        VertexLayout::Render => (
            // One `v` and `vn` per render vertex, faces in render vertices.
            render.position.iter().map(|&v| world[v as usize]).collect(),
            render.position.iter().map(|&v| normals[v as usize]).collect(),
            render.triangles.as_slice(),
        ),
    };
    let colors = match layout {
        VertexLayout::Render => render.colors.as_deref(),
        VertexLayout::Welded => None,
    };
    let mut s = String::with_capacity(positions.len() * 80 + triangles.len() * 40);
    let _ = writeln!(s, "# {} / {} frame {f} (surfpack export)", clip.character, clip.name);
    for (i, p) in positions.iter().enumerate() {
        match colors {
            Some(c) => {
                let c = c[i];
                let _ = writeln!(s, "v {} {} {} {} {} {}", p[0], p[1], p[2], c[0], c[1], c[2]);
            }
            None => {
                let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
            }
        }
    }
    for n in &normals {
        let _ = writeln!(s, "vn {} {} {}", n[0], n[1], n[2]);
    }
    if let Some(uvs) = &render.uvs {
        for t in uvs {
            // The pack's v runs down from the image's top (glTF); OBJ's runs up.
            let _ = writeln!(s, "vt {} {}", t[0], 1.0 - t[1]);
        }
        for (t, rt) in triangles.iter().zip(&render.triangles) {
            let [a, b, c] = t.map(|v| v + 1);
            let [ta, tb, tc] = rt.map(|v| v + 1);
            let _ = writeln!(s, "f {a}/{ta}/{a} {b}/{tb}/{b} {c}/{tc}/{c}");
        }
    } else {
        for t in triangles {
            let [a, b, c] = t.map(|v| v + 1);
            let _ = writeln!(s, "f {a}//{a} {b}//{b} {c}//{c}");
        }
    }
    s
}

/// Writes frames `frames` of `clip` to `dir` (created if missing) as `file_name(f)`, each file
/// atomically. Returns the paths written.
pub fn write_clip(
    clip: &ExportClip,
    layout: VertexLayout,
    frames: std::ops::Range<usize>,
    dir: &Path,
    file_name: &dyn Fn(usize) -> String,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).at("cannot create", dir)?;
    let mut paths = Vec::with_capacity(frames.len());
    for f in frames {
        let path = dir.join(file_name(f));
        surfpack_formats::write::write_atomic(&path, clip_obj_text(clip, f, layout).as_bytes())
            .at("cannot write", &path)?;
        paths.push(path);
    }
    Ok(paths)
}

/// Writes every frame of `sequence` (in world space when it has root motion, so the files show
/// the travel) to `dir`, creating it, as `NAME_0000.obj`, .... Returns the paths written.
pub fn write_obj_sequence(character: &Character, sequence: &Sequence, dir: &Path) -> Result<Vec<PathBuf>> {
    write_obj_frames(character, sequence, dir, &|f| format!("{}_{f:04}.obj", sequence.name))
}

/// As [`write_obj_sequence`], the files named by `file_name(frame)` (e.g. `0000.obj`).
pub fn write_obj_frames(
    character: &Character,
    sequence: &Sequence,
    dir: &Path,
    file_name: &dyn Fn(usize) -> String,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).at("cannot create", dir)?;
    let mut paths = Vec::with_capacity(sequence.frames.len());
    let mut world = Vec::with_capacity(character.vertex_count);
    for (f, frame) in sequence.frames.iter().enumerate() {
        let root = sequence.root_motion.as_ref().map(|r| r[f]).unwrap_or_default();
        let (s, c) = root.yaw.sin_cos();
        // World = root translation + yaw rotation about +Y of the root-relative position.
        world.clear();
        world.extend(frame.iter().map(|p| {
            [
                root.translation[0] + c * p[0] + s * p[2],
                root.translation[1] + p[1],
                root.translation[2] - s * p[0] + c * p[2],
            ]
        }));
        let title = format!("{} / {} frame {f}", character.name, sequence.name);
        let text = obj_text(&ObjFrame {
            title: &title,
            positions: &world,
            uvs: None,
            triangles: &character.triangles,
        });
        let path = dir.join(file_name(f));
        std::fs::write(&path, text).at("cannot write", &path)?;
        paths.push(path);
    }
    Ok(paths)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faces_are_one_based_and_carry_uvs() {
        let positions = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let uvs = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let frame = ObjFrame {
            title: "t",
            positions: &positions,
            uvs: Some(&uvs),
            triangles: &[[0, 1, 2]],
        };
        let text = obj_text(&frame);
        assert_eq!(text.lines().filter(|l| l.starts_with("v ")).count(), 3);
        assert_eq!(text.lines().filter(|l| l.starts_with("vt ")).count(), 3);
        assert!(text.lines().any(|l| l == "f 1/1 2/2 3/3"), "{text}");
        let plain = obj_text(&ObjFrame { uvs: None, ..frame });
        assert!(plain.lines().any(|l| l == "f 1 2 3"), "{plain}");
    }
}
