//! The runtime on a target with no heap: a static library with no global allocator that opens
//! a pack from bytes, plays it through the [`Controller`] and reports errors as text in a
//! caller buffer. `.ci/run` builds it for `thumbv7em-none-eabihf` (a Cortex-M4F); rustc refuses
//! to produce a static library without a `#[global_allocator]` if anything it links uses
//! `alloc`, so the build itself shows that opening, validating (error messages included) and
//! playing need no allocator, from bytes in memory or (`surfpack_bare_play_streamed`) from
//! storage read through a callback, as an SD card driver would. On the host it is an ordinary
//! library with a test.
#![cfg_attr(target_os = "none", no_std)]
#![allow(clippy::result_large_err)]

use core::fmt::Write;
use surfpack_runtime::formats::Checksum;
use surfpack_runtime::{Controller, ControllerConfig, Pack, ReadAt, SampleError, Scratch, StorageError};

#[cfg(target_os = "none")]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    loop {}
}

/// Why [`play`] stopped (no heap to box the pack error in).
#[derive(Debug)]
#[allow(clippy::large_enum_variant)]
pub enum BareError {
    Pack(surfpack_runtime::PackError),
    Sample(SampleError),
    /// The pack has no motion to play.
    Empty,
}

impl core::fmt::Display for BareError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            BareError::Pack(e) => write!(f, "{e}"),
            BareError::Sample(e) => write!(f, "{e}"),
            BareError::Empty => f.write_str("the pack has no motion"),
        }
    }
}

/// Opens `bytes` (a whole pack, 16-byte aligned), plays its first motion for `frames` frames at
/// 60 fps, asking for every other motion in turn, and leaves the last frame in `out` (world
/// space; `blend` is the controller's second buffer, `words` its decoding scratch of
/// [`Pack::scratch_len`] words). Returns the largest coordinate magnitude seen.
pub fn play(
    bytes: &[u8],
    frames: u32,
    out: &mut [[f32; 3]],
    blend: &mut [[f32; 3]],
    words: &mut [u32],
) -> Result<f32, BareError> {
    let pack = Pack::from_bytes(bytes).map_err(BareError::Pack)?;
    play_pack(&pack, frames, out, blend, Scratch::new(pack.vertex_count(), words))
}

/// Like [`play`], from storage without a map: the archive is read into `index`, the streams
/// through `page` (see `Pack::from_storage`).
pub fn play_streamed(
    store: &dyn ReadAt,
    index: &mut [u8],
    page: &mut [u16],
    frames: u32,
    out: &mut [[f32; 3]],
    blend: &mut [[f32; 3]],
    words: &mut [u32],
) -> Result<f32, BareError> {
    let pack = Pack::from_storage(store, index, page, Checksum::Verify).map_err(BareError::Pack)?;
    play_pack(
        &pack,
        frames,
        out,
        blend,
        Scratch::new(pack.vertex_count(), words).with_page(page),
    )
}

fn play_pack(
    pack: &Pack,
    frames: u32,
    out: &mut [[f32; 3]],
    blend: &mut [[f32; 3]],
    mut scratch: Scratch,
) -> Result<f32, BareError> {
    let pack = *pack;
    let first = pack.motions().next().ok_or(BareError::Empty)?;
    let mut controller = Controller::new(&pack, first, ControllerConfig::default()).ok_or(BareError::Empty)?;
    let motions = pack.motions().count() as u32;
    let mut largest = 0.0f32;
    for frame in 0..frames {
        if frame % 120 == 0 {
            let next = pack.motions().nth(((frame / 120) % motions) as usize).unwrap_or(first);
            controller.request(&pack, next);
        }
        controller.advance(&pack, 1.0 / 60.0);
        controller
            .sample(&pack, out, blend, &mut scratch)
            .map_err(BareError::Sample)?;
        largest = out.iter().flatten().fold(largest, |m, c| m.max(c.abs()));
    }
    Ok(largest)
}

/// Writes `error` into `buffer` as UTF-8 (cut to fit), returning the bytes written.
fn write_error(error: &BareError, buffer: &mut [u8]) -> usize {
    struct Cursor<'a>(&'a mut [u8], usize);
    impl Write for Cursor<'_> {
        fn write_str(&mut self, s: &str) -> core::fmt::Result {
            let n = s.len().min(self.0.len() - self.1);
            self.0[self.1..self.1 + n].copy_from_slice(&s.as_bytes()[..n]);
            self.1 += n;
            Ok(())
        }
    }
    let mut cursor = Cursor(buffer, 0);
    let _ = write!(cursor, "{error}");
    cursor.1
}

/// C entry point of [`play`]: returns the number of error bytes written to `error` (0 on
/// success) and the largest coordinate magnitude in `*largest`.
///
/// # Safety
/// Every pointer must be valid for its length (`out` and `blend` for `3 * vertices` floats);
/// `pack` must be 16-byte aligned.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn surfpack_bare_play(
    pack: *const u8,
    pack_len: usize,
    frames: u32,
    out: *mut f32,
    blend: *mut f32,
    vertices: usize,
    words: *mut u32,
    words_len: usize,
    largest: *mut f32,
    error: *mut u8,
    error_len: usize,
) -> usize {
    // SAFETY: the caller promises each pointer is valid for the given length.
    let (bytes, out, blend, words, error) = unsafe {
        (
            core::slice::from_raw_parts(pack, pack_len),
            core::slice::from_raw_parts_mut(out.cast::<[f32; 3]>(), vertices),
            core::slice::from_raw_parts_mut(blend.cast::<[f32; 3]>(), vertices),
            core::slice::from_raw_parts_mut(words, words_len),
            core::slice::from_raw_parts_mut(error, error_len),
        )
    };
    match play(bytes, frames, out, blend, words) {
        Ok(m) => {
            // SAFETY: as above.
            unsafe { *largest = m };
            0
        }
        Err(e) => write_error(&e, error),
    }
}

/// Storage behind a C read callback: `read(context, offset, buffer, len)` returns 0 when it
/// filled `len` bytes.
struct CallbackStore {
    read: unsafe extern "C" fn(*mut core::ffi::c_void, u64, *mut u8, usize) -> i32,
    context: *mut core::ffi::c_void,
    size: u64,
}

impl ReadAt for CallbackStore {
    fn size(&self) -> u64 {
        self.size
    }
    fn read_at(&self, offset: u64, buf: &mut [u8]) -> Result<(), StorageError> {
        // SAFETY: the caller of `surfpack_bare_play_streamed` promises the callback reads at
        // most `len` bytes into the buffer it is given.
        match unsafe { (self.read)(self.context, offset, buf.as_mut_ptr(), buf.len()) } {
            0 => Ok(()),
            _ => Err(StorageError),
        }
    }
}

/// C entry point of [`play_streamed`]: the pack (`size` bytes) is read through `read`, its
/// archive into `index` (`index_len` bytes) and its streams through `page` (`page_len` u16
/// words). Returns as [`surfpack_bare_play`].
///
/// # Safety
/// As [`surfpack_bare_play`]; `read` must write at most `len` bytes to its buffer.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn surfpack_bare_play_streamed(
    read: unsafe extern "C" fn(*mut core::ffi::c_void, u64, *mut u8, usize) -> i32,
    context: *mut core::ffi::c_void,
    size: u64,
    index: *mut u8,
    index_len: usize,
    page: *mut u16,
    page_len: usize,
    frames: u32,
    out: *mut f32,
    blend: *mut f32,
    vertices: usize,
    words: *mut u32,
    words_len: usize,
    largest: *mut f32,
    error: *mut u8,
    error_len: usize,
) -> usize {
    let store = CallbackStore { read, context, size };
    // SAFETY: the caller promises each pointer is valid for the given length.
    let (index, page, out, blend, words, error) = unsafe {
        (
            core::slice::from_raw_parts_mut(index, index_len),
            core::slice::from_raw_parts_mut(page, page_len),
            core::slice::from_raw_parts_mut(out.cast::<[f32; 3]>(), vertices),
            core::slice::from_raw_parts_mut(blend.cast::<[f32; 3]>(), vertices),
            core::slice::from_raw_parts_mut(words, words_len),
            core::slice::from_raw_parts_mut(error, error_len),
        )
    };
    match play_streamed(&store, index, page, frames, out, blend, words) {
        Ok(m) => {
            // SAFETY: as above.
            unsafe { *largest = m };
            0
        }
        Err(e) => write_error(&e, error),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[repr(C, align(16))]
    struct Aligned<T: ?Sized>(T);

    static CODED: &Aligned<[u8]> = &Aligned(*include_bytes!("../../../formats/tests/data/coded.pack"));

    #[test]
    fn plays_the_fixture_and_explains_a_damaged_copy() {
        let bytes = &CODED.0;
        let pack = Pack::from_bytes(bytes).unwrap();
        let n = pack.vertex_count();
        let (mut out, mut blend) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
        let mut words = vec![0u32; pack.scratch_len()];
        let largest = play(bytes, 600, &mut out, &mut blend, &mut words).unwrap();
        assert!(largest.is_finite() && largest > 0.0, "{largest}");

        let mut damaged = Aligned([0u8; 4096]);
        damaged.0[..bytes.len()].copy_from_slice(bytes);
        damaged.0[8] = 99; // the version
        let mut text = [0u8; 128];
        let mut m = 0.0;
        // SAFETY: every pointer is valid for its length; the buffer is 16-byte aligned.
        let written = unsafe {
            surfpack_bare_play(
                damaged.0.as_ptr(),
                bytes.len(),
                10,
                out.as_mut_ptr().cast(),
                blend.as_mut_ptr().cast(),
                n,
                words.as_mut_ptr(),
                words.len(),
                &mut m,
                text.as_mut_ptr(),
                text.len(),
            )
        };
        let text = core::str::from_utf8(&text[..written]).unwrap();
        assert!(text.starts_with("unsupported version 99, this build reads"), "{text}");
    }

    /// The callback of the streamed entry point: `context` is the fixture's bytes.
    unsafe extern "C" fn read_fixture(context: *mut core::ffi::c_void, offset: u64, buf: *mut u8, len: usize) -> i32 {
        // SAFETY: `context` is the fixture (a 'static slice) and `buf` holds `len` bytes.
        let bytes: &[u8] = unsafe { &*(context as *const &[u8]) };
        match bytes.get(offset as usize..offset as usize + len) {
            Some(src) => {
                unsafe { core::ptr::copy_nonoverlapping(src.as_ptr(), buf, len) };
                0
            }
            None => -1,
        }
    }

    #[test]
    fn plays_the_fixture_from_a_read_callback_as_from_memory() {
        let bytes: &[u8] = &CODED.0;
        let pack = Pack::from_bytes(bytes).unwrap();
        let n = pack.vertex_count();
        let (mut out, mut blend) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
        let mut words = vec![0u32; pack.scratch_len()];
        let mapped = play(bytes, 300, &mut out, &mut blend, &mut words).unwrap();
        let in_memory = out.clone();
        let (mut index, mut page) = (vec![0u8; pack.index_len() + 16], vec![0u16; 64]);
        let mut text = [0u8; 128];
        let mut largest = 0.0;
        let mut context = bytes;
        // SAFETY: every pointer is valid for its length; the callback reads the fixture.
        let written = unsafe {
            surfpack_bare_play_streamed(
                read_fixture,
                (&mut context as *mut &[u8]).cast(),
                bytes.len() as u64,
                index.as_mut_ptr(),
                index.len(),
                page.as_mut_ptr(),
                page.len(),
                300,
                out.as_mut_ptr().cast(),
                blend.as_mut_ptr().cast(),
                n,
                words.as_mut_ptr(),
                words.len(),
                &mut largest,
                text.as_mut_ptr(),
                text.len(),
            )
        };
        assert_eq!(written, 0, "{}", core::str::from_utf8(&text[..written]).unwrap());
        assert_eq!((largest, &out), (mapped, &in_memory));
    }
}
