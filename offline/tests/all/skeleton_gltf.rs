//! glTF skins as the rig's skeleton and weights (`skeleton = { gltf = ... }`, `weights =
//! "gltf"`; docs/SKELETON.md "The rig"): the performer's `rig.glb` read back as its own rig, a
//! MoCap clip driven through it against the same clip through `rig.bvh` with bone-heat weights,
//! the Khronos Fox's skin carried onto its welded mesh, and every way such a rig can be wrong,
//! refused by name with an existing pack left intact. No ../shared data needed.

use crate::common;

use std::path::Path;
use std::sync::OnceLock;

use common::glb_rules::check_validator_rules;
use glam::DVec3;
use surfpack_offline::build::build_manifest;
use surfpack_offline::build::manifest::Manifest;
use surfpack_offline::drive::root_relative;
use surfpack_offline::export::obj::{obj_text, write_obj_frames, ObjFrame};
use surfpack_offline::import::bvh::Bvh;
use surfpack_offline::import::gltf::{self, load_skin, GltfOptions};
use surfpack_offline::import::weld::{default_tolerance, weld};
use surfpack_offline::performer::{CaptureOptions, Motion, Performer};
use surfpack_offline::progress::Silent;
use surfpack_offline::rig::gltf_weights::weights_by_position;
use surfpack_offline::rig::retarget::retarget;
use surfpack_offline::rig::{RigError, RigSkeleton};

fn performer() -> &'static Performer {
    static P: OnceLock<Performer> = OnceLock::new();
    P.get_or_init(|| Performer::new(2000).unwrap())
}

fn fox() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/Fox.glb")
}

/// `surfpack performer`'s rig files in `dir`: rest.obj, rig.bvh, rig.glb, and hop.bvh (MoCap of
/// a 0.15 m hop the performer was never captured doing).
fn write_performer(dir: &Path) {
    let p = performer();
    let rest: Vec<[f32; 3]> = p.mesh.positions.iter().map(|v| v.as_vec3().to_array()).collect();
    let text = obj_text(&ObjFrame {
        title: "rest",
        positions: &rest,
        uvs: None,
        triangles: p.triangles(),
    });
    std::fs::write(dir.join("rest.obj"), text).unwrap();
    std::fs::write(dir.join("rig.bvh"), p.rig_bvh()).unwrap();
    std::fs::write(dir.join("rig.glb"), p.rig_glb().unwrap()).unwrap();
    std::fs::write(dir.join("hop.bvh"), p.motion_bvh(&Motion::Jump { height: 0.15 }, 30.0)).unwrap();
}

fn manifest(skeleton: &str, weights: &str) -> String {
    format!(
        r#"
[character]
name = "performer"
tolerance = 0

[rig]
reference = {{ obj = "rest.obj" }}
skeleton = {skeleton}
weights = "{weights}"

[[clip]]
name = "hop"
source = {{ bvh = "hop.bvh" }}
deform = "lbs"
"#
    )
}

const GLTF: &str = "{ gltf = \"rig.glb\" }";
const BVH: &str = "{ bvh = \"rig.bvh\" }";

fn build(dir: &Path, text: &str, out: &Path) -> surfpack_offline::Result<surfpack_offline::build::BuildSummary> {
    let path = dir.join("rig.toml");
    std::fs::write(&path, text).unwrap();
    build_manifest(&Manifest::load(&path)?, out, &Silent)
}

fn decoded(pack_path: &Path, index: usize) -> Vec<Vec<[f32; 3]>> {
    crate::common::decoded_frames(&std::fs::read(pack_path).unwrap(), index)
}

fn diagonal(frame: &[[f32; 3]]) -> f64 {
    let (lo, hi) = frame.iter().fold((DVec3::MAX, DVec3::MIN), |(lo, hi), p| {
        let p = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        (lo.min(p), hi.max(p))
    });
    (hi - lo).length()
}

/// RMS vertex distance per frame, mean over frames, in units of `truth`'s first frame diagonal.
fn rms(truth: &[Vec<[f32; 3]>], other: &[Vec<[f32; 3]>]) -> f64 {
    let total: f64 = truth
        .iter()
        .zip(other)
        .map(|(t, o)| {
            let sum: f64 = t
                .iter()
                .zip(o)
                .map(|(a, b)| (0..3).map(|k| ((a[k] - b[k]) as f64).powi(2)).sum::<f64>())
                .sum();
            (sum / t.len() as f64).sqrt()
        })
        .sum();
    total / truth.len() as f64 / diagonal(&truth[0])
}

#[test]
fn the_performers_rig_glb_reads_back_as_its_skeleton_and_its_own_weights() {
    let p = performer();
    let bytes = p.rig_glb().unwrap();
    check_validator_rules(&bytes);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rig.glb");
    std::fs::write(&path, &bytes).unwrap();
    // An independent reader (the gltf crate) accepts it; the glTF importer, skinning the file at
    // rest through its nodes and inverse bind matrices, gives the rest mesh back.
    gltf::animation_names(&path).unwrap();
    let imported = gltf::load(&path, &GltfOptions::default()).unwrap();
    assert_eq!(imported.sequences.len(), 1);
    let worst = imported.sequences[0].frames[0]
        .iter()
        .zip(&p.mesh.positions)
        .map(|(a, b)| DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64).distance(*b))
        .fold(0.0, f64::max);
    assert!(worst < 1e-5, "rest mesh through the skin: {worst} m");

    let skin = load_skin(&path, None).unwrap();
    assert_eq!(skin.positions.len(), p.vertex_count());
    assert_eq!(skin.triangles, p.mesh.triangles);
    // The bind matrices carry rotation (the joints' frames turned along their bones).
    let turned = skin
        .joints
        .iter()
        .filter(|j| glam::DQuat::from_mat4(&j.bind).angle_between(glam::DQuat::IDENTITY) > 0.1)
        .count();
    assert!(
        turned > skin.joints.len() / 2,
        "{turned} of {} joints turned",
        skin.joints.len()
    );
    let from_glb = RigSkeleton::from_gltf_skin(&skin, 1.0).unwrap();
    let from_bvh = RigSkeleton::from_bvh(&Bvh::parse(&p.rig_bvh()).unwrap(), 1.0).unwrap();
    assert_eq!(from_glb.len(), from_bvh.len());
    for (g, b) in from_glb.joints.iter().zip(&from_bvh.joints) {
        assert_eq!(g.name, b.name);
        assert_eq!(g.parent, b.parent, "{}", g.name);
        assert!(g.rest.distance(b.rest) < 1e-5, "{}: {} vs {}", g.name, g.rest, b.rest);
        let leaf = !from_bvh.joints.iter().any(|c| c.parent == from_bvh.index(&b.name));
        if leaf {
            // No end sites in glTF: a leaf's bone continues its parent's, half as long.
            let parent = &from_glb.joints[g.parent.unwrap()];
            let expected = g.rest + (g.rest - parent.rest) * 0.5;
            assert!(g.tail.distance(expected) < 1e-12, "{}", g.name);
        } else {
            assert!(
                g.tail.distance(b.tail) < 1e-5,
                "{}: tail {} vs {}",
                g.name,
                g.tail,
                b.tail
            );
        }
    }
    // The skin's weights on the rest mesh are the performer's own (four influences each, so no
    // truncation; f32 in the file).
    let weights = weights_by_position(&p.mesh.positions, &skin.positions, &skin.influences).unwrap();
    let mut worst = 0.0f64;
    for v in 0..p.vertex_count() {
        for j in 0..from_glb.len() {
            worst = worst.max((weights.weight(v, j) - p.weights.weight(v, j)).abs());
        }
    }
    assert!(worst < 1e-6, "weights differ by {worst}");
}

/// `learned` (eq. 7 toward skinned constraints in the space of the captured walk and jump)
/// through either rig: the skin's weights choose other constraints and skin them closer to the
/// truth.
#[test]
fn learned_through_the_gltf_rig_against_the_bvh_rig() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_performer(d);
    let p = performer();
    let options = CaptureOptions::default();
    let character = p.character(
        "performer",
        vec![
            p.capture("walk", &Motion::Gait { speed: 1.4 }, &options),
            p.capture("jump", &Motion::Jump { height: 0.4 }, &options),
        ],
    );
    for seq in &character.sequences {
        write_obj_frames(&character, seq, &d.join(&seq.name), &|f| format!("{f:04}.obj")).unwrap();
    }
    let captured = "\n[[clip]]\nname = \"walk\"\nsource = { obj = \"walk/\" }\nloop = true\n\n[[clip]]\nname = \"jump\"\nsource = { obj = \"jump/\" }\n";
    let bvh = Bvh::load(&d.join("hop.bvh")).unwrap();
    let truth = p.capture_bvh("hop", &bvh, &options).unwrap();
    let mut errors = Vec::new();
    let mut frames = Vec::new();
    for (skeleton, weights) in [(GLTF, "gltf"), (BVH, "bone-heat")] {
        let text = manifest(skeleton, weights).replace("deform = \"lbs\"", "deform = \"learned\"") + captured;
        let out = d.join(format!("{weights}.pack"));
        let summary = build(d, &text, &out).unwrap();
        let names: Vec<&str> = summary.clips.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["hop", "walk", "jump"]);
        let driven = decoded(&out, 0);
        errors.push(rms(&truth.frames, &driven));
        frames.push(driven);
    }
    let between = rms(&frames[1], &frames[0]);
    eprintln!(
        "hop, learned, RMS in % of the diagonal against the truth: glTF rig {:.3}, BVH rig {:.3}; between them {:.3}",
        100.0 * errors[0],
        100.0 * errors[1],
        100.0 * between
    );
    // Measured at 2,036 vertices: glTF rig 0.961%, BVH rig 2.284%, between them 2.438%.
    assert!(errors[0] < 0.6 * errors[1], "{errors:?}");
    assert!(between < 0.04, "{between}");
}

#[test]
fn a_clip_through_the_gltf_rig_matches_the_bvh_rig_and_skins_with_the_performers_weights() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_performer(d);
    let p = performer();
    let bvh = Bvh::load(&d.join("hop.bvh")).unwrap();
    let truth = p.capture_bvh("hop", &bvh, &CaptureOptions::default()).unwrap();
    let out_gltf = d.join("gltf.pack");
    let out_bvh = d.join("bvh.pack");
    build(d, &manifest(GLTF, "gltf"), &out_gltf).unwrap();
    build(d, &manifest(BVH, "bone-heat"), &out_bvh).unwrap();
    let (gltf_frames, bvh_frames) = (decoded(&out_gltf, 0), decoded(&out_bvh, 0));
    assert_eq!(gltf_frames.len(), truth.frames.len());
    assert_eq!(bvh_frames.len(), truth.frames.len());
    // Through the glTF rig, skinning is the performer's own weights on the retargeted poses.
    let skin = load_skin(&d.join("rig.glb"), None).unwrap();
    let skeleton = RigSkeleton::from_gltf_skin(&skin, 1.0).unwrap();
    let names: Vec<&str> = skeleton.joints.iter().map(|j| j.name.as_str()).collect();
    let roles = surfpack_offline::rig::RoleMap::new(&names, &[]).unwrap();
    let samples = retarget(&bvh, &[], &skeleton, &roles, 30.0).unwrap().samples;
    for f in [0, gltf_frames.len() / 2, gltf_frames.len() - 1] {
        let skinned = p
            .weights
            .skin(&skeleton, &p.mesh.positions, &root_relative(&samples[f]));
        let worst = skinned
            .iter()
            .zip(&gltf_frames[f])
            .map(|(s, g)| s.distance(DVec3::new(g[0] as f64, g[1] as f64, g[2] as f64)))
            .fold(0.0, f64::max);
        assert!(worst < 1e-4, "frame {f}: {worst}");
    }
    // The skeleton source alone: the glTF skeleton with bone-heat weights against rig.bvh's.
    let out_mixed = d.join("mixed.pack");
    build(d, &manifest(GLTF, "bone-heat"), &out_mixed).unwrap();
    let mixed_frames = decoded(&out_mixed, 0);
    let skeleton_between = rms(&bvh_frames, &mixed_frames);
    let between = rms(&bvh_frames, &gltf_frames);
    let gltf_error = rms(&truth.frames, &gltf_frames);
    let bvh_error = rms(&truth.frames, &bvh_frames);
    let mixed_error = rms(&truth.frames, &mixed_frames);
    // Without the coat tail (bone-heat ties it to the legs, the performer to the hips).
    let body: Vec<usize> = (0..p.vertex_count())
        .filter(|v| !p.garment_vertices().contains(v))
        .collect();
    let keep = |frames: &[Vec<[f32; 3]>]| -> Vec<Vec<[f32; 3]>> {
        frames.iter().map(|f| body.iter().map(|&v| f[v]).collect()).collect()
    };
    let body_truth = keep(&truth.frames);
    let scale = diagonal(&body_truth[0]) / diagonal(&truth.frames[0]);
    let body_error = |frames: &[Vec<[f32; 3]>]| rms(&body_truth, &keep(frames)) * scale;
    eprintln!(
        "hop, lbs, RMS in % of the diagonal against the truth (all / body): glTF skeleton + skin weights {:.3} / {:.3}, rig.bvh + bone-heat {:.3} / {:.3}, glTF skeleton + bone-heat {:.3} / {:.3}",
        100.0 * gltf_error,
        100.0 * body_error(&gltf_frames),
        100.0 * bvh_error,
        100.0 * body_error(&bvh_frames),
        100.0 * mixed_error,
        100.0 * body_error(&mixed_frames),
    );
    eprintln!(
        "between the glTF and the BVH rig: {:.3}% with the skin's weights, {:.3}% both with bone-heat",
        100.0 * between,
        100.0 * skeleton_between
    );
    // Measured at 2,036 vertices (docs/SKELETON.md): the skeleton source alone changes the
    // frames by 0.17% of the diagonal (the leaves' tails: the glTF has no end sites); the skin's
    // weights are the performer's own, 0.83% from its truth against bone-heat's 3.30%.
    assert!(skeleton_between < 0.004, "{skeleton_between}");
    assert!(between < 0.05, "{between}");
    assert!(gltf_error < 0.5 * bvh_error, "{gltf_error} vs {bvh_error}");
}

/// A GLB's JSON and binary chunk.
fn split_glb(bytes: &[u8]) -> (serde_json::Value, Vec<u8>) {
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap()) as usize;
    let json_len = u32_at(12);
    let doc = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let bin_len = u32_at(20 + json_len);
    (doc, bytes[28 + json_len..28 + json_len + bin_len].to_vec())
}

fn join_glb(doc: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut json = serde_json::to_vec(doc).unwrap();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&json);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(bin);
    out
}

/// A copy of a GLB without its animations: its single clip `rest` is the nodes' rest pose.
fn without_animations(bytes: &[u8]) -> Vec<u8> {
    let (mut doc, bin) = split_glb(bytes);
    doc.as_object_mut().unwrap().remove("animations");
    join_glb(&doc, &bin)
}

#[test]
fn the_fox_skin_maps_onto_its_welded_mesh_and_a_humanoid_clip_is_refused_by_role() {
    let skin = load_skin(&fox(), None).unwrap();
    assert_eq!(skin.joints.len(), 24);
    assert_eq!(skin.positions.len(), 1728);
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The Fox's nodes rest in its bind pose, so the copy without animations is the bind mesh.
    std::fs::write(d.join("still.glb"), without_animations(&std::fs::read(fox()).unwrap())).unwrap();
    std::fs::copy(fox(), d.join("Fox.glb")).unwrap();
    let mut still = gltf::load(&d.join("still.glb"), &GltfOptions::default()).unwrap();
    let tolerance = default_tolerance(&still);
    weld(&mut still, tolerance);
    let reference: Vec<DVec3> = still.sequences[0].frames[0]
        .iter()
        .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        .collect();
    assert!(reference.len() < 1728, "welded: {}", reference.len());
    let weights = weights_by_position(&reference, &skin.positions, &skin.influences).unwrap();
    assert_eq!(weights.influences.len(), reference.len());
    for inf in &weights.influences {
        assert!((inf.iter().map(|e| e.1).sum::<f64>() - 1.0).abs() < 1e-12);
    }
    // A posed frame is not the bind mesh: refused naming a vertex and how far it is.
    let mut walk = gltf::load(
        &fox(),
        &GltfOptions {
            animation: Some("Walk".into()),
            ..Default::default()
        },
    )
    .unwrap();
    weld(&mut walk, tolerance);
    let posed: Vec<DVec3> = walk.sequences[0].frames[5]
        .iter()
        .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        .collect();
    let e = weights_by_position(&posed, &skin.positions, &skin.influences).unwrap_err();
    assert!(
        matches!(e, RigError::NotSkinMesh { nearest, .. } if nearest > 0.01),
        "{e}"
    );

    // Through the manifest: the weights map (else that error would come first), and the rig
    // fails on the humanoid roles a quadruped does not have, naming them.
    std::fs::write(
        d.join("hop.bvh"),
        performer().motion_bvh(&Motion::Jump { height: 0.15 }, 30.0),
    )
    .unwrap();
    let text = r#"
[character]
name = "fox"

[rig]
reference = { clip = "still", frame = 0 }
skeleton = { gltf = "Fox.glb" }
weights = "gltf"

[[clip]]
name = "still"
source = { gltf = "still.glb" }

[[clip]]
name = "Walk"
source = { gltf = "Fox.glb", animation = "Walk" }

[[clip]]
name = "hop"
source = { bvh = "hop.bvh" }
deform = "lbs"
"#;
    let e = format!("{:#}", build(d, text, &d.join("fox.pack")).unwrap_err());
    assert!(e.contains("joints for roles") && e.contains("are missing"), "{e}");
    assert!(e.contains("Fox.glb"), "{e}");
    // The Walk's frame 0 as the reference is not the bind pose: refused naming the rule.
    let e = format!(
        "{:#}",
        build(
            d,
            &text.replace("clip = \"still\"", "clip = \"Walk\""),
            &d.join("fox.pack")
        )
        .unwrap_err()
    );
    assert!(
        e.contains("needs the reference mesh to be the skin's bind-pose mesh"),
        "{e}"
    );
}

#[test]
fn bad_gltf_rigs_are_refused_by_name_and_the_pack_stays() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_performer(d);
    let out = d.join("kept.pack");
    build(d, &manifest(GLTF, "gltf"), &out).unwrap();
    let before = std::fs::read(&out).unwrap();
    let refused = |text: &str, says: &[&str]| {
        let e = format!("{:#}", build(d, text, &out).unwrap_err());
        for s in says {
            assert!(e.contains(s), "expected '{s}' in: {e}");
        }
        assert_eq!(std::fs::read(&out).unwrap(), before, "the pack changed: {e}");
    };
    // A glb without a skin: the exporter's morph-target file of a frame.
    let rest: Vec<[f32; 3]> = performer()
        .mesh
        .positions
        .iter()
        .map(|v| v.as_vec3().to_array())
        .collect();
    let plain = performer().character(
        "performer",
        vec![surfpack_offline::Sequence {
            joints: None,
            name: "rest".into(),
            fps: 30.0,
            looping: false,
            frames: vec![rest],
            root_motion: None,
        }],
    );
    let render = plain.render_or_identity();
    let clip = surfpack_offline::export::ExportClip::of(&plain, &plain.sequences[0], &render);
    std::fs::write(
        d.join("plain.glb"),
        surfpack_offline::export::glb::glb_bytes(&clip).unwrap(),
    )
    .unwrap();
    refused(
        &manifest("{ gltf = \"plain.glb\" }", "gltf"),
        &["[rig] skeleton 'plain.glb'", "has no skin"],
    );
    refused(
        &manifest("{ gltf = \"rig.glb\", skin = 2 }", "gltf"),
        &["rig.glb", "skin = 2 is out of range", "1 skin"],
    );
    // The reference is not the skin's mesh: the performer's rest mesh moved by 1 cm.
    let p = performer();
    let moved: Vec<[f32; 3]> = p
        .mesh
        .positions
        .iter()
        .map(|v| (v.as_vec3() + glam::Vec3::X * 0.01).to_array())
        .collect();
    let text = obj_text(&ObjFrame {
        title: "moved",
        positions: &moved,
        uvs: None,
        triangles: p.triangles(),
    });
    std::fs::write(d.join("moved.obj"), text).unwrap();
    refused(
        &manifest(GLTF, "gltf").replace("rest.obj", "moved.obj"),
        &["weights = \"gltf\"", "rig.glb", "reference vertex 0", "bind-pose mesh"],
    );
    // The skin's weights need the skin's skeleton.
    refused(
        &manifest(BVH, "gltf"),
        &["weights = \"gltf\"", "needs skeleton = { gltf", "rig.bvh"],
    );
    refused(&manifest("{ gltf = \"rig.glb\", joint = 1 }", "gltf"), &["joint"]);
    refused(&manifest("{ gltf = \"none.glb\" }", "gltf"), &["none.glb"]);
    // scale applies to a glTF skeleton as to a BVH one: in centimetres it does not fit.
    refused(
        &manifest("{ gltf = \"rig.glb\", scale = 100 }", "bone-heat"),
        &["[rig] skeleton 'rig.glb'", "times the mesh's height"],
    );
}

#[test]
fn skins_that_cannot_be_a_skeleton_are_refused_naming_the_file_and_the_joint() {
    let dir = tempfile::tempdir().unwrap();
    let (doc, bin) = split_glb(&performer().rig_glb().unwrap());
    let refused = |name: &str, doc: &serde_json::Value, bin: &[u8], skin: Option<usize>, says: &[&str]| {
        let path = dir.path().join(name);
        std::fs::write(&path, join_glb(doc, bin)).unwrap();
        let e = format!("{:#}", load_skin(&path, skin).unwrap_err());
        for s in says.iter().chain(&[name]) {
            assert!(e.contains(s), "expected '{s}' in: {e}");
        }
    };
    // Two skins (the second used by no mesh): one must be chosen, and the unused one has no mesh.
    let mut two = doc.clone();
    let copy = two["skins"][0].clone();
    two["skins"].as_array_mut().unwrap().push(copy);
    refused("two.glb", &two, &bin, None, &["2 skins", "skin = N"]);
    refused("two.glb", &two, &bin, Some(1), &["skin 1 is used by no mesh"]);
    let path = dir.path().join("two.glb");
    assert_eq!(load_skin(&path, Some(0)).unwrap().joints.len(), 21);
    // The legs cut off the hips into roots of their own.
    let mut roots = doc.clone();
    let hips = 1;
    let legs: Vec<serde_json::Value> = roots["nodes"][hips]["children"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| {
            let name = roots["nodes"][c.as_u64().unwrap() as usize]["name"].as_str().unwrap();
            name.starts_with("upper_leg")
        })
        .cloned()
        .collect();
    assert_eq!(legs.len(), 2);
    roots["nodes"][hips]["children"]
        .as_array_mut()
        .unwrap()
        .retain(|c| !legs.contains(c));
    roots["scenes"][0]["nodes"].as_array_mut().unwrap().extend(legs);
    refused(
        "roots.glb",
        &roots,
        &bin,
        None,
        &["3 root joints", "hips", "upper_leg_l", "upper_leg_r"],
    );
    // A flat and a non-finite inverse bind matrix, of the third joint of the skin's list.
    let ibm = doc["skins"][0]["inverseBindMatrices"].as_u64().unwrap() as usize;
    let view = doc["accessors"][ibm]["bufferView"].as_u64().unwrap() as usize;
    let start = doc["bufferViews"][view]["byteOffset"].as_u64().unwrap() as usize + 2 * 64;
    let third = doc["nodes"][doc["skins"][0]["joints"][2].as_u64().unwrap() as usize]["name"]
        .as_str()
        .unwrap()
        .to_string();
    let mut flat = bin.clone();
    for k in 0..12 {
        flat[start + 4 * k..start + 4 * k + 4].copy_from_slice(&0.0f32.to_le_bytes());
    }
    refused("flat.glb", &doc, &flat, None, &[&third, "cannot be inverted"]);
    let mut nan = bin.clone();
    nan[start..start + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    refused("nan.glb", &doc, &nan, None, &[&third, "not finite"]);
}

/// A skin without inverse bind matrices (identities, glTF 2.0 5.28): its joints sit at the
/// nodes' rest pose, and its mesh is the stored positions skinned there, as a viewer shows it.
#[test]
fn a_skin_without_inverse_bind_matrices_takes_the_nodes_rest_pose() {
    let dir = tempfile::tempdir().unwrap();
    let (mut doc, bin) = split_glb(&performer().rig_glb().unwrap());
    doc["skins"][0].as_object_mut().unwrap().remove("inverseBindMatrices");
    let path = dir.path().join("no_ibm.glb");
    std::fs::write(&path, join_glb(&doc, &bin)).unwrap();
    let skin = load_skin(&path, None).unwrap();
    let skeleton = RigSkeleton::from_gltf_skin(&skin, 1.0).unwrap();
    let from_bvh = RigSkeleton::from_bvh(&Bvh::parse(&performer().rig_bvh()).unwrap(), 1.0).unwrap();
    for (g, b) in skeleton.joints.iter().zip(&from_bvh.joints) {
        assert!(g.rest.distance(b.rest) < 1e-5, "{}", g.name);
    }
    let shown = gltf::load(&path, &GltfOptions::default()).unwrap();
    let frame = &shown.sequences[0].frames[0];
    let moved = skin
        .positions
        .iter()
        .zip(&performer().mesh.positions)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0, f64::max);
    assert!(moved > 0.1, "identity inverse binds move the stored mesh ({moved})");
    for (a, b) in skin.positions.iter().zip(frame) {
        assert!(a.distance(DVec3::new(b[0] as f64, b[1] as f64, b[2] as f64)) < 1e-9);
    }
}
