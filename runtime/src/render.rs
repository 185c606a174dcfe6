//! The source's render layout: split render vertices with texture coordinates, colours and a
//! base-colour texture, for players and exporters. The runtime only hands out the stored values;
//! decoding the texture image is the caller's business.

use surfpack_formats::ArchivedRenderLayout;

/// A validated view of a pack's render layout (see `docs/FORMAT.md`).
#[derive(Clone, Copy)]
pub struct RenderView<'a> {
    pub(crate) layout: &'a ArchivedRenderLayout,
}

impl<'a> RenderView<'a> {
    /// Number of render vertices.
    pub fn vertex_count(&self) -> usize {
        self.layout.position.len()
    }

    /// The position vertex render vertex `r` shows (below `Pack::vertex_count`).
    #[inline]
    pub fn position_of(&self, r: usize) -> u32 {
        self.layout.position.get(r)
    }

    /// Triangle `i` (the pack's triangle `i`) in render vertices.
    #[inline]
    pub fn triangle(&self, i: usize) -> [u32; 3] {
        [0, 1, 2].map(|c| self.layout.triangles.get(3 * i + c))
    }

    /// All triangles in render vertices, in the pack's triangle order.
    pub fn triangles(&self) -> impl ExactSizeIterator<Item = [u32; 3]> + 'a {
        let view = *self;
        (0..self.layout.triangles.len() / 3).map(move |i| view.triangle(i))
    }

    /// Whether render vertices have texture coordinates.
    pub fn has_uvs(&self) -> bool {
        self.layout.uvs.is_some()
    }

    /// Texture coordinate of render vertex `r` (glTF convention, `v = 0` at the image's top).
    #[inline]
    pub fn uv(&self, r: usize) -> Option<[f32; 2]> {
        let uvs = self.layout.uvs.as_ref()?;
        (r < uvs.len()).then(|| uvs.get(r))
    }

    /// Whether render vertices have colours.
    pub fn has_colors(&self) -> bool {
        self.layout.colors.is_some()
    }

    /// Linear RGBA colour of render vertex `r`, channels in `0..=1`.
    #[inline]
    pub fn color(&self, r: usize) -> Option<[f32; 4]> {
        let colors = self.layout.colors.as_ref()?;
        (r < colors.len()).then(|| colors.get(r))
    }

    /// Linear RGBA factor of the surface colour (1 when the source set none).
    pub fn base_color(&self) -> [f32; 4] {
        self.layout.base_color.map(|v| v.to_native())
    }

    /// The base-colour image as stored (`mime type`, encoded bytes), if the source had one.
    pub fn texture(&self) -> Option<(&'a str, &'a [u8])> {
        let t = self.layout.texture.as_ref()?;
        Some((t.mime_type.as_str(), t.data.as_slice()))
    }
}
