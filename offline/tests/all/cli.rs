//! The `surfpack` binary: help on every subcommand, build/inspect/verify/export on the in-repo
//! Fox, corrupt packs refused by `verify` with one line, failed builds leaving the output alone.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn surfpack(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_surfpack"))
        .args(args)
        .output()
        .unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `surfpack export PACK --clip CLIP --out OUT EXTRA...`
fn export(pack: &Path, clip: &str, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "export",
        pack.to_str().unwrap(),
        "--clip",
        clip,
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    surfpack(&args)
}

fn fox() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/Fox.glb")
}

/// Builds the Fox (Walk and Run) into `dir/fox.pack`.
fn build_fox(dir: &Path) -> PathBuf {
    build_fox_with(dir, "")
}

/// [`build_fox`] with `extra` lines in `[character]`.
fn build_fox_with(dir: &Path, extra: &str) -> PathBuf {
    let manifest = dir.join("fox.toml");
    std::fs::write(
        &manifest,
        format!(
            "[character]\nname = \"fox\"\n{extra}\n[[clip]]\nname = \"walk\"\nsource = {{ gltf = {:?}, animation = \"Walk\" }}\nloop = true\n[[clip]]\nsource = {{ gltf = {:?}, animation = \"Run\" }}\nfps = 24\n",
            fox().display().to_string(),
            fox().display().to_string()
        ),
    )
    .unwrap();
    let out = dir.join("fox.pack");
    let o = surfpack(&["build", manifest.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    out
}

#[test]
fn every_subcommand_has_help() {
    for sub in ["build", "inspect", "verify", "export"] {
        let o = surfpack(&[sub, "--help"]);
        assert!(o.status.success(), "{sub}: {}", stderr(&o));
        let text = stdout(&o);
        assert!(text.contains("Usage: surfpack") && text.contains(sub), "{sub}: {text}");
    }
    let o = surfpack(&["--help"]);
    assert!(stdout(&o).contains("build") && stdout(&o).contains("export"));
}

#[test]
fn build_prints_a_summary_table() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = dir.path().join("fox.toml");
    std::fs::write(
        &manifest,
        format!(
            "[character]\nname = \"fox\"\n[[clip]]\nsource = {{ gltf = {:?} }}\nloop = true\n",
            fox().display().to_string()
        ),
    )
    .unwrap();
    let out = dir.path().join("fox.pack");
    let o = surfpack(&["build", manifest.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    for needle in [
        "Survey",
        "Walk",
        "Run",
        "vertices",
        "triangles",
        "bytes",
        "largest quant. error",
    ] {
        assert!(text.contains(needle), "missing {needle}: {text}");
    }
    let bytes = std::fs::metadata(&out).unwrap().len();
    assert!(text.contains(&bytes.to_string()), "{text}");
}

#[test]
fn inspect_json_has_the_documented_keys() {
    let dir = tempfile::tempdir().unwrap();
    let pack = build_fox(dir.path());
    let o = surfpack(&["inspect", pack.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(doc["format_version"], surfpack_formats::FORMAT_VERSION);
    assert_eq!(doc["transitions"], serde_json::json!([]));
    assert_eq!(doc["spaces"], serde_json::json!([]));
    assert_eq!(doc["bytes"], std::fs::metadata(&pack).unwrap().len());
    assert_eq!(doc["triangle_count"], 576);
    assert!(doc["vertex_count"].as_u64().unwrap() < 400);
    let memory = &doc["runtime_memory"];
    assert_eq!(memory["scratch"], doc["scratch_bytes"]);
    assert_eq!(memory["vertex_buffers"], doc["vertex_count"].as_u64().unwrap() * 24);
    let parts = ["controller_state", "scratch", "vertex_buffers"].map(|k| memory[k].as_u64().unwrap());
    assert_eq!(memory["total"], parts.iter().sum::<u64>());
    let touched = memory["touched_per_frame"].as_u64().unwrap();
    assert!(touched > 0 && touched < doc["bytes"].as_u64().unwrap(), "{memory}");
    let clips = doc["clips"].as_array().unwrap();
    assert_eq!(clips.len(), 2);
    assert_eq!(clips[0]["name"], "walk");
    assert_eq!(clips[0]["looping"], true);
    assert_eq!(clips[0]["fps"], 30.0);
    assert_eq!(clips[0]["frames"], 21);
    assert_eq!(clips[1]["name"], "Run");
    assert_eq!(clips[1]["looping"], false);
    assert_eq!(clips[1]["fps"], 24.0);
    let text = stdout(&surfpack(&["inspect", pack.to_str().unwrap()]));
    assert!(
        text.contains("walk") && text.contains("sections") && text.contains("bounds") && text.contains("runtime "),
        "{text}"
    );
}

#[test]
fn verify_accepts_a_sound_pack_and_rejects_corrupt_ones_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let pack = build_fox(dir.path());
    let o = surfpack(&["verify", pack.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).starts_with("ok: "));

    let bytes = std::fs::read(&pack).unwrap();
    let bad = dir.path().join("bad.pack");
    let mut cases: Vec<(Vec<u8>, &str)> = vec![
        (bytes[..bytes.len() - 1].to_vec(), "truncated"),
        (bytes[..20].to_vec(), "truncated"),
        (Vec::new(), "bad magic"),
    ];
    for offset in [56, bytes.len() / 2, bytes.len() - 3] {
        let mut flipped = bytes.clone();
        flipped[offset] ^= 0x10;
        cases.push((flipped, "checksum mismatch"));
    }
    let mut version = bytes.clone();
    version[8] = 16;
    cases.push((version, "unsupported version 16"));
    for (content, reason) in cases {
        std::fs::write(&bad, &content).unwrap();
        let o = surfpack(&["verify", bad.to_str().unwrap()]);
        assert!(!o.status.success(), "{reason}: accepted");
        let err = stderr(&o);
        assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
        assert!(err.contains(reason) && err.contains("bad.pack"), "{reason}: {err}");
    }
    let o = surfpack(&["verify", dir.path().join("missing.pack").to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("missing.pack"));
}

#[test]
fn export_writes_what_plays_within_the_quantization_bound() {
    let dir = tempfile::tempdir().unwrap();
    let pack_path = build_fox(dir.path());
    let out = dir.path().join("frames");
    let o = export(&pack_path, "walk", &out, &["--frames", "3..6"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut files: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(files, ["walk_0003.obj", "walk_0004.obj", "walk_0005.obj"]);

    // Compare with the source, baked independently of the pack (importer + weld, no encoding).
    let mut source = surfpack_offline::import::gltf::load(
        &fox(),
        &surfpack_offline::import::gltf::GltfOptions {
            fps: 30.0,
            looping: true,
            meshes: None,
            animation: Some("Walk".into()),
            ..Default::default()
        },
    )
    .unwrap();
    let tolerance = surfpack_offline::import::weld::default_tolerance(&source);
    surfpack_offline::import::weld::weld(&mut source, tolerance);
    // The builder's numbering of the welded vertices (a permutation; format 13).
    surfpack_offline::build::pipeline::compact_render_layout(&mut source, false, false, true);
    let bytes = std::fs::read(&pack_path).unwrap();
    let aligned = surfpack_formats::write::aligned_copy(&bytes);
    let pack = surfpack_runtime::Pack::from_bytes(&aligned).unwrap();
    let clip = pack.clip(0).unwrap();
    let step = clip.max_step();
    // Half a step, plus f32 rounding at coordinates below 100 and the OBJ text's shortest
    // round-trip printing (exact).
    let bound = 0.5 * step + 4.0 * f32::EPSILON * 100.0;
    for f in 3..6 {
        let mesh = surfpack_offline::import::obj::load_frame(&out.join(format!("walk_{f:04}.obj"))).unwrap();
        assert_eq!(mesh.positions.len(), pack.vertex_count());
        assert_eq!(mesh.triangles.len(), 576);
        assert!(mesh.render.as_ref().is_some_and(|r| r.uvs.is_some()));
        let frame = &source.sequences[0].frames[f];
        let err = mesh
            .positions
            .iter()
            .zip(frame)
            .flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs()))
            .fold(0.0f32, f32::max);
        assert!(err <= bound, "frame {f}: {err} > {bound}");
    }

    let o = export(&pack_path, "trot", &out, &[]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("no clip 'trot' (clips: walk, Run)"),
        "{}",
        stderr(&o)
    );
    let o = export(&pack_path, "walk", &out, &["--frames", "0..99"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("0..21"), "{}", stderr(&o));
}

#[test]
fn export_in_the_source_layout_restores_the_unwelded_vertices() {
    let dir = tempfile::tempdir().unwrap();
    let pack_path = build_fox(dir.path());
    let out = dir.path().join("source");
    let o = export(&pack_path, "walk", &out, &["--frames", "7", "--source-layout"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mesh = surfpack_offline::import::obj::load_frame(&out.join("walk_0007.obj")).unwrap();
    // The source's render vertices, not welded: the file's 1728-corner triangle soup with the
    // corners that repeat a vertex and its texture coordinate shared (as gltfpack reindexes).
    let source = surfpack_offline::import::gltf::load(
        &fox(),
        &surfpack_offline::import::gltf::GltfOptions {
            looping: true,
            animation: Some("Walk".into()),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(source.vertex_count, 1728);
    assert!(mesh.positions.len() < 1728 && mesh.positions.len() > pack_vertex_count(&pack_path));
    assert_eq!(mesh.triangles.len(), 576);
    let bytes = std::fs::read(&pack_path).unwrap();
    let aligned = surfpack_formats::write::aligned_copy(&bytes);
    let pack = surfpack_runtime::Pack::from_bytes(&aligned).unwrap();
    let step = pack.clip(0).unwrap().max_step();
    let weld_tolerance = surfpack_offline::import::weld::default_tolerance(&source);
    let bound = 0.5 * step + weld_tolerance + 4.0 * f32::EPSILON * 100.0;
    let frame = &source.sequences[0].frames[7];
    // Triangle by triangle, corner by corner: the builder reorders and turns triangles (format
    // 13), so each of the file's is found among the exported ones, each used once.
    let close = |a: [f32; 3], b: [f32; 3]| (0..3).all(|k| (a[k] - b[k]).abs() <= bound);
    let mut used = vec![false; mesh.triangles.len()];
    for (t, original) in source.triangles.iter().enumerate() {
        let found = mesh.triangles.iter().enumerate().find_map(|(e, exported)| {
            let turn = (0..3).find(|&r| {
                (0..3).all(|c| {
                    close(
                        mesh.positions[exported[(c + r) % 3] as usize],
                        frame[original[c] as usize],
                    )
                })
            });
            turn.filter(|_| !used[e]).map(|_| e)
        });
        let e = found.unwrap_or_else(|| panic!("triangle {t} of the file is none of the exported ones"));
        used[e] = true;
    }
    // With `keep_source_vertices`, the file's own 1728 vertices in the file's order (a point
    // cache of them drives the source mesh).
    let kept_dir = dir.path().join("kept");
    std::fs::create_dir(&kept_dir).unwrap();
    let kept = build_fox_with(&kept_dir, "keep_source_vertices = true");
    let out = kept_dir.join("source");
    let o = export(&kept, "walk", &out, &["--frames", "7", "--source-layout"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mesh = surfpack_offline::import::obj::load_frame(&out.join("walk_0007.obj")).unwrap();
    assert_eq!(mesh.positions.len(), 1728);
    for (s, (a, b)) in mesh.positions.iter().zip(frame).enumerate() {
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() <= bound, "source vertex {s}: {a:?} vs {b:?}");
        }
    }
    // An OBJ-built (unwelded) pack has no map to restore.
    let obj_dir = dir.path().join("objs");
    std::fs::create_dir(&obj_dir).unwrap();
    std::fs::write(obj_dir.join("a.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let manifest = dir.path().join("tri.toml");
    std::fs::write(
        &manifest,
        "[character]\nname = \"t\"\n[[clip]]\nname = \"a\"\nsource = { obj = \"objs\" }\n",
    )
    .unwrap();
    let tri = dir.path().join("tri.pack");
    assert!(
        surfpack(&["build", manifest.to_str().unwrap(), "-o", tri.to_str().unwrap()])
            .status
            .success()
    );
    let o = export(&tri, "a", &out, &["--source-layout"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("no source vertex layout"), "{}", stderr(&o));
}

/// The texture of the pack at `path`: its mime type and bytes.
fn pack_texture(path: &Path) -> (String, Vec<u8>) {
    let bytes = surfpack_formats::write::aligned_copy(&std::fs::read(path).unwrap());
    let pack = surfpack_runtime::Pack::from_bytes(&bytes).unwrap();
    let (mime, data) = pack.render().unwrap().texture().expect("the Fox's pack has a texture");
    (mime.to_string(), data.to_vec())
}

#[test]
fn the_fox_texture_is_a_smaller_lossless_webp_of_the_same_pixels_unless_kept() {
    use crate::common::pixels::{fox_texture, png_rgba, webp_rgba};
    let source = fox_texture();
    assert_eq!(source.mime_type, "image/png");
    let dir = tempfile::tempdir().unwrap();
    let pack = build_fox(dir.path());
    let (mime, data) = pack_texture(&pack);
    assert_eq!(mime, "image/webp");
    println!(
        "Fox texture: PNG {} bytes, lossless WebP {}",
        source.data.len(),
        data.len()
    );
    // libwebp -z 5 makes 17,260 bytes of the 26,764: a third smaller.
    assert!(
        3 * data.len() < 2 * source.data.len(),
        "{} vs {}",
        data.len(),
        source.data.len()
    );
    let (w, h, pixels) = png_rgba(&source.data);
    assert_eq!((w, h), (1024, 1024));
    assert!(webp_rgba(&data) == (w, h, pixels), "the WebP's pixels are the PNG's");
    let text = stdout(&surfpack(&["inspect", pack.to_str().unwrap()]));
    assert!(text.contains("texture image/webp"), "{text}");
    // Kept: the source's bytes as they came.
    let kept_dir = dir.path().join("kept");
    std::fs::create_dir(&kept_dir).unwrap();
    let kept = build_fox_with(&kept_dir, "keep_texture_encoding = true");
    let (mime, data) = pack_texture(&kept);
    assert_eq!(mime, "image/png");
    assert!(
        data == source.data,
        "keep_texture_encoding keeps the source's PNG bytes"
    );
    // The packs differ by the textures' sizes (and the archive's alignment padding).
    let size = |p: &Path| std::fs::metadata(p).unwrap().len() as i64;
    let saved = source.data.len() as i64 - pack_texture(&pack).1.len() as i64;
    assert!(
        (size(&kept) - size(&pack) - saved).abs() <= 16,
        "{} {} {saved}",
        size(&kept),
        size(&pack)
    );
}

#[test]
fn failed_build_exits_non_zero_and_keeps_the_old_pack() {
    let dir = tempfile::tempdir().unwrap();
    let pack = build_fox(dir.path());
    let before = std::fs::read(&pack).unwrap();
    let manifest = dir.path().join("broken.toml");
    std::fs::write(
        &manifest,
        "[character]\nname = \"fox\"\n[[clip]]\nsource = { gltf = \"nowhere/Fox.glb\" }\n",
    )
    .unwrap();
    let o = surfpack(&["build", manifest.to_str().unwrap(), "-o", pack.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("'nowhere/Fox.glb' not found"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert_eq!(std::fs::read(&pack).unwrap(), before);
}

#[test]
fn output_into_a_closed_pipe_is_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let pack = build_fox(dir.path());
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_surfpack"))
        .args(["inspect", pack.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Close the reading end before the child writes, as `surfpack inspect x.pack | head -0` does.
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
}

#[test]
fn performer_writes_a_rig_its_captures_and_the_ground_truth_of_a_bvh_clip() {
    use surfpack_offline::import::bvh::Bvh;
    use surfpack_offline::rig::{Rig, RigSkeleton};
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("perf");
    let o = surfpack(&["performer", "--out", out.to_str().unwrap(), "--vertices", "2000"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for (clip, frames) in [("walk", 30), ("run", 20), ("jump", 85), ("idle", 120)] {
        let count = std::fs::read_dir(out.join(clip)).unwrap().count();
        assert_eq!(count, frames, "{clip}");
        assert!(out.join(clip).join("0000.obj").is_file());
        // Its skeleton track, frame for frame (for [rig] poses).
        let track = Bvh::load(&out.join(format!("{clip}.bvh"))).unwrap();
        assert_eq!(track.frame_count(), frames, "{clip}.bvh");
    }
    // rig.bvh and rest.obj make a rig that fits (its skeleton in the mesh's coordinates).
    let bvh = Bvh::load(&out.join("rig.bvh")).unwrap();
    assert_eq!(bvh.frame_count(), 1);
    let rest = std::fs::read_to_string(out.join("rest.obj")).unwrap();
    let vertex = |l: &str| -> Option<glam::DVec3> {
        let mut w = l
            .strip_prefix("v ")?
            .split_whitespace()
            .map(|x| x.parse::<f64>().unwrap());
        Some(glam::DVec3::new(w.next()?, w.next()?, w.next()?))
    };
    let positions: Vec<glam::DVec3> = rest.lines().filter_map(vertex).collect();
    let triangles: Vec<[u32; 3]> = rest
        .lines()
        .filter_map(|l| l.strip_prefix("f "))
        .map(|l| {
            let v: Vec<u32> = l.split_whitespace().map(|x| x.parse::<u32>().unwrap() - 1).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    let skeleton = RigSkeleton::from_bvh(&bvh, 1.0).unwrap();
    Rig::new(positions.clone(), triangles.clone(), skeleton, &[]).unwrap();
    // So do rig.glb and rest.obj, the skin's weights found on every vertex of the OBJ text.
    let skin = surfpack_offline::import::gltf::load_skin(&out.join("rig.glb"), None).unwrap();
    let weights =
        surfpack_offline::rig::gltf_weights::weights_by_position(&positions, &skin.positions, &skin.influences)
            .unwrap();
    let skeleton = RigSkeleton::from_gltf_skin(&skin, 1.0).unwrap();
    Rig::with_weights(positions, triangles, skeleton, &[], weights).unwrap();
    // A MoCap clip (here the rig itself, one frame) becomes ground-truth frames under its name.
    let rig_bvh = out.join("rig.bvh");
    let o = surfpack(&[
        "performer",
        "--out",
        out.to_str().unwrap(),
        "--vertices",
        "2000",
        "--bvh",
        rig_bvh.to_str().unwrap(),
        "--name",
        "still",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("still").join("0000.obj").is_file());
    // Beside it, the clip itself, for a manifest's source = { bvh = "still.bvh" }.
    assert_eq!(
        std::fs::read(out.join("still.bvh")).unwrap(),
        std::fs::read(&rig_bvh).unwrap()
    );
    // Mismatched and clashing names, and a bad file, are refused before anything is written.
    let o = surfpack(&[
        "performer",
        "--out",
        out.to_str().unwrap(),
        "--bvh",
        rig_bvh.to_str().unwrap(),
    ]);
    assert!(
        !o.status.success() && stderr(&o).contains("one --name per --bvh"),
        "{}",
        stderr(&o)
    );
    let o = surfpack(&[
        "performer",
        "--out",
        out.to_str().unwrap(),
        "--bvh",
        rig_bvh.to_str().unwrap(),
        "--name",
        "walk",
    ]);
    assert!(!o.status.success() && stderr(&o).contains("'walk'"), "{}", stderr(&o));
    let bad = dir.path().join("bad.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT Hips\n{\n").unwrap();
    let fresh = dir.path().join("fresh");
    let o = surfpack(&[
        "performer",
        "--out",
        fresh.to_str().unwrap(),
        "--bvh",
        bad.to_str().unwrap(),
        "--name",
        "x",
    ]);
    assert!(!o.status.success() && stderr(&o).contains("bad.bvh"), "{}", stderr(&o));
    assert!(!fresh.exists(), "nothing written for a bad clip");
}

#[test]
fn one_shot_build_of_gltfpack_cc_output_plays_like_the_source() {
    // `gltfpack -cc` of the Fox (meshopt-compressed, quantized) builds in one shot to the same
    // clips and the same welded surface as the source, with gltfpack's deduplicated vertices
    // and the texture (gltfpack's PNG, stored as lossless WebP) as its render layout.
    let dir = tempfile::tempdir().unwrap();
    let open = |glb: &Path, name: &str| {
        let pack = dir.path().join(name);
        let o = surfpack(&["build", glb.to_str().unwrap(), "-o", pack.to_str().unwrap(), "--quiet"]);
        assert!(o.status.success(), "{}", stderr(&o));
        surfpack_formats::write::aligned_copy(&std::fs::read(&pack).unwrap()).to_vec()
    };
    let (cc, source) = (
        open(&fox().with_file_name("Fox.meshopt.glb"), "cc.pack"),
        open(&fox(), "source.pack"),
    );
    let (cc, source) = (
        surfpack_runtime::Pack::from_bytes(&cc).unwrap(),
        surfpack_runtime::Pack::from_bytes(&source).unwrap(),
    );
    let names = |p: &surfpack_runtime::Pack| {
        (0..p.clip_count())
            .map(|i| p.clip(i).unwrap().name().to_string())
            .collect::<Vec<_>>()
    };
    assert_eq!(names(&cc), names(&source));
    assert_eq!(cc.vertex_count(), source.vertex_count(), "welds to the same surface");
    let render = cc.render().expect("the render layout");
    assert_eq!(render.vertex_count(), 434, "gltfpack's deduplicated vertices");
    assert!(render.texture().is_some_and(|(mime, _)| mime == "image/webp"));
}

#[test]
fn one_shot_build_of_a_glb_then_export_to_glb_and_pc2() {
    let dir = tempfile::tempdir().unwrap();
    let pack = dir.path().join("fox.pack");
    let o = surfpack(&[
        "build",
        fox().to_str().unwrap(),
        "-o",
        pack.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&pack).unwrap();
    let aligned = surfpack_formats::write::aligned_copy(&bytes);
    let p = surfpack_runtime::Pack::from_bytes(&aligned).unwrap();
    let names: Vec<&str> = (0..p.clip_count()).map(|i| p.clip(i).unwrap().name()).collect();
    assert_eq!(
        names,
        ["Survey", "Walk", "Run"],
        "one clip per animation, in file order"
    );
    assert_eq!(p.name(), "Fox");
    assert!(p.vertex_count() < 1728, "welded, as a glTF manifest is by default");
    let render = p.render().expect("the render layout");
    // The file's 1728 corners, those that repeat a vertex and its attributes shared.
    assert!(render.vertex_count() < 1728 && render.vertex_count() > p.vertex_count());
    assert_eq!(render.triangles().len(), 576);
    // The source's PNG is stored as lossless WebP, and exported as PNG again.
    assert!(render.texture().is_some_and(|(mime, _)| mime == "image/webp"));

    let glb = dir.path().join("walk.glb");
    let o = export(&pack, "Walk", &glb, &["--format", "glb"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let file = std::fs::read(&glb).unwrap();
    let gltf = gltf::Gltf::from_slice(&file).unwrap();
    let frames = p.clip(1).unwrap().frame_count();
    let prim = gltf.meshes().next().unwrap().primitives().next().unwrap();
    assert_eq!(prim.morph_targets().count(), frames);
    assert_eq!(gltf.animations().next().unwrap().name(), Some("Walk"));
    let image = gltf.images().next().expect("the texture");
    assert!(matches!(
        image.source(),
        gltf::image::Source::View {
            mime_type: "image/png",
            ..
        }
    ));

    let o = export(&pack, "Walk", dir.path(), &["--format", "pc2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let cache = std::fs::read(dir.path().join("Walk.pc2")).unwrap();
    let (_, _, points) = surfpack_offline::export::pc2::read_pc2(&cache).unwrap();
    assert_eq!((points.len(), points[0].len()), (frames, p.vertex_count()));

    let o = surfpack(&[
        "build",
        dir.path().join("nothing.txt").to_str().unwrap(),
        "-o",
        "x.pack",
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("not a manifest"), "{}", stderr(&o));
    let o = surfpack(&["build", "--help"]);
    assert!(stdout(&o).contains("FILE.glb"), "{}", stdout(&o));
}

/// The vertex count of the pack at `path`.
fn pack_vertex_count(path: &Path) -> usize {
    let aligned = surfpack_formats::write::aligned_copy(&std::fs::read(path).unwrap());
    surfpack_runtime::Pack::from_bytes(&aligned).unwrap().vertex_count()
}
