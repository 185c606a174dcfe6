//! `surfpack-player [PACK]`: plays a pack in a window, or renders it headless to PNG frames.
#![forbid(unsafe_code)]

use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;
use surfpack_player::headless::{self, Control, HeadlessOptions};
use surfpack_player::kiosk::ScriptMode;
use surfpack_player::record::Recording;
use surfpack_player::script::Script;
use surfpack_player::{demo, window};
use surfpack_runtime::MappedPack;

/// Plays a surfpack pack: software-rendered in a window, or headless to PNG frames.
#[derive(Parser, Debug)]
#[command(name = "surfpack-player", version)]
struct Args {
    /// The pack to play (default: the demo pack, built on first run).
    pack: Option<PathBuf>,
    /// Render PNG frames instead of opening a window.
    #[arg(long)]
    headless: bool,
    /// Frames to render headless (default 60, or the length of a replayed recording).
    #[arg(long)]
    frames: Option<usize>,
    /// Folder for headless frames (default: a folder in the system temp dir).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "960x540", value_parser = parse_size)]
    size: (usize, usize),
    /// Headless frame rate (clock step per frame).
    #[arg(long, default_value_t = 30.0)]
    fps: f32,
    /// Timed control events, one per line, in the dialect `surfpack play` reads too
    /// (`0 play locomotion`, `1.5 key Up`, `2.0 goto jump`, `3 param speed 2.5`, `9 end`).
    #[arg(long, conflicts_with = "replay")]
    script: Option<PathBuf>,
    /// Start the script again after its end (its `end` line, else its last event).
    #[arg(long = "loop", requires = "script")]
    looping: bool,
    /// Attract mode: keyboard or mouse input takes over from the script; after SECONDS without
    /// input the script starts again (and loops).
    #[arg(long, value_name = "SECONDS", requires = "script")]
    attract: Option<f64>,
    /// Open a borderless window on top at --size (give it the screen's size, e.g. 1920x1080).
    #[arg(long)]
    fullscreen: bool,
    /// Start with the HUD hidden (the `i` key shows it).
    #[arg(long)]
    no_hud: bool,
    /// Re-open the pack when it is rebuilt; a bad new pack keeps the old one playing and the
    /// HUD and stderr say why.
    #[arg(long)]
    watch: bool,
    /// Anti-aliased edges: FACTOR x FACTOR samples per pixel (1 = off; the raster costs about
    /// FACTOR^2 times as much).
    #[arg(long, value_name = "FACTOR", default_value_t = 2, value_parser = clap::value_parser!(u8).range(1..=4))]
    aa: u8,
    /// Record every frame's inputs and time step to this file.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Replay a recording made with --record.
    #[arg(long)]
    replay: Option<PathBuf>,
    /// Close the window after this many presented frames and print how many were presented
    /// (smoke tests).
    #[arg(long)]
    smoke_frames: Option<u64>,
    /// Save the window's last frame as PNG when it closes.
    #[arg(long)]
    screenshot: Option<PathBuf>,
}

fn parse_size(s: &str) -> Result<(usize, usize), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{s}' is not WIDTHxHEIGHT, e.g. 640x480"))?;
    let parse = |v: &str| v.trim().parse::<usize>().ok().filter(|&v| (1..=8192).contains(&v));
    match (parse(w), parse(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(format!("'{s}': width and height must be whole numbers from 1 to 8192")),
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("surfpack-player: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: Args) -> anyhow::Result<()> {
    let pack_path = match &args.pack {
        Some(p) => p.clone(),
        None => demo::ensure_demo_pack()?,
    };
    let script = match &args.script {
        Some(path) => {
            let s = Script::load(path)?;
            let mapped = MappedPack::open(&pack_path)?;
            s.check(&mapped.pack())
                .map_err(|e| anyhow::anyhow!("{}:{}: {}", path.display(), e.line, e.message))?;
            Some(s)
        }
        None => None,
    };
    let replay = args.replay.as_deref().map(Recording::load).transpose()?;
    let control = match (&script, &replay) {
        (Some(s), _) => Control::Script(s),
        (_, Some(r)) => Control::Replay(r),
        _ => Control::None,
    };
    let script_mode = ScriptMode {
        looping: args.looping,
        attract_after: args.attract,
    };
    let hud = !args.no_hud;
    let prepare = move |app: &mut surfpack_player::App<'_>| app.view.hud = hud;
    let mut recording = args.record.as_ref().map(|_| Recording::default());
    let (width, height) = args.size;
    let frames = args
        .frames
        .or(replay.as_ref().map(|r| r.frames.len()).filter(|&n| n > 0))
        .unwrap_or(60);
    let headless_options = |out: PathBuf| HeadlessOptions {
        frames,
        out_dir: out,
        width,
        height,
        fps: args.fps,
        antialias: args.aa as usize,
        script_mode,
    };
    let default_out = || std::env::temp_dir().join("surfpack-player-frames");
    let headless = |options: &HeadlessOptions, recording: Option<&mut Recording>| {
        headless::play(&pack_path, args.watch, options, control, recording, None, &prepare)
            .map(|report| print_headless(options, &report))
    };

    if args.headless {
        headless(
            &headless_options(args.out.clone().unwrap_or_else(default_out)),
            recording.as_mut(),
        )?;
    } else {
        let style = window::WindowStyle {
            fullscreen: args.fullscreen,
        };
        match window::open("surfpack player", width, height, style) {
            Ok(mut win) => {
                let run_options = window::RunOptions {
                    max_frames: args.smoke_frames,
                    screenshot: args.screenshot.clone(),
                    antialias: args.aa as usize,
                    script_mode,
                };
                let report = window::play(
                    &pack_path,
                    args.watch,
                    &mut win,
                    control,
                    &run_options,
                    recording.as_mut(),
                    &prepare,
                )?;
                if args.smoke_frames.is_some() {
                    println!("window opened, presented {} frames", report.presented);
                }
            }
            Err(reason) => {
                let options = headless_options(args.out.clone().unwrap_or_else(default_out));
                println!(
                    "no display available ({reason}); rendering {} frames headless instead",
                    options.frames
                );
                headless(&options, recording.as_mut())?;
            }
        }
    }
    if let (Some(path), Some(r)) = (&args.record, &recording) {
        r.save(path)?;
        println!("recorded {} frames to {}", r.frames.len(), path.display());
    }
    Ok(())
}

fn print_headless(options: &HeadlessOptions, report: &headless::HeadlessReport) {
    for r in &report.reloads {
        match &r.outcome {
            Ok(name) => println!("frame {}: switched to the rebuilt pack '{name}'", r.frame),
            Err(why) => println!("frame {}: new pack refused, kept the old one: {why}", r.frame),
        }
    }
    println!(
        "wrote {} frames ({}x{}) to {} (contact sheet: {})",
        report.frames.len(),
        options.width,
        options.height,
        options.out_dir.display(),
        report.contact_sheet.display()
    );
}
