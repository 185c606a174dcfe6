//! The surfpack runtime: plays packs built by `surfpack` into buffers the caller owns.
//!
//! Rules (see ARCHITECTURE.md): `no_std`; no allocation after a pack is opened; all state is
//! plain data of bounded size; time is advanced by the caller; the same inputs give the same
//! frames, bit for bit.
//!
//! ```no_run
//! # #[cfg(feature = "std")] {
//! use surfpack_runtime::{ClipPlayer, MappedPack, Scratch};
//! let mapped = MappedPack::open("demo.pack").unwrap();
//! let pack = mapped.pack();
//! let mut player = ClipPlayer::new(&pack, 0).unwrap();
//! let mut positions = vec![[0.0f32; 3]; pack.vertex_count()];
//! // Coded clips decode into caller scratch of the size the pack states (0 for u16 grids).
//! let mut words = vec![0u32; pack.scratch_len()];
//! let mut scratch = Scratch::new(pack.vertex_count(), &mut words);
//! player.advance(1.0 / 60.0);
//! player.sample(&pack, &mut scratch, &mut positions).unwrap();
//! # }
//! ```
//!
//! Without a memory map (storage that only reads by position, e.g. an SD card), the pack's
//! archive goes into a caller buffer and its streams are read through a page buffer:
//!
//! ```no_run
//! # #[cfg(all(feature = "std", unix))] {
//! use surfpack_runtime::{formats::Checksum, ClipPlayer, Pack, Scratch};
//! let file = std::fs::File::open("demo.pack").unwrap(); // any `ReadAt`
//! let mut index = vec![0u8; 256 * 1024]; // at least the archive (`surfpack inspect` prints it)
//! let mut page = [0u16; 8192]; // 16 KiB; any length of at least MIN_PAGE_WORDS
//! let pack = Pack::from_storage(&file, &mut index, &mut page, Checksum::Verify).unwrap();
//! let mut words = vec![0u32; pack.scratch_len()];
//! let mut scratch = Scratch::new(pack.vertex_count(), &mut words).with_page(&mut page);
//! let mut player = ClipPlayer::new(&pack, 0).unwrap();
//! let mut positions = vec![[0.0f32; 3]; pack.vertex_count()];
//! player.advance(1.0 / 60.0);
//! player.sample(&pack, &mut scratch, &mut positions).unwrap();
//! # }
//! ```
#![no_std]
// Errors carry their text in fixed buffers (no allocator), a few hundred bytes on the error path.
#![allow(clippy::result_large_err)]
#![deny(clippy::undocumented_unsafe_blocks)]

#[cfg(feature = "std")]
extern crate std;

mod codec;
mod controller;
mod decode;
#[cfg(feature = "std")]
mod mapped;
mod memory;
mod motion;
mod normals;
mod pack;
mod playback;
mod render;
pub mod root;
pub mod script;
mod skin;
mod space;
mod storage;

pub use codec::{Scratch, MAX_SOURCES, MIN_PAGE_WORDS};
#[cfg(feature = "std")]
pub use codec::{ScratchBuffer, DEFAULT_PAGE_WORDS};
pub use controller::{Controller, ControllerConfig, Event, MotionState, EVENT_CAPACITY};
#[cfg(feature = "std")]
pub use mapped::{MappedPack, OpenError};
pub use memory::Footprint;
pub use motion::MotionView;
pub use normals::vertex_normals;
pub use pack::{motion_of, ClipView, Pack};
pub use playback::{frame_pair, ClipPlayer, EndMode, SampleError};
pub use render::{RenderView, Triangles};
pub use skin::turn;
pub use space::{correction_key_phase, correction_keys, SpaceView, Weights};
pub use storage::{ReadAt, StorageError};
pub use surfpack_formats as formats;
pub use surfpack_formats::{Motion, PackError, RootKey};
