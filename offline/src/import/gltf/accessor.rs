//! Accessors of any component type as f32: what `KHR_mesh_quantization` (gltfpack's default
//! output) stores, integer attributes, normalized or not, dequantized by the node transform or
//! the texture transform.

use crate::error::{Error, Result};
use gltf::accessor::DataType;

/// Reads `accessor` (`N` components per element) as f32: normalized integers map to `0..=1`
/// (unsigned) or `-1..=1` (signed, `max(c / MAX, -1)`), plain integers to their value, as the
/// glTF spec and `KHR_mesh_quantization` define. Sparse integer accessors are refused.
pub(super) fn read_f32<const N: usize>(accessor: &gltf::Accessor, buffers: &[Vec<u8>]) -> Result<Vec<[f32; N]>> {
    let what = || format!("accessor {}", accessor.index());
    if accessor.dimensions().multiplicity() != N {
        return Err(Error::malformed(format!(
            "{} has {} components, expected {N}",
            what(),
            accessor.dimensions().multiplicity()
        )));
    }
    if accessor.sparse().is_some() {
        return Err(Error::unsupported(format!(
            "unsupported glTF feature: {} is a sparse integer accessor",
            what()
        )));
    }
    let count = accessor.count();
    let Some(view) = accessor.view() else {
        return Ok(vec![[0.0; N]; count]);
    };
    let size = accessor.data_type().size();
    let stride = view.stride().unwrap_or(size * N);
    let data = buffers
        .get(view.buffer().index())
        .ok_or_else(|| Error::malformed(format!("{}: its buffer is missing", what())))?;
    let start = view.offset() + accessor.offset();
    let end = match count {
        0 => start,
        n => start + (n - 1) * stride + size * N,
    };
    if end > data.len() || end > view.offset() + view.length() {
        return Err(Error::malformed(format!("{} runs past its buffer view", what())));
    }
    let normalized = accessor.normalized();
    let component = |at: usize| -> f32 {
        let b = &data[at..at + size];
        match (accessor.data_type(), normalized) {
            (DataType::I8, false) => b[0] as i8 as f32,
            (DataType::I8, true) => (b[0] as i8 as f32 / 127.0).max(-1.0),
            (DataType::U8, false) => b[0] as f32,
            (DataType::U8, true) => b[0] as f32 / 255.0,
            (DataType::I16, false) => i16::from_le_bytes([b[0], b[1]]) as f32,
            (DataType::I16, true) => (i16::from_le_bytes([b[0], b[1]]) as f32 / 32767.0).max(-1.0),
            (DataType::U16, false) => u16::from_le_bytes([b[0], b[1]]) as f32,
            (DataType::U16, true) => u16::from_le_bytes([b[0], b[1]]) as f32 / 65535.0,
            (DataType::U32, _) => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
            (DataType::F32, _) => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        }
    };
    Ok((0..count)
        .map(|i| std::array::from_fn(|k| component(start + i * stride + k * size)))
        .collect())
}

/// `KHR_texture_transform` of a texture reference: `uv' = offset + R(rotation) * (scale * uv)`
/// (the extension's `T * R * S`), which gltfpack uses to dequantize texture coordinates.
pub(super) fn apply_texture_transform(info: &gltf::texture::Info, uvs: &mut [[f32; 2]]) {
    let Some(t) = info.texture_transform() else { return };
    let ([ox, oy], r, [sx, sy]) = (t.offset(), t.rotation(), t.scale());
    let (s, c) = r.sin_cos();
    for uv in uvs {
        let (u, v) = (uv[0] * sx, uv[1] * sy);
        *uv = [c * u + s * v + ox, -s * u + c * v + oy];
    }
}
