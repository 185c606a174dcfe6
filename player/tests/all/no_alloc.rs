//! A player frame (tick, sample, normals, raster incl. ground, shadow and wireframe) allocates
//! nothing once the app and image exist, for plain clips and under the motion controller with
//! transitions, requests, frame steps and the HUD: a counting global allocator watches.

use crate::counting_alloc::allocations_during;
use surfpack_player::app::App;
use surfpack_player::input::{Input, Key};
use surfpack_player::raster::Rasterizer;
use surfpack_player::shapes;
use surfpack_runtime::Pack;

/// 300 frames with the wireframe on and the camera orbiting, after a first frame: no allocation,
/// and something drawn.
fn assert_orbiting_wireframe_frames_allocate_nothing(app: &mut App<'_>) {
    app.apply(&Input::Key(Key::W));
    let mut image = Rasterizer::new(200, 150);
    app.render(&mut image);
    let ((), allocations) = allocations_during(|| {
        for _ in 0..300 {
            app.tick(1.0 / 30.0);
            app.apply(&Input::Orbit { yaw: 2.0, pitch: 0.1 });
            app.render(&mut image);
        }
    });
    assert_eq!(allocations, 0, "{allocations} allocations in 300 frames");
    assert!(image.count_pixels_not(0) > 0);
}

#[test]
fn rendering_frames_allocates_nothing() {
    let bytes = surfpack_formats::write::aligned_copy(&shapes::animated_pack("a", &shapes::uv_sphere(0.6, 16, 32), 24));
    let pack = Pack::from_bytes(&bytes).unwrap();
    let mut app = App::new(pack).unwrap();
    assert_orbiting_wireframe_frames_allocate_nothing(&mut app);
}

#[test]
fn frames_under_the_controller_with_transitions_allocate_nothing() {
    let pack = crate::demo();
    let mut app = App::new(pack).unwrap();
    app.apply(&Input::Key(Key::W));
    let mut image = Rasterizer::new(200, 150);
    app.render(&mut image);
    app.draw_hud(&mut image, None, 0);
    let digit =
        |name: &str| Key::Digit(pack.graph_motions().position(|m| pack.motion_name(m) == name).unwrap() as u8 + 1);
    let (locomotion, jump, idle) = (digit("locomotion"), digit("jump"), digit("idle"));
    let (mut blending, mut pending) = (0, 0);
    let events_before = app.event_count();
    let ((), allocations) = allocations_during(|| {
        for frame in 0..600 {
            // A request every 40 frames, the parameter up and down, a pause with frame steps.
            match frame % 120 {
                0 => app.apply(&Input::Key(jump)),
                40 => app.apply(&Input::Key(locomotion)),
                60 => app.apply(&Input::Key(Key::Up)),
                80 => app.apply(&Input::Key(idle)),
                90 => app.apply(&Input::Key(Key::Down)),
                100 => app.apply(&Input::Key(Key::Tab)),
                110 | 113 => app.apply(&Input::Key(Key::Space)),
                111 => app.apply(&Input::Key(Key::Right)),
                112 => app.apply(&Input::Key(Key::Left)),
                _ => {}
            }
            app.tick(1.0 / 30.0);
            app.apply(&Input::Orbit { yaw: 2.0, pitch: 0.1 });
            app.render(&mut image);
            app.draw_hud(&mut image, None, frame);
            let c = app.controller().unwrap();
            blending += c.blend_progress().is_some() as usize;
            pending += c.pending().is_some() as usize;
        }
    });
    assert_eq!(allocations, 0, "{allocations} allocations in 600 controller frames");
    let events = app.event_count() - events_before;
    println!("600 frames: {blending} blending, {pending} with a request pending, {events} events");
    assert!(
        blending >= 20 && pending >= 5 && events >= 20,
        "{blending} {pending} {events}"
    );
}

#[test]
fn frames_of_a_coloured_textured_pack_allocate_nothing() {
    // Vertex colours, texture coordinates and a checker texture, with the wireframe on.
    let mesh = shapes::uv_sphere(0.6, 16, 32);
    let bytes = shapes::colored_pack("c", &mesh, 24, Some(shapes::checker_png(64, 8)));
    let bytes = surfpack_formats::write::aligned_copy(&bytes);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let mut app = App::new(pack).unwrap();
    assert!(app.surface().and_then(|s| s.texture()).is_some(), "{:?}", app.notice());
    assert_orbiting_wireframe_frames_allocate_nothing(&mut app);
}
