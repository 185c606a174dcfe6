//! The source's render layout: split render vertices with texture coordinates, colours and a
//! base-colour texture, for players and exporters. The runtime only hands out the stored values;
//! decoding the texture image is the caller's business.

use surfpack_formats::compact::Entries;
use surfpack_formats::{ArchivedIndexList, ArchivedRenderLayout};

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

    /// All triangles in render vertices, in the pack's triangle order (decoded in order: the
    /// list may be coded).
    pub fn triangles(&self) -> Triangles<'a> {
        Triangles::new(&self.layout.triangles, None)
    }

    /// Whether render vertices have texture coordinates.
    pub fn has_uvs(&self) -> bool {
        self.layout.uvs.is_some()
    }

    /// Every render vertex's texture coordinate in order (glTF convention, `v = 0` at the
    /// image's top), when there are any.
    pub fn uvs(&self) -> Option<impl ExactSizeIterator<Item = [f32; 2]> + 'a> {
        Some(self.layout.uvs.as_ref()?.iter())
    }

    /// Whether render vertices have colours.
    pub fn has_colors(&self) -> bool {
        self.layout.colors.is_some()
    }

    /// Every render vertex's linear RGBA colour in order (channels in `0..=1`), when there are
    /// any.
    pub fn colors(&self) -> Option<impl ExactSizeIterator<Item = [f32; 4]> + 'a> {
        Some(self.layout.colors.as_ref()?.iter())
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

/// Triangles read in order from a list of corners (which may be coded), each corner mapped
/// through a position map when the corners are render vertices ([`crate::Pack::triangles`]).
pub struct Triangles<'a> {
    corners: Entries<'a>,
    position: Option<&'a ArchivedIndexList>,
}

impl<'a> Triangles<'a> {
    pub(crate) fn new(corners: &'a ArchivedIndexList, position: Option<&'a ArchivedIndexList>) -> Self {
        Triangles {
            corners: corners.iter(),
            position,
        }
    }
}

impl Iterator for Triangles<'_> {
    type Item = [u32; 3];

    #[inline]
    fn next(&mut self) -> Option<[u32; 3]> {
        if self.corners.len() < 3 {
            return None;
        }
        let corner = |c: u32| self.position.map_or(c, |p| p.get(c as usize));
        let t = [0; 3].map(|_| self.corners.next().unwrap_or(0));
        Some(t.map(corner))
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = self.corners.len() / 3;
        (left, Some(left))
    }
}

impl ExactSizeIterator for Triangles<'_> {}
