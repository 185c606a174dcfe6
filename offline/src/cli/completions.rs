//! `surfpack completions bash|zsh|fish|elvish|powershell`: the shell completion script, from
//! the same clap definition the command parses with (clap_complete).

use anyhow::Result;
use clap_complete::Shell;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The shell to complete for.
    shell: Shell,
}

pub fn run<C: clap::CommandFactory>(args: Args) -> Result<()> {
    let mut command = C::command();
    let name = command.get_name().to_string();
    clap_complete::generate(args.shell, &mut command, name, &mut std::io::stdout());
    Ok(())
}
