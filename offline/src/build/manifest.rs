//! The build manifest: a TOML file naming a character and the clips to put in its pack.
//!
//! ```toml
//! [character]
//! name = "horse"
//! weld = true                      # optional (default: on for glTF sources, off for OBJ)
//!
//! [[clip]]
//! name = "gallop"
//! source = { gltf = "Horse.glb", animation = "horse_A_" }   # or { obj = "frames/*.obj" }
//! fps = 30                         # bake / playback rate (default 30)
//! loop = true                      # default false
//! frames = [0, 47]                 # optional inclusive range of baked frames
//! ```
//!
//! A clip may also be a MoCap clip driving the character's rig (`source = { bvh = "dance.bvh" }`,
//! `deform = "learned"`, with a `[rig]` section; schema in [`crate::drive::spec`]).
//!
//! Unknown keys are errors naming the key. Relative paths are resolved against the manifest's
//! folder ([`Manifest::resolve`]), but error messages quote them as written.
//!
//! Extending: a later section (`[[edit]]`, `[[space]]`, `[transitions]`) is one new field of
//! [`Manifest`] with `#[serde(default)]` and its own type in the module that implements it, plus
//! one stage in [`crate::build`].

use crate::drive::spec::{BvhSource, RigSection};
use crate::drive::Deform;
use crate::error::{Context, Error, Result};
use crate::import::Limits;
use crate::motion::spec::{SpaceEntry, TransitionsSection};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Frame rate used when a clip does not give one.
pub const DEFAULT_FPS: f32 = 30.0;

/// Highest frame rate a clip may ask for (a glTF bake at 1e9 fps would allocate without end).
pub const MAX_FPS: f32 = 1000.0;

/// A parsed manifest, with the folder its relative paths resolve against.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub character: CharacterSection,
    /// The clips, in pack order.
    #[serde(rename = "clip", default)]
    pub clips: Vec<ClipEntry>,
    /// The character's rig, for skeleton-driven clips ([`crate::drive::spec`]).
    #[serde(default)]
    pub rig: Option<RigSection>,
    /// Space-time edits producing new clips ([`crate::edit::spec`]).
    #[serde(rename = "edit", default)]
    pub edits: Vec<crate::edit::spec::EditEntry>,
    /// Parametric spaces (`[[space]]`, see [`crate::motion::spec`]).
    #[serde(rename = "space", default)]
    pub spaces: Vec<SpaceEntry>,
    /// Transition settings (`[transitions]`); without it the pack has no transitions.
    #[serde(default)]
    pub transitions: Option<TransitionsSection>,
    /// What one source may make the build allocate (`[limits]`; defaults in [`Limits`]).
    #[serde(default)]
    pub limits: Limits,
    /// Folder of the manifest file (empty for a manifest parsed from a string).
    #[serde(skip)]
    pub base_dir: PathBuf,
}

/// `[character]`: what the pack is called and how its topology is prepared.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CharacterSection {
    pub name: String,
    /// Weld coincident positions into one vertex. Default: on when any clip comes from glTF.
    pub weld: Option<bool>,
    /// Largest distance (in the source's units, after node transforms) between two vertices
    /// that are welded, in every frame. Default: 1e-5 of the bounding-box diagonal.
    pub weld_tolerance: Option<f32>,
    /// glTF only: the meshes (by name) that form the character. Default: every mesh of the scene.
    pub meshes: Option<Vec<String>>,
    /// Largest vertex error of the packed clips as a fraction of the bounding-box diagonal of
    /// all frames; 0 keeps the lossless u16 grid. Default: [`crate::codec::DEFAULT_TOLERANCE`].
    pub tolerance: Option<f32>,
    /// Store the learned bases the `[[edit]]` entries used in the pack, for `surfpack edit` to
    /// reuse later. Default false: the runtime never reads them.
    pub keep_bases: Option<bool>,
    /// Keep the source's texture coordinates when it has no texture for them to sample. Default
    /// false: they are dropped, as gltfpack drops unused vertex attributes (its `-kv` keeps them).
    pub keep_uvs: Option<bool>,
    /// Keep the source's own render vertices, one per file vertex in the file's order (for a
    /// point cache exported with `--source-layout` to drive the source mesh). Default false:
    /// corners that repeat a vertex with the same attributes share one render vertex, numbered
    /// in order of use, as gltfpack reindexes (smaller render layouts).
    pub keep_source_vertices: Option<bool>,
    /// Grid step of the texture coordinates, in texels of the texture: each moves by at most
    /// half of it (a sixteenth of a texel by default; gltfpack's 12 bits are a quarter of a
    /// texel of a 1024 image), and on the grid they take a byte or two each instead of eight. 0
    /// keeps them exactly. Default [`crate::encode::texture_coordinates::DEFAULT_UV_STEP`].
    pub uv_step: Option<f32>,
    /// Keep the source texture's own bytes. Default false: a PNG texture is stored as lossless
    /// WebP when that is smaller, with exactly the same pixels
    /// ([`crate::codec::texture::lossless_webp`]); a JPEG always stays as it is.
    pub keep_texture_encoding: Option<bool>,
}

/// One `[[clip]]` entry.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClipEntry {
    /// Clip name in the pack. For a glTF source it defaults to the animation's name.
    pub name: Option<String>,
    pub source: Source,
    /// Playback rate, and the rate glTF animations are baked at.
    pub fps: Option<f32>,
    #[serde(rename = "loop", default)]
    pub looping: bool,
    /// Inclusive range of frames to keep (after baking).
    pub frames: Option<[usize; 2]>,
    /// How a skeleton-driven clip deforms the reference mesh (BVH sources only; default learned).
    pub deform: Option<Deform>,
}

/// A clip source as written: `{ obj = "frames/*.obj" }` or `{ gltf = "file.glb", animation =
/// "name" }`. Parsed as this table first so an unknown key is named, then checked into a
/// [`Source`].
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct SourceSpec {
    /// A directory of OBJ files or a glob pattern; one file per frame in natural order.
    obj: Option<String>,
    gltf: Option<String>,
    animation: Option<String>,
    /// A MoCap clip driving the `[rig]`.
    bvh: Option<String>,
    map: Option<std::collections::BTreeMap<String, String>>,
}

/// Where a clip's frames come from.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(try_from = "SourceSpec")]
pub enum Source {
    /// A folder of OBJ files or a glob pattern; one file per frame in natural order.
    Obj { obj: String },
    /// A glTF 2.0 file (`.gltf` or `.glb`). Without `animation` every animation of the file
    /// becomes a clip named after it.
    Gltf { gltf: String, animation: Option<String> },
    /// A BVH MoCap clip retargeted onto the `[rig]` and driving it (paper section V-A).
    Bvh(BvhSource),
}

impl TryFrom<SourceSpec> for Source {
    type Error = String;

    fn try_from(spec: SourceSpec) -> Result<Source, String> {
        if let Some(bvh) = spec.bvh {
            if spec.obj.is_some() || spec.gltf.is_some() || spec.animation.is_some() {
                return Err("a bvh source has only 'bvh' and 'map'".into());
            }
            return Ok(Source::Bvh(BvhSource {
                bvh,
                map: spec.map.unwrap_or_default(),
            }));
        }
        if spec.map.is_some() {
            return Err("source key 'map' only applies to a bvh source".into());
        }
        match (spec.obj, spec.gltf) {
            (Some(_), None) if spec.animation.is_some() => {
                Err("source key 'animation' only applies to a gltf source".into())
            }
            (Some(obj), None) => Ok(Source::Obj { obj }),
            (None, Some(gltf)) => Ok(Source::Gltf {
                gltf,
                animation: spec.animation,
            }),
            (Some(_), Some(_)) => Err("a source has either 'obj' or 'gltf', not both".into()),
            (None, None) => {
                Err("a source needs 'obj' (a folder or glob of OBJ files), 'gltf' (a .gltf/.glb file) or 'bvh' (a MoCap clip for the [rig])".into())
            }
        }
    }
}

impl Source {
    /// The path as written in the manifest.
    pub fn path(&self) -> &str {
        match self {
            Source::Obj { obj } => obj,
            Source::Gltf { gltf, .. } => gltf,
            Source::Bvh(b) => &b.bvh,
        }
    }

    /// Whether the clip is skeleton-driven.
    pub fn is_bvh(&self) -> bool {
        matches!(self, Source::Bvh(_))
    }
}

impl ClipEntry {
    pub fn fps(&self) -> f32 {
        self.fps.unwrap_or(DEFAULT_FPS)
    }

    /// A label for error messages: the name, or the source path.
    pub fn label(&self) -> String {
        match &self.name {
            Some(n) => format!("clip '{n}'"),
            None => format!("clip from '{}'", self.source.path()),
        }
    }
}

impl Manifest {
    /// Reads and checks a manifest file.
    pub fn load(path: &Path) -> Result<Manifest> {
        let text = crate::import::read_text(path).context("cannot read the manifest")?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Manifest::parse(&text, &base).with_context(|| format!("manifest {}", path.display()))
    }

    /// The manifest a source file or folder stands for on its own (`surfpack build Fox.glb`): the
    /// character named after the file, and one clip per animation of a glTF (`.gltf`, `.glb`)
    /// or one clip of a folder or glob of OBJ frames, with every other setting at its default.
    pub fn for_source(source: &Path) -> Result<Manifest> {
        let name = source
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .filter(|s| !s.is_empty())
            .unwrap_or_else(|| "character".into());
        let ext = source.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        let quoted = |s: &str| toml::Value::String(s.to_string()).to_string();
        let path = source.to_string_lossy();
        let clip = match ext.as_deref() {
            Some("glb" | "gltf") => format!("source = {{ gltf = {} }}", quoted(&path)),
            _ if source.is_dir() || path.contains(['*', '?', '[']) => {
                format!("name = {}\nsource = {{ obj = {} }}", quoted(&name), quoted(&path))
            }
            _ => {
                return Err(Error::invalid(format!(
                    "{} is not a manifest (.toml), a glTF file (.glb, .gltf) or a folder of OBJ frames",
                    source.display()
                )))
            }
        };
        let text = format!("[character]\nname = {}\n\n[[clip]]\n{clip}\n", quoted(&name));
        let base = std::env::current_dir().unwrap_or_default();
        Manifest::parse(&text, &base).with_context(|| format!("the one-shot manifest of {}", source.display()))
    }

    /// Parses manifest text; relative paths will resolve against `base_dir`.
    pub fn parse(text: &str, base_dir: &Path) -> Result<Manifest> {
        let mut manifest: Manifest = toml::from_str(text).map_err(|e| Error::invalid(format!("{e}")))?;
        manifest.base_dir = base_dir.to_path_buf();
        manifest.check()?;
        Ok(manifest)
    }

    /// Resolves a path written in the manifest against the manifest's folder.
    pub fn resolve(&self, written: &str) -> PathBuf {
        let p = Path::new(written);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base_dir.join(p)
        }
    }

    /// Whether positions get welded: the explicit setting, else on when any clip is glTF.
    pub fn weld(&self) -> bool {
        self.character
            .weld
            .unwrap_or_else(|| self.clips.iter().any(|c| matches!(c.source, Source::Gltf { .. })))
    }

    /// The clips' error tolerance: the explicit setting, else [`crate::codec::DEFAULT_TOLERANCE`].
    pub fn tolerance(&self) -> f32 {
        self.character.tolerance.unwrap_or(crate::codec::DEFAULT_TOLERANCE)
    }

    /// Whether the edits' learned bases go into the pack (default no).
    pub fn keep_bases(&self) -> bool {
        self.character.keep_bases.unwrap_or(false)
    }

    /// Whether texture coordinates stay in the pack when the source has no texture (default no).
    pub fn keep_uvs(&self) -> bool {
        self.character.keep_uvs.unwrap_or(false)
    }

    /// Whether the render layout keeps the source's own vertices (default no: merged).
    pub fn keep_source_vertices(&self) -> bool {
        self.character.keep_source_vertices.unwrap_or(false)
    }

    /// The texture coordinates' grid step in texels (0: exact).
    pub fn uv_step(&self) -> f32 {
        self.character
            .uv_step
            .unwrap_or(crate::encode::texture_coordinates::DEFAULT_UV_STEP)
    }

    /// Whether the texture keeps the source's bytes (default no: a PNG becomes a smaller
    /// lossless WebP where there is one).
    pub fn keep_texture_encoding(&self) -> bool {
        self.character.keep_texture_encoding.unwrap_or(false)
    }

    fn check(&self) -> Result<()> {
        if self.character.name.trim().is_empty() {
            return Err(Error::invalid("[character] name is empty"));
        }
        if self.clips.is_empty() {
            return Err(Error::invalid("no [[clip]] entries: a pack needs at least one clip"));
        }
        if let Some(t) = self.character.weld_tolerance {
            if !(t.is_finite() && t >= 0.0) {
                return Err(Error::invalid(format!(
                    "[character] weld_tolerance = {t} must be a finite number >= 0"
                )));
            }
        }
        if let Some(t) = self.character.tolerance {
            if !(t.is_finite() && (0.0..0.1).contains(&t)) {
                return Err(Error::invalid(format!(
                    "[character] tolerance = {t} must be a number in [0, 0.1) (a fraction of the bounding-box diagonal)"
                )));
            }
        }
        if let Some(step) = self.character.uv_step {
            if !(step.is_finite() && (0.0..=1.0).contains(&step)) {
                return Err(Error::invalid(format!(
                    "[character] uv_step = {step} must be a number of texels in [0, 1] (0 keeps the texture coordinates exactly)"
                )));
            }
        }
        for (i, clip) in self.clips.iter().enumerate() {
            let label = format!("[[clip]] #{} ({})", i + 1, clip.label());
            if let Some(fps) = clip.fps {
                if !(fps.is_finite() && fps > 0.0 && fps <= MAX_FPS) {
                    return Err(Error::invalid(format!(
                        "{label}: fps = {fps} must be a positive number of at most {MAX_FPS}"
                    )));
                }
            }
            if let Some([a, b]) = clip.frames {
                if a > b {
                    return Err(Error::invalid(format!(
                        "{label}: frames = [{a}, {b}] is empty (first > last)"
                    )));
                }
            }
            if clip.name.is_none() && matches!(clip.source, Source::Obj { .. }) {
                return Err(Error::invalid(format!("{label}: an OBJ clip needs a name")));
            }
            if clip.source.is_bvh() {
                if clip.name.is_none() {
                    return Err(Error::invalid(format!("{label}: a bvh clip needs a name")));
                }
                if self.rig.is_none() {
                    return Err(Error::invalid(format!(
                        "{label}: a bvh clip drives the character's rig, and the manifest has no [rig] section"
                    )));
                }
            } else if let Some(deform) = clip.deform {
                return Err(Error::invalid(format!(
                    "{label}: deform = \"{}\" applies to bvh clips only",
                    deform.name()
                )));
            }
            if clip.name.as_deref().is_some_and(|n| n.trim().is_empty()) {
                return Err(Error::invalid(format!("{label}: name is empty")));
            }
        }
        if let Some(rig) = &self.rig {
            // Captured clips' names are known when every one names itself.
            let captured: Option<Vec<String>> = self
                .clips
                .iter()
                .filter(|c| !c.source.is_bvh())
                .map(|c| c.name.clone())
                .collect();
            rig.check(captured.as_deref())?;
        }
        crate::edit::spec::check_entries(&self.edits)?;
        // Clip names are known here only when every clip names itself.
        let names: Option<Vec<String>> = self.clips.iter().map(|c| c.name.clone()).collect();
        // Edited clips can be space sources too.
        let names = names.map(|mut n| {
            n.extend(self.edits.iter().map(|e| e.output.clone()));
            n
        });
        for space in &self.spaces {
            space.check(names.as_deref())?;
            // Motions are requested by name: a space and a clip may not share one.
            if names.as_ref().is_some_and(|n| n.contains(&space.name)) {
                return Err(Error::invalid(format!(
                    "[[space]] '{}' has the name of a clip; motions are requested by name, so each needs its own",
                    space.name
                )));
            }
        }
        if let Some(i) =
            (1..self.spaces.len()).find(|&i| self.spaces[..i].iter().any(|s| s.name == self.spaces[i].name))
        {
            return Err(Error::invalid(format!(
                "two [[space]] entries are named '{}'",
                self.spaces[i].name
            )));
        }
        if let Some(t) = &self.transitions {
            t.check()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
[character]
name = "horse"
weld = true

[[clip]]
name = "gallop"
source = { gltf = "Horse.glb", animation = "horse_A_" }
fps = 30
loop = true
frames = [0, 47]

[[clip]]
name = "walk"
source = { obj = "frames/*.obj" }
"#;

    #[test]
    fn parses_the_documented_example() {
        let m = Manifest::parse(GOOD, Path::new("/data")).unwrap();
        assert_eq!(m.character.name, "horse");
        assert_eq!(m.clips.len(), 2);
        assert_eq!(m.clips[0].frames, Some([0, 47]));
        assert!(m.clips[0].looping);
        assert!(!m.clips[1].looping);
        assert_eq!(m.clips[1].fps(), DEFAULT_FPS);
        assert_eq!(
            m.clips[0].source,
            Source::Gltf {
                gltf: "Horse.glb".into(),
                animation: Some("horse_A_".into())
            }
        );
        assert_eq!(m.resolve("frames/*.obj"), Path::new("/data/frames/*.obj"));
        assert_eq!(m.resolve("/abs/x.obj"), Path::new("/abs/x.obj"));
    }

    #[test]
    fn unknown_keys_are_named() {
        let text = GOOD.replace("weld = true", "weld = true\nwled_tolerance = 2");
        let err = Manifest::parse(&text, Path::new("")).unwrap_err();
        assert_eq!(err.kind(), crate::ErrorKind::Invalid);
        let err = err.to_string();
        assert!(err.contains("wled_tolerance"), "{err}");
        let text = GOOD.replace("loop = true", "looping = true");
        let err = Manifest::parse(&text, Path::new("")).unwrap_err().to_string();
        assert!(err.contains("looping"), "{err}");
        let text = format!("{GOOD}\n[transitionz]\nx = 1\n");
        let err = Manifest::parse(&text, Path::new("")).unwrap_err().to_string();
        assert!(err.contains("transitionz"), "{err}");
    }

    #[test]
    fn bad_source_names_the_key() {
        let text = GOOD.replace("{ obj = \"frames/*.obj\" }", "{ fbx = \"walk.fbx\" }");
        let err = Manifest::parse(&text, Path::new("")).unwrap_err().to_string();
        assert!(err.contains("fbx"), "{err}");
        let text = GOOD.replace("{ obj = \"frames/*.obj\" }", "{ obj = \"f/\", animation = \"x\" }");
        let err = format!("{:#}", Manifest::parse(&text, Path::new("")).unwrap_err());
        assert!(err.contains("'animation' only applies to a gltf source"), "{err}");
    }

    #[test]
    fn bad_values_are_refused() {
        let err = Manifest::parse(&GOOD.replace("fps = 30", "fps = -2"), Path::new("")).unwrap_err();
        assert_eq!(err.kind(), crate::ErrorKind::Invalid);
        let err = err.to_string();
        assert!(err.contains("fps = -2"), "{err}");
        let err = Manifest::parse(&GOOD.replace("[0, 47]", "[9, 3]"), Path::new(""))
            .unwrap_err()
            .to_string();
        assert!(err.contains("frames = [9, 3]"), "{err}");
        let err = Manifest::parse("[character]\nname = \"x\"\n", Path::new(""))
            .unwrap_err()
            .to_string();
        assert!(err.contains("no [[clip]]"), "{err}");
    }

    #[test]
    fn keep_texture_encoding_is_a_boolean_off_by_default() {
        assert!(!Manifest::parse(GOOD, Path::new("")).unwrap().keep_texture_encoding());
        let kept = GOOD.replace("weld = true", "weld = true\nkeep_texture_encoding = true");
        assert!(Manifest::parse(&kept, Path::new("")).unwrap().keep_texture_encoding());
        let wrong = GOOD.replace("weld = true", "weld = true\nkeep_texture_encoding = \"png\"");
        let err = Manifest::parse(&wrong, Path::new("")).unwrap_err();
        assert_eq!(err.kind(), crate::ErrorKind::Invalid);
        let err = err.to_string();
        assert!(
            err.contains("keep_texture_encoding") && err.contains("expected a boolean"),
            "{err}"
        );
    }

    #[test]
    fn weld_defaults_on_for_gltf_only() {
        let obj_only = "[character]\nname = \"x\"\n[[clip]]\nname = \"a\"\nsource = { obj = \"f/\" }\n";
        assert!(!Manifest::parse(obj_only, Path::new("")).unwrap().weld());
        let gltf = "[character]\nname = \"x\"\n[[clip]]\nsource = { gltf = \"Fox.glb\" }\n";
        assert!(Manifest::parse(gltf, Path::new("")).unwrap().weld());
    }
}

#[cfg(test)]
/// The `[[space]]` and `[transitions]` sections (`crate::motion::spec`) as the manifest reads them.
mod motion_sections {
    use super::Manifest;
    use crate::motion::spec::OneOrTwo;
    use std::path::Path;

    const BASE: &str = "[character]\nname = \"fox\"\n[[clip]]\nname = \"walk\"\nsource = { obj = \"w/\" }\n[[clip]]\nname = \"run\"\nsource = { obj = \"r/\" }\n";

    #[test]
    fn parses_the_issue_example() {
        let text = format!(
            "{BASE}[[space]]\nname = \"locomotion\"\nclips = [\"walk\", \"run\"]\nparameter = \"speed\"\nvalues = [1.2, 3.5]\nunit = \"m/s\"\n[transitions]\nwindow = 5\ncandidates = 4\nseamless_below = 0.8\nseamless_frames = 8\n"
        );
        let m = Manifest::parse(&text, Path::new("")).unwrap();
        assert_eq!(m.spaces.len(), 1);
        assert_eq!(m.spaces[0].grid(), [2, 1]);
        assert!(m.spaces[0].nonlinear);
        assert_eq!(m.spaces[0].unit, Some(OneOrTwo::One("m/s".to_string())));
        let t = m.transitions.unwrap();
        assert_eq!((t.window, t.candidates, t.seamless_below), (5, 4, 0.8));
        assert_eq!(t.seamless_frames, Some(8));
    }

    #[test]
    fn mistakes_are_named() {
        let cases = [
            (
                "clips = [\"walk\", \"swim\"]\nparameter = \"speed\"",
                "no [[clip]] named 'swim'",
            ),
            ("clips = [\"walk\"]\nparameter = \"speed\"", "needs at least 2 clips"),
            (
                "clips = [\"walk\", \"run\"]\nparameter = \"mood\"",
                "parameter 'mood' cannot be measured",
            ),
            (
                "clips = [\"walk\", \"run\"]\nparameter = \"speed\"\nvalues = [1.0]",
                "1 values for 2 clips",
            ),
            (
                "clips = [\"walk\", \"run\"]\nparameter = \"speed\"\ngrid = [3, 1]",
                "grid = [3, 1]",
            ),
            (
                "clips = [\"walk\", \"run\"]\nparameter = \"speed\"\nspeeed = 1",
                "speeed",
            ),
            (
                "clips = [\"walk\", \"run\"]\nparameter = \"speed\"\nunit = [\"m/s\", \"deg\"]",
                "does not have 1 entry(s), one per parameter",
            ),
        ];
        for (body, expected) in cases {
            let text = format!("{BASE}[[space]]\nname = \"s\"\n{body}\n");
            let err = format!("{:#}", Manifest::parse(&text, Path::new("")).unwrap_err());
            assert!(err.contains(expected), "{body}: {err}");
        }
        let text = format!("{BASE}[transitions]\nwindow = 0\n");
        let err = format!("{:#}", Manifest::parse(&text, Path::new("")).unwrap_err());
        assert!(err.contains("window must be at least 1"), "{err}");
        let text = format!("{BASE}[transitions]\nseamless_frames = 0\n");
        let err = format!("{:#}", Manifest::parse(&text, Path::new("")).unwrap_err());
        assert!(err.contains("seamless_frames must be at least 1"), "{err}");
    }
}

/// Limits the manifest enforces before anything is imported or allocated.
#[cfg(test)]
mod limits {
    use super::Manifest;
    use crate::ErrorKind;
    use std::path::Path;

    const BASE: &str = "[character]\nname = \"c\"\n[[clip]]\nname = \"walk\"\nsource = { obj = \"w/\" }\n";

    fn refused(text: &str, says: &str) {
        let err = Manifest::parse(text, Path::new("")).unwrap_err();
        assert_eq!(err.kind(), ErrorKind::Invalid, "{err}");
        assert!(err.to_string().contains(says), "expected '{says}' in: {err}");
    }

    #[test]
    fn absurd_rates_and_windows_are_refused() {
        refused(
            &BASE.replace("name = \"walk\"", "name = \"walk\"\nfps = 1e9"),
            "at most 1000",
        );
        refused(
            &format!("{BASE}[transitions]\nwindow = 100000\n"),
            "window = 100000 is more than 1000",
        );
        refused(
            &format!("{BASE}[transitions]\ncandidates = 100000\n"),
            "candidates = 100000",
        );
    }

    #[test]
    fn a_space_may_not_take_a_clips_name() {
        let text = format!(
            "{BASE}[[clip]]\nname = \"run\"\nsource = {{ obj = \"r/\" }}\n[[space]]\nname = \"walk\"\nclips = [\"walk\", \"run\"]\nparameter = \"speed\"\n"
        );
        refused(&text, "has the name of a clip");
    }

    #[test]
    fn an_edit_with_a_nan_offset_is_refused_by_the_one_edit_check() {
        // `surfpack edit` and `build` both run `check_entries`.
        let text = format!("{BASE}[[edit]]\nclip = \"walk\"\noutput = \"lifted\"\nframe = 0\nhandle = [{{ vertices = [0] }}]\noffset = [nan, 0.0, 0.0]\n");
        refused(&text, "must be finite numbers");
    }

    #[test]
    fn limits_can_be_raised_and_name_their_key() {
        let m = Manifest::parse(&format!("{BASE}[limits]\nframes = 10\n"), Path::new("")).unwrap();
        assert_eq!(m.limits.frames, 10);
        let err = m.limits.check_clip("clip 'walk'", 11, 100).unwrap_err();
        assert!(err.to_string().contains("raise [limits] frames"), "{err}");
        refused(&format!("{BASE}[limits]\nframez = 10\n"), "framez");
    }
}
