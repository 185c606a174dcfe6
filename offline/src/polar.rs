//! Polar decomposition `T = R S` of a 3x3 matrix (R a rotation, S symmetric), used to split
//! per-triangle deformation gradients into rotation and scale/shear (eq. 10-13 and the rotation
//! update of plain Laplacian editing).

use glam::DMat3;

/// Per-triangle deformation gradient: the linear map taking the rest triangle frame
/// (`triangle_frame` rows: two edges and the unit normal) to the deformed one.
pub fn deformation_gradient(rest_frame: &DMat3, deformed_frame: &DMat3) -> DMat3 {
    // Frames store the edges as rows: T * rest^T = deformed^T.
    deformed_frame.transpose() * rest_frame.transpose().inverse()
}

/// `T = R S`. Uses the scaled Newton iteration `R <- (g R + R^-T / g) / 2` (Higham), which
/// converges quadratically for any non-singular T. A T with negative determinant would give a
/// reflection; the triangle maps built here always have positive determinant (both frames are
/// right-handed), and a singular T returns the identity rotation.
pub fn polar_decomposition(t: &DMat3) -> (DMat3, DMat3) {
    let det = t.determinant();
    if !det.is_finite() || det.abs() < 1e-300 {
        return (DMat3::IDENTITY, *t);
    }
    let mut r = *t;
    for _ in 0..30 {
        let inv_t = r.inverse().transpose();
        let gamma = (frobenius(&inv_t) / frobenius(&r)).sqrt();
        let next = (r * gamma + inv_t * (1.0 / gamma)) * 0.5;
        let change = frobenius(&(next - r));
        r = next;
        if change < 1e-13 {
            break;
        }
    }
    let s = r.transpose() * *t;
    // Symmetrise away rounding.
    let s = (s + s.transpose()) * 0.5;
    (r, s)
}

fn frobenius(m: &DMat3) -> f64 {
    (m.x_axis.length_squared() + m.y_axis.length_squared() + m.z_axis.length_squared()).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DQuat, DVec3};

    #[test]
    fn recovers_rotation_and_stretch() {
        let rot = DMat3::from_quat(DQuat::from_axis_angle(DVec3::new(1.0, 2.0, -0.5).normalize(), 1.2));
        let stretch = DMat3::from_cols(
            DVec3::new(2.0, 0.3, 0.0),
            DVec3::new(0.3, 0.7, 0.1),
            DVec3::new(0.0, 0.1, 1.1),
        );
        let (r, s) = polar_decomposition(&(rot * stretch));
        assert!(
            (r - rot).abs().to_cols_array().iter().all(|d| *d < 1e-10),
            "{r:?} vs {rot:?}"
        );
        assert!((s - stretch).abs().to_cols_array().iter().all(|d| *d < 1e-10));
        assert!((r.determinant() - 1.0).abs() < 1e-12);
    }
}
