//! `surfpack build MANIFEST -o OUT.pack`

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use std::cell::RefCell;
use std::path::PathBuf;
use std::time::Instant;
use surfpack_offline::build::{build_manifest, Progress};
use surfpack_offline::manifest::Manifest;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The TOML manifest describing the character and its clips.
    manifest: PathBuf,
    /// Where to write the pack. Written atomically: on any error an existing file stays as it was.
    #[arg(short, long, value_name = "OUT.pack")]
    out: PathBuf,
    /// Print no progress bars.
    #[arg(short, long)]
    quiet: bool,
}

pub fn run(args: Args) -> Result<()> {
    let start = Instant::now();
    let manifest = Manifest::load(&args.manifest)?;
    let bars = Bars {
        quiet: args.quiet,
        current: RefCell::new(None),
    };
    let summary = build_manifest(&manifest, &args.out, &bars)?;
    let r = &summary.report;
    println!("built {} in {:.2} s", args.out.display(), start.elapsed().as_secs_f64());
    println!();
    println!(
        "{:<24} {:>7} {:>7} {:>5} {:>12}",
        "clip", "frames", "fps", "loop", "max error"
    );
    for c in &summary.clips {
        println!(
            "{:<24} {:>7} {:>7.2} {:>5} {:>12.3e}",
            c.name,
            c.frames,
            c.fps,
            if c.looping { "yes" } else { "no" },
            c.max_error
        );
    }
    println!();
    println!("{:<24} {:>12}", "clips", r.clips);
    println!("{:<24} {:>12}", "frames", r.frames);
    println!("{:<24} {:>12}", "vertices", r.vertices);
    println!("{:<24} {:>12}", "triangles", r.triangles);
    if let Some(w) = &summary.weld {
        println!(
            "{:<24} {:>12}",
            "welded from",
            format!("{} vertices", w.vertices_before)
        );
    }
    println!("{:<24} {:>12}", "bytes", r.bytes);
    let worst = summary.clips.iter().map(|c| c.max_error).fold(0.0f32, f32::max);
    println!("{:<24} {:>12.3e}", "largest quant. error", worst);
    Ok(())
}

/// Draws one indicatif bar per build stage (hidden when stderr is not a terminal).
struct Bars {
    quiet: bool,
    current: RefCell<Option<ProgressBar>>,
}

impl Progress for Bars {
    fn stage(&self, label: &str, total: usize) {
        if self.quiet {
            return;
        }
        let bar = ProgressBar::new(total as u64);
        bar.set_style(
            ProgressStyle::with_template("{prefix:>8} [{bar:30}] {pos}/{len} {wide_msg}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        bar.set_prefix(label.to_string());
        *self.current.borrow_mut() = Some(bar);
    }
    fn step(&self, message: &str) {
        if let Some(bar) = self.current.borrow().as_ref() {
            bar.set_message(message.to_string());
            bar.inc(1);
        }
    }
    fn detail(&self, message: &str) {
        if let Some(bar) = self.current.borrow().as_ref() {
            bar.set_message(message.to_string());
        }
    }
    fn finish(&self) {
        if let Some(bar) = self.current.borrow_mut().take() {
            bar.finish();
        }
    }
}
