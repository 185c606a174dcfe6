//! The skeleton-driven stage of a build (paper section V-A): rigs the reference mesh
//! ([`crate::drive::spec::RigSection`]), learns the space of the captured clips, and turns each
//! `source = { bvh = ... }` clip into frames of the character, so every later stage (edits,
//! spaces, transitions, encoding, export) treats it like any clip.
//!
//! Everything that can be refused is checked before the first clip is driven: the rig (reference
//! mesh, skeleton from a BVH or a glTF skin, weights, fit), every BVH file (readable, frames,
//! joints mapped).

use std::path::PathBuf;
use std::time::Instant;

use glam::DVec3;

use super::constraints::select_constraints;
use super::pose_corrective::{PoseCorrective, DEFAULT_RIDGE};
use super::skeleton_driver::{relative_to_root, CapturedSpace, Deform, SkeletonDriver};
use super::spec::{BvhSource, ReferenceSpec, RigSection, SkeletonSource, WeightsSpec};
use crate::character::{Character, Sequence};
use crate::error::{Context, Error, Result};
use crate::import::bvh::Bvh;
use crate::import::gltf::load_skin;
use crate::progress::Progress;
use crate::rig::gltf_weights::weights_by_position;
use crate::rig::retarget::retarget;
use crate::rig::{Convention, Rig, RigSkeleton};

/// One skeleton-driven clip to make.
#[derive(Debug, Clone)]
pub struct DriveJob {
    /// How errors name the clip (e.g. `[[clip]] #3 (clip 'dance', source 'dance.bvh')`).
    pub label: String,
    pub name: String,
    pub source: BvhSource,
    /// `source.bvh` resolved against the manifest's folder.
    pub path: PathBuf,
    pub deform: Deform,
    pub fps: f32,
    pub looping: bool,
    /// Inclusive range of frames to keep (after resampling to `fps`).
    pub frames: Option<[usize; 2]>,
}

/// What the stage made of one clip.
#[derive(Debug, Clone, PartialEq)]
pub struct DrivenSummary {
    pub name: String,
    pub frames: usize,
    pub deform: Deform,
    /// The naming convention the BVH's joints were recognised by.
    pub convention: Option<Convention>,
    /// Wall-clock seconds per frame, after the once-per-clip factorisation.
    pub seconds_per_frame: f64,
}

/// What the stage built.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveSummary {
    pub constraints: usize,
    /// Components of the learned space (0 when no clip uses it).
    pub components: usize,
    /// Captured frames the pose corrective learned from (0: no `[rig] poses`, no corrective).
    pub corrective_frames: usize,
    pub clips: Vec<DrivenSummary>,
    /// The rig's skinning, when a clip kept its joints (`deform = "lbs"`).
    pub skinning: Option<crate::character::Skinning>,
}

/// Reads the rig of `section` for `character` (its captured clips; may have none when the
/// reference is an OBJ). `resolve` turns a path as written into one to open.
pub fn load_rig(section: &RigSection, character: &Character, resolve: &dyn Fn(&str) -> PathBuf) -> Result<Rig> {
    let (reference, triangles) = match &section.reference {
        ReferenceSpec::Obj { obj } => {
            let mesh =
                crate::import::obj::load_frame(&resolve(obj)).with_context(|| format!("[rig] reference '{obj}'"))?;
            if !character.sequences.is_empty()
                && (mesh.positions.len() != character.vertex_count || mesh.triangles != character.triangles)
            {
                return Err(Error::inconsistent(format!(
                    "[rig] reference '{obj}' ({} vertices, {} triangles) does not have the captured clips' topology ({} vertices, {} triangles)",
                    mesh.positions.len(),
                    mesh.triangles.len(),
                    character.vertex_count,
                    character.triangles.len()
                )));
            }
            (mesh.positions, mesh.triangles)
        }
        ReferenceSpec::Clip { clip, frame } => {
            let seq = character.sequence(clip).ok_or_else(|| {
                Error::invalid(format!(
                    "[rig] reference = {{ clip = \"{clip}\" }}: no captured clip has that name"
                ))
            })?;
            let positions = seq.frames.get(*frame).ok_or_else(|| {
                Error::invalid(format!(
                    "[rig] reference = {{ clip = \"{clip}\", frame = {frame} }}: the clip has {} frames",
                    seq.frames.len()
                ))
            })?;
            (positions.clone(), character.triangles.clone())
        }
    };
    let written = section.skeleton.file();
    let scale = section.skeleton.scale.unwrap_or(1.0);
    let reference: Vec<DVec3> = reference
        .iter()
        .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        .collect();
    let label = || format!("[rig] skeleton '{written}'");
    let (skeleton, skin) = match &section.skeleton.source {
        SkeletonSource::Bvh(_) => {
            let bvh = Bvh::load(&resolve(written)).with_context(label)?;
            let skeleton = RigSkeleton::from_bvh(&bvh, scale)
                .map_err(Error::from)
                .with_context(label)?;
            (skeleton, None)
        }
        SkeletonSource::Gltf { skin, .. } => {
            let skin = load_skin(&resolve(written), *skin).with_context(label)?;
            let skeleton = RigSkeleton::from_gltf_skin(&skin, scale)
                .map_err(Error::from)
                .with_context(label)?;
            (skeleton, Some(skin))
        }
    };
    let in_mesh = || format!("[rig] skeleton '{written}' in the reference mesh");
    match (section.weights, skin) {
        (WeightsSpec::BoneHeat, _) => Rig::new(reference, triangles, skeleton, &section.overrides())
            .map_err(Error::from)
            .with_context(in_mesh),
        (WeightsSpec::Gltf, Some(skin)) => {
            // The skin's bind-pose mesh in the reference's units, its weights matched by position.
            let positions: Vec<DVec3> = skin.positions.iter().map(|&p| p * scale).collect();
            let weights = weights_by_position(&reference, &positions, &skin.influences)
                .map_err(Error::from)
                .with_context(|| format!("[rig] weights = \"gltf\" of skin {} of '{written}'", skin.index))?;
            Rig::with_weights(reference, triangles, skeleton, &section.overrides(), weights)
                .map_err(Error::from)
                .with_context(in_mesh)
        }
        (WeightsSpec::Gltf, None) => Err(Error::invalid(format!(
            "[rig] weights = \"gltf\" takes the glTF skin's weights, so it needs skeleton = {{ gltf = \"rig.glb\" }} (the skeleton is '{written}')"
        ))),
    }
}

/// Makes the frames of every job with the rig of `section`, learning the space from every frame
/// of `character`'s (captured) sequences. Returns the sequences in job order.
pub fn drive_clips(
    section: &RigSection,
    character: &Character,
    resolve: &dyn Fn(&str) -> PathBuf,
    jobs: &[DriveJob],
    progress: &dyn Progress,
) -> Result<(Vec<Sequence>, DriveSummary)> {
    let rig = load_rig(section, character, resolve)?;
    // Every source is read and retargeted before any clip is driven.
    let mut motions = Vec::with_capacity(jobs.len());
    for job in jobs {
        let bvh = Bvh::load(&job.path).with_context(|| job.label.clone())?;
        let retargeted = retarget(&bvh, &job.source.overrides(), &rig.skeleton, &rig.roles, job.fps as f64)
            .map_err(Error::from)
            .with_context(|| format!("{}: BVH file {}", job.label, job.path.display()))?;
        let mut samples = retargeted.samples;
        if let Some([first, last]) = job.frames {
            if last >= samples.len() {
                return Err(Error::invalid(format!(
                    "{}: frames = [{first}, {last}], but the clip has {} frames at {} fps (0..={})",
                    job.label,
                    samples.len(),
                    job.fps,
                    samples.len() - 1
                )));
            }
            samples = samples[first..=last].to_vec();
        }
        motions.push((samples, retargeted.convention));
    }
    let learned = jobs.iter().any(|j| j.deform.learns());
    let space = if learned {
        let frames: Vec<&[[f32; 3]]> = character
            .sequences
            .iter()
            .flat_map(|s| s.frames.iter().map(|f| f.as_slice()))
            .collect();
        if frames.is_empty() {
            let job = jobs.iter().find(|j| j.deform.learns());
            return Err(Error::invalid(format!(
                "{}: deform = \"{}\" learns from the captured clips, and the manifest has none (add OBJ or glTF clips, or use deform = \"lbs\" or \"laplacian\")",
                job.map_or("", |j| j.label.as_str()),
                job.map_or("learned", |j| j.deform.name())
            )));
        }
        progress.stage("learn", 1);
        let space = CapturedSpace::learn(&rig, frames.iter().copied(), section.variance())
            .map_err(|e| Error::solve(format!("learning the captured clips' space: {e}")))?;
        progress.step(&format!(
            "{} frames, {} components",
            frames.len(),
            space.local.basis.len()
        ));
        progress.finish();
        let space = if section.poses.is_empty() {
            space
        } else {
            progress.stage("corrective", 1);
            let corrective = learn_corrective(section, character, &rig, resolve)?;
            progress.step(&format!("{} frames with poses", corrective.example_count));
            progress.finish();
            space.with_corrective(corrective)
        };
        Some(space)
    } else {
        None
    };
    if let Some(job) = jobs
        .iter()
        .find(|j| j.deform == Deform::LbsCorrective && space.as_ref().is_none_or(|s| s.corrective.is_none()))
    {
        return Err(Error::invalid(format!(
            "{}: deform = \"lbs-corrective\" learns from captured clips with their skeleton poses; name them in [rig] poses = {{ clip = \"clip.bvh\" }}",
            job.label
        )));
    }
    let constraints = select_constraints(&rig, &section.rule());
    if constraints.is_empty() {
        return Err(Error::inconsistent(
            "[rig]: no vertex qualifies as a constraint (none is dominated by one bone away from its joints); lower constraints min_weight or bone_margin",
        ));
    }
    progress.stage("drive", jobs.len());
    let mut sequences = Vec::with_capacity(jobs.len());
    let mut clips = Vec::with_capacity(jobs.len());
    for (job, (samples, convention)) in jobs.iter().zip(motions) {
        let driver = SkeletonDriver::new(
            &rig,
            job.deform,
            space.as_ref(),
            &constraints,
            section.constraint_weight(),
        )
        .map_err(Error::from)
        .with_context(|| job.label.clone())?;
        let started = Instant::now();
        let mut seq = driver
            .clip(&job.name, &samples, job.fps as f64)
            .map_err(Error::from)
            .with_context(|| job.label.clone())?;
        let seconds = started.elapsed().as_secs_f64();
        seq.looping = job.looping;
        progress.step(&format!(
            "{}: {} frames, {}, {:.1} ms/frame",
            job.name,
            seq.frames.len(),
            job.deform.name(),
            1e3 * seconds / seq.frames.len().max(1) as f64
        ));
        clips.push(DrivenSummary {
            name: job.name.clone(),
            frames: seq.frames.len(),
            deform: job.deform,
            convention,
            seconds_per_frame: seconds / seq.frames.len().max(1) as f64,
        });
        sequences.push(seq);
    }
    progress.finish();
    let skinning = sequences.iter().any(|s| s.joints.is_some()).then(|| rig.skinning());
    Ok((
        sequences,
        DriveSummary {
            constraints: constraints.len(),
            components: space.as_ref().map_or(0, |s| s.local.basis.len()),
            corrective_frames: space
                .as_ref()
                .and_then(|s| s.corrective.as_ref())
                .map_or(0, |c| c.example_count),
            skinning,
            clips,
        },
    ))
}

/// The pose corrective of the captured clips named in `[rig] poses`, each frame paired with the
/// pose of its BVH (retargeted onto the rig at the clip's rate; in the clip's root space when the
/// clip stores root motion, else world space as the frames are).
fn learn_corrective(
    section: &RigSection,
    character: &Character,
    rig: &Rig,
    resolve: &dyn Fn(&str) -> PathBuf,
) -> Result<PoseCorrective> {
    let mut pairs: Vec<(&[[f32; 3]], crate::rig::Pose)> = Vec::new();
    for (clip, written) in &section.poses {
        let label = format!("[rig] poses.{clip} '{written}'");
        let seq = character
            .sequence(clip)
            .ok_or_else(|| Error::invalid(format!("{label}: no captured clip is called '{clip}'")))?;
        let bvh = Bvh::load(&resolve(written)).with_context(|| label.clone())?;
        let samples = retarget(&bvh, &[], &rig.skeleton, &rig.roles, seq.fps as f64)
            .map_err(Error::from)
            .with_context(|| label.clone())?
            .samples;
        if samples.len() != seq.frames.len() {
            return Err(Error::inconsistent(format!(
                "{label}: {} frames at {} fps, but the clip has {} frames (the poses must be the capture's, frame for frame)",
                samples.len(),
                seq.fps,
                seq.frames.len()
            )));
        }
        for (f, (frame, sample)) in seq.frames.iter().zip(samples).enumerate() {
            let pose = match seq.root_motion.as_ref().and_then(|keys| keys.get(f)) {
                Some(k) => {
                    let t = DVec3::new(
                        k.translation[0] as f64,
                        k.translation[1] as f64,
                        k.translation[2] as f64,
                    );
                    relative_to_root(&sample.pose, t, k.yaw as f64)
                }
                None => sample.pose,
            };
            pairs.push((frame.as_slice(), pose));
        }
    }
    PoseCorrective::learn(rig, pairs, DEFAULT_RIDGE)
        .map_err(|e| Error::solve(format!("learning the pose corrective of [rig] poses: {e}")))
}
