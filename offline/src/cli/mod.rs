//! The `surfpack` subcommands, one file each. Adding a subcommand: a file with `Args`
//! (clap `Args` derive, doc comments become `--help`) and `run(args) -> Result<()>`, plus one
//! variant in [`Command`] and one arm in [`main`].

mod bars;
mod build;
mod completions;
mod demo;
mod describe;
mod edit;
mod export;
mod inspect;
mod performer;
mod play;
mod verify;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// surfpack: compact animation packs of captured surface motion.
#[derive(Debug, Parser)]
#[command(name = "surfpack", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Build a pack from a TOML manifest, or one-shot from a glTF file (one clip per animation) or a folder of OBJ frames.
    Build(build::Args),
    /// Show a pack's header, sections and clips.
    Inspect(inspect::Args),
    /// Check a pack (header, checksum, archive, semantics); exit 0 when sound.
    Verify(verify::Args),
    /// Write a clip's frames as OBJ files, decoded through the runtime.
    Export(export::Args),
    /// Try `[[edit]]` tables on a pack's clips and write the edited windows as OBJ files.
    Edit(edit::Args),
    /// Run the motion controller on a control script and write every world-space frame.
    Play(play::Args),
    /// Generate the synthetic performer's walk, run, jump and idle and build the demo pack.
    Demo(demo::Args),
    /// Write the synthetic performer as test data for skeleton-driven clips: rest mesh, rig.bvh,
    /// its own captures and its ground truth of MoCap clips, as OBJ frames.
    Performer(performer::Args),
    /// Print a shell completion script: `surfpack completions bash > ~/.local/share/bash-completion/completions/surfpack`.
    Completions(completions::Args),
}

/// Parses the command line, runs the subcommand, and turns an error into one line on stderr and
/// a non-zero exit status.
pub fn main() -> ExitCode {
    // Like other Unix tools, stop quietly when the reader of our output goes away
    // (`surfpack inspect x.pack | head`) instead of panicking on a broken pipe.
    #[cfg(unix)]
    // SAFETY: restoring the default action of one signal, before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Build(args) => build::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Verify(args) => verify::run(args),
        Command::Export(args) => export::run(args),
        Command::Edit(args) => edit::run(args),
        Command::Play(args) => play::run(args),
        Command::Demo(args) => demo::run(args),
        Command::Performer(args) => performer::run(args),
        Command::Completions(args) => completions::run::<Cli>(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // `{:#}` joins the context chain on one line: "outer: inner: cause". (Only a TOML
            // parse error spans lines: it quotes the manifest line and marks the key.)
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
