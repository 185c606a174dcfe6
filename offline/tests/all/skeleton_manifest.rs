//! Skeleton-driven clips through the manifest (`[rig]`, `source = { bvh = ... }`, `deform`): the
//! synthetic performer's files as `surfpack performer` writes them, a MoCap clip of a motion it
//! was never captured doing, built into a pack with its captured clips; and every way the rig or
//! a BVH can be wrong, refused by name with an existing pack left intact.

use std::path::Path;
use std::sync::OnceLock;

use surfpack_offline::build::build_manifest;
use surfpack_offline::build::manifest::Manifest;
use surfpack_offline::drive::root_relative;
use surfpack_offline::export::obj::{obj_text, write_obj_frames, ObjFrame};
use surfpack_offline::import::bvh::Bvh;
use surfpack_offline::performer::{CaptureOptions, Motion, Performer};
use surfpack_offline::progress::Silent;
use surfpack_offline::rig::retarget::retarget;
use surfpack_runtime::Pack;

fn performer() -> &'static Performer {
    static P: OnceLock<Performer> = OnceLock::new();
    P.get_or_init(|| Performer::new(2000).unwrap())
}

/// The hop the performer was never captured doing: a jump of 0.15 m (the capture is 0.4 m).
fn hop() -> Motion {
    Motion::Jump { height: 0.15 }
}

/// `surfpack performer`'s files in `dir`: rest.obj, rig.bvh, walk/ and jump/ (world space) with
/// walk.bvh and jump.bvh (their poses), and hop.bvh, MoCap of the hop.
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
    let options = CaptureOptions::default();
    let character = p.character(
        "performer",
        vec![
            p.capture("walk", &Motion::Gait { speed: 1.4 }, &options),
            p.capture("jump", &Motion::Jump { height: 0.4 }, &options),
        ],
    );
    for seq in &character.sequences {
        write_obj_frames(&character, seq, &dir.join(&seq.name), &|f| format!("{f:04}.obj")).unwrap();
    }
    std::fs::write(dir.join("hop.bvh"), p.motion_bvh(&hop(), 30.0)).unwrap();
    // The captures' skeleton tracks, for `[rig] poses`.
    std::fs::write(dir.join("walk.bvh"), p.motion_bvh(&Motion::Gait { speed: 1.4 }, 30.0)).unwrap();
    std::fs::write(dir.join("jump.bvh"), p.motion_bvh(&Motion::Jump { height: 0.4 }, 30.0)).unwrap();
}

fn manifest(deform: &str) -> String {
    format!(
        r#"
[character]
name = "performer"
tolerance = 0

[rig]
reference = {{ obj = "rest.obj" }}
skeleton = {{ bvh = "rig.bvh" }}
weights = "bone-heat"

[[clip]]
name = "walk"
source = {{ obj = "walk/" }}
loop = true

[[clip]]
name = "hop"
source = {{ bvh = "hop.bvh" }}
deform = "{deform}"
fps = 30

[[clip]]
name = "jump"
source = {{ obj = "jump/" }}
"#
    )
}

fn build(dir: &Path, text: &str, out: &Path) -> surfpack_offline::Result<surfpack_offline::build::BuildSummary> {
    let path = dir.join("performer.toml");
    std::fs::write(&path, text).unwrap();
    let manifest = Manifest::load(&path)?;
    build_manifest(&manifest, out, &Silent)
}

/// Every frame of clip `index` of the pack, decoded.
fn decoded(pack_path: &Path, index: usize) -> Vec<Vec<[f32; 3]>> {
    crate::common::decoded_frames(&std::fs::read(pack_path).unwrap(), index)
}

/// RMS over vertices, mean over frames, in units of the first ground-truth frame's diagonal.
fn rms_error(truth: &[Vec<[f32; 3]>], driven: &[Vec<[f32; 3]>]) -> f64 {
    let (lo, hi) = truth[0].iter().fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), p| {
        (
            [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
            [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
        )
    });
    let diagonal = ((0..3).map(|a| ((hi[a] - lo[a]) as f64).powi(2)).sum::<f64>()).sqrt();
    let mut total = 0.0;
    for (t, d) in truth.iter().zip(driven) {
        let sum: f64 = t
            .iter()
            .zip(d)
            .map(|(a, b)| (0..3).map(|k| ((a[k] - b[k]) as f64).powi(2)).sum::<f64>())
            .sum();
        total += (sum / t.len() as f64).sqrt();
    }
    total / truth.len() as f64 / diagonal
}

#[test]
fn a_bvh_clip_in_the_manifest_becomes_a_clip_like_any_other() {
    let dir = tempfile::tempdir().unwrap();
    write_performer(dir.path());
    let p = performer();
    // The hop as the performer would have been captured doing it (its ground truth).
    let truth = p
        .capture_bvh(
            "hop",
            &Bvh::load(&dir.path().join("hop.bvh")).unwrap(),
            &CaptureOptions::default(),
        )
        .unwrap();
    let mut errors = Vec::new();
    for deform in ["lbs", "learned"] {
        let out = dir.path().join(format!("{deform}.pack"));
        let summary = build(dir.path(), &manifest(deform), &out).unwrap();
        let names: Vec<&str> = summary.clips.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["walk", "hop", "jump"], "clips keep the manifest's order");
        let driven = summary.driven.as_ref().unwrap();
        assert_eq!(driven.clips[0].frames, truth.frames.len());
        assert!(driven.constraints > 200, "{} constraints", driven.constraints);
        let frames = decoded(&out, 1);
        assert_eq!(frames.len(), truth.frames.len());
        if deform == "lbs" {
            // Skinning alone: exactly the rig's skinning of the retargeted poses.
            let rig = p.rig().unwrap();
            let bvh = Bvh::load(&dir.path().join("hop.bvh")).unwrap();
            let samples = retarget(&bvh, &[], &rig.skeleton, &rig.roles, 30.0).unwrap().samples;
            for f in [0, frames.len() / 2, frames.len() - 1] {
                let skinned = rig.skin(&root_relative(&samples[f]));
                let worst = skinned
                    .iter()
                    .zip(&frames[f])
                    .map(|(s, d)| s.as_vec3().distance(glam::Vec3::from_array(*d)))
                    .fold(0.0f32, f32::max);
                assert!(worst < 1e-4, "frame {f}: {worst}");
            }
        }
        let error = rms_error(&truth.frames, &frames);
        eprintln!("hop, {deform}: RMS {:.3}% of the diagonal", 100.0 * error);
        errors.push(error);
    }
    // Over every vertex, coat tail included (measured at 2,036 vertices: lbs 3.3%, learned
    // 2.3% of the diagonal): the learned space of the captures does better than skinning.
    assert!(errors[1] < 0.04, "{errors:?}");
    assert!(errors[1] < 0.85 * errors[0], "{errors:?}");
}

#[test]
fn bad_rigs_and_bad_bvh_files_are_refused_by_name_and_the_pack_stays() {
    let dir = tempfile::tempdir().unwrap();
    write_performer(dir.path());
    let d = dir.path();
    let out = d.join("kept.pack");
    build(d, &manifest("lbs"), &out).unwrap();
    let before = std::fs::read(&out).unwrap();
    let refused = |text: &str, says: &[&str]| {
        let e = format!("{:#}", build(d, text, &out).unwrap_err());
        for s in says {
            assert!(e.contains(s), "expected '{s}' in: {e}");
        }
        assert_eq!(std::fs::read(&out).unwrap(), before, "the pack changed: {e}");
    };
    let hop_text = std::fs::read_to_string(d.join("hop.bvh")).unwrap();
    // A truncated BVH.
    let cut = hop_text[..hop_text.len() / 2].rfind('\n').unwrap() + 1;
    std::fs::write(d.join("cut.bvh"), &hop_text[..cut]).unwrap();
    refused(
        &manifest("lbs").replace("hop.bvh", "cut.bvh"),
        &["clip 'hop'", "cut.bvh", "is incomplete"],
    );
    // Zero frames.
    let header_end = hop_text.find("MOTION").unwrap();
    std::fs::write(
        d.join("empty.bvh"),
        format!("{}MOTION\nFrames: 0\nFrame Time: 0.0333333\n", &hop_text[..header_end]),
    )
    .unwrap();
    refused(
        &manifest("lbs").replace("hop.bvh", "empty.bvh"),
        &["empty.bvh", "no frames"],
    );
    // Joints no convention knows, then mapped by hand; a map naming a joint the file lacks.
    std::fs::write(d.join("renamed.bvh"), hop_text.replace("lower_leg_l", "shin_left")).unwrap();
    let renamed = manifest("lbs").replace("hop.bvh", "renamed.bvh");
    refused(&renamed, &["renamed.bvh", "lower_leg_l", "map = {"]);
    let mapped = renamed.replace(
        "source = { bvh = \"renamed.bvh\" }",
        "source = { bvh = \"renamed.bvh\", map = { shin_left = \"lower_leg_l\" } }",
    );
    build(d, &mapped, &d.join("mapped.pack")).unwrap();
    refused(
        &manifest("lbs").replace(
            "source = { bvh = \"hop.bvh\" }",
            "source = { bvh = \"hop.bvh\", map = { LeftUpLeg = \"upper_leg_l\" } }",
        ),
        &["hop.bvh", "'LeftUpLeg'", "does not have"],
    );
    // A missing clip file.
    refused(
        &manifest("lbs").replace("hop.bvh", "none.bvh"),
        &["clip 'hop'", "none.bvh"],
    );
    // Bad rigs: the skeleton in centimetres, a reference of another topology, no [rig] at all.
    refused(
        &manifest("lbs").replace("{ bvh = \"rig.bvh\" }", "{ bvh = \"rig.bvh\", scale = 100 }"),
        &["[rig] skeleton 'rig.bvh'", "times the mesh's height"],
    );
    refused(
        &manifest("lbs").replace("{ obj = \"rest.obj\" }", "{ obj = \"walk/0003.obj\", frame = 1 }"),
        &["reference is { obj"],
    );
    let start = manifest("lbs").find("[rig]").unwrap();
    let end = manifest("lbs").find("[[clip]]").unwrap();
    let no_rig = format!("{}{}", &manifest("lbs")[..start], &manifest("lbs")[end..]);
    refused(&no_rig, &["clip 'hop'", "no [rig] section"]);
    refused(
        &manifest("lbs").replace("deform = \"lbs\"", "deform = \"magic\""),
        &["unknown variant `magic`"],
    );
}

#[test]
fn a_rig_with_only_skeleton_driven_clips_needs_no_captures_unless_it_learns() {
    let dir = tempfile::tempdir().unwrap();
    write_performer(dir.path());
    let text = "[character]\nname = \"p\"\n[rig]\nreference = { obj = \"rest.obj\" }\nskeleton = { bvh = \"rig.bvh\" }\n[[clip]]\nname = \"hop\"\nsource = { bvh = \"hop.bvh\" }\ndeform = \"laplacian\"\nframes = [0, 9]\n";
    let out = dir.path().join("only.pack");
    let summary = build(dir.path(), text, &out).unwrap();
    assert_eq!(summary.clips.len(), 1);
    assert_eq!(summary.clips[0].frames, 10);
    // Coded at the default tolerance (1e-4 of the diagonal): a still first frame makes a table
    // of one symbol, which the rANS coder must carry (it overflowed before).
    assert!(summary.clips[0].max_error < 1e-3, "{}", summary.clips[0].max_error);
    let e = format!(
        "{:#}",
        build(dir.path(), &text.replace("laplacian", "learned"), &out).unwrap_err()
    );
    assert!(e.contains("learns from the captured clips"), "{e}");
}

/// `[rig] poses`: the captures' skeleton tracks teach the pose corrective (an addition to the
/// paper, docs/SKELETON.md); `learned` then skins with it and beats itself without it, and
/// skinning; poses naming no captured clip, or not frame for frame, are refused by name.
#[test]
fn captured_poses_in_the_manifest_teach_the_pose_corrective() {
    let dir = tempfile::tempdir().unwrap();
    write_performer(dir.path());
    let d = dir.path();
    let truth = performer()
        .capture_bvh(
            "hop",
            &Bvh::load(&d.join("hop.bvh")).unwrap(),
            &CaptureOptions::default(),
        )
        .unwrap();
    let with_poses = |deform: &str| {
        manifest(deform).replace(
            "weights = \"bone-heat\"\n",
            "weights = \"bone-heat\"\nposes = { walk = \"walk.bvh\", jump = \"jump.bvh\" }\n",
        )
    };
    let mut errors = Vec::new();
    for (label, text) in [
        ("lbs", manifest("lbs")),
        ("learned without poses", manifest("learned")),
        ("lbs-corrective", with_poses("lbs-corrective")),
        ("learned with poses", with_poses("learned")),
    ] {
        let out = d.join("p.pack");
        let summary = build(d, &text, &out).unwrap();
        let driven = summary.driven.as_ref().unwrap();
        let captured: usize = summary.clips.iter().filter(|c| c.name != "hop").map(|c| c.frames).sum();
        let expected = if text.contains("poses =") { captured } else { 0 };
        assert_eq!(driven.corrective_frames, expected, "{label}");
        let error = rms_error(&truth.frames, &decoded(&out, 1));
        eprintln!("hop, {label}: RMS {:.3}% of the diagonal", 100.0 * error);
        errors.push(error);
    }
    assert!(errors[3] < errors[1], "{errors:?}");
    assert!(errors[3] < 0.85 * errors[0], "{errors:?}");
    assert!(errors[2] < errors[0], "{errors:?}");
    // Refused by name.
    let out = d.join("p.pack");
    let e = format!(
        "{:#}",
        build(d, &with_poses("learned").replace("walk = ", "sprint = "), &out).unwrap_err()
    );
    assert!(e.contains("poses.sprint") && e.contains("no captured"), "{e}");
    let e = format!(
        "{:#}",
        build(d, &with_poses("learned").replace("\"walk.bvh\"", "\"hop.bvh\""), &out).unwrap_err()
    );
    assert!(
        e.contains("poses.walk 'hop.bvh'") && e.contains("frame for frame"),
        "{e}"
    );
    let e = format!("{:#}", build(d, &manifest("lbs-corrective"), &out).unwrap_err());
    assert!(e.contains("clip 'hop'") && e.contains("[rig] poses"), "{e}");
}

#[test]
fn a_skinning_alone_clip_is_stored_as_the_rigs_joints() {
    let dir = tempfile::tempdir().unwrap();
    write_performer(dir.path());
    let out = dir.path().join("lbs.pack");
    // At the default tolerance (not the lossless grid the other tests use).
    let text = manifest("lbs").replace("tolerance = 0\n", "");
    let summary = build(dir.path(), &text, &out).unwrap();
    let reported: Vec<&str> = summary.clips.iter().map(|c| c.encoding).collect();
    assert_eq!(
        reported,
        ["predictive", "skinned", "predictive"],
        "the build reports what it stored"
    );
    let bytes = surfpack_formats::write::aligned_copy(&std::fs::read(&out).unwrap());
    let pack = Pack::from_bytes(&bytes).unwrap();
    let encodings: Vec<&str> = (0..3)
        .map(|c| match pack.clip(c).unwrap().encoding() {
            surfpack_formats::ArchivedPositionEncoding::Skinned(_) => "skinned",
            surfpack_formats::ArchivedPositionEncoding::Predictive(_) => "predictive",
            surfpack_formats::ArchivedPositionEncoding::QuantizedU16(_) => "u16",
            surfpack_formats::ArchivedPositionEncoding::Modal(_) => "modal",
        })
        .collect();
    assert_eq!(
        encodings,
        ["predictive", "skinned", "predictive"],
        "the captures keep their vertices"
    );
    let p = performer();
    let rig = p.rig().unwrap();
    let bvh = Bvh::load(&dir.path().join("hop.bvh")).unwrap();
    let samples = retarget(&bvh, &[], &rig.skeleton, &rig.roles, 30.0).unwrap().samples;
    let frames = decoded(&out, 1);
    let mut worst = 0.0f32;
    for (f, frame) in frames.iter().enumerate() {
        let skinned = rig.skin(&root_relative(&samples[f]));
        for (s, d) in skinned.iter().zip(frame) {
            worst = worst.max(s.as_vec3().distance(glam::Vec3::from_array(*d)));
        }
    }
    // Within the default tolerance of the diagonal of every clip's bounds (and f32 rounding).
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for c in 0..3 {
        let (a, b) = pack.clip(c).unwrap().bounds();
        for k in 0..3 {
            lo[k] = lo[k].min(a[k]);
            hi[k] = hi[k].max(b[k]);
        }
    }
    let diagonal = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f32>().sqrt();
    let bound = surfpack_offline::codec::DEFAULT_TOLERANCE * diagonal + 1e-5;
    assert!(worst <= bound, "largest vertex error {worst} m > {bound}");
    eprintln!("hop as the rig's joints: largest vertex error {worst:.2e} m of {bound:.2e}");
}
