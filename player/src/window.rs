//! The interactive window (minifb): live keyboard and mouse input, or a script or a
//! recording, presented at the display's pace with live timings in the HUD.

use crate::app::{App, LiveStats, StageTimes};
use crate::headless::Control;
use crate::input::{Input, Key};
use crate::raster::Rasterizer;
use crate::record::Recording;
use minifb::{KeyRepeat, MouseButton, MouseMode, Window, WindowOptions};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Degrees the camera turns per pixel of mouse drag.
const ORBIT_DEGREES_PER_PIXEL: f32 = 0.4;
/// Longest clock step after a stall (a dragged window, a breakpoint), seconds.
const MAX_STEP: f32 = 0.1;

/// Opens a window, or says why there is none (no display, no X11 libraries). Never panics:
/// a panic inside the windowing library is caught and reported as an error.
pub fn open(title: &str, width: usize, height: usize) -> Result<Window, String> {
    let previous_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let result = std::panic::catch_unwind(|| Window::new(title, width, height, WindowOptions::default()));
    std::panic::set_hook(previous_hook);
    match result {
        Ok(Ok(mut window)) => {
            window.set_target_fps(60);
            Ok(window)
        }
        Ok(Err(e)) => Err(e.to_string()),
        Err(_) => Err("the windowing library failed to start".to_string()),
    }
}

/// How the window session ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WindowReport {
    /// Frames handed to the window.
    pub presented: u64,
}

/// Options of a window session.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunOptions {
    /// Stop after this many presented frames (smoke tests).
    pub max_frames: Option<u64>,
    /// Save the last presented frame here as PNG when the session ends.
    pub screenshot: Option<PathBuf>,
}

/// Runs the app in `window` until it is closed, a quit key is pressed, or
/// `options.max_frames` frames were presented. Inputs come from the keyboard and mouse, plus
/// `control` (script events by session time, or a recording frame by frame); with `record`,
/// every frame's inputs and time step are appended to it.
pub fn run(
    app: &mut App<'_>,
    window: &mut Window,
    control: Control<'_>,
    options: &RunOptions,
    mut record: Option<&mut Recording>,
) -> anyhow::Result<WindowReport> {
    let (width, height) = window.get_size();
    let mut image = Rasterizer::new(width.max(1), height.max(1));
    let mut cursor = match control {
        Control::Script(s) => Some(s.cursor()),
        _ => None,
    };
    let mut session_time = 0.0f64;
    let mut last = Instant::now();
    let mut last_mouse: Option<(f32, f32)> = None;
    let mut frame_seconds = 1.0 / 60.0f32;
    let mut stages = StageTimes::default();
    let mut presented = 0u64;
    while window.is_open() && !app.quit_requested() {
        let mut inputs = Vec::new();
        let mut recorded_dt = None;
        match control {
            Control::Script(_) => {
                let due = cursor.as_mut().expect("script cursor").due(session_time);
                inputs.extend(due.iter().map(|e| e.input.clone()));
            }
            Control::Replay(r) => {
                if let Some(f) = r.frames.get(presented as usize) {
                    inputs.extend(f.inputs.iter().cloned());
                    recorded_dt = Some(f.dt);
                }
            }
            Control::None => {}
        }
        live_inputs(window, &mut last_mouse, &mut inputs);
        for input in &inputs {
            app.apply(input);
        }
        let measured = app.render(&mut image);
        stages = smooth(stages, measured);
        let live = LiveStats {
            fps: 1.0 / frame_seconds.max(1e-6),
            stages,
        };
        app.draw_hud(&mut image, Some(live), presented);
        window
            .update_with_buffer(image.pixels(), width, height)
            .map_err(|e| anyhow::anyhow!("presenting a frame failed: {e}"))?;
        presented += 1;
        if options.max_frames.is_some_and(|n| presented >= n) {
            // The last frame is recorded too (no time passes after it).
            if let Some(r) = record.as_deref_mut() {
                r.push(inputs, 0.0);
            }
            break;
        }
        let now = Instant::now();
        let wall = (now - last).as_secs_f32();
        last = now;
        frame_seconds += (wall - frame_seconds) * 0.1;
        let dt = recorded_dt.unwrap_or(wall.min(MAX_STEP));
        if let Some(r) = record.as_deref_mut() {
            r.push(inputs, dt);
        }
        app.tick(dt);
        session_time += dt as f64;
    }
    if let Some(path) = &options.screenshot {
        let mut rgb = Vec::new();
        image.write_rgb8(&mut rgb);
        crate::headless::write_png(path, width, height, &rgb)?;
    }
    Ok(WindowReport { presented })
}

/// Keys pressed since the last frame, mouse drags and the wheel, as inputs.
fn live_inputs(window: &Window, last_mouse: &mut Option<(f32, f32)>, inputs: &mut Vec<Input>) {
    let shift = window.is_key_down(minifb::Key::LeftShift) || window.is_key_down(minifb::Key::RightShift);
    for key in window.get_keys_pressed(KeyRepeat::Yes) {
        if let Some(k) = Key::from_minifb(key, shift) {
            if k.repeats() || window.is_key_pressed(key, KeyRepeat::No) {
                inputs.push(Input::Key(k));
            }
        }
    }
    let mouse = window.get_mouse_pos(MouseMode::Pass);
    if window.get_mouse_down(MouseButton::Left) {
        if let (Some((x0, y0)), Some((x1, y1))) = (*last_mouse, mouse) {
            if (x1, y1) != (x0, y0) {
                inputs.push(Input::Orbit {
                    yaw: -(x1 - x0) * ORBIT_DEGREES_PER_PIXEL,
                    pitch: (y1 - y0) * ORBIT_DEGREES_PER_PIXEL,
                });
            }
        }
    }
    *last_mouse = mouse;
    if let Some((_, wheel)) = window.get_scroll_wheel() {
        if wheel != 0.0 {
            inputs.push(Input::Zoom(wheel));
        }
    }
}

/// Exponential moving average of stage times, so the HUD numbers are readable.
fn smooth(avg: StageTimes, now: StageTimes) -> StageTimes {
    let mix = |a: Duration, b: Duration| a.mul_f64(0.9) + b.mul_f64(0.1);
    if avg == StageTimes::default() {
        return now;
    }
    StageTimes {
        sample: mix(avg.sample, now.sample),
        normals: mix(avg.normals, now.normals),
        raster: mix(avg.raster, now.raster),
    }
}
