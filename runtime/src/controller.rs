//! The motion controller: plays one motion (a clip or a parametric space), follows a smoothed,
//! rate-limited parameter, and moves to other motions through the pack's precomputed
//! transition points, blending over the transition's window while keeping the world root
//! continuous. A transition with a seamless variant (a bridge) also adds the target's offline
//! space-time edit while it lasts, so the target starts in the source's pose. Plain data of
//! bounded size; no allocation; deterministic.

use crate::codec::MAX_SOURCES;
use crate::pack::motion_of;
use crate::root::{self, World};
use crate::{MotionView, Pack, SampleError, Scratch};
use heapless::Deque;
use surfpack_formats::{ArchivedTransition, Motion, RootKey, MAX_MAGNITUDE};

/// Longest step [`Controller::advance`] takes at once, in seconds (after the rate): a stalled
/// caller's huge `dt` plays at most this much.
pub const MAX_STEP_SECONDS: f32 = 3600.0;

/// Capacity of the event queue; the oldest event is dropped when it is full.
pub const EVENT_CAPACITY: usize = 16;

/// Tuning of a [`Controller`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerConfig {
    /// Time constant (seconds) of the exponential smoothing toward the requested parameter.
    pub parameter_smoothing: f32,
    /// Largest change of the parameter per second, in parameter units.
    pub parameter_rate: f32,
    /// Seconds of extra waiting a candidate may cost per unit of transition cost: the
    /// controller picks the reachable transition with the least `wait + cost_weight * cost`.
    pub cost_weight: f32,
}

impl ControllerConfig {
    /// The configuration with every value usable: a non-finite or negative field takes its
    /// default, so no tuning can make the controller produce NaN.
    pub fn sanitized(self) -> ControllerConfig {
        let d = ControllerConfig::default();
        let pick = |v: f32, default: f32| if v.is_finite() && v >= 0.0 { v } else { default };
        ControllerConfig {
            parameter_smoothing: pick(self.parameter_smoothing, d.parameter_smoothing),
            parameter_rate: pick(self.parameter_rate, d.parameter_rate),
            cost_weight: pick(self.cost_weight, d.cost_weight),
        }
    }
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            parameter_smoothing: 0.25,
            parameter_rate: 2.0,
            cost_weight: 0.5,
        }
    }
}

/// What happened inside the controller, for HUDs, logs and tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// A request was accepted: transition `transition` will start in about `wait` seconds.
    Scheduled { to: Motion, transition: u16, wait: f32 },
    /// No transition leads from the current motion to `to` (at the current parameter).
    Rejected { to: Motion },
    /// The blend into `to` began.
    Started { from: Motion, to: Motion, transition: u16 },
    /// The blend finished; `to` plays alone.
    Finished { to: Motion },
}

/// Where one motion is: which motion, phase in its cycle, blend coordinate and world root.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionState {
    pub motion: Motion,
    /// Phase in `[0, 1)` (a clip's phase is time over duration; a held clip stops at 1).
    pub phase: f64,
    /// Blend coordinate in the source grid (spaces only).
    pub u: [f32; 2],
    /// World placement of the motion's root now (`f64`, heading wrapped: precise for weeks).
    pub world: World,
}

/// A transition's bridge being played: seconds since the transition started.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ActiveBridge {
    transition: u16,
    elapsed: f32,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Blend {
    from: MotionState,
    /// The bridge the motion being left was still playing, if any.
    from_bridge: Option<ActiveBridge>,
    /// Progress in `[0, 1]` over the window.
    progress: f32,
    /// Window length in seconds.
    seconds: f32,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending {
    to: Motion,
    /// The chosen transition, or `None` while a blend is still running (chosen after it).
    transition: Option<u16>,
}

/// Frames each predictive source of a transition's target decodes ahead per controller frame
/// while a request waits for the transition point ([`Controller::sample`]).
const PREFETCH_FRAMES: usize = 2;

/// The controller's whole state.
#[derive(Debug, Clone)]
pub struct Controller {
    config: ControllerConfig,
    current: MotionState,
    /// The bridge added to `current`, while it lasts.
    bridge: Option<ActiveBridge>,
    blend: Option<Blend>,
    /// The scratch slot of the current motion's first source: 0 or `MAX_SOURCES / 2`. A
    /// transition gives the new motion the other half ([`Controller::other_slots`]), so the
    /// motion being left keeps the frames it decoded there: moving it would decode each of its
    /// sources again from a key frame, up to `key_interval` frames each, all in the
    /// transition's first frame.
    slots: usize,
    pending: Option<Pending>,
    parameter_target: [f32; 2],
    parameter: [f32; 2],
    rate: f32,
    events: Deque<Event, EVENT_CAPACITY>,
    dropped_events: u32,
}

fn wrap01(x: f64) -> f64 {
    x - libm::floor(x)
}

impl Controller {
    /// Starts playing `motion` at phase 0 with the world root at the origin. A space starts at
    /// the middle of its parameter range.
    pub fn new(pack: &Pack<'_>, motion: Motion, config: ControllerConfig) -> Option<Controller> {
        let parameter = match pack.motion(motion)? {
            MotionView::Space(s) => core::array::from_fn(|a| s.parameter(a).map_or(0.0, |(_, lo, hi)| 0.5 * (lo + hi))),
            MotionView::Clip(_) => [0.0; 2],
        };
        let mut c = Controller {
            config: config.sanitized(),
            current: MotionState {
                motion,
                phase: 0.0,
                u: [0.0; 2],
                world: World::default(),
            },
            bridge: None,
            blend: None,
            slots: 0,
            pending: None,
            parameter_target: parameter,
            parameter,
            rate: 1.0,
            events: Deque::new(),
            dropped_events: 0,
        };
        c.current.u = c.u_for(pack, motion);
        Some(c)
    }

    pub fn current(&self) -> &MotionState {
        &self.current
    }
    /// The motion being left during a blend.
    pub fn blending_from(&self) -> Option<&MotionState> {
        self.blend.as_ref().map(|b| &b.from)
    }
    /// Progress of the active blend in `[0, 1]`.
    pub fn blend_progress(&self) -> Option<f32> {
        self.blend.map(|b| b.progress)
    }
    /// Whether the current motion is still playing the seamless edit of the transition into it.
    pub fn bridging(&self) -> bool {
        self.bridge.is_some()
    }
    /// The motion a request is waiting for, if any.
    pub fn pending(&self) -> Option<Motion> {
        self.pending.map(|p| p.to)
    }
    /// The smoothed parameter value now.
    pub fn parameter(&self) -> [f32; 2] {
        self.parameter
    }
    pub fn parameter_target(&self) -> [f32; 2] {
        self.parameter_target
    }
    /// Events dropped because the queue was full.
    pub fn dropped_events(&self) -> u32 {
        self.dropped_events
    }
    /// Playback speed multiplier (1 = as captured).
    pub fn set_rate(&mut self, rate: f32) {
        self.rate = if rate.is_finite() { rate.clamp(0.0, 1e6) } else { 0.0 };
    }
    pub fn rate(&self) -> f32 {
        self.rate
    }

    /// Requests parameter value `value` (e.g. speed in m/s). The controller moves toward it
    /// smoothly; values outside the space's range are clamped when used. A non-finite request
    /// is ignored; magnitudes are clamped to the pack bounds ([`MAX_MAGNITUDE`]).
    pub fn set_parameter(&mut self, value: [f32; 2]) {
        if value.iter().all(|v| v.is_finite()) {
            self.parameter_target = value.map(|v| v.clamp(-MAX_MAGNITUDE, MAX_MAGNITUDE));
        }
    }

    /// Takes the next event, oldest first.
    pub fn poll_event(&mut self) -> Option<Event> {
        self.events.pop_front()
    }

    fn emit(&mut self, e: Event) {
        if self.events.is_full() {
            self.events.pop_front();
            self.dropped_events += 1;
        }
        let _ = self.events.push_back(e);
    }

    /// Asks to move to `to`. The controller keeps playing until the best reachable transition
    /// point, then blends. A request while a blend runs is remembered and served after it.
    pub fn request(&mut self, pack: &Pack<'_>, to: Motion) {
        if self.blend.is_some() {
            self.pending = Some(Pending { to, transition: None });
            return;
        }
        if to == self.current.motion {
            self.pending = None;
            return;
        }
        match self.choose_transition(pack, to) {
            Some((index, wait)) => {
                self.pending = Some(Pending {
                    to,
                    transition: Some(index),
                });
                self.emit(Event::Scheduled {
                    to,
                    transition: index,
                    wait,
                });
            }
            None => {
                self.pending = None;
                self.emit(Event::Rejected { to });
            }
        }
    }

    /// The reachable transition from the current state to `to` with the least
    /// `wait + cost_weight * cost`, and its wait in seconds.
    fn choose_transition(&self, pack: &Pack<'_>, to: Motion) -> Option<(u16, f32)> {
        let state = &self.current;
        let motion = pack.motion(state.motion)?;
        let duration = motion.cycle_duration(state.u) as f64;
        let looping = motion.loops();
        let mut best: Option<(u16, f32, f32)> = None;
        for i in 0..pack.transition_count() {
            let t = pack.transition(i)?;
            if motion_of(&t.from) != state.motion || motion_of(&t.to) != to {
                continue;
            }
            let inside = (0..2).all(|a| {
                let u = state.u[a];
                u >= t.source_u_min[a].to_native() - 1e-3 && u <= t.source_u_max[a].to_native() + 1e-3
            });
            if matches!(state.motion, Motion::Space(_)) && !inside {
                continue;
            }
            let ahead = t.source_phase.to_native() as f64 - state.phase;
            let ahead = if looping {
                wrap01(ahead)
            } else if ahead >= -1e-9 {
                ahead.max(0.0)
            } else {
                continue; // already passed in a clip that does not come round again
            };
            let wait = (ahead * duration) as f32;
            let score = wait + self.config.cost_weight * t.cost.to_native();
            if best.is_none_or(|(_, _, s)| score < s) {
                best = Some((i as u16, wait, score));
            }
        }
        best.map(|(i, w, _)| (i, w))
    }

    fn u_for(&self, pack: &Pack<'_>, motion: Motion) -> [f32; 2] {
        match motion {
            Motion::Space(i) => pack.space(i as usize).map_or([0.0; 2], |s| s.u_for(self.parameter)),
            Motion::Clip(_) => [0.0; 2],
        }
    }

    /// Moves time on by `dt` seconds: the parameter follows its target, every motion state
    /// steps, then a running blend may finish or, without one, a scheduled transition start.
    pub fn advance(&mut self, pack: &Pack<'_>, dt: f32) {
        let dt = if dt.is_finite() {
            (dt.max(0.0) * self.rate).min(MAX_STEP_SECONDS)
        } else {
            0.0
        };
        self.smooth_parameter(pack, dt);
        let before = self.current.phase;
        self.step_states(pack, dt);
        if self.blend.is_some() {
            self.finish_blend_if_done(pack);
        } else {
            self.start_transition_if_due(pack, before);
        }
    }

    /// Moves the parameter toward its target (exponential smoothing, then a rate limit), keeps
    /// it inside the space's range and updates the blend coordinate it gives.
    fn smooth_parameter(&mut self, pack: &Pack<'_>, dt: f32) {
        let alpha = 1.0 - libm::expf(-dt / self.config.parameter_smoothing.max(1e-6));
        let max_step = self.config.parameter_rate * dt;
        for a in 0..2 {
            let step = (self.parameter_target[a] - self.parameter[a]) * alpha;
            self.parameter[a] += step.clamp(-max_step, max_step);
        }
        if let Some(space) = match self.current.motion {
            Motion::Space(i) => pack.space(i as usize),
            Motion::Clip(_) => None,
        } {
            // Keep the smoothed parameter inside the space's range so it never winds up.
            for a in 0..space.dimensions() {
                if let Some((_, lo, hi)) = space.parameter(a) {
                    self.parameter[a] = self.parameter[a].clamp(lo, hi);
                }
            }
        }
        self.current.u = self.u_for(pack, self.current.motion);
    }

    /// Steps the current motion, the motion being left and their bridges by `dt`, and the blend
    /// on over its window.
    fn step_states(&mut self, pack: &Pack<'_>, dt: f32) {
        step_state(pack, &mut self.current, dt);
        self.bridge = step_bridge(pack, self.bridge, dt);
        if let Some(blend) = &mut self.blend {
            step_state(pack, &mut blend.from, dt);
            blend.from_bridge = step_bridge(pack, blend.from_bridge, dt);
            blend.progress = (blend.progress + dt / blend.seconds).min(1.0);
        }
    }

    /// Ends the blend once its window is over, then serves a request that waited for it.
    fn finish_blend_if_done(&mut self, pack: &Pack<'_>) {
        if self.blend.is_none_or(|b| b.progress < 1.0) {
            return;
        }
        self.blend = None;
        self.emit(Event::Finished {
            to: self.current.motion,
        });
        if let Some(p) = self.pending.take() {
            self.request(pack, p.to);
        }
    }

    /// The pending request's target and the transition chosen for it, once one is.
    fn scheduled(&self) -> Option<(Motion, u16)> {
        let pending = self.pending?;
        Some((pending.to, pending.transition?))
    }

    /// Starts the scheduled transition when the phase has just passed its source point
    /// (`before` is the phase before this step), or when a held clip waits at its end for a
    /// point there.
    fn start_transition_if_due(&mut self, pack: &Pack<'_>, before: f64) {
        let Some((to, index)) = self.scheduled() else {
            return;
        };
        let Some(t) = pack.transition(index as usize) else {
            self.pending = None;
            return;
        };
        let target = t.source_phase.to_native() as f64;
        let after = self.current.phase;
        let reached = if after >= before {
            before <= target && target <= after
        } else {
            target >= before || target <= after
        };
        let loops = pack.motion(self.current.motion).is_some_and(|m| m.loops());
        let held_at_end = !loops && after >= 1.0 && target >= 1.0 - 1e-6;
        if reached || held_at_end {
            self.start_transition(pack, index, t, to);
        }
    }

    /// Leaves the current motion through transition `index` into `to`: the target starts at
    /// the transition's phase and blend coordinate with its root turned to line up with the
    /// source's, and the blend over the transition's window begins (paper section V-B).
    fn start_transition(&mut self, pack: &Pack<'_>, index: u16, t: &ArchivedTransition, to: Motion) {
        let from = self.current;
        let (next, parameter) = entry(pack, t, to, from.world);
        if let Some(parameter) = parameter {
            self.parameter = parameter;
            self.parameter_target = parameter;
        }
        let fps = pack.motion(to).map_or(30.0, |m| m.fps());
        self.current = next;
        self.slots = self.other_slots();
        self.blend = Some(Blend {
            from,
            from_bridge: self.bridge.take(),
            progress: 0.0,
            seconds: t.window.to_native() as f32 / fps,
        });
        self.bridge = t.bridge.is_some().then_some(ActiveBridge {
            transition: index,
            elapsed: 0.0,
        });
        self.pending = None;
        self.emit(Event::Started {
            from: from.motion,
            to,
            transition: index,
        });
    }

    /// The world placement of the character's root now (blended during a transition), in
    /// `f32`: loses precision far from the world's origin; see [`Controller::world`].
    pub fn world_root(&self) -> RootKey {
        self.world().to_root_key()
    }

    /// Moves the character by `offset` in the world (e.g. to its starting place in a scene),
    /// keeping its motion, phase and any blend. A non-finite offset, or one that would take it
    /// beyond `1e12` units of the world's origin, is ignored.
    pub fn translate(&mut self, offset: [f64; 3]) {
        let moved = |w: World| World {
            translation: core::array::from_fn(|i| w.translation[i] + offset[i]),
            yaw: w.yaw,
        };
        let far = |w: World| w.translation.iter().any(|t| !t.is_finite() || t.abs() > 1e12);
        if far(moved(self.current.world)) || self.blend.is_some_and(|b| far(moved(b.from.world))) {
            return;
        }
        self.current.world = moved(self.current.world);
        if let Some(b) = self.blend.as_mut() {
            b.from.world = moved(b.from.world);
        }
    }

    /// The world placement of the character's root now, in `f64` (precise after weeks of
    /// walking). A camera that follows the character rebases its origin near it and samples
    /// with [`Controller::sample_relative_to`].
    pub fn world(&self) -> World {
        match self.blend {
            Some(b) => World::lerp(b.from.world, self.current.world, b.progress),
            None => self.current.world,
        }
    }

    /// The half of the scratch's slots the current motion does not use: the motion being left
    /// samples there during a blend, and a requested transition's target decodes ahead there.
    fn other_slots(&self) -> usize {
        MAX_SOURCES / 2 - self.slots
    }

    /// Decodes ahead, while a request waits for its transition point (no blend running), a
    /// few of the frames the transition's target starts on ([`PREFETCH_FRAMES`] per source and
    /// frame), into the slots the target will sample from ([`Controller::other_slots`]). They
    /// decode from a key frame, up to `key_interval` frames, which would otherwise all fall in
    /// the transition's first frame. A failed read here fails again, and is reported, when the
    /// target samples. Not with a scratch of fewer slots than [`MAX_SOURCES`], where the
    /// target's slots would be the current motion's.
    fn decode_ahead(&self, pack: &Pack<'_>, decode: &mut Scratch<'_>, scratch: &mut [[f32; 3]]) {
        let Some((to, index)) = self.scheduled() else {
            return;
        };
        let Some(t) = pack
            .transition(index as usize)
            .filter(|_| decode.slots() >= MAX_SOURCES)
        else {
            return;
        };
        let (target, _) = entry(pack, t, to, self.current.world);
        let mut ahead = decode.starting_at_slot(self.other_slots());
        let _ = sample_state(pack, &target, &mut ahead.prefetching(PREFETCH_FRAMES), scratch);
    }

    /// Writes the current frame in world space (root motion applied) into `out`, using
    /// `scratch` (same length) for the motion being left during a blend. Coded clips decode
    /// through `decode` ([`Pack::scratch_len`] words: the current motion's sources use slots
    /// 0-3 or 4-7, the motion being left, or a requested transition's target decoding ahead,
    /// the other four). `f32` world coordinates: far from the world's origin use
    /// [`Controller::sample_relative_to`].
    pub fn sample(
        &self,
        pack: &Pack<'_>,
        out: &mut [[f32; 3]],
        scratch: &mut [[f32; 3]],
        decode: &mut Scratch<'_>,
    ) -> Result<(), SampleError> {
        self.sample_relative_to([0.0; 3], pack, out, scratch, decode)
    }

    /// [`Controller::sample`] with positions relative to `origin` (a world point near the
    /// character, e.g. the camera's rebased origin): precise wherever the character is.
    pub fn sample_relative_to(
        &self,
        origin: [f64; 3],
        pack: &Pack<'_>,
        out: &mut [[f32; 3]],
        scratch: &mut [[f32; 3]],
        decode: &mut Scratch<'_>,
    ) -> Result<(), SampleError> {
        let n = pack.vertex_count();
        for buffer in [out.len(), scratch.len()] {
            if buffer != n {
                return Err(SampleError::WrongBufferLength {
                    found: buffer,
                    expected: n,
                });
            }
        }
        sample_state(pack, &self.current, &mut decode.starting_at_slot(self.slots), out)?;
        add_bridge(pack, self.bridge, decode, out)?;
        to_world(self.current.world.relative_to(origin), out);
        let Some(b) = self.blend else {
            self.decode_ahead(pack, decode, scratch);
            return Ok(());
        };
        sample_state(pack, &b.from, &mut decode.starting_at_slot(self.other_slots()), scratch)?;
        add_bridge(pack, b.from_bridge, decode, scratch)?;
        to_world(b.from.world.relative_to(origin), scratch);
        let a = b.progress;
        for (o, s) in out.iter_mut().zip(scratch.iter()) {
            for k in 0..3 {
                o[k] = s[k] + (o[k] - s[k]) * a;
            }
        }
        Ok(())
    }
}

fn to_world(world: RootKey, points: &mut [[f32; 3]]) {
    // `root::transform_point` per point, with the heading's sine and cosine computed once (same
    // operations in the same order, so the same bits).
    let (s, c) = libm::sincosf(world.yaw);
    let t = world.translation;
    for p in points.iter_mut() {
        let v = *p;
        *p = [c * v[0] + s * v[2] + t[0], v[1] + t[1], -s * v[0] + c * v[2] + t[2]];
    }
}

/// The parameter value at blend coordinate `u` of a space: the inverse of its inverse map,
/// found by bisection per axis on the monotone map (a handful of lookups).
/// Where transition `t` into `to` starts its target, after the source's placement `world`: at
/// the transition's phase and blend coordinate, its root turned to line up with the source's.
/// For a space, the blend coordinate is the one the parameter giving the transition's gives
/// back, and that parameter comes too: the controller takes the space over at it, so the target
/// does not drift from the pose the transition was made for.
fn entry(pack: &Pack<'_>, t: &ArchivedTransition, to: Motion, world: World) -> (MotionState, Option<[f32; 2]>) {
    let mut state = MotionState {
        motion: to,
        phase: t.target_phase.to_native() as f64,
        u: [t.target_u[0].to_native(), t.target_u[1].to_native()],
        world: world.then(RootKey {
            translation: [0.0; 3],
            yaw: t.align_yaw.to_native(),
        }),
    };
    let Motion::Space(i) = to else {
        return (state, None);
    };
    let space = pack.space(i as usize);
    let parameter = space.as_ref().map(|space| parameter_at(space, state.u));
    if let (Some(space), Some(p)) = (space, parameter) {
        state.u = space.u_for(p);
    }
    (state, parameter)
}

fn parameter_at(space: &crate::SpaceView<'_>, u: [f32; 2]) -> [f32; 2] {
    let mut p = [0.0f32; 2];
    for a in 0..space.dimensions() {
        let Some((_, lo, hi)) = space.parameter(a) else {
            continue;
        };
        let (mut l, mut h) = (lo, hi);
        for _ in 0..24 {
            let mid = 0.5 * (l + h);
            let mut probe = p;
            probe[a] = mid;
            if space.u_for(probe)[a] < u[a] {
                l = mid;
            } else {
                h = mid;
            }
        }
        p[a] = 0.5 * (l + h);
    }
    p
}

/// Advances one motion state by `dt` seconds: phase, and the world root by the local root's
/// movement over that phase interval (across the cycle seam for looping motions).
fn step_state(pack: &Pack<'_>, s: &mut MotionState, dt: f32) {
    let Some(motion) = pack.motion(s.motion) else {
        return;
    };
    let root_at = |phase: f64| motion.root_at(s.u, phase);
    let mut world = s.world;
    let duration = motion.cycle_duration(s.u) as f64;
    let from = s.phase;
    // A huge dt (a stalled caller) plays at most a few cycles rather than looping for long.
    let to = from + (dt as f64 / duration).min(8.0);
    if !motion.loops() {
        let b = to.min(1.0);
        let d = root::relative(root_at(from), root_at(b));
        s.phase = b;
        s.world = world.then(d);
        return;
    }
    let (mut a, b) = (from, to);
    // Whole cycles and the seam: root at 1 continues from root at 0. Each piece goes straight
    // into the f64 world placement, so long steps lose nothing either.
    while libm::floor(a) < libm::floor(b) {
        world = world.then(root::relative(root_at(wrap01(a)), root_at(1.0)));
        a = libm::floor(a) + 1.0;
    }
    world = world.then(root::relative(root_at(wrap01(a)), root_at(b - libm::floor(b))));
    s.phase = wrap01(to);
    s.world = world;
}

/// Moves a bridge on by `dt` seconds; `None` once its displacements have faded out.
fn step_bridge(pack: &Pack<'_>, bridge: Option<ActiveBridge>, dt: f32) -> Option<ActiveBridge> {
    let mut b = bridge?;
    let data = pack.transition(b.transition as usize)?.bridge.as_ref()?;
    b.elapsed += dt;
    (b.elapsed * data.fps.to_native() < data.frame_count.to_native() as f32).then_some(b)
}

/// Adds a bridge's displacement at its current time to root-relative positions `out`,
/// interpolating linearly between its frames (and into zero after the last). Its weights and
/// its basis's modes decode into `decode` on first use (the basis into one of two bridge slots).
fn add_bridge(
    pack: &Pack<'_>,
    bridge: Option<ActiveBridge>,
    decode: &mut Scratch<'_>,
    out: &mut [[f32; 3]],
) -> Result<(), SampleError> {
    let Some(b) = bridge else { return Ok(()) };
    let index = b.transition as usize;
    let Some(data) = pack.transition(index).and_then(|t| t.bridge.as_ref()) else {
        return Ok(());
    };
    let Some((basis, first)) = crate::codec::block_weights(pack, crate::codec::Block::Bridge(index)) else {
        return Ok(());
    };
    let frames = data.frame_count.to_native() as usize;
    let x = (b.elapsed * data.fps.to_native()).max(0.0);
    let i0 = x as usize;
    let t = x - i0 as f32;
    let d = decode.displacements(pack, basis)?;
    let mut coefficients = [0.0f32; surfpack_formats::coding::MAX_MODES as usize];
    let coefficients = &mut coefficients[..d.rank()];
    for (k, w) in [(i0, 1.0 - t), (i0 + 1, t)] {
        if k < frames && w != 0.0 {
            d.accumulate(first, k, w, coefficients);
        }
    }
    d.add(coefficients, out);
    Ok(())
}

/// Root-relative positions of one motion state.
fn sample_state(
    pack: &Pack<'_>,
    s: &MotionState,
    decode: &mut Scratch<'_>,
    out: &mut [[f32; 3]],
) -> Result<(), SampleError> {
    let motion = pack.motion(s.motion).ok_or(SampleError::NoSuchClip {
        clip: match s.motion {
            Motion::Clip(i) | Motion::Space(i) => i as usize,
        },
    })?;
    motion.sample(s.u, s.phase, decode, out)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn to_world_matches_transform_point_bit_for_bit() {
        let world = surfpack_formats::RootKey {
            translation: [1.5, -0.25, 3.0],
            yaw: 0.7,
        };
        let points: [[f32; 3]; 3] = [[0.3, 1.0, -2.0], [-1.0, 0.0, 0.5], [1e-3, 2.0, 7.0]];
        let mut moved = points;
        super::to_world(world, &mut moved);
        for (m, p) in moved.iter().zip(&points) {
            assert_eq!(
                m.map(f32::to_bits),
                super::root::transform_point(world, *p).map(f32::to_bits)
            );
        }
    }
}
