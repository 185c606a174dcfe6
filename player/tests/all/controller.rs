//! The player over the runtime's motion controller, on the demo pack (locomotion space, jump,
//! idle, transitions): keys raise the parameter and the character's speed, number keys request
//! transitions that the HUD and the events follow, stepping back restores the exact state, and
//! one script gives the same bytes on every run.

use crate::{demo, options, temp_dir};
use surfpack_player::app::AppEvent;
use surfpack_player::headless::{self, Control};
use surfpack_player::input::{Input, Key};
use surfpack_player::raster::Rasterizer;
use surfpack_player::script::Script;
use surfpack_player::App;
use surfpack_runtime::root::transform_point;
use surfpack_runtime::{Event, Motion};

const FPS: f32 = 30.0;

/// Centroid of the frame rendered last, in the world.
fn world_centroid(app: &App<'_>) -> [f32; 3] {
    let root = app.model_root();
    let mut sum = [0.0f64; 3];
    for p in app.positions() {
        let q = transform_point(root, *p);
        for k in 0..3 {
            sum[k] += q[k] as f64;
        }
    }
    let n = app.positions().len() as f64;
    sum.map(|s| (s / n) as f32)
}

fn ground_distance(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn the_demo_pack_plays_under_the_controller_from_locomotion() {
    let pack = demo();
    let app = App::new(pack).unwrap();
    let c = app
        .controller()
        .expect("a pack with a space plays under the controller");
    assert!(app.player().is_none());
    assert_eq!(pack.motion_name(c.current().motion), "locomotion");
    let (_, lo, hi) = pack.space(0).unwrap().parameter(0).unwrap();
    assert!((c.parameter()[0] - 0.5 * (lo + hi)).abs() < 1e-6);
}

#[test]
fn up_keys_raise_the_parameter_and_the_rendered_speed() {
    let pack = demo();
    let (name, lo, hi) = pack.space(0).unwrap().parameter(0).unwrap();
    assert_eq!(name, "speed");
    // Down to the slowest, then after 4 s up to the fastest, by key presses.
    let mut script = String::new();
    for k in 0..6 {
        script += &format!("{:.2} key Down\n", 0.1 + k as f64 * 0.05);
    }
    for k in 0..11 {
        script += &format!("{:.2} key Up\n", 4.0 + k as f64 * 0.05);
    }
    let script = Script::parse(&script).unwrap();
    script.check(&pack).unwrap();
    let mut app = App::new(pack).unwrap();
    let mut image = Rasterizer::new(96, 64);
    let mut cursor = script.cursor();
    let (mut centroids, mut targets, mut values) = (Vec::new(), Vec::new(), Vec::new());
    for frame in 0..=240 {
        for e in cursor.due(frame as f64 / FPS as f64) {
            app.apply(&e.input);
        }
        app.render(&mut image);
        centroids.push(world_centroid(&app));
        let c = app.controller().unwrap();
        targets.push(c.parameter_target()[0]);
        values.push(c.parameter()[0]);
        app.tick(1.0 / FPS);
    }
    assert_eq!(targets[100], lo, "six Down presses from the middle reach the bottom");
    assert_eq!(targets[239], hi, "eleven Up presses reach the top");
    // Each press moved the target by a tenth of the range (clamped at the ends).
    let step = (hi - lo) / surfpack_player::app::PARAMETER_STEPS;
    assert!((targets[4] - (0.5 * (lo + hi) - step)).abs() < 1e-5, "{}", targets[4]);
    // The smoothed parameter follows the target.
    assert!(
        (values[119] - lo).abs() < 0.02 && (values[239] - hi).abs() < 0.02,
        "{} {}",
        values[119],
        values[239]
    );
    // The character moves at the speed asked for, measured on the rendered frames (whole
    // seconds, so the gait's sway within a cycle averages out).
    let speed = |a: usize, b: usize| ground_distance(centroids[a], centroids[b]) / ((b - a) as f32 / FPS);
    let (slow, fast) = (speed(60, 120), speed(180, 240));
    println!("speed {lo:.2} m/s requested: played {slow:.3}; {hi:.2} requested: played {fast:.3}");
    assert!((slow - lo).abs() < 0.05 * lo, "slow: played {slow}, asked {lo}");
    assert!((fast - hi).abs() < 0.05 * hi, "fast: played {fast}, asked {hi}");
}

fn find(events: &[(usize, AppEvent)], pred: impl Fn(&Event) -> bool) -> Option<usize> {
    events.iter().find(|(_, e)| pred(&e.event)).map(|(f, _)| *f)
}

#[test]
fn a_number_key_schedules_starts_and_finishes_a_transition() {
    let pack = demo();
    let jump = pack.find_motion("jump").unwrap();
    let walk = pack.find_motion("walk").unwrap();
    let locomotion = pack.find_motion("locomotion").unwrap();
    let digit = |m: Motion| pack.graph_motions().position(|x| x == m).unwrap() + 1;
    // The number keys reach the graph's motions only: locomotion, jump, idle.
    assert_eq!(pack.graph_motions().count(), 3);
    assert!(!pack.graph_motions().any(|m| m == walk));
    // The walk is a source of the space, not a node of the graph: a request for it is refused.
    let script = format!("0.5 goto walk\n1.0 key {}\n", digit(jump));
    let script = Script::parse(&script).unwrap();
    let dir = temp_dir("transition");
    let mut app = App::new(pack).unwrap();
    let report = headless::render(&mut app, &options(&dir, 75), Control::Script(&script), None).unwrap();
    let events = &report.events;
    for (frame, e) in events {
        println!("frame {frame}: {:?}", e.event);
    }
    let rejected = find(events, |e| *e == Event::Rejected { to: walk }).expect("walk refused");
    let scheduled = find(events, |e| matches!(e, Event::Scheduled { to, .. } if *to == jump)).expect("scheduled");
    let started = find(
        events,
        |e| matches!(e, Event::Started { from, to, .. } if (*from, *to) == (locomotion, jump)),
    )
    .expect("started");
    let finished = find(events, |e| *e == Event::Finished { to: jump }).expect("finished");
    assert_eq!(
        (rejected, scheduled),
        (15, 30),
        "requests are answered in the frame of the key"
    );
    assert!(
        scheduled <= started && started < finished,
        "{scheduled} {started} {finished}"
    );
    // The blend lasts the transition's window (5 frames at 30 fps).
    assert!((5..=6).contains(&(finished - started)), "{started}..{finished}");
    let hud = &report.hud_text;
    assert!(hud[rejected].contains("no transition to walk"), "{}", hud[rejected]);
    if started > scheduled {
        assert!(hud[scheduled].contains("pending jump"), "{}", hud[scheduled]);
    }
    assert!(
        hud[started + 2].contains("blend locomotion -> jump"),
        "{}",
        hud[started + 2]
    );
    assert!(
        hud[finished].contains("motion 2/3 jump") && hud[finished].contains("finished, jump plays"),
        "{}",
        hud[finished]
    );
    assert!(
        hud[0].contains("motion 1/3 locomotion") && hud[0].contains("speed") && hud[0].contains(" m/s "),
        "{}",
        hud[0]
    );
    assert_eq!(app.controller().unwrap().current().motion, jump);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn stepping_back_restores_the_exact_frame() {
    let pack = demo();
    let mut app = App::new(pack).unwrap();
    let mut image = Rasterizer::new(64, 48);
    for _ in 0..20 {
        app.tick(1.0 / FPS);
    }
    app.apply(&Input::Goto("idle".into()));
    app.apply(&Input::Key(Key::Space));
    assert!(app.paused());
    app.render(&mut image);
    let before: Vec<[f32; 3]> = app.positions().to_vec();
    let clock = app.clock();
    // Paused: ticks change nothing; Right steps one frame of the motion, Left undoes it.
    app.tick(1.0 / FPS);
    app.render(&mut image);
    assert!(app.positions() == before.as_slice());
    for _ in 0..12 {
        app.apply(&Input::Key(Key::Right));
    }
    app.render(&mut image);
    assert!((app.clock() - clock - 12.0 / FPS as f64).abs() < 1e-6);
    assert!(app.positions() != before.as_slice());
    for _ in 0..12 {
        app.apply(&Input::Key(Key::Left));
    }
    app.render(&mut image);
    assert_eq!(app.clock(), clock);
    assert!(
        app.positions() == before.as_slice(),
        "twelve steps forward and back return to the same frame"
    );
}

const SCRIPT: &str = "\
0.1 key Up
0.2 key Up
0.3 orbit 30 5
0.5 key 2
1.2 param speed 1.6
1.4 goto locomotion
1.6 key Space
1.7 key Right
1.8 key Left
1.9 key Space
2.0 key Tab
2.2 param 2.8
";

#[test]
fn one_script_on_the_demo_gives_identical_bytes() {
    let pack = demo();
    let script = Script::parse(SCRIPT).unwrap();
    script.check(&pack).unwrap();
    let dir = temp_dir("demo-determinism");
    let run = |out: &str| {
        let mut app = App::new(pack).unwrap();
        let report = headless::render(&mut app, &options(&dir.join(out), 80), Control::Script(&script), None).unwrap();
        let mut bytes: Vec<Vec<u8>> = report.frames.iter().map(|p| std::fs::read(p).unwrap()).collect();
        bytes.push(std::fs::read(&report.contact_sheet).unwrap());
        (report, bytes)
    };
    let (report, a) = run("a");
    let (_, b) = run("b");
    assert!(a == b, "two runs of one script differ");
    // The script did something: transitions happened, and frames move.
    let started = report
        .events
        .iter()
        .filter(|(_, e)| matches!(e.event, Event::Started { .. }))
        .count();
    assert!(started >= 2, "{:?}", report.events);
    assert_ne!(a[10], a[11]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn scripts_naming_what_the_pack_lacks_are_refused_with_their_line() {
    let pack = demo();
    let cases = [
        (
            "0 goto fly\n",
            "the pack has no motion 'fly' (motions: locomotion, walk, run, jump, idle)",
        ),
        (
            "\n0.5 param turn 1\n",
            "no space of the pack has a parameter 'turn' (parameters: speed)",
        ),
    ];
    for (text, message) in cases {
        let e = Script::parse(text).unwrap().check(&pack).unwrap_err();
        assert_eq!(e.message, message);
        assert_eq!(e.line, text.lines().count());
    }
}

#[test]
fn a_character_a_month_of_walking_away_renders_as_precisely_as_at_the_origin() {
    // Issue 14 (long runs): 30 days at 1.5 m/s is about 3.9e6 m. An f32 world coordinate there
    // has a step of 0.25 m; the player samples relative to a rebased f64 origin instead, so the
    // frame, the camera and the picture are the same as near the origin.
    let far = [3_000_123.4, 0.0, -2_500_456.7];
    let run = |offset: Option<[f64; 3]>| {
        let mut app = App::new(demo()).unwrap();
        app.view.ground = false;
        app.view.hud = false;
        if let Some(offset) = offset {
            app.translate(offset);
        }
        let mut image = Rasterizer::new(160, 120);
        for _ in 0..45 {
            app.tick(1.0 / FPS);
            app.render(&mut image);
        }
        let root = app.model_root();
        let local: Vec<[f32; 3]> = app.positions().iter().map(|p| transform_point(root, *p)).collect();
        let origin = app.render_origin();
        let camera = app.camera.target;
        (local, origin, camera, image.pixels().to_vec())
    };
    let (near, near_origin, near_camera, near_image) = run(None);
    let (away, away_origin, away_camera, away_image) = run(Some(far));
    assert_eq!(near_origin, [0.0; 3]);
    // The render origin followed the character, in whole snaps.
    for k in [0, 2] {
        let d = away_origin[k] - far[k];
        assert!(d.abs() <= 1000.0, "origin {away_origin:?} is not near {far:?}");
        assert_eq!(away_origin[k] % surfpack_player::app::REBASE_SNAP, 0.0);
    }
    // Positions in render coordinates: the same frame shifted by what the origin did not take.
    let shift: Vec<f32> = (0..3).map(|k| (far[k] - away_origin[k]) as f32).collect();
    let mut worst = 0.0f32;
    for (a, b) in near.iter().zip(&away) {
        for k in 0..3 {
            worst = worst.max((b[k] - shift[k] - a[k]).abs());
        }
    }
    assert!(worst < 1e-3, "positions differ by {worst} m a month away");
    for k in 0..3 {
        let d = away_camera[k] - shift[k] - near_camera[k];
        assert!(d.abs() < 1e-3, "camera target differs by {d} m on axis {k}");
    }
    // The same picture, give or take a few pixels on edges (the shift is not a whole pixel).
    let sky = Rasterizer::new(160, 120);
    let drawn = near_image.iter().zip(sky.pixels()).filter(|(a, b)| a != b).count();
    assert!(drawn > 500, "the character covers {drawn} pixels");
    let differing = near_image.iter().zip(&away_image).filter(|(a, b)| a != b).count();
    assert!(differing * 100 < near_image.len(), "{differing} pixels differ");
}
