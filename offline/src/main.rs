//! The `surfpack` command line: build, inspect, verify and export packs. See `surfpack --help`.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
