//! Playing from storage without a memory map (`Pack::from_storage`): the same frames, bit for
//! bit, as the mapped pack, whatever the page size; storage that fails gives errors, not panics.

mod common;

use common::*;
use std::cell::Cell;
use surfpack_formats::{Checksum, PackError};
use surfpack_runtime::{
    ClipPlayer, Controller, ControllerConfig, Motion, Pack, ReadAt, SampleError, ScratchBuffer, StorageError,
};

const DT: f32 = 1.0 / 60.0;

/// Storage over bytes that counts its reads and can be told to fail from a given read on.
struct CountingStore<'a> {
    bytes: &'a [u8],
    reads: Cell<usize>,
    bytes_read: Cell<u64>,
    fail_after: Cell<usize>,
}

impl<'a> CountingStore<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        CountingStore {
            bytes,
            reads: Cell::new(0),
            bytes_read: Cell::new(0),
            fail_after: Cell::new(usize::MAX),
        }
    }
}

impl ReadAt for CountingStore<'_> {
    fn size(&self) -> u64 {
        self.bytes.len() as u64
    }
    fn read_at(&self, offset: u64, buf: &mut [u8]) -> Result<(), StorageError> {
        self.reads.set(self.reads.get() + 1);
        if self.reads.get() > self.fail_after.get() {
            return Err(StorageError);
        }
        self.bytes_read.set(self.bytes_read.get() + buf.len() as u64);
        self.bytes.read_at(offset, buf)
    }
}

/// Every frame of a controller run (a parameter change, requests back and forth), as bits.
fn controller_frames(pack: &Pack, scratch: &mut ScratchBuffer) -> Vec<u32> {
    let mut c = Controller::new(pack, Motion::Space(0), ControllerConfig::default()).unwrap();
    let (mut out, mut blend) = (vec![[0.0f32; 3]; VERTICES], vec![[0.0f32; 3]; VERTICES]);
    let mut all = Vec::new();
    for frame in 0..400 {
        if frame == 30 {
            c.set_parameter([3.0, 0.0]);
        }
        if frame % 97 == 0 {
            let target = if c.current().motion == Motion::Space(0) {
                Motion::Clip(2)
            } else {
                Motion::Space(0)
            };
            c.request(pack, target);
        }
        c.advance(pack, DT);
        c.sample(pack, &mut out, &mut blend, &mut scratch.get()).unwrap();
        all.extend(out.iter().flat_map(|p| p.map(f32::to_bits)));
    }
    all
}

/// Every stored frame of every clip, forwards then from the end backwards (jumps to key frames).
fn clip_frames_of(pack: &Pack, scratch: &mut ScratchBuffer) -> Vec<u32> {
    let mut out = vec![[0.0f32; 3]; pack.vertex_count()];
    let mut all = Vec::new();
    for c in 0..pack.clip_count() {
        let clip = pack.clip(c).unwrap();
        let n = clip.frame_count();
        for f in (0..n).chain((0..n).rev()) {
            clip.decode_frame(f, &mut scratch.get(), &mut out).unwrap();
            all.extend(out.iter().flat_map(|p| p.map(f32::to_bits)));
        }
        let mut player = ClipPlayer::new(pack, c).unwrap();
        for _ in 0..90 {
            player.advance(DT);
            player.sample(pack, &mut scratch.get(), &mut out).unwrap();
            all.extend(out.iter().flat_map(|p| p.map(f32::to_bits)));
        }
    }
    all
}

fn coded_fixture() -> surfpack_formats::write::AlignedBytes {
    let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../formats/tests/data/coded.pack")).unwrap();
    surfpack_formats::write::aligned_copy(&bytes)
}

#[test]
fn a_streamed_pack_plays_the_mapped_frames_at_any_page_size() {
    // u16 grid clips, a correction table and bridges (modes and weights decoded through the page).
    let bytes = with_bridges(pack_contents(true));
    let mapped = Pack::from_bytes(&bytes).unwrap();
    let expected = controller_frames(&mapped, &mut ScratchBuffer::for_pack(&mapped));
    for page_words in [surfpack_runtime::MIN_PAGE_WORDS, 100, 4096, 32 * 1024] {
        let store = CountingStore::new(&bytes);
        let mut index = vec![0u8; mapped.index_len() + 16];
        let mut page = vec![0u16; page_words];
        let pack = Pack::from_storage(&store, &mut index, &mut page, Checksum::Verify).unwrap();
        assert!(pack.is_streamed());
        let opened = store.bytes_read.get();
        let mut scratch = ScratchBuffer::with_page_words(&pack, page_words);
        assert_eq!(
            controller_frames(&pack, &mut scratch),
            expected,
            "page of {page_words} words"
        );
        println!(
            "page {page_words} words: open read {opened} bytes, 400 frames read {} bytes in {} reads",
            store.bytes_read.get() - opened,
            store.reads.get()
        );
    }
}

#[test]
fn a_streamed_coded_clip_decodes_the_mapped_frames() {
    let bytes = coded_fixture();
    let mapped = Pack::from_bytes(&bytes).unwrap();
    let expected = clip_frames_of(&mapped, &mut ScratchBuffer::for_pack(&mapped));
    for page_words in [surfpack_runtime::MIN_PAGE_WORDS, 37, 8192] {
        let store = CountingStore::new(&bytes);
        let mut index = vec![0u8; mapped.index_len() + 16];
        let mut page = vec![0u16; page_words];
        let pack = Pack::from_storage(&store, &mut index, &mut page, Checksum::Verify).unwrap();
        let mut scratch = ScratchBuffer::with_page_words(&pack, page_words);
        let opened = store.reads.get();
        assert_eq!(
            clip_frames_of(&pack, &mut scratch),
            expected,
            "page of {page_words} words"
        );
        println!(
            "page {page_words} words: the frames read in {} reads",
            store.reads.get() - opened
        );
    }
}

#[test]
fn opening_from_storage_checks_what_opening_bytes_checks() {
    let bytes = coded_fixture();
    let mapped = Pack::from_bytes(&bytes).unwrap();
    let mut page = vec![0u16; 64];
    // The index buffer must hold the archive.
    let mut small = vec![0u8; mapped.index_len() / 2];
    let err = Pack::from_storage(&CountingStore::new(&bytes), &mut small, &mut page, Checksum::Verify)
        .err()
        .unwrap();
    assert!(matches!(err, PackError::IndexBufferTooSmall { .. }), "{err}");
    assert!(err.to_string().contains("the buffer given for it has"), "{err}");
    // A flipped bit in the bulk section fails the checksum (the archive alone would pass).
    let mut damaged = bytes.to_vec();
    let last = damaged.len() - 3;
    damaged[last] ^= 0x10;
    let mut index = vec![0u8; mapped.index_len() + 16];
    let err = Pack::from_storage(&CountingStore::new(&damaged), &mut index, &mut page, Checksum::Verify)
        .err()
        .unwrap();
    assert!(matches!(err, PackError::ChecksumMismatch { .. }), "{err}");
    // So does one in the archive, which is hashed from the index buffer rather than read again.
    let mut damaged = bytes.to_vec();
    damaged[surfpack_formats::HEADER_LEN + 20] ^= 0x01;
    let err = Pack::from_storage(&CountingStore::new(&damaged), &mut index, &mut page, Checksum::Verify)
        .err()
        .unwrap();
    assert!(matches!(err, PackError::ChecksumMismatch { .. }), "{err}");
    // A truncated file is refused by its length before anything is read into the index.
    let err = Pack::from_storage(
        &CountingStore::new(&bytes[..bytes.len() - 10]),
        &mut index,
        &mut page,
        Checksum::Skip,
    )
    .err()
    .unwrap();
    assert!(matches!(err, PackError::Truncated { .. }), "{err}");
    // Storage that cannot read is named with the offset.
    let store = CountingStore::new(&bytes);
    store.fail_after.set(1);
    let err = Pack::from_storage(&store, &mut index, &mut page, Checksum::Verify)
        .err()
        .unwrap();
    assert!(matches!(err, PackError::Storage { offset: 48, .. }), "{err}");
}

#[test]
fn failing_storage_while_playing_is_an_error_and_a_retry_reads_again() {
    let bytes = coded_fixture();
    let store = CountingStore::new(&bytes);
    let mapped = Pack::from_bytes(&bytes).unwrap();
    let mut index = vec![0u8; mapped.index_len() + 16];
    let mut page = vec![0u16; 64];
    let pack = Pack::from_storage(&store, &mut index, &mut page, Checksum::Skip).unwrap();
    let mut scratch = ScratchBuffer::with_page_words(&pack, 64);
    let mut out = vec![[0.0f32; 3]; pack.vertex_count()];
    let clip = (0..pack.clip_count())
        .find(|&c| {
            matches!(
                pack.clip(c).unwrap().encoding(),
                surfpack_formats::ArchivedPositionEncoding::Predictive(_)
            )
        })
        .unwrap();
    let clip = pack.clip(clip).unwrap();
    store.fail_after.set(store.reads.get());
    let err = clip.decode_frame(3, &mut scratch.get(), &mut out).unwrap_err();
    assert!(matches!(err, SampleError::Storage { .. }), "{err}");
    store.fail_after.set(usize::MAX);
    clip.decode_frame(3, &mut scratch.get(), &mut out).unwrap();
    let mut expected = vec![[0.0f32; 3]; pack.vertex_count()];
    let m = mapped.clip(mapped.find_clip(clip.name()).unwrap()).unwrap();
    m.decode_frame(3, &mut ScratchBuffer::for_pack(&mapped).get(), &mut expected)
        .unwrap();
    assert_eq!(
        out, expected,
        "the retry decodes the frame, not the zeros of the failed read"
    );
    // Without a page buffer a streamed pack says what it needs.
    let err = clip
        .decode_frame(5, &mut ScratchBuffer::with_page_words(&pack, 0).get(), &mut out)
        .unwrap_err();
    assert!(matches!(err, SampleError::PageTooSmall { .. }), "{err}");
}
