//! The player's integration tests, one binary (one link, and the demo pack built once for the
//! tests that play it): the controller under keys and scripts, kiosk scripts and watched
//! rebuilds, frames that allocate nothing, rendering, and surfaces.

mod controller;
mod kiosk;
mod no_alloc;
mod render;
mod surface;

// A counting global allocator for the whole binary; it counts per thread, so the tests that
// watch it (`no_alloc`) see only their own allocations while others run beside them.
#[path = "../../../runtime/tests/support/counting_alloc.rs"]
mod counting_alloc;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use surfpack_formats::write::AlignedBytes;
use surfpack_player::headless::HeadlessOptions;
use surfpack_runtime::Pack;

/// A fresh, empty directory for `name` (unique across the binary's tests) in the system's
/// temporary directory.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("surfpack-player-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Headless rendering of `frames` frames at 160 x 120 and 30 fps into `out`.
pub fn options(out: &Path, frames: usize) -> HeadlessOptions {
    HeadlessOptions::new(frames, out, 160, 120)
}

/// The demo pack (locomotion space, jump, idle, transitions) at a low resolution, built once
/// for the binary.
pub fn demo() -> Pack<'static> {
    static BYTES: OnceLock<AlignedBytes> = OnceLock::new();
    let bytes = BYTES.get_or_init(|| {
        let mut character = surfpack_offline::build::demo::demo_character(2000).unwrap();
        let (bytes, _, _) = surfpack_offline::build::demo::encode_demo(&mut character).unwrap();
        surfpack_formats::write::aligned_copy(&bytes)
    });
    Pack::from_bytes(bytes).unwrap()
}
