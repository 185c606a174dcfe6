//! Texture coordinates on a grid of a fraction of a texel (format 14): a player samples the
//! texture between texels anyway, so a coordinate moved by at most a sixteenth of a texel draws
//! the same (gltfpack quantizes them to 12 bits of their range, a quarter of a texel of a 1024
//! image). On a power-of-two grid the pack codes them as integers, each from the render vertex
//! before (`surfpack_formats::compact::UvList`), instead of two `f32` each.

use surfpack_formats::compact::uvs::MAX_BITS;
use surfpack_formats::RenderLayout;

/// Default grid step, in texels of the texture: coordinates move by at most half of it.
pub const DEFAULT_UV_STEP: f32 = 0.125;

/// Puts `layout`'s texture coordinates on the power-of-two grid no coarser than `step` texels
/// of its texture (per axis, the finer one), and returns the grid's bits; `None` (the
/// coordinates kept exactly) when `step` is 0, there are no coordinates or no texture whose
/// size can be read, or a coordinate is too far out for the grid.
pub fn snap_to_texels(layout: &mut RenderLayout, step: f32) -> Option<u8> {
    let texture = layout.texture.as_ref()?;
    let (width, height) = image_size(&texture.data)?;
    let uvs = layout.uvs.as_mut()?;
    if !(step > 0.0 && step.is_finite()) || width == 0 || height == 0 {
        return None;
    }
    let finest = step as f64 / width.max(height) as f64;
    let bits = (1.0 / finest).log2().ceil().max(0.0);
    if bits > MAX_BITS as f64 {
        return None;
    }
    let scale = (1u32 << bits as u32) as f64;
    // Exact in f32 while the integers stay within its 24-bit mantissa.
    if !uvs
        .iter()
        .flatten()
        .all(|&c| c.is_finite() && (c as f64 * scale).abs() < (1u32 << 24) as f64)
    {
        return None;
    }
    for c in uvs.iter_mut().flatten() {
        *c = ((*c as f64 * scale).round() / scale) as f32;
    }
    Some(bits as u8)
}

/// Width and height of a PNG, JPEG or WebP image from its header.
pub fn image_size(data: &[u8]) -> Option<(u32, u32)> {
    let be32 = |at: usize| {
        data.get(at..at + 4)
            .map(|b| u32::from_be_bytes([b[0], b[1], b[2], b[3]]))
    };
    let be16 = |at: usize| data.get(at..at + 2).map(|b| u16::from_be_bytes([b[0], b[1]]) as u32);
    let le = |at: usize, n: usize| {
        data.get(at..at + n)
            .map(|b| b.iter().rev().fold(0u32, |v, &x| v << 8 | x as u32))
    };
    if data.starts_with(b"\x89PNG\r\n\x1a\n") && data.get(12..16) == Some(b"IHDR") {
        return Some((be32(16)?, be32(20)?));
    }
    if data.starts_with(&[0xff, 0xd8]) {
        // Markers until a start of frame (SOF0..SOF15 but DHT, JPG and DAC).
        let mut at = 2;
        while at + 9 < data.len() {
            if data[at] != 0xff {
                return None;
            }
            let marker = data[at + 1];
            if (0xc0..=0xcf).contains(&marker) && !matches!(marker, 0xc4 | 0xc8 | 0xcc) {
                return Some((be16(at + 7)?, be16(at + 5)?));
            }
            at += 2 + be16(at + 2)? as usize;
        }
        return None;
    }
    if data.starts_with(b"RIFF") && data.get(8..12) == Some(b"WEBP") {
        return match data.get(12..16)? {
            b"VP8L" => {
                let bits = le(21, 4)?;
                Some(((bits & 0x3fff) + 1, ((bits >> 14) & 0x3fff) + 1))
            }
            b"VP8X" => Some((le(24, 3)? + 1, le(27, 3)? + 1)),
            b"VP8 " => Some((le(26, 2)? & 0x3fff, le(28, 2)? & 0x3fff)),
            _ => None,
        };
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_sizes_come_from_the_headers() {
        let fox = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/Fox.glb")).unwrap();
        let at = fox.windows(8).position(|w| w == b"\x89PNG\r\n\x1a\n").unwrap();
        assert_eq!(image_size(&fox[at..]), Some((1024, 1024)));
        // A 2x3 JPEG's start of frame after an APP0 segment.
        let jpeg = [
            0xff, 0xd8, 0xff, 0xe0, 0, 4, 0, 0, 0xff, 0xc0, 0, 11, 8, 0, 3, 0, 2, 1, 1, 0x11, 0,
        ];
        assert_eq!(image_size(&jpeg), Some((2, 3)));
        // A lossless WebP of 5x7: 14 bits of width - 1, then height - 1.
        let mut webp = b"RIFF\0\0\0\0WEBPVP8L\0\0\0\0\x2f".to_vec();
        webp.extend_from_slice(&((4u32) | (6u32 << 14)).to_le_bytes());
        assert_eq!(image_size(&webp), Some((5, 7)));
        assert_eq!(image_size(b"GIF89a"), None);
    }

    #[test]
    fn coordinates_move_at_most_half_a_step_and_land_on_the_grid() {
        let png = {
            let mut p = b"\x89PNG\r\n\x1a\n\0\0\0\x0dIHDR".to_vec();
            p.extend_from_slice(&1024u32.to_be_bytes());
            p.extend_from_slice(&512u32.to_be_bytes());
            p
        };
        let uvs: Vec<[f32; 2]> = (0..50).map(|i| [0.0137 * i as f32, 1.0 - 0.0071 * i as f32]).collect();
        let mut layout = RenderLayout {
            uvs: Some(uvs.clone()),
            texture: Some(surfpack_formats::Texture {
                mime_type: "image/png".into(),
                data: png,
            }),
            ..Default::default()
        };
        assert_eq!(snap_to_texels(&mut layout, 0.125), Some(13));
        for (a, b) in uvs.iter().flatten().zip(layout.uvs.as_ref().unwrap().iter().flatten()) {
            assert!((a - b).abs() <= 0.5 / 8192.0 + 1e-7);
            assert_eq!((b * 8192.0).fract(), 0.0);
        }
        assert_eq!(snap_to_texels(&mut layout, 0.0), None);
    }
}
