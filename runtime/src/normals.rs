//! Area-weighted vertex normals.

use glam::Vec3;

/// Writes unit, area-weighted vertex normals of `positions` into `out` (same length). Each
/// triangle adds its unnormalised cross product (twice its area times its normal) to its three
/// corners. Vertices on no triangle get +Y. Triangles must index below `positions.len()`, as a
/// validated pack guarantees.
pub fn vertex_normals(positions: &[[f32; 3]], triangles: impl IntoIterator<Item = [u32; 3]>, out: &mut [[f32; 3]]) {
    assert_eq!(positions.len(), out.len(), "one normal per position");
    out.fill([0.0; 3]);
    for [a, b, c] in triangles {
        let (a, b, c) = (a as usize, b as usize, c as usize);
        let pa = Vec3::from_array(positions[a]);
        let n = (Vec3::from_array(positions[b]) - pa).cross(Vec3::from_array(positions[c]) - pa);
        for v in [a, b, c] {
            out[v] = (Vec3::from_array(out[v]) + n).to_array();
        }
    }
    for n in out.iter_mut() {
        let v = Vec3::from_array(*n);
        *n = v.try_normalize().unwrap_or(Vec3::Y).to_array();
    }
}
