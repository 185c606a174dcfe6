//! Procedural motions of the performer: a gait whose speed is a parameter (walk to run), a jump
//! whose height is a parameter, and an idle. Each is a pure function of time, so a capture at any
//! frame rate samples the same motion, and looping motions are exactly periodic.
//!
//! The gait plants each foot on the ground for its stance (the foot moves back under the body at
//! exactly the root speed, so nothing slides) and swings it forward in an arc; two-bone IK places
//! the knees. The root moves at exactly the requested speed along +Z.

use super::skeleton::*;
use glam::{DQuat, DVec3};
use std::f64::consts::{PI, TAU};

/// Gravity used by the jump, m/s^2.
pub const GRAVITY: f64 = 9.81;

/// A motion of the performer.
#[derive(Debug, Clone, PartialEq)]
pub enum Motion {
    /// Walking (about 1 to 1.8 m/s) through running (about 2.5 to 4 m/s) along +Z; speeds in
    /// between blend the two styles continuously. One cycle is two steps; it loops.
    Gait { speed: f64 },
    /// A standing vertical jump; `height` is how far the hips rise above standing at the apex.
    Jump { height: f64 },
    /// Standing: breathing, weight shifts, looking around. Loops every [`IDLE_PERIOD`] seconds.
    Idle,
}

/// Length of the idle loop, seconds.
pub const IDLE_PERIOD: f64 = 4.0;

/// The performer at one instant: its world pose and its root on the ground plane.
pub use crate::rig::skeleton::MotionSample;

impl Motion {
    /// Whether the motion loops.
    pub fn looping(&self) -> bool {
        !matches!(self, Motion::Jump { .. })
    }

    /// Number of frames of one capture at `fps`: one gait cycle or idle loop (the last frame flows
    /// into the first), or the whole jump including its last frame.
    pub fn frame_count(&self, skeleton: &Skeleton, fps: f64) -> usize {
        match *self {
            Motion::Gait { speed } => GaitStyle::new(skeleton, speed, fps).frames,
            Motion::Jump { height } => (JumpPlan::new(skeleton, height).duration * fps).ceil() as usize + 1,
            Motion::Idle => (IDLE_PERIOD * fps).round() as usize,
        }
    }

    /// The performer at time `t` (seconds) of a capture at `fps` (the gait's cycle length is
    /// rounded to whole frames, so `fps` fixes it exactly). Times outside a jump hold its ends;
    /// looping motions continue (the gait keeps travelling).
    pub fn sample(&self, skeleton: &Skeleton, fps: f64, t: f64) -> MotionSample {
        match *self {
            Motion::Gait { speed } => gait(skeleton, &GaitStyle::new(skeleton, speed, fps), t),
            Motion::Jump { height } => jump(skeleton, &JumpPlan::new(skeleton, height), t),
            Motion::Idle => idle(skeleton, t),
        }
    }
}

/// Gait parameters derived from the speed.
#[derive(Debug, Clone, PartialEq)]
pub struct GaitStyle {
    pub speed: f64,
    /// 0 = walking, 1 = running.
    pub runness: f64,
    /// Cycle length in frames, and in seconds.
    pub frames: usize,
    pub period: f64,
    /// Fraction of the cycle each foot is on the ground.
    pub duty: f64,
    /// How far a planted foot travels back relative to the hips during its stance.
    pub stance_length: f64,
    swing_height: f64,
    foot_spacing: f64,
    arm_swing: f64,
    elbow: f64,
    lean: f64,
    pelvis_yaw: f64,
    leg_length: f64,
    ankle_height: f64,
}

impl GaitStyle {
    pub fn new(skeleton: &Skeleton, speed: f64, fps: f64) -> GaitStyle {
        let speed = speed.max(0.05);
        let runness = smoothstep(1.9, 2.6, speed);
        let frequency = lerp(0.78 + 0.16 * speed, 1.25 + 0.08 * speed, runness);
        let frames = ((fps / frequency).round() as usize).max(4);
        let period = frames as f64 / fps;
        let duty = lerp(
            0.6 - 0.03 * (speed - 1.0).clamp(0.0, 1.0),
            0.38 - 0.04 * (speed - 2.5).clamp(0.0, 1.5),
            runness,
        );
        let j = &skeleton.joints;
        let leg_length =
            j[UPPER_LEG_L].rest.distance(j[LOWER_LEG_L].rest) + j[LOWER_LEG_L].rest.distance(j[FOOT_L].rest);
        GaitStyle {
            speed,
            runness,
            frames,
            period,
            duty,
            stance_length: speed * duty * period,
            swing_height: lerp(0.06 + 0.02 * speed, 0.12 + 0.03 * (speed - 2.5).max(0.0), runness),
            foot_spacing: lerp(0.095, 0.07, runness),
            arm_swing: lerp(12.0 + 8.0 * speed, 30.0 + 5.0 * speed, runness).to_radians(),
            elbow: lerp(15.0, 70.0, runness).to_radians(),
            lean: lerp(2.0 + speed, 8.0 + 1.5 * speed, runness).to_radians(),
            pelvis_yaw: lerp(5.0 + 2.0 * speed, 8.0, runness).to_radians(),
            leg_length,
            ankle_height: j[FOOT_L].rest.y,
        }
    }
}

/// Foot geometry in the rest pose: from the ankle to the ball of the foot (the toes joint).
const ANKLE_TO_BALL: (f64, f64) = (-0.05, 0.14); // (dy, dz)
const BALL_HEIGHT: f64 = 0.03;

/// Where the ankle is, relative to the root, and the foot's pitch (positive: toes down), at the
/// foot's own phase (0 = heel strike).
fn foot_target(style: &GaitStyle, phase: f64) -> (DVec3, f64) {
    let s = style.stance_length;
    let phase = phase.rem_euclid(1.0);
    let strike = lerp(0.42, 0.45, style.runness) * s;
    let heel_off = lerp(0.55, 0.3, style.runness);
    let max_pitch = lerp(40.0f64, 30.0, style.runness).to_radians();
    // Stance: the foot is planted, so it moves back under the body at the root speed; after heel
    // off it rolls over the ball of the foot, which stays planted.
    let stance = |u: f64| {
        let flat_z = strike - s * u;
        let pitch = max_pitch * smoothstep(heel_off, 1.0, u);
        let (dy, dz) = ANKLE_TO_BALL;
        let ball = DVec3::new(0.0, BALL_HEIGHT, flat_z + dz);
        let (sin, cos) = pitch.sin_cos();
        let ankle = ball - DVec3::new(0.0, dy * cos - dz * sin, dy * sin + dz * cos);
        (ankle, pitch)
    };
    if phase < style.duty {
        stance(phase / style.duty)
    } else {
        // Swing: from toe-off to the next strike in an eased arc; running lifts the heel early.
        let u = (phase - style.duty) / (1.0 - style.duty);
        let (from, from_pitch) = stance(1.0);
        let to = DVec3::new(0.0, style.ankle_height, strike);
        let lift = style.swing_height * (PI * u.powf(lerp(1.0, 0.6, style.runness))).sin();
        let z = lerp(from.z, to.z, smoothstep(0.0, 1.0, u));
        let y = lerp(from.y, to.y, smoothstep(0.0, 0.6, u)) + lift;
        let pitch = from_pitch * (1.0 - smoothstep(0.0, 0.5, u)) - 0.25 * (PI * smoothstep(0.5, 1.0, u)).sin();
        (DVec3::new(0.0, y, z), pitch)
    }
}

fn gait(skeleton: &Skeleton, style: &GaitStyle, t: f64) -> MotionSample {
    let phase = (t / style.period).rem_euclid(1.0);
    let feet = [foot_target(style, phase), foot_target(style, phase + 0.5)];
    let reach = 0.985 * style.leg_length;
    let hip_drop = skeleton.joints[HIPS].rest.y - skeleton.joints[UPPER_LEG_L].rest.y;
    // Walking: inverted pendulum over the stance feet (as high as every planted foot allows).
    let mut walk_height = f64::INFINITY;
    for (k, (foot, _)) in feet.iter().enumerate() {
        let p = (phase + 0.5 * k as f64).rem_euclid(1.0);
        if p < style.duty {
            let dz = foot.z;
            walk_height = walk_height.min(foot.y + (reach * reach - dz * dz).max(0.0).sqrt());
        }
    }
    if !walk_height.is_finite() {
        walk_height = style.ankle_height + reach;
    }
    // Running: lowest at mid-stance, highest in flight.
    let strike = 0.45 * style.stance_length;
    let run_base = style.ankle_height + (reach * reach - strike * strike).max(0.0).sqrt() - 0.025;
    let run_height = run_base + 0.025 * (TAU * 2.0 * (phase - style.duty * 0.5 - 0.25)).cos();
    let hip_joint_height = lerp(walk_height - 0.012, run_height, style.runness);
    let sway = lerp(0.022, 0.008, style.runness) * (TAU * phase - 0.6).sin();
    let root = DVec3::new(0.0, 0.0, style.speed * t);
    let hips_position = root + DVec3::new(sway, hip_joint_height + hip_drop, 0.0);
    let yaw = -style.pelvis_yaw * (TAU * phase).cos();
    let roll = lerp(3.0, 1.5, style.runness).to_radians() * (TAU * phase).sin();
    let hips_rotation =
        DQuat::from_rotation_y(yaw) * DQuat::from_rotation_z(roll) * DQuat::from_rotation_x(style.lean * 0.4);
    let mut pose = PoseBuilder::new(skeleton, hips_position, hips_rotation);
    let lean_rest = style.lean * 0.6;
    let breath = 0.01 * (TAU * phase * 2.0).sin();
    pose.local(
        SPINE,
        DQuat::from_rotation_y(-yaw * 0.6) * DQuat::from_rotation_x(lean_rest * 0.5),
    );
    pose.local(
        CHEST,
        DQuat::from_rotation_y(-yaw * 0.9)
            * DQuat::from_rotation_x(lean_rest * 0.5 + breath)
            * DQuat::from_rotation_z(-roll * 0.8),
    );
    pose.local(
        NECK,
        DQuat::from_rotation_y(yaw * 0.3) * DQuat::from_rotation_x(-style.lean * 0.5),
    );
    pose.local(
        HEAD,
        DQuat::from_rotation_y(yaw * 0.2) * DQuat::from_rotation_x(-style.lean * 0.4),
    );
    for (side, sign) in [(0usize, 1.0f64), (1, -1.0)] {
        // The left arm swings forward with the right leg (phase 0.5).
        let swing = -sign * style.arm_swing * (TAU * phase).cos();
        let bend = style.elbow + 0.25 * style.elbow.max(0.25) * (0.5 + 0.5 * swing.sin());
        arm(&mut pose, side, sign, 9.0f64.to_radians(), swing, bend);
        let (foot, pitch) = feet[side];
        let ankle = root + DVec3::new(sign * style.foot_spacing, foot.y, foot.z);
        leg(&mut pose, side, ankle, pitch, 0.0);
    }
    MotionSample {
        pose: pose.finish(),
        root_translation: root,
        root_yaw: 0.0,
    }
}

/// Timeline of a jump, derived from its height.
#[derive(Debug, Clone, PartialEq)]
pub struct JumpPlan {
    pub height: f64,
    pub duration: f64,
    stand_hips: f64,
    crouch_depth: f64,
    takeoff_hips: f64,
    /// Upward speed at takeoff.
    launch_speed: f64,
    // Phase start times.
    crouch_start: f64,
    push_start: f64,
    takeoff: f64,
    touchdown: f64,
    absorbed: f64,
    recovered: f64,
    leg_length: f64,
    ankle_height: f64,
}

impl JumpPlan {
    pub fn new(skeleton: &Skeleton, height: f64) -> JumpPlan {
        let j = &skeleton.joints;
        let leg_length =
            j[UPPER_LEG_L].rest.distance(j[LOWER_LEG_L].rest) + j[LOWER_LEG_L].rest.distance(j[FOOT_L].rest);
        let hip_drop = j[HIPS].rest.y - j[UPPER_LEG_L].rest.y;
        let ankle_height = j[FOOT_L].rest.y;
        let stand_hips = j[HIPS].rest.y - 0.008;
        // At takeoff the legs are straight and the heels up.
        let takeoff_hips = ankle_height + 0.06 + 0.985 * leg_length + hip_drop;
        let rise = (height - (takeoff_hips - stand_hips)).max(0.01);
        let launch_speed = (2.0 * GRAVITY * rise).sqrt();
        let crouch_depth = 0.16 + 0.15 * height.min(1.0);
        let push = 2.0 * (crouch_depth + takeoff_hips - stand_hips) / launch_speed;
        let flight = 2.0 * launch_speed / GRAVITY;
        let landing_depth = 0.1 + 0.1 * height.min(1.0);
        let absorb = 2.0 * (landing_depth + takeoff_hips - stand_hips) / launch_speed;
        let crouch_start = 0.4;
        let push_start = crouch_start + 0.45;
        let takeoff = push_start + push;
        let touchdown = takeoff + flight;
        let absorbed = touchdown + absorb;
        let recovered = absorbed + 0.55;
        JumpPlan {
            height: (takeoff_hips - stand_hips) + rise,
            duration: recovered + 0.5,
            stand_hips,
            crouch_depth,
            takeoff_hips,
            launch_speed,
            crouch_start,
            push_start,
            takeoff,
            touchdown,
            absorbed,
            recovered,
            leg_length,
            ankle_height,
        }
    }

    /// Height of the hips at time `t`, and how far the heels are raised.
    fn hips_height(&self, t: f64) -> (f64, f64) {
        let crouched = self.stand_hips - self.crouch_depth;
        let to_takeoff = self.takeoff_hips - crouched;
        if t < self.crouch_start {
            (self.stand_hips, 0.0)
        } else if t < self.push_start {
            let u = smoothstep(self.crouch_start, self.push_start, t);
            (lerp(self.stand_hips, crouched, u), 0.0)
        } else if t < self.takeoff {
            // Constant upward acceleration from rest to the launch speed.
            let tau = t - self.push_start;
            let a = self.launch_speed / (self.takeoff - self.push_start);
            let y = crouched + 0.5 * a * tau * tau;
            (y, 0.06 * smoothstep(crouched + 0.6 * to_takeoff, self.takeoff_hips, y))
        } else if t < self.touchdown {
            let tau = t - self.takeoff;
            (
                self.takeoff_hips + self.launch_speed * tau - 0.5 * GRAVITY * tau * tau,
                0.06,
            )
        } else if t < self.absorbed {
            // Constant deceleration from the landing speed to rest.
            let d = self.absorbed - self.touchdown;
            let tau = t - self.touchdown;
            let a = self.launch_speed / d;
            let y = self.takeoff_hips - self.launch_speed * tau + 0.5 * a * tau * tau;
            (y, 0.06 * (1.0 - smoothstep(0.0, 0.4 * d, tau)))
        } else if t < self.recovered {
            let low = self.takeoff_hips - 0.5 * self.launch_speed * (self.absorbed - self.touchdown);
            (
                lerp(low, self.stand_hips, smoothstep(self.absorbed, self.recovered, t)),
                0.0,
            )
        } else {
            (self.stand_hips, 0.0)
        }
    }
}

fn jump(skeleton: &Skeleton, plan: &JumpPlan, t: f64) -> MotionSample {
    let t = t.clamp(0.0, plan.duration);
    let (hips_y, heel) = plan.hips_height(t);
    let hips_position = DVec3::new(0.0, hips_y, 0.0);
    // The body folds forward in the crouch and on landing.
    let crouch = ((plan.stand_hips - hips_y) / plan.crouch_depth).max(0.0);
    let lean = (25.0f64.to_radians()) * crouch;
    let hips_rotation = DQuat::from_rotation_x(lean);
    let mut pose = PoseBuilder::new(skeleton, hips_position, hips_rotation);
    pose.local(SPINE, DQuat::from_rotation_x(lean * 0.3));
    pose.local(CHEST, DQuat::from_rotation_x(lean * 0.2));
    pose.local(NECK, DQuat::from_rotation_x(-lean * 0.6));
    pose.local(HEAD, DQuat::from_rotation_x(-lean * 0.4));
    // Arms: back in the crouch, up through the push and flight, down on landing.
    let swing = if t < plan.push_start {
        -50.0 * smoothstep(plan.crouch_start, plan.push_start, t)
    } else if t < plan.touchdown {
        lerp(-50.0, 150.0, smoothstep(plan.push_start, plan.takeoff + 0.1, t))
            - 110.0 * smoothstep(plan.takeoff + 0.1, plan.touchdown, t)
    } else {
        40.0 * (1.0 - smoothstep(plan.touchdown, plan.recovered, t))
    }
    .to_radians();
    for (side, sign) in [(0usize, 1.0f64), (1, -1.0)] {
        arm(&mut pose, side, sign, 12.0f64.to_radians(), swing, 20.0f64.to_radians());
        let hip = pose.position(if side == 0 { UPPER_LEG_L } else { UPPER_LEG_R });
        let planted = plan.ankle_height + heel;
        // In the air the feet hang under the hips, tucked up a little at the apex.
        let flight = if t > plan.takeoff && t < plan.touchdown {
            (PI * (t - plan.takeoff) / (plan.touchdown - plan.takeoff)).sin()
        } else {
            0.0
        };
        let hanging = hip.y - 0.985 * plan.leg_length + 0.15 * flight;
        let ankle = DVec3::new(sign * 0.1, planted.max(hanging), -0.02);
        let pitch = (heel / 0.15).atan() + 0.3 * flight;
        leg(&mut pose, side, ankle, pitch, 0.0);
    }
    MotionSample {
        pose: pose.finish(),
        root_translation: DVec3::ZERO,
        root_yaw: 0.0,
    }
}

fn idle(skeleton: &Skeleton, t: f64) -> MotionSample {
    let w = TAU * t / IDLE_PERIOD;
    let sway = 0.03 * w.sin();
    let hips_position = DVec3::new(
        sway,
        skeleton.joints[HIPS].rest.y - 0.012 - 0.006 * (2.0 * w).cos().max(-0.2),
        0.0,
    );
    let roll = -(2.5f64.to_radians()) * w.sin();
    let hips_rotation = DQuat::from_rotation_z(roll) * DQuat::from_rotation_y(0.05 * (w + 0.5).sin());
    let mut pose = PoseBuilder::new(skeleton, hips_position, hips_rotation);
    let breath = 0.025 * (w).sin(); // one breath per loop
    pose.local(SPINE, DQuat::from_rotation_z(-roll * 0.6));
    pose.local(
        CHEST,
        DQuat::from_rotation_x(-breath) * DQuat::from_rotation_z(-roll * 0.5),
    );
    pose.local(NECK, DQuat::IDENTITY);
    pose.local(
        HEAD,
        DQuat::from_rotation_y(0.35 * (w - 1.0).sin()) * DQuat::from_rotation_x(0.08 * (2.0 * w).sin()),
    );
    for (side, sign) in [(0usize, 1.0f64), (1, -1.0)] {
        let swing = 0.06 * (w + sign).sin();
        arm(
            &mut pose,
            side,
            sign,
            8.0f64.to_radians() + 0.03 * sign * w.sin(),
            swing,
            0.25 + 0.05 * w.cos(),
        );
        let ankle = DVec3::new(sign * 0.11, skeleton.joints[FOOT_L].rest.y, -0.02);
        leg(&mut pose, side, ankle, 0.0, 0.0);
    }
    MotionSample {
        pose: pose.finish(),
        root_translation: DVec3::ZERO,
        root_yaw: 0.0,
    }
}

/// Poses the arm of `side` (0 left, 1 right; `sign` +1 left, -1 right): `abduction` out from the
/// body, `swing` forward in the sagittal plane (radians), elbow bent by `bend`.
fn arm(pose: &mut PoseBuilder, side: usize, sign: f64, abduction: f64, swing: f64, bend: f64) {
    let (shoulder, upper, lower, hand) = if side == 0 {
        (SHOULDER_L, UPPER_ARM_L, LOWER_ARM_L, HAND_L)
    } else {
        (SHOULDER_R, UPPER_ARM_R, LOWER_ARM_R, HAND_R)
    };
    pose.local(shoulder, DQuat::IDENTITY);
    let body = pose.rotation(CHEST);
    let hang = DVec3::new(sign * abduction.sin(), -abduction.cos(), 0.0);
    let dir = body * (DQuat::from_rotation_x(-swing) * hang);
    pose.aim(upper, dir);
    let forward = body * DVec3::Z;
    let side_axis = dir.cross(forward).normalize_or(DVec3::X);
    let fore = DQuat::from_axis_angle(side_axis, -bend) * dir;
    pose.aim(lower, fore);
    pose.local(hand, DQuat::IDENTITY);
}

/// Poses the leg of `side` so that its ankle reaches `ankle` (two-bone IK, knee forward), the
/// foot turned to `foot_yaw` about +Y and pitched by `pitch` (positive: toes down), toes level.
fn leg(pose: &mut PoseBuilder, side: usize, ankle: DVec3, pitch: f64, foot_yaw: f64) {
    let (upper, lower, foot, toes) = if side == 0 {
        (UPPER_LEG_L, LOWER_LEG_L, FOOT_L, TOES_L)
    } else {
        (UPPER_LEG_R, LOWER_LEG_R, FOOT_R, TOES_R)
    };
    let hip = pose.position(upper);
    let sk = pose.skeleton;
    let l1 = sk.joints[upper].rest.distance(sk.joints[lower].rest);
    let l2 = sk.joints[lower].rest.distance(sk.joints[foot].rest);
    let to_ankle = ankle - hip;
    let d = to_ankle.length().clamp((l1 - l2).abs() + 1e-4, (l1 + l2) * 0.9999);
    let dir = to_ankle.normalize();
    let heading = pose.rotation(HIPS) * DVec3::Z;
    let pole = (heading - dir * heading.dot(dir)).normalize_or(DVec3::Z);
    let cos_a = ((l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d)).clamp(-1.0, 1.0);
    let knee = hip + (dir * cos_a + pole * (1.0 - cos_a * cos_a).sqrt()) * l1;
    pose.aim(upper, knee - hip);
    pose.aim(lower, hip + dir * d - knee);
    // Foot: planted feet keep their heading whatever the pelvis does.
    pose.global(foot, DQuat::from_rotation_y(foot_yaw) * DQuat::from_rotation_x(pitch));
    pose.local(toes, DQuat::from_rotation_x(-pitch.max(0.0)));
}

/// The rotation about +Y that turns +Z to the horizontal part of `rotation * Z`.
pub fn heading_rotation(rotation: DQuat) -> DQuat {
    let f = rotation * DVec3::Z;
    DQuat::from_rotation_y(f.x.atan2(f.z))
}

/// Builds a world pose joint by joint (parents first): each joint's position follows from its
/// parent, its rotation is set locally, globally, or by aiming its bone.
struct PoseBuilder<'a> {
    skeleton: &'a Skeleton,
    rotations: Vec<Option<DQuat>>,
    positions: Vec<DVec3>,
}

impl<'a> PoseBuilder<'a> {
    fn new(skeleton: &'a Skeleton, hips_position: DVec3, hips_rotation: DQuat) -> Self {
        let mut rotations = vec![None; skeleton.len()];
        rotations[HIPS] = Some(hips_rotation.normalize());
        let mut positions = vec![DVec3::ZERO; skeleton.len()];
        positions[HIPS] = hips_position;
        PoseBuilder {
            skeleton,
            rotations,
            positions,
        }
    }

    fn parent(&self, joint: usize) -> usize {
        self.skeleton.joints[joint]
            .parent
            .expect("only the hips have no parent")
    }

    /// Rotation of a joint already set (or its parent's, if not yet set).
    fn rotation(&self, joint: usize) -> DQuat {
        match self.rotations[joint] {
            Some(r) => r,
            None => self.rotation(self.parent(joint)),
        }
    }

    /// World position of a joint; its parent's rotation must be set.
    fn position(&self, joint: usize) -> DVec3 {
        match self.skeleton.joints[joint].parent {
            None => self.positions[joint],
            Some(p) => self.position(p) + self.rotation(p) * self.skeleton.rest_offset(joint),
        }
    }

    fn global(&mut self, joint: usize, rotation: DQuat) {
        self.rotations[joint] = Some(rotation.normalize());
    }

    fn local(&mut self, joint: usize, rotation: DQuat) {
        let parent = self.rotation(self.parent(joint));
        self.global(joint, parent * rotation);
    }

    fn aim(&mut self, joint: usize, direction: DVec3) {
        let parent = self.rotation(self.parent(joint));
        self.global(joint, aim(parent, self.skeleton.rest_direction(joint), direction));
    }

    fn finish(self) -> Pose {
        let rotations: Vec<DQuat> = (0..self.skeleton.len()).map(|j| self.rotation(j)).collect();
        let positions = (0..self.skeleton.len()).map(|j| self.position(j)).collect();
        Pose { rotations, positions }
    }
}

pub fn smoothstep(edge0: f64, edge1: f64, x: f64) -> f64 {
    let t = ((x - edge0) / (edge1 - edge0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

pub fn lerp(a: f64, b: f64, t: f64) -> f64 {
    a + (b - a) * t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gait_plants_feet_and_travels_at_speed() {
        let skeleton = Skeleton::humanoid();
        for speed in [1.0, 1.4, 1.8, 2.5, 3.0, 4.0] {
            let motion = Motion::Gait { speed };
            let fps = 30.0;
            let n = motion.frame_count(&skeleton, fps);
            let first = motion.sample(&skeleton, fps, 0.0);
            let last = motion.sample(&skeleton, fps, n as f64 / fps);
            let measured = (last.root_translation - first.root_translation).length() / (n as f64 / fps);
            assert!(
                (measured - speed).abs() < 0.05 * speed,
                "speed {speed}: measured {measured}"
            );
            // One cycle later the pose is the same, moved by the stride.
            for (a, b) in first.pose.positions.iter().zip(&last.pose.positions) {
                let moved = *a + DVec3::Z * (speed * n as f64 / fps);
                assert!(moved.distance(*b) < 1e-9, "speed {speed}: cycle does not loop");
            }
            // A foot in mid-stance stays put in the world from frame to frame (no sliding), and
            // the ankles reach their targets (IK within reach).
            let style = GaitStyle::new(&skeleton, speed, fps);
            let at = |u: f64| {
                motion
                    .sample(&skeleton, fps, u * style.duty * style.period)
                    .pose
                    .positions
            };
            let ball = at(0.05)[TOES_L];
            for k in 1..10 {
                let moved = at(0.05 + 0.1 * k as f64)[TOES_L].distance(ball);
                assert!(moved < 0.005, "speed {speed}: planted ball of the foot slid {moved}");
            }
            let ankle = at(0.1)[FOOT_L].y;
            assert!(
                (ankle - style.ankle_height).abs() < 0.005,
                "speed {speed}: ankle at {ankle}"
            );
        }
    }

    #[test]
    fn jump_reaches_its_height() {
        let skeleton = Skeleton::humanoid();
        for height in [0.2, 0.4, 0.7] {
            let motion = Motion::Jump { height };
            let fps = 120.0;
            let n = motion.frame_count(&skeleton, fps);
            let stand = motion.sample(&skeleton, fps, 0.0).pose.positions[HIPS].y;
            let apex = (0..n)
                .map(|f| motion.sample(&skeleton, fps, f as f64 / fps).pose.positions[HIPS].y)
                .fold(f64::MIN, f64::max);
            assert!(
                (apex - stand - height).abs() < 0.01,
                "height {height}: rose {}",
                apex - stand
            );
            let end = motion.sample(&skeleton, fps, (n - 1) as f64 / fps).pose.positions[HIPS].y;
            assert!((end - stand).abs() < 1e-9);
        }
    }

    #[test]
    fn idle_loops() {
        let skeleton = Skeleton::humanoid();
        let a = Motion::Idle.sample(&skeleton, 30.0, 0.3);
        let b = Motion::Idle.sample(&skeleton, 30.0, 0.3 + IDLE_PERIOD);
        for (p, q) in a.pose.positions.iter().zip(&b.pose.positions) {
            assert!(p.distance(*q) < 1e-9);
        }
    }
}
