//! Does a skeleton fit a mesh? Its joints must lie inside the closed reference surface and its
//! size must match the mesh's: a skeleton in other units, or placed elsewhere, is refused with a
//! message that says which.

use super::skeleton::RigSkeleton;
use super::RigError;
use glam::DVec3;

/// Fraction of the joints that may lie outside the surface (joints at the very tips, such as a
/// head-top or toe-end joint, may poke out of a tight mesh).
pub const MAX_OUTSIDE_FRACTION: f64 = 0.2;
/// Accepted range of the skeleton's height over the mesh's.
pub const SCALE_RANGE: (f64, f64) = (0.5, 1.5);

/// Generalised winding number of a closed triangle mesh around `p`: about 1 inside, 0 outside
/// (the sum of the triangles' signed solid angles over 4 pi; Van Oosterom and Strackee's formula).
pub fn winding_number(positions: &[DVec3], triangles: &[[u32; 3]], p: DVec3) -> f64 {
    let mut total = 0.0;
    for t in triangles {
        let [a, b, c] = t.map(|v| positions[v as usize] - p);
        let (la, lb, lc) = (a.length(), b.length(), c.length());
        let numerator = a.dot(b.cross(c));
        let denominator = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
        total += 2.0 * numerator.atan2(denominator);
    }
    total / (4.0 * std::f64::consts::PI)
}

/// Checks that `skeleton` sits inside the closed mesh and has its size.
pub fn check_fit(positions: &[DVec3], triangles: &[[u32; 3]], skeleton: &RigSkeleton) -> Result<(), RigError> {
    let extent = |points: &mut dyn Iterator<Item = DVec3>| {
        let (lo, hi) = points.fold((DVec3::MAX, DVec3::MIN), |(lo, hi), p| (lo.min(p), hi.max(p)));
        hi - lo
    };
    let mesh = extent(&mut positions.iter().copied());
    let bones = extent(&mut skeleton.joints.iter().flat_map(|j| [j.rest, j.tail]));
    // Height (Y up) is the size a humanoid's skeleton and mesh share most closely.
    let ratio = bones.y / mesh.y.max(1e-12);
    if !(SCALE_RANGE.0..=SCALE_RANGE.1).contains(&ratio) {
        return Err(RigError::Scale {
            ratio,
            skeleton: bones.y,
            mesh: mesh.y,
        });
    }
    let outside: Vec<String> = skeleton
        .joints
        .iter()
        .filter(|j| winding_number(positions, triangles, j.rest) < 0.5)
        .map(|j| j.name.clone())
        .collect();
    if outside.len() as f64 > MAX_OUTSIDE_FRACTION * skeleton.len() as f64 {
        return Err(RigError::Outside {
            outside,
            joints: skeleton.len(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn winding_number_of_a_tetrahedron() {
        let p = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z];
        let t = vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]];
        assert!((winding_number(&p, &t, DVec3::splat(0.1)) - 1.0).abs() < 1e-9);
        assert!(winding_number(&p, &t, DVec3::splat(2.0)).abs() < 1e-9);
    }
}
