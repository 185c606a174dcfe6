//! The player's state and its frame: apply inputs, move time, sample the runtime, compute
//! normals, rasterize, draw the HUD. The window and the headless renderer both drive this.

use crate::camera::{smooth_towards, OrbitCamera};
use crate::hud;
use crate::input::{action_for, Action, Input, BINDINGS};
use crate::raster::{Ground, Rasterizer, Shading};
use crate::root::{clip_end, clip_root, clip_start, Placement};
use glam::Vec3;
use std::fmt::Write as _;
use std::time::{Duration, Instant};
use surfpack_runtime::{vertex_normals, ClipPlayer, EndMode, Pack};

/// Playback rate change per Up/Down press, and its limits.
const RATE_STEP: f32 = 0.25;
const MAX_RATE: f32 = 4.0;

/// Time spent in each stage of one rendered frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Decoding and interpolating the frame from the pack (runtime `sample`).
    pub sample: Duration,
    /// Vertex normals (runtime `vertex_normals`).
    pub normals: Duration,
    /// Clearing, ground, shadow and mesh rasterization.
    pub raster: Duration,
}

impl StageTimes {
    pub fn total(&self) -> Duration {
        self.sample + self.normals + self.raster
    }
}

/// Live figures the HUD shows in a window (headless renders show the frame number instead,
/// so that their pixels do not depend on the machine's speed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveStats {
    pub fps: f32,
    pub stages: StageTimes,
}

/// Display toggles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ViewOptions {
    pub wireframe: bool,
    pub ground: bool,
    pub help: bool,
    pub hud: bool,
}

/// One pack being played.
pub struct App<'p> {
    pack: Pack<'p>,
    triangles: Vec<[u32; 3]>,
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    player: ClipPlayer,
    paused: bool,
    /// World placement of the current clip's root space (carried across loops and clips).
    offset: Placement,
    /// Ground height in the character's root space (lowest point over all clips).
    ground_y: f32,
    /// What the camera looks at, in the character's root space.
    focus_local: Vec3,
    pub camera: OrbitCamera,
    pub view: ViewOptions,
    pub shading: Shading,
    quit: bool,
    hud_lines: [String; 4],
}

impl<'p> App<'p> {
    /// Starts playing clip 0 of `pack`. Fails if the pack has no clips.
    pub fn new(pack: Pack<'p>) -> anyhow::Result<App<'p>> {
        let player =
            ClipPlayer::new(&pack, 0).ok_or_else(|| anyhow::anyhow!("pack '{}' has no clips to play", pack.name()))?;
        let n = pack.vertex_count();
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        for c in 0..pack.clip_count() {
            let (lo, hi) = pack.clip(c).expect("clip index in range").bounds();
            min = min.min(Vec3::from_array(lo));
            max = max.max(Vec3::from_array(hi));
        }
        let mut app = App {
            pack,
            triangles: pack.triangles().collect(),
            positions: vec![[0.0; 3]; n],
            normals: vec![[0.0; 3]; n],
            player,
            paused: false,
            offset: Placement::IDENTITY,
            ground_y: min.y,
            focus_local: Vec3::ZERO,
            camera: OrbitCamera::framing((min + max) * 0.5, (max - min).length() * 0.5),
            view: ViewOptions {
                wireframe: false,
                ground: true,
                help: false,
                hud: true,
            },
            shading: Shading::default(),
            quit: false,
            hud_lines: Default::default(),
        };
        app.sample_positions();
        app.reset_camera();
        Ok(app)
    }

    pub fn pack(&self) -> &Pack<'p> {
        &self.pack
    }

    pub fn player(&self) -> &ClipPlayer {
        &self.player
    }

    pub fn paused(&self) -> bool {
        self.paused
    }

    /// Whether an input asked to quit.
    pub fn quit_requested(&self) -> bool {
        self.quit
    }

    /// Where the character's root is in the world now.
    pub fn world_root(&self) -> Placement {
        self.offset.then(&clip_root(&self.clip_view(), &self.player))
    }

    fn clip_view(&self) -> surfpack_runtime::ClipView<'p> {
        self.pack
            .clip(self.player.clip())
            .expect("the player plays a clip of this pack")
    }

    /// Applies one input event.
    pub fn apply(&mut self, input: &Input) {
        match input {
            Input::Key(key) => {
                if let Some(action) = action_for(*key) {
                    self.perform(action);
                }
            }
            Input::Clip(name) => {
                if let Some(index) = self.pack.find_clip(name) {
                    self.select_clip(index);
                }
            }
            Input::Orbit { yaw, pitch } => self.camera.orbit(*yaw, *pitch),
            Input::Zoom(steps) => self.camera.zoom(*steps),
        }
    }

    /// Carries out one control action.
    pub fn perform(&mut self, action: Action) {
        match action {
            Action::TogglePause => self.paused = !self.paused,
            Action::StepForward | Action::StepBack => {
                self.paused = true;
                let fps = self.clip_view().fps() as f64;
                let pos = self.player.frame_position();
                let target = if action == Action::StepForward {
                    (pos + 1e-6).floor() + 1.0
                } else {
                    (pos - 1e-6).ceil() - 1.0
                };
                self.move_time(target / fps - self.player.time());
            }
            Action::RateUp => self.set_rate(self.player.rate() + RATE_STEP),
            Action::RateDown => self.set_rate(self.player.rate() - RATE_STEP),
            Action::SelectClip(index) => self.select_clip(index),
            Action::NextClip => self.select_clip((self.player.clip() + 1) % self.pack.clip_count()),
            Action::ToggleHelp => self.view.help = !self.view.help,
            Action::ToggleWireframe => self.view.wireframe = !self.view.wireframe,
            Action::ToggleGround => self.view.ground = !self.view.ground,
            Action::ResetCamera => self.reset_camera(),
            Action::Quit => self.quit = true,
        }
    }

    fn set_rate(&mut self, rate: f32) {
        // Round to the step so repeated presses land on exact values.
        let rate = ((rate / RATE_STEP).round() * RATE_STEP).clamp(-MAX_RATE, MAX_RATE);
        self.player.set_rate(rate);
    }

    fn select_clip(&mut self, index: usize) {
        if index >= self.pack.clip_count() || index == self.player.clip() {
            return;
        }
        let Some(mut next) = ClipPlayer::new(&self.pack, index) else {
            return;
        };
        next.set_rate(self.player.rate());
        // Keep the world root where it is: the new clip starts where the old one stands.
        let here = self.world_root();
        let start = clip_start(&self.pack.clip(index).expect("index checked"));
        self.offset = here.then(&start.inverse());
        self.player = next;
    }

    /// Moves clip time by `delta` seconds, carrying the root over each wrap of a loop.
    fn move_time(&mut self, delta: f64) {
        let before = self.player.time();
        self.player.set_time(before + delta);
        let clip = self.clip_view();
        let duration = self.player.duration();
        if self.player.end_mode() != EndMode::Loop || !clip.has_root_motion() || duration <= 0.0 {
            return;
        }
        // How many times the clock passed the loop point (negative when playing backwards).
        let wraps = ((before + delta) / duration).floor();
        if !wraps.is_finite() || wraps == 0.0 {
            return;
        }
        let (start, end) = (clip_start(&clip), clip_end(&clip));
        let (one_loop, count) = if wraps > 0.0 {
            (end.then(&start.inverse()), wraps)
        } else {
            (start.then(&end.inverse()), -wraps)
        };
        for _ in 0..(count as u32).min(1000) {
            self.offset = self.offset.then(&one_loop);
        }
    }

    /// Advances the clock by `dt` seconds of wall time (nothing moves while paused except
    /// the camera catching up).
    pub fn tick(&mut self, dt: f32) {
        if !self.paused {
            self.move_time(dt as f64 * self.player.rate() as f64);
        }
        // The camera looks at the centre of the character's bounding box: smoothed in root
        // space (poses and clip changes move it gently), then placed by the exact root, so a
        // running character stays centred instead of trailing behind.
        let (lo, hi) = self.local_bounds();
        self.focus_local = smooth_towards(self.focus_local, (lo + hi) * 0.5, dt);
        self.camera.target = self.world_root().transform_point(self.focus_local);
    }

    /// Bounding box of the positions sampled last, in root space (a point at the origin for
    /// a pack without vertices).
    fn local_bounds(&self) -> (Vec3, Vec3) {
        if self.positions.is_empty() {
            return (Vec3::ZERO, Vec3::ZERO);
        }
        self.positions.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(Vec3::from_array(*p)), hi.max(Vec3::from_array(*p))),
        )
    }

    fn reset_camera(&mut self) {
        let (lo, hi) = self.local_bounds();
        self.focus_local = (lo + hi) * 0.5;
        let center = self.world_root().transform_point(self.focus_local);
        self.camera = OrbitCamera::framing(center, (hi - lo).length() * 0.5);
    }

    fn sample_positions(&mut self) {
        // Cannot fail: the buffer has one entry per vertex and the clip index is the pack's.
        let _ = self.player.sample(&self.pack, &mut self.positions);
    }

    /// Renders the current state into `image` and returns the time of each stage.
    pub fn render(&mut self, image: &mut Rasterizer) -> StageTimes {
        let t0 = Instant::now();
        self.sample_positions();
        let t1 = Instant::now();
        vertex_normals(&self.positions, self.triangles.iter().copied(), &mut self.normals);
        let t2 = Instant::now();
        let aspect = image.width() as f32 / image.height() as f32;
        let view_proj = self.camera.view_proj(aspect);
        let root = self.world_root();
        image.clear();
        if self.view.ground {
            let (lo, hi) = self.local_bounds();
            let size = (hi - lo).max_element().max(1e-3);
            // Root keys move on the ground plane, so the ground stays at the clips' lowest point.
            let below = root.transform_point(Vec3::new((lo.x + hi.x) * 0.5, 0.0, (lo.z + hi.z) * 0.5));
            let ground = Ground {
                center: Vec3::new(below.x, self.ground_y, below.z),
                half_extent: size * 4.0,
                spacing: grid_spacing(size),
            };
            image.draw_ground(&view_proj, &ground);
            let spread = Vec3::new(hi.x - lo.x, 0.0, hi.z - lo.z).length();
            image.draw_shadow(&view_proj, ground.center, (spread * 0.45).max(size * 0.15));
        }
        image.draw_mesh(
            &view_proj,
            &root.to_mat4(),
            &self.positions,
            &self.normals,
            &self.triangles,
            &self.shading,
            self.view.wireframe,
        );
        let t3 = Instant::now();
        StageTimes {
            sample: t1 - t0,
            normals: t2 - t1,
            raster: t3 - t2,
        }
    }

    /// Draws the HUD (and the help overlay when it is on). `live` is `None` for headless
    /// renders, which show `frame` instead of timings.
    pub fn draw_hud(&mut self, image: &mut Rasterizer, live: Option<LiveStats>, frame: u64) {
        if !self.view.hud {
            return;
        }
        let clip = self.clip_view();
        let [l0, l1, l2, l3] = &mut self.hud_lines;
        for l in [&mut *l0, &mut *l1, &mut *l2, &mut *l3] {
            l.clear();
        }
        let _ = write!(
            l0,
            "{}  pack {:.1} KB  {} verts {} tris  state {} B",
            self.pack.name(),
            self.pack.byte_len() as f64 / 1024.0,
            self.pack.vertex_count(),
            self.triangles.len(),
            core::mem::size_of::<ClipPlayer>(),
        );
        let (i0, _, _) = self.player.frame_pair();
        let _ = write!(
            l1,
            "clip {}/{} {}  t {:.2}/{:.2} s  frame {}/{}",
            self.player.clip() + 1,
            self.pack.clip_count(),
            clip.name(),
            self.player.time(),
            self.player.duration(),
            i0,
            clip.frame_count(),
        );
        let _ = write!(
            l2,
            "rate {:+.2}x{}",
            self.player.rate(),
            if self.paused { "  PAUSED" } else { "" }
        );
        match live {
            Some(s) => {
                let ms = |d: Duration| d.as_secs_f64() * 1000.0;
                let _ = write!(
                    l3,
                    "{:.0} fps  {:.2} ms: sample {:.2} normals {:.2} raster {:.2}",
                    s.fps,
                    ms(s.stages.total()),
                    ms(s.stages.sample),
                    ms(s.stages.normals),
                    ms(s.stages.raster),
                );
            }
            None => {
                let _ = write!(l3, "headless frame {frame}   h: controls");
            }
        }
        let scale = hud::scale_for(image.height());
        hud::draw_panel(image, &[l0.as_str(), l1.as_str(), l2.as_str(), l3.as_str()], scale);
        if self.view.help {
            let mut lines: Vec<String> = vec!["controls".to_string()];
            lines.extend(BINDINGS.iter().map(|(keys, what)| format!("{keys:<11} {what}")));
            let refs: Vec<&str> = lines.iter().map(String::as_str).collect();
            let y = 5 * hud::CELL_HEIGHT * scale + 16;
            hud::draw_panel_at(image, 4, y, &refs, scale);
        }
    }
}

/// A round grid spacing (1, 2 or 5 times a power of ten) giving a few lines per character.
fn grid_spacing(size: f32) -> f32 {
    let target = size / 3.0;
    let power = 10f32.powf(target.log10().floor());
    let m = target / power;
    power
        * if m < 2.0 {
            1.0
        } else if m < 5.0 {
            2.0
        } else {
            5.0
        }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_spacing_is_round() {
        assert_eq!(grid_spacing(1.7), 0.5);
        assert_eq!(grid_spacing(3.0), 1.0);
        assert!((grid_spacing(170.0) - 50.0).abs() < 1e-3);
    }
}
