//! Playing one clip: time, rate, loop or hold, and linear interpolation between stored frames.

use crate::{Pack, Scratch};

/// What happens at the end of a clip.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EndMode {
    /// Wrap around; the last frame blends into the first.
    Loop,
    /// Stop on the last frame (or the first, playing backwards).
    Hold,
}

/// Why a frame could not be sampled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleError {
    /// The pack has no clip with this index (the player was made for another pack).
    NoSuchClip { clip: usize },
    /// The output buffer does not have one entry per vertex.
    WrongBufferLength { found: usize, expected: usize },
    /// A stored frame past the end of its clip.
    NoSuchFrame { frame: usize, frames: usize },
    /// The scratch holds no slot for this pack's coded clips ([`crate::Pack::scratch_len`]).
    ScratchTooSmall { found: usize, expected: usize },
    /// A pack read from storage needs a page buffer in the scratch of at least `needed` words
    /// ([`crate::Scratch::with_page`]).
    PageTooSmall { found: usize, needed: usize },
    /// The storage of a pack opened with [`crate::Pack::from_storage`] failed to read `len`
    /// bytes at `offset` (the frame decoded from zeros instead).
    Storage { offset: u64, len: u64 },
}

impl core::fmt::Display for SampleError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SampleError::NoSuchClip { clip } => write!(f, "the pack has no clip {clip}"),
            SampleError::WrongBufferLength { found, expected } => {
                write!(f, "output buffer holds {found} vertices, the pack has {expected}")
            }
            SampleError::NoSuchFrame { frame, frames } => write!(f, "frame {frame} of a clip of {frames} frames"),
            SampleError::ScratchTooSmall { found, expected } => write!(
                f,
                "scratch of {found} words holds no decoding slot ({expected} words each for this pack)"
            ),
            SampleError::PageTooSmall { found, needed } => write!(
                f,
                "a pack read from storage needs a page buffer of at least {needed} words, the scratch has {found}"
            ),
            SampleError::Storage { offset, len } => write!(f, "storage failed to read {len} bytes at offset {offset}"),
        }
    }
}

impl core::error::Error for SampleError {}

/// Playback state of one clip: 32 bytes of plain data (`Copy`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClipPlayer {
    clip: u32,
    frame_count: u32,
    fps: f32,
    rate: f32,
    end: EndMode,
    /// Seconds since the clip's first frame, within `0..=duration`.
    time: f64,
}

impl ClipPlayer {
    /// Plays clip `clip` of `pack` from its start at rate 1, looping if the clip loops.
    pub fn new(pack: &Pack<'_>, clip: usize) -> Option<ClipPlayer> {
        let view = pack.clip(clip)?;
        Some(ClipPlayer {
            clip: clip as u32,
            frame_count: view.frame_count() as u32,
            fps: view.fps(),
            rate: 1.0,
            end: if view.looping() { EndMode::Loop } else { EndMode::Hold },
            time: 0.0,
        })
    }

    pub fn clip(&self) -> usize {
        self.clip as usize
    }
    pub fn time(&self) -> f64 {
        self.time
    }
    pub fn rate(&self) -> f32 {
        self.rate
    }
    pub fn end_mode(&self) -> EndMode {
        self.end
    }
    /// Seconds as played in the current end mode.
    pub fn duration(&self) -> f64 {
        let frames = match self.end {
            EndMode::Loop => self.frame_count,
            EndMode::Hold => self.frame_count - 1,
        };
        frames as f64 / self.fps as f64
    }
    /// Playback speed; negative plays backwards.
    pub fn set_rate(&mut self, rate: f32) {
        self.rate = if rate.is_finite() { rate } else { 0.0 };
    }
    pub fn set_end_mode(&mut self, end: EndMode) {
        self.end = end;
        self.set_time(self.time);
    }
    /// Jumps to `time` seconds (wrapped or clamped by the end mode).
    pub fn set_time(&mut self, time: f64) {
        let d = self.duration();
        self.time = if !time.is_finite() || d <= 0.0 {
            0.0
        } else {
            match self.end {
                EndMode::Loop => {
                    let t = time - libm::floor(time / d) * d;
                    // Rounding can land exactly on d; keep time in [0, d).
                    if t >= d {
                        0.0
                    } else {
                        t
                    }
                }
                EndMode::Hold => time.clamp(0.0, d),
            }
        };
    }
    /// Moves time by `dt` seconds of wall time, scaled by the rate.
    pub fn advance(&mut self, dt: f32) {
        self.set_time(self.time + dt as f64 * self.rate as f64);
    }
    /// The current position in stored frames (fractional).
    pub fn frame_position(&self) -> f64 {
        self.time * self.fps as f64
    }
    /// The two stored frames around the current time and the weight of the second.
    pub fn frame_pair(&self) -> (usize, usize, f32) {
        frame_pair(
            self.frame_count as usize,
            self.end == EndMode::Loop,
            self.frame_position(),
        )
    }
    /// Writes the current frame (interpolated between the two nearest stored frames) into
    /// `out`, one entry per vertex. Coded clips decode through `scratch` (one slot).
    pub fn sample(&self, pack: &Pack<'_>, scratch: &mut Scratch<'_>, out: &mut [[f32; 3]]) -> Result<(), SampleError> {
        let clip = pack.clip(self.clip as usize).ok_or(SampleError::NoSuchClip {
            clip: self.clip as usize,
        })?;
        clip.blend::<false>(self.frame_pair(), 1.0, scratch, 0, out)
    }
}

/// The two stored frames around fractional frame `f` of a clip with `n` frames, and the weight
/// of the second: a looping clip wraps from its last frame to its first, a held one clamps (a
/// clip of no frames counts as one). Public so that the builder plans with the frames the
/// runtime samples (`surfpack_offline::codec::key_frames`).
pub fn frame_pair(n: usize, looping: bool, f: f64) -> (usize, usize, f32) {
    let n = n.max(1);
    // NaN counts as 0; a looping clip wraps first, so any huge or infinite f stays in range.
    let f = f.max(0.0);
    let f = match (looping, f.is_finite()) {
        (true, true) => libm::fmod(f, n as f64),
        (true, false) => 0.0,
        (false, _) => f.min(n as f64),
    };
    let i0 = libm::floor(f) as usize;
    let t = (f - i0 as f64).clamp(0.0, 1.0) as f32;
    if looping {
        (i0 % n, (i0 + 1) % n, t)
    } else if i0 >= n - 1 {
        (n - 1, n - 1, 0.0)
    } else {
        (i0, i0 + 1, t)
    }
}
