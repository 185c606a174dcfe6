//! `kill -9` at random moments of `surfpack build`, then one build to completion: every killed
//! build leaves the old pack byte-identical (or, if it got as far as the rename, a new pack that
//! opens), and the final build removes every leftover temporary file and writes a pack that
//! verifies. `SURFPACK_KILLS=100 cargo test -p surfpack-offline --test all -- kill_build::` runs the long
//! version (figures in the closing note); the suite runs 10.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

fn surfpack(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_surfpack"))
        .args(args)
        .output()
        .unwrap()
}

/// Files in `dir` that look like a writer's temporaries.
fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".surfpack-") && n.ends_with(".tmp"))
        .collect()
}

#[test]
fn builds_killed_at_random_moments_leave_the_old_pack_and_the_next_build_cleans_up() {
    let kills: usize = std::env::var("SURFPACK_KILLS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10);
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = surfpack(&[
        "performer",
        "--out",
        d.join("perf").to_str().unwrap(),
        "--vertices",
        "1700",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let manifest = |fps: u32| {
        format!(
            "[character]\nname = \"kill\"\n\n[[clip]]\nname = \"walk\"\nsource = {{ obj = \"perf/walk/*.obj\" }}\nfps = {fps}\nloop = true\n\n[[clip]]\nname = \"run\"\nsource = {{ obj = \"perf/run/*.obj\" }}\nfps = {fps}\nloop = true\n\n[[clip]]\nname = \"jump\"\nsource = {{ obj = \"perf/jump/*.obj\" }}\nfps = {fps}\n\n[[space]]\nname = \"locomotion\"\nclips = [\"walk\", \"run\"]\nparameter = \"speed\"\nvalues = [1.2, 3.5]\n\n[transitions]\n"
        )
    };
    std::fs::write(d.join("old.toml"), manifest(30)).unwrap();
    std::fs::write(d.join("new.toml"), manifest(31)).unwrap();
    let pack = d.join("kill.pack");
    let pack_arg = pack.to_str().unwrap();
    let start = Instant::now();
    let o = surfpack(&["build", d.join("old.toml").to_str().unwrap(), "-o", pack_arg, "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let full = start.elapsed();
    let old = std::fs::read(&pack).unwrap();

    let mut rng = 0x1234_5678_9abc_def0u64;
    let (mut killed, mut finished, mut left_temps, mut runs) = (0, 0, 0, 0);
    // The fastest build seen so far: kill moments are drawn within it, so that (nearly) every
    // run is a kill; `SURFPACK_KILLS` counts kills, not runs.
    let mut fastest = full;
    while killed < kills && runs < 4 * kills {
        let k = runs;
        runs += 1;
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        // Half anywhere in the build, half near its end (the write and rename).
        let x = (rng % 1000) as f64 / 1000.0;
        let delay = fastest.mul_f64(if k % 2 == 0 { 0.98 * x } else { 0.8 + 0.18 * x });
        let started = Instant::now();
        let mut child = Command::new(env!("CARGO_BIN_EXE_surfpack"))
            .args(["build", d.join("new.toml").to_str().unwrap(), "-o", pack_arg, "--quiet"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(delay);
        let status = match child.try_wait().unwrap() {
            Some(s) => s,
            None => {
                child.kill().unwrap(); // SIGKILL
                killed += 1;
                child.wait().unwrap()
            }
        };
        if status.success() {
            finished += 1;
            fastest = fastest.min(started.elapsed());
        }
        left_temps += temporaries(d).len();
        let now = std::fs::read(&pack).unwrap();
        if now != old {
            // Only a build that got to the rename may change the pack, and then it is whole.
            let o = surfpack(&["verify", pack_arg]);
            assert!(o.status.success(), "kill {k}: {}", String::from_utf8_lossy(&o.stderr));
            std::fs::write(&pack, &old).unwrap();
        }
    }
    println!("{runs} runs: {killed} killed, {finished} finished first; {left_temps} temporaries seen after kills");
    let o = surfpack(&["build", d.join("new.toml").to_str().unwrap(), "-o", pack_arg, "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        temporaries(d),
        Vec::<String>::new(),
        "the final build leaves no temporaries"
    );
    let o = surfpack(&["verify", pack_arg]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        killed >= kills / 2,
        "{killed} of {runs} builds killed (a build takes {full:?})"
    );
}
