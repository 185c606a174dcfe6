//! gltfpack output against its source: `KHR_mesh_quantization` + `EXT_meshopt_compression`
//! (`gltfpack -cc`, with the QUATERNION and EXPONENTIAL filters) of the skinned Fox, and
//! `KHR_meshopt_compression` (`gltfpack -c -ce khr`) of the synthetic morph/skin/rigid scene.
//!
//! gltfpack reorders and deduplicates vertices and triangles (vertex cache and fetch
//! optimization), so vertices are matched by their whole trajectory: each decoded vertex to the
//! source vertex whose positions over every baked frame are nearest. Then every frame of every
//! animation, every UV and every triangle (with its winding) must agree within what gltfpack's
//! quantization allows.

use surfpack_offline::import::gltf::{load, GltfOptions};
use surfpack_offline::Character;
use surfpack_tests::{diagonal, repo_data};

/// Per-frame positions of vertex `v` over the first `frames[s]` frames of each sequence `s`,
/// concatenated.
fn trajectory(c: &Character, frames: &[usize], v: usize) -> Vec<f32> {
    c.sequences
        .iter()
        .zip(frames)
        .flat_map(|(s, &n)| s.frames[..n].iter().flat_map(move |f| f[v]))
        .collect()
}

struct Comparison {
    /// Largest coordinate error over every vertex and frame.
    position: f32,
    /// Largest coordinate error at the first frame of the first sequence.
    first_frame: f32,
    /// Largest UV component error.
    uv: f32,
    diagonal: f32,
}

/// Matches `decoded`'s vertices to `source`'s (module docs), checks the triangles are the same
/// set with the same winding, and measures positions and UVs.
fn compare(source: &Character, decoded: &Character) -> Comparison {
    let names = |c: &Character| c.sequences.iter().map(|s| s.name.clone()).collect::<Vec<_>>();
    assert_eq!(names(source), names(decoded), "the same animations");
    // gltfpack resamples animations at 30 Hz and rounds a clip's length up to that grid (the
    // Fox's 0.708 s Walk becomes 0.733 s): one frame more at most, past the source's end.
    let frames: Vec<usize> = source
        .sequences
        .iter()
        .zip(&decoded.sequences)
        .map(|(a, b)| {
            assert!(
                b.frames.len().abs_diff(a.frames.len()) <= 1,
                "{}: {} vs {} frames",
                a.name,
                a.frames.len(),
                b.frames.len()
            );
            a.frames.len().min(b.frames.len())
        })
        .collect();
    let src: Vec<Vec<f32>> = (0..source.vertex_count)
        .map(|v| trajectory(source, &frames, v))
        .collect();
    let uv = |c: &Character, v: usize| c.render.as_ref().and_then(|r| r.uvs.as_ref()).map(|u| u[v]);
    // The first source vertex with the same trajectory and UV stands for all its copies (the Fox
    // is a triangle soup: each corner is its own vertex).
    let canonical: Vec<usize> = (0..source.vertex_count)
        .map(|v| {
            (0..=v)
                .find(|&w| src[w] == src[v] && uv(source, w) == uv(source, v))
                .unwrap()
        })
        .collect();
    let mut worst = Comparison {
        position: 0.0,
        first_frame: 0.0,
        uv: 0.0,
        diagonal: diagonal(&source.sequences[0].frames[0]),
    };
    let mut matched = Vec::with_capacity(decoded.vertex_count);
    for v in 0..decoded.vertex_count {
        let t = trajectory(decoded, &frames, v);
        let d2 = |w: usize| -> f32 {
            let pos: f32 = src[w].iter().zip(&t).map(|(a, b)| (a - b) * (a - b)).sum();
            let uv = match (uv(source, w), uv(decoded, v)) {
                (Some(a), Some(b)) => (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2),
                _ => 0.0,
            };
            pos + uv * worst.diagonal * worst.diagonal
        };
        let best = (0..source.vertex_count)
            .filter(|&w| canonical[w] == w)
            .min_by(|&a, &b| d2(a).total_cmp(&d2(b)))
            .unwrap();
        let err = src[best].iter().zip(&t).fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
        worst.position = worst.position.max(err);
        let first = src[best][..3]
            .iter()
            .zip(&t)
            .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
        worst.first_frame = worst.first_frame.max(first);
        if let (Some(a), Some(b)) = (uv(source, best), uv(decoded, v)) {
            worst.uv = worst.uv.max((a[0] - b[0]).abs()).max((a[1] - b[1]).abs());
        }
        matched.push(best);
    }
    // Triangles as sets of canonical corners, each rotated to start at its smallest index (the
    // winding is kept).
    let key = |t: [usize; 3]| {
        let r = (0..3).min_by_key(|&k| t[k]).unwrap();
        [t[r], t[(r + 1) % 3], t[(r + 2) % 3]]
    };
    let mut a: Vec<[usize; 3]> = source
        .triangles
        .iter()
        .map(|t| key(t.map(|i| canonical[i as usize])))
        .collect();
    let mut b: Vec<[usize; 3]> = decoded
        .triangles
        .iter()
        .map(|t| key(t.map(|i| matched[i as usize])))
        .collect();
    a.sort();
    b.sort();
    let differ = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    assert!(
        a.len() == b.len() && differ == 0,
        "the same triangles with the same winding: {} vs {} triangles, {differ} differ",
        a.len(),
        b.len()
    );
    worst
}

fn options() -> GltfOptions {
    GltfOptions {
        fps: 30.0,
        looping: true,
        ..GltfOptions::default()
    }
}

/// `c` with only the sequences named in `names`.
fn keep(mut c: Character, names: &[&str]) -> Character {
    c.sequences.retain(|s| names.contains(&s.name.as_str()));
    c
}

/// Half a step of gltfpack's default 12-bit texture coordinates over a unit range (`-vt 12`),
/// plus f32 rounding of the dequantization.
const UV_BOUND: f32 = 0.5 / 4095.0 + 1e-6;

/// What gltfpack's default quantization may move a vertex, as a fraction of the bounding-box
/// diagonal. The dominant term is the 12-bit rotations (`-ar 12`): three quaternion components
/// each off by up to half a step of 1/(sqrt 2 * 2047) turn a joint by at most
/// 2 * sqrt(3) * 0.5 / (sqrt 2 * 2047) = 6.0e-4 rad, which moves a point at most 6.0e-4 of its
/// distance from the joint, itself under the diagonal; the 14-bit positions (`-vp 14`, half a
/// step is 3e-5 of the extent) and 8-bit morph weights (1/510 of a delta) add less. 1e-3 leaves
/// room for two such joints on one chain; a wrong decoder (a filter misapplied, a stream
/// misread) is off by a large part of the diagonal.
const QUANTIZED_BOUND: f32 = 1e-3;

#[test]
fn fox_meshopt_cc_matches_the_source_within_gltfpack_quantization() {
    // `gltfpack -cc` with its defaults: EXT_meshopt_compression with the QUATERNION filter on
    // rotations and EXPONENTIAL on translations, TRIANGLES indices, a fallback buffer with no
    // data, KHR_mesh_quantization attributes and animations resampled at 30 Hz.
    let source = load(&repo_data("Fox.glb"), &options()).unwrap();
    let decoded = load(&repo_data("Fox.meshopt.glb"), &options()).unwrap();
    assert!(
        decoded.vertex_count < source.vertex_count,
        "gltfpack merged the soup's copies"
    );
    assert!(
        decoded.render.as_ref().unwrap().texture.is_some(),
        "the texture comes through"
    );
    let c = compare(&source, &decoded);
    println!(
        "Fox -cc: position error {} ({:.2e} of the diagonal {}), UV error {}",
        c.position,
        c.position / c.diagonal,
        c.diagonal,
        c.uv
    );
    assert!(
        c.position <= QUANTIZED_BOUND * c.diagonal,
        "{} of {}",
        c.position,
        c.diagonal
    );
    assert!(c.uv <= UV_BOUND, "UV error {}", c.uv);
}

#[test]
fn synthetic_meshopt_with_float_geometry_is_the_source() {
    // `gltfpack -c -noq -af 0`: float positions, morph deltas, skin weights (EXT, no filters),
    // keys as authored. gltfpack still quantizes animation outputs (weights to u8, rotations to
    // i16), but at t = 0 of `linear` every stored key is exact (weights 0, identity rotations),
    // so that frame must be the source up to f32 rounding; the rest within the quantization.
    // `cubic` is left out (see the KHR test below).
    let clips = ["linear", "step"];
    let source = keep(load(&repo_data("synthetic.gltf"), &options()).unwrap(), &clips);
    let decoded = keep(load(&repo_data("synthetic.meshopt.glb"), &options()).unwrap(), &clips);
    let c = compare(&source, &decoded);
    println!(
        "synthetic -c -noq: first frame error {}, position error {} ({:.2e} of the diagonal {})",
        c.first_frame,
        c.position,
        c.position / c.diagonal,
        c.diagonal
    );
    assert!(
        c.first_frame <= 2e-6 * c.diagonal,
        "{} of {}",
        c.first_frame,
        c.diagonal
    );
    assert!(
        c.position <= QUANTIZED_BOUND * c.diagonal,
        "{} of {}",
        c.position,
        c.diagonal
    );
}

#[test]
fn synthetic_khr_meshopt_matches_the_source_within_gltfpack_quantization() {
    // `gltfpack -c -ce khr -af 0`: KHR_meshopt_compression over quantized morph targets (i16
    // deltas, u8 weights), a skin and a rigid part. The `cubic` clip is left out: gltfpack
    // stores morph weights as unsigned normalized bytes, which cannot hold that track's -1.0
    // out-tangent, so gltfpack itself changes that curve (by 0.08 here), not the decoding.
    let clips = ["linear", "step"];
    let source = keep(load(&repo_data("synthetic.gltf"), &options()).unwrap(), &clips);
    let decoded = keep(
        load(&repo_data("synthetic.meshopt-khr.glb"), &options()).unwrap(),
        &clips,
    );
    let c = compare(&source, &decoded);
    println!(
        "synthetic -c -ce khr: position error {} ({:.2e} of the diagonal {})",
        c.position,
        c.position / c.diagonal,
        c.diagonal
    );
    assert!(
        c.position <= QUANTIZED_BOUND * c.diagonal,
        "{} of {}",
        c.position,
        c.diagonal
    );
}
