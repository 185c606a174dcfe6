//! The player's state and its frame: apply inputs, move time, sample the runtime, compute
//! normals, rasterize, draw the HUD. The window and the headless renderer both drive this.
//!
//! A pack with parametric spaces or transitions plays through the runtime's [`Controller`]: it
//! follows the requested parameter, moves between motions at the pack's transition points,
//! keeps the world root continuous and reports events. A pack of plain clips plays through a
//! [`ClipPlayer`], whose root motion the app carries across loops and clip switches with the
//! runtime's root math.

use crate::camera::{smooth_towards, OrbitCamera};
use crate::hud;
use crate::input::{action_for, Action, Input, BINDINGS};
use crate::raster::{Ground, Rasterizer, Shading};
use crate::surface::Surface;
use glam::{Mat4, Quat, Vec3};
use std::collections::VecDeque;
use std::fmt::Write as _;
use std::time::{Duration, Instant};
use surfpack_runtime::root::{clip_root, compose, inverse, transform_point};
use surfpack_runtime::ScratchBuffer;
use surfpack_runtime::{
    motion_of, vertex_normals, ClipPlayer, Controller, ControllerConfig, EndMode, Event, Motion, Pack, RootKey,
};

/// Playback rate change per Up/Down press in a pack of plain clips, and its limits.
const RATE_STEP: f32 = 0.25;
const MAX_RATE: f32 = 4.0;
/// Up/Down move a space's parameter by its range divided by this.
pub const PARAMETER_STEPS: f32 = 10.0;
/// Controller states kept for stepping back (one per tick or frame step).
const HISTORY: usize = 64;
/// Controller events the app keeps for the HUD and its callers.
pub const RECENT_EVENTS: usize = 8;
/// Events listed on the HUD.
const HUD_EVENTS: usize = 3;
const HUD_LINES: usize = 7;
const HUD_LINE_CAPACITY: usize = 256;

/// Time spent in each stage of one rendered frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Decoding, blending and interpolating the frame from the pack (runtime `sample`).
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

/// What the player keeps when it switches to a rebuilt pack (`--watch`): the view, not the
/// motion (the new pack may not have it).
#[derive(Debug, Clone, PartialEq)]
pub struct Carry {
    camera: OrbitCamera,
    view: ViewOptions,
    shading: Shading,
    notice: Option<String>,
}

impl Carry {
    /// The view of `app`.
    pub fn of(app: &App<'_>) -> Carry {
        Carry {
            camera: app.camera,
            view: app.view,
            shading: app.shading,
            notice: app.notice.clone(),
        }
    }

    /// The same, with this line on the HUD.
    pub fn with_notice(mut self, notice: String) -> Carry {
        self.notice = Some(notice);
        self
    }

    /// Gives `app` the carried view.
    pub fn restore(&self, app: &mut App<'_>) {
        app.camera = self.camera;
        app.view = self.view;
        app.shading = self.shading;
        app.notice.clone_from(&self.notice);
    }
}

/// A controller event as the app saw it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AppEvent {
    /// Events before this one since the app started (0, 1, 2, ...).
    pub index: u64,
    /// Playback clock (seconds of motion time) when it was reported.
    pub time: f64,
    pub event: Event,
}

/// The motion controller and what the app keeps around it.
struct Controlled {
    controller: Controller,
    /// Second buffer for `Controller::sample` (the motion being left during a blend).
    scratch: Vec<[f32; 3]>,
    /// Earlier states and clocks, newest last, for stepping back.
    history: VecDeque<(Controller, f64)>,
}

enum Playback {
    /// Plain clips. `offset` places the clip's first frame in the world.
    Clips {
        player: ClipPlayer,
        offset: RootKey,
    },
    Controlled(Box<Controlled>),
}

/// One pack being played.
pub struct App<'p> {
    pack: Pack<'p>,
    triangles: Vec<[u32; 3]>,
    /// The frame sampled last: root space for clips, world space under the controller (see
    /// [`App::model_root`]).
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    /// Where coded clips decode (`Pack::scratch_len` words), kept across frames.
    decode: ScratchBuffer,
    /// Bounding box of `positions` in the character's root space.
    bounds: (Vec3, Vec3),
    playback: Playback,
    /// Seconds of playback time so far (event times).
    clock: f64,
    paused: bool,
    events: VecDeque<AppEvent>,
    event_count: u64,
    /// The world point render coordinates are relative to: rebased by whole
    /// [`REBASE_SNAP`]s as the character walks away, so `f32` positions, the camera and the
    /// ground stay precise however far it goes (the controller's placement is `f64`).
    origin: [f64; 3],
    /// Ground height in the character's root space (lowest point over all clips).
    ground_y: f32,
    /// What the camera looks at, in the character's root space.
    focus_local: Vec3,
    pub camera: OrbitCamera,
    pub view: ViewOptions,
    pub shading: Shading,
    quit: bool,
    /// A line for the HUD from outside the app (a reloaded or refused pack).
    notice: Option<String>,
    hud_lines: [String; HUD_LINES],
    hud_used: usize,
    /// The pack's render layout with its colours and decoded texture, when it has one to
    /// colour with; `None` draws the plain albedo.
    surface: Option<Surface>,
}

/// How far (on the ground, per axis) the character may get from the render origin before it
/// rebases: `f32` keeps 1e-4 units of precision at this distance.
pub const REBASE_DISTANCE: f32 = 1000.0;
/// The render origin moves in whole multiples of this: a multiple of every grid spacing up to
/// 1000 units (`grid_spacing` gives 1, 2 or 5 times a power of ten).
pub const REBASE_SNAP: f64 = 1000.0;

/// `p` placed by `root`.
fn place(root: RootKey, p: Vec3) -> Vec3 {
    Vec3::from_array(transform_point(root, p.to_array()))
}

fn placement_matrix(root: RootKey) -> Mat4 {
    Mat4::from_rotation_translation(Quat::from_rotation_y(root.yaw), Vec3::from_array(root.translation))
}

/// Whether the pack has a transition from `from` to `to`.
fn reachable(pack: &Pack<'_>, from: Motion, to: Motion) -> bool {
    (0..pack.transition_count()).any(|i| {
        pack.transition(i)
            .is_some_and(|t| motion_of(&t.from) == from && motion_of(&t.to) == to)
    })
}

/// The parameter axis called `name` in any space of the pack.
pub fn axis_named(pack: &Pack<'_>, name: &str) -> Option<usize> {
    (0..pack.space_count()).find_map(|s| {
        let space = pack.space(s)?;
        (0..space.dimensions()).find(|&a| space.parameter(a).is_some_and(|(n, _, _)| n == name))
    })
}

impl<'p> App<'p> {
    /// Starts playing `pack`: under the motion controller from its first motion when the pack
    /// has parametric spaces or transitions, else clip 0. Fails if there is nothing to play.
    pub fn new(pack: Pack<'p>) -> anyhow::Result<App<'p>> {
        let n = pack.vertex_count();
        let nothing = || anyhow::anyhow!("pack '{}' has no clips to play", pack.name());
        let playback = if pack.space_count() > 0 || pack.transition_count() > 0 {
            let first = pack.graph_motions().next().ok_or_else(nothing)?;
            let controller = Controller::new(&pack, first, ControllerConfig::default())
                .ok_or_else(|| anyhow::anyhow!("pack '{}': cannot start the motion controller", pack.name()))?;
            Playback::Controlled(Box::new(Controlled {
                controller,
                scratch: vec![[0.0; 3]; n],
                history: VecDeque::with_capacity(HISTORY),
            }))
        } else {
            Playback::Clips {
                player: ClipPlayer::new(&pack, 0).ok_or_else(nothing)?,
                offset: RootKey::default(),
            }
        };
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        for c in 0..pack.clip_count() {
            let (lo, hi) = pack.clip(c).expect("clip index in range").bounds();
            min = min.min(Vec3::from_array(lo));
            max = max.max(Vec3::from_array(hi));
        }
        let (surface, notice) = match pack.render() {
            Some(render) => Surface::open(render),
            None => (None, None),
        };
        if let Some(notice) = &notice {
            eprintln!("pack '{}': {notice}", pack.name());
        }
        let mut app = App {
            pack,
            triangles: pack.triangles().collect(),
            positions: vec![[0.0; 3]; n],
            normals: vec![[0.0; 3]; n],
            decode: ScratchBuffer::for_pack(&pack),
            bounds: (Vec3::ZERO, Vec3::ZERO),
            playback,
            clock: 0.0,
            paused: false,
            events: VecDeque::with_capacity(RECENT_EVENTS),
            event_count: 0,
            origin: [0.0; 3],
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
            notice,
            // Room for the longest lines, so the HUD does not allocate frame after frame.
            hud_lines: std::array::from_fn(|_| String::with_capacity(HUD_LINE_CAPACITY)),
            hud_used: 0,
            surface,
        };
        app.sample_positions();
        app.reset_camera();
        Ok(app)
    }

    pub fn pack(&self) -> &Pack<'p> {
        &self.pack
    }

    /// The render layout being drawn (colours, texture), if the pack has one to colour with.
    pub fn surface(&self) -> Option<&Surface> {
        self.surface.as_ref()
    }

    /// The clip player, for a pack of plain clips.
    pub fn player(&self) -> Option<&ClipPlayer> {
        match &self.playback {
            Playback::Clips { player, .. } => Some(player),
            Playback::Controlled(_) => None,
        }
    }

    /// The motion controller, for a pack with spaces or transitions.
    pub fn controller(&self) -> Option<&Controller> {
        match &self.playback {
            Playback::Clips { .. } => None,
            Playback::Controlled(c) => Some(&c.controller),
        }
    }

    pub fn paused(&self) -> bool {
        self.paused
    }

    /// Sets (or clears) the notice line the HUD shows last.
    pub fn set_notice(&mut self, notice: Option<String>) {
        self.notice = notice;
    }

    pub fn notice(&self) -> Option<&str> {
        self.notice.as_deref()
    }

    /// Whether an input asked to quit.
    pub fn quit_requested(&self) -> bool {
        self.quit
    }

    /// Seconds of playback so far.
    pub fn clock(&self) -> f64 {
        self.clock
    }

    /// The controller's most recent events (at most [`RECENT_EVENTS`]), oldest first.
    pub fn recent_events(&self) -> impl ExactSizeIterator<Item = &AppEvent> + '_ {
        self.events.iter()
    }

    /// Events reported since the app started.
    pub fn event_count(&self) -> u64 {
        self.event_count
    }

    /// The HUD text drawn last, one entry per line.
    pub fn hud_text(&self) -> impl Iterator<Item = &str> + '_ {
        self.hud_lines[..self.hud_used].iter().map(String::as_str)
    }

    /// Where the character's root is in the world now.
    pub fn world_root(&self) -> RootKey {
        match &self.playback {
            Playback::Clips { player, offset } => {
                let clip = self
                    .pack
                    .clip(player.clip())
                    .expect("the player plays a clip of this pack");
                compose(*offset, clip_root(&clip, player.frame_position()))
            }
            Playback::Controlled(c) => c.controller.world().relative_to(self.origin),
        }
    }

    /// Moves the character by `offset` in the world (as if it had walked there; a kiosk's
    /// starting place). Render coordinates rebase to follow it.
    pub fn translate(&mut self, offset: [f64; 3]) {
        if offset.iter().any(|v| !v.is_finite() || v.abs() > 1e12) {
            return;
        }
        match &mut self.playback {
            Playback::Clips {
                offset: clip_offset, ..
            } => {
                // A clip's placement is f32 in render coordinates: the origin takes the whole
                // snaps (the grid stays fixed in the world), the placement the rest.
                let snapped = offset.map(|v| (v / REBASE_SNAP).round() * REBASE_SNAP);
                for i in 0..3 {
                    self.origin[i] += snapped[i];
                    clip_offset.translation[i] += (offset[i] - snapped[i]) as f32;
                }
            }
            Playback::Controlled(c) => c.controller.translate(offset),
        }
        self.rebase();
        self.reset_camera();
    }

    /// The world point that render coordinates (positions, camera, ground) are relative to.
    pub fn render_origin(&self) -> [f64; 3] {
        self.origin
    }

    /// Keeps render coordinates near the character: when it is more than [`REBASE_DISTANCE`]
    /// from the render origin on the ground, the origin moves by whole [`REBASE_SNAP`]s (a
    /// multiple of every grid spacing, so the grid stays fixed in the world) and whatever is
    /// held in render coordinates moves back by as much.
    fn rebase(&mut self) {
        let root = self.world_root().translation;
        if root[0].abs().max(root[2].abs()) <= REBASE_DISTANCE {
            return;
        }
        let snap = |v: f32| (v as f64 / REBASE_SNAP).round() * REBASE_SNAP;
        let shift = [snap(root[0]), 0.0, snap(root[2])];
        for (o, s) in self.origin.iter_mut().zip(shift) {
            *o += s;
        }
        let delta = Vec3::new(shift[0] as f32, 0.0, shift[2] as f32);
        self.camera.target -= delta;
        if let Playback::Clips { offset, .. } = &mut self.playback {
            offset.translation[0] -= delta.x;
            offset.translation[2] -= delta.z;
        }
    }

    /// The frame sampled last, and the placement that puts it in the world: the world root for
    /// clips (sampled in root space), none under the controller (it samples in world space).
    pub fn positions(&self) -> &[[f32; 3]] {
        &self.positions
    }

    pub fn model_root(&self) -> RootKey {
        match &self.playback {
            Playback::Clips { .. } => self.world_root(),
            Playback::Controlled(_) => RootKey::default(),
        }
    }

    /// Applies one input event.
    pub fn apply(&mut self, input: &Input) {
        match input {
            Input::Key(key) => {
                if let Some(action) = action_for(*key) {
                    self.perform(action);
                }
            }
            Input::Clip(name) | Input::Goto(name) => {
                if let Some(motion) = self.pack.find_motion(name) {
                    self.go_to(motion);
                }
            }
            Input::Param { name, value } => {
                let axis = match name {
                    None => Some(0),
                    Some(n) => axis_named(&self.pack, n),
                };
                if let (Some(axis), Playback::Controlled(c)) = (axis, &mut self.playback) {
                    let mut p = c.controller.parameter_target();
                    p[axis] = *value;
                    c.controller.set_parameter(p);
                }
            }
            Input::Orbit { yaw, pitch } => self.camera.orbit(*yaw, *pitch),
            Input::Zoom(steps) => self.camera.zoom(*steps),
            Input::Play(name) => {
                if let Some(motion) = self.pack.find_motion(name) {
                    self.start(motion);
                }
            }
            Input::Rate(rate) => match &mut self.playback {
                Playback::Clips { player, .. } => player.set_rate(*rate),
                Playback::Controlled(c) => c.controller.set_rate(*rate),
            },
        }
    }

    /// Starts `motion` afresh, a cut rather than a transition (script `play`): as if the player
    /// had just started on it (a new controller at the world origin, a space at the middle of its
    /// range, rate 1), or the clip from its first frame at the origin.
    pub fn start(&mut self, motion: Motion) {
        match (&mut self.playback, motion) {
            (Playback::Clips { player, offset }, Motion::Clip(i)) => {
                if let Some(next) = ClipPlayer::new(&self.pack, i as usize) {
                    *player = next;
                    *offset = RootKey::default();
                }
            }
            (Playback::Clips { .. }, Motion::Space(_)) => {}
            (Playback::Controlled(c), _) => {
                if let Some(controller) = Controller::new(&self.pack, motion, ControllerConfig::default()) {
                    c.controller = controller;
                    c.history.clear();
                }
            }
        }
        self.sample_positions();
    }

    /// Carries out one control action.
    pub fn perform(&mut self, action: Action) {
        match action {
            Action::TogglePause => self.paused = !self.paused,
            Action::StepForward | Action::StepBack => {
                self.paused = true;
                self.step(action == Action::StepForward);
            }
            Action::Increase => self.nudge(1.0),
            Action::Decrease => self.nudge(-1.0),
            Action::SelectMotion(index) => {
                if let Some(motion) = self.pack.graph_motions().nth(index) {
                    self.go_to(motion);
                }
            }
            Action::NextMotion => {
                if let Some(motion) = self.next_motion() {
                    self.go_to(motion);
                }
            }
            Action::ToggleHelp => self.view.help = !self.view.help,
            Action::ToggleHud => self.view.hud = !self.view.hud,
            Action::ToggleWireframe => self.view.wireframe = !self.view.wireframe,
            Action::ToggleGround => self.view.ground = !self.view.ground,
            Action::ResetCamera => self.reset_camera(),
            Action::Quit => self.quit = true,
        }
    }

    /// One frame forwards or back. Clips: to the next or previous stored frame. Controller:
    /// forwards by one frame period of the motion playing, back to the state before the last
    /// tick or step (up to [`HISTORY`] of them).
    fn step(&mut self, forward: bool) {
        match &mut self.playback {
            Playback::Clips { player, .. } => {
                let fps = self.pack.clip(player.clip()).map_or(30.0, |c| c.fps()) as f64;
                let pos = player.frame_position();
                let target = if forward {
                    (pos + 1e-6).floor() + 1.0
                } else {
                    (pos - 1e-6).ceil() - 1.0
                };
                let delta = target / fps - player.time();
                self.move_clip_time(delta);
            }
            Playback::Controlled(c) if forward => {
                let motion = self.pack.motion(c.controller.current().motion);
                let dt = 1.0 / motion.map_or(30.0, |m| m.fps());
                self.advance_controller(dt);
            }
            Playback::Controlled(c) => {
                if let Some((state, clock)) = c.history.pop_back() {
                    c.controller = state;
                    self.clock = clock;
                }
            }
        }
    }

    /// Up/Down: the first parameter of the space playing by a tenth of its range, clamped to the
    /// range (nothing while a clip plays); the playback rate for plain clips.
    fn nudge(&mut self, sign: f32) {
        match &mut self.playback {
            Playback::Clips { player, .. } => {
                // Round to the step so repeated presses land on exact values.
                let rate = player.rate() + sign * RATE_STEP;
                player.set_rate(((rate / RATE_STEP).round() * RATE_STEP).clamp(-MAX_RATE, MAX_RATE));
            }
            Playback::Controlled(c) => {
                let Motion::Space(s) = c.controller.current().motion else {
                    return;
                };
                if let Some((_, lo, hi)) = self.pack.space(s as usize).and_then(|s| s.parameter(0)) {
                    let mut p = c.controller.parameter_target();
                    p[0] = (p[0].clamp(lo, hi) + sign * (hi - lo) / PARAMETER_STEPS).clamp(lo, hi);
                    c.controller.set_parameter(p);
                }
            }
        }
    }

    /// Plays `motion`: a clip switch for plain clips, a transition request under the controller.
    fn go_to(&mut self, motion: Motion) {
        match (&mut self.playback, motion) {
            (Playback::Clips { .. }, Motion::Clip(i)) => self.select_clip(i as usize),
            (Playback::Clips { .. }, Motion::Space(_)) => {}
            (Playback::Controlled(c), _) => {
                c.controller.request(&self.pack, motion);
                self.drain_events();
            }
        }
    }

    /// Tab: the next clip; under the controller, the next motion after the one playing (or the
    /// one requested) that a transition from the motion playing reaches.
    fn next_motion(&self) -> Option<Motion> {
        let count = self.pack.graph_motions().count();
        let (from, after) = match &self.playback {
            Playback::Clips { player, .. } => {
                let c = Motion::Clip(player.clip() as u32);
                (c, c)
            }
            Playback::Controlled(c) => {
                let current = c.controller.current().motion;
                (current, c.controller.pending().unwrap_or(current))
            }
        };
        let start = self.pack.graph_motions().position(|m| m == after)?;
        (1..count)
            .map(|k| {
                self.pack
                    .graph_motions()
                    .nth((start + k) % count)
                    .expect("index below the count")
            })
            .find(|&m| self.controller().is_none() || reachable(&self.pack, from, m))
    }

    fn select_clip(&mut self, index: usize) {
        let here = self.world_root();
        let Playback::Clips { player, offset } = &mut self.playback else {
            return;
        };
        if index == player.clip() {
            return;
        }
        let Some(mut next) = ClipPlayer::new(&self.pack, index) else {
            return;
        };
        next.set_rate(player.rate());
        // Keep the world root where it is: the new clip's first frame starts there.
        *offset = here;
        *player = next;
    }

    /// Moves clip time by `delta` seconds, carrying the root over each wrap of a loop.
    fn move_clip_time(&mut self, delta: f64) {
        let Playback::Clips { player, offset } = &mut self.playback else {
            return;
        };
        let before = player.time();
        player.set_time(before + delta);
        let clip = self
            .pack
            .clip(player.clip())
            .expect("the player plays a clip of this pack");
        let duration = player.duration();
        if player.end_mode() != EndMode::Loop || !clip.has_root_motion() || duration <= 0.0 {
            return;
        }
        // How many times the clock passed the loop point (negative when playing backwards).
        let wraps = ((before + delta) / duration).floor();
        if !wraps.is_finite() || wraps == 0.0 {
            return;
        }
        // The root's movement over one whole loop: the end of the cycle relative to its start.
        let one_loop = clip_root(&clip, clip.frame_at(1.0));
        let (step, count) = if wraps > 0.0 {
            (one_loop, wraps)
        } else {
            (inverse(one_loop), -wraps)
        };
        for _ in 0..(count as u32).min(1000) {
            *offset = compose(*offset, step);
        }
    }

    /// Moves the controller on by `dt` seconds, keeping the state before for stepping back.
    fn advance_controller(&mut self, dt: f32) {
        let Playback::Controlled(c) = &mut self.playback else {
            return;
        };
        if c.history.len() == HISTORY {
            c.history.pop_front();
        }
        c.history.push_back((c.controller.clone(), self.clock));
        c.controller.advance(&self.pack, dt);
        self.clock += dt as f64;
        self.drain_events();
    }

    /// Moves the controller's new events into the app's recent events.
    fn drain_events(&mut self) {
        let Playback::Controlled(c) = &mut self.playback else {
            return;
        };
        while let Some(event) = c.controller.poll_event() {
            if self.events.len() == RECENT_EVENTS {
                self.events.pop_front();
            }
            self.events.push_back(AppEvent {
                index: self.event_count,
                time: self.clock,
                event,
            });
            self.event_count += 1;
        }
    }

    /// Advances the clock by `dt` seconds of wall time (nothing moves while paused except
    /// the camera catching up).
    pub fn tick(&mut self, dt: f32) {
        if !self.paused {
            match self.player().map(|p| p.rate()) {
                Some(rate) => {
                    let delta = dt as f64 * rate as f64;
                    self.move_clip_time(delta);
                    self.clock += delta.abs();
                }
                None => self.advance_controller(dt),
            }
        }
        // The camera looks at the centre of the character's bounding box: smoothed in root
        // space (poses and motion changes move it gently), then placed by the exact root, so a
        // running character stays centred instead of trailing behind.
        self.rebase();
        let (lo, hi) = self.bounds;
        self.focus_local = smooth_towards(self.focus_local, (lo + hi) * 0.5, dt);
        self.camera.target = place(self.world_root(), self.focus_local);
    }

    /// Bounding box of the positions sampled last, in root space (a point at the origin for
    /// a pack without vertices).
    fn local_bounds(&self) -> (Vec3, Vec3) {
        if self.positions.is_empty() {
            return (Vec3::ZERO, Vec3::ZERO);
        }
        // Under the controller the positions are in world space: undo the root.
        let to_local = match &self.playback {
            Playback::Clips { .. } => RootKey::default(),
            Playback::Controlled(_) => inverse(self.world_root()),
        };
        self.positions.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| {
                let q = Vec3::from_array(transform_point(to_local, *p));
                (lo.min(q), hi.max(q))
            },
        )
    }

    fn reset_camera(&mut self) {
        let (lo, hi) = self.bounds;
        self.focus_local = (lo + hi) * 0.5;
        let center = place(self.world_root(), self.focus_local);
        self.camera = OrbitCamera::framing(center, (hi - lo).length() * 0.5);
    }

    fn sample_positions(&mut self) {
        // Cannot fail: the buffers have one entry per vertex and the motions are the pack's.
        match &mut self.playback {
            Playback::Clips { player, .. } => {
                let _ = player.sample(&self.pack, &mut self.decode.get(), &mut self.positions);
            }
            Playback::Controlled(c) => {
                let _ = c.controller.sample_relative_to(
                    self.origin,
                    &self.pack,
                    &mut self.positions,
                    &mut c.scratch,
                    &mut self.decode.get(),
                );
            }
        }
        self.bounds = self.local_bounds();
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
            let (lo, hi) = self.bounds;
            let size = (hi - lo).max_element().max(1e-3);
            // Root keys move on the ground plane, so the ground stays at the clips' lowest point.
            let below = place(root, Vec3::new((lo.x + hi.x) * 0.5, 0.0, (lo.z + hi.z) * 0.5));
            let ground = Ground {
                center: Vec3::new(below.x, self.ground_y, below.z),
                half_extent: size * 4.0,
                spacing: grid_spacing(size),
                // The world's axes, drawn where they are (render coordinates start there).
                axes: self.origin == [0.0; 3],
            };
            image.draw_ground(&view_proj, &ground);
            let spread = Vec3::new(hi.x - lo.x, 0.0, hi.z - lo.z).length();
            image.draw_shadow(&view_proj, ground.center, (spread * 0.45).max(size * 0.15));
        }
        let model = placement_matrix(self.model_root());
        match &self.surface {
            Some(surface) => image.draw_surface(
                &view_proj,
                &model,
                &self.positions,
                &self.normals,
                &self.triangles,
                surface,
                &self.shading,
                self.view.wireframe,
            ),
            None => image.draw_mesh(
                &view_proj,
                &model,
                &self.positions,
                &self.normals,
                &self.triangles,
                &self.shading,
                self.view.wireframe,
            ),
        }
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
        self.write_hud(live, frame);
        let scale = hud::scale_for(image.height());
        let lines: [&str; HUD_LINES] = std::array::from_fn(|i| self.hud_lines[i].as_str());
        hud::draw_panel(image, &lines[..self.hud_used], scale);
        if self.view.help {
            let mut lines: Vec<String> = vec!["controls".to_string()];
            lines.extend(BINDINGS.iter().map(|(keys, what)| format!("{keys:<11} {what}")));
            let refs: Vec<&str> = lines.iter().map(String::as_str).collect();
            let y = (self.hud_used + 1) * hud::CELL_HEIGHT * scale + 16;
            hud::draw_panel_at(image, 4, y, &refs, scale);
        }
    }

    /// Fills the HUD lines (reusing their buffers).
    fn write_hud(&mut self, live: Option<LiveStats>, frame: u64) {
        for l in &mut self.hud_lines {
            l.clear();
        }
        let pack = self.pack;
        let paused = if self.paused { "  PAUSED" } else { "" };
        let state_bytes = match &self.playback {
            Playback::Clips { .. } => core::mem::size_of::<ClipPlayer>(),
            Playback::Controlled(_) => core::mem::size_of::<Controller>(),
        };
        let mut lines = self.hud_lines.iter_mut();
        let mut next = || lines.next().expect("enough HUD lines");
        let _ = write!(
            next(),
            "{}  pack {:.1} KB  {} verts {} tris  state {} B",
            pack.name(),
            pack.byte_len() as f64 / 1024.0,
            pack.vertex_count(),
            self.triangles.len(),
            state_bytes,
        );
        let mut used = 1;
        match &self.playback {
            Playback::Clips { player, .. } => {
                let clip = pack.clip(player.clip()).expect("the player plays a clip of this pack");
                let (i0, _, _) = player.frame_pair();
                let _ = write!(
                    next(),
                    "clip {}/{} {}  t {:.2}/{:.2} s  frame {}/{}",
                    player.clip() + 1,
                    pack.clip_count(),
                    clip.name(),
                    player.time(),
                    player.duration(),
                    i0,
                    clip.frame_count(),
                );
                let _ = write!(next(), "rate {:+.2}x{paused}", player.rate());
                used += 2;
            }
            Playback::Controlled(c) => {
                let c = &c.controller;
                let current = c.current();
                let index = pack
                    .graph_motions()
                    .position(|m| m == current.motion)
                    .map_or(0, |i| i + 1);
                let _ = write!(
                    next(),
                    "motion {index}/{} {}  phase {:.2}{paused}",
                    pack.graph_motions().count(),
                    pack.motion_name(current.motion),
                    current.phase,
                );
                let line = next();
                match current.motion {
                    Motion::Space(s) => {
                        let space = pack
                            .space(s as usize)
                            .expect("the controller plays a space of this pack");
                        let (value, target) = (c.parameter(), c.parameter_target());
                        for axis in 0..space.dimensions() {
                            if let Some((name, lo, hi)) = space.parameter(axis) {
                                let unit = space.parameter_unit(axis).unwrap_or("");
                                let _ = write!(
                                    line,
                                    "{}{name} {:.2} -> {:.2}{}{unit} ({lo:.2}..{hi:.2})",
                                    if axis > 0 { "  " } else { "" },
                                    value[axis],
                                    target[axis],
                                    if unit.is_empty() { "" } else { " " },
                                );
                            }
                        }
                        let _ = write!(line, "  up/down {:.2}", space_step(&space));
                    }
                    Motion::Clip(i) => {
                        let clip = pack.clip(i as usize).expect("the controller plays a clip of this pack");
                        let _ = write!(
                            line,
                            "clip frame {}/{}  (no parameter)",
                            clip.frame_at(current.phase) as usize,
                            clip.frame_count()
                        );
                    }
                }
                let line = next();
                if let (Some(from), Some(progress)) = (c.blending_from(), c.blend_progress()) {
                    let _ = write!(
                        line,
                        "blend {} -> {} {:.0}%  ",
                        pack.motion_name(from.motion),
                        pack.motion_name(current.motion),
                        progress * 100.0
                    );
                }
                if c.bridging() {
                    let _ = write!(line, "seamless edit  ");
                }
                match c.pending() {
                    Some(to) => {
                        let _ = write!(line, "pending {}", pack.motion_name(to));
                        // The wait the controller announced, less the time since.
                        let scheduled = self.events.iter().rev().find_map(|e| match e.event {
                            Event::Scheduled { to: t, wait, .. } if t == to => Some(e.time + wait as f64),
                            _ => None,
                        });
                        if let Some(at) = scheduled {
                            let _ = write!(line, " in {:.2} s", (at - self.clock).max(0.0));
                        }
                    }
                    None if c.blending_from().is_none() && !c.bridging() => {
                        let _ = write!(line, "no transition pending");
                    }
                    None => {}
                }
                let line = next();
                let _ = write!(line, "events:");
                let skip = self.events.len().saturating_sub(HUD_EVENTS);
                for e in self.events.iter().skip(skip) {
                    let _ = write!(line, "  {:.2} ", e.time);
                    describe_event(&pack, &e.event, line);
                }
                used += 4;
            }
        }
        let line = next();
        match live {
            Some(s) => {
                let ms = |d: Duration| d.as_secs_f64() * 1000.0;
                let _ = write!(
                    line,
                    "{:.0} fps  {:.2} ms: sample {:.2} normals {:.2} raster {:.2}",
                    s.fps,
                    ms(s.stages.total()),
                    ms(s.stages.sample),
                    ms(s.stages.normals),
                    ms(s.stages.raster),
                );
            }
            None => {
                let _ = write!(line, "headless frame {frame}   h: controls");
            }
        }
        used += 1;
        if let Some(notice) = &self.notice {
            next().push_str(notice);
            used += 1;
        }
        self.hud_used = used;
    }
}

/// What Up/Down add to a space's first parameter.
fn space_step(space: &surfpack_runtime::SpaceView<'_>) -> f32 {
    space
        .parameter(0)
        .map_or(0.0, |(_, lo, hi)| (hi - lo) / PARAMETER_STEPS)
}

/// A controller event in a few words.
fn describe_event(pack: &Pack<'_>, event: &Event, out: &mut String) {
    let name = |m: Motion| pack.motion_name(m);
    let _ = match *event {
        Event::Scheduled { to, wait, .. } => write!(out, "scheduled {} in {wait:.2} s", name(to)),
        Event::Rejected { to } => write!(out, "no transition to {}", name(to)),
        Event::Started { from, to, .. } => write!(out, "started {} -> {}", name(from), name(to)),
        Event::Finished { to } => write!(out, "finished, {} plays", name(to)),
    };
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

    #[test]
    fn placement_matrix_matches_the_runtime_transform() {
        let root = RootKey {
            translation: [1.0, 0.5, -2.0],
            yaw: 0.7,
        };
        let p = Vec3::new(0.3, 1.0, 0.2);
        assert!((placement_matrix(root).transform_point3(p) - place(root, p)).length() < 1e-5);
    }
}
