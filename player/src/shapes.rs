//! Known meshes for tests and benchmarks (a UV sphere, a cube) and packs built from them.

use surfpack_formats::{write, PackContents, RenderLayout, Texture, Topology};

/// A mesh: positions and counter-clockwise (outward-facing) triangles.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    pub positions: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

/// A UV sphere of `radius` around the origin with `rings` latitude bands and `segments`
/// longitude segments: `2 * segments * (rings - 1)` triangles.
pub fn uv_sphere(radius: f32, rings: u32, segments: u32) -> Mesh {
    assert!(rings >= 2 && segments >= 3);
    let mut positions = vec![[0.0, radius, 0.0]];
    for r in 1..rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            positions.push([
                radius * theta.sin() * phi.cos(),
                radius * theta.cos(),
                -radius * theta.sin() * phi.sin(),
            ]);
        }
    }
    positions.push([0.0, -radius, 0.0]);
    let bottom = positions.len() as u32 - 1;
    let ring = |r: u32, s: u32| 1 + (r - 1) * segments + s % segments;
    let mut triangles = Vec::new();
    for s in 0..segments {
        triangles.push([0, ring(1, s), ring(1, s + 1)]);
        triangles.push([bottom, ring(rings - 1, s + 1), ring(rings - 1, s)]);
    }
    for r in 1..rings - 1 {
        for s in 0..segments {
            let (a, b, c, d) = (ring(r, s), ring(r, s + 1), ring(r + 1, s), ring(r + 1, s + 1));
            triangles.push([a, c, d]);
            triangles.push([a, d, b]);
        }
    }
    Mesh { positions, triangles }
}

/// An axis-aligned cube of half side `half` around the origin; 4 vertices per face so each
/// face keeps a flat normal.
pub fn cube(half: f32) -> Mesh {
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    // For each face: normal axis, sign; corners listed counter-clockwise seen from outside.
    for axis in 0..3 {
        for sign in [1.0f32, -1.0] {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let base = positions.len() as u32;
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                let mut p = [0.0; 3];
                p[axis] = sign * half;
                p[u] = a * half;
                p[v] = b * half * sign;
                positions.push(p);
            }
            triangles.push([base, base + 1, base + 2]);
            triangles.push([base, base + 2, base + 3]);
        }
    }
    Mesh { positions, triangles }
}

/// Pack bytes holding `mesh` in clips that deform it over time: "pulse" (uniform breathing)
/// and "wave" (a travelling bulge), each `frames` frames at 30 fps, looping.
pub fn animated_pack(name: &str, mesh: &Mesh, frames: usize) -> Vec<u8> {
    animated_pack_with(name, mesh, frames, None)
}

/// [`animated_pack`] with a render layout of one render vertex per position: colours from
/// blue at the bottom to red at the top, texture coordinates by longitude and latitude
/// (twice round in `u`, so the texture repeats) and `texture` (PNG bytes) when given.
pub fn colored_pack(name: &str, mesh: &Mesh, frames: usize, texture: Option<Vec<u8>>) -> Vec<u8> {
    let (lo, hi) = mesh
        .positions
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p[1]), hi.max(p[1]))
        });
    let colors = mesh
        .positions
        .iter()
        .map(|p| {
            let t = ((p[1] - lo) / (hi - lo).max(1e-6)).clamp(0.0, 1.0);
            [t, 0.2, 1.0 - t, 1.0]
        })
        .collect();
    let uvs = mesh
        .positions
        .iter()
        .map(|p| {
            let len = glam::Vec3::from_array(*p).length().max(1e-6);
            let u = p[2].atan2(p[0]) / std::f32::consts::PI + 1.0;
            let v = (p[1] / len).clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
            [u, v]
        })
        .collect();
    let render = RenderLayout {
        position: (0..mesh.positions.len() as u32).collect(),
        triangles: mesh.triangles.clone(),
        uvs: Some(uvs),
        colors: Some(colors),
        base_color: [1.0; 4],
        texture: texture.map(|data| Texture {
            mime_type: "image/png".into(),
            data,
        }),
    };
    animated_pack_with(name, mesh, frames, Some(render))
}

/// A `size` x `size` RGB PNG of `cells` x `cells` squares, light grey and dark orange.
pub fn checker_png(size: u32, cells: u32) -> Vec<u8> {
    let cell = (size / cells.max(1)).max(1);
    let mut data = Vec::with_capacity((size * size * 3) as usize);
    for y in 0..size {
        for x in 0..size {
            let light = ((x / cell) + (y / cell)).is_multiple_of(2);
            data.extend_from_slice(if light { &[220, 220, 210] } else { &[180, 70, 20] });
        }
    }
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, size, size);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().expect("PNG header into memory");
    writer.write_image_data(&data).expect("PNG data into memory");
    writer.finish().expect("PNG end into memory");
    out
}

fn animated_pack_with(name: &str, mesh: &Mesh, frames: usize, render: Option<RenderLayout>) -> Vec<u8> {
    let n = mesh.positions.len();
    let animate = |f: usize, wave: bool| -> Vec<[f32; 3]> {
        let phase = std::f32::consts::TAU * f as f32 / frames as f32;
        mesh.positions
            .iter()
            .map(|p| {
                let s = if wave {
                    1.0 + 0.15 * (phase + p[1] * 3.0).sin()
                } else {
                    1.0 + 0.1 * phase.sin()
                };
                [p[0] * s, p[1] + 1.0 * s, p[2] * s]
            })
            .collect()
    };
    let clips = [("pulse", false), ("wave", true)]
        .iter()
        .map(|&(clip_name, wave)| {
            let data: Vec<Vec<[f32; 3]>> = (0..frames).map(|f| animate(f, wave)).collect();
            let refs: Vec<&[[f32; 3]]> = data.iter().map(|f| f.as_slice()).collect();
            write::quantize_clip(clip_name, 30.0, true, n, &refs, None)
                .expect("generated frames are finite")
                .clip
        })
        .collect();
    let pack = PackContents {
        name: name.to_string(),
        topology: Topology::new(n as u32, mesh.triangles.clone(), render),
        clips,
        ..PackContents::default()
    };
    write::encode_pack(&pack)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sum of the signed volumes of the tetrahedra from the origin: positive when every
    /// triangle faces outwards.
    fn signed_volume(m: &Mesh) -> f32 {
        m.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| glam::Vec3::from_array(m.positions[v as usize]));
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    #[test]
    fn shapes_are_closed_and_face_outwards() {
        let s = uv_sphere(1.0, 32, 64);
        assert_eq!(s.triangles.len(), 2 * 64 * 31);
        let v = signed_volume(&s);
        assert!((v - 4.0 / 3.0 * std::f32::consts::PI).abs() < 0.03, "{v}");
        assert!((signed_volume(&cube(0.5)) - 1.0).abs() < 1e-5);
    }
}
