//! One mesh primitive's positions, morph targets, skin influences, triangles, UVs and colours.

use super::accessor::{apply_texture_transform, read_f32};
use crate::error::{Error, Result};
use glam::Vec3;
use gltf::mesh::Mode;

/// One primitive's geometry, with where its vertices land in the merged topology.
pub(super) struct Part {
    pub(super) node: usize,
    pub(super) skin: Option<usize>,
    pub(super) positions: Vec<Vec3>,
    /// Position deltas per morph target (empty vectors for targets without positions).
    pub(super) targets: Vec<Vec<Vec3>>,
    /// Per vertex: the (joint slot, weight) influences with non-zero weight.
    pub(super) influences: Vec<Vec<(usize, f32)>>,
}

/// A primitive's render attributes: `TEXCOORD_0` and `COLOR_0` (linear RGBA).
pub(super) struct Attributes {
    pub(super) uvs: Option<Vec<[f32; 2]>>,
    pub(super) colors: Option<Vec<[f32; 4]>>,
}

pub(super) type Primitive = (Part, Vec<[u32; 3]>, Attributes);

pub(super) fn read_primitive<'a, 's, F>(
    node: &gltf::Node,
    primitive: &'a gltf::Primitive,
    get: &F,
    buffers: &[Vec<u8>],
) -> Result<Primitive>
where
    F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
{
    let reader = primitive.reader(get.clone());
    let is_float = |a: &gltf::Accessor| a.data_type() == gltf::accessor::DataType::F32;
    let position_accessor = primitive
        .get(&gltf::Semantic::Positions)
        .ok_or_else(|| Error::malformed("no POSITION attribute"))?;
    let positions: Vec<Vec3> = if is_float(&position_accessor) {
        reader
            .read_positions()
            .ok_or_else(|| Error::malformed("no POSITION attribute"))?
            .map(Vec3::from)
            .collect()
    } else {
        read_f32::<3>(&position_accessor, buffers)?
            .into_iter()
            .map(Vec3::from)
            .collect()
    };
    let n = positions.len();
    let indices: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..n as u32).collect(),
    };
    if let Some(&bad) = indices.iter().find(|&&i| i as usize >= n) {
        return Err(Error::malformed(format!("index {bad} is out of range ({n} vertices)")));
    }
    let triangles = match primitive.mode() {
        Mode::Triangles => indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        Mode::TriangleStrip => (2..indices.len())
            .map(|i| {
                if i % 2 == 0 {
                    [indices[i - 2], indices[i - 1], indices[i]]
                } else {
                    [indices[i - 1], indices[i - 2], indices[i]]
                }
            })
            .collect(),
        Mode::TriangleFan => (2..indices.len())
            .map(|i| [indices[0], indices[i - 1], indices[i]])
            .collect(),
        other => {
            return Err(Error::malformed(format!(
                "unsupported glTF feature: primitive mode {other:?} (only triangles, strips and fans)"
            )))
        }
    };
    let mut uvs = match primitive.get(&gltf::Semantic::TexCoords(0)) {
        Some(a) if !is_float(&a) => Some(read_f32::<2>(&a, buffers)?),
        _ => reader.read_tex_coords(0).map(|t| t.into_f32().collect::<Vec<_>>()),
    };
    // gltfpack dequantizes texture coordinates with the material's texture transform.
    if let (Some(uvs), Some(info)) = (
        uvs.as_mut(),
        primitive.material().pbr_metallic_roughness().base_color_texture(),
    ) {
        apply_texture_transform(&info, uvs);
    }
    if uvs.as_ref().is_some_and(|u| u.len() != n) {
        return Err(Error::malformed("TEXCOORD_0 has a different count than POSITION"));
    }
    let colors = reader.read_colors(0).map(|c| c.into_rgba_f32().collect::<Vec<_>>());
    if colors.as_ref().is_some_and(|c| c.len() != n) {
        return Err(Error::malformed("COLOR_0 has a different count than POSITION"));
    }
    if let Some(bad) = colors.iter().flatten().flatten().find(|c| !(0.0..=1.0).contains(*c)) {
        return Err(Error::malformed(format!("COLOR_0 has a channel {bad} outside 0..1")));
    }
    if uvs.iter().flatten().flatten().any(|c| !c.is_finite()) {
        return Err(Error::malformed("TEXCOORD_0 has a non-finite coordinate"));
    }
    let mut targets = Vec::new();
    for (k, target) in primitive.morph_targets().enumerate() {
        let deltas: Vec<Vec3> = match target.positions() {
            None => Vec::new(),
            Some(a) if is_float(&a) => reader
                .read_morph_targets()
                .nth(k)
                .and_then(|(d, _, _)| d)
                .map(|d| d.map(Vec3::from).collect())
                .unwrap_or_default(),
            Some(a) => read_f32::<3>(&a, buffers)?.into_iter().map(Vec3::from).collect(),
        };
        if !deltas.is_empty() && deltas.len() != n {
            return Err(Error::malformed(format!(
                "morph target {k} has {} positions for {n} vertices",
                deltas.len()
            )));
        }
        targets.push(deltas);
    }
    let skin = node.skin().map(|s| s.index());
    let mut influences = vec![Vec::new(); if skin.is_some() { n } else { 0 }];
    if skin.is_some() {
        let mut set = 0;
        while let (Some(joints), Some(weights)) = (reader.read_joints(set), reader.read_weights(set)) {
            for (v, (j, w)) in joints.into_u16().zip(weights.into_f32()).enumerate().take(n) {
                for c in 0..4 {
                    if w[c] != 0.0 {
                        influences[v].push((j[c] as usize, w[c]));
                    }
                }
            }
            set += 1;
        }
        if set == 0 {
            return Err(Error::malformed(
                "the node has a skin but the primitive has no JOINTS_0/WEIGHTS_0",
            ));
        }
    }
    let part = Part {
        node: node.index(),
        skin,
        positions,
        targets,
        influences,
    };
    Ok((part, triangles, Attributes { uvs, colors }))
}
