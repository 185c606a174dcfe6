//! The per-frame path allocates nothing: a counting global allocator watches 10,000 frames.

mod common;
#[path = "support/counting_alloc.rs"]
mod counting_alloc;

use counting_alloc::allocations_during;
use surfpack_formats::write::{aligned_copy, encode_pack, quantize_clip};
use surfpack_formats::{PackContents, Topology};
use surfpack_runtime::ScratchBuffer;
use surfpack_runtime::{vertex_normals, ClipPlayer, Controller, ControllerConfig, Motion, Pack};

#[test]
fn ten_thousand_frames_allocate_nothing() {
    let n = 300;
    let frames: Vec<Vec<[f32; 3]>> = (0..8)
        .map(|f| (0..n).map(|v| [v as f32, (f * v) as f32 * 0.01, f as f32]).collect())
        .collect();
    let refs: Vec<&[[f32; 3]]> = frames.iter().map(|f| f.as_slice()).collect();
    let clip = quantize_clip("c", 30.0, true, n, &refs, None).unwrap().clip;
    let pack = PackContents {
        name: "alloc".into(),
        topology: Topology {
            vertex_count: n as u32,
            triangles: (0..n as u32 - 2).map(|i| [i, i + 1, i + 2]).collect(),
            render: None,
        },
        clips: vec![clip],
        ..Default::default()
    };
    let bytes = aligned_copy(&encode_pack(&pack));
    let pack = Pack::from_bytes(&bytes).unwrap();
    let mut player = ClipPlayer::new(&pack, 0).unwrap();
    player.set_rate(1.3);
    let mut positions = vec![[0.0f32; 3]; n];
    let mut normals = vec![[0.0f32; 3]; n];

    // The counter works: a deliberate allocation on this thread is seen.
    let ((), probe) = allocations_during(|| drop(std::hint::black_box(vec![0u8; 16])));
    assert_eq!(probe, 1);

    let (checksum, allocations) = allocations_during(|| {
        let mut checksum = 0.0f32;
        for _ in 0..10_000 {
            player.advance(1.0 / 60.0);
            player
                .sample(&pack, &mut ScratchBuffer::for_pack(&pack).get(), &mut positions)
                .unwrap();
            vertex_normals(&positions, pack.triangles(), &mut normals);
            checksum += positions[7][1] + normals[7][0];
        }
        checksum
    });
    assert!(checksum.is_finite());
    assert_eq!(allocations, 0, "the per-frame path allocated");
    assert!(core::mem::size_of::<ClipPlayer>() <= 64, "player state grew");
}

#[test]
fn ten_thousand_controller_frames_with_transitions_allocate_nothing() {
    // Every transition has a bridge (a seamless variant), so the bridge path runs too.
    let bytes = common::with_bridges(common::pack_contents(true));
    let pack = Pack::from_bytes(&bytes).unwrap();
    let mut c = Controller::new(&pack, Motion::Space(0), ControllerConfig::default()).unwrap();
    let mut out = vec![[0.0f32; 3]; common::VERTICES];
    let mut scratch = vec![[0.0f32; 3]; common::VERTICES];
    let jump = pack.find_motion("jump").unwrap();
    // The caller's decoding scratch (the bridges' and the table's modes decode into it once).
    let mut decode = ScratchBuffer::for_pack(&pack);

    let (mut started, mut bridged) = (0, 0);
    let ((), allocations) = allocations_during(|| {
        for frame in 0..10_000 {
            if frame % 50 == 0 {
                c.set_parameter([1.2 + (frame % 300) as f32 / 100.0, 0.0]);
            }
            if frame % 90 == 0 {
                let to = if c.current().motion == jump {
                    Motion::Space(0)
                } else {
                    jump
                };
                c.request(&pack, to);
            }
            c.advance(&pack, 1.0 / 60.0);
            c.sample(&pack, &mut out, &mut scratch, &mut decode.get()).unwrap();
            bridged += c.bridging() as u32;
            while let Some(e) = c.poll_event() {
                started += matches!(e, surfpack_runtime::Event::Started { .. }) as u32;
            }
        }
    });
    assert_eq!(allocations, 0, "the controller allocated");
    assert!(started > 50, "only {started} transitions ran");
    assert!(bridged > 50 * 4, "bridges played in only {bridged} frames");
    println!("controller state: {} bytes", core::mem::size_of::<Controller>());
}
