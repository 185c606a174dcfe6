//! The clip codec (issue 12) end to end: encoded by the builder, decoded by the runtime.

use surfpack_formats::write::aligned_copy;
use surfpack_formats::{Checksum, PackContents, PositionEncoding};
use surfpack_offline::character::Character;
use surfpack_offline::codec;
use surfpack_offline::encode::encode_character_with;
use surfpack_offline::fixtures::limb::{limb_character, LimbSpec};
use surfpack_runtime::{ClipPlayer, Pack, Scratch, ScratchBuffer};

/// The flexing limb with a teleport in the middle of its clip (large residuals: the escape
/// symbols and their extra bits), and a jitter of about 20 times the tolerance so it is not of
/// low rank (a smooth flex would be stored modal, `codec::modal`).
fn limb() -> Character {
    let mut c = limb_character(&LimbSpec::with_vertex_count(600, 70));
    let frames = &mut c.sequences[0].frames;
    for frame in frames[40..45].iter_mut() {
        for p in frame.iter_mut() {
            p[0] += 3.0;
        }
    }
    for (f, frame) in frames.iter_mut().enumerate() {
        for (v, p) in frame.iter_mut().enumerate() {
            p[1] += 5e-3 * jitter(f, v);
        }
    }
    c
}

/// A deterministic value in `[-0.5, 0.5)` per frame and vertex (formats/tests/layout.rs has the
/// same): noise, so a clip is of full rank.
fn jitter(f: usize, v: usize) -> f32 {
    // lowbias32 (a multiply alone would give a sawtooth of a linear phase: of low rank).
    let mut x = (f * 4096 + v) as u32;
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    (x >> 8) as f32 / 16_777_216.0 - 0.5
}

fn distance(a: [f32; 3], b: [f32; 3]) -> f32 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f32>().sqrt()
}

fn contents(bytes: &[u8]) -> PackContents {
    let aligned = aligned_copy(bytes);
    surfpack_formats::contents(&aligned, Checksum::Verify).unwrap()
}

/// Plays every frame of clip 0 of pack `bytes` with the runtime, asserts each vertex within
/// `bound` of `character`'s first sequence, and returns the largest distance.
fn decoded_error(bytes: &[u8], character: &Character, bound: f32) -> f32 {
    let aligned = aligned_copy(bytes);
    let pack = Pack::from_bytes(&aligned).unwrap();
    let mut scratch = ScratchBuffer::for_pack(&pack);
    let mut out = vec![[0.0f32; 3]; pack.vertex_count()];
    let mut worst = 0.0f32;
    for (f, frame) in character.sequences[0].frames.iter().enumerate() {
        pack.clip(0)
            .unwrap()
            .decode_frame(f, &mut scratch.get(), &mut out)
            .unwrap();
        for (v, (got, want)) in out.iter().zip(frame).enumerate() {
            let d = distance(*got, *want);
            assert!(
                d <= bound,
                "frame {f} vertex {v}: {got:?} against {want:?}, {d:e} over {bound:e}"
            );
            worst = worst.max(d);
        }
    }
    worst
}

#[test]
fn every_frame_decodes_within_the_tolerance_and_smaller_than_the_u16_grid() {
    let character = limb();
    let (_, diagonal) = codec::bounds(&character);
    let tolerance = 1e-4;
    let (coded, _) = encode_character_with(&character, tolerance).unwrap();
    let (raw, _) = encode_character_with(&character, 0.0).unwrap();
    let PositionEncoding::Predictive(p) = &contents(&coded).clips[0].positions else {
        panic!("the limb is not coded");
    };
    // Format 10: predicted from vertex parents (so the decoder's parented paths are the ones
    // checked here and below).
    println!("limb: coding flags {:#x}", p.flags);
    assert_ne!(p.flags & surfpack_formats::coding::FLAG_PARENTS, 0);
    // The limb's vertices move with their neighbours (its bend, and the jump of frames 40-44):
    // each vertex's motion is predicted from its parent's, so the decoder's parented inter
    // frames are checked below too.
    assert_ne!(p.flags & surfpack_formats::coding::FLAG_NEIGHBOUR, 0);
    assert!(matches!(
        contents(&raw).clips[0].positions,
        PositionEncoding::QuantizedU16(_)
    ));
    println!("limb: {} bytes coded, {} on the u16 grid", coded.len(), raw.len());
    assert!(coded.len() * 3 < raw.len(), "{} vs {}", coded.len(), raw.len());

    let worst = decoded_error(&coded, &character, tolerance * diagonal);
    println!("largest error {:.3e} of the diagonal", worst / diagonal);
    assert!(worst <= tolerance * diagonal, "{worst} > {}", tolerance * diagonal);
    // Not far below either: the grid is as coarse as the tolerance allows.
    assert!(worst > 0.3 * tolerance * diagonal, "{worst} is far below the tolerance");
}

#[test]
fn any_order_of_access_gives_the_same_bits_as_playing_forwards() {
    any_order_of_access_gives_the_same_bits(&limb(), "predictive");
    // The flex without its jitter is smooth: stored modal (its frames cached in the slot).
    let smooth = limb_character(&LimbSpec::with_vertex_count(600, 70));
    any_order_of_access_gives_the_same_bits(&smooth, "modal");
}

fn any_order_of_access_gives_the_same_bits(character: &Character, encoding: &str) {
    let (bytes, _) = encode_character_with(character, 2e-4).unwrap();
    let aligned = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&aligned).unwrap();
    let clip = pack.clip(0).unwrap();
    let stored = match clip.encoding() {
        surfpack_formats::ArchivedPositionEncoding::Predictive(_) => "predictive",
        surfpack_formats::ArchivedPositionEncoding::Modal(_) => "modal",
        _ => "other",
    };
    assert_eq!(stored, encoding);
    let frames = clip.frame_count();
    let n = pack.vertex_count();
    let mut forwards = Vec::new();
    let mut scratch = ScratchBuffer::for_pack(&pack);
    let mut out = vec![[0.0f32; 3]; n];
    for f in 0..frames {
        clip.decode_frame(f, &mut scratch.get(), &mut out).unwrap();
        forwards.push(out.clone());
    }
    // Backwards, in jumps, and with a fresh scratch each time.
    let order: Vec<usize> = (0..frames).rev().chain((0..frames).map(|i| i * 37 % frames)).collect();
    for &f in &order {
        clip.decode_frame(f, &mut scratch.get(), &mut out).unwrap();
        assert!(out == forwards[f], "frame {f} differs");
        clip.decode_frame(f, &mut ScratchBuffer::for_pack(&pack).get(), &mut out)
            .unwrap();
        assert!(out == forwards[f], "frame {f} differs from a fresh scratch");
    }
    // A player between two frames, looping over the end, interpolates the decoded frames.
    let mut player = ClipPlayer::new(&pack, 0).unwrap();
    for time in [0.5, frames as f64 - 0.25, 33.75] {
        player.set_time(time / clip.fps() as f64);
        let (a, b, t) = player.frame_pair();
        player.sample(&pack, &mut scratch.get(), &mut out).unwrap();
        for v in 0..n {
            for k in 0..3 {
                let want = forwards[a][v][k] * (1.0 - t) + forwards[b][v][k] * t;
                assert!((out[v][k] - want).abs() <= 1e-5 * want.abs().max(1.0), "time {time}");
            }
        }
    }
    // Between frames: playing on decodes the next frame and blends in one pass, playing
    // backwards blends frames already decoded; the bits are the same.
    let times: Vec<f64> = (0..frames - 1).map(|f| (f as f64 + 0.3) / clip.fps() as f64).collect();
    let mut fresh = ScratchBuffer::for_pack(&pack);
    let ahead: Vec<Vec<[f32; 3]>> = times
        .iter()
        .map(|&time| {
            player.set_time(time);
            player.sample(&pack, &mut fresh.get(), &mut out).unwrap();
            out.clone()
        })
        .collect();
    for (i, &time) in times.iter().enumerate().rev() {
        player.set_time(time);
        player.sample(&pack, &mut fresh.get(), &mut out).unwrap();
        assert!(out == ahead[i], "time {time} differs played backwards");
    }
}

#[test]
fn a_coded_pack_needs_scratch_and_a_raw_one_none() {
    let (bytes, _) = encode_character_with(&limb(), 1e-4).unwrap();
    let aligned = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&aligned).unwrap();
    let mut out = vec![[0.0f32; 3]; pack.vertex_count()];
    let err = pack
        .clip(0)
        .unwrap()
        .decode_frame(3, &mut Scratch::empty(), &mut out)
        .unwrap_err();
    assert!(err.to_string().contains("scratch"), "{err}");
    assert!(pack.scratch_len() > 0);
    let (raw, _) = encode_character_with(&limb(), 0.0).unwrap();
    let raw = aligned_copy(&raw);
    let raw = Pack::from_bytes(&raw).unwrap();
    assert_eq!(raw.scratch_len(), 0);
    // The footprint: scratch as stated, a u16 clip reads two frames of 6 bytes per vertex per
    // source (twice during a blend), a coded one its largest frame stream.
    let (coded, plain) = (pack.footprint(), raw.footprint());
    let n = pack.vertex_count();
    assert_eq!(coded.scratch_bytes, pack.scratch_len() * 4);
    assert_eq!(plain.scratch_bytes, 0);
    assert_eq!(plain.touched_per_frame, 2 * 2 * 6 * n);
    assert!(coded.touched_per_frame > 0 && coded.touched_per_frame < plain.touched_per_frame);
    assert_eq!(coded.vertex_buffer_bytes, 2 * 12 * n);
    assert_eq!(
        coded.runtime_bytes(),
        coded.controller_bytes + coded.scratch_bytes + coded.vertex_buffer_bytes
    );
    assert_eq!(coded.pack_bytes, aligned.len());
}

#[test]
fn a_corrupt_stream_decodes_to_something_without_panicking() {
    let (bytes, _) = encode_character_with(&limb(), 1e-4).unwrap();
    let mut contents = contents(&bytes);
    let PositionEncoding::Predictive(p) = &mut contents.clips[0].positions else {
        panic!("not coded");
    };
    let mut seed = 12345u32;
    for w in p.data.iter_mut() {
        seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
        if seed >> 28 == 0 {
            *w = (seed >> 8) as u16;
        }
    }
    // Shorter streams than the frames need: the decoder reads zeros past the end.
    let cut = p.frame_offsets[2] as usize;
    p.data.drain(cut - 3..cut);
    for o in p.frame_offsets[2..].iter_mut() {
        *o -= 3;
    }
    let bytes = surfpack_formats::write::encode_pack(&contents);
    let aligned = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&aligned).unwrap();
    let mut scratch = ScratchBuffer::for_pack(&pack);
    let mut out = vec![[0.0f32; 3]; pack.vertex_count()];
    for f in 0..pack.clip(0).unwrap().frame_count() {
        pack.clip(0)
            .unwrap()
            .decode_frame(f, &mut scratch.get(), &mut out)
            .unwrap();
    }
}

/// The small coded pack `formats/tests/layout.rs` decodes with its reference reader (written
/// from docs/FORMAT.md alone): 40 vertices, 40 frames (two key frames), vertex 2 jumping far
/// at frame 3 (escape symbols). `layout.rs` has the same formula.
/// A strip of 40 vertices whose numbers jump 7 places along it (vertex `v` sits at place
/// `7 v mod 40`), so the vertex before is a poor predictor and the clip uses vertex parents; a
/// bump travels along it (a clip of high rank: a smooth one would be stored modal), and the whole
/// strip is lifted by a random amount each frame, so each vertex's motion is predicted from its
/// parent's (`FLAG_NEIGHBOUR`: the runtime's tests then reach its parented inter frames).
fn fixture_character() -> Character {
    let place = |v: u32| (7 * v) % 40;
    let vertex_at = |u: u32| (23 * u) % 40; // 7 * 23 = 1 (mod 40)
    let frames = (0..40)
        .map(|f| {
            (0..40)
                .map(|v| {
                    // The same jitter as layout.rs's (a clip of high rank, stored predictive).
                    let jitter =
                        2.0 * ((((f * 40 + v as usize) as u32).wrapping_mul(2_654_435_761) >> 24) as f32 / 255.0 - 0.5);
                    // The whole strip lifted by a random amount each frame (the same as
                    // layout.rs's): the vertices move together, so the clip predicts each
                    // vertex's motion from its parent's (`FLAG_NEIGHBOUR`).
                    let lift = 8.0 * (((f as u32 + 1000).wrapping_mul(2_654_435_761) >> 24) as f32 / 255.0 - 0.5);
                    let (f, u) = (f as f32, place(v) as f32);
                    let jump = if f == 3.0 && u == 2.0 { 40.0 } else { 0.0 };
                    [
                        u + 0.1 * f,
                        (u * 0.7 + f * 0.3).sin() + jump + 2.0 * (-(u - f).powi(2) / 4.0).exp() + jitter + lift,
                        0.05 * f * u,
                    ]
                })
                .collect()
        })
        .collect();
    Character {
        skinning: None,
        name: "fixture".into(),
        vertex_count: 40,
        triangles: (0..38)
            .map(|i| [vertex_at(i), vertex_at(i + 1), vertex_at(i + 2)])
            .collect(),
        render: None,
        sequences: vec![surfpack_offline::Sequence {
            joints: None,
            name: "wave".into(),
            fps: 30.0,
            looping: false,
            frames,
            root_motion: None,
        }],
    }
}

#[test]
fn the_reference_reader_fixture_is_what_the_encoder_writes() {
    let character = fixture_character();
    let (bytes, _) = encode_character_with(&character, 1e-3).unwrap();
    let pack = contents(&bytes);
    let PositionEncoding::Predictive(p) = &pack.clips[0].positions else {
        panic!("not predictive: {:?}", std::mem::discriminant(&pack.clips[0].positions));
    };
    // The vertex before is 7 places away along the strip: the clip is predicted from parents,
    // each an earlier neighbour on the strip.
    assert_ne!(p.flags & surfpack_formats::coding::FLAG_PARENTS, 0);
    // The strip moves together: each vertex's motion is predicted from its parent's.
    assert_ne!(p.flags & surfpack_formats::coding::FLAG_NEIGHBOUR, 0);
    assert_eq!(pack.vertex_parents.len(), 40);
    let place = |v: u32| (7 * v) % 40;
    for (v, &parent) in pack.vertex_parents.iter().enumerate().skip(1) {
        assert!((parent as usize) < v);
        let gap = place(v as u32).abs_diff(place(parent));
        assert!(gap <= 2 || parent == v as u32 - 1, "vertex {v}: parent {parent}");
    }
    // The runtime plays every frame within the tolerance (its parented inter frames).
    decoded_error(&bytes, &character, 1e-3 * codec::bounds(&character).1);
    same_as_fixture(&bytes, "coded.pack");
}

/// The skinned fixture `formats/tests/layout.rs` decodes with its reference reader: a strip of
/// 120 vertices along x, bending at x = 30 about z by 0.03 radians a frame over 60 frames, joint
/// 1's weight rising from 0 at x = 24 to 1 at x = 36 (`layout.rs` has the same formula).
fn skinned_fixture_character() -> Character {
    let n = 120;
    let bind: Vec<[f32; 3]> = (0..n).map(|v| [(v / 2) as f32, (v % 2) as f32, 0.0]).collect();
    let influences: Vec<Vec<(u32, f32)>> = bind
        .iter()
        .map(|b| {
            let w1 = ((b[0] - 24.0) / 12.0).clamp(0.0, 1.0);
            [(0u32, 1.0 - w1), (1, w1)]
                .into_iter()
                .filter(|&(_, w)| w != 0.0)
                .collect()
        })
        .collect();
    let pose = |f: usize| -> Vec<[f32; 12]> {
        let (s, c) = (0.03 * f as f32).sin_cos();
        // Rotation about z through (12, 0.5): translation = pivot - R pivot.
        let (px, py) = (30.0f32, 0.5f32);
        let t = [px - (c * px - s * py), py - (s * px + c * py), 0.0];
        vec![
            [1., 0., 0., 0., 1., 0., 0., 0., 1., 0., 0., 0.],
            [c, s, 0., -s, c, 0., 0., 0., 1., t[0], t[1], t[2]],
        ]
    };
    let frames: Vec<Vec<[f32; 3]>> = (0..60)
        .map(|f| {
            let (s, c) = (0.03 * f as f32).sin_cos();
            bind.iter()
                .map(|b| {
                    let (x, y) = (b[0], b[1]);
                    let w1 = ((x - 24.0) / 12.0).clamp(0.0, 1.0);
                    let (dx, dy) = (x - 30.0, y - 0.5);
                    let bent = [30.0 + c * dx - s * dy, 0.5 + s * dx + c * dy];
                    [(1.0 - w1) * x + w1 * bent[0], (1.0 - w1) * y + w1 * bent[1], 0.0]
                })
                .collect()
        })
        .collect();
    assert!(surfpack_offline::codec::skin::reproduces(
        &surfpack_offline::character::Skinning {
            joint_count: 2,
            bind: bind.clone(),
            influences: influences.clone(),
        },
        &(0..60).map(pose).collect::<Vec<_>>(),
        &frames,
        1e-4
    ));
    Character {
        skinning: Some(surfpack_offline::character::Skinning {
            joint_count: 2,
            bind,
            influences,
        }),
        name: "bend".into(),
        vertex_count: n,
        triangles: (0..n as u32 - 2)
            .map(|i| {
                if i % 2 == 0 {
                    [i, i + 2, i + 1]
                } else {
                    [i, i + 1, i + 2]
                }
            })
            .collect(),
        render: None,
        sequences: vec![surfpack_offline::Sequence {
            joints: Some((0..60).map(pose).collect()),
            name: "bend".into(),
            fps: 30.0,
            looping: false,
            frames,
            root_motion: None,
        }],
    }
}

#[test]
fn the_skinned_reference_fixture_is_what_the_encoder_writes() {
    let (bytes, _) = encode_character_with(&skinned_fixture_character(), 1e-3).unwrap();
    assert!(matches!(
        contents(&bytes).clips[0].positions,
        PositionEncoding::Skinned(_)
    ));
    same_as_fixture(&bytes, "skinned.pack");
}

/// The modal fixture's source (formats/tests/layout.rs has the same formula and decodes
/// tests/data/modal.pack, written from it at tolerance 1e-3): a strip of 40 vertices whose
/// frames are the mean plus two shapes, `y` swelling with `sin` and `z` tilting with `cos` of
/// time: rank 2 about the mean, as a morph-target source is.
fn modal_fixture_position(f: usize, v: usize) -> [f32; 3] {
    let (t, u) = (f as f32 * 0.2, v as f32);
    [u, (0.3 * u).sin() * (1.0 + 0.5 * t.sin()), 0.1 * u * (2.0 * t).cos()]
}

#[test]
fn the_modal_reference_fixture_is_what_the_encoder_writes() {
    let n = 40;
    let character = Character {
        skinning: None,
        name: "modal".into(),
        vertex_count: n,
        triangles: (0..n as u32 - 2)
            .map(|i| {
                if i % 2 == 0 {
                    [i, i + 1, i + 2]
                } else {
                    [i, i + 2, i + 1]
                }
            })
            .collect(),
        render: None,
        sequences: vec![surfpack_offline::Sequence {
            joints: None,
            name: "sway".into(),
            fps: 30.0,
            looping: true,
            frames: (0..30)
                .map(|f| (0..n).map(|v| modal_fixture_position(f, v)).collect())
                .collect(),
            root_motion: None,
        }],
    };
    let tolerance = 1e-3;
    let (bytes, _) = encode_character_with(&character, tolerance).unwrap();
    let PositionEncoding::Modal(m) = &contents(&bytes).clips[0].positions else {
        panic!("not modal");
    };
    assert_eq!(contents(&bytes).displacements[m.basis as usize].rank, 2);
    // The runtime plays every frame within the tolerance.
    decoded_error(&bytes, &character, tolerance * codec::bounds(&character).1);
    same_as_fixture(&bytes, "modal.pack");
}

/// `bytes` are `formats/tests/data/<name>` (written there with `SURFPACK_WRITE_FIXTURES=1`).
fn same_as_fixture(bytes: &[u8], name: &str) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../formats/tests/data")
        .join(name);
    if std::env::var_os("SURFPACK_WRITE_FIXTURES").is_some() {
        std::fs::write(&path, bytes).unwrap();
    }
    let stored = std::fs::read(&path).unwrap();
    assert!(
        stored == bytes,
        "{} is not what the encoder writes now; rerun with SURFPACK_WRITE_FIXTURES=1 and check layout.rs",
        path.display()
    );
}

/// A fan whose every vertex is best predicted from its centre, vertex 0: the parents' list is
/// then the identity of "how far back" (`v - 0 = v`), which an index list stores in no bytes
/// (width 0). The runtime decoded such packs without their parents until format 13.
#[test]
fn a_pack_whose_parents_are_all_vertex_0_decodes_within_the_tolerance() {
    let ring = [[4.0f32, 0.0, 0.0], [0.0, 4.0, 0.0], [-4.0, 0.0, 0.0], [0.0, -4.0, 0.0]];
    let frames: Vec<Vec<[f32; 3]>> = (0..40)
        .map(|f| {
            let t = f as f32 * 0.3;
            let centre = [t.sin(), (1.3 * t).cos(), 0.5 * t];
            let mut frame = vec![centre];
            // Each ring vertex moves with the centre (plus a little noise of its own).
            frame.extend(
                ring.iter()
                    .enumerate()
                    .map(|(k, r)| [0, 1, 2].map(|a| centre[a] + r[a] + 1e-3 * jitter(f, k + 1))),
            );
            frame
        })
        .collect();
    let character = Character {
        name: "fan".into(),
        vertex_count: 5,
        triangles: vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]],
        render: None,
        sequences: vec![surfpack_offline::character::Sequence {
            name: "sway".into(),
            fps: 30.0,
            looping: false,
            frames,
            root_motion: None,
            joints: None,
        }],
        skinning: None,
    };
    let (_, diagonal) = codec::bounds(&character);
    let tolerance = 1e-4;
    let (coded, _) = encode_character_with(&character, tolerance).unwrap();
    let c = contents(&coded);
    assert_eq!(
        c.vertex_parents,
        [0, 0, 0, 0, 0],
        "every vertex predicted from the centre"
    );
    assert!(!matches!(c.clips[0].positions, PositionEncoding::QuantizedU16(_)));
    decoded_error(&coded, &character, tolerance * diagonal);
}

/// A transition into clip 0 of a pack whose clip spans `span` frames, entering at `frame`.
fn into_clip_at(frame: f32, span: usize) -> surfpack_formats::Transition {
    use surfpack_formats::Motion;
    surfpack_formats::Transition {
        from: Motion::Clip(0),
        to: Motion::Clip(0),
        source_phase: 0.0,
        source_u_min: [0.0; 2],
        source_u_max: [0.0; 2],
        target_phase: frame / span as f32,
        target_u: [0.0; 2],
        window: 4,
        cost: 0.0,
        align_yaw: 0.0,
        bridge: None,
    }
}

#[test]
fn a_clip_keyed_for_its_entries_decodes_to_the_same_frames_with_its_entry_after_a_key_frame() {
    use surfpack_offline::encode::{
        encode_pack_contents, key_clips_for_entries, quantize_character, CodedDisplacements,
    };
    let character = limb();
    let seq = &character.sequences[0];
    let span = if seq.looping {
        seq.frames.len()
    } else {
        seq.frames.len() - 1
    };
    let tolerance = codec::DEFAULT_TOLERANCE;
    let clips = quantize_character(&character, tolerance).unwrap();
    let PositionEncoding::Predictive(p) = &clips.clips[0].positions else {
        panic!("the jittered limb is predictive");
    };
    assert_eq!(p.key_interval, codec::DEFAULT_KEY_INTERVAL);
    let mut keyed = clips.clone();
    // Frames 30 and 31: 31 frames from key frame 0, then one; from a key frame at 30, two.
    let chosen = key_clips_for_entries(&character, &mut keyed, tolerance, &[], &[into_clip_at(30.5, span)]);
    assert_eq!(chosen.len(), 1);
    let (name, choice) = &chosen[0];
    assert_eq!(name, &seq.name);
    assert_eq!(
        (choice.farthest_by_default, choice.interval, choice.farthest),
        (32, 30, 2)
    );
    let PositionEncoding::Predictive(q) = &keyed.clips[0].positions else {
        panic!("still predictive");
    };
    assert_eq!(q.key_interval, 30);
    let pack = |clips| {
        encode_pack_contents(&character, clips, vec![], vec![], CodedDisplacements::default())
            .unwrap()
            .0
    };
    let frames = |bytes: Vec<u8>| crate::common::decoded_frames(&bytes, 0);
    assert_eq!(frames(pack(keyed)), frames(pack(clips)));
}
