//! The one OBJ writer: a frame as Wavefront OBJ text, and a sequence as numbered OBJ files
//! (`DIR/NAME_0000.obj`, ...), for other tools.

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

/// Writes every frame of `sequence` (in world space when it has root motion, so the files show
/// the travel) to `dir`, creating it. Returns the paths written.
pub fn write_obj_sequence(character: &Character, sequence: &Sequence, dir: &Path) -> Result<Vec<PathBuf>> {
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
        let path = dir.join(format!("{}_{f:04}.obj", sequence.name));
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
