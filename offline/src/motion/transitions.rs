//! Transition points between motions (paper sections IV and V-B): the shape +
//! velocity similarity ([`crate::motion::pose_distance`]) between every state of the source motion (every
//! frame of a clip; a space's blend-coordinate lattice at step 0.1 times its phases) and every
//! state of the target, after removing the heading. Per pair, and per lattice point of a source
//! space, several good, well-spread points are kept rather than only the best, so a request does
//! not wait a whole cycle.
//!
//! Everything is evaluated on the runtime's own output (the pack opened with the runtime), so
//! transitions are found on exactly what plays.

use crate::error::{Error, Result};
use crate::motion::pose_distance::{pose_distance, PoseFeature, DEFAULT_VELOCITY_WEIGHT};
use surfpack_formats::{Motion, RootKey, Transition};
use surfpack_runtime::{root, MotionView, Pack, ScratchBuffer, SpaceView};

/// Settings of the transition search.
#[derive(Debug, Clone, PartialEq)]
pub struct TransitionSettings {
    /// Blend window in frames.
    pub window: u32,
    /// Transition points kept per pair (and per source lattice point of a space).
    pub candidates: u32,
    /// Velocity weight of the pose distance (seconds squared).
    pub velocity_weight: f32,
    /// Lattice step of a space's blend coordinate.
    pub space_step: f32,
    /// Largest number of vertices the distance looks at (an even subsample beyond).
    pub max_vertices: usize,
}

impl Default for TransitionSettings {
    fn default() -> Self {
        TransitionSettings {
            window: 5,
            candidates: 4,
            velocity_weight: DEFAULT_VELOCITY_WEIGHT,
            space_step: 0.1,
            max_vertices: 1024,
        }
    }
}

/// What the search found for one ordered pair of motions.
#[derive(Debug, Clone, PartialEq)]
pub struct PairReport {
    pub from: Motion,
    pub to: Motion,
    /// The motions' names in the pack.
    pub from_name: String,
    pub to_name: String,
    /// Similarity of the best point on the root-mean-square scale, `1 - sqrt(d / max d)` (1 =
    /// identical poses; 0.8 = the poses differ by a fifth of the pair's largest RMS difference).
    /// The paper's `1 - d / max d` uses squared distances, which puts nearly every pair above
    /// 0.9 and makes a threshold such as `seamless_below` hard to set.
    pub best_similarity: f32,
    /// Index in the returned list of the pair's first transition; the pair's are contiguous.
    pub first: usize,
    /// Transition points kept.
    pub kept: usize,
    /// Index in the returned list of the pair's best transition.
    pub best: usize,
}

impl PairReport {
    /// Indices of the pair's transitions in the returned list.
    pub fn transitions(&self) -> std::ops::Range<usize> {
        self.first..self.first + self.kept
    }
}

/// One state of a motion: where it is, and its pose.
struct State {
    phase: f32,
    u: [f32; 2],
    feature: PoseFeature,
}

fn subsample(points: &[[f32; 3]], stride: usize) -> Vec<[f32; 3]> {
    points.iter().step_by(stride).copied().collect()
}

/// Root movement of a space between two phases of one cycle (across the seam when `from > to`).
fn space_root_step(space: &SpaceView<'_>, u: [f32; 2], from: f32, to: f32) -> RootKey {
    let w = space.weights(u);
    if from <= to {
        root::relative(space.root_at(&w, from), space.root_at(&w, to))
    } else {
        let tail = root::relative(space.root_at(&w, from), space.root_at(&w, 1.0));
        root::compose(tail, space.root_at(&w, to))
    }
}

/// Motion `m` of the pack, or an error naming the one it lacks.
pub(crate) fn motion_view<'a>(pack: &Pack<'a>, m: Motion) -> Result<MotionView<'a>> {
    pack.motion(m).ok_or_else(|| {
        Error::solve(match m {
            Motion::Clip(i) => format!("no clip {i}"),
            Motion::Space(i) => format!("no space {i}"),
        })
    })
}

/// Frames per cycle of a motion, a space's at the middle of its grid.
fn frames_per_cycle_at_centre(motion: &MotionView<'_>) -> f32 {
    let centre = match motion {
        MotionView::Space(s) => {
            let g = s.grid();
            [(g[0] - 1) as f32 * 0.5, (g[1] - 1) as f32 * 0.5]
        }
        MotionView::Clip(_) => [0.0; 2],
    };
    motion.frames_per_cycle(centre)
}

/// The states of a motion the search compares.
fn states(pack: &Pack<'_>, m: Motion, settings: &TransitionSettings) -> Result<Vec<State>> {
    let n = pack.vertex_count();
    let stride = n.div_ceil(settings.max_vertices.max(1)).max(1);
    let (mut now, mut prev) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
    // One decoding cache per sequence of samples, so each moves forward frame by frame.
    let (mut scratch_now, mut scratch_prev) = (ScratchBuffer::for_pack(pack), ScratchBuffer::for_pack(pack));
    let mut out = Vec::new();
    let motion = motion_view(pack, m)?;
    match motion {
        MotionView::Clip(clip) => {
            let frames = clip.frame_count();
            let span = motion.frames_per_cycle([0.0; 2]);
            let dt = 1.0 / clip.fps();
            let key = |f: usize| clip.root_key(f).unwrap_or_default();
            for f in 0..frames {
                clip.decode_frame(f, &mut scratch_now.get(), &mut now)?;
                let (p, step) = if f > 0 {
                    (f - 1, root::relative(key(f - 1), key(f)))
                } else if clip.looping() && frames >= 2 {
                    (
                        frames - 1,
                        root::relative(key(frames.saturating_sub(2)), key(frames - 1)),
                    )
                } else {
                    (f, RootKey::default())
                };
                clip.decode_frame(p, &mut scratch_prev.get(), &mut prev)?;
                let feature = PoseFeature::new(&subsample(&now, stride), &subsample(&prev, stride), step, dt);
                out.push(State {
                    phase: f as f32 / span,
                    u: [0.0; 2],
                    feature,
                });
            }
        }
        MotionView::Space(space) => {
            let [g0, g1] = space.grid();
            let cells = |g: usize| ((g - 1) as f32 / settings.space_step).round().max(1.0) as usize;
            let (c0, c1) = (cells(g0), if g1 > 1 { cells(g1) } else { 0 });
            // About one state per frame of the cycle.
            let phases = (frames_per_cycle_at_centre(&motion).round() as usize).max(8);
            let dt = 1.0 / motion.fps();
            for j in 0..=c1 {
                for i in 0..=c0 {
                    let u = [
                        i as f32 / c0 as f32 * (g0 - 1) as f32,
                        if c1 > 0 {
                            j as f32 / c1 as f32 * (g1 - 1) as f32
                        } else {
                            0.0
                        },
                    ];
                    let duration = motion.cycle_duration(u);
                    for k in 0..phases {
                        let phase = k as f32 / phases as f32;
                        let back = phase - dt / duration;
                        let back = back - back.floor();
                        space.sample(u, phase, &mut scratch_now.get(), &mut now)?;
                        space.sample(u, back, &mut scratch_prev.get(), &mut prev)?;
                        let step = space_root_step(&space, u, back, phase);
                        let feature = PoseFeature::new(&subsample(&now, stride), &subsample(&prev, stride), step, dt);
                        out.push(State { phase, u, feature });
                    }
                }
            }
        }
    }
    Ok(out)
}

/// Cyclic (or plain) distance between two phases.
fn phase_gap(a: f32, b: f32, cyclic: bool) -> f32 {
    let d = (a - b).abs();
    if cyclic {
        d.min(1.0 - d)
    } else {
        d
    }
}

/// Finds transitions for every ordered pair of `motions`. Returns the transitions (grouped by
/// pair) and a report per pair.
pub fn find_transitions(
    pack: &Pack<'_>,
    motions: &[Motion],
    settings: &TransitionSettings,
) -> Result<(Vec<Transition>, Vec<PairReport>)> {
    let views: Vec<MotionView<'_>> = motions.iter().map(|&m| motion_view(pack, m)).collect::<Result<_>>()?;
    let all: Vec<Vec<State>> = motions
        .iter()
        .map(|&m| states(pack, m, settings))
        .collect::<Result<_>>()?;
    let mut transitions = Vec::new();
    let mut reports = Vec::new();
    for (a, &from) in motions.iter().enumerate() {
        for (b, &to) in motions.iter().enumerate() {
            if a == b {
                continue;
            }
            let (src, dst) = (&all[a], &all[b]);
            // Best target state per source state.
            let best: Vec<(usize, f32, f32)> = src
                .iter()
                .map(|s| {
                    dst.iter()
                        .enumerate()
                        .map(|(j, t)| {
                            let d = pose_distance(&s.feature, &t.feature, settings.velocity_weight, true);
                            (j, d.distance, d.yaw)
                        })
                        .min_by(|x, y| x.1.total_cmp(&y.1))
                        .expect("target has states")
                })
                .collect();
            // Normalise by the largest distance of the pair (the paper's similarity).
            let max_d = src
                .iter()
                .step_by((src.len() / 64).max(1))
                .flat_map(|s| {
                    dst.iter()
                        .step_by((dst.len() / 64).max(1))
                        .map(|t| pose_distance(&s.feature, &t.feature, settings.velocity_weight, true).distance)
                })
                .chain(best.iter().map(|b| b.1))
                .fold(f32::MIN_POSITIVE, f32::max);
            let groups = group_by_u(src);
            let first = transitions.len();
            let mut pair_best = (f32::INFINITY, first);
            for (_, range, members) in groups {
                let mut picked = pick_spread(
                    &members,
                    &best,
                    src,
                    max_d,
                    settings.candidates as usize,
                    views[a].loops(),
                );
                // A clip that ends (does not loop) can always leave from its last frame, so a
                // request after every other point has passed is still served.
                let last = members.last().copied();
                let ends = !views[a].loops();
                if let (true, Some(last)) = (ends, last) {
                    picked.retain(|&i| i != last);
                }
                for (k, i) in picked.iter().copied().chain(last.filter(|_| ends)).enumerate() {
                    let (j, d, yaw) = best[i];
                    let cost = d / max_d;
                    let mut t = make_transition(
                        (from, &views[a]),
                        (to, &views[b]),
                        &src[i],
                        &dst[j],
                        range,
                        cost,
                        yaw,
                        settings.window,
                    );
                    if ends && k == picked.len() {
                        t.source_phase = 1.0;
                    }
                    if cost < pair_best.0 {
                        pair_best = (cost, transitions.len());
                    }
                    transitions.push(t);
                }
            }
            reports.push(PairReport {
                from,
                to,
                from_name: pack.motion_name(from).to_string(),
                to_name: pack.motion_name(to).to_string(),
                best_similarity: 1.0 - pair_best.0.sqrt(),
                first,
                kept: transitions.len() - first,
                best: pair_best.1,
            });
        }
    }
    Ok((transitions, reports))
}

/// Source states grouped by blend coordinate, with the coordinate range each group covers.
#[allow(clippy::type_complexity)]
fn group_by_u(states: &[State]) -> Vec<([f32; 2], ([f32; 2], [f32; 2]), Vec<usize>)> {
    let mut groups: Vec<([f32; 2], Vec<usize>)> = Vec::new();
    for (i, s) in states.iter().enumerate() {
        match groups.iter_mut().find(|g| g.0 == s.u) {
            Some(g) => g.1.push(i),
            None => groups.push((s.u, vec![i])),
        }
    }
    // Each group holds for the coordinates nearer to it than to its lattice neighbours.
    let coords: [Vec<f32>; 2] = core::array::from_fn(|a| {
        let mut c: Vec<f32> = groups.iter().map(|g| g.0[a]).collect();
        c.sort_by(f32::total_cmp);
        c.dedup();
        c
    });
    groups
        .into_iter()
        .map(|(u, members)| {
            let range = |a: usize| {
                let c = &coords[a];
                let k = c.iter().position(|&x| x == u[a]).unwrap_or(0);
                let lo = if k > 0 { 0.5 * (c[k - 1] + c[k]) } else { c[k] };
                let hi = if k + 1 < c.len() { 0.5 * (c[k] + c[k + 1]) } else { c[k] };
                (lo, hi)
            };
            let (r0, r1) = (range(0), range(1));
            (u, ([r0.0, r1.0], [r0.1, r1.1]), members)
        })
        .collect()
}

/// Up to `count` good source states of `members`, spread over the phase: greedy by cost, each
/// at least `1 / (2 count)` of a cycle from the ones already taken, and no worse than twice the
/// best cost (plus a little), so a far-off point is not kept only for being far.
fn pick_spread(
    members: &[usize],
    best: &[(usize, f32, f32)],
    src: &[State],
    max_d: f32,
    count: usize,
    cyclic: bool,
) -> Vec<usize> {
    let mut order = members.to_vec();
    order.sort_by(|&x, &y| best[x].1.total_cmp(&best[y].1));
    let Some(&first) = order.first() else {
        return Vec::new();
    };
    let best_cost = best[first].1 / max_d;
    let limit = (2.0 * best_cost).max(best_cost + 0.1);
    let gap = 0.5 / count as f32;
    let mut picked: Vec<usize> = Vec::new();
    for i in order {
        if picked.len() >= count || best[i].1 / max_d > limit {
            break;
        }
        if picked
            .iter()
            .all(|&p| phase_gap(src[p].phase, src[i].phase, cyclic) >= gap)
        {
            picked.push(i);
        }
    }
    picked
}

/// A transition whose blend window is centred on the matched poses: it starts half a window
/// before them in both motions.
#[allow(clippy::too_many_arguments)]
fn make_transition(
    (from, source): (Motion, &MotionView<'_>),
    (to, target): (Motion, &MotionView<'_>),
    s: &State,
    t: &State,
    range: ([f32; 2], [f32; 2]),
    cost: f32,
    yaw: f32,
    window: u32,
) -> Transition {
    let half = window as f32 * 0.5;
    let back = |phase: f32, m: &MotionView<'_>| {
        let p = phase - half / frames_per_cycle_at_centre(m);
        if m.loops() {
            p - p.floor()
        } else {
            p.max(0.0)
        }
    };
    Transition {
        from,
        to,
        source_phase: back(s.phase, source).min(1.0),
        source_u_min: range.0,
        source_u_max: range.1,
        target_phase: back(t.phase, target).min(1.0),
        target_u: t.u,
        window,
        cost,
        align_yaw: yaw,
        bridge: None,
    }
}

/// Average seconds the runtime controller waits from a request to `to` until the transition
/// starts, over `requests` requests spread evenly over two seconds of playing `from` at
/// `parameter` (after one second of settling). The figure several candidates per pair shorten.
pub fn average_wait(pack: &Pack<'_>, from: Motion, parameter: [f32; 2], to: Motion, requests: usize) -> f32 {
    use surfpack_runtime::{Controller, ControllerConfig, Event};
    let dt = 1.0 / 60.0;
    let mut total = 0.0;
    for k in 0..requests {
        let Some(mut c) = Controller::new(pack, from, ControllerConfig::default()) else {
            return f32::NAN;
        };
        c.set_parameter(parameter);
        for _ in 0..60 + k * 120 / requests.max(1) {
            c.advance(pack, dt);
        }
        while c.poll_event().is_some() {}
        c.request(pack, to);
        let mut waited = 0.0;
        'wait: for _ in 0..600 {
            c.advance(pack, dt);
            waited += dt;
            while let Some(e) = c.poll_event() {
                if matches!(e, Event::Started { .. }) {
                    break 'wait;
                }
            }
        }
        total += waited;
    }
    total / requests.max(1) as f32
}
