//! Writing a sequence as numbered OBJ files (`DIR/NAME_0000.obj`, ...), for other tools.

use crate::character::{Character, Sequence};
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Writes every frame of `sequence` (in world space when it has root motion, so the files show
/// the travel) to `dir`, creating it. Returns the paths written.
pub fn write_obj_sequence(character: &Character, sequence: &Sequence, dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut paths = Vec::with_capacity(sequence.frames.len());
    for (f, frame) in sequence.frames.iter().enumerate() {
        let root = sequence.root_motion.as_ref().map(|r| r[f]).unwrap_or_default();
        let (s, c) = root.yaw.sin_cos();
        let mut text = String::with_capacity(frame.len() * 32 + character.triangles.len() * 24);
        let _ = writeln!(text, "# {} / {} frame {f}", character.name, sequence.name);
        for p in frame {
            // World = root translation + yaw rotation about +Y of the root-relative position.
            let x = root.translation[0] + c * p[0] + s * p[2];
            let z = root.translation[2] - s * p[0] + c * p[2];
            let _ = writeln!(text, "v {} {} {}", x, root.translation[1] + p[1], z);
        }
        for t in &character.triangles {
            let _ = writeln!(text, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        let path = dir.join(format!("{}_{f:04}.obj", sequence.name));
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
        paths.push(path);
    }
    Ok(paths)
}
