//! Pictures of one large key-frame edit with and without the learned deformation space: the
//! synthetic limb's straight frame with the hand dragged to where the 108-degree frame has it.
//! Panels, left to right: the captured pose it should look like, plain Laplacian editing (eq. 4
//! with rotation updates), learned Laplacian editing (eq. 7).
//!
//! `cargo run --release -p surfpack-player --example edit_pictures -- [OUT.png]`

use glam::{Mat4, Vec3};
use surfpack_offline::edit::basis::BasisCache;
use surfpack_offline::edit::laplacian_edit::{Constraints, LaplacianEditor};
use surfpack_offline::edit::learned_edit::LearnedEditor;
use surfpack_offline::fixtures::limb::{self, LimbSpec};
use surfpack_offline::geometry::laplacian::{to_dvec3, to_f32_frame};
use surfpack_player::camera::OrbitCamera;
use surfpack_player::headless::write_png;
use surfpack_player::raster::{Rasterizer, Shading};

const PANEL: usize = 360;

fn main() -> anyhow::Result<()> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "edit_pictures.png".into());
    let spec = LimbSpec::default();
    let c = limb::limb_character(&spec);
    let key = to_dvec3(&c.sequences[0].frames[0]);
    let goal = to_dvec3(&c.sequences[0].frames[12]);
    let fixed = limb::ring_vertices(&spec, 0.0, 0.08);
    let hand = limb::ring_vertices(&spec, 0.92, 1.0);
    let constraints = Constraints::new(&fixed, 10.0, &hand, 10.0);
    let targets: Vec<_> = constraints
        .vertices
        .iter()
        .map(|&v| if hand.contains(&v) { goal[v] } else { key[v] })
        .collect();
    let plain = LaplacianEditor::new(&key, &c.triangles, &constraints)?.solve(&targets)?;
    let basis = BasisCache::new(0.95).get(&c, 0, 0)?;
    let learned = LearnedEditor::new(&key, &c.triangles, basis, &constraints)?.solve(&targets)?;

    let panels = [to_f32_frame(&goal), to_f32_frame(&plain), to_f32_frame(&learned)];
    let colors = [[0.55, 0.6, 0.65], [0.85, 0.45, 0.35], [0.4, 0.7, 0.45]];
    // Frame the captured pose's bounding box.
    let (lo, hi) = goal
        .iter()
        .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| {
            let p = p.as_vec3();
            (lo.min(p), hi.max(p))
        });
    let camera = OrbitCamera::framing((lo + hi) * 0.5, (hi - lo).length() * 0.42);
    let view_proj = camera.view_proj(1.0);
    let mut sheet = vec![0u8; 3 * PANEL * 3 * PANEL];
    let mut rgb = Vec::new();
    for (i, (positions, albedo)) in panels.iter().zip(colors).enumerate() {
        let mut normals = vec![[0.0f32; 3]; positions.len()];
        surfpack_runtime::vertex_normals(positions, c.triangles.iter().copied(), &mut normals);
        let mut image = Rasterizer::new(PANEL, PANEL);
        image.clear();
        let shading = Shading {
            albedo,
            ..Shading::default()
        };
        image.draw_mesh(
            &view_proj,
            &Mat4::IDENTITY,
            positions,
            &normals,
            &c.triangles,
            &shading,
            false,
        );
        image.write_rgb8(&mut rgb);
        for row in 0..PANEL {
            let dst = (row * 3 * PANEL + i * PANEL) * 3;
            sheet[dst..dst + 3 * PANEL].copy_from_slice(&rgb[row * PANEL * 3..(row + 1) * PANEL * 3]);
        }
    }
    write_png(std::path::Path::new(&out), 3 * PANEL, PANEL, &sheet)?;
    println!("wrote {out}: captured pose | plain Laplacian | learned space");
    Ok(())
}
