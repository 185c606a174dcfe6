//! Round trip through the pack and the player: what is written is what plays.

use surfpack_formats::write::{aligned_copy, encode_pack, quantize_clip, AlignedBytes};
use surfpack_formats::{PackContents, Topology};
use surfpack_runtime::ScratchBuffer;
use surfpack_runtime::{vertex_normals, ClipPlayer, EndMode, Pack};

const VERTICES: usize = 500;
const FRAMES: usize = 12;
const FPS: f32 = 24.0;

/// A wobbling strip of vertices: every coordinate changes from frame to frame.
fn source_frames() -> Vec<Vec<[f32; 3]>> {
    (0..FRAMES)
        .map(|f| {
            let t = f as f32 / FPS;
            (0..VERTICES)
                .map(|v| {
                    let x = v as f32 * 0.01;
                    [
                        x + 0.05 * (t * 7.0).sin(),
                        (x * 3.0 + t * 5.0).sin() * 0.3,
                        (x * 2.0 - t).cos() * 0.2,
                    ]
                })
                .collect()
        })
        .collect()
}

fn strip_triangles() -> Vec<[u32; 3]> {
    (0..VERTICES as u32 - 2).map(|i| [i, i + 1, i + 2]).collect()
}

fn build(looping: bool) -> (AlignedBytes, f32) {
    let frames = source_frames();
    let refs: Vec<&[[f32; 3]]> = frames.iter().map(|f| f.as_slice()).collect();
    let encoded = quantize_clip("wobble", FPS, looping, VERTICES, &refs, None).unwrap();
    let half_step = encoded.clip.max_step() * 0.5;
    let pack = PackContents {
        name: "strip".into(),
        topology: Topology {
            vertex_count: VERTICES as u32,
            triangles: strip_triangles(),
            render: None,
        },
        clips: vec![encoded.clip],
        ..Default::default()
    };
    (aligned_copy(&encode_pack(&pack)), half_step)
}

#[test]
fn every_stored_frame_plays_back_within_half_a_quantization_step() {
    let (bytes, half_step) = build(true);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let source = source_frames();
    let mut player = ClipPlayer::new(&pack, 0).unwrap();
    let mut out = vec![[0.0f32; 3]; VERTICES];
    for (f, frame) in source.iter().enumerate() {
        player.set_time(f as f64 / FPS as f64);
        player
            .sample(&pack, &mut ScratchBuffer::for_pack(&pack).get(), &mut out)
            .unwrap();
        for (v, (got, want)) in out.iter().zip(frame).enumerate() {
            for a in 0..3 {
                let err = (got[a] - want[a]).abs();
                // On top of half a step: the f32 rounding of the decode itself (a few ulps).
                let bound = half_step + 4.0 * f32::EPSILON * want[a].abs().max(1.0);
                assert!(err <= bound, "frame {f} vertex {v} axis {a}: error {err} > {bound}");
            }
        }
    }
}

#[test]
fn halfway_between_two_frames_is_their_mean() {
    let (bytes, _) = build(true);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let clip = pack.clip(0).unwrap();
    let (mut a, mut b, mut mid) = (
        vec![[0.0f32; 3]; VERTICES],
        vec![[0.0f32; 3]; VERTICES],
        vec![[0.0f32; 3]; VERTICES],
    );
    let mut player = ClipPlayer::new(&pack, 0).unwrap();
    for f in 0..FRAMES - 1 {
        clip.decode_frame(f, &mut ScratchBuffer::new(a.len()).get(), &mut a)
            .unwrap();
        clip.decode_frame(f + 1, &mut ScratchBuffer::new(b.len()).get(), &mut b)
            .unwrap();
        player.set_time((f as f64 + 0.5) / FPS as f64);
        assert_eq!(player.frame_pair(), (f, f + 1, 0.5));
        player
            .sample(&pack, &mut ScratchBuffer::for_pack(&pack).get(), &mut mid)
            .unwrap();
        for v in 0..VERTICES {
            for ax in 0..3 {
                let mean = 0.5 * (a[v][ax] + b[v][ax]);
                assert!(
                    (mid[v][ax] - mean).abs() <= 1e-6,
                    "frame {f}.5 vertex {v}: {} vs {mean}",
                    mid[v][ax]
                );
            }
        }
    }
}

#[test]
fn looping_wraps_and_blends_the_last_frame_into_the_first() {
    let (bytes, _) = build(true);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let mut player = ClipPlayer::new(&pack, 0).unwrap();
    assert_eq!(player.end_mode(), EndMode::Loop);
    let duration = FRAMES as f64 / FPS as f64;
    assert!((player.duration() - duration).abs() < 1e-9);
    // 2.25 durations later we are a quarter into the clip.
    for _ in 0..9 {
        player.advance((duration / 4.0) as f32);
    }
    assert!((player.time() - duration / 4.0).abs() < 1e-6, "time {}", player.time());
    // Between the last stored frame and the first.
    player.set_time((FRAMES as f64 - 0.5) / FPS as f64);
    assert_eq!(player.frame_pair(), (FRAMES - 1, 0, 0.5));
    // Backwards through zero wraps to the end.
    player.set_time(0.0);
    player.set_rate(-1.0);
    player.advance(0.5 / FPS);
    let (i0, i1, t) = player.frame_pair();
    assert_eq!((i0, i1), (FRAMES - 1, 0));
    assert!((t - 0.5).abs() < 1e-4);
}

#[test]
fn hold_clamps_at_both_ends() {
    let (bytes, _) = build(false);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let mut player = ClipPlayer::new(&pack, 0).unwrap();
    assert_eq!(player.end_mode(), EndMode::Hold);
    player.advance(100.0);
    assert_eq!(player.time(), (FRAMES - 1) as f64 / FPS as f64);
    assert_eq!(player.frame_pair(), (FRAMES - 1, FRAMES - 1, 0.0));
    let mut out = vec![[0.0f32; 3]; VERTICES];
    let mut last = vec![[0.0f32; 3]; VERTICES];
    player
        .sample(&pack, &mut ScratchBuffer::for_pack(&pack).get(), &mut out)
        .unwrap();
    pack.clip(0)
        .unwrap()
        .decode_frame(FRAMES - 1, &mut ScratchBuffer::new(last.len()).get(), &mut last)
        .unwrap();
    assert_eq!(out, last);
    player.set_rate(-2.0);
    player.advance(100.0);
    assert_eq!(player.time(), 0.0);
    assert_eq!(player.frame_pair(), (0, 1, 0.0));
}

#[test]
fn a_wrong_buffer_or_clip_is_an_error_not_a_panic() {
    let (bytes, _) = build(true);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let player = ClipPlayer::new(&pack, 0).unwrap();
    let mut short = vec![[0.0f32; 3]; VERTICES - 1];
    assert!(player
        .sample(&pack, &mut ScratchBuffer::for_pack(&pack).get(), &mut short)
        .is_err());
    assert!(ClipPlayer::new(&pack, 1).is_none());
}

#[test]
fn normals_of_a_closed_tetrahedron_point_outwards() {
    let p = [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let tris = [[0u32, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
    let mut n = [[0.0f32; 3]; 4];
    vertex_normals(&p, tris, &mut n);
    let centroid = [0.25f32, 0.25, 0.25];
    for (v, normal) in n.iter().enumerate() {
        let len = (normal[0].powi(2) + normal[1].powi(2) + normal[2].powi(2)).sqrt();
        assert!((len - 1.0).abs() < 1e-5);
        let out: f32 = (0..3).map(|a| normal[a] * (p[v][a] - centroid[a])).sum();
        assert!(out > 0.0, "vertex {v} normal {normal:?} points inwards");
    }
    // Vertex 3 touches faces with normals -x, -y and (1,1,1)/sqrt3 with areas 1/2, 1/2, sqrt3/2:
    // the area-weighted sum is (-1/2 + 1/2, -1/2 + 1/2, 1/2) ... i.e. straight up +z.
    assert!((n[3][2] - 1.0).abs() < 1e-5, "{:?}", n[3]);
}
