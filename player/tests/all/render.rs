//! Headless rendering against known answers: silhouette areas of a cube and a sphere,
//! byte-identical output for one script, scripts and recordings that drive the player,
//! non-empty frames of an animated pack, and the command line's messages.

use crate::{options, temp_dir};
use glam::camera::rh::{proj::directx::perspective, view::look_at_mat4};
use glam::{Mat4, Vec3};
use std::path::{Path, PathBuf};
use std::process::Command;
use surfpack_player::headless::{self, Control};
use surfpack_player::raster::{rgb, Rasterizer, Shading};
use surfpack_player::record::Recording;
use surfpack_player::script::Script;
use surfpack_player::shapes::{self, Mesh};
use surfpack_player::App;
use surfpack_runtime::{vertex_normals, Pack};

/// A fresh, empty folder under the system temp dir.
/// Pixels a mesh covers seen from `eye` looking at the origin (60 degree vertical fov).
fn covered_pixels(mesh: &Mesh, eye: Vec3, size: usize) -> usize {
    let mut image = Rasterizer::new(size, size);
    let background = rgb(0, 0, 0);
    image.clear_to(background);
    let view_proj = perspective(60f32.to_radians(), 1.0, 0.1, 100.0) * look_at_mat4(eye, Vec3::ZERO, Vec3::Y);
    let mut normals = vec![[0.0; 3]; mesh.positions.len()];
    vertex_normals(&mesh.positions, mesh.triangles.iter().copied(), &mut normals);
    // Full ambient so no lit pixel can come out black.
    let shading = Shading {
        ambient: 1.0,
        ..Shading::default()
    };
    image.draw_mesh(
        &view_proj,
        &Mat4::IDENTITY,
        &mesh.positions,
        &normals,
        &mesh.triangles,
        &shading,
        false,
    );
    image.count_pixels_not(background)
}

#[test]
fn cube_silhouette_matches_the_projected_front_face() {
    // Looking straight at a face: the silhouette is that face, a square of side
    // 2a / (d - a) in view units, times (H / 2) / tan(fov / 2) pixels per unit.
    let (a, d, size) = (0.5f32, 3.0f32, 800usize);
    let pixels_per_unit = (size as f32 / 2.0) / 30f32.to_radians().tan();
    let side = 2.0 * a / (d - a) * pixels_per_unit;
    let expected = side * side;
    let drawn = covered_pixels(&shapes::cube(a), Vec3::new(0.0, 0.0, d), size) as f32;
    let error = (drawn - expected).abs() / expected;
    println!(
        "cube: drawn {drawn} px, analytic {expected:.0} px, error {:.3}%",
        error * 100.0
    );
    assert!(error < 0.01, "cube: drawn {drawn}, expected {expected}");
}

#[test]
fn sphere_silhouette_matches_the_analytic_disc() {
    // A sphere of radius r at distance d on the view axis projects to a disc of angular
    // radius asin(r / d).
    let (r, d, size) = (1.0f32, 4.0f32, 400usize);
    let pixels_per_unit = (size as f32 / 2.0) / 30f32.to_radians().tan();
    let radius_px = (r / d).asin().tan() * pixels_per_unit;
    let expected = std::f32::consts::PI * radius_px * radius_px;
    let mesh = shapes::uv_sphere(r, 64, 128);
    for eye in [
        Vec3::new(0.0, 0.0, d),
        Vec3::new(d * 0.6, d * 0.0, d * 0.8),
        Vec3::new(0.0, d * 0.6, d * 0.8),
    ] {
        let drawn = covered_pixels(&mesh, eye, size) as f32;
        let error = (drawn - expected).abs() / expected;
        println!(
            "sphere from {eye}: drawn {drawn} px, analytic {expected:.0} px, error {:.3}%",
            error * 100.0
        );
        assert!(error < 0.015, "sphere from {eye}: drawn {drawn}, expected {expected}");
    }
}

/// An animated sphere pack with clips "pulse" and "wave", written to `dir/NAME.pack`.
fn write_test_pack(dir: &Path) -> PathBuf {
    let bytes = shapes::animated_pack("test sphere", &shapes::uv_sphere(0.6, 16, 32), 24);
    let path = dir.join("sphere.pack");
    std::fs::write(&path, bytes).unwrap();
    path
}

fn read_all(paths: &[PathBuf]) -> Vec<Vec<u8>> {
    paths.iter().map(|p| std::fs::read(p).unwrap()).collect()
}

const SCRIPT: &str = "\
0.1 key Up
0.2 orbit 40 10
0.3 key W
0.4 clip wave
0.5 key Space
0.6 key Right
0.7 key Space
0.8 zoom 1.5
";

fn render_script(
    pack_path: &Path,
    out: &Path,
    script: &Script,
    frames: usize,
) -> (headless::HeadlessReport, Vec<Vec<u8>>) {
    let mapped = surfpack_runtime::MappedPack::open(pack_path).unwrap();
    let mut app = App::new(mapped.pack()).unwrap();
    let report = headless::render(&mut app, &options(out, frames), Control::Script(script), None).unwrap();
    let mut bytes = read_all(&report.frames);
    bytes.push(std::fs::read(&report.contact_sheet).unwrap());
    (report, bytes)
}

#[test]
fn one_script_gives_identical_bytes_on_every_run() {
    let dir = temp_dir("determinism");
    let pack = write_test_pack(&dir);
    let script = Script::parse(SCRIPT).unwrap();
    let (report, first) = render_script(&pack, &dir.join("a"), &script, 30);
    let (_, second) = render_script(&pack, &dir.join("b"), &script, 30);
    assert_eq!(first.len(), 31);
    assert!(first == second, "two runs of one script differ");
    // The script changed something: frames differ from an unscripted run.
    let (_, plain) = render_script(&pack, &dir.join("c"), &Script::default(), 30);
    assert_eq!(first[0], plain[0], "frame 0 comes before the first event");
    assert_ne!(first[29], plain[29]);
    // The animation moves: consecutive frames differ.
    assert_ne!(first[1], first[2]);
    assert!(report.contact_sheet.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_replayed_recording_reproduces_the_scripted_run() {
    let dir = temp_dir("replay");
    let pack_path = write_test_pack(&dir);
    let mapped = surfpack_runtime::MappedPack::open(&pack_path).unwrap();
    let script = Script::parse(SCRIPT).unwrap();
    let mut recording = Recording::default();
    let mut app = App::new(mapped.pack()).unwrap();
    let scripted = headless::render(
        &mut app,
        &options(&dir.join("s"), 25),
        Control::Script(&script),
        Some(&mut recording),
    )
    .unwrap();
    let file = dir.join("session.rec");
    recording.save(&file).unwrap();
    let loaded = Recording::load(&file).unwrap();
    assert_eq!(loaded.frames.len(), 25);
    let mut app = App::new(mapped.pack()).unwrap();
    let replayed = headless::render(&mut app, &options(&dir.join("r"), 25), Control::Replay(&loaded), None).unwrap();
    assert!(read_all(&scripted.frames) == read_all(&replayed.frames));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_animated_pack_renders_non_empty_frames() {
    // A generated mesh sequence (a deforming sphere in two clips): the mesh must cover a
    // visible part of every frame.
    let bytes = surfpack_formats::write::aligned_copy(&shapes::animated_pack("t", &shapes::uv_sphere(0.6, 16, 32), 24));
    let pack = Pack::from_bytes(&bytes).unwrap();
    let mut app = App::new(pack).unwrap();
    app.view.ground = false;
    let dir = temp_dir("nonempty");
    let report = headless::render(&mut app, &options(&dir, 12), Control::None, None).unwrap();
    let total = 160 * 120;
    for (i, &n) in report.drawn_pixels.iter().enumerate() {
        assert!(n > total / 20 && n < total, "frame {i}: {n} of {total} pixels drawn");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_demo_pack_renders_non_empty_frames_in_every_clip() {
    // The demo character (the synthetic performer), at a low resolution to keep the test fast.
    let character = surfpack_offline::build::demo::demo_character(2000).unwrap();
    let (bytes, _) = surfpack_offline::encode::encode_character(&character).unwrap();
    let bytes = surfpack_formats::write::aligned_copy(&bytes);
    let pack = Pack::from_bytes(&bytes).unwrap();
    assert!(pack.clip_count() >= 4, "walk, run, jump, idle");
    let mut app = App::new(pack).unwrap();
    app.view.ground = false;
    let dir = temp_dir("demo");
    // Tab moves to the next clip every 20 frames (0.67 s at 30 fps).
    let script: String = (1..pack.clip_count())
        .map(|c| format!("{:.3} key Tab\n", c as f64 * 20.0 / 30.0))
        .collect();
    let script = Script::parse(&script).unwrap();
    let frames = 20 * pack.clip_count();
    let report = headless::render(&mut app, &options(&dir, frames), Control::Script(&script), None).unwrap();
    let total = 160 * 120;
    for (i, &n) in report.drawn_pixels.iter().enumerate() {
        assert!(
            n > total / 100 && n < total / 2,
            "frame {i} (clip {}): {n} of {total} pixels drawn",
            i / 20
        );
    }
    assert_eq!(
        app.player().expect("plain clips play without the controller").clip(),
        pack.clip_count() - 1,
        "the script reached the last clip"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn player() -> Command {
    Command::new(env!("CARGO_BIN_EXE_surfpack-player"))
}

#[test]
fn a_malformed_script_file_is_refused_with_its_line() {
    let dir = temp_dir("badscript");
    let pack = write_test_pack(&dir);
    let script = dir.join("bad.script");
    std::fs::write(&script, "0.0 key Up\n# fine so far\n1.0 key Sideways\n").unwrap();
    let out = player()
        .arg(&pack)
        .args(["--headless", "--frames", "2", "--out"])
        .arg(dir.join("frames"))
        .arg("--script")
        .arg(&script)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("bad.script:3: unknown key 'Sideways'"), "{stderr}");
    assert!(!dir.join("frames").exists(), "nothing rendered for a bad script");
    // A clip the pack does not have is caught before rendering too, with its line.
    std::fs::write(&script, "\n0.5 clip sprint\n").unwrap();
    let out = player()
        .arg(&pack)
        .arg("--headless")
        .arg("--script")
        .arg(&script)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("bad.script:2: the pack has no clip 'sprint' (clips: pulse, wave)"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn without_a_display_the_player_says_so_and_renders_headless() {
    let dir = temp_dir("nodisplay");
    let pack = write_test_pack(&dir);
    let frames = dir.join("frames");
    let out = player()
        .arg(&pack)
        .args(["--frames", "3", "--size", "64x48", "--out"])
        .arg(&frames)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let first = stdout.lines().next().unwrap_or("");
    assert!(first.starts_with("no display available"), "{stdout}");
    assert!(stdout.contains(&frames.display().to_string()), "{stdout}");
    assert!(frames.join("frame_00002.png").exists() && frames.join("contact_sheet.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_corrupt_pack_is_named_in_the_error() {
    let dir = temp_dir("corrupt");
    let path = dir.join("broken.pack");
    std::fs::write(&path, b"SURFPACK but not really a pack").unwrap();
    let out = player().arg(&path).arg("--headless").output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("broken.pack"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn root_motion_carries_on_across_loops_and_clip_changes() {
    // A cube that walks +X at 1 m/s in clip "walk" (looping, 10 frames at 10 fps) and turns
    // in place in clip "turn".
    let mesh = shapes::cube(0.2);
    let n = mesh.positions.len();
    let frames: Vec<&[[f32; 3]]> = (0..10).map(|_| mesh.positions.as_slice()).collect();
    let walk_root: Vec<surfpack_formats::RootKey> = (0..10)
        .map(|f| surfpack_formats::RootKey {
            translation: [f as f32 * 0.1, 0.0, 0.0],
            yaw: 0.0,
        })
        .collect();
    let turn_root: Vec<surfpack_formats::RootKey> = (0..10)
        .map(|f| surfpack_formats::RootKey {
            translation: [0.0; 3],
            yaw: f as f32 * 0.1,
        })
        .collect();
    let clip = |name: &str, root: &[surfpack_formats::RootKey]| {
        surfpack_formats::write::quantize_clip(name, 10.0, true, n, &frames, Some(root))
            .unwrap()
            .clip
    };
    let pack = surfpack_formats::PackContents {
        name: "walker".into(),
        topology: surfpack_formats::Topology {
            vertex_count: n as u32,
            triangles: mesh.triangles.clone(),
            render: None,
        },
        clips: vec![clip("walk", &walk_root), clip("turn", &turn_root)],
        ..surfpack_formats::PackContents::default()
    };
    let bytes = surfpack_formats::write::aligned_copy(&surfpack_formats::write::encode_pack(&pack));
    let mut app = App::new(Pack::from_bytes(&bytes).unwrap()).unwrap();
    let at = |app: &App<'_>| Vec3::from_array(app.world_root().translation);
    let dt = 1.0 / 30.0;
    let mut previous = at(&app);
    // 2.5 s of walking spans two loop wraps; the root moves 1/30 m every step, no jumps.
    for step in 0..75 {
        app.tick(dt);
        let now = at(&app);
        let moved = now.x - previous.x;
        assert!((moved - dt).abs() < 1e-3, "step {step}: moved {moved}");
        previous = now;
    }
    assert!((previous.x - 2.5).abs() < 1e-2, "{previous}");
    // One long step spanning several loops (rate 4, a 0.9 s stall) moves 3.6 m, not less.
    app.apply(&surfpack_player::input::Input::Key(surfpack_player::input::Key::Up));
    for _ in 0..11 {
        app.apply(&surfpack_player::input::Input::Key(surfpack_player::input::Key::Up));
    }
    assert_eq!(app.player().unwrap().rate(), 4.0);
    app.tick(0.9);
    let far = at(&app);
    assert!((far.x - previous.x - 3.6).abs() < 1e-2, "moved {}", far.x - previous.x);
    previous = far;
    // Switching clips keeps the character where it stands (and the rate), then it turns in
    // place.
    app.apply(&surfpack_player::input::Input::Clip("turn".into()));
    let after = app.world_root();
    assert!(
        (Vec3::from_array(after.translation) - previous).length() < 1e-4,
        "{:?} vs {previous}",
        after.translation
    );
    for _ in 0..45 {
        app.tick(dt);
    }
    let turned = app.world_root();
    assert!((Vec3::from_array(turned.translation) - previous).length() < 1e-3);
    // 1 rad/s for 1.5 s at the kept rate of 4.
    assert!(
        (turned.yaw - after.yaw - 6.0).abs() < 1e-2,
        "turned {}",
        turned.yaw - after.yaw
    );
}

#[test]
fn two_processes_running_one_script_write_identical_files() {
    let dir = temp_dir("processes");
    let pack = write_test_pack(&dir);
    let script = dir.join("s.script");
    std::fs::write(&script, SCRIPT).unwrap();
    let run = |out: &str| {
        let status = player()
            .arg(&pack)
            .args(["--headless", "--frames", "12", "--size", "120x90", "--out"])
            .arg(dir.join(out))
            .arg("--script")
            .arg(&script)
            .status()
            .unwrap();
        assert!(status.success());
        let mut names: Vec<_> = std::fs::read_dir(dir.join(out))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        names.sort();
        names.iter().map(|p| std::fs::read(p).unwrap()).collect::<Vec<_>>()
    };
    let (a, b) = (run("a"), run("b"));
    assert_eq!(a.len(), 13);
    assert!(a == b, "two processes wrote different bytes");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Summed difference from the background over the image, per channel (how much ink).
fn ink(image: &Rasterizer, background: &Rasterizer) -> f64 {
    let channel = |p: u32, shift: u32| ((p >> shift) & 0xff) as f64;
    image
        .pixels()
        .iter()
        .zip(background.pixels())
        .map(|(&a, &b)| {
            (0..3)
                .map(|k| (channel(a, k * 8) - channel(b, k * 8)).abs())
                .sum::<f64>()
        })
        .sum()
}

#[test]
fn supersampling_blends_edge_pixels_and_keeps_the_coverage() {
    use surfpack_player::antialias::FrameTarget;
    let bytes =
        surfpack_formats::write::aligned_copy(&shapes::animated_pack("sphere", &shapes::uv_sphere(0.6, 24, 48), 4));
    let pack = Pack::from_bytes(&bytes).unwrap();
    let (w, h) = (160, 120);
    let background = Rasterizer::new(w, h);
    let render = |factor: usize| {
        let mut app = App::new(pack).unwrap();
        app.view.ground = false;
        let mut target = FrameTarget::new(w, h, factor);
        target.render(&mut app);
        target.image().pixels().to_vec()
    };
    let (plain, smooth) = (render(1), render(2));
    let as_image = |pixels: &[u32]| {
        let mut r = Rasterizer::new(w, h);
        r.pixels_mut().copy_from_slice(pixels);
        r
    };
    let (plain, smooth) = (as_image(&plain), as_image(&smooth));
    // Without AA a silhouette pixel is the mesh's colour or the background's; with it, most
    // pixels along the edge (mesh pixels next to background) take a mix of the two. The
    // background is the sky gradient, compared pixel by pixel.
    let at = |r: &Rasterizer, x: usize, y: usize| r.pixels()[y * w + x];
    let is_background = |x: usize, y: usize| at(&plain, x, y) == at(&background, x, y);
    let (mut edge, mut mixed) = (0, 0);
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let next_to_background = [(x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)]
                .iter()
                .any(|&(i, j)| is_background(i, j));
            if !is_background(x, y) && next_to_background {
                edge += 1;
                mixed += usize::from(at(&smooth, x, y) != at(&plain, x, y));
            }
        }
    }
    assert!(edge > 100 && mixed * 2 > edge, "{mixed} of {edge} edge pixels blended");
    // The coverage is the same: the total ink differs by a few percent at most.
    let (a, b) = (ink(&plain, &background), ink(&smooth, &background));
    assert!(a > 0.0 && (a - b).abs() < 0.05 * a, "ink {a} vs {b}");
}
