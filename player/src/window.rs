//! The interactive window (minifb): live keyboard and mouse input, or a script or a
//! recording, presented at the display's pace with live timings in the HUD. The window can be
//! resized (the image follows), opened borderless on top for kiosks, and switch to a rebuilt
//! pack (`--watch`).

use crate::antialias::FrameTarget;
use crate::app::{App, Carry, LiveStats, StageTimes};
use crate::headless::Control;
use crate::input::{Input, Key};
use crate::kiosk::{Director, PackWatcher};
use crate::record::Recording;
use minifb::{KeyRepeat, MouseButton, MouseMode, Window, WindowOptions};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use surfpack_runtime::MappedPack;

/// Degrees the camera turns per pixel of mouse drag.
const ORBIT_DEGREES_PER_PIXEL: f32 = 0.4;
/// Longest clock step after a stall (a dragged window, a breakpoint), seconds.
const MAX_STEP: f32 = 0.1;
/// How often `--watch` looks at the pack file, seconds.
const WATCH_INTERVAL: f32 = 0.5;

/// How the window looks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WindowStyle {
    /// Borderless and on top, for a kiosk (give `--size` the screen's size).
    pub fullscreen: bool,
}

/// Opens a resizable window, or says why there is none (no display, no X11 libraries). Never
/// panics: a panic inside the windowing library is caught and reported as an error.
pub fn open(title: &str, width: usize, height: usize, style: WindowStyle) -> Result<Window, String> {
    let previous_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let options = WindowOptions {
        resize: true,
        borderless: style.fullscreen,
        topmost: style.fullscreen,
        title: !style.fullscreen,
        ..WindowOptions::default()
    };
    let result = std::panic::catch_unwind(|| Window::new(title, width, height, options));
    std::panic::set_hook(previous_hook);
    match result {
        Ok(Ok(mut window)) => {
            window.set_target_fps(60);
            if style.fullscreen {
                window.set_position(0, 0);
                window.set_cursor_visibility(false);
            }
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
    /// Rebuilt packs switched to (`--watch`).
    pub reloads: u64,
}

/// Options of a window session.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunOptions {
    /// Stop after this many presented frames (smoke tests).
    pub max_frames: Option<u64>,
    /// Save the last presented frame here as PNG when the session ends.
    pub screenshot: Option<PathBuf>,
    /// Supersampling factor for anti-aliased edges (1: none).
    pub antialias: usize,
    /// Looping and attract mode of a script.
    pub script_mode: crate::kiosk::ScriptMode,
}

/// A window session in progress; it goes on over another app after a reload.
struct Session<'a> {
    options: &'a RunOptions,
    control: Control<'a>,
    director: Option<Director<'a>>,
    target: FrameTarget,
    last: Instant,
    last_mouse: Option<(f32, f32)>,
    frame_seconds: f32,
    stages: StageTimes,
    presented: u64,
    since_watch: f32,
}

impl Session<'_> {
    /// Runs `app` until the window closes, a quit key, `max_frames`, or a valid rebuilt pack
    /// (returned).
    fn run(
        &mut self,
        app: &mut App<'_>,
        window: &mut Window,
        mut watch: Option<&mut PackWatcher>,
        mut record: Option<&mut Recording>,
    ) -> anyhow::Result<Option<MappedPack>> {
        while window.is_open() && !app.quit_requested() {
            if let Some(w) = watch.as_deref_mut() {
                if self.since_watch >= WATCH_INTERVAL {
                    self.since_watch = 0.0;
                    let control = self.control;
                    match w.poll(|pack| crate::headless::acceptable(pack, control)) {
                        None => {}
                        Some(Ok(mapped)) => return Ok(Some(mapped)),
                        Some(Err(why)) => {
                            eprintln!("surfpack-player: new pack refused, still playing the old one: {why}");
                            app.set_notice(Some(format!("new pack refused, still playing the old one: {why}")));
                        }
                    }
                }
            }
            let (width, height) = window.get_size();
            self.target.resize(width.max(1), height.max(1));
            let mut inputs = Vec::new();
            let mut recorded_dt = None;
            live_inputs(window, &mut self.last_mouse, &mut inputs);
            let live = !inputs.is_empty();
            match self.control {
                Control::Script(_) => {
                    let mut due = Vec::new();
                    self.director
                        .as_mut()
                        .expect("a script has a director")
                        .due(live, &mut due);
                    // Script events first, then the visitor's.
                    due.append(&mut inputs);
                    inputs = due;
                }
                Control::Replay(r) => {
                    if let Some(f) = r.frames.get(self.presented as usize) {
                        inputs.splice(0..0, f.inputs.iter().cloned());
                        recorded_dt = Some(f.dt);
                    }
                }
                Control::None => {}
            }
            for input in &inputs {
                app.apply(input);
            }
            let measured = self.target.render(app);
            self.stages = smooth(self.stages, measured);
            let stats = LiveStats {
                fps: 1.0 / self.frame_seconds.max(1e-6),
                stages: self.stages,
            };
            let image = self.target.image_mut();
            app.draw_hud(image, Some(stats), self.presented);
            window
                .update_with_buffer(image.pixels(), image.width(), image.height())
                .map_err(|e| anyhow::anyhow!("presenting a frame failed: {e}"))?;
            self.presented += 1;
            if self.options.max_frames.is_some_and(|n| self.presented >= n) {
                // The last frame is recorded too (no time passes after it).
                if let Some(r) = record.as_deref_mut() {
                    r.push(inputs, 0.0);
                }
                break;
            }
            let now = Instant::now();
            let wall = (now - self.last).as_secs_f32();
            self.last = now;
            self.frame_seconds += (wall - self.frame_seconds) * 0.1;
            let dt = recorded_dt.unwrap_or(wall.min(MAX_STEP));
            if let Some(r) = record.as_deref_mut() {
                r.push(inputs, dt);
            }
            app.tick(dt);
            if let Some(d) = self.director.as_mut() {
                d.advance(dt as f64);
            }
            self.since_watch += wall;
        }
        Ok(None)
    }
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
    record: Option<&mut Recording>,
) -> anyhow::Result<WindowReport> {
    let mut session = Session::new(window, control, options)?;
    session.run(app, window, None, record)?;
    if let Some(path) = &options.screenshot {
        save_screenshot(session.target.image(), path)?;
    }
    Ok(WindowReport {
        presented: session.presented,
        reloads: 0,
    })
}

/// Plays the pack file `path` in `window` like [`run`]; with `watch`, a rebuilt pack is
/// switched to when it is valid (camera, view and HUD kept), and a refused one is reported on
/// the HUD and stderr while the old pack goes on.
pub fn play(
    path: &Path,
    watch: bool,
    window: &mut Window,
    control: Control<'_>,
    options: &RunOptions,
    mut record: Option<&mut Recording>,
    prepare: &dyn Fn(&mut App<'_>),
) -> anyhow::Result<WindowReport> {
    let mut mapped = MappedPack::open(path)?;
    let mut watcher = watch.then(|| PackWatcher::new(path));
    let mut session = Session::new(window, control, options)?;
    let mut carry: Option<Carry> = None;
    let mut reloads = 0;
    loop {
        let mut app = App::new(mapped.pack()).map_err(|e| anyhow::anyhow!("{}: {e:#}", path.display()))?;
        match &carry {
            Some(c) => c.restore(&mut app),
            None => prepare(&mut app),
        }
        match session.run(&mut app, window, watcher.as_mut(), record.as_deref_mut())? {
            None => break,
            Some(next) => {
                let name = next.pack().name().to_string();
                eprintln!(
                    "surfpack-player: switched to the rebuilt pack '{name}' ({})",
                    path.display()
                );
                carry = Some(Carry::of(&app).with_notice(format!("switched to the rebuilt pack '{name}'")));
                drop(app);
                mapped = next;
                reloads += 1;
            }
        }
    }
    if let Some(shot) = &options.screenshot {
        save_screenshot(session.target.image(), shot)?;
    }
    Ok(WindowReport {
        presented: session.presented,
        reloads,
    })
}

impl<'a> Session<'a> {
    fn new(window: &Window, control: Control<'a>, options: &'a RunOptions) -> anyhow::Result<Session<'a>> {
        let (width, height) = window.get_size();
        let director = match control {
            Control::Script(s) => Some(Director::new(s, options.script_mode)?),
            _ => None,
        };
        Ok(Session {
            options,
            control,
            director,
            target: FrameTarget::new(width.max(1), height.max(1), options.antialias),
            last: Instant::now(),
            last_mouse: None,
            frame_seconds: 1.0 / 60.0,
            stages: StageTimes::default(),
            presented: 0,
            since_watch: 0.0,
        })
    }
}

fn save_screenshot(image: &crate::raster::Rasterizer, path: &Path) -> anyhow::Result<()> {
    let mut rgb = Vec::new();
    image.write_rgb8(&mut rgb);
    crate::headless::write_png(path, image.width(), image.height(), &rgb)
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
