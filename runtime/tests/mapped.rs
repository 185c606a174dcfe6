//! Opening pack files by memory map, and atomic replacement under a live mapping.

use surfpack_formats::write::{encode_pack, quantize_clip, write_atomic};
use surfpack_formats::{PackContents, Topology};
use surfpack_runtime::{MappedPack, OpenError, Pack};

fn pack_named(name: &str, frames: usize) -> Vec<u8> {
    let data: Vec<Vec<[f32; 3]>> = (0..frames).map(|f| vec![[f as f32, 1.0, 2.0]; 3]).collect();
    let refs: Vec<&[[f32; 3]]> = data.iter().map(|f| f.as_slice()).collect();
    encode_pack(&PackContents {
        name: name.into(),
        topology: Topology {
            vertex_count: 3,
            triangles: vec![[0, 1, 2]],
            render: None,
        },
        clips: vec![quantize_clip("c", 10.0, false, 3, &refs, None).unwrap().clip],
        ..Default::default()
    })
}

#[test]
fn a_live_mapping_survives_an_atomic_replace() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.pack");
    write_atomic(&path, &pack_named("first", 4)).unwrap();
    let old = MappedPack::open(&path).unwrap();
    assert_eq!(old.pack().name(), "first");

    write_atomic(&path, &pack_named("second", 9)).unwrap();
    // The old mapping still holds the old, valid pack ...
    assert_eq!(old.pack().name(), "first");
    assert!(Pack::from_bytes(old.bytes()).is_ok());
    assert_eq!(old.pack().clip(0).unwrap().frame_count(), 4);
    // ... and a new open sees the new one. No temporary files are left behind.
    let new = MappedPack::open(&path).unwrap();
    assert_eq!(new.pack().name(), "second");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn open_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.pack");
    let err = MappedPack::open(&missing).err().unwrap();
    assert!(matches!(err, OpenError::Io { .. }));
    assert!(err.to_string().contains("missing.pack"), "{err}");

    let empty = dir.path().join("empty.pack");
    std::fs::write(&empty, b"").unwrap();
    let err = MappedPack::open(&empty).err().unwrap();
    assert!(err.to_string().contains("empty.pack"), "{err}");

    let bad = dir.path().join("bad.pack");
    let mut bytes = pack_named("x", 2);
    bytes.truncate(bytes.len() - 1);
    std::fs::write(&bad, &bytes).unwrap();
    let err = MappedPack::open(&bad).err().unwrap();
    assert!(
        err.to_string().contains("bad.pack") && err.to_string().contains("truncated"),
        "{err}"
    );
}

#[cfg(unix)]
#[test]
fn a_new_pack_is_world_readable_and_a_replaced_one_keeps_its_mode() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.pack");
    write_atomic(&path, &pack_named("a", 2)).unwrap();
    assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o644);
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).unwrap();
    write_atomic(&path, &pack_named("b", 2)).unwrap();
    assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o640);
}

/// A FIFO would block `open` until a writer comes (forever, for `surfpack verify`), and a folder
/// cannot be mapped: both are refused at once, naming the path.
#[cfg(unix)]
#[test]
fn a_fifo_or_a_folder_is_refused_without_blocking() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.pack");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        let err = MappedPack::open(&fifo).err().unwrap();
        assert!(matches!(err, OpenError::Io { .. }));
        assert!(
            err.to_string().contains("pipe.pack") && err.to_string().contains("not a regular file"),
            "{err}"
        );
    } else {
        println!("note: mkfifo is not available; the FIFO case is skipped");
    }
    let err = MappedPack::open(dir.path()).err().unwrap();
    assert!(err.to_string().contains("not a regular file"), "{err}");
}
