//! A glTF skin as a rig's skeleton and weights (docs/SKELETON.md, "The rig"): its joints with
//! their bind-pose placement, and the bind-pose mesh of the primitives it skins with each
//! vertex's (joint, weight) influences.
//!
//! The bind pose is where every joint's world matrix is the inverse of its inverse bind matrix:
//! there skinning gives the positions as stored, so the stored positions are the bind-pose mesh.
//! A skin without inverse bind matrices has identities (glTF 2.0, 5.28), which would put every
//! joint at the origin; its bind pose is taken as the nodes' rest pose instead, and its mesh is
//! the rest pose skinned (stored positions through the joints' rest world matrices).

use super::scene::Scene;
use super::GltfOptions;
use crate::error::{Context, Error, Result};
use glam::{DMat4, DVec3};
use std::path::Path;

/// One joint of a skin.
#[derive(Debug, Clone, PartialEq)]
pub struct SkinJoint {
    /// The node's name, or `joint<N>` for an unnamed node `N`.
    pub name: String,
    /// The joint's node index in the file.
    pub node: usize,
    /// The nearest ancestor node that is also a joint of the skin (an index into
    /// [`GltfSkin::joints`]), `None` for the root joint.
    pub parent: Option<usize>,
    /// World matrix of the joint in the bind pose (the inverse bind matrix inverted).
    pub bind: DMat4,
}

/// A skin read from a glTF file: joints parents first, and the bind-pose mesh of the primitives
/// that use it.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfSkin {
    /// The skin's index in the file.
    pub index: usize,
    /// Joints ordered parents before children (depth first in the node hierarchy), not in the
    /// skin's own order.
    pub joints: Vec<SkinJoint>,
    /// Bind-pose positions of the skinned primitives' vertices, primitives in scene order.
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    /// Per vertex: (index into `joints`, weight) of every non-zero weight of every
    /// `JOINTS_n`/`WEIGHTS_n` set, as stored (not renormalised).
    pub influences: Vec<Vec<(u32, f64)>>,
}

/// Reads skin `skin` of the glTF file `path` (`None`: the file's only skin). Errors name the
/// file and what is wrong: no skin, an index out of range, several skins and none chosen, a skin
/// no mesh of the scene uses, several root joints, a bind matrix that cannot be inverted.
pub fn load_skin(path: &Path, skin: Option<usize>) -> Result<GltfSkin> {
    let bytes = super::super::read_file(path)?;
    let scene = Scene::parse(&bytes, path.parent().unwrap_or(Path::new("")), &GltfOptions::default())
        .with_context(|| format!("glTF {}", path.display()))?;
    read_skin(&scene, skin).with_context(|| format!("glTF {}", path.display()))
}

fn read_skin(scene: &Scene, chosen: Option<usize>) -> Result<GltfSkin> {
    let count = scene.skins.len();
    let index = match (chosen, count) {
        (_, 0) => return Err(Error::invalid("the file has no skin (a skeleton from glTF needs one)")),
        (Some(s), n) if s >= n => {
            return Err(Error::invalid(format!(
                "skin = {s} is out of range: the file has {n} skin{} (0..={})",
                if n == 1 { "" } else { "s" },
                n - 1
            )))
        }
        (Some(s), _) => s,
        (None, 1) => 0,
        (None, n) => {
            return Err(Error::invalid(format!(
                "the file has {n} skins; choose one with skin = N (0..={})",
                n - 1
            )))
        }
    };
    let skin = &scene.skins[index];
    let node_count = scene.rest.len();
    // Rest world matrices, for skins without inverse bind matrices.
    let mut rest_world = vec![DMat4::IDENTITY; node_count];
    for &n in &scene.order {
        let local = scene.rest[n].matrix().as_dmat4();
        rest_world[n] = scene.parent[n].map_or(local, |p| rest_world[p] * local);
    }
    // The skin's joints in hierarchy order (parents first).
    let slot_of_node: std::collections::HashMap<usize, usize> =
        skin.joints.iter().enumerate().map(|(slot, &n)| (n, slot)).collect();
    let ordered: Vec<usize> = scene
        .order
        .iter()
        .copied()
        .filter(|n| slot_of_node.contains_key(n))
        .collect();
    let position_of_node: std::collections::HashMap<usize, usize> =
        ordered.iter().enumerate().map(|(i, &n)| (n, i)).collect();
    let name_of = |n: usize| {
        scene.names[n]
            .clone()
            .filter(|s| !s.is_empty())
            .unwrap_or_else(|| format!("joint{n}"))
    };
    let mut joints: Vec<SkinJoint> = Vec::with_capacity(ordered.len());
    for &n in &ordered {
        let name = name_of(n);
        let slot = slot_of_node[&n];
        let bind = if skin.given_inverse_bind {
            let ibm = skin.inverse_bind[slot].as_dmat4();
            if !ibm.is_finite() {
                return Err(Error::malformed(format!(
                    "skin {index}: the inverse bind matrix of joint '{name}' is not finite"
                )));
            }
            // Invertible relative to its own size (a matrix of tiny scale is fine, a flat one not).
            let size = [ibm.x_axis, ibm.y_axis, ibm.z_axis]
                .iter()
                .map(|c| c.truncate().length())
                .fold(0.0, f64::max);
            let det = ibm.determinant();
            let bind = ibm.inverse();
            if det.is_nan() || det.abs() <= 1e-12 * size.powi(3) || !bind.is_finite() {
                return Err(Error::malformed(format!(
                    "skin {index}: the inverse bind matrix of joint '{name}' cannot be inverted (determinant {det:e})"
                )));
            }
            bind
        } else {
            rest_world[n]
        };
        let mut parent = None;
        let mut up = scene.parent[n];
        while let Some(a) = up {
            if let Some(&p) = position_of_node.get(&a) {
                parent = Some(p);
                break;
            }
            up = scene.parent[a];
        }
        if let Some(other) = joints.iter().find(|j| j.name == name) {
            return Err(Error::malformed(format!(
                "skin {index}: nodes {} and {n} are both called '{name}' (joints need distinct names)",
                other.node
            )));
        }
        joints.push(SkinJoint {
            name,
            node: n,
            parent,
            bind,
        });
    }
    let roots: Vec<&str> = joints
        .iter()
        .filter(|j| j.parent.is_none())
        .map(|j| j.name.as_str())
        .collect();
    if roots.len() > 1 {
        return Err(Error::malformed(format!(
            "skin {index} has {} root joints ({}); a skeleton needs one root (parent them under one joint)",
            roots.len(),
            roots.join(", ")
        )));
    }
    // The skinned primitives' vertices and triangles.
    let rest_positions = (!skin.given_inverse_bind).then(|| scene.evaluate(None, 0.0));
    let mut positions = Vec::new();
    let mut influences = Vec::new();
    let mut triangles = Vec::new();
    let mut offset = 0usize;
    for part in &scene.parts {
        let count = part.positions.len();
        let range = offset..offset + count;
        offset += count;
        if part.skin != Some(index) {
            continue;
        }
        let base = positions.len() as u32;
        match &rest_positions {
            Some(all) => positions.extend(all[range.clone()].iter().map(|p| DVec3::from(p.map(f64::from)))),
            None => positions.extend(part.positions.iter().map(|p| p.as_dvec3())),
        }
        for vertex in &part.influences {
            influences.push(
                vertex
                    .iter()
                    .map(|&(slot, w)| (position_of_node[&skin.joints[slot]] as u32, w as f64))
                    .collect(),
            );
        }
        triangles.extend(
            scene
                .triangles
                .iter()
                .filter(|t| range.contains(&(t[0] as usize)))
                .map(|t| t.map(|v| v - range.start as u32 + base)),
        );
    }
    if positions.is_empty() {
        return Err(Error::invalid(format!(
            "skin {index} is used by no mesh of the scene (no bind-pose mesh to take weights from)"
        )));
    }
    if let Some(bad) = positions.iter().position(|p| !p.is_finite()) {
        return Err(Error::malformed(format!("skin {index}: vertex {bad} is not finite")));
    }
    Ok(GltfSkin {
        index,
        joints,
        positions,
        triangles,
        influences,
    })
}
