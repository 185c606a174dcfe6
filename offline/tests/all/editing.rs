//! Must-show tests of the editing algorithms (issue 6) on a synthetic flexing limb (~1,900
//! vertices): the Laplacian, the learned space, both editors, and space-time propagation.

use std::sync::Arc;

use faer::prelude::Solve;

use glam::DVec3;
use surfpack_offline::edit::basis::{stack, BasisCache, LearnedBasis};
use surfpack_offline::edit::laplacian_edit::{Constraints, LaplacianEditor};
use surfpack_offline::edit::learned_edit::{solve_in_space, LearnedEditor, SpaceRows};
use surfpack_offline::edit::propagate::Propagation;
use surfpack_offline::edit::sequence_edit::{edit_sequence, EditSettings, HandleMotion, KeyEdit};
use surfpack_offline::fixtures::limb::{self, LimbSpec};
use surfpack_offline::geometry::laplacian::{self, to_dvec3, TriangleGradients};
use surfpack_offline::geometry::measures::{edge_length_change, vertex_error, volume_change};
use surfpack_offline::Character;

fn limb() -> (LimbSpec, Character) {
    let spec = LimbSpec::default();
    (spec, limb::limb_character(&spec))
}

fn frame(c: &Character, f: usize) -> Vec<DVec3> {
    to_dvec3(&c.sequences[0].frames[f])
}

/// Base of the upper arm (fixed) and the hand (handle).
fn base_and_hand(spec: &LimbSpec) -> (Vec<usize>, Vec<usize>) {
    (
        limb::ring_vertices(spec, 0.0, 0.08),
        limb::ring_vertices(spec, 0.92, 1.0),
    )
}

#[test]
fn laplacian_is_the_cotangent_laplacian() {
    let (_, c) = limb();
    let x = frame(&c, 7); // a bent frame: non-trivial angles
    let grads = TriangleGradients::new(&x, &c.triangles);
    let l = grads.laplacian(&c.triangles, x.len());
    let cot = laplacian::cotangent_laplacian(&x, &c.triangles);
    // L = G^T A G with the sparse G and A, multiplied out by faer.
    let g = grads.gradient_matrix(&c.triangles, x.len());
    let a = grads.area_matrix();
    let gt = g.as_ref().transpose().to_col_major().unwrap();
    let par = faer::Par::Seq;
    use faer::sparse::linalg::matmul::sparse_sparse_matmul;
    let ag = sparse_sparse_matmul(a.as_ref(), g.as_ref(), 1.0, par).unwrap();
    let gtag = sparse_sparse_matmul(gt.as_ref(), ag.as_ref(), 1.0, par).unwrap();
    let (dl, dc, dg) = (l.to_dense(), cot.to_dense(), gtag.to_dense());
    let scale = (0..x.len()).map(|i| dc[(i, i)].abs()).fold(0.0, f64::max);
    let mut max_cot: f64 = 0.0;
    let mut max_gag: f64 = 0.0;
    let mut max_asym: f64 = 0.0;
    for i in 0..x.len() {
        for j in 0..x.len() {
            max_cot = max_cot.max((dl[(i, j)] - dc[(i, j)]).abs());
            max_gag = max_gag.max((dl[(i, j)] - dg[(i, j)]).abs());
            max_asym = max_asym.max((dl[(i, j)] - dl[(j, i)]).abs());
        }
    }
    println!(
        "|L - cot| max {max_cot:.2e}, |L - G^T A G| max {max_gag:.2e}, asymmetry {max_asym:.2e}, diag scale {scale:.2}"
    );
    assert!(
        max_cot < 1e-9 * scale,
        "L differs from the cotangent Laplacian by {max_cot}"
    );
    assert!(max_gag < 1e-9 * scale);
    assert!(max_asym < 1e-12 * scale);
    // Constants are in the kernel; the diagonal is positive.
    let ones = vec![1.0; x.len()];
    let l1 = laplacian::apply(&l, &ones);
    assert!(l1.iter().all(|v| v.abs() < 1e-10 * scale), "L 1 != 0");
    assert!((0..x.len()).all(|i| dl[(i, i)] > 0.0));
    // And differential coordinates are L applied per coordinate.
    let delta = laplacian::differential_coordinates(&l, &x);
    let lx = laplacian::apply(&l, &x.iter().map(|p| p.x).collect::<Vec<_>>());
    assert!(delta.iter().zip(&lx).all(|(d, e)| (d.x - e).abs() < 1e-12));
}

#[test]
fn learned_basis_is_orthonormal_and_spans_the_examples() {
    let (_, c) = limb();
    let reference = frame(&c, 0);
    let examples = c.sequences[0].frames.iter().map(|f| f.as_slice());
    let basis = LearnedBasis::learn(&reference, &c.triangles, examples, 0.95).unwrap();
    println!(
        "basis: {} components hold {:.3} of the variance of {} frames",
        basis.len(),
        basis.kept_variance,
        basis.example_count
    );
    assert!(!basis.is_empty() && basis.len() < basis.example_count);
    assert!(basis.kept_variance >= 0.95);
    let e = basis.matrix();
    let gram = e.transpose() * e;
    for i in 0..basis.len() {
        for j in 0..basis.len() {
            let expect = if i == j { 1.0 } else { 0.0 };
            assert!(
                (gram[(i, j)] - expect).abs() < 1e-9,
                "E^T E[{i},{j}] = {}",
                gram[(i, j)]
            );
        }
    }
    // A frame's differential coordinates are close to their projection on the space.
    let lap = laplacian::laplacian(&reference, &c.triangles);
    let delta = stack(&laplacian::differential_coordinates(&lap, &frame(&c, 9)));
    let projected = basis.project(&delta);
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let residual: Vec<f64> = delta.iter().zip(&projected).map(|(a, b)| a - b).collect();
    let centred: Vec<f64> = delta.iter().zip(&basis.mean).map(|(a, b)| a - b).collect();
    println!(
        "projection residual {:.3} of the centred norm",
        norm(&residual) / norm(&centred)
    );
    assert!(norm(&residual) < 0.35 * norm(&centred));
}

#[test]
fn learned_solve_is_exact() {
    // The Woodbury solve equals a dense solve of (S - B B^T) X = L P delta_bar + Wc^2 Xc.
    let spec = LimbSpec {
        rings: 12,
        segments: 8,
        frames: 10,
        ..LimbSpec::default()
    };
    let c = limb::limb_character(&spec);
    let reference = frame(&c, 2);
    let n = reference.len();
    let basis = Arc::new(
        LearnedBasis::learn(
            &reference,
            &c.triangles,
            c.sequences[0].frames.iter().map(|f| f.as_slice()),
            0.95,
        )
        .unwrap(),
    );
    let (fixed, hand) = base_and_hand(&spec);
    let constraints = Constraints::new(&fixed, 3.0, &hand, 5.0);
    let targets: Vec<DVec3> = constraints.vertices.iter().map(|&v| frame(&c, 6)[v]).collect();
    let editor = LearnedEditor::new(&reference, &c.triangles, basis.clone(), &constraints).unwrap();
    let x = editor.solve(&targets).unwrap();

    // Dense reference: minimise ||P (L X - delta_bar)||^2 + ||Wc (X - Xc)||^2 directly.
    let l = laplacian::laplacian(&reference, &c.triangles).to_dense();
    let dim = 3 * n;
    let big_l = faer::Mat::<f64>::from_fn(dim, dim, |i, j| if i / n == j / n { l[(i % n, j % n)] } else { 0.0 });
    let e = basis.matrix();
    let p = faer::Mat::<f64>::identity(dim, dim) - e * e.transpose();
    let mut w2 = faer::Mat::<f64>::zeros(dim, dim);
    let mut rhs = faer::Mat::<f64>::zeros(dim, 1);
    for ((&v, &w), t) in constraints.vertices.iter().zip(&constraints.weights).zip(&targets) {
        for (cix, value) in [t.x, t.y, t.z].into_iter().enumerate() {
            w2[(cix * n + v, cix * n + v)] = w * w;
            rhs[(cix * n + v, 0)] = w * w * value;
        }
    }
    let mean = faer::Mat::<f64>::from_fn(dim, 1, |i, _| basis.mean[i]);
    let k = &big_l * &p * &big_l + &w2;
    let rhs = &rhs + &big_l * &p * &mean;
    let dense = k.as_ref().llt(faer::Side::Lower).unwrap().solve(rhs.as_ref());
    let mut max: f64 = 0.0;
    for v in 0..n {
        for cix in 0..3 {
            max = max.max((x[v][cix] - dense[(cix * n + v, 0)]).abs());
        }
    }
    println!("Woodbury vs dense solve: max difference {max:.2e}");
    assert!(max < 1e-8, "Woodbury solve differs from the dense solve by {max}");
    // The one-frame form (half solves, no stored Z) gives the same solution.
    let once = solve_in_space(editor.system(), &SpaceRows::from_basis(&basis), &targets).unwrap();
    let mut max_once: f64 = 0.0;
    for v in 0..n {
        for cix in 0..3 {
            max_once = max_once.max((once[v][cix] - dense[(cix * n + v, 0)]).abs());
        }
    }
    println!("half-solve form vs dense solve: max difference {max_once:.2e}");
    assert!(
        max_once < 1e-8,
        "solve_in_space differs from the dense solve by {max_once}"
    );
}

#[test]
fn handles_reach_their_targets() {
    let (spec, c) = limb();
    let key = frame(&c, 3);
    let (fixed, hand) = base_and_hand(&spec);
    let constraints = Constraints::new(&fixed, 10.0, &hand, 10.0);
    let offset = DVec3::new(0.25, -0.1, 0.1);
    let targets: Vec<DVec3> = constraints
        .vertices
        .iter()
        .map(|&v| if hand.contains(&v) { key[v] + offset } else { key[v] })
        .collect();
    let mut cache = BasisCache::new(0.95);
    let learned = LearnedEditor::new(&key, &c.triangles, cache.get(&c, 0, 3).unwrap(), &constraints).unwrap();
    let plain = LaplacianEditor::new(&key, &c.triangles, &constraints).unwrap();
    for (name, x) in [
        ("learned", learned.solve(&targets).unwrap()),
        ("plain", plain.solve(&targets).unwrap()),
    ] {
        let worst = constraints
            .vertices
            .iter()
            .zip(&targets)
            .map(|(&v, t)| x[v].distance(*t))
            .fold(0.0, f64::max);
        println!(
            "{name}: largest constraint miss {worst:.4} for an offset of {:.3} (limb length 2)",
            offset.length()
        );
        // Tolerance: 5% of the drag distance.
        assert!(worst < 0.05 * offset.length(), "{name} misses a target by {worst}");
    }
}

#[test]
fn learned_editing_reconstructs_another_captured_frame() {
    // Edit flex frame 2 (nearly straight) with constraints taken from flex frame 12 (elbow at
    // 108 degrees): the shoulder and hand rings only. The space is learned from both sequences.
    let (spec, c) = limb();
    let (key, goal) = (frame(&c, 2), frame(&c, 12));
    let (fixed, hand) = base_and_hand(&spec);
    let constraints = Constraints::new(&fixed, 10.0, &hand, 10.0);
    let targets: Vec<DVec3> = constraints.vertices.iter().map(|&v| goal[v]).collect();
    let plain = LaplacianEditor::new(&key, &c.triangles, &constraints).unwrap();
    let (p_max, p_rms) = vertex_error(&plain.solve(&targets).unwrap(), &goal);
    println!(
        "reconstruction of flex frame 12 from {} constraints, errors in bbox diagonals:",
        constraints.len()
    );
    println!("  plain Laplacian (4 rotation updates): max {p_max:.4} rms {p_rms:.4}");
    let mut errors = Vec::new();
    for variance in [0.95, 0.99] {
        let mut cache = BasisCache::new(variance);
        let basis = cache.get(&c, 0, 2).unwrap();
        let components = basis.len();
        let learned = LearnedEditor::new(&key, &c.triangles, basis, &constraints).unwrap();
        let (l_max, l_rms) = vertex_error(&learned.solve(&targets).unwrap(), &goal);
        println!("  learned, {variance} variance ({components} components): max {l_max:.4} rms {l_rms:.4}");
        errors.push((l_max, l_rms));
    }
    let (l_max, l_rms) = errors[0];
    assert!(
        l_rms < 0.3 * p_rms && l_max < 0.3 * p_max,
        "learned editing (default variance) is not far closer"
    );
    assert!(
        errors[1].1 < 0.5 * l_rms,
        "more variance kept should reconstruct closer"
    );
}

/// Frame 0 (straight) with the hand dragged to where frame 12 (108 degree elbow) has it.
fn large_edit(spec: &LimbSpec, c: &Character, learned: bool, propagation: Propagation) -> Vec<Vec<[f32; 3]>> {
    let (fixed, hand) = base_and_hand(spec);
    let goal = frame(c, 12);
    let key = KeyEdit {
        frame: 0,
        window: 6,
        fixed,
        handles: hand.clone(),
        motion: HandleMotion::Targets(hand.iter().map(|&v| goal[v]).collect()),
    };
    let settings = EditSettings {
        learned,
        propagation,
        ..EditSettings::default()
    };
    edit_sequence(c, 0, &[key], &settings, &mut BasisCache::new(0.95)).unwrap()
}

#[test]
fn large_edit_preserves_shape_with_learned_space_and_nonlinear_propagation() {
    let (spec, c) = limb();
    let original = &c.sequences[0].frames;
    let learned = large_edit(&spec, &c, true, Propagation::Nonlinear);
    let plain = large_edit(&spec, &c, false, Propagation::Nonlinear);
    let linear = large_edit(&spec, &c, true, Propagation::Linear);
    let shape = |edited: &[[f32; 3]], f: usize| {
        let (o, e) = (to_dvec3(&original[f]), to_dvec3(edited));
        let (mean, max) = edge_length_change(&o, &e, &c.triangles);
        (mean, max, volume_change(&o, &e, &c.triangles))
    };
    // The captured frame in the dragged-to pose is the reference for the key frame: the capture
    // itself stretches the outer elbow and grows the muscle, so "preserved" means "like it".
    let goal = &original[12];
    let versus_goal = |edited: &[[f32; 3]]| {
        let (o, e) = (to_dvec3(goal), to_dvec3(edited));
        let (mean, max) = edge_length_change(&o, &e, &c.triangles);
        (mean, max, volume_change(&o, &e, &c.triangles))
    };
    let (lm, lx, lv) = versus_goal(&learned[0]);
    let (pm, px, pv) = versus_goal(&plain[0]);
    println!("key frame edit vs the captured pose: learned edge change mean {lm:.4} max {lx:.3} volume {lv:.4}; plain Laplacian mean {pm:.4} max {px:.3} volume {pv:.4}");
    let (lm0, _, lv0) = shape(&learned[0], 0);
    let (pm0, _, pv0) = shape(&plain[0], 0);
    println!("key frame edit vs the unedited frame: learned edge change mean {lm0:.4} volume {lv0:.4}; plain mean {pm0:.4} volume {pv0:.4}");
    assert!(
        lm < 0.5 * pm && lv < 0.5 * pv,
        "learned space does not preserve shape better"
    );

    // Over the window (frames 1-6 and 18-23 of the looping clip).
    let window: Vec<usize> = (1..=6).chain(18..24).collect();
    let avg = |frames: &[Vec<[f32; 3]>]| {
        let s: Vec<_> = window.iter().map(|&f| shape(&frames[f], f)).collect();
        let n = s.len() as f64;
        (
            s.iter().map(|v| v.0).sum::<f64>() / n,
            s.iter().map(|v| v.1).fold(0.0, f64::max),
            s.iter().map(|v| v.2).sum::<f64>() / n,
        )
    };
    let (nm, nx, nv) = avg(&learned);
    let (im, ix, iv) = avg(&linear);
    println!("window frames, whole mesh: nonlinear edge change mean {nm:.4} max {nx:.3} volume {nv:.4}; linear mean {im:.4} max {ix:.3} volume {iv:.4}");
    // The forearm is rigid in the capture: there any edge-length change is an artefact (linear
    // propagation moves the hand on a straight chord and shortens it).
    let forearm: Vec<[u32; 3]> = {
        let rings = limb::ring_vertices(&spec, 0.62, 0.9);
        c.triangles
            .iter()
            .copied()
            .filter(|t| t.iter().all(|v| rings.contains(&(*v as usize))))
            .collect()
    };
    let forearm_change = |frames: &[Vec<[f32; 3]>]| {
        window
            .iter()
            .map(|&f| edge_length_change(&to_dvec3(&original[f]), &to_dvec3(&frames[f]), &forearm).0)
            .sum::<f64>()
            / window.len() as f64
    };
    let (nf, lf) = (forearm_change(&learned), forearm_change(&linear));
    println!("window frames, forearm: nonlinear edge change mean {nf:.4}; linear {lf:.4}");
    assert!(
        nf < 0.5 * lf,
        "nonlinear propagation does not keep the forearm length better"
    );
    assert!(
        nm < im && nv < iv,
        "nonlinear propagation does not preserve shape better"
    );
}

#[test]
fn frames_outside_the_window_are_untouched_and_key_frame_is_the_edit() {
    let (spec, c) = limb();
    let (fixed, hand) = base_and_hand(&spec);
    let key = KeyEdit {
        frame: 10,
        window: 4,
        fixed: fixed.clone(),
        handles: hand.clone(),
        motion: HandleMotion::Offset(DVec3::new(0.0, 0.0, 0.3)),
    };
    for propagation in [Propagation::Linear, Propagation::Nonlinear, Propagation::Constraint] {
        let settings = EditSettings {
            propagation,
            ..EditSettings::default()
        };
        let mut cache = BasisCache::new(0.95);
        let frames = edit_sequence(&c, 0, std::slice::from_ref(&key), &settings, &mut cache).unwrap();
        let original = &c.sequences[0].frames;
        for f in 0..original.len() {
            if f.abs_diff(10) > 4 {
                assert_eq!(
                    frames[f], original[f],
                    "{propagation:?}: frame {f} outside the window changed"
                );
            } else {
                assert_ne!(
                    frames[f], original[f],
                    "{propagation:?}: frame {f} inside the window unchanged"
                );
            }
        }
        // The key frame is exactly the single-frame edit.
        let positions = frame(&c, 10);
        let (constraints, targets) =
            surfpack_offline::edit::sequence_edit::key_constraints(&key, &positions, &settings).unwrap();
        let alone = surfpack_offline::edit::sequence_edit::FrameSolver::new(&c, 0, &settings, &mut cache)
            .solve(10, &constraints, &targets)
            .unwrap();
        assert_eq!(
            frames[10],
            laplacian::to_f32_frame(&alone),
            "{propagation:?}: key frame is not the edited mesh"
        );
    }
}

#[test]
fn looping_window_wraps_and_bad_keys_are_errors() {
    let (spec, c) = limb();
    let (fixed, hand) = base_and_hand(&spec);
    let key = KeyEdit {
        frame: 1,
        window: 3,
        fixed,
        handles: hand,
        motion: HandleMotion::Offset(DVec3::new(0.1, 0.0, 0.0)),
    };
    let settings = EditSettings {
        propagation: Propagation::Linear,
        ..EditSettings::default()
    };
    let frames = edit_sequence(&c, 0, std::slice::from_ref(&key), &settings, &mut BasisCache::new(0.95)).unwrap();
    let original = &c.sequences[0].frames;
    // Frames 22, 23 (wrapping) and 0, 2, 3, 4 are in the window; 21 and 5 are not.
    for f in [22, 23, 0, 2, 3, 4] {
        assert_ne!(frames[f], original[f], "frame {f}");
    }
    for f in [21, 5] {
        assert_eq!(frames[f], original[f], "frame {f}");
    }
    let far = KeyEdit {
        frame: 99,
        ..key.clone()
    };
    assert!(edit_sequence(&c, 0, &[far], &settings, &mut BasisCache::new(0.95)).is_err());
    let twice = edit_sequence(
        &c,
        0,
        &[key.clone(), key.clone()],
        &settings,
        &mut BasisCache::new(0.95),
    );
    assert!(twice.is_err());
    let wrong = KeyEdit {
        motion: HandleMotion::Targets(vec![DVec3::ZERO]),
        ..key
    };
    assert!(edit_sequence(&c, 0, &[wrong], &settings, &mut BasisCache::new(0.95)).is_err());
}

#[test]
fn constraint_interpolation_keeps_constraints_on_their_paths() {
    let (spec, c) = limb();
    let (fixed, hand) = base_and_hand(&spec);
    let goal = frame(&c, 12);
    let key = KeyEdit {
        frame: 0,
        window: 5,
        fixed: fixed.clone(),
        handles: hand.clone(),
        motion: HandleMotion::Targets(hand.iter().map(|&v| goal[v]).collect()),
    };
    let run = |propagation| {
        let settings = EditSettings {
            propagation,
            ..EditSettings::default()
        };
        edit_sequence(&c, 0, std::slice::from_ref(&key), &settings, &mut BasisCache::new(0.95)).unwrap()
    };
    // The interpolated paths are the nonlinearly propagated positions of the constrained vertices.
    let paths = run(Propagation::Nonlinear);
    let constrained = run(Propagation::Constraint);
    let diag = surfpack_offline::geometry::measures::bbox_diagonal(&frame(&c, 0));
    let mut worst: f64 = 0.0;
    let mut moved: f64 = 0.0;
    for f in (1..=5).chain(19..24) {
        for &v in fixed.iter().chain(&hand) {
            let p = DVec3::from(paths[f][v].map(|x| x as f64));
            let q = DVec3::from(constrained[f][v].map(|x| x as f64));
            worst = worst.max(p.distance(q) / diag);
            moved = moved.max(p.distance(DVec3::from(c.sequences[0].frames[f][v].map(|x| x as f64))) / diag);
        }
    }
    println!("constraint interpolation: constrained vertices within {worst:.1e} of their paths (bbox diagonals); the paths move them up to {moved:.3}");
    assert!(moved > 0.1, "the edit should move the hand a long way");
    assert!(
        worst < 0.005,
        "constrained vertices leave their interpolated paths by {worst}"
    );
}

#[test]
fn learned_editing_on_the_horse_gallop() {
    // Real third-party data (three.js Horse, CC BY-NC-SA, testing only): skipped when absent.
    let Some(data) = surfpack_offline::fixtures::shared_data_dir() else {
        println!("note: shared/data not found, horse test skipped");
        return;
    };
    let path = data.join("threejs-horse-morph/Horse.glb");
    if !path.is_file() {
        println!("note: {} not found, horse test skipped", path.display());
        return;
    }
    let options = surfpack_offline::import::gltf::GltfOptions {
        fps: 30.0,
        looping: true,
        meshes: None,
        animation: None,
        ..Default::default()
    };
    let mut horse = surfpack_offline::import::gltf::load(&path, &options).unwrap();
    let tolerance = surfpack_offline::import::weld::default_tolerance(&horse);
    surfpack_offline::import::weld::weld(&mut horse, tolerance);
    let frames = horse.sequences[0].frames.len();
    let (k, g) = (0, frames / 2);
    let (key, goal) = (frame(&horse, k), frame(&horse, g));
    // Constraints from the other frame: every 12th vertex.
    let vertices: Vec<usize> = (0..horse.vertex_count).step_by(12).collect();
    let constraints = Constraints::new(&vertices, 10.0, &[], 10.0);
    let targets: Vec<DVec3> = vertices.iter().map(|&v| goal[v]).collect();
    let basis = BasisCache::new(0.95).get(&horse, 0, k).unwrap();
    let components = basis.len();
    let learned = LearnedEditor::new(&key, &horse.triangles, basis, &constraints)
        .unwrap()
        .solve(&targets)
        .unwrap();
    let plain = LaplacianEditor::new(&key, &horse.triangles, &constraints)
        .unwrap()
        .solve(&targets)
        .unwrap();
    let (l_max, l_rms) = vertex_error(&learned, &goal);
    let (p_max, p_rms) = vertex_error(&plain, &goal);
    println!(
        "horse ({} vertices, {frames} frames): frame {g} from frame {k} with {} constraints: learned ({components} components) rms {l_rms:.4} max {l_max:.4}; plain Laplacian rms {p_rms:.4} max {p_max:.4}",
        horse.vertex_count,
        constraints.len()
    );
    assert!(l_rms < 0.5 * p_rms, "learned editing is not closer on the horse");
}
