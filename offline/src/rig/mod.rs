//! The rig of a character (paper section V-A, step 1): a reference mesh, a skeleton placed in it,
//! and skinning weights; and what drives it: retargeted MoCap clips, linear blend skinning.
//!
//! One part per file: [`skeleton`] (joints, poses, a skeleton from BVH), [`humanoid`] (roles and
//! the joint names of common conventions), [`retarget`] (a BVH clip onto the rig's skeleton),
//! [`weights`] (bone-heat skinning weights, linear blend skinning), [`gltf_weights`] (a glTF
//! skin's weights carried onto the reference mesh by position), [`fit`] (does the skeleton
//! fit the mesh), [`crate::drive::local_basis`] (the learned space in per-vertex local frames), [`crate::drive::constraints`] (where skinning is trustworthy), [`crate::drive`] (skeleton-driven
//! deformation: learned eq. 7, plain Laplacian, or skinning alone).

pub mod fit;
pub mod gltf_weights;
pub mod humanoid;
pub mod retarget;
pub mod skeleton;
pub mod weights;

pub use humanoid::{Convention, RoleMap};
pub use skeleton::{MotionSample, Pose, RigSkeleton};
pub use weights::SkinWeights;

use crate::character::Skinning;
use glam::DVec3;

/// Errors of rigging and retargeting.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    #[error("the BVH clip has no frames")]
    NoFrames,
    #[error("frame rate {0} must be positive")]
    FrameRate(f64),
    #[error("skeleton: {0}")]
    Skeleton(String),
    #[error("joints for roles {} are missing (closest naming convention: {convention}); map them with map = {{ \"joint\" = \"role\" }}", missing.join(", "))]
    Unmapped { convention: String, missing: Vec<String> },
    #[error("the joint map names joint '{joint}', which the skeleton does not have (it has {})", known.join(", "))]
    MapJoint { joint: String, known: Vec<String> },
    #[error("the joint map names role '{role}'; roles are {}", humanoid::ROLES.join(", "))]
    MapRole { role: String },
    #[error(
        "the skeleton is {ratio:.2} times the mesh's height ({skeleton:.3} vs {mesh:.3} units): wrong units or scale?"
    )]
    Scale { ratio: f64, skeleton: f64, mesh: f64 },
    #[error("{} of the skeleton's {joints} joints lie outside the mesh ({}): the skeleton is not placed in the mesh", outside.len(), outside.join(", "))]
    Outside { outside: Vec<String>, joints: usize },
    #[error("the reference mesh has {found} vertices, the character {expected}")]
    VertexCount { expected: usize, found: usize },
    #[error(
        "reference vertex {vertex} at ({:.6}, {:.6}, {:.6}) is {nearest:.3e} from the nearest vertex of the skin's mesh (tolerance {tolerance:.3e}): weights = \"gltf\" needs the reference mesh to be the skin's bind-pose mesh",
        position.x, position.y, position.z
    )]
    NotSkinMesh {
        vertex: usize,
        position: DVec3,
        nearest: f64,
        tolerance: f64,
    },
    #[error(
        "the skin's mesh has more than {limit} distinct vertices within {tolerance:.3e} of ({:.6}, {:.6}, {:.6}): not a mesh whose weights can be matched by position",
        position.x, position.y, position.z
    )]
    CrowdedSkinMesh {
        position: DVec3,
        limit: usize,
        tolerance: f64,
    },
    #[error("vertex {vertex} of the skin's mesh has no positive weight")]
    NoWeight { vertex: usize },
    #[error("{found} skinning weights for a mesh of {expected} vertices")]
    WeightCount { expected: usize, found: usize },
}

impl From<RigError> for crate::error::Error {
    fn from(e: RigError) -> Self {
        use crate::error::{Error, ErrorKind};
        let kind = match e {
            RigError::Skeleton(_) => ErrorKind::Malformed,
            RigError::Scale { .. }
            | RigError::Outside { .. }
            | RigError::VertexCount { .. }
            | RigError::NotSkinMesh { .. }
            | RigError::CrowdedSkinMesh { .. }
            | RigError::WeightCount { .. } => ErrorKind::Inconsistent,
            RigError::NoWeight { .. } => ErrorKind::Malformed,
            _ => ErrorKind::Invalid,
        };
        Error::wrap(kind, e)
    }
}

/// A rigged reference mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct Rig {
    /// The reference mesh (world units, the skeleton's coordinates).
    pub reference: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    pub skeleton: RigSkeleton,
    /// Which joint plays each humanoid role.
    pub roles: RoleMap,
    pub weights: SkinWeights,
}

impl Rig {
    /// Rigs `reference` with `skeleton` (its joints mapped to roles with `overrides` first, see
    /// [`RoleMap::new`]) and bone-heat weights. A skeleton that does not fit the mesh is an error.
    pub fn new(
        reference: Vec<DVec3>,
        triangles: Vec<[u32; 3]>,
        skeleton: RigSkeleton,
        overrides: &[(String, String)],
    ) -> Result<Rig, RigError> {
        let roles = roles_of_fitting(&reference, &triangles, &skeleton, overrides)?;
        let weights = weights::bone_heat_weights(&reference, &triangles, &skeleton.bones());
        Ok(Rig {
            reference,
            triangles,
            skeleton,
            roles,
            weights,
        })
    }

    /// Rigs `reference` with `skeleton` and the given `weights` (one entry per reference vertex,
    /// joints indexing `skeleton`), e.g. a glTF skin's ([`gltf_weights`]); roles and fit as
    /// [`Rig::new`].
    pub fn with_weights(
        reference: Vec<DVec3>,
        triangles: Vec<[u32; 3]>,
        skeleton: RigSkeleton,
        overrides: &[(String, String)],
        weights: SkinWeights,
    ) -> Result<Rig, RigError> {
        if weights.influences.len() != reference.len() {
            return Err(RigError::WeightCount {
                expected: reference.len(),
                found: weights.influences.len(),
            });
        }
        if let Some(bad) = weights
            .influences
            .iter()
            .flatten()
            .find(|e| e.0 as usize >= skeleton.len())
        {
            return Err(RigError::Skeleton(format!(
                "a weight names joint {}, the skeleton has {}",
                bad.0,
                skeleton.len()
            )));
        }
        let roles = roles_of_fitting(&reference, &triangles, &skeleton, overrides)?;
        Ok(Rig {
            reference,
            triangles,
            skeleton,
            roles,
            weights,
        })
    }

    /// Linear blend skinning of the reference mesh into `pose`.
    pub fn skin(&self, pose: &Pose) -> Vec<DVec3> {
        self.weights.skin(&self.skeleton, &self.reference, pose)
    }

    /// [`Rig::skin`] as a character's [`Skinning`]: the reference mesh and the weights.
    pub fn skinning(&self) -> Skinning {
        self.weights.skinning(&self.reference, self.skeleton.len())
    }
}

/// The skeleton's humanoid roles (`overrides` first, [`RoleMap::new`]), once it is known to fit
/// the mesh.
fn roles_of_fitting(
    reference: &[DVec3],
    triangles: &[[u32; 3]],
    skeleton: &RigSkeleton,
    overrides: &[(String, String)],
) -> Result<RoleMap, RigError> {
    let names: Vec<&str> = skeleton.joints.iter().map(|j| j.name.as_str()).collect();
    let roles = RoleMap::new(&names, overrides)?;
    fit::check_fit(reference, triangles, skeleton)?;
    Ok(roles)
}
