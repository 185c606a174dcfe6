//! One clip frame at 10,000 vertices, decode included: the coded clip (the default tolerance)
//! against the same clip on the u16 grid (`tolerance = 0`, today's raw path) and a plain copy of
//! the same output bytes, in the same run; and a skinned clip (the walk captured with skinning
//! alone, stored as its joints) against that clip on the u16 grid. Playing at 60 Hz a 30 fps clip decodes a stored frame
//! every other output frame; at 30 Hz every output frame (the worst steady case). Also prints
//! the bytes of both packs, and the same frames read from storage through a page
//! (`Pack::from_storage`).
//!
//! And a morph-target clip (the rest pose plus twelve smooth shapes mixed per frame, as a glTF
//! morph source is) stored modal (format 11), against that clip on the u16 grid.
//!
//! `cargo bench -p surfpack-offline --bench codec`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;
use std::time::Duration;
use surfpack_formats::write::aligned_copy;
use surfpack_offline::encode::encode_character_with;
use surfpack_offline::performer::{CaptureOptions, Motion, Performer};
use surfpack_runtime::formats::Checksum;
use surfpack_runtime::{ClipPlayer, Pack, ScratchBuffer};
use timing::side_by_side;

const VERTICES: usize = 10_000;

#[path = "../../runtime/benches/support/timing.rs"]
mod timing;

fn clip_frame(c: &mut Criterion) {
    let performer = Performer::new(VERTICES).unwrap();
    let walk = performer.capture("walk", &Motion::Gait { speed: 1.4 }, &CaptureOptions::default());
    let character = performer.character("performer", vec![walk]);
    let n = character.vertex_count;
    let coded_bytes = aligned_copy(
        &encode_character_with(&character, surfpack_offline::codec::DEFAULT_TOLERANCE)
            .unwrap()
            .0,
    );
    let raw_bytes = aligned_copy(&encode_character_with(&character, 0.0).unwrap().0);
    let (coded, raw) = (&coded_bytes, &raw_bytes);
    println!(
        "\n{n} vertices, {} frames: coded pack {} bytes, u16 grid pack {} bytes ({:.2}x)",
        character.sequences[0].frames.len(),
        coded.len(),
        raw.len(),
        coded.len() as f64 / raw.len() as f64
    );
    let coded = Pack::from_bytes(coded).unwrap();
    let raw = Pack::from_bytes(raw).unwrap();
    let mut scratch = ScratchBuffer::for_pack(&coded);
    let mut none = ScratchBuffer::for_pack(&raw);
    let mut out = vec![[0.0f32; 3]; n];
    let source = vec![[1.0f32; 3]; n];

    let mut group = c.benchmark_group(format!("clip frame, {n} vertices"));
    group.throughput(Throughput::Elements(n as u64));
    for (label, dt) in [("60 Hz", 1.0 / 60.0), ("30 Hz", 1.0 / 30.0)] {
        for (name, pack, scratch) in [("u16 grid", &raw, &mut none), ("coded", &coded, &mut scratch)] {
            let mut frame = clip_frames(pack, scratch, dt);
            group.bench_function(format!("{name}, advancing at {label}"), |b| b.iter(&mut frame));
        }
    }
    // A skinned clip: the same walk captured with skinning alone (no pose shape, no dynamics),
    // stored as its joints per frame, against that clip on the u16 grid.
    let lbs = CaptureOptions {
        dynamics: false,
        pose_shape: false,
        ..Default::default()
    };
    let lbs_walk = performer.capture("walk", &Motion::Gait { speed: 1.4 }, &lbs);
    let lbs_character = performer.character("performer", vec![lbs_walk]);
    let skinned_bytes = aligned_copy(
        &encode_character_with(&lbs_character, surfpack_offline::codec::DEFAULT_TOLERANCE)
            .unwrap()
            .0,
    );
    let mut lbs_vertices = lbs_character.clone();
    lbs_vertices.skinning = None;
    let lbs_raw_bytes = aligned_copy(&encode_character_with(&lbs_vertices, 0.0).unwrap().0);
    let skinned = Pack::from_bytes(&skinned_bytes).unwrap();
    assert!(matches!(
        skinned.clip(0).unwrap().encoding(),
        surfpack_runtime::formats::ArchivedPositionEncoding::Skinned(_)
    ));
    let lbs_raw = Pack::from_bytes(&lbs_raw_bytes).unwrap();
    println!(
        "skinning alone: skinned pack {} bytes ({} joints), u16 grid pack {} bytes",
        skinned_bytes.len(),
        skinned.archive().skin.as_ref().map_or(0, |s| s.joint_count.to_native()),
        lbs_raw_bytes.len()
    );
    let mut skinned_scratch = ScratchBuffer::for_pack(&skinned);
    let mut lbs_none = ScratchBuffer::for_pack(&lbs_raw);
    for (label, dt) in [("60 Hz", 1.0 / 60.0), ("30 Hz", 1.0 / 30.0)] {
        for (name, pack, scratch) in [
            ("skinning alone, u16 grid", &lbs_raw, &mut lbs_none),
            ("skinning alone, skinned", &skinned, &mut skinned_scratch),
        ] {
            let mut frame = clip_frames(pack, scratch, dt);
            group.bench_function(format!("{name}, advancing at {label}"), |b| b.iter(&mut frame));
        }
    }
    // A morph-target clip, stored modal.
    let morph = morph_character(&character, 12);
    let modal_bytes = aligned_copy(
        &encode_character_with(&morph, surfpack_offline::codec::DEFAULT_TOLERANCE)
            .unwrap()
            .0,
    );
    let morph_raw_bytes = aligned_copy(&encode_character_with(&morph, 0.0).unwrap().0);
    let modal = Pack::from_bytes(&modal_bytes).unwrap();
    let morph_raw = Pack::from_bytes(&morph_raw_bytes).unwrap();
    let surfpack_runtime::formats::ArchivedPositionEncoding::Modal(m) = modal.clip(0).unwrap().encoding() else {
        panic!("the morph clip is not modal");
    };
    let modes = modal.archive().displacements[m.basis.to_native() as usize]
        .rank
        .to_native();
    println!(
        "morph targets: modal pack {} bytes ({modes} modes), u16 grid pack {} bytes",
        modal_bytes.len(),
        morph_raw_bytes.len()
    );
    let mut modal_scratch = ScratchBuffer::for_pack(&modal);
    let mut morph_none = ScratchBuffer::for_pack(&morph_raw);
    group.bench_function("plain copy of the output bytes", |b| {
        b.iter(|| black_box(&mut out).copy_from_slice(black_box(&source)))
    });
    group.finish();

    // The ratios, side by side in this run: the cases taking turns in rounds of about 2 ms
    // each (`timing::side_by_side`), a ratio taken round by round.
    let budget = Duration::from_secs(3);
    for (label, dt) in [("60 Hz", 1.0f32 / 60.0), ("30 Hz", 1.0 / 30.0)] {
        // The same packs read from storage (bytes in memory behind `ReadAt`) through the
        // default 16 KiB page: the cost of copying the streams through the page.
        let (mut ri, mut ci, mut page) = (vec![0u8; raw_bytes.len()], vec![0u8; coded_bytes.len()], [0u16; 64]);
        let (raw_store, coded_store): (&[u8], &[u8]) = (&raw_bytes, &coded_bytes);
        let raw_streamed = Pack::from_storage(&raw_store, &mut ri, &mut page, Checksum::Verify).unwrap();
        let coded_streamed = Pack::from_storage(&coded_store, &mut ci, &mut page, Checksum::Verify).unwrap();
        let (mut raw_streamed_scratch, mut coded_streamed_scratch) = (
            ScratchBuffer::for_pack(&raw_streamed),
            ScratchBuffer::for_pack(&coded_streamed),
        );
        let mut copy = || black_box(&mut out).copy_from_slice(black_box(&source));
        let t = side_by_side(
            budget,
            &mut [
                ("grid", &mut clip_frames(&raw, &mut none, dt)),
                ("coded", &mut clip_frames(&coded, &mut scratch, dt)),
                ("skinning alone, grid", &mut clip_frames(&lbs_raw, &mut lbs_none, dt)),
                ("skinned", &mut clip_frames(&skinned, &mut skinned_scratch, dt)),
                ("morph, grid", &mut clip_frames(&morph_raw, &mut morph_none, dt)),
                ("modal", &mut clip_frames(&modal, &mut modal_scratch, dt)),
                (
                    "grid, streamed",
                    &mut clip_frames(&raw_streamed, &mut raw_streamed_scratch, dt),
                ),
                (
                    "coded, streamed",
                    &mut clip_frames(&coded_streamed, &mut coded_streamed_scratch, dt),
                ),
                ("copy", &mut copy),
            ],
        );
        let (grid, code, copy) = (t.median("grid"), t.median("coded"), t.median("copy"));
        println!(
            "{label}: morph targets: u16 grid {:?}, modal {:?} per frame ({} the grid)",
            t.median("morph, grid"),
            t.median("modal"),
            t.ratio_text("modal", "morph, grid")
        );
        println!(
            "{label}: skinning alone: u16 grid {:?}, skinned {:?} per frame ({} the grid)",
            t.median("skinning alone, grid"),
            t.median("skinned"),
            t.ratio_text("skinned", "skinning alone, grid")
        );
        println!(
            "{label}: u16 grid {grid:?}, coded {code:?} per frame ({} the grid), plain copy {copy:?} (grid {:.2}x, coded {:.2}x the copy); from storage through a 16 KiB page: grid {:?}, coded {:?}",
            t.ratio_text("coded", "grid"),
            t.ratio("grid", "copy"),
            t.ratio("coded", "copy"),
            t.median("grid, streamed"),
            t.median("coded, streamed")
        );
    }
}

/// One frame of clip 0 of `pack` a call, played on `dt` seconds a frame through `scratch`, into an
/// output of its own.
fn clip_frames<'p>(pack: &'p Pack<'p>, scratch: &'p mut ScratchBuffer, dt: f32) -> impl FnMut() + 'p {
    let mut player = ClipPlayer::new(pack, 0).unwrap();
    let mut out = vec![[0.0f32; 3]; pack.vertex_count()];
    move || {
        player.advance(dt);
        player.sample(pack, &mut scratch.get(), black_box(&mut out)).unwrap()
    }
}

/// `character`'s first frame plus `shapes` smooth displacements of about 2% of its size, mixed
/// by per-frame weights: a clip of rank `shapes` about its mean.
fn morph_character(
    character: &surfpack_offline::character::Character,
    shapes: usize,
) -> surfpack_offline::character::Character {
    let rest = character.sequences[0].frames[0].clone();
    let frames = character.sequences[0].frames.len();
    let size = surfpack_offline::codec::bounds(character).1;
    let mut morph = character.clone();
    morph.skinning = None;
    let seq = &mut morph.sequences[0];
    seq.joints = None;
    seq.root_motion = None;
    seq.frames = (0..frames)
        .map(|f| {
            let weights: Vec<f32> = (0..shapes)
                .map(|k| (std::f32::consts::TAU * f as f32 * (k + 1) as f32 / frames as f32 + k as f32).sin())
                .collect();
            rest.iter()
                .map(|p| {
                    let mut q = *p;
                    for (k, w) in weights.iter().enumerate() {
                        let s = 0.02 * size / shapes as f32 * (p[(k + 1) % 3] * (k + 2) as f32 * 3.0 / size).sin();
                        q[k % 3] += w * s;
                    }
                    q
                })
                .collect()
        })
        .collect();
    morph
}

criterion_group!(benches, clip_frame);
criterion_main!(benches);
