//! The timing helpers the side-by-side ratios of the benches share (runtime/benches/sample.rs,
//! offline/benches/codec.rs and offline/benches/motion_frame.rs): criterion reports each case
//! alone; these time several cases in the same run, so their ratio is not skewed by a machine
//! busy at another moment.

#![allow(dead_code)] // Each bench uses what it needs.

use std::time::{Duration, Instant};

/// Mean time per call of `f` over about `budget`.
pub fn time_per_call(budget: Duration, mut f: impl FnMut()) -> Duration {
    let start = Instant::now();
    let mut calls = 0u32;
    while start.elapsed() < budget {
        f();
        calls += 1;
    }
    start.elapsed() / calls.max(1)
}

/// What [`side_by_side`] measured: each round's time per call of every case, and the cases'
/// names (a case is asked for by its name).
pub struct SideBySide {
    names: Vec<&'static str>,
    rounds: Vec<Vec<Duration>>,
}

/// The cases taking turns, in rounds of about 2 ms of each, over about `budget` in all: a
/// machine busy for a moment (this one has phases of seconds to minutes where compute-bound
/// loops take half as long again) slows the cases of the same round alike, and a ratio is
/// taken round by round ([`SideBySide::ratio_text`]). Each case comes with its name.
pub fn side_by_side(budget: Duration, cases: &mut [(&'static str, &mut dyn FnMut())]) -> SideBySide {
    let share = Duration::from_millis(2);
    // Calls a round: as many as take about `share`, from one warm call.
    let calls: Vec<u32> = cases
        .iter_mut()
        .map(|(_, case)| {
            case();
            let t = Instant::now();
            case();
            let once = t.elapsed().max(Duration::from_nanos(1));
            (share.as_nanos() / once.as_nanos()).clamp(1, 1_000_000) as u32
        })
        .collect();
    let mut rounds = Vec::new();
    let start = Instant::now();
    while start.elapsed() < budget || rounds.len() < 3 {
        let round = cases
            .iter_mut()
            .zip(&calls)
            .map(|((_, case), &calls)| {
                let t = Instant::now();
                for _ in 0..calls {
                    case();
                }
                t.elapsed() / calls
            })
            .collect();
        rounds.push(round);
    }
    let names = cases.iter().map(|(name, _)| *name).collect();
    SideBySide { names, rounds }
}

impl SideBySide {
    /// The place of case `name` in the rounds (a name no case has is the bench's own mistake).
    fn index(&self, name: &str) -> usize {
        self.names
            .iter()
            .position(|n| *n == name)
            .unwrap_or_else(|| panic!("no case named {name:?} among {:?}", self.names))
    }

    /// The `q` quantile of `f` over the rounds.
    fn quantile(&self, q: f64, f: impl Fn(&[Duration]) -> f64) -> f64 {
        let mut v: Vec<f64> = self.rounds.iter().map(|r| f(r)).collect();
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * q).round() as usize]
    }

    /// Case `name`'s median time per call over the rounds.
    pub fn median(&self, name: &str) -> Duration {
        let i = self.index(name);
        Duration::from_secs_f64(self.quantile(0.5, |r| r[i].as_secs_f64()))
    }

    /// The `q` quantile over the rounds of case `name`'s time over case `base`'s in the round.
    fn ratio_at(&self, q: f64, name: &str, base: &str) -> f64 {
        let (i, b) = (self.index(name), self.index(base));
        self.quantile(q, |r| r[i].as_secs_f64() / r[b].as_secs_f64())
    }

    /// Case `name`'s time over case `base`'s, round by round: the median over the rounds.
    pub fn ratio(&self, name: &str, base: &str) -> f64 {
        self.ratio_at(0.5, name, base)
    }

    /// [`SideBySide::ratio`] as `1.84x (1.80-1.95x over 120 rounds)`: the median and the 10th
    /// to 90th percentiles.
    pub fn ratio_text(&self, name: &str, base: &str) -> String {
        let r = |q: f64| self.ratio_at(q, name, base);
        format!(
            "{:.2}x ({:.2}-{:.2}x over {} rounds)",
            r(0.5),
            r(0.1),
            r(0.9),
            self.rounds.len()
        )
    }
}
