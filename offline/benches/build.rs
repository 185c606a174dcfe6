//! The builder's stages on real files: glTF import (bake), welding, encoding, and a whole
//! `build_manifest`, on the in-repo Fox and (when present) the shared Horse.
//!
//! `cargo bench -p surfpack-offline --bench build`

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use surfpack_offline::build::build_manifest;
use surfpack_offline::build::manifest::Manifest;
use surfpack_offline::encode::encode_character;
use surfpack_offline::import::gltf::{load, GltfOptions};
use surfpack_offline::import::weld::{default_tolerance, weld};
use surfpack_offline::progress::Silent;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn shared_horse() -> Option<PathBuf> {
    let mut dir = Some(repo());
    while let Some(d) = dir {
        let p = d.join("shared/data/threejs-horse-morph/Horse.glb");
        if p.is_file() {
            return Some(p);
        }
        dir = d.parent().map(Path::to_path_buf);
    }
    None
}

fn stages(c: &mut Criterion, label: &str, path: &Path) {
    let options = GltfOptions {
        looping: true,
        ..GltfOptions::default()
    };
    c.bench_function(&format!("{label}: import (bake every animation at 30 fps)"), |b| {
        b.iter(|| load(black_box(path), &options).unwrap())
    });
    let raw = load(path, &options).unwrap();
    let tolerance = default_tolerance(&raw);
    c.bench_function(&format!("{label}: weld"), |b| {
        b.iter(|| {
            let mut ch = raw.clone();
            weld(&mut ch, tolerance)
        })
    });
    let mut welded = raw.clone();
    weld(&mut welded, tolerance);
    c.bench_function(&format!("{label}: encode (quantize, serialize, validate)"), |b| {
        b.iter(|| encode_character(black_box(&welded)).unwrap())
    });
}

fn bench(c: &mut Criterion) {
    stages(c, "fox", &repo().join("tests/data/Fox.glb"));
    match shared_horse() {
        Some(horse) => stages(c, "horse", &horse),
        None => eprintln!("note: shared/data Horse.glb not found; skipping the horse"),
    }
    let manifest = Manifest::load(&repo().join("examples/fox.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fox.pack");
    c.bench_function("fox: build_manifest examples/fox.toml (incl. atomic write)", |b| {
        b.iter(|| build_manifest(&manifest, &out, &Silent).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
