//! The timing helper the side-by-side ratios of the benches share (runtime/benches/sample.rs and
//! offline/benches/codec.rs): criterion reports each case alone; this times several cases in the
//! same run, so their ratio is not skewed by a machine busy at another moment.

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
