//! Renders a contact sheet of the synthetic performer: a few frames of each demo motion, seen
//! from the side and three-quarter front, with the garment tinted. A tiny orthographic z-buffer
//! rasterizer (the player has the real one).
//!
//! `cargo run --release -p surfpack-offline --example performer_sheet -- [OUT.png] [VERTICES] [--compact]`
//!
//! `--compact`: one view, the four procedural motions only (the picture in docs/PERFORMER.md).

use glam::{DMat3, DVec3};
use surfpack_offline::performer::{CaptureOptions, Motion, Performer};

const CELL: usize = 200;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let out = args.get(1).cloned().unwrap_or_else(|| "performer_sheet.png".into());
    let vertices: usize = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(5000);
    let compact = args.iter().any(|a| a == "--compact");
    let performer = Performer::new(vertices)?;
    let options = CaptureOptions::default();
    let motions = [
        ("walk 1.4 m/s", Motion::Gait { speed: 1.4 }),
        ("run 3 m/s", Motion::Gait { speed: 3.0 }),
        ("jump 0.4 m", Motion::Jump { height: 0.4 }),
        ("idle", Motion::Idle),
    ];
    let mut captures: Vec<surfpack_offline::Sequence> = motions
        .iter()
        .map(|(name, motion)| performer.capture(name, motion, &options))
        .collect();
    // Retargeted BVH clips too, when the shared data is there.
    if let Some(data) = surfpack_offline::fixtures::shared_data_dir().filter(|_| !compact) {
        for file in [
            "bandai-namco-motion-1/dataset-1_run_happy_001.bvh",
            "cmu-mocap-bvh/131_03.bvh",
        ] {
            let bvh = surfpack_offline::import::bvh::Bvh::load(&data.join(file))?;
            captures.push(performer.capture_bvh(file, &bvh, &options)?);
        }
    }
    let columns = 6;
    let all_views = [
        DMat3::from_rotation_y(std::f64::consts::FRAC_PI_2),
        DMat3::from_rotation_y(0.5),
    ];
    let views = if compact { &all_views[..1] } else { &all_views[..] };
    let width = CELL * columns;
    let height = CELL * captures.len() * views.len();
    let mut image = vec![[255u8, 255, 255]; width * height];
    let garment = &performer.secondary.garment;
    for (row, seq) in captures.iter().enumerate() {
        for col in 0..columns {
            let f = col * (seq.frames.len() - 1) / (columns - 1);
            let frame: Vec<DVec3> = seq.frames[f]
                .iter()
                .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
                .collect();
            for (k, view) in views.iter().enumerate() {
                let y0 = (row * views.len() + k) * CELL;
                draw(
                    &mut image,
                    width,
                    col * CELL,
                    y0,
                    &frame,
                    performer.triangles(),
                    garment,
                    *view,
                );
            }
        }
    }
    let file = std::fs::File::create(&out)?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width as u32, height as u32);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::High);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(&image.concat())?;
    println!(
        "{out}: {} vertices, {} triangles",
        performer.vertex_count(),
        performer.triangles().len()
    );
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn draw(
    image: &mut [[u8; 3]],
    width: usize,
    x0: usize,
    y0: usize,
    frame: &[DVec3],
    triangles: &[[u32; 3]],
    garment: &[f64],
    view: DMat3,
) {
    // Fit 2.0 m of height into the cell, feet near the bottom.
    let scale = CELL as f64 / 2.0;
    let project = |p: DVec3| {
        let q = view * p;
        DVec3::new(
            x0 as f64 + CELL as f64 * 0.5 + q.x * scale,
            y0 as f64 + CELL as f64 * 0.95 - q.y * scale,
            q.z,
        )
    };
    let mut depth = vec![f64::NEG_INFINITY; CELL * CELL];
    let light = DVec3::new(0.4, 0.7, 0.6).normalize();
    // Ground line.
    for x in x0..x0 + CELL {
        image[(y0 + (CELL as f64 * 0.95) as usize) * width + x] = [180, 180, 180];
    }
    for t in triangles {
        let p = t.map(|i| frame[i as usize]);
        let normal = view * (p[1] - p[0]).cross(p[2] - p[0]);
        if normal.z <= 0.0 {
            continue; // facing away (camera looks along -Z)
        }
        // Shading in 24 steps keeps the PNG small.
        let shade = 0.25 + 0.75 * ((normal.normalize().dot(light)).max(0.0) * 24.0).round() / 24.0;
        let g = t.iter().map(|&i| garment[i as usize]).sum::<f64>() / 3.0;
        let base = DVec3::new(0.85, 0.75, 0.65).lerp(DVec3::new(0.3, 0.45, 0.9), g);
        let color = (base * shade * 255.0).min(DVec3::splat(255.0));
        let s = p.map(project);
        let (min_x, max_x) = (
            s.iter().map(|v| v.x).fold(f64::MAX, f64::min),
            s.iter().map(|v| v.x).fold(f64::MIN, f64::max),
        );
        let (min_y, max_y) = (
            s.iter().map(|v| v.y).fold(f64::MAX, f64::min),
            s.iter().map(|v| v.y).fold(f64::MIN, f64::max),
        );
        let area = (s[1].x - s[0].x) * (s[2].y - s[0].y) - (s[2].x - s[0].x) * (s[1].y - s[0].y);
        if area.abs() < 1e-12 {
            continue;
        }
        for y in (min_y.floor().max(y0 as f64) as usize)..=(max_y.ceil().min((y0 + CELL - 1) as f64) as usize) {
            for x in (min_x.floor().max(x0 as f64) as usize)..=(max_x.ceil().min((x0 + CELL - 1) as f64) as usize) {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let w0 = ((s[1].x - px) * (s[2].y - py) - (s[2].x - px) * (s[1].y - py)) / area;
                let w1 = ((s[2].x - px) * (s[0].y - py) - (s[0].x - px) * (s[2].y - py)) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * s[0].z + w1 * s[1].z + w2 * s[2].z;
                let d = &mut depth[(y - y0) * CELL + (x - x0)];
                if z > *d {
                    *d = z;
                    image[y * width + x] = [color.x as u8, color.y as u8, color.z as u8];
                }
            }
        }
    }
}
