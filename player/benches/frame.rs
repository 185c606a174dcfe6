//! Frame time of the player at 640x480 for about 10,000 triangles, split into the stages the
//! HUD shows: sample (runtime decode + interpolation), normals, raster (clear, ground, shadow,
//! mesh). Each stage is timed inside real frames (`App::render`), so the split adds up to the
//! whole frame. Three runs: a UV sphere of exactly 10,000 triangles, the demo performer's
//! walk clip (5,000-vertex target, about 10,300 triangles), and the demo pack under the motion
//! controller (locomotion space, a transition requested every 20 frames, so about a quarter of
//! the frames blend two motions). Then the whole frame of the demo under the controller at
//! 960x540 and 1920x1080, without anti-aliasing and with 2x2 supersampling (`--aa 2`).
//! Last, the Khronos Fox (tests/data/Fox.glb, built in one shot) at 960x540 with its
//! base-colour texture and without its render layout (plain albedo), to price the textured
//! surface path (issue 15).

use criterion::{criterion_group, criterion_main, Criterion};
use std::time::Duration;
use surfpack_player::antialias::FrameTarget;
use surfpack_player::app::{App, StageTimes};
use surfpack_player::input::{Input, Key};
use surfpack_player::raster::Rasterizer;
use surfpack_player::shapes;
use surfpack_runtime::Pack;

fn bench_pack(c: &mut Criterion, group_name: &str, pack_bytes: &[u8], request_every: Option<u64>) {
    let bytes = surfpack_formats::write::aligned_copy(pack_bytes);
    let pack = Pack::from_bytes(&bytes).expect("generated pack validates");
    let mut app = App::new(pack).expect("pack has clips");
    let mut image = Rasterizer::new(640, 480);
    println!(
        "{group_name}: {} vertices, {} triangles, 640x480",
        pack.vertex_count(),
        pack.triangle_count()
    );
    let mut group = c.benchmark_group(group_name);
    type Pick = fn(&StageTimes) -> Duration;
    let stages: [(&str, Pick); 4] = [
        ("sample", |s| s.sample),
        ("normals", |s| s.normals),
        ("raster", |s| s.raster),
        ("total", |s| s.total()),
    ];
    for (name, pick) in stages {
        group.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let mut sum = Duration::ZERO;
                for i in 0..iters {
                    if request_every.is_some_and(|n| i % n == 0) {
                        app.apply(&Input::Key(Key::Tab));
                    }
                    app.tick(1.0 / 60.0);
                    sum += pick(&app.render(&mut image));
                }
                sum
            })
        });
    }
    group.finish();
}

/// Whole frames (sample, normals, raster and the anti-aliasing resolve) at kiosk sizes.
fn bench_sizes(c: &mut Criterion, pack_bytes: &[u8]) {
    let bytes = surfpack_formats::write::aligned_copy(pack_bytes);
    let pack = Pack::from_bytes(&bytes).expect("generated pack validates");
    let mut app = App::new(pack).expect("pack has clips");
    let mut group = c.benchmark_group("demo_controller_sizes");
    for (width, height) in [(960, 540), (1920, 1080)] {
        for factor in [1, 2] {
            let mut target = FrameTarget::new(width, height, factor);
            let name = format!("{width}x{height}_aa{factor}");
            group.bench_function(name, |b| {
                b.iter_custom(|iters| {
                    let mut sum = Duration::ZERO;
                    for i in 0..iters {
                        if i % 20 == 0 {
                            app.apply(&Input::Key(Key::Tab));
                        }
                        app.tick(1.0 / 60.0);
                        sum += target.render(&mut app).total();
                    }
                    sum
                })
            });
        }
    }
    group.finish();
}

/// The Fox with and without its texture: whole frames at 960x540, no anti-aliasing and 2x2.
fn bench_fox(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("surfpack-bench-fox-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let fox = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/Fox.glb");
    let out = dir.join("fox.pack");
    let manifest = surfpack_offline::build::manifest::Manifest::for_source(&fox).expect("Fox manifest");
    surfpack_offline::build::build_manifest(&manifest, &out, &surfpack_offline::progress::Silent).expect("Fox builds");
    let textured = std::fs::read(&out).expect("Fox pack");
    let _ = std::fs::remove_dir_all(&dir);
    // The same pack without its render layout: what the player drew before issue 15.
    let archived = surfpack_formats::contents(
        &surfpack_formats::write::aligned_copy(&textured),
        surfpack_formats::Checksum::Verify,
    )
    .expect("Fox pack validates");
    let mut plain = archived;
    plain.topology.render = None;
    let plain = surfpack_formats::write::encode_pack(&plain);
    let mut group = c.benchmark_group("fox_960x540");
    for (name, bytes) in [("textured", &textured), ("plain", &plain)] {
        let bytes = surfpack_formats::write::aligned_copy(bytes);
        let pack = Pack::from_bytes(&bytes).expect("Fox pack validates");
        let mut app = App::new(pack).expect("pack has clips");
        assert_eq!(app.surface().and_then(|s| s.texture()).is_some(), name == "textured");
        for factor in [1, 2] {
            let mut target = FrameTarget::new(960, 540, factor);
            group.bench_function(format!("{name}_aa{factor}"), |b| {
                b.iter_custom(|iters| {
                    let mut sum = Duration::ZERO;
                    for _ in 0..iters {
                        app.tick(1.0 / 60.0);
                        sum += target.render(&mut app).total();
                    }
                    sum
                })
            });
        }
    }
    group.finish();
}

fn frame(c: &mut Criterion) {
    // 2 * 100 * (51 - 1) = 10,000 triangles, 5,002 vertices.
    let mesh = shapes::uv_sphere(1.0, 51, 100);
    assert_eq!(mesh.triangles.len(), 10_000);
    bench_pack(
        c,
        "sphere_10k_triangles",
        &shapes::animated_pack("bench", &mesh, 30),
        None,
    );

    use surfpack_offline::build::demo;
    let mut character = demo::demo_character(demo::DEMO_VERTICES).expect("demo performer builds");
    let (bytes, _) = surfpack_offline::encode::encode_character(&character).expect("demo encodes");
    bench_pack(c, "demo_performer", &bytes, None);
    let (bytes, _, _) = demo::encode_demo(&mut character).expect("demo with motion encodes");
    bench_pack(c, "demo_controller", &bytes, Some(20));
    bench_sizes(c, &bytes);
    bench_fox(c);
}

criterion_group!(benches, frame);
criterion_main!(benches);
