//! `morpho completions SHELL` and `morpho man`: shell completions and a man page generated
//! from the command-line definition itself (clap_complete, clap_mangen), so they never
//! drift from it.

use super::{write_output, CliError};
use std::path::PathBuf;

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum Shell {
    Bash,
    Zsh,
    Fish,
}

/// Print a shell completion script.
///
/// bash: `morpho completions bash > ~/.local/share/bash-completion/completions/morpho`;
/// zsh: into a folder of $fpath as `_morpho`; fish: `~/.config/fish/completions/morpho.fish`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[arg(value_enum)]
    shell: Shell,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let mut cmd = crate::command();
    let shell = match args.shell {
        Shell::Bash => clap_complete::Shell::Bash,
        Shell::Zsh => clap_complete::Shell::Zsh,
        Shell::Fish => clap_complete::Shell::Fish,
    };
    let mut out = Vec::new();
    clap_complete::generate(shell, &mut cmd, "morpho", &mut out);
    write_output(None, &out)
}

/// Print the man page (roff): `morpho man > morpho.1; man ./morpho.1`.
///
/// With --dir, write morpho.1 and one page per subcommand (morpho-render.1, …) there.
#[derive(clap::Args, Debug)]
pub struct ManArgs {
    /// Write morpho.1 and morpho-SUBCOMMAND.1 pages into DIR instead of printing morpho.1
    #[arg(long, value_name = "DIR")]
    dir: Option<PathBuf>,
}

pub fn man(args: ManArgs) -> Result<(), CliError> {
    let cmd = crate::command();
    let page = |c: clap::Command| -> Result<Vec<u8>, CliError> {
        let mut out = Vec::new();
        clap_mangen::Man::new(c)
            .render(&mut out)
            .map_err(|e| CliError::Internal(format!("man page: {e}")))?;
        Ok(out)
    };
    let Some(dir) = &args.dir else {
        return write_output(None, &page(cmd)?);
    };
    for sub in cmd.get_subcommands() {
        let name = format!("morpho-{}", sub.get_name());
        // clap names are static strings; a handful of pages, leaked once per run.
        let sub = sub.clone().name(&*Box::leak(name.clone().into_boxed_str()));
        write_output(Some(&dir.join(format!("{name}.1"))), &page(sub)?)?;
    }
    write_output(Some(&dir.join("morpho.1")), &page(cmd)?)
}
