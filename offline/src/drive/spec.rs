//! The manifest's schema for skeleton-driven clips (paper section V-A): the `[rig]` section and
//! a clip's `source = { bvh = ... }` and `deform`.
//!
//! ```toml
//! [rig]
//! reference = { obj = "perf/rest.obj" }     # or { clip = "walk", frame = 0 }
//! skeleton = { bvh = "perf/rig.bvh" }       # its zero pose placed in the reference mesh; or
//!                                           # { gltf = "perf/rig.glb", skin = 0 }: a skin's
//!                                           # joints in its bind pose (skin optional with one);
//!                                           # optional scale = 0.01 (mesh units per file unit)
//! weights = "bone-heat"                     # or "gltf": the skin's weights, matched onto the
//!                                           # reference by position (needs skeleton = { gltf })
//! map = { "Hip" = "hips" }                  # optional: skeleton joint -> humanoid role
//! variance = 0.95                           # optional: of the captured clips' space kept
//! poses = { walk = "perf/walk.bvh" }         # optional: a captured clip's skeleton track
//! constraints = { fraction = 0.15, min_weight = 0.9, bone_margin = 0.2, weight = 10.0 }  # optional
//!
//! [[clip]]
//! name = "dance"
//! source = { bvh = "dance.bvh" }            # optional: map = { "LeftUpLeg" = "upper_leg_l" }
//! deform = "learned"                        # "learned" (default) | "laplacian" | "lbs" | "learned-world" | "learned-skinned"
//! fps = 30
//! ```
//!
//! Every other `[[clip]]` (OBJ or glTF) is a captured clip of the character: the learned space
//! comes from all of their frames.

use std::collections::BTreeMap;

use serde::Deserialize;

use super::constraints::ConstraintRule;
use super::skeleton_driver::DEFAULT_CONSTRAINT_WEIGHT;
use crate::edit::basis::DEFAULT_VARIANCE;
use crate::error::{Error, Result};

/// The `[rig]` section.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigSection {
    pub reference: ReferenceSpec,
    pub skeleton: SkeletonSpec,
    #[serde(default)]
    pub weights: WeightsSpec,
    /// Skeleton joint name -> humanoid role, ahead of the automatic conventions.
    #[serde(default)]
    pub map: BTreeMap<String, String>,
    /// Fraction of the captured clips' variance the learned space keeps.
    pub variance: Option<f64>,
    #[serde(default)]
    pub constraints: ConstraintSpec,
    /// Captured clip name -> a BVH of the skeleton's poses during that capture, frame for frame
    /// (the capture's skeleton tracking): the pose corrective learns from these clips.
    #[serde(default)]
    pub poses: BTreeMap<String, String>,
}

/// The reference mesh: an OBJ file, or one frame of a captured clip.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(try_from = "ReferenceKeys")]
pub enum ReferenceSpec {
    Obj { obj: String },
    Clip { clip: String, frame: usize },
}

/// `reference` as written, checked into a [`ReferenceSpec`] so a wrong key is named.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct ReferenceKeys {
    obj: Option<String>,
    clip: Option<String>,
    frame: Option<usize>,
}

impl TryFrom<ReferenceKeys> for ReferenceSpec {
    type Error = String;

    fn try_from(k: ReferenceKeys) -> Result<ReferenceSpec, String> {
        match (k.obj, k.clip, k.frame) {
            (Some(obj), None, None) => Ok(ReferenceSpec::Obj { obj }),
            (None, Some(clip), frame) => Ok(ReferenceSpec::Clip {
                clip,
                frame: frame.unwrap_or(0),
            }),
            _ => Err("reference is { obj = \"rest.obj\" } or { clip = \"name\", frame = N }".into()),
        }
    }
}

/// The rig's skeleton: a BVH file whose zero pose sits in the reference mesh, or a glTF skin in
/// its bind pose.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(try_from = "SkeletonKeys")]
pub struct SkeletonSpec {
    pub source: SkeletonSource,
    /// Mesh units per file unit (default 1).
    pub scale: Option<f64>,
}

/// Where the rig's joints come from.
#[derive(Debug, Clone, PartialEq)]
pub enum SkeletonSource {
    /// A BVH file's zero pose.
    Bvh(String),
    /// A glTF skin's joints in their bind pose; `skin` picks one of several.
    Gltf { gltf: String, skin: Option<usize> },
}

impl SkeletonSpec {
    /// `{ bvh = "path" }`, scale 1.
    pub fn bvh(path: &str) -> SkeletonSpec {
        SkeletonSpec {
            source: SkeletonSource::Bvh(path.into()),
            scale: None,
        }
    }

    /// The file as written.
    pub fn file(&self) -> &str {
        match &self.source {
            SkeletonSource::Bvh(p) | SkeletonSource::Gltf { gltf: p, .. } => p,
        }
    }
}

/// `skeleton` as written, checked into a [`SkeletonSpec`] so a wrong key is named.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct SkeletonKeys {
    bvh: Option<String>,
    gltf: Option<String>,
    skin: Option<usize>,
    scale: Option<f64>,
}

impl TryFrom<SkeletonKeys> for SkeletonSpec {
    type Error = String;

    fn try_from(k: SkeletonKeys) -> Result<SkeletonSpec, String> {
        let source = match (k.bvh, k.gltf, k.skin) {
            (Some(bvh), None, None) => SkeletonSource::Bvh(bvh),
            (None, Some(gltf), skin) => SkeletonSource::Gltf { gltf, skin },
            (Some(_), None, Some(_)) => return Err("skeleton key 'skin' only applies to { gltf = ... }".into()),
            _ => {
                return Err(
                    "skeleton is { bvh = \"rig.bvh\" } or { gltf = \"rig.glb\", skin = N } (skin optional; scale = S for either)"
                        .into(),
                )
            }
        };
        Ok(SkeletonSpec { source, scale: k.scale })
    }
}

/// Where the skinning weights come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WeightsSpec {
    /// Bone-heat weights on the reference mesh ([`crate::rig::weights`]).
    #[default]
    BoneHeat,
    /// The glTF skin's own weights (needs `skeleton = { gltf = ... }`), carried onto the
    /// reference mesh by position ([`crate::rig::gltf_weights`]).
    Gltf,
}

/// Overrides of the automatic constraint rule ([`ConstraintRule`]) and the constraints' weight.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintSpec {
    pub fraction: Option<f64>,
    pub min_weight: Option<f64>,
    pub bone_margin: Option<f64>,
    pub weight: Option<f64>,
}

/// A clip source `{ bvh = "dance.bvh", map = { ... } }`: a MoCap clip retargeted onto the rig.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BvhSource {
    pub bvh: String,
    /// Source joint name -> humanoid role, ahead of the automatic conventions.
    pub map: BTreeMap<String, String>,
}

impl BvhSource {
    /// The map as (joint, role) pairs.
    pub fn overrides(&self) -> Vec<(String, String)> {
        pairs(&self.map)
    }
}

fn pairs(map: &BTreeMap<String, String>) -> Vec<(String, String)> {
    map.iter().map(|(j, r)| (j.clone(), r.clone())).collect()
}

impl RigSection {
    /// The skeleton map as (joint, role) pairs.
    pub fn overrides(&self) -> Vec<(String, String)> {
        pairs(&self.map)
    }

    pub fn variance(&self) -> f64 {
        self.variance.unwrap_or(DEFAULT_VARIANCE)
    }

    pub fn rule(&self) -> ConstraintRule {
        let d = ConstraintRule::default();
        let c = &self.constraints;
        ConstraintRule {
            min_weight: c.min_weight.unwrap_or(d.min_weight),
            bone_margin: c.bone_margin.unwrap_or(d.bone_margin),
            fraction: c.fraction.unwrap_or(d.fraction),
        }
    }

    pub fn constraint_weight(&self) -> f64 {
        self.constraints.weight.unwrap_or(DEFAULT_CONSTRAINT_WEIGHT)
    }

    /// Checks the settings' ranges; `captured` are the names of the captured clips when known.
    pub fn check(&self, captured: Option<&[String]>) -> Result<()> {
        let bad = |what: String| Err(Error::invalid(format!("[rig] {what}")));
        if let Some(s) = self.skeleton.scale {
            if !(s.is_finite() && s > 0.0) {
                return bad(format!("skeleton scale = {s} must be a positive number"));
            }
        }
        if self.weights == WeightsSpec::Gltf && !matches!(self.skeleton.source, SkeletonSource::Gltf { .. }) {
            return bad(format!(
                "weights = \"gltf\" takes the glTF skin's weights, so it needs skeleton = {{ gltf = \"rig.glb\" }} (the skeleton is '{}')",
                self.skeleton.file()
            ));
        }
        if let Some(v) = self.variance {
            if !(v > 0.0 && v <= 1.0) {
                return bad(format!("variance = {v} must be in (0, 1]"));
            }
        }
        let c = &self.constraints;
        let ranges = [
            ("fraction", c.fraction, 0.0, 1.0),
            ("min_weight", c.min_weight, 0.0, 1.0),
            ("bone_margin", c.bone_margin, 0.0, 0.5),
        ];
        for (key, value, low, high) in ranges {
            if let Some(v) = value {
                if !(v > low && v <= high) {
                    return bad(format!("constraints {key} = {v} must be in ({low}, {high}]"));
                }
            }
        }
        if let Some(w) = c.weight {
            if !(w.is_finite() && w > 0.0) {
                return bad(format!("constraints weight = {w} must be a positive number"));
            }
        }
        if let Some(names) = captured {
            if let Some(clip) = self.poses.keys().find(|c| !names.contains(c)) {
                return bad(format!(
                    "poses.{clip}: no captured [[clip]] (OBJ or glTF) has that name"
                ));
            }
        }
        if let (ReferenceSpec::Clip { clip, .. }, Some(names)) = (&self.reference, captured) {
            if !names.contains(clip) {
                return bad(format!(
                    "reference = {{ clip = \"{clip}\" }}: no captured [[clip]] (OBJ or glTF) has that name"
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_both_references_and_the_overrides() {
        let rig: RigSection = toml::from_str(
            "reference = { obj = \"rest.obj\" }\nskeleton = { bvh = \"rig.bvh\", scale = 0.01 }\nmap = { Hip = \"hips\" }\nconstraints = { fraction = 0.2 }\n",
        )
        .unwrap();
        assert_eq!(rig.reference, ReferenceSpec::Obj { obj: "rest.obj".into() });
        assert_eq!(rig.skeleton.scale, Some(0.01));
        assert_eq!(rig.skeleton.source, SkeletonSource::Bvh("rig.bvh".into()));
        assert_eq!(rig.weights, WeightsSpec::BoneHeat);
        assert_eq!(rig.overrides(), [("Hip".to_string(), "hips".to_string())]);
        assert_eq!(rig.rule().fraction, 0.2);
        assert_eq!(rig.rule().min_weight, ConstraintRule::default().min_weight);
        rig.check(None).unwrap();
        let rig: RigSection =
            toml::from_str("reference = { clip = \"walk\", frame = 3 }\nskeleton = { bvh = \"rig.bvh\" }\n").unwrap();
        assert_eq!(
            rig.reference,
            ReferenceSpec::Clip {
                clip: "walk".into(),
                frame: 3
            }
        );
        let e = rig.check(Some(&["run".to_string()])).unwrap_err().to_string();
        assert!(e.contains("no captured [[clip]]"), "{e}");
        // The captures' skeleton tracks.
        let rig: RigSection = toml::from_str(
            "reference = { obj = \"rest.obj\" }\nskeleton = { bvh = \"rig.bvh\" }\nposes = { walk = \"walk.bvh\" }\n",
        )
        .unwrap();
        assert_eq!(rig.poses.get("walk").map(String::as_str), Some("walk.bvh"));
        rig.check(Some(&["walk".to_string()])).unwrap();
        let e = rig.check(Some(&["run".to_string()])).unwrap_err().to_string();
        assert!(e.contains("poses.walk") && e.contains("no captured [[clip]]"), "{e}");
    }

    #[test]
    fn skeleton_from_bvh_or_gltf_and_its_wrong_keys() {
        let rig: RigSection = toml::from_str(
            "reference = { obj = \"rest.obj\" }\nskeleton = { gltf = \"rig.glb\", skin = 1, scale = 0.01 }\nweights = \"gltf\"\n",
        )
        .unwrap();
        assert_eq!(
            rig.skeleton.source,
            SkeletonSource::Gltf {
                gltf: "rig.glb".into(),
                skin: Some(1)
            }
        );
        assert_eq!(rig.skeleton.scale, Some(0.01));
        assert_eq!(rig.weights, WeightsSpec::Gltf);
        rig.check(None).unwrap();
        for (skeleton, says) in [
            ("{ bvh = \"a.bvh\", skin = 0 }", "'skin' only applies"),
            ("{ bvh = \"a.bvh\", gltf = \"a.glb\" }", "skeleton is { bvh"),
            ("{ gltf = \"a.glb\", skni = 0 }", "skni"),
            ("{}", "skeleton is { bvh"),
        ] {
            let text = format!("reference = {{ obj = \"rest.obj\" }}\nskeleton = {skeleton}\n");
            let e = toml::from_str::<RigSection>(&text).unwrap_err().to_string();
            assert!(e.contains(says), "{skeleton}: {e}");
        }
    }

    #[test]
    fn bad_settings_are_named() {
        let base = "skeleton = { bvh = \"rig.bvh\" }\n";
        for (extra, says) in [
            ("weights = \"heat\"", "unknown variant `heat`"),
            ("weights = \"gltf\"", "needs skeleton = { gltf"),
            ("variance = 1.5", "variance = 1.5"),
            ("constraints = { fraction = 0 }", "fraction = 0"),
            ("constraints = { weigth = 3 }", "weigth"),
            ("reference = { obj = \"a.obj\", frame = 2 }", "reference is { obj"),
        ] {
            let reference = if extra.starts_with("reference") {
                ""
            } else {
                "reference = { obj = \"rest.obj\" }\n"
            };
            let text = format!("{base}{reference}{extra}\n");
            let e = match toml::from_str::<RigSection>(&text) {
                Ok(rig) => rig.check(None).unwrap_err().to_string(),
                Err(e) => e.to_string(),
            };
            assert!(e.contains(says), "{extra}: {e}");
        }
    }
}
