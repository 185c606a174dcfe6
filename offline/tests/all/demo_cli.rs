//! `surfpack demo` end to end: it builds a pack that `surfpack verify` accepts, writes OBJ frames
//! on request that read back as the same surface, plays the same frames from its file without a
//! map as mapped, and refuses a bad resolution with a reason.

use std::process::{Command, Output};
use surfpack_offline::build::demo;
use surfpack_offline::import::obj;
use surfpack_runtime::formats::Checksum;
use surfpack_runtime::{Controller, ControllerConfig, Event, MappedPack, Motion, Pack, ReadAt, ScratchBuffer};

fn surfpack(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_surfpack"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn demo_builds_a_pack_that_verifies_and_obj_frames_that_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo out");
    let out_str = out.to_str().unwrap();
    let run = surfpack(&["demo", "--out", out_str, "--vertices", "2000", "--obj", "--json"]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let pack = out.join(demo::DEMO_PACK_FILE);
    let doc: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(doc["pack"]["file"].as_str(), pack.to_str());
    let clips: Vec<&str> = doc["pack"]["clips"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(clips, ["walk", "run", "jump", "idle"]);
    assert_eq!(doc["pack"]["spaces"][0]["parameters"][0]["unit"], "m/s");
    assert!(doc["obj_files"].as_u64().unwrap() > 0);
    assert!(doc["seconds"].as_f64().unwrap() > 0.0);
    let verify = surfpack(&["verify", pack.to_str().unwrap()]);
    assert!(verify.status.success(), "{}", String::from_utf8_lossy(&verify.stderr));

    // The OBJ frames are the generated ones, in world space (root motion applied).
    let character = demo::demo_character(2000).unwrap();
    let walk = character.sequence("walk").unwrap();
    let pattern = out.join("obj").join("walk_*.obj");
    let read = obj::load_sequence(&pattern, "walk", 30.0, true).unwrap();
    assert_eq!(read.vertex_count, character.vertex_count);
    assert_eq!(read.triangles, character.triangles);
    let frames = &read.sequences[0].frames;
    assert_eq!(frames.len(), walk.frames.len());
    let last = frames.len() - 1;
    let root = walk.root_motion.as_ref().unwrap()[last];
    for (v, p) in frames[last].iter().enumerate() {
        let expected = [
            walk.frames[last][v][0] + root.translation[0],
            walk.frames[last][v][1] + root.translation[1],
            walk.frames[last][v][2] + root.translation[2],
        ];
        for k in 0..3 {
            assert!((p[k] - expected[k]).abs() < 1e-5, "vertex {v}: {p:?} vs {expected:?}");
        }
    }

    streaming_plays_the_mapped_frames(&pack);
    kept_scratch_plays_the_frames_of_a_fresh_one(&pack);
}

/// A controller playing the demo through its graph with one scratch kept throughout (the
/// frames a source decoded stay, a transition's target decodes ahead while the request waits,
/// the motion being left keeps its slots) gives, at every transition's first frame and every
/// 20th frame, the frames of the same controller sampled with a new scratch, bit for bit.
fn kept_scratch_plays_the_frames_of_a_fresh_one(path: &std::path::Path) {
    let mapped = MappedPack::open(path).unwrap();
    let pack = mapped.pack();
    let motions: Vec<Motion> = pack.graph_motions().collect();
    let mut c = Controller::new(&pack, motions[0], ControllerConfig::default()).unwrap();
    let n = pack.vertex_count();
    let mut kept = ScratchBuffer::for_pack(&pack);
    let [mut out, mut blend, mut fresh, mut fresh_blend] = [(); 4].map(|_| vec![[0.0f32; 3]; n]);
    let (mut started, mut compared) = (0, 0);
    for frame in 0..1200usize {
        if frame % 100 == 0 {
            c.request(&pack, motions[(frame / 100) % motions.len()]);
        }
        c.set_parameter([0.5 + 3.0 * ((frame as f32) * 0.004).sin().abs(), 0.0]);
        c.advance(&pack, 1.0 / 60.0);
        let start = std::iter::from_fn(|| c.poll_event()).any(|e| matches!(e, Event::Started { .. }));
        started += start as usize;
        c.sample(&pack, &mut out, &mut blend, &mut kept.get()).unwrap();
        if start || frame % 20 == 0 {
            c.sample(
                &pack,
                &mut fresh,
                &mut fresh_blend,
                &mut ScratchBuffer::for_pack(&pack).get(),
            )
            .unwrap();
            let bits = |p: &[[f32; 3]]| p.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
            assert!(bits(&out) == bits(&fresh), "frame {frame} differs from a new scratch's");
            compared += 1;
        }
    }
    assert!(started >= 6, "{started} transitions started");
    println!("kept scratch: {compared} frames the same as with a new scratch, {started} transitions");
}

/// Storage that counts the bytes it reads (a file read with positioned reads, no map).
struct CountingFile {
    file: std::fs::File,
    bytes_read: std::cell::Cell<u64>,
}

impl ReadAt for CountingFile {
    fn size(&self) -> u64 {
        self.file.size()
    }
    fn read_at(&self, offset: u64, buf: &mut [u8]) -> Result<(), surfpack_runtime::StorageError> {
        self.bytes_read.set(self.bytes_read.get() + buf.len() as u64);
        self.file.read_at(offset, buf)
    }
}

/// The demo pack played from its file without a map, through a 64 KiB page buffer, gives the
/// frames of the mapped pack bit for bit: every motion of the graph requested in turn with the
/// locomotion parameter swept, 40 s at 60 Hz.
fn streaming_plays_the_mapped_frames(path: &std::path::Path) {
    const PAGE_WORDS: usize = 32 * 1024;
    let run = |pack: &Pack, scratch: &mut ScratchBuffer, store: Option<&CountingFile>| {
        let first = pack.graph_motions().next().unwrap();
        let mut c = Controller::new(pack, first, ControllerConfig::default()).unwrap();
        let n = pack.vertex_count();
        let (mut out, mut blend) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
        let motions: Vec<Motion> = pack.graph_motions().collect();
        let (mut frames, mut most_read) = (Vec::new(), 0u64);
        for frame in 0..2400usize {
            if frame % 150 == 0 {
                c.request(pack, motions[(frame / 150) % motions.len()]);
            }
            c.set_parameter([0.5 + 3.0 * ((frame as f32) * 0.004).sin().abs(), 0.0]);
            let before = store.map_or(0, |s| s.bytes_read.get());
            c.advance(pack, 1.0 / 60.0);
            c.sample(pack, &mut out, &mut blend, &mut scratch.get()).unwrap();
            // Frame 0 decodes the displacement bases once; after it, steady playback.
            if frame > 0 {
                most_read = most_read.max(store.map_or(0, |s| s.bytes_read.get()) - before);
            }
            if frame % 4 == 0 {
                frames.extend(out.iter().flat_map(|p| p.map(f32::to_bits)));
            }
        }
        (frames, most_read)
    };
    let mapped = MappedPack::open(path).unwrap();
    let (expected, _) = run(&mapped.pack(), &mut ScratchBuffer::for_pack(&mapped.pack()), None);
    let store = CountingFile {
        file: std::fs::File::open(path).unwrap(),
        bytes_read: Default::default(),
    };
    let mut index = vec![0u8; mapped.pack().index_len() + 16];
    let mut page = vec![0u16; PAGE_WORDS];
    let pack = Pack::from_storage(&store, &mut index, &mut page, Checksum::Verify).unwrap();
    let opened = store.bytes_read.get();
    let mut scratch = ScratchBuffer::with_page_words(&pack, PAGE_WORDS);
    let (frames, most_read) = run(&pack, &mut scratch, Some(&store));
    assert!(
        frames == expected,
        "the streamed demo pack played other frames than the mapped one"
    );
    let f = pack.footprint();
    println!(
        "demo streamed through a {} KiB page: same frames as mapped; index {} bytes, open read {opened} bytes (checksum), \
         then {} bytes in 2400 frames, at most {most_read} in one frame after the first (Footprint::touched_per_frame {}); memory {} bytes (state, scratch, vertex buffers, index, page)",
        2 * PAGE_WORDS / 1024,
        pack.index_len(),
        store.bytes_read.get() - opened,
        f.touched_per_frame,
        f.streamed_bytes(2 * PAGE_WORDS)
    );
}

#[test]
fn demo_refuses_a_bad_resolution() {
    let dir = tempfile::tempdir().unwrap();
    let run = surfpack(&["demo", "--out", dir.path().to_str().unwrap(), "--vertices", "10"]);
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("10 vertices") && stderr.contains("1700..=200000"),
        "{stderr}"
    );
    assert!(!dir.path().join(demo::DEMO_PACK_FILE).exists());
}
