//! Skinned sources stay skinned (issue 12): the Fox's clips are stored as its joints per frame,
//! decode within the tolerance of every baked frame, blend like their vertices, and play the
//! same from storage as mapped.

use surfpack_formats::write::aligned_copy;
use surfpack_formats::{Checksum, PositionEncoding};
use surfpack_offline::character::Character;
use surfpack_offline::codec::{self, skin::reproduces};
use surfpack_offline::encode::encode_character_with;
use surfpack_offline::import::{self, gltf::GltfOptions};
use surfpack_runtime::{Pack, ScratchBuffer};

fn fox() -> Character {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/Fox.glb");
    let mut fox = import::gltf::load(&path, &GltfOptions::default()).unwrap();
    let tolerance = import::weld::default_tolerance(&fox);
    import::weld::weld(&mut fox, tolerance);
    fox
}

/// The performer's capture options for a surface moved by its skinning alone (no pose shape,
/// no dynamics).
fn skinning_alone() -> surfpack_offline::performer::CaptureOptions {
    surfpack_offline::performer::CaptureOptions {
        dynamics: false,
        pose_shape: false,
        ..Default::default()
    }
}

/// Whether two decoded frames are the same bits.
fn same_bits(a: &[[f32; 3]], b: &[[f32; 3]]) -> bool {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .all(|(x, y)| x.to_bits() == y.to_bits())
}

fn diagonal(character: &Character) -> f32 {
    codec::bounds(character).1
}

#[test]
fn the_fox_imports_with_a_skinned_form_that_gives_its_baked_frames() {
    let fox = fox();
    let skinning = fox.skinning.as_ref().expect("the Fox is skinned");
    assert_eq!(
        skinning.bind.len(),
        fox.vertex_count,
        "welding keeps the skin per vertex"
    );
    assert!(skinning.joint_count > 1);
    let bound = 1e-5 * diagonal(&fox);
    for seq in &fox.sequences {
        let joints = seq.joints.as_ref().expect("every animation keeps its joints");
        assert!(reproduces(skinning, joints, &seq.frames, bound), "{}", seq.name);
    }
    // A pose from another clip does not give this one's frames: the check can fail.
    let (walk, run) = (&fox.sequences[1], &fox.sequences[2]);
    let n = walk.frames.len().min(run.frames.len());
    assert!(!reproduces(
        skinning,
        &run.joints.as_ref().unwrap()[..n],
        &walk.frames[..n],
        bound
    ));
}

#[test]
fn morph_target_sources_have_no_skinned_form() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/synthetic.gltf");
    let c = import::gltf::load(&path, &GltfOptions::default()).unwrap();
    assert!(c.skinning.is_none());
    assert!(c.sequences.iter().all(|s| s.joints.is_none()));
}

#[test]
fn skinned_fox_clips_are_smaller_and_play_within_the_tolerance() {
    let fox = fox();
    let tolerance = codec::DEFAULT_TOLERANCE;
    let (bytes, report) = encode_character_with(&fox, tolerance).unwrap();
    let mut vertices_only = fox.clone();
    vertices_only.skinning = None;
    let (plain, _) = encode_character_with(&vertices_only, tolerance).unwrap();
    println!(
        "Fox: {} bytes with skinned clips, {} with coded vertices ({:.2}x)",
        bytes.len(),
        plain.len(),
        bytes.len() as f64 / plain.len() as f64
    );
    assert!(bytes.len() < plain.len());
    let aligned = aligned_copy(&bytes);
    let contents = surfpack_formats::contents(&aligned, Checksum::Verify).unwrap();
    assert!(contents.skin.is_some());
    assert!(contents
        .clips
        .iter()
        .all(|c| matches!(c.positions, PositionEncoding::Skinned(_))));

    let pack = Pack::from_bytes(&aligned).unwrap();
    let mut scratch = ScratchBuffer::for_pack(&pack);
    let mut out = vec![[0.0f32; 3]; pack.vertex_count()];
    let bound = tolerance * diagonal(&fox);
    let mut worst = 0.0f32;
    for (c, seq) in fox.sequences.iter().enumerate() {
        let clip = pack.clip(c).unwrap();
        for (f, frame) in seq.frames.iter().enumerate() {
            clip.decode_frame(f, &mut scratch.get(), &mut out).unwrap();
            for (v, (got, want)) in out.iter().zip(frame).enumerate() {
                let d = (0..3).map(|a| (got[a] - want[a]).powi(2)).sum::<f32>().sqrt();
                assert!(d <= bound * 1.0001, "{} frame {f} vertex {v}: {d} > {bound}", seq.name);
                for a in 0..3 {
                    // The stated error (half the "step") holds too.
                    assert!((got[a] - want[a]).abs() <= 0.5 * clip.max_step() * 1.0001);
                }
                worst = worst.max(d);
            }
        }
    }
    assert!(worst > 0.0 && report.max_quantization_error > 0.0);
    println!("largest vertex error {worst:.3e} of {bound:.3e} allowed");
}

#[test]
fn a_blend_of_two_skinned_frames_is_the_blend_of_their_vertices() {
    let fox = fox();
    let (bytes, _) = encode_character_with(&fox, codec::DEFAULT_TOLERANCE).unwrap();
    let aligned = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&aligned).unwrap();
    let mut scratch = ScratchBuffer::for_pack(&pack);
    let n = pack.vertex_count();
    let clip = pack.clip(1).unwrap();
    let (mut a, mut b, mut mid) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
    clip.decode_frame(5, &mut scratch.get(), &mut a).unwrap();
    clip.decode_frame(6, &mut scratch.get(), &mut b).unwrap();
    clip.sample_frames((5, 6, 0.25), &mut scratch.get(), &mut mid).unwrap();
    let scale = diagonal(&fox);
    for v in 0..n {
        for k in 0..3 {
            let want = 0.75 * a[v][k] + 0.25 * b[v][k];
            assert!(
                (mid[v][k] - want).abs() <= 1e-5 * scale,
                "vertex {v}: {} vs {want}",
                mid[v][k]
            );
        }
    }
}

#[test]
fn skinned_clips_play_the_same_from_storage_as_mapped() {
    let fox = fox();
    let (bytes, _) = encode_character_with(&fox, codec::DEFAULT_TOLERANCE).unwrap();
    let aligned = aligned_copy(&bytes);
    let mapped = Pack::from_bytes(&aligned).unwrap();
    let store: &[u8] = &bytes;
    let mut index = vec![0u8; bytes.len()];
    let mut page = [0u16; 64];
    let streamed = Pack::from_storage(&store, &mut index, &mut page, Checksum::Verify).unwrap();
    let n = mapped.vertex_count();
    let (mut m, mut s) = (ScratchBuffer::for_pack(&mapped), ScratchBuffer::for_pack(&streamed));
    let (mut a, mut b) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
    for c in 0..mapped.clip_count() {
        let (cm, cs) = (mapped.clip(c).unwrap(), streamed.clip(c).unwrap());
        for f in 0..cm.frame_count() {
            let next = (f + 1).min(cm.frame_count() - 1);
            cm.sample_frames((f, next, 0.5), &mut m.get(), &mut a).unwrap();
            cs.sample_frames((f, next, 0.5), &mut s.get(), &mut b).unwrap();
            assert!(same_bits(&a, &b), "clip {c} frame {f}");
        }
    }
}

#[test]
fn the_performer_captured_with_skinning_alone_stays_skinned() {
    use surfpack_offline::performer::{CaptureOptions, Motion, Performer};
    let performer = Performer::new(2000).unwrap();
    let lbs = skinning_alone();
    let walk = performer.capture("walk", &Motion::Gait { speed: 1.4 }, &lbs);
    let character = performer.character("lbs", vec![walk]);
    let skinning = character.skinning.as_ref().expect("skinning alone keeps the joints");
    let seq = &character.sequences[0];
    let bound = 1e-5 * diagonal(&character);
    assert!(reproduces(skinning, seq.joints.as_ref().unwrap(), &seq.frames, bound));
    let (bytes, _) = encode_character_with(&character, codec::DEFAULT_TOLERANCE).unwrap();
    let mut plain = character.clone();
    plain.skinning = None;
    let (plain, _) = encode_character_with(&plain, codec::DEFAULT_TOLERANCE).unwrap();
    println!(
        "performer walk, {} vertices, {} frames: {} bytes skinned, {} coded vertices",
        character.vertex_count,
        seq.frames.len(),
        bytes.len(),
        plain.len()
    );
    assert!(bytes.len() < plain.len());
    let aligned = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&aligned).unwrap();
    assert!(matches!(
        pack.clip(0).unwrap().encoding(),
        surfpack_formats::ArchivedPositionEncoding::Skinned(_)
    ));
    let mut scratch = ScratchBuffer::for_pack(&pack);
    let mut out = vec![[0.0f32; 3]; pack.vertex_count()];
    let allowed = codec::DEFAULT_TOLERANCE * diagonal(&character) * 1.0001;
    for (f, frame) in seq.frames.iter().enumerate() {
        pack.clip(0)
            .unwrap()
            .decode_frame(f, &mut scratch.get(), &mut out)
            .unwrap();
        for (got, want) in out.iter().zip(frame) {
            let d = (0..3).map(|a| (got[a] - want[a]).powi(2)).sum::<f32>().sqrt();
            assert!(d <= allowed, "frame {f}: {d} > {allowed}");
        }
    }
    // With the secondary dynamics the surface is no longer skinning alone: no joints kept.
    let moving = performer.capture("walk", &Motion::Gait { speed: 1.4 }, &CaptureOptions::default());
    assert!(moving.joints.is_none());
}

#[test]
fn the_foxs_clips_are_turns_down_a_joint_tree_in_runs_and_decode_the_same_after_any_frame() {
    let fox = fox();
    let (bytes, _) = encode_character_with(&fox, codec::DEFAULT_TOLERANCE).unwrap();
    let aligned = aligned_copy(&bytes);
    let contents = surfpack_formats::contents(&aligned, Checksum::Verify).unwrap();
    let skin = contents.skin.as_ref().unwrap();
    let tree = skin
        .tree
        .as_ref()
        .expect("the Fox's joint maps are rigid: a joint tree");
    let roots = tree.parents.iter().filter(|&&back| back == 0).count();
    println!("Fox: {} joints, {roots} roots", tree.parents.len());
    assert!(
        roots >= 1 && roots < tree.parents.len(),
        "a tree, not every joint on its own"
    );
    for clip in &contents.clips {
        let PositionEncoding::Skinned(s) = &clip.positions else {
            panic!("clip '{}' is skinned", clip.name);
        };
        let shifted = s.translated.as_ref().expect("turns down the tree");
        assert!(shifted.len() < tree.parents.len(), "few joints slide: {shifted:?}");
        assert_ne!(
            s.points.flags & surfpack_formats::coding::FLAG_RUNS,
            0,
            "frames in runs"
        );
    }
    // Any order of frames, any phase: a kept scratch gives the bits a new one does (a run goes
    // on from a saved reader only where that is the frame's way from its key frame).
    let pack = Pack::from_bytes(&aligned).unwrap();
    let n = pack.vertex_count();
    let mut kept = ScratchBuffer::for_pack(&pack);
    let (mut a, mut b) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = |m: usize| {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng % m as u64) as usize
    };
    for step in 0..600 {
        let c = next(pack.clip_count());
        let clip = pack.clip(c).unwrap();
        let frames = clip.frame_count();
        // Mostly playing on, sometimes a jump.
        let f = if step % 5 == 0 {
            next(frames)
        } else {
            (step / 5) % frames
        };
        let pair = (f, (f + 1) % frames, next(100) as f32 / 100.0);
        clip.sample_frames(pair, &mut kept.get(), &mut a).unwrap();
        clip.sample_frames(pair, &mut ScratchBuffer::for_pack(&pack).get(), &mut b)
            .unwrap();
        assert!(same_bits(&a, &b), "step {step}: clip {c} frames {pair:?}");
    }
}

/// A skinned clip and a predictive clip taking turns in one scratch slot (`sample_frames`
/// samples through slot 0): each frame has the bits a new scratch gives, so what the skinned
/// clip keeps in the slot (its prepared influences) is never taken from a slot the other clip
/// wrote over.
#[test]
fn a_skinned_and_a_predictive_clip_sharing_a_slot_decode_as_with_a_new_scratch() {
    use surfpack_offline::performer::{CaptureOptions, Motion, Performer};
    let performer = Performer::new(2000).unwrap();
    let lbs = skinning_alone();
    let skinned = performer.capture("walk", &Motion::Gait { speed: 1.4 }, &lbs);
    let moving = performer.capture("moving", &Motion::Gait { speed: 1.4 }, &CaptureOptions::default());
    let character = performer.character("mixed", vec![skinned, moving]);
    let (bytes, _) = encode_character_with(&character, codec::DEFAULT_TOLERANCE).unwrap();
    let aligned = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&aligned).unwrap();
    let kinds: Vec<bool> = (0..2)
        .map(|c| {
            matches!(
                pack.clip(c).unwrap().encoding(),
                surfpack_formats::ArchivedPositionEncoding::Skinned(_)
            )
        })
        .collect();
    assert_eq!(
        kinds,
        [true, false],
        "the first clip skinned, the second coded vertices"
    );
    let n = pack.vertex_count();
    let mut kept = ScratchBuffer::for_pack(&pack);
    let (mut a, mut b) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
    for step in 0..24 {
        let clip = pack.clip(step % 2).unwrap();
        let f = (step * 7) % clip.frame_count();
        let pair = (f, (f + 1) % clip.frame_count(), 0.25);
        clip.sample_frames(pair, &mut kept.get(), &mut a).unwrap();
        clip.sample_frames(pair, &mut ScratchBuffer::for_pack(&pack).get(), &mut b)
            .unwrap();
        assert!(same_bits(&a, &b), "step {step}: clip {} frames {pair:?}", step % 2);
    }
}
