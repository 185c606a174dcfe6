//! The demo pack: what `surfpack-player` plays when it is given no pack.

use std::path::PathBuf;

/// Where the demo pack lives: `$SURFPACK_DEMO_PACK` if set, else
/// `$XDG_CACHE_HOME/surfpack/demo.pack` (or `~/.cache/surfpack/demo.pack`).
pub fn demo_pack_path() -> PathBuf {
    if let Some(p) = std::env::var_os("SURFPACK_DEMO_PACK") {
        return PathBuf::from(p);
    }
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(std::env::temp_dir);
    cache.join("surfpack").join("demo.pack")
}

/// The demo pack's path, building it first if it is missing or unreadable (the synthetic
/// performer of `surfpack-offline`: walk, run, jump, idle).
#[cfg(feature = "demo-builder")]
pub fn ensure_demo_pack() -> anyhow::Result<PathBuf> {
    let path = demo_pack_path();
    if !path.exists() {
        println!("building the demo pack at {} (first run)", path.display());
    }
    let started = std::time::Instant::now();
    let built = surfpack_offline::build::demo::ensure_demo_pack(&path)
        .map_err(|e| anyhow::anyhow!("cannot build the demo pack at {}: {e:#}", path.display()))?;
    if built {
        println!("built {} in {:.1} s", path.display(), started.elapsed().as_secs_f64());
    }
    Ok(path)
}

/// The demo pack's path if it was built before: this lean player (built without the
/// `demo-builder` feature) links no builder to make it.
#[cfg(not(feature = "demo-builder"))]
pub fn ensure_demo_pack() -> anyhow::Result<PathBuf> {
    let path = demo_pack_path();
    anyhow::ensure!(
        path.is_file(),
        "no pack given and no demo pack at {}: this player was built without the demo builder \
         (feature `demo-builder`); pass a pack, or make one with `surfpack demo`",
        path.display()
    );
    Ok(path)
}
