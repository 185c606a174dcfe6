//! Coded clips decode through caller scratch whose slots start their tables and frames where
//! the output does in a 64-byte line (chosen when a slot is bound): the frames are the same, bit
//! for bit, whatever the output's and the scratch's alignment, and after the scratch moves
//! (copied elsewhere between frames, its lines then split).

use surfpack_runtime::{ClipPlayer, Pack, Scratch};

/// The fixtures of `formats/tests/data`: a predictive, a modal and a skinned clip.
fn fixture(name: &str) -> surfpack_formats::write::AlignedBytes {
    let path = format!("{}/../formats/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    surfpack_formats::write::aligned_copy(&bytes)
}

/// 60 frames of clip 0, steps of a 45th and a 30th of a second in turn (frames between stored
/// ones, and stored ones decoded on every step), into the output at `out_shift` vertices from
/// a buffer's start, the scratch at `at` words from another's; with `moved`, the scratch copied
/// to `to` words before frame `when`. The frames' bits.
fn frames(pack: &Pack, out_shift: usize, at: usize, moved: Option<(usize, usize)>) -> Vec<u32> {
    let n = pack.vertex_count();
    let len = pack.scratch_len();
    let mut out = vec![[0.0f32; 3]; n + 16];
    let mut words = vec![0u32; len + 16];
    let mut at = at;
    let mut player = ClipPlayer::new(pack, 0).unwrap();
    let mut bits = Vec::new();
    for frame in 0..60 {
        if let Some((when, to)) = moved {
            if frame == when {
                words.copy_within(at..at + len, to);
                at = to;
            }
        }
        player.advance(if frame % 2 == 0 { 1.0 / 45.0 } else { 1.0 / 30.0 });
        let out = &mut out[out_shift..out_shift + n];
        let mut scratch = Scratch::new(n, &mut words[at..at + len]);
        player.sample(pack, &mut scratch, out).unwrap();
        bits.extend(out.as_flattened().iter().map(|x| x.to_bits()));
    }
    bits
}

#[test]
fn frames_are_the_same_bits_whatever_the_alignment_and_after_the_scratch_moves() {
    for name in ["coded.pack", "modal.pack", "skinned.pack"] {
        let bytes = fixture(name);
        let pack = Pack::from_bytes(&bytes).unwrap();
        let reference = frames(&pack, 0, 0, None);
        // Output vertices of 12 bytes: sixteen shifts are every 4-byte place in a line.
        for shift in 1..16 {
            assert!(
                frames(&pack, shift, 0, None) == reference,
                "{name}: output {shift} vertices on"
            );
            assert!(
                frames(&pack, 0, shift, None) == reference,
                "{name}: scratch {shift} words on"
            );
            assert!(
                frames(&pack, 0, 0, Some((31, shift))) == reference,
                "{name}: scratch moved {shift} words on before frame 31"
            );
        }
    }
}

/// Each frame of a play, sampled through the scratch that sampled the frames before it and
/// through a fresh one, is the same bits: what a slot keeps from one sample to the next (decoded
/// frames, a skinned clip's prepared influences and a joint tree's maps) changes nothing.
#[test]
fn a_warm_scratch_gives_a_fresh_ones_frames() {
    for name in ["coded.pack", "modal.pack", "skinned.pack"] {
        let bytes = fixture(name);
        let pack = Pack::from_bytes(&bytes).unwrap();
        let (n, len) = (pack.vertex_count(), pack.scratch_len());
        let (mut warm, mut player) = (vec![0u32; len], ClipPlayer::new(&pack, 0).unwrap());
        let (mut a, mut b) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
        // Steps of a 60th, a 45th and a 30th of a second, and a jump back now and then.
        for frame in 0..90 {
            if frame % 29 == 28 {
                player = ClipPlayer::new(&pack, 0).unwrap();
            }
            player.advance([1.0 / 60.0, 1.0 / 45.0, 1.0 / 30.0][frame % 3]);
            player.sample(&pack, &mut Scratch::new(n, &mut warm), &mut a).unwrap();
            let mut fresh = vec![0u32; len];
            player.sample(&pack, &mut Scratch::new(n, &mut fresh), &mut b).unwrap();
            let bits = |v: &[[f32; 3]]| v.as_flattened().iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert!(bits(&a) == bits(&b), "{name}: frame {frame}");
        }
    }
}
