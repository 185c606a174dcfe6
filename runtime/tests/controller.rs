//! The motion controller: parameter smoothing, hybrid blending, transitions, world root.

mod common;

use common::*;
use surfpack_runtime::ScratchBuffer;
use surfpack_runtime::{Controller, ControllerConfig, Event, Motion, Pack};

const DT: f32 = 1.0 / 60.0;

fn largest_jump(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt())
        .fold(0.0, f32::max)
}

#[test]
fn at_a_source_weight_the_blend_is_that_source() {
    let bytes = pack_bytes(false);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let space = pack.space(0).unwrap();
    let (mut blend, mut source) = (vec![[0.0f32; 3]; VERTICES], vec![[0.0f32; 3]; VERTICES]);
    for (u, clip) in [(0.0, 0), (1.0, 1)] {
        for k in 0..CYCLE_FRAMES {
            space
                .sample(
                    [u, 0.0],
                    k as f32 / CYCLE_FRAMES as f32,
                    &mut ScratchBuffer::new(blend.len()).get(),
                    &mut blend,
                )
                .unwrap();
            pack.clip(clip)
                .unwrap()
                .decode_frame(k, &mut ScratchBuffer::new(source.len()).get(), &mut source)
                .unwrap();
            assert!(largest_jump(&blend, &source) < 1e-5, "u {u} frame {k}");
        }
    }
    // Halfway, without corrections, the blend is the mean of the two sources.
    let (mut walk, mut run) = (vec![[0.0f32; 3]; VERTICES], vec![[0.0f32; 3]; VERTICES]);
    pack.clip(0)
        .unwrap()
        .decode_frame(6, &mut ScratchBuffer::new(walk.len()).get(), &mut walk)
        .unwrap();
    pack.clip(1)
        .unwrap()
        .decode_frame(6, &mut ScratchBuffer::new(run.len()).get(), &mut run)
        .unwrap();
    space
        .sample(
            [0.5, 0.0],
            6.0 / CYCLE_FRAMES as f32,
            &mut ScratchBuffer::new(blend.len()).get(),
            &mut blend,
        )
        .unwrap();
    let mean: Vec<[f32; 3]> = walk
        .iter()
        .zip(&run)
        .map(|(a, b)| core::array::from_fn(|i| 0.5 * (a[i] + b[i])))
        .collect();
    assert!(largest_jump(&blend, &mean) < 1e-5);
}

#[test]
fn corrections_are_added_at_their_sample_points_and_interpolated_between() {
    let plain = pack_bytes(false);
    let corrected = pack_bytes(true);
    let (a, b) = (Pack::from_bytes(&plain).unwrap(), Pack::from_bytes(&corrected).unwrap());
    let (mut pa, mut pb) = (vec![[0.0f32; 3]; VERTICES], vec![[0.0f32; 3]; VERTICES]);
    // Sample 3 (u = 0.3) adds 0.003 to x; u = 0.35 sits between samples 3 and 4: 0.0035.
    for (u, dx) in [(0.3f32, 0.003f32), (0.35, 0.0035), (0.0, 0.0)] {
        a.space(0)
            .unwrap()
            .sample([u, 0.0], 0.4, &mut ScratchBuffer::new(pa.len()).get(), &mut pa)
            .unwrap();
        b.space(0)
            .unwrap()
            .sample([u, 0.0], 0.4, &mut ScratchBuffer::new(pb.len()).get(), &mut pb)
            .unwrap();
        for (p, q) in pa.iter().zip(&pb) {
            assert!((q[0] - p[0] - dx).abs() < 2e-6, "u {u}: {} vs {dx}", q[0] - p[0]);
            assert_eq!((p[1], p[2]), (q[1], q[2]));
        }
    }
}

#[test]
fn the_parameter_is_smoothed_and_rate_limited() {
    let bytes = pack_bytes(false);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let config = ControllerConfig::default();
    let mut c = Controller::new(&pack, Motion::Space(0), config).unwrap();
    c.set_parameter([WALK, 0.0]);
    for _ in 0..600 {
        c.advance(&pack, DT);
    }
    assert!((c.parameter()[0] - WALK).abs() < 1e-3);
    c.set_parameter([RUN, 0.0]);
    let mut last = c.parameter()[0];
    let mut frames_to_arrive = None;
    for frame in 0..600 {
        c.advance(&pack, DT);
        let p = c.parameter()[0];
        assert!(p >= last - 1e-6, "not monotone");
        assert!(
            p - last <= config.parameter_rate * DT + 1e-5,
            "rate limit broken: {}",
            p - last
        );
        last = p;
        if frames_to_arrive.is_none() && (RUN - p).abs() < 0.01 {
            frames_to_arrive = Some(frame);
        }
    }
    // 2.3 m/s at 2 m/s^2 takes at least 1.15 s, and smoothing finishes within 3 s.
    let frames = frames_to_arrive.expect("parameter never arrived");
    assert!((69..180).contains(&frames), "arrived after {frames} frames");
    // Out-of-range requests clamp to the space.
    c.set_parameter([10.0, 0.0]);
    for _ in 0..600 {
        c.advance(&pack, DT);
    }
    assert!((c.parameter()[0] - RUN).abs() < 1e-4);
}

#[test]
fn the_root_moves_at_the_requested_speed() {
    let bytes = pack_bytes(false);
    let pack = Pack::from_bytes(&bytes).unwrap();
    for speed in [1.5f32, 2.35, 3.2] {
        let mut c = Controller::new(&pack, Motion::Space(0), ControllerConfig::default()).unwrap();
        c.set_parameter([speed, 0.0]);
        for _ in 0..240 {
            c.advance(&pack, DT);
        }
        let start = c.world_root().translation[2];
        for _ in 0..300 {
            c.advance(&pack, DT);
        }
        let measured = (c.world_root().translation[2] - start) / (300.0 * DT);
        assert!(
            (measured - speed).abs() / speed < 0.01,
            "asked {speed}, measured {measured}"
        );
    }
}

#[test]
fn a_request_waits_for_a_transition_point_then_blends_without_a_jump() {
    let bytes = pack_bytes(false);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let jump = pack.find_motion("jump").unwrap();
    let mut c = Controller::new(&pack, Motion::Space(0), ControllerConfig::default()).unwrap();
    c.set_parameter([2.0, 0.0]);
    for _ in 0..40 {
        c.advance(&pack, DT);
    }
    // Phase is about 0.67 now: the point at 0.75 is next, not the one at 0.25.
    let phase = c.current().phase;
    c.request(&pack, jump);
    let Some(Event::Scheduled { to, transition, wait }) = c.poll_event() else {
        panic!("not scheduled")
    };
    assert_eq!((to, transition), (jump, 1));
    assert!(
        (wait - (0.75 - phase as f32)).abs() < 0.02,
        "wait {wait} from phase {phase}"
    );

    let (mut out, mut scratch, mut prev) = (
        vec![[0.0f32; 3]; VERTICES],
        vec![[0.0f32; 3]; VERTICES],
        vec![[0.0f32; 3]; VERTICES],
    );
    c.sample(
        &pack,
        &mut prev,
        &mut scratch,
        &mut ScratchBuffer::for_pack(&pack).get(),
    )
    .unwrap();
    // Frames outside the blend play one source alone: walk/run before, the jump after.
    let (mut started, mut finished, mut largest_in_transition, mut largest_alone) = (None, None, 0.0f32, 0.0f32);
    for frame in 0..120 {
        c.advance(&pack, DT);
        c.sample(&pack, &mut out, &mut scratch, &mut ScratchBuffer::for_pack(&pack).get())
            .unwrap();
        let jump_size = largest_jump(&out, &prev);
        if started.is_some() && finished.is_none() {
            largest_in_transition = largest_in_transition.max(jump_size);
        } else if frame < 100 {
            largest_alone = largest_alone.max(jump_size);
        }
        while let Some(e) = c.poll_event() {
            match e {
                Event::Started { from, to, .. } => {
                    assert_eq!((from, to), (Motion::Space(0), jump));
                    started = Some(frame);
                }
                Event::Finished { to } => {
                    assert_eq!(to, jump);
                    finished = Some(frame);
                }
                other => panic!("unexpected {other:?}"),
            }
        }
        prev.copy_from_slice(&out);
    }
    let (s, f): (i32, i32) = (started.expect("never started"), finished.expect("never finished"));
    assert!(
        (wait / DT - s as f32).abs() <= 2.0,
        "started at frame {s}, expected about {}",
        wait / DT
    );
    // A 5-frame window at 30 fps lasts 10 frames at 60 Hz.
    assert!((f - s).abs_diff(10) <= 1, "blend took {} frames", f - s);
    assert!(
        largest_in_transition <= 2.0 * largest_alone,
        "{largest_in_transition} vs {largest_alone}"
    );
}

#[test]
fn requests_without_a_transition_are_rejected() {
    let bytes = pack_bytes(false);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let mut c = Controller::new(&pack, Motion::Space(0), ControllerConfig::default()).unwrap();
    c.request(&pack, Motion::Clip(0));
    assert_eq!(c.poll_event(), Some(Event::Rejected { to: Motion::Clip(0) }));
    assert_eq!(c.pending(), None);
}

#[test]
fn identical_inputs_give_identical_frames() {
    let bytes = pack_bytes(true);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let run = |pack: &Pack| {
        let mut c = Controller::new(pack, Motion::Space(0), ControllerConfig::default()).unwrap();
        let (mut out, mut scratch) = (vec![[0.0f32; 3]; VERTICES], vec![[0.0f32; 3]; VERTICES]);
        let mut all = Vec::new();
        for frame in 0..400 {
            if frame == 30 {
                c.set_parameter([3.0, 0.0]);
            }
            if frame % 97 == 0 {
                let target = if c.current().motion == Motion::Space(0) {
                    Motion::Clip(2)
                } else {
                    Motion::Space(0)
                };
                c.request(pack, target);
            }
            c.advance(pack, DT);
            c.sample(pack, &mut out, &mut scratch, &mut ScratchBuffer::for_pack(pack).get())
                .unwrap();
            all.extend(out.iter().flat_map(|p| p.map(f32::to_bits)));
        }
        all
    };
    assert_eq!(run(&pack), run(&pack));
}

#[test]
fn a_bridge_adds_its_displacement_while_it_lasts_and_nothing_after() {
    let (plain_bytes, bridged_bytes) = (pack_bytes(false), with_bridges(pack_contents(false)));
    let (plain, bridged) = (
        Pack::from_bytes(&plain_bytes).unwrap(),
        Pack::from_bytes(&bridged_bytes).unwrap(),
    );
    let jump = plain.find_motion("jump").unwrap();
    let mut a = Controller::new(&plain, Motion::Space(0), ControllerConfig::default()).unwrap();
    let mut b = Controller::new(&bridged, Motion::Space(0), ControllerConfig::default()).unwrap();
    for c in [&mut a, &mut b] {
        c.set_parameter([2.0, 0.0]);
    }
    let (mut pa, mut pb, mut scratch) = (
        vec![[0.0f32; 3]; VERTICES],
        vec![[0.0f32; 3]; VERTICES],
        vec![[0.0f32; 3]; VERTICES],
    );
    let mut since_start = None;
    let mut bridged_frames = 0u32;
    for frame in 0..150 {
        if frame == 20 {
            a.request(&plain, jump);
            b.request(&bridged, jump);
        }
        a.advance(&plain, DT);
        b.advance(&bridged, DT);
        while let Some(e) = b.poll_event() {
            if let Event::Started { .. } = e {
                since_start = Some(0.0f32);
            }
        }
        a.sample(
            &plain,
            &mut pa,
            &mut scratch,
            &mut ScratchBuffer::for_pack(&plain).get(),
        )
        .unwrap();
        b.sample(
            &bridged,
            &mut pb,
            &mut scratch,
            &mut ScratchBuffer::for_pack(&bridged).get(),
        )
        .unwrap();
        assert_eq!(a.world_root(), b.world_root(), "frame {frame}");
        // Expected difference: the bridge at its time, weighted by the blend into the target.
        let expected = |v: usize| -> [f32; 3] {
            let Some(t) = since_start.filter(|_| b.bridging()) else {
                return [0.0; 3];
            };
            let x = t * FPS;
            let (k, f) = (x as usize, x.fract());
            let at = |k: usize| {
                if k < BRIDGE_FRAMES {
                    bridge_displacement(k, v)
                } else {
                    [0.0; 3]
                }
            };
            let weight = b.blend_progress().unwrap_or(1.0);
            core::array::from_fn(|i| weight * (at(k)[i] * (1.0 - f) + at(k + 1)[i] * f))
        };
        for v in 0..VERTICES {
            let e = expected(v);
            for i in 0..3 {
                let d = pb[v][i] - pa[v][i];
                assert!((d - e[i]).abs() < 2e-5, "frame {frame} vertex {v}: {d} vs {}", e[i]);
            }
        }
        if b.bridging() {
            bridged_frames += 1;
        }
        if let Some(t) = since_start.as_mut() {
            *t += DT;
        }
    }
    // 4 bridge frames at 30 fps last 2/15 s: 8 frames at 60 Hz.
    assert!(since_start.is_some(), "the transition never started");
    assert!(bridged_frames.abs_diff(8) <= 1, "bridged for {bridged_frames} frames");
}

#[test]
fn the_graph_motions_are_those_transitions_join() {
    let bytes = pack_bytes(false);
    let pack = Pack::from_bytes(&bytes).unwrap();
    // Walk and run are the space's sources; only the space and the jump are joined.
    let graph: Vec<Motion> = pack.graph_motions().collect();
    assert_eq!(graph, [Motion::Space(0), Motion::Clip(2)]);
    assert_eq!(pack.motions().count(), 4);
    let mut contents = pack_contents(false);
    contents.transitions.clear();
    let bytes = surfpack_formats::write::aligned_copy(&surfpack_formats::write::encode_pack(&contents));
    let pack = Pack::from_bytes(&bytes).unwrap();
    assert_eq!(
        pack.graph_motions().collect::<Vec<_>>(),
        pack.motions().collect::<Vec<_>>()
    );
}

/// A bridge basis decodes when a bridge on it first plays, into one of two slots (the table's
/// basis stays decoded): the scratch does not grow with the number of bridge bases, and frames
/// played through one scratch across many transitions are the frames of a fresh scratch each
/// frame (which decodes everything anew).
#[test]
fn bridge_bases_share_two_slots_and_play_the_same_frames_as_a_fresh_scratch() {
    let bytes = with_bridge_bases(pack_contents(true));
    let pack = Pack::from_bytes(&bytes).unwrap();
    assert_eq!(pack.archive().displacements.len(), 1 + pack.transition_count());
    assert!(pack.transition_count() >= 3, "more bridge bases than slots");
    // Fewer transitions keep the scratch's size: two slots of the largest bridge basis.
    let mut fewer = pack_contents(true);
    fewer.transitions.truncate(2);
    let fewer_bytes = with_bridge_bases(fewer);
    let fewer = Pack::from_bytes(&fewer_bytes).unwrap();
    let weights = |p: &Pack| (p.transition_count() * BRIDGE_FRAMES * 2) as isize;
    assert_eq!(
        pack.scratch_len() as isize - weights(&pack),
        fewer.scratch_len() as isize - weights(&fewer),
        "scratch beyond the weights"
    );

    let jump = pack.find_motion("jump").unwrap();
    let mut kept = ScratchBuffer::for_pack(&pack);
    let mut a = Controller::new(&pack, Motion::Space(0), ControllerConfig::default()).unwrap();
    let mut b = Controller::new(&pack, Motion::Space(0), ControllerConfig::default()).unwrap();
    let (mut pa, mut pb, mut blend) = (
        vec![[0.0f32; 3]; VERTICES],
        vec![[0.0f32; 3]; VERTICES],
        vec![[0.0f32; 3]; VERTICES],
    );
    let mut started = std::collections::BTreeSet::new();
    for frame in 0..900 {
        if frame % 150 == 10 {
            let to = if frame % 300 == 10 { jump } else { Motion::Space(0) };
            a.request(&pack, to);
            b.request(&pack, to);
        }
        for c in [&mut a, &mut b] {
            c.set_parameter([1.2 + (frame % 97) as f32 * 0.02, 0.0]);
            c.advance(&pack, DT);
        }
        while let Some(e) = a.poll_event() {
            if let Event::Started { transition, .. } = e {
                started.insert(transition);
            }
        }
        a.sample(&pack, &mut pa, &mut blend, &mut kept.get()).unwrap();
        b.sample(&pack, &mut pb, &mut blend, &mut ScratchBuffer::for_pack(&pack).get())
            .unwrap();
        let bits = |p: &[[f32; 3]]| p.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&pa), bits(&pb), "frame {frame}");
    }
    assert!(started.len() >= 3, "bridges played: {started:?}");
}
