//! Manifest -> `build_manifest` -> pack file -> runtime (`MappedPack`, `ClipPlayer`) -> sampled
//! positions, compared with the source: the independent glTF evaluation, or the OBJ files.

use std::path::Path;
use surfpack_offline::build::build_manifest;
use surfpack_offline::build::manifest::{Manifest, Source};
use surfpack_offline::progress::Silent;
use surfpack_runtime::ScratchBuffer;
use surfpack_runtime::{ClipPlayer, MappedPack};
use surfpack_tests::reference::Reference;
use surfpack_tests::{diagonal, max_difference, quantization_bound, repo_data, shared_data, synthetic, weld_map};

/// Builds `manifest_text` (written into `dir`), opens the pack and checks every frame of every
/// clip, sampled through a `ClipPlayer` at the frame's time, against `reference` evaluated at
/// the same source time. Returns the pack's clip names.
fn build_and_compare(dir: &Path, manifest_text: &str, source: &Path, fps: f32) -> Vec<String> {
    let manifest_path = dir.join("character.toml");
    std::fs::write(&manifest_path, manifest_text).unwrap();
    let manifest = Manifest::load(&manifest_path).unwrap();
    let out = dir.join("out.pack");
    let summary = build_manifest(&manifest, &out, &Silent).unwrap();

    let reference = Reference::open(source);
    let diag = diagonal(&reference.positions(None, 0.0));
    let mapped = MappedPack::open(&out).unwrap();
    let pack = mapped.pack();
    assert!(pack.render().is_some(), "glTF builds weld by default");
    let mut positions = vec![[0.0f32; 3]; pack.vertex_count()];
    // (source animation, first kept frame) of each clip, in pack order.
    let sources: Vec<(String, usize)> = manifest
        .clips
        .iter()
        .flat_map(|entry| {
            let first = entry.frames.map_or(0, |f| f[0]);
            match &entry.source {
                Source::Gltf { animation: Some(a), .. } => vec![(a.clone(), first)],
                _ => reference.animation_names().into_iter().map(|a| (a, first)).collect(),
            }
        })
        .collect();
    assert_eq!(sources.len(), summary.clips.len());
    // The weld map, from the first frame of the first clip.
    let map = {
        let (name, first) = &sources[0];
        let a = reference.animation(name);
        let t = reference.time_range(a).0 + *first as f32 / fps;
        let mut player = ClipPlayer::new(&pack, 0).unwrap();
        player.set_time(0.0);
        player
            .sample(&pack, &mut ScratchBuffer::for_pack(&pack).get(), &mut positions)
            .unwrap();
        let allowed = quantization_bound(&pack.clip(0).unwrap()) + 1e-5 * diag + 2e-6 * diag;
        weld_map(
            &pack,
            &reference.corners(),
            (&reference.positions(Some(a), t), &positions),
            allowed,
        )
    };
    let mut names = Vec::new();
    for (c, clip_summary) in summary.clips.iter().enumerate() {
        let clip = pack.clip(c).unwrap();
        assert_eq!(clip.name(), clip_summary.name);
        let (source_name, first) = &sources[c];
        let a = reference.animation(source_name);
        let (start, end) = reference.time_range(a);
        let bound = quantization_bound(&clip);
        let mut player = ClipPlayer::new(&pack, c).unwrap();
        for f in 0..clip.frame_count() {
            player.set_time(f as f64 / clip.fps() as f64);
            player
                .sample(&pack, &mut ScratchBuffer::for_pack(&pack).get(), &mut positions)
                .unwrap();
            let t = start + ((first + f) as f32 / fps).min(end - start);
            let err = max_difference(&positions, &reference.positions(Some(a), t), Some(&map));
            // Quantization (half a step) plus the weld tolerance and f32 noise.
            let allowed = bound + 1e-5 * diag + 2e-6 * diag;
            assert!(
                err <= allowed,
                "clip '{}' frame {f}: error {err} > {allowed}",
                clip.name()
            );
        }
        assert!(clip_summary.max_error <= bound, "{clip_summary:?} vs bound {bound}");
        names.push(clip.name().to_string());
    }
    names
}

#[test]
fn fox_manifest_builds_plays_and_matches_the_source() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("models")).unwrap();
    std::fs::copy(repo_data("Fox.glb"), dir.path().join("models/Fox.glb")).unwrap();
    // Relative paths resolve against the manifest's folder, not the working directory.
    let manifest = r#"
[character]
name = "fox"

[[clip]]
name = "walk"
source = { gltf = "models/Fox.glb", animation = "Walk" }
fps = 30
loop = true

[[clip]]
source = { gltf = "models/Fox.glb", animation = "Run" }
fps = 30
loop = true
frames = [5, 20]

[[clip]]
name = "look"
source = { gltf = "models/Fox.glb", animation = "Survey" }
fps = 30
"#;
    let names = build_and_compare(dir.path(), manifest, &dir.path().join("models/Fox.glb"), 30.0);
    assert_eq!(names, ["walk", "Run", "look"]);
    let mapped = MappedPack::open(dir.path().join("out.pack")).unwrap();
    let pack = mapped.pack();
    assert_eq!(pack.name(), "fox");
    assert_eq!(pack.clip(1).unwrap().frame_count(), 16, "frames = [5, 20] is inclusive");
    assert!(pack.clip(0).unwrap().looping());
    assert!(!pack.clip(2).unwrap().looping());
    assert!(pack.vertex_count() < 400, "welded by default");
    assert!(pack
        .render()
        .is_some_and(|r| r.uvs().is_some_and(|mut u| u.next().is_some())));
}

#[test]
fn one_gltf_source_without_animation_gives_every_clip() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = format!(
        "[character]\nname = \"fox\"\n[[clip]]\nsource = {{ gltf = {:?} }}\nloop = true\n",
        repo_data("Fox.glb").display().to_string()
    );
    let names = build_and_compare(dir.path(), &manifest, &repo_data("Fox.glb"), 30.0);
    assert_eq!(names, ["Survey", "Walk", "Run"]);
}

#[test]
fn synthetic_scene_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    synthetic::write(&dir.path().join("scene.gltf"), &synthetic::document());
    let manifest = "[character]\nname = \"synthetic\"\n[[clip]]\nsource = { gltf = \"scene.gltf\" }\nfps = 60\n";
    let names = build_and_compare(dir.path(), manifest, &dir.path().join("scene.gltf"), 60.0);
    assert_eq!(names, ["linear", "step", "cubic"]);
}

#[test]
fn horse_end_to_end_when_present() {
    let Some(horse) = shared_data("threejs-horse-morph/Horse.glb") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let manifest = format!(
        "[character]\nname = \"horse\"\n[[clip]]\nname = \"gallop\"\nsource = {{ gltf = {:?}, animation = \"horse_A_\" }}\nfps = 30\nloop = true\n",
        horse.display().to_string()
    );
    let names = build_and_compare(dir.path(), &manifest, &horse, 30.0);
    assert_eq!(names, ["gallop"]);
}

#[test]
fn obj_sequence_end_to_end_in_natural_order() {
    let dir = tempfile::tempdir().unwrap();
    let frames_dir = dir.path().join("frames");
    std::fs::create_dir(&frames_dir).unwrap();
    // A 3x3 grid of quads waving over 12 frames; files f1.obj .. f12.obj (natural order matters).
    let n = 4;
    let frame = |f: usize| -> Vec<[f32; 3]> {
        (0..n * n)
            .map(|i| {
                let (x, y) = ((i % n) as f32, (i / n) as f32);
                [x, y, (x + f as f32 * 0.5).sin() * 0.3]
            })
            .collect()
    };
    for f in 0..12 {
        let mut text = String::new();
        for p in frame(f) {
            text += &format!("v {} {} {}\n", p[0], p[1], p[2]);
        }
        for y in 0..n - 1 {
            for x in 0..n - 1 {
                let v = y * n + x + 1;
                text += &format!("f {} {} {} {}\n", v, v + 1, v + n + 1, v + n);
            }
        }
        std::fs::write(frames_dir.join(format!("f{}.obj", f + 1)), text).unwrap();
    }
    let manifest_path = dir.path().join("wave.toml");
    std::fs::write(
        &manifest_path,
        "[character]\nname = \"wave\"\n[[clip]]\nname = \"wave\"\nsource = { obj = \"frames/*.obj\" }\nfps = 24\nloop = true\n",
    )
    .unwrap();
    let manifest = Manifest::load(&manifest_path).unwrap();
    let out = dir.path().join("wave.pack");
    build_manifest(&manifest, &out, &Silent).unwrap();
    let mapped = MappedPack::open(&out).unwrap();
    let pack = mapped.pack();
    assert_eq!(pack.vertex_count(), 16);
    assert_eq!(pack.triangle_count(), 18, "quads are triangulated");
    assert!(
        pack.render().is_none_or(|r| r.vertex_count() == 16),
        "OBJ is not welded by default"
    );
    let clip = pack.clip(0).unwrap();
    assert_eq!(clip.frame_count(), 12);
    assert_eq!(clip.fps(), 24.0);
    let bound = quantization_bound(&clip);
    let mut out = vec![[0.0f32; 3]; 16];
    let mut player = ClipPlayer::new(&pack, 0).unwrap();
    for f in 0..12 {
        player.set_time(f as f64 / 24.0);
        player
            .sample(&pack, &mut ScratchBuffer::for_pack(&pack).get(), &mut out)
            .unwrap();
        let err = max_difference(&out, &frame(f), None);
        assert!(err <= bound, "frame {f}: {err} > {bound}");
    }
}

#[test]
fn the_example_manifest_builds() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/fox.toml");
    let manifest = Manifest::load(&path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let summary = build_manifest(&manifest, &dir.path().join("fox.pack"), &Silent).unwrap();
    let names: Vec<&str> = summary.clips.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["walk", "run", "survey"]);
    assert!(summary.weld.is_some());
}

/// Records what a build reports, to check the command line has something to draw.
#[derive(Default)]
struct Recorder(std::cell::RefCell<Vec<String>>);

impl surfpack_offline::progress::Progress for Recorder {
    fn stage(&self, label: &str, total: usize) {
        self.0.borrow_mut().push(format!("stage {label} {total}"));
    }
    fn step(&self, message: &str) {
        self.0.borrow_mut().push(format!("step {message}"));
    }
    fn finish(&self) {
        self.0.borrow_mut().push("finish".into());
    }
    fn detail(&self, message: &str) {
        self.0.borrow_mut().push(format!("detail {message}"));
    }
}

#[test]
fn builds_report_stages_and_per_frame_progress() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/fox.toml");
    let manifest = Manifest::load(&path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let recorder = Recorder::default();
    build_manifest(&manifest, &dir.path().join("fox.pack"), &recorder).unwrap();
    let events = recorder.0.into_inner();
    let stages: Vec<&String> = events.iter().filter(|e| e.starts_with("stage")).collect();
    assert_eq!(
        stages,
        ["stage import 3", "stage weld 1", "stage encode 1", "stage texture 1"]
    );
    assert!(
        events.contains(&"detail ../tests/data/Fox.glb 'Walk': frame 21/21".to_string()),
        "{events:?}"
    );
    assert_eq!(events.iter().filter(|e| e.starts_with("step")).count(), 3 + 1 + 1 + 1);
    // The texture stage says what it made of the Fox's PNG.
    assert!(
        events.iter().any(|e| e.starts_with("step PNG 26764 -> lossless WebP ")),
        "{events:?}"
    );
}
