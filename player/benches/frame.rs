//! Frame time of the player for a 10,000-triangle mesh at 640x480, split into the stages the
//! HUD shows: sample (runtime decode + interpolation), normals, raster (clear, ground, shadow,
//! mesh). Each stage is timed inside real frames (`App::render`), so the split adds up to the
//! whole frame.

use criterion::{criterion_group, criterion_main, Criterion};
use std::time::Duration;
use surfpack_player::app::{App, StageTimes};
use surfpack_player::raster::Rasterizer;
use surfpack_player::shapes;
use surfpack_runtime::Pack;

fn frame(c: &mut Criterion) {
    // 2 * 100 * (51 - 1) = 10,000 triangles, 5,002 vertices.
    let mesh = shapes::uv_sphere(1.0, 51, 100);
    assert_eq!(mesh.triangles.len(), 10_000);
    let bytes = surfpack_formats::write::aligned_copy(&shapes::animated_pack("bench", &mesh, 30));
    let pack = Pack::from_bytes(&bytes).expect("generated pack validates");
    let mut app = App::new(pack).expect("pack has clips");
    let mut image = Rasterizer::new(640, 480);

    let mut group = c.benchmark_group("frame_640x480_10k_triangles");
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
                for _ in 0..iters {
                    app.tick(1.0 / 60.0);
                    sum += pick(&app.render(&mut image));
                }
                sum
            })
        });
    }
    group.finish();
}

criterion_group!(benches, frame);
criterion_main!(benches);
