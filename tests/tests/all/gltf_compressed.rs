//! gltfpack output against its source: `KHR_mesh_quantization` + `EXT_meshopt_compression`
//! (`gltfpack -cc`, with the QUATERNION and EXPONENTIAL filters) of the skinned Fox, and
//! `KHR_meshopt_compression` (`gltfpack -c -ce khr`) and `KHR_mesh_quantization` alone (plain
//! `gltfpack`) of the synthetic morph/skin/rigid scene, and broken or mutated compressed views.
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
    /// Largest colour channel error (when both have colours).
    color: f32,
    diagonal: f32,
}

/// Matches `decoded`'s vertices to `source`'s (module docs), checks the triangles are the same
/// set with the same winding, and measures positions, UVs and colours.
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
    // UVs and colours take part only when both have them (gltfpack drops texture coordinates
    // no texture uses, as in the Horse, unless given -kv).
    let uvs_in_both = [source, decoded]
        .iter()
        .all(|c| c.render.as_ref().is_some_and(|r| r.uvs.is_some()));
    let colors_in_both = [source, decoded]
        .iter()
        .all(|c| c.render.as_ref().is_some_and(|r| r.colors.is_some()));
    let uv = |c: &Character, v: usize| {
        c.render
            .as_ref()
            .and_then(|r| r.uvs.as_ref())
            .filter(|_| uvs_in_both)
            .map(|u| u[v])
    };
    let color = |c: &Character, v: usize| {
        c.render
            .as_ref()
            .and_then(|r| r.colors.as_ref())
            .filter(|_| colors_in_both)
            .map(|k| k[v])
    };
    let attributes = |c: &Character, v: usize| -> Vec<f32> {
        let mut a = uv(c, v).map(|u| u.to_vec()).unwrap_or_default();
        a.extend(color(c, v).unwrap_or_default());
        a
    };
    // The first source vertex with the same trajectory and attributes stands for all its
    // copies (the Fox is a triangle soup: each corner is its own vertex).
    let canonical: Vec<usize> = (0..source.vertex_count)
        .map(|v| {
            (0..=v)
                .find(|&w| src[w] == src[v] && attributes(source, w) == attributes(source, v))
                .unwrap()
        })
        .collect();
    let mut worst = Comparison {
        position: 0.0,
        first_frame: 0.0,
        uv: 0.0,
        color: 0.0,
        diagonal: diagonal(&source.sequences[0].frames[0]),
    };
    let mut matched = Vec::with_capacity(decoded.vertex_count);
    for v in 0..decoded.vertex_count {
        let t = trajectory(decoded, &frames, v);
        let d2 = |w: usize| -> f32 {
            let pos: f32 = src[w].iter().zip(&t).map(|(a, b)| (a - b) * (a - b)).sum();
            let attr: f32 = attributes(source, w)
                .iter()
                .zip(&attributes(decoded, v))
                .map(|(a, b)| (a - b) * (a - b))
                .sum();
            pos + attr * worst.diagonal * worst.diagonal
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
        if let (Some(a), Some(b)) = (color(source, best), color(decoded, v)) {
            worst.color = (0..4).fold(worst.color, |m, k| m.max((a[k] - b[k]).abs()));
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
    let differ = a.iter().filter(|x| b.binary_search(x).is_err()).count();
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

/// Half a step of gltfpack's default 8-bit colours (`-vc 8`), plus f32 rounding.
const COLOR_BOUND: f32 = 0.5 / 255.0 + 1e-6;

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

#[test]
fn synthetic_quantized_without_compression_matches_the_source() {
    // `gltfpack -af 0`: KHR_mesh_quantization alone (gltfpack's default output has no
    // compression), the same data as the KHR test above without the meshopt layer, so both
    // must give the same frames exactly.
    let clips = ["linear", "step"];
    let source = keep(load(&repo_data("synthetic.gltf"), &options()).unwrap(), &clips);
    let quantized = keep(load(&repo_data("synthetic.quantized.glb"), &options()).unwrap(), &clips);
    let c = compare(&source, &quantized);
    println!(
        "synthetic (quantized only): position error {} ({:.2e} of the diagonal {})",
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
    let compressed = keep(
        load(&repo_data("synthetic.meshopt-khr.glb"), &options()).unwrap(),
        &clips,
    );
    // The triangle codec may start a triangle at another corner (same winding).
    let rotated = |c: &Character| -> Vec<[u32; 3]> {
        c.triangles
            .iter()
            .map(|t| {
                let r = (0..3).min_by_key(|&k| t[k]).unwrap();
                [t[r], t[(r + 1) % 3], t[(r + 2) % 3]]
            })
            .collect()
    };
    assert_eq!(rotated(&quantized), rotated(&compressed));
    assert_eq!(quantized.sequences, compressed.sequences, "decompression adds nothing");
}

#[test]
fn shared_files_through_gltfpack_cc_when_both_are_present() {
    // With `GLTFPACK` naming a gltfpack binary (`npm install --prefix /tmp/gp gltfpack`), the
    // third-party files of ../shared/data go through `gltfpack -cc` here and are compared with
    // their sources like the Fox above. Skipped with a note otherwise (CI has no gltfpack).
    let Some(tool) = std::env::var_os("GLTFPACK") else {
        println!("note: GLTFPACK not set; skipping the gltfpack -cc round trips of ../shared/data");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    for name in [
        "threejs-horse-morph/Horse.glb",
        "threejs-parrot-morph/Parrot.glb",
        "khronos-morphstresstest/MorphStressTest.gltf",
        "khronos-fox-skinned/Fox.glb",
    ] {
        let Some(path) = surfpack_tests::shared_data(name) else {
            continue;
        };
        let out = dir.path().join("cc.glb");
        let status = std::process::Command::new(&tool)
            .args(["-cc", "-i"])
            .arg(&path)
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            status.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&status.stderr)
        );
        let source = load(&path, &options()).unwrap();
        let decoded = load(&out, &options()).unwrap();
        let c = compare(&source, &decoded);
        println!(
            "{name} -cc ({} bytes): position error {} ({:.2e} of the diagonal {}), UV error {}, colour error {}",
            std::fs::metadata(&out).unwrap().len(),
            c.position,
            c.position / c.diagonal,
            c.diagonal,
            c.uv,
            c.color
        );
        assert!(c.color <= COLOR_BOUND, "{name}: colour error {}", c.color);
        assert!(
            c.position <= QUANTIZED_BOUND * c.diagonal,
            "{name}: {} of {}",
            c.position,
            c.diagonal
        );
        assert!(c.uv <= UV_BOUND, "{name}: UV error {}", c.uv);
    }
}

/// A GLB's JSON and BIN chunks.
fn glb_chunks(bytes: &[u8]) -> (serde_json::Value, Vec<u8>) {
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let json = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let at = 20 + json_len;
    let bin_len = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
    (json, bytes[at + 8..at + 8 + bin_len].to_vec())
}

/// A GLB of `json` and `bin` (chunks padded to 4 bytes).
fn glb_bytes(json: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut j = serde_json::to_vec(json).unwrap();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while !b.len().is_multiple_of(4) {
        b.push(0);
    }
    let mut out = Vec::new();
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + 8 + j.len() + 8 + b.len()) as u32).to_le_bytes());
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&j);
    out.extend((b.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(&b);
    out
}

/// The first view compressed with `mode` (and `filter`, if given).
fn view_with(json: &serde_json::Value, mode: &str, filter: Option<&str>) -> usize {
    json["bufferViews"]
        .as_array()
        .unwrap()
        .iter()
        .position(|v| {
            let e = &v["extensions"]["EXT_meshopt_compression"];
            e["mode"] == mode && filter.is_none_or(|f| e["filter"] == f)
        })
        .unwrap()
}

#[test]
fn bad_compressed_views_name_the_file_and_the_view() {
    let dir = tempfile::tempdir().unwrap();
    let (json, bin) = glb_chunks(&std::fs::read(repo_data("Fox.meshopt.glb")).unwrap());
    let error = |json: &serde_json::Value, bin: &[u8]| {
        let path = dir.path().join("broken fox.glb");
        std::fs::write(&path, glb_bytes(json, bin)).unwrap();
        let e = format!("{:#}", load(&path, &options()).expect_err("should be refused"));
        assert!(e.contains("broken fox.glb"), "names the file: {e}");
        e
    };
    // A truncated stream: the quaternion view's compressed range cut short.
    let q = view_with(&json, "ATTRIBUTES", Some("QUATERNION"));
    let mut j = json.clone();
    let len = j["bufferViews"][q]["extensions"]["EXT_meshopt_compression"]["byteLength"]
        .as_u64()
        .unwrap();
    j["bufferViews"][q]["extensions"]["EXT_meshopt_compression"]["byteLength"] = (len - 7).into();
    let e = error(&j, &bin);
    assert!(
        e.contains(&format!("bufferViews[{q}].extensions.EXT_meshopt_compression"))
            && e.contains("truncated or corrupt"),
        "{e}"
    );
    // A corrupt stream: the index stream's header byte overwritten.
    let t = view_with(&json, "TRIANGLES", None);
    let at = json["bufferViews"][t]["extensions"]["EXT_meshopt_compression"]["byteOffset"]
        .as_u64()
        .unwrap() as usize;
    let mut b = bin.clone();
    b[at] = 0x00;
    let e = error(&json, &b);
    assert!(
        e.contains(&format!("bufferViews[{t}]")) && e.contains("truncated or corrupt"),
        "{e}"
    );
    // A wrong byteStride and a wrong count.
    let mut j = json.clone();
    j["bufferViews"][q]["extensions"]["EXT_meshopt_compression"]["byteStride"] = 4.into();
    let e = error(&j, &bin);
    assert!(e.contains("does not fit the Quaternion filter"), "{e}");
    let mut j = json.clone();
    let count = j["bufferViews"][t]["extensions"]["EXT_meshopt_compression"]["count"]
        .as_u64()
        .unwrap();
    j["bufferViews"][t]["extensions"]["EXT_meshopt_compression"]["count"] = (count - 3).into();
    let e = error(&j, &bin);
    assert!(e.contains("is not the buffer view's byteLength"), "{e}");
    // The extension left out of extensionsRequired (it is optional then) still decodes.
    let mut j = json.clone();
    j["extensionsRequired"] = serde_json::json!(["KHR_mesh_quantization"]);
    let path = dir.path().join("not required.glb");
    std::fs::write(&path, glb_bytes(&j, &bin)).unwrap();
    assert!(load(&path, &options()).is_ok());
    // A fallback buffer naming a file (`gltfpack -cf`) is not read: the file may be absent.
    let mut j = json.clone();
    let fallback = j["buffers"]
        .as_array()
        .unwrap()
        .iter()
        .position(|b| b["extensions"]["EXT_meshopt_compression"]["fallback"] == true)
        .unwrap();
    j["buffers"][fallback]["uri"] = "Fox.fallback.bin".into();
    let path = dir.path().join("cf.glb");
    std::fs::write(&path, glb_bytes(&j, &bin)).unwrap();
    let (with_uri, plain) = (
        load(&path, &options()).unwrap(),
        load(&repo_data("Fox.meshopt.glb"), &options()).unwrap(),
    );
    assert_eq!(
        (with_uri.triangles, with_uri.sequences),
        (plain.triangles, plain.sequences)
    );
}

#[test]
fn mutated_compressed_streams_decode_or_are_refused_without_panicking() {
    // Random bytes of the BIN chunk (where the compressed streams are) overwritten: each case
    // imports or is refused with a message; meshoptimizer's decoders are built for untrusted
    // input, and garbage they decode (indices out of range, NaN) must be caught downstream.
    let dir = tempfile::tempdir().unwrap();
    let mut rng = surfpack_tests::fuzz::Rng(99);
    let (mut imported, mut refused) = (0, 0);
    for name in ["Fox.meshopt.glb", "synthetic.meshopt.glb", "synthetic.meshopt-khr.glb"] {
        let (json, bin) = glb_chunks(&std::fs::read(repo_data(name)).unwrap());
        for case in 0..60 {
            let mut b = bin.clone();
            for _ in 0..1 + rng.below(4) {
                let at = rng.below(b.len());
                b[at] = rng.word() as u8;
            }
            let path = dir.path().join("case.glb");
            std::fs::write(&path, glb_bytes(&json, &b)).unwrap();
            let result = std::panic::catch_unwind(|| load(&path, &options()));
            match result {
                Ok(Ok(c)) => {
                    if surfpack_offline::build::pipeline::check_finite(&c).is_ok() {
                        imported += 1;
                    } else {
                        refused += 1;
                    }
                }
                Ok(Err(e)) => {
                    assert!(!e.to_string().trim().is_empty(), "{name} case {case}: an empty message");
                    refused += 1;
                }
                Err(_) => panic!("{name} case {case}: the importer panicked"),
            }
        }
    }
    println!("mutated compressed streams: {imported} imported, {refused} refused");
    assert!(refused > 0 && imported > 0, "{imported} imported, {refused} refused");
}
