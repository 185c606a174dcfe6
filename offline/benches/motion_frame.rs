//! One runtime frame of the motion controller on a 10,000-vertex character: the hybrid
//! parametric blend (two sources plus interpolated nonlinear corrections) and an active
//! transition into a clip, against a plain copy of the same number of bytes in the same run.
//! Also prints the average wait from a request to the transition's start with 4 candidate points
//! per pair against 1, on this character and on the Fox (examples/fox_motion.toml).
//!
//! `cargo bench -p surfpack-offline --bench motion_frame` (`-- demo` for the demo's frames
//! alone: the demo pack as `surfpack demo` builds it, against the same pack with its clips on
//! the u16 grid).
//!
//! Bytes touched per frame: the pack data read (2 sources x 2 frames and 2 lattice samples x 2
//! phase keys of corrections, 6 bytes per vertex each; the target clip's 2 frames) plus the two
//! f32 output buffers written (12 bytes per vertex each). A seamless transition also reads its
//! bridge's displacement modes (6 bytes per vertex each).

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use std::hint::black_box;
use std::path::Path;
use surfpack_formats::write::aligned_copy;
use surfpack_offline::build::build_manifest;
use surfpack_offline::build::manifest::Manifest;
use surfpack_offline::fixtures::tube::Tube;
use surfpack_offline::motion::spec::{SpaceEntry, TransitionsSection};
use surfpack_offline::motion::stage::encode_motion_sections_at;
use surfpack_offline::motion::transitions::average_wait;
use surfpack_offline::progress::Silent;
use surfpack_offline::Character;
use surfpack_runtime::{Controller, ControllerConfig, Event, Motion, Pack};
use timing::side_by_side;

#[path = "../../runtime/benches/support/timing.rs"]
mod timing;

fn character() -> Character {
    Tube {
        rings: 100,
        segments: 100,
    }
    .character("tube10k")
}

fn build(candidates: u32) -> Vec<u8> {
    build_with(candidates, 0.0)
}

/// `seamless_below = 1` gives every transition a seamless variant (a bridge).
fn build_with(candidates: u32, seamless_below: f32) -> Vec<u8> {
    build_at(candidates, seamless_below, surfpack_offline::codec::DEFAULT_TOLERANCE)
}

/// At clip tolerance `tolerance` (0: the raw u16 grid, the clips as they were before the codec).
fn build_at(candidates: u32, seamless_below: f32, tolerance: f32) -> Vec<u8> {
    let mut c = character();
    let space = SpaceEntry {
        // Loose: the table stays at step 0.1 and the first phase keys, enough for timing.
        tolerance: Some(0.05),
        ..SpaceEntry::new("locomotion", &["walk", "run"], "speed")
    };
    let transitions = TransitionsSection {
        candidates,
        seamless_below,
        ..Default::default()
    };
    encode_motion_sections_at(&mut c, &[space], Some(&transitions), tolerance, &Silent)
        .unwrap()
        .0
}

fn fox_waits() {
    let manifest_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/fox_motion.toml");
    let text = std::fs::read_to_string(&manifest_path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut waits = Vec::new();
    for k in [1, 4] {
        let manifest = Manifest::parse(
            &text.replace("candidates = 4", &format!("candidates = {k}")),
            manifest_path.parent().unwrap(),
        )
        .unwrap();
        let out = dir.path().join(format!("fox{k}.pack"));
        build_manifest(&manifest, &out, &Silent).unwrap();
        let bytes = aligned_copy(&std::fs::read(&out).unwrap());
        let pack = Pack::from_bytes(&bytes).unwrap();
        waits.push(average_wait(&pack, Motion::Space(0), [180.0, 0.0], Motion::Clip(2), 40));
    }
    println!(
        "Fox: average wait from request to transition start (locomotion -> survey): 1 candidate {:.3} s, 4 candidates {:.3} s",
        waits[0], waits[1]
    );
}

fn frame(c: &mut Criterion) {
    let bytes = aligned_copy(&build(4));
    let pack = Pack::from_bytes(&bytes).unwrap();
    let one = aligned_copy(&build(1));
    let pack_one = Pack::from_bytes(&one).unwrap();
    println!(
        "tube10k: average wait from request to transition start (locomotion -> jump): 1 candidate {:.3} s, 4 candidates {:.3} s",
        average_wait(&pack_one, Motion::Space(0), [2.0, 0.0], Motion::Clip(2), 40),
        average_wait(&pack, Motion::Space(0), [2.0, 0.0], Motion::Clip(2), 40)
    );
    fox_waits();

    let n = pack.vertex_count();
    let (controller, _) = mid_transition(&pack);
    let (mut out, mut scratch) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
    let mut decode = surfpack_runtime::ScratchBuffer::for_pack(&pack);
    let touched = n * (2 * 2 * 6 + 2 * 2 * 6 + 2 * 6 + 2 * 12);
    let mut group = c.benchmark_group("motion frame, 10,000 vertices");
    group.throughput(Throughput::Bytes(touched as u64));
    group.bench_function("controller sample: hybrid blend + active transition", |b| {
        b.iter(|| {
            controller
                .sample(&pack, black_box(&mut out), &mut scratch, &mut decode.get())
                .unwrap()
        })
    });
    // The same frame with the clips on the raw u16 grid (tolerance 0): what the codec costs.
    let grid = aligned_copy(&build_at(4, 0.0, 0.0));
    let grid = Pack::from_bytes(&grid).unwrap();
    let (grid_controller, _) = mid_transition(&grid);
    let mut grid_decode = surfpack_runtime::ScratchBuffer::for_pack(&grid);
    let encodings: Vec<&str> = (0..pack.clip_count())
        .map(|c| match pack.clip(c).unwrap().encoding() {
            surfpack_runtime::formats::ArchivedPositionEncoding::QuantizedU16(_) => "u16",
            surfpack_runtime::formats::ArchivedPositionEncoding::Predictive(_) => "predictive",
            surfpack_runtime::formats::ArchivedPositionEncoding::Skinned(_) => "skinned",
            surfpack_runtime::formats::ArchivedPositionEncoding::Modal(_) => "modal",
        })
        .collect();
    println!(
        "tube10k: pack {} bytes with coded clips ({encodings:?}), {} with u16 clips",
        bytes.len(),
        grid.byte_len()
    );
    group.bench_function(
        "controller sample, u16 grid clips: hybrid blend + active transition",
        |b| {
            b.iter(|| {
                grid_controller
                    .sample(&grid, black_box(&mut out), &mut scratch, &mut grid_decode.get())
                    .unwrap()
            })
        },
    );
    // Playing on at 30 Hz (every sample needs new frames of both sources: coded clips decode
    // one stored frame each), the hybrid blend alone, 60 consecutive states in turn.
    for (label, pack) in [
        ("controller sample advancing at 30 Hz: hybrid blend, coded clips", &pack),
        (
            "controller sample advancing at 30 Hz: hybrid blend, u16 grid clips",
            &grid,
        ),
    ] {
        let states = advancing(pack, 60);
        let mut decode = surfpack_runtime::ScratchBuffer::for_pack(pack);
        let mut i = 0;
        group.bench_function(label, |b| {
            b.iter(|| {
                i = (i + 1) % states.len();
                states[i]
                    .sample(pack, black_box(&mut out), &mut scratch, &mut decode.get())
                    .unwrap()
            })
        });
    }
    let source = vec![1u8; touched];
    let mut target = vec![0u8; touched];
    group.bench_function("plain copy of the same bytes", |b| {
        b.iter(|| target.copy_from_slice(black_box(&source)))
    });
    group.finish();

    // The same with the transition's seamless variant: its displacement modes (i16) to read too.
    let seamless = aligned_copy(&build_with(4, 1.0));
    let seamless = Pack::from_bytes(&seamless).unwrap();
    let (controller, transition) = mid_transition(&seamless);
    assert!(controller.bridging());
    let basis = seamless.transition(transition).unwrap().bridge.as_ref().unwrap().basis;
    let rank = seamless.archive().displacements[basis.to_native() as usize]
        .rank
        .to_native() as usize;
    println!("seamless transition {transition}: a bridge of {rank} modes");
    let touched_seamless = touched + n * rank * 6;
    let mut decode = surfpack_runtime::ScratchBuffer::for_pack(&seamless);
    let mut group = c.benchmark_group("motion frame, 10,000 vertices, seamless");
    group.throughput(Throughput::Bytes(touched_seamless as u64));
    group.bench_function("controller sample: hybrid blend + active seamless transition", |b| {
        b.iter(|| {
            controller
                .sample(&seamless, black_box(&mut out), &mut scratch, &mut decode.get())
                .unwrap()
        })
    });
    // The first frame on a bridge whose basis is not in the scratch's two bridge slots (they
    // hold two other bridges' bases): its modes decode first.
    let basis_of = |t: usize| {
        seamless
            .transition(t)
            .unwrap()
            .bridge
            .as_ref()
            .unwrap()
            .basis
            .to_native()
    };
    let mut others = Vec::new();
    for frames in (30..300).step_by(7) {
        let (c, t) = mid_transition_after(&seamless, frames);
        if basis_of(t) != basis_of(transition) && others.iter().all(|(_, o)| basis_of(*o) != basis_of(t)) {
            others.push((c, t));
        }
        if others.len() == 2 {
            break;
        }
    }
    if others.len() == 2 {
        // After a frame of another transition through the same scratch (its frames fill the
        // clip caches, so both cases decode the sources from their key frames), the target's
        // basis out of the slots ([target, o0, o1]: o1 evicts it) or in one ([o0, target, o1]):
        // the difference is decoding the basis.
        let mut warmed = |order: [usize; 3]| {
            let mut warm = surfpack_runtime::ScratchBuffer::for_pack(&seamless);
            for k in order {
                let c = if k == 2 { &controller } else { &others[k].0 };
                c.sample(&seamless, &mut out, &mut scratch, &mut warm.get()).unwrap();
            }
            warm
        };
        for (label, warm) in [
            (
                "first frame after another transition's, its basis decoded into a slot",
                warmed([2, 0, 1]),
            ),
            (
                "first frame after another transition's, its basis already in a slot",
                warmed([0, 2, 1]),
            ),
        ] {
            group.bench_function(label, |b| {
                b.iter_batched(
                    || warm.clone(),
                    |mut decode| {
                        controller
                            .sample(&seamless, black_box(&mut out), &mut scratch, &mut decode.get())
                            .unwrap()
                    },
                    BatchSize::LargeInput,
                )
            });
        }
    } else {
        println!("fewer than three bridge bases: the first-frame case is not measured");
    }
    group.finish();
}

/// `count` consecutive states of a controller playing the space at 30 Hz.
fn advancing(pack: &Pack<'_>, count: usize) -> Vec<Controller> {
    advancing_at(pack, count, 30.0, [2.17, 0.0])
}

/// `count` consecutive states of a controller playing the space at `rate` Hz at `parameter`.
fn advancing_at(pack: &Pack<'_>, count: usize, rate: f32, parameter: [f32; 2]) -> Vec<Controller> {
    let mut controller = Controller::new(pack, Motion::Space(0), ControllerConfig::default()).unwrap();
    controller.set_parameter(parameter);
    (0..count)
        .map(|_| {
            controller.advance(pack, 1.0 / rate);
            controller.clone()
        })
        .collect()
}

/// One controller frame of the demo (the performer's 5,136 vertices; its clips are predictive),
/// the locomotion space played on at 60 and at 30 Hz (a stored frame of each source decoded every
/// other sample, or every sample), against the same pack with its clips on the u16 grid
/// (tolerance 0) and a plain copy of the bytes a frame writes, in the same run.
fn demo_frame(c: &mut Criterion) {
    use surfpack_offline::build::demo;
    let character = demo::demo_character(demo::DEMO_VERTICES).unwrap();
    let (spaces, transitions) = demo::demo_motion_sections();
    let encode = |tolerance: f32| {
        let mut c = character.clone();
        aligned_copy(
            &encode_motion_sections_at(&mut c, &spaces, Some(&transitions), tolerance, &Silent)
                .unwrap()
                .0,
        )
    };
    let (coded, grid) = (encode(surfpack_offline::codec::DEFAULT_TOLERANCE), encode(0.0));
    let coded = Pack::from_bytes(&coded).unwrap();
    let grid = Pack::from_bytes(&grid).unwrap();
    println!(
        "demo: pack {} bytes with coded clips, {} with u16 clips",
        coded.byte_len(),
        grid.byte_len()
    );
    let n = coded.vertex_count();
    let mut group = c.benchmark_group("demo frame, 5,136 vertices");
    for rate in [60.0, 30.0] {
        for (label, pack) in [("coded clips", &coded), ("u16 grid clips", &grid)] {
            let mut frame = controller_frames(pack, rate);
            group.bench_function(format!("controller sample advancing at {rate} Hz, {label}"), |b| {
                b.iter(&mut frame)
            });
        }
    }
    let written = vec![1u8; 2 * 12 * n];
    let mut target = vec![0u8; written.len()];
    group.bench_function("plain copy of the bytes a frame writes", |b| {
        b.iter(|| target.copy_from_slice(black_box(&written)))
    });
    group.finish();
    // The ratios, side by side: the cases taking turns in rounds of about 2 ms each
    // (`timing::side_by_side`), a ratio taken round by round.
    for rate in [60.0, 30.0] {
        let (mut grid_frame, mut coded_frame) = (controller_frames(&grid, rate), controller_frames(&coded, rate));
        let mut copy = || target.copy_from_slice(black_box(&written));
        let t = side_by_side(
            std::time::Duration::from_secs(3),
            &mut [
                ("grid", &mut grid_frame),
                ("coded", &mut coded_frame),
                ("copy", &mut copy),
            ],
        );
        println!(
            "demo, controller frame at {rate} Hz: u16 grid clips {:?}, coded clips {:?} ({} the grid), plain copy {:?}",
            t.median("grid"),
            t.median("coded"),
            t.ratio_text("coded", "grid"),
            t.median("copy")
        );
    }
    transition_frames(&coded, "coded clips");
    transition_frames(&grid, "u16 grid clips");
}

/// One controller frame of `pack` a call, the locomotion space played on at `rate` Hz at a
/// speed between walk (1.4 m/s) and run (3.0), so that both sources and the corrections play.
fn controller_frames<'p>(pack: &'p Pack<'p>, rate: f32) -> impl FnMut() + 'p {
    let states = advancing_at(pack, 120, rate, [2.2, 0.0]);
    let n = pack.vertex_count();
    let (mut out, mut scratch) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
    let mut decode = surfpack_runtime::ScratchBuffer::for_pack(pack);
    let mut i = 0;
    move || {
        i = (i + 1) % states.len();
        states[i]
            .sample(pack, black_box(&mut out), &mut scratch, &mut decode.get())
            .unwrap()
    }
}

/// The demo played through its graph at 60 Hz, a request every 150 frames as in
/// `surfpack demo`'s smoke run, one scratch kept throughout: the mean frame, the mean of the
/// first frames of transitions (where the target's frames decode from a key frame, and a
/// bridge's modes on its first play) and the slowest frame, printed.
fn transition_frames(pack: &Pack<'_>, label: &str) {
    let n = pack.vertex_count();
    let (mut out, mut blend) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
    let motions: Vec<Motion> = pack.graph_motions().collect();
    let mut decode = surfpack_runtime::ScratchBuffer::for_pack(pack);
    let mut c = Controller::new(pack, motions[0], ControllerConfig::default()).unwrap();
    c.set_parameter([2.2, 0.0]);
    c.sample(pack, &mut out, &mut blend, &mut decode.get()).unwrap();
    let (mut all, mut starts, mut slowest) = (Vec::new(), Vec::new(), std::time::Duration::ZERO);
    for frame in 1..4800usize {
        if frame % 150 == 0 {
            c.request(pack, motions[(frame / 150) % motions.len()]);
        }
        c.advance(pack, 1.0 / 60.0);
        let started = std::iter::from_fn(|| c.poll_event()).any(|e| matches!(e, Event::Started { .. }));
        let t = std::time::Instant::now();
        c.sample(pack, black_box(&mut out), &mut blend, &mut decode.get())
            .unwrap();
        let took = t.elapsed();
        slowest = slowest.max(took);
        all.push(took);
        if started {
            starts.push(took);
        }
    }
    let mean = |d: &[std::time::Duration]| d.iter().sum::<std::time::Duration>() / d.len().max(1) as u32;
    println!(
        "demo through its graph at 60 Hz, {label}: mean frame {:?}, first frames of {} transitions {:?} on average, slowest frame {slowest:?}",
        mean(&all),
        starts.len(),
        mean(&starts)
    );
}

/// A controller in the middle of a transition from the space (between lattice samples and
/// between phase keys) into the jump.
fn mid_transition(pack: &Pack<'_>) -> (Controller, usize) {
    mid_transition_after(pack, 90)
}

/// [`mid_transition`], requested after `frames` frames in the space.
fn mid_transition_after(pack: &Pack<'_>, frames: usize) -> (Controller, usize) {
    let mut controller = Controller::new(pack, Motion::Space(0), ControllerConfig::default()).unwrap();
    controller.set_parameter([2.17, 0.0]);
    for _ in 0..frames {
        controller.advance(pack, 1.0 / 60.0);
    }
    controller.request(pack, Motion::Clip(2));
    let mut started = None;
    while started.is_none() {
        controller.advance(pack, 1.0 / 60.0);
        while let Some(e) = controller.poll_event() {
            if let Event::Started { transition, .. } = e {
                started = Some(transition as usize);
            }
        }
    }
    controller.advance(pack, 1.0 / 60.0);
    assert!(controller.blend_progress().is_some_and(|p| p > 0.0 && p < 1.0));
    (controller, started.unwrap())
}

criterion_group!(benches, frame, demo_frame);
criterion_main!(benches);
