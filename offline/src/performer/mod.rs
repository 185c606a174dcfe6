//! The synthetic performer: a deterministic generator of surface captures with non-rigid motion,
//! used as ground truth by tests and as the built-in demo.
//!
//! One part per file: [`skeleton`] (joints, rest pose), [`surface`] (the body as an implicit
//! surface, meshed once), skinning weights by bone heat ([`crate::rig::weights`]), [`pose_shape`] (the
//! skinned mesh moved onto the posed implicit body: shape that skinning cannot produce),
//! [`motion`] (gait, jump, idle), [`retarget`] (BVH clips onto the skeleton), [`dynamics`] (the
//! loose coat tail and soft tissue), [`evaluate`] (its rig, and skeleton-driven clips measured
//! against its ground truth). [`Performer`] ties them together:
//!
//! ```no_run
//! use surfpack_offline::performer::{Performer, Motion, CaptureOptions};
//! let performer = Performer::new(5000).unwrap();
//! let walk = performer.capture("walk", &Motion::Gait { speed: 1.4 }, &CaptureOptions::default());
//! let character = performer.character("performer", vec![walk]);
//! ```
//!
//! Everything is computed sequentially in f64, so the same inputs give the same bits.

pub mod dynamics;
pub mod evaluate;
pub mod motion;
pub mod pose_shape;
pub mod retarget;
pub mod skeleton;
pub mod surface;

pub use dynamics::SecondaryMotion;
pub use motion::{Motion, MotionSample};
pub use skeleton::{Pose, Skeleton};

use crate::character::{Character, RootKey, Sequence, Skinning};
use crate::error::Result;
use crate::rig::weights::{self, SkinWeights};
use glam::{DQuat, DVec3};
use pose_shape::PoseShape;
use surface::{BodyShape, SurfaceMesh};

/// The performer: skeleton, body mesh in the rest pose, skinning weights and secondary motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Performer {
    pub skeleton: Skeleton,
    pub shape: BodyShape,
    /// Rest-pose mesh (world metres, Y up, facing +Z).
    pub mesh: SurfaceMesh,
    pub weights: SkinWeights,
    pub secondary: SecondaryMotion,
    /// How skinned vertices move onto the posed body.
    pub pose_shape: PoseShape,
}

/// How to capture a motion.
#[derive(Debug, Clone, PartialEq)]
pub struct CaptureOptions {
    /// Capture rate, frames per second.
    pub fps: f64,
    /// Run the secondary dynamics (coat tail, soft tissue).
    pub dynamics: bool,
    /// Move the skinned vertices onto the posed body ([`pose_shape`]). With this and `dynamics`
    /// off, the output is linear blend skinning only.
    pub pose_shape: bool,
    /// Seconds simulated before the first captured frame of a looping motion, so its springs have
    /// settled into the cycle and the captured cycle loops.
    pub warmup: f64,
}

impl Default for CaptureOptions {
    fn default() -> Self {
        CaptureOptions {
            fps: 30.0,
            dynamics: true,
            pose_shape: true,
            warmup: 4.0,
        }
    }
}

impl Performer {
    /// Builds the performer with about `target_vertices` vertices (2,000 to 20,000 is the useful
    /// range; the count lands within about 10% of the target).
    pub fn new(target_vertices: usize) -> Result<Performer> {
        let skeleton = Skeleton::humanoid();
        let shape = BodyShape::performer(&skeleton);
        let mesh = surface::mesh_performer(&shape, target_vertices)?;
        let bones: Vec<(DVec3, DVec3)> = skeleton.joints.iter().map(|j| (j.rest, j.tail)).collect();
        let mut weights = weights::bone_heat_weights(&mesh.positions, &mesh.triangles, &bones);
        let secondary = SecondaryMotion::for_performer(&shape, &mesh.positions);
        // The coat tail hangs from the hips: blend its weights to the hips where it leaves the body.
        let rigid_to_hips: Vec<f64> = mesh
            .positions
            .iter()
            .map(|&p| {
                if shape.garment_field(p) < 0.02 {
                    motion::smoothstep(0.0, 0.08, shape.body_field(p))
                } else {
                    0.0
                }
            })
            .collect();
        weights.blend_toward(skeleton::HIPS, &rigid_to_hips);
        let pose_shape = PoseShape::new(&shape, &mesh.positions, &mesh.triangles, &weights, &secondary.garment);
        Ok(Performer {
            skeleton,
            shape,
            mesh,
            weights,
            secondary,
            pose_shape,
        })
    }

    pub fn vertex_count(&self) -> usize {
        self.mesh.positions.len()
    }

    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.mesh.triangles
    }

    /// Vertices that are mostly garment (garment share above one half).
    pub fn garment_vertices(&self) -> Vec<usize> {
        (0..self.vertex_count())
            .filter(|&v| self.secondary.garment[v] > 0.5)
            .collect()
    }

    /// Skinned world positions of the mesh in `pose`.
    pub fn skin(&self, pose: &Pose) -> Vec<DVec3> {
        self.weights.skin(&self.skeleton, &self.mesh.positions, pose)
    }

    /// World positions of the mesh in `pose` on the posed body: skinning, then [`pose_shape`]
    /// (what a capture gives before its dynamics).
    pub fn body(&self, pose: &Pose) -> Vec<DVec3> {
        let mut positions = self.skin(pose);
        self.pose_shape.apply(&self.shape, &self.skeleton, pose, &mut positions);
        positions
    }

    /// Captures `motion` as a sequence: one loop of a looping motion, the whole of a jump.
    pub fn capture(&self, name: &str, motion: &Motion, options: &CaptureOptions) -> Sequence {
        let fps = options.fps;
        let frames = motion.frame_count(&self.skeleton, fps);
        let warmup = if motion.looping() && options.dynamics {
            (options.warmup * fps).ceil() as i64
        } else {
            0
        };
        let samples: Vec<MotionSample> = (-warmup..frames as i64)
            .map(|f| motion.sample(&self.skeleton, fps, f as f64 / fps))
            .collect();
        self.capture_samples(name, &samples, warmup as usize, motion.looping(), options)
    }

    /// Captures a BVH clip retargeted onto the performer (see [`retarget`]), at `options.fps`.
    /// The dynamics start from the first pose held still for `options.warmup` seconds, so the
    /// garment has settled when the clip begins. Not looping.
    pub fn capture_bvh(&self, name: &str, bvh: &crate::import::bvh::Bvh, options: &CaptureOptions) -> Result<Sequence> {
        let retargeted = retarget::retarget(bvh, &self.skeleton, options.fps)?;
        let hold = if options.dynamics {
            (options.warmup * options.fps).ceil() as usize
        } else {
            0
        };
        let mut samples = vec![retargeted.samples[0].clone(); hold];
        samples.extend(retargeted.samples);
        Ok(self.capture_samples(name, &samples, hold, false, options))
    }

    /// Captures given samples (one per frame at `options.fps`), dropping the first `skip` frames
    /// after the dynamics have run over them. Frames are stored relative to each frame's root.
    pub fn capture_samples(
        &self,
        name: &str,
        samples: &[MotionSample],
        skip: usize,
        looping: bool,
        options: &CaptureOptions,
    ) -> Sequence {
        let fps = options.fps;
        let skinned: Vec<Vec<DVec3>> = samples
            .iter()
            .map(|s| {
                if options.pose_shape {
                    self.body(&s.pose)
                } else {
                    self.skin(&s.pose)
                }
            })
            .collect();
        let world = if options.dynamics {
            self.secondary.simulate(&skinned, fps)
        } else {
            skinned
        };
        let frames = world
            .iter()
            .zip(samples)
            .skip(skip)
            .map(|(positions, s)| {
                let to_root = DQuat::from_rotation_y(-s.root_yaw);
                positions
                    .iter()
                    .map(|&p| {
                        let local = to_root * (p - s.root_translation);
                        [local.x as f32, local.y as f32, local.z as f32]
                    })
                    .collect()
            })
            .collect();
        // Skinning alone (no pose shape, no dynamics) is what the joints give exactly.
        let joints = (!options.pose_shape && !options.dynamics).then(|| {
            // Frames are stored relative to each frame's root.
            let to_root = |s: &MotionSample| DQuat::from_rotation_y(-s.root_yaw);
            let poses = samples.iter().skip(skip);
            poses
                .map(|s| s.pose.joint_poses(&self.skeleton, to_root(s), s.root_translation))
                .collect()
        });
        let root_motion = samples
            .iter()
            .skip(skip)
            .map(|s| RootKey {
                translation: [
                    s.root_translation.x as f32,
                    s.root_translation.y as f32,
                    s.root_translation.z as f32,
                ],
                yaw: s.root_yaw as f32,
            })
            .collect();
        Sequence {
            joints,
            name: name.to_string(),
            fps: fps as f32,
            looping,
            frames,
            root_motion: Some(root_motion),
        }
    }

    /// The performer's linear blend skinning: its rest mesh and bone-heat weights.
    pub fn skinning(&self) -> Skinning {
        self.weights.skinning(&self.mesh.positions, self.skeleton.joints.len())
    }

    /// A character with the performer's topology and the given sequences.
    /// Sequences captured with skinning alone keep their joints, and the character its
    /// [`Performer::skinning`].
    pub fn character(&self, name: &str, sequences: Vec<Sequence>) -> Character {
        Character {
            skinning: sequences.iter().any(|s| s.joints.is_some()).then(|| self.skinning()),
            name: name.to_string(),
            vertex_count: self.vertex_count(),
            triangles: self.mesh.triangles.clone(),
            render: None,
            sequences,
        }
    }
}
