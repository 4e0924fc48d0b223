//! `affcore completions SHELL` and `affcore man`: generated from the
//! command line's own definition by clap's generators, so they never fall
//! behind an option.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use clap_complete::Shell;

/// `affcore completions`' arguments.
#[derive(Args)]
pub struct CompletionsArgs {
    /// The shell: bash, zsh, fish, elvish or powershell.
    pub shell: Shell,
}

/// `affcore man`'s arguments.
#[derive(Args)]
pub struct ManArgs {
    /// Write every page into this folder (affcore.1, affcore-run.1,
    /// affcore-gwr-train.1, ...), instead of printing affcore.1.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// Prints `shell`'s completion script for affcore on standard output.
pub fn completions(args: CompletionsArgs) -> Result<()> {
    let mut command = super::definition();
    let mut script = Vec::new();
    clap_complete::generate(args.shell, &mut command, "affcore", &mut script);
    write_stdout(&script)
}

/// Prints affcore.1, or writes every command's page into `--out`.
pub fn man(args: ManArgs) -> Result<()> {
    let command = super::definition();
    match args.out {
        None => {
            let mut page = Vec::new();
            clap_mangen::Man::new(command).render(&mut page)?;
            write_stdout(&page)
        }
        Some(dir) => {
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("{}: cannot create the folder", dir.display()))?;
            clap_mangen::generate_to(command, &dir)
                .with_context(|| format!("{}: cannot write the manual pages", dir.display()))?;
            let mut pages: Vec<_> = std::fs::read_dir(&dir)?
                .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
                .filter(|n| n.ends_with(".1"))
                .collect();
            pages.sort();
            out!(
                "{}: {} pages ({})",
                dir.display(),
                pages.len(),
                pages.join(", ")
            );
            Ok(())
        }
    }
}

fn write_stdout(bytes: &[u8]) -> Result<()> {
    use std::io::Write as _;
    let mut stdout = std::io::stdout().lock();
    stdout.write_all(bytes)?;
    stdout.flush()?;
    Ok(())
}
