//! `[[edit]]` manifest entries end to end: OBJ frames of the synthetic limb -> manifest with an
//! edit -> pack with the edited clip (and the learned basis it used with `keep_bases`).

use std::path::Path;
use surfpack_runtime::ScratchBuffer;

use surfpack_offline::build::build_manifest;
use surfpack_offline::build::manifest::Manifest;
use surfpack_offline::export::obj::write_obj_sequence;
use surfpack_offline::fixtures::limb::{self, LimbSpec};
use surfpack_offline::progress::Silent;
use surfpack_runtime::Pack;

fn limb_dir(dir: &Path) -> surfpack_offline::Character {
    let spec = LimbSpec {
        rings: 24,
        segments: 12,
        frames: 16,
        ..LimbSpec::default()
    };
    let c = limb::limb_character(&spec);
    write_obj_sequence(&c, &c.sequences[0], &dir.join("flex")).unwrap();
    c
}

const MANIFEST: &str = r#"
[character]
name = "limb"

[[clip]]
name = "flex"
source = { obj = "flex" }
fps = 24
loop = true

[[edit]]
clip = "flex"
output = "flex_moved"
frame = 4
fixed = [{ box = { min = [-1, -1, -1], max = [1, 0.15, 1] } }]
handle = [{ sphere = { center = HAND, radius = 0.3 } }]
offset = [0.0, 0.0, 0.4]
window = 3
method = "nonlinear"
"#;

/// The manifest, storing the edits' bases.
fn manifest_keeping_bases(c: &surfpack_offline::Character) -> String {
    manifest(c, "").replace("name = \"limb\"\n", "name = \"limb\"\nkeep_bases = true\n")
}

fn manifest(c: &surfpack_offline::Character, extra: &str) -> String {
    // The hand: the tip cap centre at the key frame.
    let hand = c.sequences[0].frames[4][c.vertex_count - 1];
    MANIFEST.replace("HAND", &format!("[{}, {}, {}]", hand[0], hand[1], hand[2])) + extra
}

#[test]
fn an_edit_entry_adds_an_edited_clip_and_its_basis() {
    let dir = tempfile::tempdir().unwrap();
    let c = limb_dir(dir.path());
    let m = Manifest::parse(&manifest_keeping_bases(&c), dir.path()).unwrap();
    let out = dir.path().join("limb.surf");
    build_manifest(&m, &out, &Silent).unwrap();
    let bytes = surfpack_formats::write::aligned_copy(&std::fs::read(&out).unwrap());
    let pack = Pack::from_bytes(&bytes).unwrap();
    assert_eq!(pack.clip_count(), 2);
    let (source, edited) = (
        pack.clip(0).unwrap(),
        pack.clip(pack.find_clip("flex_moved").unwrap()).unwrap(),
    );
    assert_eq!(edited.frame_count(), source.frame_count());
    let n = pack.vertex_count();
    let (mut a, mut b) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
    for f in 0..source.frame_count() {
        source
            .decode_frame(f, &mut ScratchBuffer::new(a.len()).get(), &mut a)
            .unwrap();
        edited
            .decode_frame(f, &mut ScratchBuffer::new(b.len()).get(), &mut b)
            .unwrap();
        let moved = a
            .iter()
            .zip(&b)
            .map(|(p, q)| (0..3).map(|i| (p[i] - q[i]).abs()).fold(0.0, f32::max))
            .fold(0.0, f32::max);
        if f.abs_diff(4) > 3 {
            assert!(moved < 1e-3, "frame {f} outside the window moved by {moved}");
        } else {
            assert!(moved > 0.05, "frame {f} inside the window moved only {moved}");
        }
    }
    // The hand moved by about the offset at the key frame.
    source
        .decode_frame(4, &mut ScratchBuffer::new(a.len()).get(), &mut a)
        .unwrap();
    edited
        .decode_frame(4, &mut ScratchBuffer::new(b.len()).get(), &mut b)
        .unwrap();
    let tip = n - 1;
    assert!(
        (b[tip][2] - a[tip][2] - 0.4).abs() < 0.02,
        "hand moved {:?} -> {:?}",
        a[tip],
        b[tip]
    );
    // The basis of the key frame is stored, as asked.
    let contents = surfpack_formats::validate(&bytes, surfpack_formats::Checksum::Verify).unwrap();
    assert_eq!(contents.bases.len(), 1);
    assert_eq!(
        (contents.bases[0].clip.to_native(), contents.bases[0].frame.to_native()),
        (0, 4)
    );
    // Not asked: the same clips, no bases, fewer bytes.
    let plain = dir.path().join("plain.surf");
    build_manifest(
        &Manifest::parse(&manifest(&c, ""), dir.path()).unwrap(),
        &plain,
        &Silent,
    )
    .unwrap();
    let plain = surfpack_formats::write::aligned_copy(&std::fs::read(&plain).unwrap());
    let without = surfpack_formats::validate(&plain, surfpack_formats::Checksum::Verify).unwrap();
    assert!(without.bases.is_empty());
    assert_eq!(without.clips.len(), 2);
    assert!(plain.len() < bytes.len(), "{} vs {} bytes", plain.len(), bytes.len());
}

#[test]
fn bad_edits_are_errors_naming_the_edit() {
    let dir = tempfile::tempdir().unwrap();
    let c = limb_dir(dir.path());
    let out = dir.path().join("limb.surf");
    std::fs::write(&out, b"old pack").unwrap();
    let cases = [
        (
            manifest(&c, "").replace("center = [", "center = [50, 50, 50], c0 = ["),
            "unexpected keys in table: c0",
        ),
        (
            manifest(&c, "").replace(
                "{ sphere = { center = ",
                "{ sphere = { center = [9.0, 9.0, 9.0], radius = 0.01 } }]\n#",
            ),
            "'flex_moved': handle selection is empty",
        ),
        (
            manifest(&c, "").replace("{ sphere = { center", "{ vertices = [100000] }, { sphere = { center"),
            "vertex 100000",
        ),
        (
            manifest(&c, "").replace("clip = \"flex\"\noutput", "clip = \"walk\"\noutput"),
            "clip 'walk' not found",
        ),
        (
            manifest(&c, "").replace("frame = 4", "frame = 40"),
            "key frame 40 is past the end",
        ),
        (
            manifest(&c, "").replace("offset = [0.0, 0.0, 0.4]", ""),
            "exactly one of 'offset' or 'targets'",
        ),
        (
            manifest(&c, "").replace("method = \"nonlinear\"", "method = \"cubic\""),
            "cubic",
        ),
        (
            manifest(&c, "").replace("output = \"flex_moved\"", "output = \"flex\""),
            "already exists",
        ),
    ];
    for (text, expected) in cases {
        let result = Manifest::parse(&text, dir.path()).and_then(|m| build_manifest(&m, &out, &Silent).map(|_| ()));
        let err = format!("{:#}", result.expect_err(expected));
        assert!(err.contains(expected), "expected '{expected}' in: {err}");
        assert_eq!(
            std::fs::read(&out).unwrap(),
            b"old pack",
            "a failed build touched the pack"
        );
    }
}

#[test]
fn surfpack_edit_writes_the_edited_window_and_reads_stored_bases() {
    let dir = tempfile::tempdir().unwrap();
    let c = limb_dir(dir.path());
    let m = Manifest::parse(&manifest_keeping_bases(&c), dir.path()).unwrap();
    let pack = dir.path().join("limb.surf");
    build_manifest(&m, &pack, &Silent).unwrap();
    // The same edit again, on the built pack, as a stand-alone edit file.
    let text = manifest(&c, "");
    let edits = dir.path().join("edits.toml");
    std::fs::write(
        &edits,
        text[text.find("[[edit]]").unwrap()..].replace("flex_moved", "flex_again"),
    )
    .unwrap();
    let out = dir.path().join("objs");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_surfpack"))
        .args([
            "edit",
            pack.to_str().unwrap(),
            edits.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{stdout}{}", String::from_utf8_lossy(&run.stderr));
    assert!(stdout.contains("1 stored basis(es)"), "{stdout}");
    let mut files: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    let expected: Vec<String> = (1..=7).map(|f| format!("flex_again_{f:04}.obj")).collect();
    assert_eq!(files, expected);
    // An edit naming a missing clip fails with the edit's name and leaves a clear message.
    std::fs::write(
        &edits,
        "[[edit]]\nclip = \"walk\"\noutput = \"x\"\nframe = 1\nhandle = [{ vertices = [0] }]\noffset = [0, 0, 1]\n",
    )
    .unwrap();
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_surfpack"))
        .args([
            "edit",
            pack.to_str().unwrap(),
            edits.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        !run.status.success() && stderr.contains("clip 'walk' not found"),
        "{stderr}"
    );
}
