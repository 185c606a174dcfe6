//! A parametric space that plays once (paper section IV with clips that do not loop): the
//! performer's jumps of two heights as a jump-height space beside its locomotion space. It plays
//! from its first phase to its last, holds its last frame, its corrections do not wrap from the
//! landing back to the take-off, and it hands over to the next motion.

use crate::common;

use common::largest_step;
use surfpack_formats::write::aligned_copy;
use surfpack_offline::motion::blend::PoissonBlend;
use surfpack_offline::motion::blend_table::nonlinear_at;
use surfpack_offline::motion::script::LoggedEvent;
use surfpack_offline::motion::spec::{SpaceEntry, TransitionsSection};
use surfpack_offline::motion::stage::encode_motion_sections;
use surfpack_offline::performer::{CaptureOptions, Motion, Performer};
use surfpack_offline::progress::Silent;
use surfpack_runtime::{Event, Pack, ScratchBuffer};

const FPS: f32 = 30.0;

fn play(pack: &Pack<'_>, script: &str, frames: usize) -> (Vec<Vec<[f32; 3]>>, Vec<LoggedEvent>) {
    common::play_world(pack, script, FPS, frames)
}

#[test]
fn a_jump_height_space_plays_once_holds_its_landing_and_hands_over() {
    let p = Performer::new(2000).unwrap();
    let options = CaptureOptions::default();
    let mut character = p.character(
        "performer",
        vec![
            p.capture("walk", &Motion::Gait { speed: 1.4 }, &options),
            p.capture("run", &Motion::Gait { speed: 3.0 }, &options),
            p.capture("jump_low", &Motion::Jump { height: 0.2 }, &options),
            p.capture("jump_high", &Motion::Jump { height: 0.5 }, &options),
        ],
    );
    let spaces = [
        SpaceEntry::new("locomotion", &["walk", "run"], "speed"),
        SpaceEntry::new("jumps", &["jump_low", "jump_high"], "height"),
    ];
    let (bytes, _, summary) =
        encode_motion_sections(&mut character, &spaces, Some(&TransitionsSection::default()), &Silent).unwrap();
    let bytes = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let jumps_motion = pack.find_motion("jumps").unwrap();
    let jumps = pack.motion(jumps_motion).unwrap();
    assert!(!jumps.loops(), "a space of clips that play once plays once");
    assert!(pack.motion(pack.find_motion("locomotion").unwrap()).unwrap().loops());
    let table = summary.spaces[1].corrections.as_ref().expect("corrections");
    eprintln!(
        "jumps: heights {:?}, {} phase keys, hybrid error {:.2e} of the diagonal",
        summary.spaces[1].map.ranges, table.phase_keys, table.max_error
    );

    // The corrections at the landing are the landing's, not the take-off's: the hybrid blend at
    // the last phase follows the nonlinear blend there.
    let n = pack.vertex_count();
    let space = pack.space(1).unwrap();
    let blender = PoissonBlend::new(n, p.triangles()).unwrap();
    let mut hybrid = vec![[0.0f32; 3]; n];
    let diagonal = common::diagonal(&character.sequences[3].frames[0]);
    for phase in [0.0f32, 0.5, 0.97, 1.0] {
        let u = [0.5, 0.0];
        space
            .sample(u, phase, &mut ScratchBuffer::for_pack(&pack).get(), &mut hybrid)
            .unwrap();
        let full = nonlinear_at(&space, &blender, u, phase, n).unwrap();
        let error = largest_step(&full, &hybrid) / diagonal;
        eprintln!("phase {phase}: hybrid vs nonlinear {error:.2e} of the diagonal");
        assert!(error < 4.0 * table.max_error.max(2e-3), "phase {phase}: {error}");
    }

    // Played alone it ends on its last frame and holds it.
    let duration = jumps.cycle_duration(space.u_for([0.35, 0.0]));
    let end = (duration * FPS).ceil() as usize;
    let (frames, events) = play(&pack, "0 play jumps\n0 param height 0.35\n", end + 30);
    assert!(
        events.iter().all(|e| !matches!(e.event, Event::Started { .. })),
        "{events:?}"
    );
    // (The parameter still settles toward its target, so the held pose may creep by a hair.)
    let held = common::max_step_over(&frames[end + 1..]);
    let moving = common::max_step_over(&frames[..end]);
    eprintln!("played alone: largest step while jumping {moving:.4} m, once landed {held:.2e} m");
    assert!(held < 1e-3 && moving > 0.02, "held {held} moving {moving}");

    // From locomotion into the jump and, asked after it has landed, back to locomotion.
    let ask = duration + 2.5;
    let script =
        format!("0 play locomotion\n0 param speed 1.5\n1.0 goto jumps\n1.0 param height 0.35\n{ask} goto locomotion\n");
    let (frames, events) = play(&pack, &script, ((ask + 3.0) * FPS) as usize);
    let started: Vec<(usize, String)> = events
        .iter()
        .filter_map(|e| match e.event {
            Event::Started { to, .. } => Some((e.frame, pack.motion(to).unwrap().name().to_string())),
            _ => None,
        })
        .collect();
    assert_eq!(
        started.iter().map(|s| s.1.as_str()).collect::<Vec<_>>(),
        ["jumps", "locomotion"],
        "{events:?}"
    );
    // Handed over within a transition window of the request, from the held landing.
    let asked = (ask * FPS) as usize;
    assert!(started[1].0 >= asked && started[1].0 <= asked + 10, "{started:?}");
    let held = common::max_step_over(&frames[asked - 10..asked]);
    assert!(held < 1e-3, "held before the request: {held}");
    let inside = common::max_step_over(&frames[..started[0].0]);
    let across = common::max_step_over(&frames[started[1].0 - 1..(started[1].0 + 8).min(frames.len())]);
    eprintln!("back to locomotion: largest step {across:.4} m (walking {inside:.4} m)");
    assert!(across <= 2.0 * inside, "across {across} inside {inside}");
}
