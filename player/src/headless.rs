//! Rendering without a display: PNG frames at a fixed frame rate plus a contact sheet.
//! The clock advances exactly `1 / fps` per frame and the HUD shows no timings, so the same
//! pack and script give the same bytes on every run.
//!
//! [`render`] plays one app; [`play`] opens a pack file and, with a [`PackWatcher`], switches to
//! a rebuilt pack between two frames (a refused one leaves the old pack playing).

use crate::antialias::FrameTarget;
use crate::app::{App, AppEvent, Carry};
use crate::input::Input;
use crate::kiosk::{Director, PackWatcher, ScriptMode};
use crate::raster::Rasterizer;
use crate::record::Recording;
use crate::script::Script;
use anyhow::Context;
use std::path::{Path, PathBuf};
use surfpack_runtime::MappedPack;

/// What to render and where.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadlessOptions {
    pub frames: usize,
    pub out_dir: PathBuf,
    pub width: usize,
    pub height: usize,
    /// Frames per second of the output (the clock step).
    pub fps: f32,
    /// Supersampling factor for anti-aliased edges (1: none).
    pub antialias: usize,
    /// Looping and attract mode of a script.
    pub script_mode: ScriptMode,
}

impl HeadlessOptions {
    /// `frames` frames of `width` x `height` at 30 fps into `out_dir`, no anti-aliasing.
    pub fn new(frames: usize, out_dir: &Path, width: usize, height: usize) -> HeadlessOptions {
        HeadlessOptions {
            frames,
            out_dir: out_dir.to_path_buf(),
            width,
            height,
            fps: 30.0,
            antialias: 1,
            script_mode: ScriptMode::default(),
        }
    }
}

/// Where the inputs come from.
#[derive(Clone, Copy)]
pub enum Control<'a> {
    None,
    Script(&'a Script),
    /// Recorded inputs and time steps, frame by frame (then no inputs at `1 / fps`).
    Replay(&'a Recording),
}

/// A pack the player switched to, or refused, while it played (`--watch`).
#[derive(Debug, Clone, PartialEq)]
pub struct Reload {
    /// The first frame that saw the new file.
    pub frame: usize,
    /// `Ok` with the new pack's name, or why it was refused (the old pack kept playing).
    pub outcome: Result<String, String>,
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
    /// Packs switched to or refused (`--watch`).
    pub reloads: Vec<Reload>,
}

/// Thumbnails on the contact sheet: at most this many, in this many columns.
const SHEET_FRAMES: usize = 16;
const SHEET_COLUMNS: usize = 4;
const THUMB_WIDTH: usize = 160;

/// Called after each frame with its index and the app (tests watch states through it).
pub type Observer<'o> = &'o mut dyn FnMut(usize, &App<'_>);

/// A headless run in progress: it can go on with another app (a reloaded pack).
struct Run<'a> {
    options: &'a HeadlessOptions,
    control: Control<'a>,
    director: Option<Director<'a>>,
    target: FrameTarget,
    background: Rasterizer,
    chosen: Vec<usize>,
    thumbs: Vec<Thumb>,
    report: HeadlessReport,
    rgb: Vec<u8>,
    frame: usize,
}

impl<'a> Run<'a> {
    fn new(options: &'a HeadlessOptions, control: Control<'a>) -> anyhow::Result<Run<'a>> {
        anyhow::ensure!(options.frames > 0, "--frames must be at least 1");
        anyhow::ensure!(
            options.fps.is_finite() && options.fps > 0.0,
            "--fps must be positive, got {}",
            options.fps
        );
        let dir = &options.out_dir;
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create output folder {}", dir.display()))?;
        let director = match control {
            Control::Script(s) => Some(Director::new(s, options.script_mode)?),
            _ => None,
        };
        Ok(Run {
            options,
            control,
            director,
            target: FrameTarget::new(options.width, options.height, options.antialias),
            background: Rasterizer::new(options.width, options.height),
            chosen: sheet_frames(options.frames),
            thumbs: Vec::new(),
            report: HeadlessReport {
                frames: Vec::with_capacity(options.frames),
                contact_sheet: dir.join("contact_sheet.png"),
                drawn_pixels: Vec::with_capacity(options.frames),
                hud_text: Vec::with_capacity(options.frames),
                events: Vec::new(),
                reloads: Vec::new(),
            },
            rgb: Vec::new(),
            frame: 0,
        })
    }

    /// Renders frames of `app` until all are done (`None`) or `watch` finds a valid new pack
    /// (returned; the caller goes on with an app over it).
    fn run(
        &mut self,
        app: &mut App<'_>,
        mut watch: Option<&mut PackWatcher>,
        mut record: Option<&mut Recording>,
        observer: &mut Option<Observer<'_>>,
    ) -> anyhow::Result<Option<MappedPack>> {
        let options = self.options;
        let step = 1.0 / options.fps;
        let mut seen = app.event_count();
        while self.frame < options.frames {
            let frame = self.frame;
            if let Some(w) = watch.as_deref_mut() {
                match w.poll(|pack| acceptable(pack, self.control)) {
                    None => {}
                    Some(Ok(mapped)) => {
                        self.report.reloads.push(Reload {
                            frame,
                            outcome: Ok(mapped.pack().name().to_string()),
                        });
                        return Ok(Some(mapped));
                    }
                    Some(Err(why)) => {
                        app.set_notice(Some(format!("new pack refused, still playing the old one: {why}")));
                        self.report.reloads.push(Reload {
                            frame,
                            outcome: Err(why),
                        });
                    }
                }
            }
            let (inputs, dt): (Vec<Input>, f32) = match self.control {
                Control::None => (Vec::new(), step),
                Control::Script(_) => {
                    let mut due = Vec::new();
                    self.director
                        .as_mut()
                        .expect("a script has a director")
                        .due(false, &mut due);
                    (due, step)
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
            self.report
                .events
                .extend(app.recent_events().filter(|e| e.index >= seen).map(|e| (frame, *e)));
            seen = app.event_count();
            self.target.render(app);
            let image = self.target.image_mut();
            self.report.drawn_pixels.push(count_changed(image, &self.background));
            app.draw_hud(image, None, frame as u64);
            self.report.hud_text.push(if app.view.hud {
                app.hud_text().collect::<Vec<_>>().join("\n")
            } else {
                String::new()
            });
            image.write_rgb8(&mut self.rgb);
            let path = options.out_dir.join(format!("frame_{frame:05}.png"));
            write_png(&path, options.width, options.height, &self.rgb)?;
            self.report.frames.push(path);
            if self.chosen.contains(&frame) {
                self.thumbs.push(thumbnail(&self.rgb, options.width, options.height));
            }
            if let Some(r) = record.as_deref_mut() {
                r.push(inputs, dt);
            }
            if let Some(observe) = observer.as_mut() {
                observe(frame, app);
            }
            app.tick(dt);
            if let Some(d) = self.director.as_mut() {
                d.advance(dt as f64);
            }
            self.frame += 1;
        }
        Ok(None)
    }

    fn finish(self) -> anyhow::Result<HeadlessReport> {
        write_contact_sheet(&self.report.contact_sheet, &self.thumbs)?;
        Ok(self.report)
    }
}

/// Whether the player can switch to `pack`: it has clips, and a script's names are in it.
pub(crate) fn acceptable(pack: &surfpack_runtime::Pack<'_>, control: Control<'_>) -> Result<(), String> {
    if pack.clip_count() == 0 {
        return Err("it has no clips".into());
    }
    if let Control::Script(script) = control {
        script
            .check(pack)
            .map_err(|e| format!("the script does not fit it: {e}"))?;
    }
    Ok(())
}

/// Renders `options.frames` frames of `app` into `options.out_dir` (created if missing) as
/// `frame_00000.png`, ..., and `contact_sheet.png`. With `record`, the inputs and steps are
/// appended to it.
pub fn render(
    app: &mut App<'_>,
    options: &HeadlessOptions,
    control: Control<'_>,
    record: Option<&mut Recording>,
) -> anyhow::Result<HeadlessReport> {
    let mut run = Run::new(options, control)?;
    run.run(app, None, record, &mut None)?;
    run.finish()
}

/// Plays the pack file `path` headless like [`render`]; with `watch`, a rebuilt pack is
/// opened between two frames and, when valid, played from then on (camera, view and HUD kept);
/// a refused one is reported and the old pack goes on. `observer` sees every frame.
pub fn play(
    path: &Path,
    watch: bool,
    options: &HeadlessOptions,
    control: Control<'_>,
    mut record: Option<&mut Recording>,
    observer: Option<Observer<'_>>,
    prepare: &dyn Fn(&mut App<'_>),
) -> anyhow::Result<HeadlessReport> {
    let mut observer = observer;
    let mut mapped = MappedPack::open(path)?;
    let mut watcher = watch.then(|| PackWatcher::new(path));
    let mut run = Run::new(options, control)?;
    let mut carry: Option<Carry> = None;
    loop {
        let mut app = App::new(mapped.pack()).with_context(|| format!("{}", path.display()))?;
        match &carry {
            Some(c) => c.restore(&mut app),
            None => prepare(&mut app),
        }
        match run.run(&mut app, watcher.as_mut(), record.as_deref_mut(), &mut observer)? {
            None => break,
            Some(next) => {
                let name = next.pack().name().to_string();
                carry = Some(Carry::of(&app).with_notice(format!("switched to the rebuilt pack '{name}'")));
                drop(app);
                mapped = next;
            }
        }
    }
    run.finish()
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
