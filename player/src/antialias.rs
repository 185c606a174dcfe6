//! Anti-aliased edges by supersampling: the scene is rasterized at `factor` times the output
//! size in each direction and box-filtered down, so every edge pixel gets its coverage (to
//! `1 / factor^2`). It costs about `factor^2` times the raster work; the bench measures it
//! (`cargo bench -p surfpack-player --bench frame`). The HUD is drawn after, at the output size.

use crate::app::{App, StageTimes};
use crate::raster::{Rasterizer, Rgb};
use std::time::Instant;

/// Largest supersampling factor (`--aa`): 4 is 16 samples per pixel.
pub const MAX_FACTOR: usize = 4;

/// Averages each `factor` x `factor` block of `src` into one pixel of `dst`
/// (`src` must be `factor` times `dst`'s size).
pub fn downsample(src: &Rasterizer, factor: usize, dst: &mut Rasterizer) {
    let (w, h) = (dst.width(), dst.height());
    debug_assert_eq!((src.width(), src.height()), (w * factor, h * factor));
    let sw = src.width();
    let pixels = src.pixels();
    let samples = (factor * factor) as u32;
    for (y, row) in dst.pixels_mut().chunks_exact_mut(w).enumerate() {
        for (x, out) in row.iter_mut().enumerate() {
            let (mut r, mut g, mut b) = (0u32, 0u32, 0u32);
            for sy in 0..factor {
                let start = (y * factor + sy) * sw + x * factor;
                for &p in &pixels[start..start + factor] {
                    r += (p >> 16) & 0xff;
                    g += (p >> 8) & 0xff;
                    b += p & 0xff;
                }
            }
            // Rounded averages.
            let avg = |sum: u32| (sum + samples / 2) / samples;
            *out = (avg(r) << 16 | avg(g) << 8 | avg(b)) as Rgb;
        }
    }
}

/// The image a frame is shown in, and the larger one it is rasterized in when anti-aliasing.
pub struct FrameTarget {
    factor: usize,
    image: Rasterizer,
    /// `factor` times the image's size (`None` for factor 1).
    supersampled: Option<Rasterizer>,
}

impl FrameTarget {
    /// A `width` x `height` image rasterized with `factor` x `factor` samples per pixel
    /// (1 = no anti-aliasing; clamped to 1..=[`MAX_FACTOR`]).
    pub fn new(width: usize, height: usize, factor: usize) -> FrameTarget {
        let factor = factor.clamp(1, MAX_FACTOR);
        FrameTarget {
            factor,
            image: Rasterizer::new(width, height),
            supersampled: (factor > 1).then(|| Rasterizer::new(width * factor, height * factor)),
        }
    }

    pub fn factor(&self) -> usize {
        self.factor
    }

    /// The image shown (after [`FrameTarget::render`], the frame at the output size).
    pub fn image(&self) -> &Rasterizer {
        &self.image
    }

    pub fn image_mut(&mut self) -> &mut Rasterizer {
        &mut self.image
    }

    /// New output size (a resized window); no-op when it is the same.
    pub fn resize(&mut self, width: usize, height: usize) {
        if (width, height) != (self.image.width(), self.image.height()) {
            *self = FrameTarget::new(width, height, self.factor);
        }
    }

    /// Renders `app`'s current state into the image; the downsampling counts as raster time.
    pub fn render(&mut self, app: &mut App<'_>) -> StageTimes {
        match &mut self.supersampled {
            None => app.render(&mut self.image),
            Some(big) => {
                let mut times = app.render(big);
                let t = Instant::now();
                downsample(big, self.factor, &mut self.image);
                times.raster += t.elapsed();
                times
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::rgb;

    #[test]
    fn downsampling_averages_each_block() {
        let mut big = Rasterizer::new(4, 2);
        big.clear_to(rgb(0, 0, 0));
        // The left 2x2 block: one white sample of four; the right block all red.
        big.pixels_mut()[0] = rgb(255, 255, 255);
        for i in [2, 3, 6, 7] {
            big.pixels_mut()[i] = rgb(200, 0, 0);
        }
        let mut small = Rasterizer::new(2, 1);
        downsample(&big, 2, &mut small);
        assert_eq!(small.pixels(), &[rgb(64, 64, 64), rgb(200, 0, 0)]);
    }
}
