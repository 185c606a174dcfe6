//! Rendering without a display: PNG frames at a fixed frame rate plus a contact sheet.
//! The clock advances exactly `1 / fps` per frame and the HUD shows no timings, so the same
//! pack and script give the same bytes on every run.

use crate::app::{App, AppEvent};
use crate::input::Input;
use crate::raster::Rasterizer;
use crate::record::Recording;
use crate::script::Script;
use anyhow::Context;
use std::path::{Path, PathBuf};

/// What to render and where.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadlessOptions {
    pub frames: usize,
    pub out_dir: PathBuf,
    pub width: usize,
    pub height: usize,
    /// Frames per second of the output (the clock step).
    pub fps: f32,
}

/// Where the inputs come from.
#[derive(Clone, Copy)]
pub enum Control<'a> {
    None,
    Script(&'a Script),
    /// Recorded inputs and time steps, frame by frame (then no inputs at `1 / fps`).
    Replay(&'a Recording),
}

/// What a headless run wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadlessReport {
    pub frames: Vec<PathBuf>,
    pub contact_sheet: PathBuf,
    /// Pixels that are not background, per frame (a frame with 0 shows nothing).
    pub drawn_pixels: Vec<usize>,
    /// The HUD text of each frame, lines joined by newlines (empty with the HUD off).
    pub hud_text: Vec<String>,
    /// Every controller event, with the frame it was reported before (the inputs of that frame
    /// and the clock step before it).
    pub events: Vec<(usize, AppEvent)>,
}

/// Thumbnails on the contact sheet: at most this many, in this many columns.
const SHEET_FRAMES: usize = 16;
const SHEET_COLUMNS: usize = 4;
const THUMB_WIDTH: usize = 160;

/// Renders `options.frames` frames of `app` into `options.out_dir` (created if missing) as
/// `frame_00000.png`, ..., and `contact_sheet.png`. With `record`, the inputs and steps are
/// appended to it.
pub fn render(
    app: &mut App<'_>,
    options: &HeadlessOptions,
    control: Control<'_>,
    mut record: Option<&mut Recording>,
) -> anyhow::Result<HeadlessReport> {
    anyhow::ensure!(options.frames > 0, "--frames must be at least 1");
    anyhow::ensure!(
        options.fps.is_finite() && options.fps > 0.0,
        "--fps must be positive, got {}",
        options.fps
    );
    let dir = &options.out_dir;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create output folder {}", dir.display()))?;
    let mut image = Rasterizer::new(options.width, options.height);
    let background = Rasterizer::new(options.width, options.height);
    let step = 1.0 / options.fps;
    let mut cursor = match control {
        Control::Script(s) => Some(s.cursor()),
        _ => None,
    };
    let chosen = sheet_frames(options.frames);
    let mut thumbs = Vec::new();
    let mut report = HeadlessReport {
        frames: Vec::with_capacity(options.frames),
        contact_sheet: dir.join("contact_sheet.png"),
        drawn_pixels: Vec::with_capacity(options.frames),
        hud_text: Vec::with_capacity(options.frames),
        events: Vec::new(),
    };
    let mut seen = app.event_count();
    let mut rgb = Vec::new();
    for frame in 0..options.frames {
        let time = frame as f64 / options.fps as f64;
        let (inputs, dt): (Vec<Input>, f32) = match control {
            Control::None => (Vec::new(), step),
            Control::Script(_) => {
                let due = cursor.as_mut().expect("script cursor").due(time);
                (due.iter().map(|e| e.input.clone()).collect(), step)
            }
            Control::Replay(r) => match r.frames.get(frame) {
                Some(f) => (f.inputs.clone(), f.dt),
                None => (Vec::new(), step),
            },
        };
        for input in &inputs {
            app.apply(input);
        }
        // Events since the last frame (the step before it and this frame's inputs); the app
        // keeps the last few, which is more than one frame makes.
        report
            .events
            .extend(app.recent_events().filter(|e| e.index >= seen).map(|e| (frame, *e)));
        seen = app.event_count();
        app.render(&mut image);
        report.drawn_pixels.push(count_changed(&image, &background));
        app.draw_hud(&mut image, None, frame as u64);
        report.hud_text.push(if app.view.hud {
            app.hud_text().collect::<Vec<_>>().join("\n")
        } else {
            String::new()
        });
        image.write_rgb8(&mut rgb);
        let path = dir.join(format!("frame_{frame:05}.png"));
        write_png(&path, options.width, options.height, &rgb)?;
        report.frames.push(path);
        if chosen.contains(&frame) {
            thumbs.push(thumbnail(&rgb, options.width, options.height));
        }
        if let Some(r) = record.as_deref_mut() {
            r.push(inputs, dt);
        }
        app.tick(dt);
    }
    write_contact_sheet(&report.contact_sheet, &thumbs)?;
    Ok(report)
}

fn count_changed(image: &Rasterizer, background: &Rasterizer) -> usize {
    image
        .pixels()
        .iter()
        .zip(background.pixels())
        .filter(|(a, b)| a != b)
        .count()
}

/// Up to [`SHEET_FRAMES`] frame indices spread evenly from the first to the last.
fn sheet_frames(frames: usize) -> Vec<usize> {
    let n = frames.min(SHEET_FRAMES);
    if n == 1 {
        return vec![0];
    }
    (0..n).map(|k| k * (frames - 1) / (n - 1)).collect()
}

/// A thumbnail: RGB bytes, width, height (box-filtered down to about [`THUMB_WIDTH`]).
struct Thumb {
    rgb: Vec<u8>,
    width: usize,
    height: usize,
}

fn thumbnail(rgb: &[u8], width: usize, height: usize) -> Thumb {
    let f = width.div_ceil(THUMB_WIDTH).max(1);
    let (tw, th) = ((width / f).max(1), (height / f).max(1));
    let mut out = vec![0u8; tw * th * 3];
    for ty in 0..th {
        for tx in 0..tw {
            for ch in 0..3 {
                let mut sum = 0u32;
                for y in ty * f..(ty * f + f).min(height) {
                    for x in tx * f..(tx * f + f).min(width) {
                        sum += rgb[(y * width + x) * 3 + ch] as u32;
                    }
                }
                out[(ty * tw + tx) * 3 + ch] = (sum / (f * f) as u32) as u8;
            }
        }
    }
    Thumb {
        rgb: out,
        width: tw,
        height: th,
    }
}

fn write_contact_sheet(path: &Path, thumbs: &[Thumb]) -> anyhow::Result<()> {
    let (tw, th) = (thumbs[0].width, thumbs[0].height);
    let gap = 2;
    let cols = thumbs.len().min(SHEET_COLUMNS);
    let rows = thumbs.len().div_ceil(SHEET_COLUMNS);
    let (w, h) = (cols * (tw + gap) + gap, rows * (th + gap) + gap);
    let mut sheet = vec![16u8; w * h * 3];
    for (i, t) in thumbs.iter().enumerate() {
        let (x0, y0) = (
            gap + (i % SHEET_COLUMNS) * (tw + gap),
            gap + (i / SHEET_COLUMNS) * (th + gap),
        );
        for y in 0..th {
            let src = &t.rgb[y * tw * 3..(y + 1) * tw * 3];
            let start = ((y0 + y) * w + x0) * 3;
            sheet[start..start + tw * 3].copy_from_slice(src);
        }
    }
    write_png(path, w, h, &sheet)
}

/// Encodes 8-bit RGB as PNG bytes.
pub fn encode_png(width: usize, height: usize, rgb: &[u8]) -> anyhow::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, width as u32, height as u32);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().context("PNG header")?;
    writer.write_image_data(rgb).context("PNG data")?;
    writer.finish().context("PNG end")?;
    Ok(bytes)
}

/// Writes an RGB image as a PNG file atomically.
pub fn write_png(path: &Path, width: usize, height: usize, rgb: &[u8]) -> anyhow::Result<()> {
    let bytes = encode_png(width, height, rgb)?;
    surfpack_formats::write::write_atomic(path, &bytes).with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sheet_frames_span_first_to_last() {
        assert_eq!(sheet_frames(1), vec![0]);
        assert_eq!(sheet_frames(3), vec![0, 1, 2]);
        let s = sheet_frames(100);
        assert_eq!(s.len(), SHEET_FRAMES);
        assert_eq!((s[0], s[15]), (0, 99));
    }
}
