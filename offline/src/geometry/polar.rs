//! Polar decomposition `T = R S` of a 3x3 matrix (R a rotation, S symmetric), used to split
//! per-triangle deformation gradients into rotation and scale/shear (eq. 10-13 and the rotation
//! update of plain Laplacian editing), and the rotation nearest to any 3x3 matrix.

use glam::{DMat3, DQuat, DVec3};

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
    let r = polar_rotation(t);
    let s = r.transpose() * *t;
    // Symmetrise away rounding.
    let s = (s + s.transpose()) * 0.5;
    (r, s)
}

/// The rotation `R` maximising `trace(R^T M)`: the polar rotation of `M` when `det M > 0`,
/// and still a proper rotation, varying continuously with `M`, when `det M <= 0` (where the
/// polar factor jumps to a reflection). Horn's method: the eigenvector of the largest
/// eigenvalue of a symmetric 4x4 matrix, by Jacobi rotations. Returned with `w >= 0`.
pub fn closest_rotation(m: &DMat3) -> DQuat {
    // s[i][j] = m[j][i] in row/column terms: Horn's S = sum a b^T for M = sum b a^T.
    let c = m.to_cols_array_2d(); // c[col][row]
    let s = |i: usize, j: usize| c[i][j];
    let (sxx, sxy, sxz) = (s(0, 0), s(0, 1), s(0, 2));
    let (syx, syy, syz) = (s(1, 0), s(1, 1), s(1, 2));
    let (szx, szy, szz) = (s(2, 0), s(2, 1), s(2, 2));
    let mut n = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let mut v = [[0.0f64; 4]; 4];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    let scale: f64 = n.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
    if !(scale.is_finite() && scale > 0.0) {
        return DQuat::IDENTITY;
    }
    for _ in 0..32 {
        let off: f64 = (0..4)
            .flat_map(|p| (p + 1..4).map(move |q| (p, q)))
            .map(|(p, q)| n[p][q] * n[p][q])
            .sum();
        if off.sqrt() <= 1e-15 * scale {
            break;
        }
        for p in 0..4 {
            for q in p + 1..4 {
                if n[p][q].abs() <= 1e-300 {
                    continue;
                }
                // Zero n[p][q] with a plane rotation (Golub & Van Loan, symmetric Schur).
                let theta = (n[q][q] - n[p][p]) / (2.0 * n[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let cs = 1.0 / (t * t + 1.0).sqrt();
                let sn = t * cs;
                for row in n.iter_mut() {
                    let (a, b) = (row[p], row[q]);
                    row[p] = cs * a - sn * b;
                    row[q] = sn * a + cs * b;
                }
                let (np, nq) = (n[p], n[q]);
                for k in 0..4 {
                    n[p][k] = cs * np[k] - sn * nq[k];
                    n[q][k] = sn * np[k] + cs * nq[k];
                }
                for row in v.iter_mut() {
                    let (a, b) = (row[p], row[q]);
                    row[p] = cs * a - sn * b;
                    row[q] = sn * a + cs * b;
                }
            }
        }
    }
    let best = (0..4).max_by(|&a, &b| n[a][a].total_cmp(&n[b][b])).unwrap_or(0);
    let (w, x, y, z) = (v[0][best], v[1][best], v[2][best], v[3][best]);
    let q = DQuat::from_xyzw(x, y, z, w).normalize();
    if q.w < 0.0 {
        -q
    } else {
        q
    }
}

/// [`closest_rotation`] as a matrix, faster: Newton's method on the rotations (a few 3x3
/// products a step) from the identity, Horn's 4x4 eigenproblem only where Newton gives up (a
/// start too far from the answer, or a map at a fold, where the maximiser is not unique). The
/// two agree to rounding where both apply.
pub fn closest_rotation_matrix(m: &DMat3) -> DMat3 {
    closest_rotation_matrix_near(m, &DMat3::IDENTITY)
}

/// [`closest_rotation_matrix`], given a rotation `near` the answer (the same ring's rotation in
/// the previous frame): Newton on the rotations from `near` takes a few steps. It maximises
/// `trace(R^T M)` over the rotations whatever the sign of `det M`, so a nearly flat ring whose
/// `M` is folded or all but (`det M` below 1e-9 `|M|^3`, about one ring in ten on the performer:
/// it changes sign with the ring's small out-of-plane part) takes it too instead of Horn's 4x4 eigenproblem, which made up about
/// 40% of the rotations' time (1.65 -> 1.02 ms per frame at 8,234 vertices). Where Newton gives
/// up, the polar rotation (`near * polar(near^T M) = polar(M)`, for `det M > 0`) or Horn.
pub fn closest_rotation_matrix_near(m: &DMat3, near: &DMat3) -> DMat3 {
    let size = frobenius(m);
    if !(size.is_finite() && size > 0.0) {
        return DMat3::from_quat(closest_rotation(m));
    }
    if let Some(r) = newton_on_rotations(m, near) {
        return r;
    }
    if m.determinant() > 1e-9 * size * size * size {
        *near * polar_rotation(&(near.transpose() * *m))
    } else {
        DMat3::from_quat(closest_rotation(m))
    }
}

/// The maximiser of `trace(R^T M)` by Newton's method on the rotations, from `start`: with
/// `Y = R^T M`, `f(R exp[w]) = f(R) + g.w - w^T H w / 2 + ...` where `g` is the axial vector of
/// `Y - Y^T` and `H = trace(Y) I - sym(Y)`, so each step turns `R` by `H^-1 g` (quadratic
/// convergence; about three 3x3 products a step). Started from the previous frame's rotation a
/// ring took 2.9 steps on average (counted at 8,234 vertices, stopping at 1e-9 rad), where the
/// polar iteration from `start^T M` converges slowly because a nearly flat ring's `M` is nearly
/// singular; the skeleton-driven rotations went from 3.8-4.0 to 1.5-2.1 ms per frame. `None`
/// where `start` is too far for Newton (a step over a radian, or `H` not positive definite: not
/// near the maximum), so the caller falls back to the polar iteration.
fn newton_on_rotations(m: &DMat3, start: &DMat3) -> Option<DMat3> {
    let mut r = *start;
    for _ in 0..8 {
        let y = r.transpose() * *m;
        // y.col(j)[i] is Y_ij.
        let (c0, c1, c2) = (y.x_axis, y.y_axis, y.z_axis);
        let g = DVec3::new(c1.z - c2.y, c2.x - c0.z, c0.y - c1.x);
        let trace = c0.x + c1.y + c2.z;
        let sym = (y + y.transpose()) * 0.5;
        let h = DMat3::from_diagonal(DVec3::splat(trace)) - sym;
        // Positive definite: the leading minors are positive.
        let minor = h.x_axis.x * h.y_axis.y - h.y_axis.x * h.x_axis.y;
        let det = h.determinant();
        if !(h.x_axis.x > 0.0 && minor > 0.0 && det > 0.0) {
            return None;
        }
        let w = h.inverse() * g;
        let angle = w.length();
        if angle.is_nan() || angle >= 1.0 {
            return None;
        }
        // The rotation of the unit quaternion (1, w/2) normalised: exp([w]) to second order
        // (its angle is 2 atan(|w| / 2)), enough for Newton's quadratic convergence, without
        // trigonometry.
        let (x, yq, z) = (w.x * 0.5, w.y * 0.5, w.z * 0.5);
        let k = 2.0 / (1.0 + x * x + yq * yq + z * z);
        let turn = DMat3::from_cols(
            DVec3::new(1.0 - k * (yq * yq + z * z), k * (x * yq + z), k * (x * z - yq)),
            DVec3::new(k * (x * yq - z), 1.0 - k * (x * x + z * z), k * (yq * z + x)),
            DVec3::new(k * (x * z + yq), k * (yq * z - x), 1.0 - k * (x * x + yq * yq)),
        );
        r *= turn;
        // The next step would be about angle^2 (times H's condition): below 1e-12.
        if angle < 1e-7 {
            return Some(r);
        }
    }
    None
}

/// The rotation of `T = R S` for `det T > 0` ([`polar_decomposition`] without S).
fn polar_rotation(t: &DMat3) -> DMat3 {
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
    r
}

fn frobenius(m: &DMat3) -> f64 {
    (m.x_axis.length_squared() + m.y_axis.length_squared() + m.z_axis.length_squared()).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_rotation_is_the_polar_rotation_and_stays_proper_through_a_fold() {
        let rot = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, -0.5).normalize(), 2.9);
        let stretch = DMat3::from_cols(
            DVec3::new(2.0, 0.3, 0.0),
            DVec3::new(0.3, 0.7, 0.1),
            DVec3::new(0.0, 0.1, 1.1),
        );
        let m = DMat3::from_quat(rot) * stretch;
        let (polar, _) = polar_decomposition(&m);
        let q = closest_rotation(&m);
        assert!(
            q.dot(DQuat::from_mat3(&polar)).abs() > 1.0 - 1e-12,
            "{q:?} vs {polar:?}"
        );
        assert!(q.dot(rot).abs() > 1.0 - 1e-12, "{q:?} vs {rot:?}");
        // Squash the third axis through zero: det M changes sign, the polar factor becomes a
        // reflection, the nearest rotation moves continuously (here: not at all).
        let mut previous = None;
        for k in -10..=10 {
            let squash = DMat3::from_diagonal(DVec3::new(1.5, 1.0, k as f64 * 0.05));
            let q = closest_rotation(&(DMat3::from_quat(rot) * squash));
            assert!((DMat3::from_quat(q).determinant() - 1.0).abs() < 1e-9);
            assert!(q.dot(rot).abs() > 1.0 - 1e-9, "squash {k}: {q:?}");
            if let Some(p) = previous {
                assert!(q.dot(p).abs() > 1.0 - 1e-9);
            }
            previous = Some(q);
        }
        let (reflection, _) =
            polar_decomposition(&(DMat3::from_quat(rot) * DMat3::from_diagonal(DVec3::new(1.5, 1.0, -0.5))));
        assert!(
            reflection.determinant() < 0.0,
            "the polar factor of a folded map is a reflection"
        );
    }

    #[test]
    fn the_fast_path_agrees_with_horn_on_either_side_of_its_threshold() {
        let rot = DQuat::from_axis_angle(DVec3::new(-0.3, 1.0, 0.4).normalize(), 1.7);
        let flat = [1e-3, 1e-5, 1e-7, 1e-9, -1e-9, -1e-7, -1e-5, -1e-3];
        for z in (0..=40).map(|k| 1.0 - k as f64 * 0.05).chain(flat) {
            // From well proper (det ~ 1) through nearly flat (a one-ring) and the threshold
            // (det = 1e-9 |M|^3) to folded.
            let m = DMat3::from_quat(rot)
                * DMat3::from_cols(
                    DVec3::new(1.3, 0.2, 0.0),
                    DVec3::new(0.1, 0.9, 0.05),
                    DVec3::new(0.0, 0.02, z),
                );
            let fast = closest_rotation_matrix(&m);
            let horn = DMat3::from_quat(closest_rotation(&m));
            let gap = (fast - horn).abs().to_cols_array().into_iter().fold(0.0, f64::max);
            assert!(gap < 1e-9, "z = {z}: {gap}");
            assert!((fast.determinant() - 1.0).abs() < 1e-12);
            // Started from a rotation near the answer, or far from it: the same rotation.
            for near in [rot * DQuat::from_rotation_x(0.1), DQuat::from_rotation_y(2.5)] {
                let warm = closest_rotation_matrix_near(&m, &DMat3::from_quat(near));
                let gap = (warm - horn).abs().to_cols_array().into_iter().fold(0.0, f64::max);
                assert!(gap < 1e-9, "z = {z}, near {near:?}: {gap}");
            }
        }
    }

    #[test]
    fn newton_finds_the_rotation_of_a_folded_ring_from_a_near_start() {
        // A nearly flat ring folded by its small out-of-plane part (det M < 0): the maximiser is
        // still a rotation, which Newton reaches from the previous frame's without Horn.
        let rot = DQuat::from_axis_angle(DVec3::new(0.6, -0.2, 1.0).normalize(), 0.9);
        for z in [-1e-9, -1e-7, -1e-5, -1e-3, -0.05, -0.3] {
            let m = DMat3::from_quat(rot)
                * DMat3::from_cols(
                    DVec3::new(1.1, 0.1, 0.0),
                    DVec3::new(-0.2, 0.8, 0.03),
                    DVec3::new(0.0, 0.0, z),
                );
            assert!(m.determinant() < 0.0);
            let horn = DMat3::from_quat(closest_rotation(&m));
            let near = DMat3::from_quat(rot * DQuat::from_rotation_z(0.05));
            let newton = newton_on_rotations(&m, &near).expect("Newton converges near the answer");
            let gap = (newton - horn).abs().to_cols_array().into_iter().fold(0.0, f64::max);
            assert!(gap < 1e-9, "z = {z}: {gap}");
            assert!((newton.determinant() - 1.0).abs() < 1e-12);
        }
    }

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
