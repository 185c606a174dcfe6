//! The player left running: one script dialect with `surfpack play` (the same file gives the
//! same motion states in both), and `--watch` switching to a rebuilt pack only when it is valid.

use crate::temp_dir;
use std::path::Path;
use surfpack_offline::fixtures::tube::Tube;
use surfpack_offline::motion::script::{parse_script, run_script};
use surfpack_offline::motion::spec::{SpaceEntry, TransitionsSection};
use surfpack_offline::motion::stage::encode_motion_sections;
use surfpack_offline::progress::Silent;
use surfpack_player::headless::{self, Control, HeadlessOptions};
use surfpack_player::script::Script;
use surfpack_player::App;
use surfpack_runtime::{ControllerConfig, Event, Motion, Pack};

const FPS: f32 = 30.0;

/// A walking tube with a `locomotion` space (walk, run by speed), a jump and transitions.
fn tube_pack(name: &str, rings: usize) -> Vec<u8> {
    let tube = Tube { rings, segments: 12 };
    let mut character = tube.character(name);
    let space = SpaceEntry::new("locomotion", &["walk", "run"], "speed");
    let (bytes, _, _) =
        encode_motion_sections(&mut character, &[space], Some(&TransitionsSection::default()), &Silent).unwrap();
    bytes
}

fn options(out: &Path, frames: usize) -> HeadlessOptions {
    HeadlessOptions {
        fps: FPS,
        ..HeadlessOptions::new(frames, out, 96, 64)
    }
}

/// Per frame: the motion playing, its phase, and the world-space positions.
type States = Vec<(Motion, f64, Vec<[f32; 3]>)>;

#[test]
fn one_script_drives_surfpack_play_and_the_player_to_the_same_motion_states() {
    let dir = temp_dir("dialect");
    let path = dir.join("tube.pack");
    surfpack_formats::write::write_atomic(&path, &tube_pack("tube", 24)).unwrap();
    let mapped = surfpack_runtime::MappedPack::open(&path).unwrap();
    let pack = mapped.pack();
    let (_, lo, hi) = pack.space(0).unwrap().parameter(0).unwrap();
    // Every event that moves the motion, plus camera events and the end, which must not.
    let text = format!(
        "# both tools read this\n0 play locomotion\n0.2 param speed {fast}\n0.5 orbit 20 5\n1.0 goto jump\n\
         1.2 zoom 1\n2.5 clip walk\n2.6 goto locomotion\n3.0 rate 0.7\n3.2 param {slow}\n4.0 play locomotion\n\
         4.5 param speed {fast}\n6 end\n",
        fast = lo + 0.9 * (hi - lo),
        slow = lo + 0.2 * (hi - lo),
    );
    let frames = 180;

    let commands = parse_script(&text).unwrap();
    let mut offline: States = Vec::new();
    let logged = run_script(&pack, &commands, FPS, frames, ControllerConfig::default(), |_, p, c| {
        offline.push((c.current().motion, c.current().phase, p.to_vec()));
        Ok(())
    })
    .unwrap();

    let script = Script::parse(&text).unwrap();
    script.check(&pack).unwrap();
    let mut player: States = Vec::new();
    let mut observe = |_: usize, app: &App<'_>| {
        let c = app.controller().expect("the tube plays under the controller");
        player.push((c.current().motion, c.current().phase, app.positions().to_vec()));
    };
    let report = headless::play(
        &path,
        false,
        &options(&dir.join("frames"), frames),
        Control::Script(&script),
        None,
        Some(&mut observe),
        &|_| {},
    )
    .unwrap();
    assert_eq!(report.frames.len(), frames);
    assert_eq!(player.len(), offline.len());
    for (f, (a, b)) in offline.iter().zip(&player).enumerate() {
        assert_eq!((a.0, a.1), (b.0, b.1), "frame {f}: motion and phase");
        assert!(a.2 == b.2, "frame {f}: positions differ");
    }
    // The script really moved things: a transition into the jump and back, and the restart.
    let motions: Vec<&str> = offline.iter().map(|s| pack.motion_name(s.0)).collect();
    assert!(motions.contains(&"jump") && motions.last() == Some(&"locomotion"));
    assert!(logged.len() >= 4, "{logged:?}");
    // The same events in the same order.
    let offline_events: Vec<Event> = logged.iter().map(|e| e.event).collect();
    let player_events: Vec<Event> = report.events.iter().map(|(_, e)| e.event).collect();
    assert_eq!(offline_events, player_events);
}

#[test]
fn the_fox_example_script_reads_in_both_tools() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/fox_motion.script");
    let text = std::fs::read_to_string(&path).unwrap();
    let offline = parse_script(&text).unwrap();
    let player = Script::parse(&text).unwrap();
    assert_eq!(offline.len(), player.events.len());
    assert!(offline.len() >= 4);
    for (a, b) in offline.iter().zip(&player.events) {
        assert_eq!((a.line, a.time), (b.line, b.time));
    }
}

#[test]
fn watch_switches_to_a_valid_rebuild_and_keeps_playing_through_a_corrupt_one() {
    let dir = temp_dir("watch");
    let path = dir.join("kiosk.pack");
    surfpack_formats::write::write_atomic(&path, &tube_pack("first", 24)).unwrap();
    let rebuilt = tube_pack("second", 20);
    let mut corrupt = tube_pack("third", 16);
    let middle = corrupt.len() / 2;
    corrupt[middle] ^= 0x5a;
    // (frame, pack name, vertices) of every frame rendered.
    let mut seen: Vec<(usize, String, usize)> = Vec::new();
    let mut observe = |frame: usize, app: &App<'_>| {
        let pack: &Pack<'_> = app.pack();
        seen.push((frame, pack.name().to_string(), pack.vertex_count()));
        // Rebuilt the way builds write packs: a new file renamed over the old one.
        match frame {
            10 => surfpack_formats::write::write_atomic(&path, &rebuilt).unwrap(),
            20 => surfpack_formats::write::write_atomic(&path, &corrupt).unwrap(),
            _ => {}
        }
    };
    let script = Script::parse("0 play locomotion\n0.5 goto jump\n1 end\n").unwrap();
    let mut opts = options(&dir.join("frames"), 40);
    opts.script_mode.looping = true;
    let report = headless::play(
        &path,
        true,
        &opts,
        Control::Script(&script),
        None,
        Some(&mut observe),
        &|_| {},
    )
    .unwrap();
    // Every frame was rendered and shows the character.
    assert_eq!(seen.len(), 40);
    assert!(report.drawn_pixels.iter().all(|&n| n > 0));
    // One switch, to the valid rebuild, the frame after it was written; the corrupt one refused.
    assert_eq!(report.reloads.len(), 2, "{:?}", report.reloads);
    assert_eq!(report.reloads[0].frame, 11);
    assert_eq!(report.reloads[0].outcome, Ok("second".to_string()));
    assert_eq!(report.reloads[1].frame, 21);
    let why = report.reloads[1].outcome.as_ref().unwrap_err();
    assert!(why.contains("kiosk.pack"), "{why}");
    let vertices = |name: &str| seen.iter().find(|s| s.1 == name).map(|s| s.2);
    for (frame, name, _) in &seen {
        let expected = if *frame <= 10 { "first" } else { "second" };
        assert_eq!(name, expected, "frame {frame}");
    }
    assert_ne!(vertices("first"), vertices("second"));
    // The HUD says what happened.
    assert!(report.hud_text[12].contains("switched to the rebuilt pack 'second'"));
    assert!(
        report.hud_text[25].contains("new pack refused"),
        "{}",
        report.hud_text[25]
    );
}
