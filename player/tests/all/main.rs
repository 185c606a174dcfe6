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

use std::sync::OnceLock;
use surfpack_formats::write::AlignedBytes;
use surfpack_runtime::Pack;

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
