//! glTF 2.0 (`.gltf` and `.glb`): morph-target and skinned animations baked to vertex frames.
//!
//! Every mesh primitive of the scene (or of the meshes picked by name) is merged into one
//! topology, nodes taken depth-first in scene order, primitives in mesh order. Each frame
//! evaluates the node hierarchy at time `t`:
//! 1. animated node transforms (translation, rotation, scale; LINEAR, STEP or CUBICSPLINE),
//! 2. morph targets: `base + sum_k weight_k * delta_k` at the interpolated weights,
//! 3. skinned primitives: linear blend skinning with `world(joint) * inverse_bind`; the mesh
//!    node's own transform is ignored, as the spec says. Unskinned primitives (including rigid
//!    parts parented to animated nodes) take their node's world transform.
//!
//! Each animation of the file becomes one sequence of the character, baked at a chosen rate.
//! A file without animations gives one single-frame sequence `rest`.
//!
//! [`load_skin`] reads one skin as a rig's skeleton and weights instead (`skin.rs`).

mod accessor;
mod animation;
mod buffers;
mod mesh;
mod meshopt;
mod scene;
mod skin;
mod validate;

pub use validate::MAX_ELEMENTS;

pub use animation::bake_times;
pub use skin::{load_skin, GltfSkin, SkinJoint};

use crate::character::Character;
use crate::error::{Context, Error, Result};
use scene::Scene;
use std::path::Path;

/// How to import a glTF file.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfOptions {
    /// Baking rate in frames per second.
    pub fps: f32,
    /// A looping bake leaves out the frame at the very end (it equals the first).
    pub looping: bool,
    /// Meshes (by name) that form the character; `None` takes every mesh of the scene.
    pub meshes: Option<Vec<String>>,
    /// The animation to bake; `None` bakes every animation as its own sequence.
    pub animation: Option<String>,
    /// What one animation may bake to.
    pub limits: super::Limits,
}

impl Default for GltfOptions {
    fn default() -> Self {
        GltfOptions {
            fps: 30.0,
            looping: false,
            meshes: None,
            animation: None,
            limits: super::Limits::default(),
        }
    }
}

/// Loads `path` and bakes its animations (see the module docs). The character is not welded;
/// see [`super::weld`].
pub fn load(path: &Path, options: &GltfOptions) -> Result<Character> {
    load_with_progress(path, options, &mut |_, _, _| {})
}

/// [`load`], calling `on_frame(animation, done, total)` as frames are baked.
pub fn load_with_progress(
    path: &Path,
    options: &GltfOptions,
    on_frame: &mut dyn FnMut(&str, usize, usize),
) -> Result<Character> {
    let bytes = super::read_file(path)?;
    let scene = Scene::parse(&bytes, path.parent().unwrap_or(Path::new("")), options)
        .with_context(|| format!("glTF {}", path.display()))?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    scene
        .bake(&name, options, on_frame)
        .with_context(|| format!("glTF {}", path.display()))
}

/// The names of the animations in a glTF file, in file order (unnamed ones as `animation<i>`).
pub fn animation_names(path: &Path) -> Result<Vec<String>> {
    let bytes = super::read_file(path)?;
    let gltf = gltf::Gltf::from_slice(&bytes)
        .map_err(|e| Error::malformed(format!("{} is not valid glTF: {e}", path.display())))?;
    Ok(gltf.animations().map(|a| animation_name(&a)).collect())
}

fn animation_name(a: &gltf::Animation) -> String {
    a.name()
        .map(str::to_string)
        .unwrap_or_else(|| format!("animation{}", a.index()))
}

#[cfg(test)]
mod tests {
    use super::animation::{bake_times, sample, Channel};
    use super::buffers::percent_decode;
    use glam::Quat;
    use gltf::animation::{Interpolation, Property};

    fn channel(
        interpolation: Interpolation,
        property: Property,
        times: Vec<f32>,
        values: Vec<f32>,
        width: usize,
    ) -> Channel {
        Channel {
            node: 0,
            property,
            interpolation,
            times,
            values,
            width,
        }
    }

    #[test]
    fn linear_step_and_clamping() {
        let ch = channel(
            Interpolation::Linear,
            Property::Translation,
            vec![1.0, 2.0],
            vec![0., 0., 0., 2., 4., 6.],
            3,
        );
        let mut v = Vec::new();
        sample(&ch, 1.25, &mut v);
        assert_eq!(v, [0.5, 1.0, 1.5]);
        sample(&ch, 0.0, &mut v);
        assert_eq!(v, [0.0, 0.0, 0.0]);
        sample(&ch, 9.0, &mut v);
        assert_eq!(v, [2.0, 4.0, 6.0]);
        let ch = channel(
            Interpolation::Step,
            Property::Translation,
            vec![1.0, 2.0],
            vec![0., 0., 0., 2., 4., 6.],
            3,
        );
        sample(&ch, 1.99, &mut v);
        assert_eq!(v, [0.0, 0.0, 0.0]);
    }

    #[test]
    fn cubic_spline_is_hermite() {
        // One weight, keys at 0 and 2: values 0 -> 1, out-tangent of key 0 = 1, in-tangent of key 1 = 0.
        let values = vec![9.0, 0.0, 1.0, 0.0, 1.0, 9.0];
        let ch = channel(
            Interpolation::CubicSpline,
            Property::MorphTargetWeights,
            vec![0.0, 2.0],
            values,
            1,
        );
        let mut v = Vec::new();
        sample(&ch, 1.0, &mut v);
        // s = 0.5: h00 = 0.5, h10 = 0.125, h01 = 0.5, h11 = -0.125; dt = 2.
        let expected = 0.5 * 0.0 + 0.125 * 2.0 * 1.0 + 0.5 * 1.0 + -0.125 * 2.0 * 0.0;
        assert!((v[0] - expected).abs() < 1e-6, "{v:?}");
        sample(&ch, 2.0, &mut v);
        assert_eq!(v, [1.0]);
    }

    #[test]
    fn rotation_slerps() {
        let a = Quat::IDENTITY;
        let b = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        let mut values = a.to_array().to_vec();
        values.extend(b.to_array());
        let ch = channel(Interpolation::Linear, Property::Rotation, vec![0.0, 1.0], values, 4);
        let mut v = Vec::new();
        sample(&ch, 0.5, &mut v);
        let q = Quat::from_slice(&v);
        assert!(q.angle_between(Quat::from_rotation_y(std::f32::consts::FRAC_PI_4)) < 1e-5);
    }

    #[test]
    fn bake_times_loop_and_clip() {
        assert_eq!(bake_times(0.0, 1.0, 4.0, true), vec![0.0, 0.25, 0.5, 0.75]);
        assert_eq!(bake_times(0.0, 1.0, 4.0, false), vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        assert_eq!(bake_times(0.5, 0.5, 30.0, false), vec![0.5]);
    }

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("my%20file.bin"), "my file.bin");
        assert_eq!(percent_decode("plain.bin"), "plain.bin");
        assert_eq!(percent_decode("odd%2"), "odd%2");
    }
}
