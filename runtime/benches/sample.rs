//! Clip sampling against a plain copy of the same output bytes, and opening a 100 MB pack.
//!
//! `cargo bench -p surfpack-runtime --bench sample`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;
use std::time::Duration;
use surfpack_formats::write::{aligned_copy, encode_pack, quantize_clip, write_atomic};
use surfpack_formats::{Checksum, PackContents, Topology};
use surfpack_runtime::{vertex_normals, ClipPlayer, MappedPack, Pack, Scratch};
use timing::time_per_call;

const VERTICES: usize = 10_000;

/// A pack with one clip of `frames` frames of a rippling 100 x 100 grid.
fn grid_pack(frames: usize) -> Vec<u8> {
    let side = 100;
    let data: Vec<Vec<[f32; 3]>> = (0..frames)
        .map(|f| {
            let t = f as f32 * 0.05;
            (0..VERTICES)
                .map(|v| {
                    let (x, z) = ((v % side) as f32 * 0.01, (v / side) as f32 * 0.01);
                    [x, ((x * 9.0 + t).sin() + (z * 7.0 - t).cos()) * 0.05, z]
                })
                .collect()
        })
        .collect();
    let refs: Vec<&[[f32; 3]]> = data.iter().map(|f| f.as_slice()).collect();
    let mut triangles = Vec::new();
    for r in 0..side as u32 - 1 {
        for c in 0..side as u32 - 1 {
            let i = r * side as u32 + c;
            triangles.push([i, i + side as u32, i + 1]);
            triangles.push([i + 1, i + side as u32, i + side as u32 + 1]);
        }
    }
    encode_pack(&PackContents {
        name: "grid".into(),
        topology: Topology {
            vertex_count: VERTICES as u32,
            triangles,
            render: None,
        },
        clips: vec![quantize_clip("ripple", 30.0, true, VERTICES, &refs, None).unwrap().clip],
        ..Default::default()
    })
}

#[path = "support/timing.rs"]
mod timing;

fn sample_vs_copy(c: &mut Criterion) {
    let bytes = aligned_copy(&grid_pack(60));
    let pack = Pack::from_bytes(&bytes).unwrap();
    let mut player = ClipPlayer::new(&pack, 0).unwrap();
    player.set_time(0.517); // between two stored frames: the interpolating path
    let mut out = vec![[0.0f32; 3]; VERTICES];
    let source = vec![[1.0f32; 3]; VERTICES];
    let mut normals = vec![[0.0f32; 3]; VERTICES];

    let mut group = c.benchmark_group("sample_10k_vertices");
    group.throughput(Throughput::Elements(VERTICES as u64));
    group.bench_function("sample", |b| {
        b.iter(|| {
            player
                .sample(&pack, &mut Scratch::empty(), black_box(&mut out))
                .unwrap()
        })
    });
    group.bench_function("copy_same_output_bytes", |b| {
        b.iter(|| black_box(&mut out).copy_from_slice(&source))
    });
    group.bench_function("vertex_normals", |b| {
        b.iter(|| vertex_normals(black_box(&out), pack.triangles(), &mut normals))
    });
    group.finish();

    // The ratio, measured side by side in this run.
    let budget = Duration::from_millis(500);
    let sample = time_per_call(budget, || {
        player
            .sample(&pack, &mut Scratch::empty(), black_box(&mut out))
            .unwrap()
    });
    let copy = time_per_call(budget, || black_box(&mut out).copy_from_slice(black_box(&source)));
    let rate = |d: Duration| VERTICES as f64 / d.as_secs_f64() / 1e6;
    println!(
        "\nsample: {:.0} M vertices/s ({:?} per frame); plain copy of the same {} output bytes: {:.0} M vertices/s \
         ({:?}); sample / copy time = {:.2}x\n",
        rate(sample),
        sample,
        VERTICES * 12,
        rate(copy),
        copy,
        sample.as_secs_f64() / copy.as_secs_f64()
    );
}

fn open_100_mb(c: &mut Criterion) {
    // 10,000 vertices x 6 bytes per frame: 1,750 frames is about 105 MB.
    let bytes = grid_pack(1750);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big.pack");
    write_atomic(&path, &bytes).unwrap();
    let mb = bytes.len() as f64 / 1e6;
    drop(bytes);

    let mut group = c.benchmark_group(format!("open_{mb:.0}_MB"));
    group.sample_size(10);
    group.throughput(Throughput::Bytes(std::fs::metadata(&path).unwrap().len()));
    group.bench_function("mmap_checksum_validate", |b| {
        b.iter(|| MappedPack::open(black_box(&path)).unwrap())
    });
    let mapped = MappedPack::open(&path).unwrap();
    group.bench_function("validate_without_checksum", |b| {
        b.iter(|| Pack::from_bytes_with(black_box(mapped.bytes()), Checksum::Skip).unwrap())
    });
    group.finish();
}

criterion_group!(benches, sample_vs_copy, open_100_mb);
criterion_main!(benches);
