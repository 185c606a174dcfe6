//! A motion of a pack, clip or parametric space, seen through one view: its frame rate, whether
//! it comes round again, how long a cycle lasts and how many frames it spans, its root path and
//! its pose at a phase. The one place these facts are computed; the controller, the player and
//! the offline transition search all ask it.

use crate::playback::frame_pair;
use crate::{root, ClipView, SampleError, Scratch, SpaceView};
use surfpack_formats::RootKey;

/// One motion of a validated pack, from [`crate::Pack::motion`]. Its timeline is the phase in
/// `[0, 1]` of one cycle: a clip's phase is time over [`ClipView::duration`], a space's the
/// common phase its time-aligned sources share (paper section IV).
#[derive(Clone, Copy)]
pub enum MotionView<'a> {
    Clip(ClipView<'a>),
    Space(SpaceView<'a>),
}

impl<'a> MotionView<'a> {
    pub fn name(&self) -> &'a str {
        match self {
            MotionView::Clip(c) => c.name(),
            MotionView::Space(s) => s.name(),
        }
    }

    /// Frames per second it was captured at (a space: its first source's).
    pub fn fps(&self) -> f32 {
        match self {
            MotionView::Clip(c) => c.fps(),
            MotionView::Space(s) => s.fps(),
        }
    }

    /// Whether it comes round again after its cycle: a looping clip, or a space whose sources
    /// loop ([`SpaceView::looping`]). One that does not plays once and holds its last frame.
    pub fn loops(&self) -> bool {
        match self {
            MotionView::Clip(c) => c.looping(),
            MotionView::Space(s) => s.looping(),
        }
    }

    /// Seconds per cycle at blend coordinate `u` (a clip ignores it): a clip's duration as
    /// played, a space's blend of its sources' cycle durations. At least one frame period, so a
    /// clip of one still frame still moves on.
    pub fn cycle_duration(&self, u: [f32; 2]) -> f32 {
        let d = match self {
            MotionView::Clip(c) => c.duration(),
            MotionView::Space(s) => s.cycle_duration(&s.weights(u)),
        };
        if d > 1e-6 {
            d
        } else {
            1.0 / self.fps()
        }
    }

    /// Frames per cycle at blend coordinate `u`: a clip's [`ClipView::span`] (at least 1), a
    /// space's cycle duration in frames of [`MotionView::fps`].
    pub fn frames_per_cycle(&self, u: [f32; 2]) -> f32 {
        match self {
            MotionView::Clip(c) => (c.span() as f32).max(1.0),
            MotionView::Space(_) => self.cycle_duration(u) * self.fps(),
        }
    }

    /// Root placement at `phase` of the cycle, relative to the cycle's start (at blend
    /// coordinate `u` for a space).
    pub fn root_at(&self, u: [f32; 2], phase: f64) -> RootKey {
        match self {
            MotionView::Clip(c) => root::clip_root(c, c.frame_at(phase)),
            MotionView::Space(s) => s.root_at(&s.weights(u), phase as f32),
        }
    }

    /// Root-relative positions at `phase` (and blend coordinate `u` for a space) into `out`, one
    /// entry per vertex. Coded clips decode through `scratch` (slots 0-3).
    pub fn sample(
        &self,
        u: [f32; 2],
        phase: f64,
        scratch: &mut Scratch<'_>,
        out: &mut [[f32; 3]],
    ) -> Result<(), SampleError> {
        self.sample_from_slot(u, phase, scratch, 0, out)
    }

    /// [`MotionView::sample`] decoding in scratch slots from `first_slot` on.
    pub(crate) fn sample_from_slot(
        &self,
        u: [f32; 2],
        phase: f64,
        scratch: &mut Scratch<'_>,
        first_slot: usize,
        out: &mut [[f32; 3]],
    ) -> Result<(), SampleError> {
        match self {
            MotionView::Clip(c) => {
                let frames = frame_pair(c.frame_count(), c.looping(), c.frame_at(phase));
                c.blend::<false>(frames, 1.0, scratch, first_slot, out)
            }
            MotionView::Space(s) => s.sample_from_slot(u, phase as f32, scratch, first_slot, out),
        }
    }
}
