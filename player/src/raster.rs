//! A small software rasterizer: perspective projection, near-plane clipping, z-buffer,
//! back-face culling, Gouraud-interpolated Lambert + ambient shading, depth-tested lines
//! (wireframe, ground grid) and a soft shadow blob.
//!
//! Triangles are filled with edge functions over their bounding box, stepped incrementally
//! per pixel. All buffers are sized once ([`Rasterizer::new`], [`Rasterizer::reserve_vertices`]);
//! drawing a frame allocates nothing.

use crate::surface::Surface;
use glam::{Mat4, Vec3, Vec4};

/// Colours are `0x00RRGGBB`, the layout minifb presents.
pub type Rgb = u32;

/// Packs 8-bit channels into an [`Rgb`].
pub const fn rgb(r: u8, g: u8, b: u8) -> Rgb {
    ((r as u32) << 16) | ((g as u32) << 8) | b as u32
}

/// How the mesh is lit: one directional light plus ambient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shading {
    /// Unit vector pointing towards the light, in world space.
    pub to_light: Vec3,
    /// Light every surface gets regardless of its normal (0..1).
    pub ambient: f32,
    /// Surface colour, linear 0..1 per channel.
    pub albedo: [f32; 3],
}

impl Default for Shading {
    fn default() -> Self {
        Shading {
            to_light: Vec3::new(0.45, 0.8, 0.4).normalize(),
            ambient: 0.28,
            albedo: [0.93, 0.72, 0.52],
        }
    }
}

/// What the rasterizer interpolates over a triangle: one `f32` (light intensity, or blob
/// opacity, interpolated affinely in screen space as the plain path always has) or a
/// surface's [`Attributes`] (perspective-correct).
trait Varying: Copy {
    /// The value a fraction `t` of the way to `to` (near-plane clipping, in clip space).
    fn lerp(self, to: Self, t: f32) -> Self;
    /// The value the screen interpolates, for a vertex at `1 / w = inv_w`.
    fn project(self, inv_w: f32) -> Self;
    fn scale(self, s: f32) -> Self;
    /// `w[0] * a + w[1] * b + w[2] * c`.
    fn blend(a: Self, b: Self, c: Self, w: &[f32; 3]) -> Self;
}

impl Varying for f32 {
    #[inline]
    fn lerp(self, to: f32, t: f32) -> f32 {
        self + (to - self) * t
    }
    #[inline]
    fn project(self, _: f32) -> f32 {
        self
    }
    #[inline]
    fn scale(self, s: f32) -> f32 {
        self * s
    }
    #[inline]
    fn blend(a: f32, b: f32, c: f32, w: &[f32; 3]) -> f32 {
        w[0] * a + w[1] * b + w[2] * c
    }
}

/// A surface vertex's attributes: light, linear RGB, texture coordinate and `q`, all divided
/// by `w` once projected ([`Varying::project`]) so that screen-space interpolation followed
/// by a division by the interpolated `q = 1 / w` is perspective-correct.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Attributes([f32; ATTRIBUTES]);

const ATTRIBUTES: usize = 7;

impl Varying for Attributes {
    #[inline]
    fn lerp(self, to: Attributes, t: f32) -> Attributes {
        Attributes(core::array::from_fn(|i| self.0[i] + (to.0[i] - self.0[i]) * t))
    }
    #[inline]
    fn project(self, inv_w: f32) -> Attributes {
        self.scale(inv_w)
    }
    #[inline]
    fn scale(self, s: f32) -> Attributes {
        Attributes(self.0.map(|v| v * s))
    }
    #[inline]
    fn blend(a: Attributes, b: Attributes, c: Attributes, w: &[f32; 3]) -> Attributes {
        Attributes(core::array::from_fn(|i| w[0] * a.0[i] + w[1] * b.0[i] + w[2] * c.0[i]))
    }
}

/// A vertex after projection: screen position (pixels, y down), depth in 0..1 and its
/// interpolated attribute.
#[derive(Debug, Clone, Copy)]
struct ScreenVertex<A = f32> {
    x: f32,
    y: f32,
    z: f32,
    a: A,
}

/// A vertex in clip space with its attribute, before the perspective divide.
#[derive(Debug, Clone, Copy)]
struct ClipVertex<A = f32> {
    p: Vec4,
    a: A,
}

/// Which way a triangle has to face to be drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Facing {
    /// Counter-clockwise as seen by the camera (front faces of a closed mesh).
    Front,
    Both,
}

/// Colour and depth buffers plus the per-vertex scratch space of the mesh pass.
pub struct Rasterizer {
    width: usize,
    height: usize,
    color: Vec<Rgb>,
    /// Depth in 0..1 (0 at the near plane); cleared to +inf.
    depth: Vec<f32>,
    /// The sky gradient, copied into `color` on every clear.
    background: Vec<Rgb>,
    clip: Vec<Vec4>,
    light: Vec<f32>,
}

/// Everything the ground pass draws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ground {
    /// Point on the ground (y is the ground height) the grid is centred on.
    pub center: Vec3,
    /// Half the side of the drawn square, metres.
    pub half_extent: f32,
    /// Distance between grid lines, metres.
    pub spacing: f32,
    /// Whether the lines through the origin are the world's axes (highlighted).
    pub axes: bool,
}

const GROUND_COLOR: Rgb = rgb(74, 80, 88);
const GRID_COLOR: Rgb = rgb(112, 120, 130);
const GRID_AXIS_COLOR: Rgb = rgb(150, 160, 172);
const WIRE_COLOR: Rgb = rgb(30, 36, 44);

impl Rasterizer {
    /// Buffers for a `width` x `height` image.
    pub fn new(width: usize, height: usize) -> Rasterizer {
        assert!(width > 0 && height > 0, "image must not be empty");
        let mut background = vec![0; width * height];
        for (y, row) in background.chunks_exact_mut(width).enumerate() {
            let t = y as f32 / (height - 1).max(1) as f32;
            let mix = |a: f32, b: f32| (a + (b - a) * t) as u8;
            row.fill(rgb(mix(46.0, 132.0), mix(58.0, 146.0), mix(82.0, 158.0)));
        }
        Rasterizer {
            width,
            height,
            color: background.clone(),
            depth: vec![f32::INFINITY; width * height],
            background,
            clip: Vec::new(),
            light: Vec::new(),
        }
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// The image, row-major, `0x00RRGGBB`.
    pub fn pixels(&self) -> &[Rgb] {
        &self.color
    }

    /// Mutable image, for overlays drawn after the 3D passes (the HUD).
    pub fn pixels_mut(&mut self) -> &mut [Rgb] {
        &mut self.color
    }

    /// Sizes the per-vertex scratch buffers so that meshes of up to `vertex_count` vertices
    /// draw without allocating.
    pub fn reserve_vertices(&mut self, vertex_count: usize) {
        if self.clip.len() < vertex_count {
            self.clip.resize(vertex_count, Vec4::ZERO);
            self.light.resize(vertex_count, 0.0);
        }
    }

    /// Starts a frame: sky background, empty depth buffer.
    pub fn clear(&mut self) {
        self.color.copy_from_slice(&self.background);
        self.depth.fill(f32::INFINITY);
    }

    /// Fills the image with one colour (tests use it for a plain background).
    pub fn clear_to(&mut self, color: Rgb) {
        self.color.fill(color);
        self.depth.fill(f32::INFINITY);
    }

    /// Number of pixels that differ from `background`.
    pub fn count_pixels_not(&self, background: Rgb) -> usize {
        self.color.iter().filter(|&&c| c != background).count()
    }

    /// Draws a triangle mesh. `model` places the mesh in the world (a rigid transform: it is
    /// also applied to the normals), `view_proj` is the camera. Triangles wound
    /// counter-clockwise face outwards; the others are culled.
    #[allow(clippy::too_many_arguments)]
    pub fn draw_mesh(
        &mut self,
        view_proj: &Mat4,
        model: &Mat4,
        positions: &[[f32; 3]],
        normals: &[[f32; 3]],
        triangles: &[[u32; 3]],
        shading: &Shading,
        wireframe: bool,
    ) {
        self.project_vertices(view_proj, model, positions, normals, shading);
        // One colour per intensity level, so a pixel costs one multiply and a lookup.
        let albedo = shading.albedo.map(|c| c.clamp(0.0, 1.0) * 255.0);
        let mut palette = [0 as Rgb; 256];
        for (level, entry) in palette.iter_mut().enumerate() {
            let i = level as f32 / 255.0;
            *entry = rgb((albedo[0] * i) as u8, (albedo[1] * i) as u8, (albedo[2] * i) as u8);
        }
        for t in triangles {
            let [a, b, c] = t.map(|v| self.clip_vertex(v as usize));
            self.fill_clipped([a, b, c], Facing::Front, |color, depth, z, i| {
                if z < *depth {
                    *depth = z;
                    *color = palette[((i * 255.0 + 0.5) as usize).min(255)];
                }
            });
        }
        if wireframe {
            self.draw_wireframe(triangles);
        }
    }

    /// Clip-space positions and light intensities (ambient + Lambert) of the mesh's vertices.
    fn project_vertices(
        &mut self,
        view_proj: &Mat4,
        model: &Mat4,
        positions: &[[f32; 3]],
        normals: &[[f32; 3]],
        shading: &Shading,
    ) {
        assert_eq!(positions.len(), normals.len(), "one normal per position");
        self.reserve_vertices(positions.len());
        let mvp = *view_proj * *model;
        // The light in model space, so normals need no transform (model is rigid).
        let to_light = model.inverse().transform_vector3(shading.to_light).normalize_or_zero();
        let diffuse = 1.0 - shading.ambient;
        for (i, (p, n)) in positions.iter().zip(normals).enumerate() {
            self.clip[i] = mvp * Vec4::new(p[0], p[1], p[2], 1.0);
            let lambert = Vec3::from_array(*n).dot(to_light).max(0.0);
            self.light[i] = shading.ambient + diffuse * lambert;
        }
    }

    /// Draws a mesh with its render layout (issue 15): like [`Rasterizer::draw_mesh`], but
    /// each pixel is the perspective-correct interpolation of the render vertices' linear
    /// colours (times the base colour), times the texture sampled at the interpolated texture
    /// coordinate when there is one, times the Gouraud light, encoded to sRGB. `positions`,
    /// `normals` and `triangles` are the welded mesh (smooth normals across UV seams, and the
    /// wireframe); `shading.albedo` is not used.
    #[allow(clippy::too_many_arguments)]
    pub fn draw_surface(
        &mut self,
        view_proj: &Mat4,
        model: &Mat4,
        positions: &[[f32; 3]],
        normals: &[[f32; 3]],
        triangles: &[[u32; 3]],
        surface: &Surface,
        shading: &Shading,
        wireframe: bool,
    ) {
        self.project_vertices(view_proj, model, positions, normals, shading);
        let has_uvs = !surface.uvs.is_empty();
        for t in &surface.triangles {
            let corners = t.map(|r| {
                let r = r as usize;
                let v = surface.position[r] as usize;
                let [cr, cg, cb] = surface.colors[r];
                let [u, w] = if has_uvs { surface.uvs[r] } else { [0.0; 2] };
                ClipVertex {
                    p: self.clip[v],
                    a: Attributes([self.light[v], cr, cg, cb, u, w, 1.0]),
                }
            });
            self.fill_clipped(corners, Facing::Front, |color, depth, z, a: Attributes| {
                if z < *depth {
                    *depth = z;
                    let [light, r, g, b, u, v, q] = a.0;
                    let inv_q = 1.0 / q;
                    let albedo = surface.albedo([r * inv_q, g * inv_q, b * inv_q], [u * inv_q, v * inv_q]);
                    let l = light * inv_q;
                    *color = surface.encode(albedo.map(|c| c * l));
                }
            });
        }
        if wireframe {
            self.draw_wireframe(triangles);
        }
    }

    /// The edges of the front faces, over what is drawn.
    fn draw_wireframe(&mut self, triangles: &[[u32; 3]]) {
        for t in triangles {
            let [a, b, c] = t.map(|v| self.clip[v as usize]);
            // Only the edges of visible faces; skip any triangle crossing the near plane.
            if a.z < 0.0 || b.z < 0.0 || c.z < 0.0 {
                continue;
            }
            let [sa, sb, sc] = [a, b, c].map(|p| self.to_screen(ClipVertex { p, a: 0.0 }));
            if signed_area(&sa, &sb, &sc) >= 0.0 {
                continue;
            }
            for (u, v) in [(sa, sb), (sb, sc), (sc, sa)] {
                self.screen_line(u, v, WIRE_COLOR, 2e-4);
            }
        }
    }

    /// Draws the ground square with its grid. Call before the mesh: the ground writes no
    /// depth, so the mesh is always drawn over it.
    pub fn draw_ground(&mut self, view_proj: &Mat4, ground: &Ground) {
        let h = ground.half_extent;
        let c = ground.center;
        let corner = |dx: f32, dz: f32| ClipVertex {
            p: *view_proj * Vec4::new(c.x + dx, c.y, c.z + dz, 1.0),
            a: 0.0,
        };
        let quad = [corner(-h, -h), corner(h, -h), corner(h, h), corner(-h, h)];
        for tri in [[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]] {
            self.fill_clipped(tri, Facing::Both, |color, _, _, _| *color = GROUND_COLOR);
        }
        // Lines at whole multiples of the spacing, so the grid stays fixed in the world while
        // its centre follows the character.
        let s = ground.spacing;
        let count = (h / s).floor() as i32;
        let (x0, z0) = ((c.x / s).round() * s, (c.z / s).round() * s);
        for k in -count..=count {
            let x = x0 + k as f32 * s;
            let z = z0 + k as f32 * s;
            let on_axis = |v: f32| ground.axes && v.abs() < s * 0.5;
            let color_x = if on_axis(x) { GRID_AXIS_COLOR } else { GRID_COLOR };
            let color_z = if on_axis(z) { GRID_AXIS_COLOR } else { GRID_COLOR };
            self.line_3d(
                view_proj,
                Vec3::new(x, c.y, c.z - h),
                Vec3::new(x, c.y, c.z + h),
                color_x,
            );
            self.line_3d(
                view_proj,
                Vec3::new(c.x - h, c.y, z),
                Vec3::new(c.x + h, c.y, z),
                color_z,
            );
        }
    }

    /// Darkens a soft disc of `radius` on the ground around `center` (the character's
    /// shadow cue). Call after the ground and before the mesh.
    pub fn draw_shadow(&mut self, view_proj: &Mat4, center: Vec3, radius: f32) {
        const SEGMENTS: usize = 24;
        let mid = ClipVertex {
            p: *view_proj * center.extend(1.0),
            a: 1.0,
        };
        let rim = |k: usize| {
            let angle = k as f32 / SEGMENTS as f32 * core::f32::consts::TAU;
            let p = center + Vec3::new(angle.cos() * radius, 0.0, angle.sin() * radius);
            ClipVertex {
                p: *view_proj * p.extend(1.0),
                a: 0.0,
            }
        };
        for k in 0..SEGMENTS {
            self.fill_clipped([mid, rim(k), rim(k + 1)], Facing::Both, |color, _, _, opacity| {
                // Multiply towards black, strongest in the middle.
                let keep = 1.0 - 0.55 * opacity.clamp(0.0, 1.0);
                let c = *color;
                let scale = |shift: u32| ((((c >> shift) & 0xff) as f32) * keep) as u32;
                *color = (scale(16) << 16) | (scale(8) << 8) | scale(0);
            });
        }
    }

    /// A depth-tested line between two world points.
    pub fn line_3d(&mut self, view_proj: &Mat4, a: Vec3, b: Vec3, color: Rgb) {
        let mut pa = *view_proj * a.extend(1.0);
        let mut pb = *view_proj * b.extend(1.0);
        // Clip against the near plane (z >= 0 in clip space).
        if pa.z < 0.0 && pb.z < 0.0 {
            return;
        }
        if pa.z < 0.0 || pb.z < 0.0 {
            let t = pa.z / (pa.z - pb.z);
            let cut = pa + (pb - pa) * t;
            if pa.z < 0.0 {
                pa = cut;
            } else {
                pb = cut;
            }
        }
        let sa = self.to_screen(ClipVertex { p: pa, a: 0.0 });
        let sb = self.to_screen(ClipVertex { p: pb, a: 0.0 });
        self.screen_line(sa, sb, color, 0.0);
    }

    fn clip_vertex(&self, v: usize) -> ClipVertex {
        ClipVertex {
            p: self.clip[v],
            a: self.light[v],
        }
    }

    fn to_screen<A: Varying>(&self, v: ClipVertex<A>) -> ScreenVertex<A> {
        let inv_w = 1.0 / v.p.w;
        ScreenVertex {
            x: (v.p.x * inv_w * 0.5 + 0.5) * self.width as f32,
            y: (0.5 - v.p.y * inv_w * 0.5) * self.height as f32,
            z: v.p.z * inv_w,
            a: v.a.project(inv_w),
        }
    }

    /// Clips a clip-space triangle against the near plane (z >= 0), then fills what remains.
    fn fill_clipped<A: Varying, F: FnMut(&mut Rgb, &mut f32, f32, A)>(
        &mut self,
        tri: [ClipVertex<A>; 3],
        facing: Facing,
        shade: F,
    ) {
        let inside = tri.map(|v| v.p.z >= 0.0);
        if inside == [true; 3] {
            let [a, b, c] = tri.map(|v| self.to_screen(v));
            self.fill(a, b, c, facing, shade);
            return;
        }
        if inside == [false; 3] {
            return;
        }
        // Sutherland-Hodgman against one plane: a triangle becomes at most a quad.
        let mut poly = [tri[0]; 4];
        let mut n = 0;
        for i in 0..3 {
            let (cur, next) = (tri[i], tri[(i + 1) % 3]);
            if cur.p.z >= 0.0 {
                poly[n] = cur;
                n += 1;
            }
            if (cur.p.z >= 0.0) != (next.p.z >= 0.0) {
                let t = cur.p.z / (cur.p.z - next.p.z);
                poly[n] = ClipVertex {
                    p: cur.p + (next.p - cur.p) * t,
                    a: cur.a.lerp(next.a, t),
                };
                n += 1;
            }
        }
        let s = poly.map(|v| self.to_screen(v));
        let mut shade = shade;
        for k in 1..n - 1 {
            self.fill(s[0], s[k], s[k + 1], facing, &mut shade);
        }
    }

    /// Fills one screen-space triangle. `shade(color, depth, z, attribute)` decides what a
    /// covered pixel becomes (and does its own depth test).
    fn fill<A: Varying, F: FnMut(&mut Rgb, &mut f32, f32, A)>(
        &mut self,
        a: ScreenVertex<A>,
        b: ScreenVertex<A>,
        c: ScreenVertex<A>,
        facing: Facing,
        mut shade: F,
    ) {
        let area = signed_area(&a, &b, &c);
        // Counter-clockwise in the world is clockwise on a y-down screen: negative area.
        let (b, c, area) = if area < 0.0 {
            (c, b, -area)
        } else {
            if facing == Facing::Front || area == 0.0 {
                return;
            }
            (b, c, area)
        };
        if !area.is_finite() {
            return;
        }
        // Bounding box of pixel centres, clamped to the image.
        let min_x = a.x.min(b.x).min(c.x).floor().max(0.0);
        let max_x = a.x.max(b.x).max(c.x).ceil().min(self.width as f32);
        let min_y = a.y.min(b.y).min(c.y).floor().max(0.0);
        let max_y = a.y.max(b.y).max(c.y).ceil().min(self.height as f32);
        if min_x >= max_x || min_y >= max_y {
            return;
        }
        let (x0, x1, y0, y1) = (min_x as usize, max_x as usize, min_y as usize, max_y as usize);
        // Edge function of edge (p, q) at point s: positive on the inside.
        let edge = |p: &ScreenVertex<A>, q: &ScreenVertex<A>, sx: f32, sy: f32| {
            (q.x - p.x) * (sy - p.y) - (q.y - p.y) * (sx - p.x)
        };
        let (px, py) = (x0 as f32 + 0.5, y0 as f32 + 0.5);
        // w0 weighs a (edge b->c), w1 weighs b (edge c->a), w2 weighs c (edge a->b).
        let mut row = [edge(&b, &c, px, py), edge(&c, &a, px, py), edge(&a, &b, px, py)];
        let dx = [-(c.y - b.y), -(a.y - c.y), -(b.y - a.y)];
        let dy = [c.x - b.x, a.x - c.x, b.x - a.x];
        let inv_area = 1.0 / area;
        let (za, zb, zc) = (a.z * inv_area, b.z * inv_area, c.z * inv_area);
        let (aa, ab, ac) = (a.a.scale(inv_area), b.a.scale(inv_area), c.a.scale(inv_area));
        let (width, span_max) = (self.width, (x1 - x0) as f32);
        for y in y0..y1 {
            // Each edge function is linear along the row: solve for the pixels where all three
            // are >= 0, padded by one pixel against rounding (the per-pixel test stays exact).
            let (mut lo, mut hi) = (0.0f32, span_max);
            for e in 0..3 {
                if dx[e] > 0.0 {
                    lo = lo.max(-row[e] / dx[e]);
                } else if dx[e] < 0.0 {
                    hi = hi.min(row[e] / -dx[e]);
                } else if row[e] < 0.0 {
                    hi = -1.0;
                }
            }
            if lo <= hi {
                // lo and hi are >= 0 here, so `as` truncation is floor (and cheap, unlike
                // floorf without SSE4.1).
                let k0 = (lo as usize).saturating_sub(1);
                let k1 = (hi.min(span_max) as usize + 2).min(x1 - x0);
                let k = k0 as f32;
                let mut w = [row[0] + dx[0] * k, row[1] + dx[1] * k, row[2] + dx[2] * k];
                let start = y * width + x0;
                let colors = &mut self.color[start + k0..start + k1];
                let depths = &mut self.depth[start + k0..start + k1];
                for (color, depth) in colors.iter_mut().zip(depths.iter_mut()) {
                    if w[0] >= 0.0 && w[1] >= 0.0 && w[2] >= 0.0 {
                        let z = w[0] * za + w[1] * zb + w[2] * zc;
                        let attr = A::blend(aa, ab, ac, &w);
                        shade(color, depth, z, attr);
                    }
                    w[0] += dx[0];
                    w[1] += dx[1];
                    w[2] += dx[2];
                }
            }
            row[0] += dy[0];
            row[1] += dy[1];
            row[2] += dy[2];
        }
    }

    /// A line between screen points (DDA), clipped to the image, depth-tested with `bias`
    /// so lines on a surface win against it.
    fn screen_line(&mut self, a: ScreenVertex, b: ScreenVertex, color: Rgb, bias: f32) {
        let (w, h) = (self.width as f32, self.height as f32);
        // Liang-Barsky against [0, w) x [0, h).
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        let (mut t0, mut t1) = (0.0f32, 1.0f32);
        for (p, q) in [(-dx, a.x), (dx, w - 1e-3 - a.x), (-dy, a.y), (dy, h - 1e-3 - a.y)] {
            if p == 0.0 {
                if q < 0.0 {
                    return;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
        if t0 > t1 || !(t0.is_finite() && t1.is_finite()) {
            return;
        }
        let (sx, sy, sz) = (a.x + dx * t0, a.y + dy * t0, a.z + (b.z - a.z) * t0);
        let (ex, ey, ez) = (a.x + dx * t1, a.y + dy * t1, a.z + (b.z - a.z) * t1);
        let steps = (ex - sx).abs().max((ey - sy).abs()).ceil().max(1.0);
        let (ix, iy, iz) = ((ex - sx) / steps, (ey - sy) / steps, (ez - sz) / steps);
        let (mut x, mut y, mut z) = (sx, sy, sz);
        for _ in 0..=steps as usize {
            let (px, py) = (x as usize, y as usize);
            if px < self.width && py < self.height {
                let i = py * self.width + px;
                if z - bias < self.depth[i] {
                    self.color[i] = color;
                }
            }
            x += ix;
            y += iy;
            z += iz;
        }
    }

    /// The image as 8-bit RGB triples (for PNG), written into `out`.
    pub fn write_rgb8(&self, out: &mut Vec<u8>) {
        out.clear();
        out.reserve(self.color.len() * 3);
        for &c in &self.color {
            out.extend_from_slice(&[(c >> 16) as u8, (c >> 8) as u8, c as u8]);
        }
    }
}

/// Twice the signed area of a screen triangle (positive when clockwise on screen).
fn signed_area<A>(a: &ScreenVertex<A>, b: &ScreenVertex<A>, c: &ScreenVertex<A>) -> f32 {
    (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::camera::rh::{proj::directx::perspective, view::look_at_mat4};

    fn test_camera() -> Mat4 {
        // Looking down -Z from z = 3 with a 90 degree field of view.
        perspective(core::f32::consts::FRAC_PI_2, 1.0, 0.1, 100.0)
            * look_at_mat4(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y)
    }

    fn triangle(ccw: bool) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let p = vec![[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]];
        let t = if ccw { vec![[0, 1, 2]] } else { vec![[0, 2, 1]] };
        (p, t)
    }

    #[test]
    fn front_faces_draw_and_back_faces_are_culled() {
        let mut r = Rasterizer::new(64, 64);
        let bg = rgb(1, 2, 3);
        let normals = vec![[0.0, 0.0, 1.0]; 3];
        for (ccw, expect_drawn) in [(true, true), (false, false)] {
            r.clear_to(bg);
            let (p, t) = triangle(ccw);
            r.draw_mesh(
                &test_camera(),
                &Mat4::IDENTITY,
                &p,
                &normals,
                &t,
                &Shading::default(),
                false,
            );
            let drawn = r.count_pixels_not(bg);
            assert_eq!(drawn > 0, expect_drawn, "ccw={ccw}: {drawn} pixels");
        }
    }

    #[test]
    fn triangle_covers_its_area() {
        // Triangle with base 2 and height 2 at distance 3 with a 90 degree fov: the image
        // spans 6 units over 256 pixels, so the triangle covers 2 * (256 / 6)^2 pixels.
        let mut r = Rasterizer::new(256, 256);
        let bg = rgb(1, 2, 3);
        r.clear_to(bg);
        let (p, t) = triangle(true);
        r.draw_mesh(
            &test_camera(),
            &Mat4::IDENTITY,
            &p,
            &[[0.0, 0.0, 1.0]; 3],
            &t,
            &Shading::default(),
            false,
        );
        let expected = 2.0 * (256.0f32 / 6.0).powi(2);
        let drawn = r.count_pixels_not(bg) as f32;
        assert!(
            (drawn - expected).abs() / expected < 0.02,
            "drawn {drawn}, expected {expected}"
        );
    }

    #[test]
    fn nearer_triangle_wins_regardless_of_order() {
        let normals = vec![[0.0, 0.0, 1.0]; 3];
        let (p, t) = triangle(true);
        let near: Vec<[f32; 3]> = p.iter().map(|v| [v[0], v[1], 1.0]).collect();
        let red = Shading {
            albedo: [1.0, 0.0, 0.0],
            ambient: 1.0,
            ..Shading::default()
        };
        let green = Shading {
            albedo: [0.0, 1.0, 0.0],
            ambient: 1.0,
            ..Shading::default()
        };
        let center = 32 * 64 + 32;
        for near_first in [true, false] {
            let mut r = Rasterizer::new(64, 64);
            r.clear_to(0);
            let draws = [(&near, &red), (&p, &green)];
            let order = if near_first { [0, 1] } else { [1, 0] };
            for i in order {
                let (pos, shade) = draws[i];
                r.draw_mesh(&test_camera(), &Mat4::IDENTITY, pos, &normals, &t, shade, false);
            }
            assert_eq!(r.pixels()[center], rgb(255, 0, 0), "near_first={near_first}");
        }
    }

    #[test]
    fn triangle_crossing_the_near_plane_is_clipped_not_lost() {
        // A long ground strip from behind the camera to far ahead.
        let cam = perspective(1.0, 1.0, 0.1, 100.0)
            * look_at_mat4(Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 0.0, -5.0), Vec3::Y);
        let mut r = Rasterizer::new(32, 32);
        r.clear_to(0);
        let ground = Ground {
            center: Vec3::ZERO,
            half_extent: 10.0,
            spacing: 1.0,
            axes: true,
        };
        r.draw_ground(&cam, &ground);
        // The bottom row looks at the ground just ahead of the camera.
        assert!(r.pixels()[31 * 32..].iter().all(|&c| c != 0));
    }
}
