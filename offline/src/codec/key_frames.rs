//! Key intervals chosen for the transitions' entries. A transition starts its target at a fixed
//! place (`Transition::target_phase`), often in the frame it is asked for, when nothing could be
//! decoded ahead: that frame decodes the target from the key frame before the entry, up to a
//! whole interval of frames (docs/BENCHMARKS.md, "what the transitions' first frames wait on").
//! The format lets each clip have its own interval, so for each predictive clip that transitions
//! enter the builder picks the interval that puts the farthest entry nearest after a key frame,
//! among those that cost at most [`BYTES_SLACK`] more than [`DEFAULT_KEY_INTERVAL`]. The decoded
//! frames do not change with the interval (the codec is lossless on its grid), so nothing the
//! transitions were found, bridged or measured by changes.

use super::DEFAULT_KEY_INTERVAL;
use crate::character::Sequence;
use surfpack_formats::{Motion, ParametricSpace, Transition};

/// The shortest interval tried: more key frames than this costs far more than it saves.
pub const SHORTEST_INTERVAL: u32 = 8;

/// The bytes an interval may add to a clip over the default's, as a fraction (a key frame of the
/// demo's idle clip is about 3% of it).
pub const BYTES_SLACK: f64 = 0.05;

/// Candidate intervals actually coded per clip (the others are ruled out by an estimate from the
/// default coding's frame sizes): a long clip takes a while to code.
const MOST_CODED: usize = 3;

/// A clip of `frame_count` stored frames, the fractional frames transitions enter it at.
#[derive(Debug, Clone, PartialEq)]
pub struct Entries {
    pub frame_count: usize,
    pub looping: bool,
    pub frames: Vec<f64>,
}

/// Per clip of `sequences`, where `transitions` enter it: a clip target at its target phase, a
/// space target at the frame each of its sources is at at that phase (the space's
/// `phase_to_frame`, interpolated as the runtime's `SpaceView` does).
pub fn entries(sequences: &[Sequence], spaces: &[ParametricSpace], transitions: &[Transition]) -> Vec<Entries> {
    let mut entries: Vec<Entries> = sequences
        .iter()
        .map(|s| Entries {
            frame_count: s.frames.len(),
            looping: s.looping,
            frames: Vec::new(),
        })
        .collect();
    for t in transitions {
        let phase = t.target_phase;
        match t.to {
            Motion::Clip(c) => {
                if let Some(e) = entries.get_mut(c as usize) {
                    // A clip's phase covers its span: all frames of a looping clip, one fewer of a held one.
                    let span = if e.looping {
                        e.frame_count
                    } else {
                        e.frame_count.saturating_sub(1)
                    };
                    e.frames.push(phase as f64 * span as f64);
                }
            }
            Motion::Space(i) => {
                let Some(space) = spaces.get(i as usize) else { continue };
                let p = space.phase_samples as usize;
                for (s, &clip) in space.sources.iter().enumerate() {
                    let (Some(table), Some(e)) = (
                        space.phase_to_frame.get(s * (p + 1)..(s + 1) * (p + 1)),
                        entries.get_mut(clip as usize),
                    ) else {
                        continue;
                    };
                    let x = (phase * p as f32).clamp(0.0, p as f32);
                    let k = (x.floor() as usize).min(p.saturating_sub(1));
                    let (a, b) = (table[k], table[(k + 1).min(p)]);
                    e.frames.push((a + (b - a) * (x - k as f32)) as f64);
                }
            }
        }
    }
    entries
}

/// What [`choose_interval`] chose, and the coding at that interval.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyChoice<T> {
    pub interval: u32,
    /// The most frames an entry decodes in its first frame, at the chosen interval and at the
    /// default one.
    pub farthest: usize,
    pub farthest_by_default: usize,
    pub coded: T,
}

impl<T> KeyChoice<T> {
    /// The coding, and the choice without it (for a report).
    pub fn take_coded(self) -> (T, KeyChoice<()>) {
        let KeyChoice {
            interval,
            farthest,
            farthest_by_default,
            coded,
        } = self;
        let report = KeyChoice {
            interval,
            farthest,
            farthest_by_default,
            coded: (),
        };
        (coded, report)
    }
}

impl<T> std::fmt::Display for KeyChoice<T> {
    /// How `surfpack build` and `surfpack demo` report the choice.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "a key frame every {} frames, so a transition's first frame decodes at most {} of its frames ({} with one every {DEFAULT_KEY_INTERVAL})",
            self.interval, self.farthest, self.farthest_by_default
        )
    }
}

/// Frames the first sample at fractional frame `at` decodes, key frames every `interval`: the
/// two frames around `at` as the runtime samples them ([`surfpack_runtime::frame_pair`]), the first from
/// the key frame at or before it, then the second (the next frame, or the first frame, a key
/// frame, where a looping clip wraps).
pub fn decoded_on_entry(e: &Entries, at: f64, interval: u32) -> usize {
    let (a, b, _) = surfpack_runtime::frame_pair(e.frame_count, e.looping, at);
    a % interval.max(1) as usize + 1 + usize::from(b != a)
}

/// The most and the mean frames the entries decode at `interval`.
fn work(e: &Entries, interval: u32) -> (usize, f64) {
    let each = e.frames.iter().map(|&f| decoded_on_entry(e, f, interval));
    let most = each.clone().max().unwrap_or(0);
    (most, each.sum::<usize>() as f64 / e.frames.len().max(1) as f64)
}

/// The interval for a clip that `e` enters, and its coding (`code(interval)`: the coding and
/// its bytes). `frame_bytes(f)` gives frame `f`'s bytes in the default coding, from which an
/// interval's bytes are estimated before it is coded. Keeps the default where no interval
/// within [`BYTES_SLACK`] brings the farthest entry nearer.
pub fn choose_interval<T>(
    e: &Entries,
    default: (T, usize),
    frame_bytes: impl Fn(usize) -> usize,
    mut code: impl FnMut(u32) -> (T, usize),
) -> KeyChoice<T> {
    let (most_default, _) = work(e, DEFAULT_KEY_INTERVAL);
    let (default_coded, default_bytes) = default;
    let keep = KeyChoice {
        interval: DEFAULT_KEY_INTERVAL,
        farthest: most_default,
        farthest_by_default: most_default,
        coded: default_coded,
    };
    let n = e.frame_count;
    if e.frames.is_empty() || n < 2 {
        return keep;
    }
    let budget = default_bytes as f64 * (1.0 + BYTES_SLACK);
    // The default's key and inter frames, on average, for an estimate of another interval.
    let mean = |key: bool| {
        let frames: Vec<usize> = (0..n)
            .filter(|&f| f.is_multiple_of(DEFAULT_KEY_INTERVAL as usize) == key)
            .map(&frame_bytes)
            .collect();
        frames.iter().sum::<usize>() as f64 / frames.len().max(1) as f64
    };
    let (key_bytes, inter_bytes) = (mean(true), mean(false));
    // Key frames every `k` of `n` frames: `n.div_ceil(k)`.
    let estimate = |k: usize| {
        let more = n.div_ceil(k) as f64 - n.div_ceil(DEFAULT_KEY_INTERVAL as usize) as f64;
        default_bytes as f64 + more * (key_bytes - inter_bytes)
    };
    // Intervals of `n` frames or more all hold one key frame: the default's case.
    let mut candidates: Vec<(u32, usize, f64)> = (SHORTEST_INTERVAL..DEFAULT_KEY_INTERVAL)
        .filter(|&k| (k as usize) < n)
        .map(|k| {
            let (most, mean) = work(e, k);
            (k, most, mean)
        })
        .filter(|&(k, most, _)| most < most_default && estimate(k as usize) <= budget)
        .collect();
    // The nearest farthest entry first, then the nearest on average, then fewer key frames.
    candidates.sort_by(|a, b| a.1.cmp(&b.1).then(a.2.total_cmp(&b.2)).then(b.0.cmp(&a.0)));
    for &(k, most, _) in candidates.iter().take(MOST_CODED) {
        let (coded, bytes) = code(k);
        if bytes as f64 <= budget {
            return KeyChoice {
                interval: k,
                farthest: most,
                farthest_by_default: most_default,
                coded,
            };
        }
    }
    keep
}

#[cfg(test)]
mod tests {
    use super::*;

    fn idle(frames: &[f64]) -> Entries {
        Entries {
            frame_count: 120,
            looping: true,
            frames: frames.to_vec(),
        }
    }

    #[test]
    fn an_entry_decodes_from_the_key_frame_before_it_and_the_frame_after() {
        let e = idle(&[]);
        // Frames 118 and 119 from key frame 96: 23 and one more.
        assert_eq!(decoded_on_entry(&e, 118.5, 32), 24);
        // From key frame 112.
        assert_eq!(decoded_on_entry(&e, 118.5, 28), 8);
        // The last frame and the first (a key frame) of a looping clip.
        assert_eq!(decoded_on_entry(&e, 119.5, 32), 25);
        // The second frame a key frame itself.
        assert_eq!(decoded_on_entry(&e, 31.5, 32), 33);
        let held = Entries {
            frame_count: 85,
            looping: false,
            frames: vec![],
        };
        assert_eq!(decoded_on_entry(&held, 90.0, 32), 84 - 64 + 1);
        assert_eq!(decoded_on_entry(&held, f64::NAN, 32), 2);
    }

    #[test]
    fn entries_are_a_clips_target_phase_over_its_span_and_a_spaces_at_each_source() {
        let seq = |frames: usize, looping: bool| Sequence {
            name: "s".into(),
            fps: 30.0,
            looping,
            frames: vec![vec![[0.0; 3]]; frames],
            root_motion: None,
            joints: None,
        };
        let space = ParametricSpace {
            name: "loco".into(),
            sources: vec![0, 1],
            grid: [2, 1],
            parameters: vec![],
            phase_samples: 4,
            // Source 0 covers 20 frames a cycle, source 1 ten.
            phase_to_frame: vec![0.0, 5.0, 10.0, 15.0, 20.0, 0.0, 2.5, 5.0, 7.5, 10.0],
            cycle_duration: vec![0.7, 0.35],
            root_path: vec![],
            inverse_grid: [2, 1],
            inverse_map: vec![[0.0, 0.0], [1.0, 0.0]],
            corrections: None,
        };
        let into = |to: Motion, phase: f32| Transition {
            from: Motion::Clip(2),
            to,
            source_phase: 0.0,
            source_u_min: [0.0; 2],
            source_u_max: [0.0; 2],
            target_phase: phase,
            target_u: [0.0; 2],
            window: 4,
            cost: 0.0,
            align_yaw: 0.0,
            bridge: None,
        };
        let transitions = [
            into(Motion::Space(0), 0.375),
            into(Motion::Clip(2), 0.5),
            into(Motion::Clip(1), 0.5),
            // Neither is in the pack: no entry.
            into(Motion::Clip(7), 0.5),
            into(Motion::Space(3), 0.5),
        ];
        let e = entries(&[seq(20, true), seq(10, true), seq(11, false)], &[space], &transitions);
        // Phase 0.375 is sample 1.5: halfway from frame 5 to 10 of source 0, 2.5 to 5 of source 1.
        assert_eq!(e[0].frames, vec![7.5]);
        assert_eq!(e[1].frames, vec![3.75, 5.0]);
        // A held clip's phase spans its frames less one.
        assert_eq!(e[2].frames, vec![5.0]);
        assert_eq!((e[2].frame_count, e[2].looping), (11, false));
    }

    /// The bytes of a clip of `n` frames whose key frames take `key` bytes and the others
    /// `inter`, at each interval.
    fn sizes(n: usize, key: usize, inter: usize) -> impl Fn(u32) -> ((), usize) + Copy {
        move |k| ((), (0..n).map(|f| if f % k as usize == 0 { key } else { inter }).sum())
    }

    #[test]
    fn the_interval_brings_the_farthest_entry_near_a_key_frame_within_the_slack() {
        // The demo's idle clip: entries after frame 59 and 115.
        let e = idle(&[59.5, 60.5, 115.5, 116.5, 118.5, 119.5]);
        // Key frames five inter frames: within the slack, one key frame more than the default's.
        let code = sizes(120, 50, 10);
        let default = code(DEFAULT_KEY_INTERVAL);
        let choice = choose_interval(&e, default, |f| if f % 32 == 0 { 50 } else { 10 }, &code);
        // Frame 60 is 28 after key frame 32.
        assert_eq!(choice.farthest_by_default, 30);
        assert!(choice.farthest < 12, "{choice:?}");
        assert!(code(choice.interval).1 as f64 <= default.1 as f64 * (1.0 + BYTES_SLACK));
        // Every interval within the slack reaches no nearer.
        for k in SHORTEST_INTERVAL..DEFAULT_KEY_INTERVAL {
            if code(k).1 as f64 <= default.1 as f64 * (1.0 + BYTES_SLACK) {
                assert!(work(&e, k).0 >= choice.farthest, "interval {k}");
            }
        }
    }

    #[test]
    fn the_default_stays_when_key_frames_cost_too_much_or_nothing_enters() {
        let e = idle(&[115.5, 118.5]);
        // Key frames 1,000 times an inter frame: one more is far more than 5%.
        let dear = sizes(120, 1000, 1);
        let choice = choose_interval(&e, dear(32), |f| if f % 32 == 0 { 1000 } else { 1 }, dear);
        assert_eq!((choice.interval, choice.farthest), (DEFAULT_KEY_INTERVAL, 24));
        let none = choose_interval(&idle(&[]), ((), 1), |_| 1, |_| panic!("nothing to code"));
        assert_eq!(none.interval, DEFAULT_KEY_INTERVAL);
    }

    #[test]
    fn an_estimate_that_misses_is_caught_by_the_coded_bytes() {
        let e = idle(&[115.5, 118.5]);
        // The frame sizes say key frames are cheap; the coding says otherwise.
        let dear = sizes(120, 1000, 1);
        let mut coded = 0;
        let choice = choose_interval(
            &e,
            dear(32),
            |_| 1,
            |k| {
                coded += 1;
                dear(k)
            },
        );
        assert_eq!(choice.interval, DEFAULT_KEY_INTERVAL);
        assert!((1..=MOST_CODED).contains(&coded), "{coded}");
    }
}
