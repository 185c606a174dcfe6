//! `write_atomic` after a killed writer: its leftover temporary file is removed by the next write
//! into the folder, while a live writer's (locked) temporary file is left alone.

use std::time::{Duration, SystemTime};
use surfpack_formats::write::{write_atomic, STALE_AFTER};

fn scratch_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("surfpack-atomic-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn age(path: &std::path::Path, by: Duration) {
    let file = std::fs::File::options().write(true).open(path).unwrap();
    file.set_modified(SystemTime::now() - by).unwrap();
}

#[test]
fn a_killed_writers_temporary_file_is_removed_by_the_next_write() {
    let dir = scratch_dir("stale");
    let stale = dir.join(".surfpack-killed.tmp");
    std::fs::write(&stale, vec![7u8; 4096]).unwrap();
    age(&stale, STALE_AFTER * 2);
    // A live writer: locked, and old too (a long build).
    let live = dir.join(".surfpack-live.tmp");
    std::fs::write(&live, b"half a pack").unwrap();
    age(&live, STALE_AFTER * 2);
    let held = std::fs::File::open(&live).unwrap();
    held.lock().unwrap();
    // Just created by a writer that has not locked it yet.
    let fresh = dir.join(".surfpack-fresh.tmp");
    std::fs::write(&fresh, b"new").unwrap();
    // Not ours at all.
    let other = dir.join("notes.tmp");
    std::fs::write(&other, b"keep").unwrap();
    age(&other, STALE_AFTER * 2);

    write_atomic(&dir.join("x.pack"), b"pack bytes").unwrap();

    assert_eq!(std::fs::read(dir.join("x.pack")).unwrap(), b"pack bytes");
    assert!(!stale.exists(), "the killed writer's temporary file is still there");
    assert!(live.exists(), "a locked temporary file was removed");
    assert!(fresh.exists(), "a fresh temporary file was removed");
    assert!(other.exists(), "a file that is not surfpack's was removed");
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".surfpack-"))
        .collect();
    assert_eq!(left.len(), 2, "{left:?}");
    drop(held);
    let _ = std::fs::remove_dir_all(&dir);
}
