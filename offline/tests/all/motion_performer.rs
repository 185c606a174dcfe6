//! The parametric space against ground truth: the synthetic performer captured walking at 1.2 m/s
//! and running at 3.5 m/s, blended to an intermediate speed, compared with the performer
//! captured at that speed. About 2,000 vertices.

use crate::common;

use common::diagonal;
use surfpack_formats::write::aligned_copy;
use surfpack_offline::motion::alignment::{align, rotate_loop};
use surfpack_offline::motion::ground_speed as feet;
use surfpack_offline::motion::spec::SpaceEntry;
use surfpack_offline::motion::stage::encode_motion_sections;
use surfpack_offline::performer::{CaptureOptions, Motion, Performer};
use surfpack_offline::progress::Silent;
use surfpack_offline::Sequence;
use surfpack_runtime::Pack;
use surfpack_runtime::ScratchBuffer;

/// The frame of `seq` at fractional frame `f` (looping), linearly interpolated.
fn frame_at(seq: &Sequence, f: f32) -> Vec<[f32; 3]> {
    let n = seq.frames.len();
    let i = f.floor() as usize;
    let t = f - i as f32;
    let (a, b) = (&seq.frames[i % n], &seq.frames[(i + 1) % n]);
    a.iter()
        .zip(b)
        .map(|(p, q)| core::array::from_fn(|k| p[k] + (q[k] - p[k]) * t))
        .collect()
}

fn rms(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| (0..3).map(|k| ((p[k] - q[k]) as f64).powi(2)).sum::<f64>())
        .sum();
    (s / a.len() as f64).sqrt()
}

#[test]
fn the_blend_at_an_intermediate_speed_is_closer_to_the_performer_than_either_source() {
    let performer = Performer::new(2000).unwrap();
    let options = CaptureOptions {
        dynamics: false,
        ..CaptureOptions::default()
    };
    let walk = performer.capture("walk", &Motion::Gait { speed: 1.2 }, &options);
    let run = performer.capture("run", &Motion::Gait { speed: 3.5 }, &options);
    let mut character = performer.character("performer", vec![walk, run]);
    let entry = SpaceEntry::new("locomotion", &["walk", "run"], "speed");
    let (bytes, _, summary) = encode_motion_sections(&mut character, &[entry], None, &Silent).unwrap();
    let s = &summary.spaces[0];
    println!(
        "performer space: cycles {:?} s, speed range {:?}, corrections {:?}",
        s.cycle_durations, s.map.ranges, s.corrections
    );
    assert!((s.map.ranges[0].0 - 1.2).abs() < 0.02 && (s.map.ranges[0].1 - 3.5).abs() < 0.02);
    let bytes = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let space = pack.space(0).unwrap();
    let n = pack.vertex_count();
    let diag = diagonal(&character.sequences[0].frames[0]) as f64;
    let mut results = Vec::new();
    for speed in [1.5f32, 1.8, 2.35, 2.9, 3.2] {
        // Ground truth at that speed, put on the space's common phase (aligned to the walk).
        let mut truth = performer.capture("truth", &Motion::Gait { speed: speed as f64 }, &options);
        let alignment = align(&[&character.sequences[0], &truth], None).unwrap();
        rotate_loop(&mut truth, alignment.sources[1].rotate_by);
        let table = &alignment.sources[1].phase_to_frame;
        let p = alignment.phase_samples as usize;
        let u = space.u_for([speed, 0.0]);
        let (mut blend, mut walk, mut run) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
        let (mut e_blend, mut e_walk, mut e_run) = (0.0, 0.0, 0.0);
        let phases = 24;
        for k in 0..phases {
            let phase = k as f32 / phases as f32;
            let x = phase * p as f32;
            let (i, t) = (x.floor() as usize, x - x.floor());
            let target = frame_at(&truth, table[i] + (table[i + 1] - table[i]) * t);
            space
                .sample(u, phase, &mut ScratchBuffer::new(blend.len()).get(), &mut blend)
                .unwrap();
            space
                .sample([0.0, 0.0], phase, &mut ScratchBuffer::new(walk.len()).get(), &mut walk)
                .unwrap();
            space
                .sample([1.0, 0.0], phase, &mut ScratchBuffer::new(run.len()).get(), &mut run)
                .unwrap();
            e_blend += rms(&blend, &target).powi(2);
            e_walk += rms(&walk, &target).powi(2);
            e_run += rms(&run, &target).powi(2);
        }
        let norm = |e: f64| (e / phases as f64).sqrt() / diag;
        let (b, w, r) = (norm(e_blend), norm(e_walk), norm(e_run));
        println!(
            "speed {speed} m/s (u = {:.3}): RMS vertex error vs the performer, of the bbox diagonal: blend {b:.4}, walk {w:.4}, run {r:.4}",
            u[0]
        );
        results.push((speed, b, w, r));
    }
    // Between the styles (the performer walks up to about 1.8 m/s and runs from about 2.5) the
    // blend beats both sources. In the walking regime (1.5, 1.8 m/s) the walk source itself is
    // closer: the performer keeps its walking style there, which a walk-run blend cannot know.
    for (speed, b, w, r) in results {
        if speed >= 2.3 {
            assert!(b < w && b < r, "speed {speed}: blend {b}, walk {w}, run {r}");
        }
    }
}

/// The performer with its root motion stripped plays in place: its speed comes from its feet.
#[test]
fn in_place_speed_is_measured_from_the_feet() {
    let performer = Performer::new(2000).unwrap();
    let options = CaptureOptions {
        dynamics: false,
        ..CaptureOptions::default()
    };
    let mut clips = Vec::new();
    for (name, speed) in [("walk", 1.2f32), ("run", 3.5)] {
        let mut clip = performer.capture(name, &Motion::Gait { speed: speed as f64 }, &options);
        clip.root_motion = None;
        let n = clip.frames.len() as f32;
        let g = feet::ground_speed(
            &mut |phase, out| feet::frame_at(&clip.frames, true, phase * n, out),
            clip.duration(),
            performer.vertex_count(),
        )
        .unwrap();
        println!("performer {name} in place: ground speed {:.3} m/s (true {speed}), forward {:?}, contact {:.0}% of the cycle, {:.0}% of it agreeing", g.speed, g.forward, 100.0 * g.contact_share, 100.0 * g.agreeing_share);
        assert!((g.speed - speed).abs() < 0.05 * speed, "{name}: {g:?}");
        assert!(g.forward[1] > 0.99, "{name}: {g:?}");
        clips.push(clip);
    }
    // As a space without declared values: the parameter range is the feet's speeds.
    let mut character = performer.character("performer", clips);
    let entry = SpaceEntry {
        nonlinear: false,
        ..SpaceEntry::new("locomotion", &["walk", "run"], "speed")
    };
    let (bytes, _, summary) = encode_motion_sections(&mut character, &[entry], None, &Silent).unwrap();
    let range = summary.spaces[0].map.ranges[0];
    println!("in-place performer space: speed range {range:?}");
    assert!(
        (range.0 - 1.2).abs() < 0.05 * 1.2 && (range.1 - 3.5).abs() < 0.05 * 3.5,
        "{range:?}"
    );
    // On blends: the feet of the blend the map gives for a speed move at about that speed.
    let bytes = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let space = pack.space(0).unwrap();
    let mut previous = range.0;
    let mut scratch = ScratchBuffer::for_pack(&pack);
    for speed in [1.8f32, 2.35, 2.9] {
        let u = space.u_for([speed, 0.0]);
        let g = feet::ground_speed(
            &mut |phase, out| space.sample(u, phase, &mut scratch.get(), out).unwrap(),
            space.cycle_duration(&space.weights(u)),
            pack.vertex_count(),
        )
        .unwrap();
        println!(
            "  blend for {speed} m/s (u = {:.3}): feet move at {:.3} m/s",
            u[0], g.speed
        );
        // Between the sources' and faster with the speed; a little slower than the root (a
        // blend of a walk and a run slides its feet somewhat).
        assert!(
            g.speed > previous && g.speed < range.1 && g.speed > 0.8 * speed,
            "{speed}: {g:?}"
        );
        previous = g.speed;
    }
}
