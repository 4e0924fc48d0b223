//! The command line: one module per command.

use anyhow::Result;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use serde::de::DeserializeOwned;

pub mod check;
pub mod exit;
pub mod generate;
pub mod gwr;
pub mod mccnn;
pub mod merge;
pub mod recover;
pub mod run;
pub mod study;

#[derive(Parser)]
#[command(
    name = "affcore",
    version,
    about = "An ECS engine that gives social robots an affect-driven personality"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario (default: scenarios/paper.toml) and write its outputs.
    Run(run::RunArgs),
    /// Merge the shards of a crowd run into the results one run would give.
    Merge(merge::MergeArgs),
    /// Write an interrupted recording's complete chunks as a complete
    /// recording.
    Recover(recover::RecoverArgs),
    /// Validate scenarios (fields, parameters, data) without running them.
    Check(check::CheckArgs),
    /// The paper's user study with real participants: serve it in a web
    /// browser, withdraw a participant's data.
    #[command(subcommand)]
    Study(study::StudyCommand),
    /// GWR tools.
    #[command(subcommand)]
    Gwr(Box<gwr::GwrCommand>),
    /// The MCCNN: its data, training, evaluation and features.
    #[command(subcommand)]
    Mccnn(mccnn::MccnnCommand),
    /// Print a shell's completion script (bash, zsh, fish, elvish,
    /// powershell).
    Completions(generate::CompletionsArgs),
    /// Write the manual pages (affcore.1 and one a command), or print
    /// affcore.1.
    Man(generate::ManArgs),
}

/// The command line's definition, with every command's options.
pub fn definition() -> clap::Command {
    negative_numbers(Cli::command())
}

/// Every command, with its subcommands, takes a negative number as a
/// value, so that `--epochs -1` reaches the option's own parser (which
/// names the option, the value and its range) instead of being read as an
/// unknown flag.
fn negative_numbers(command: clap::Command) -> clap::Command {
    command
        .allow_negative_numbers(true)
        .mut_subcommands(negative_numbers)
}

/// Parses the command line and runs its command.
pub fn main() -> Result<()> {
    let matches = definition().get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    match cli.command {
        Command::Run(args) => run::command(args),
        Command::Merge(args) => merge::command(args),
        Command::Check(args) => check::command(args),
        Command::Recover(args) => recover::command(args),
        Command::Study(command) => study::command(command),
        Command::Gwr(command) => gwr::command(*command),
        Command::Mccnn(command) => mccnn::command(command),
        Command::Completions(args) => generate::completions(args),
        Command::Man(args) => generate::man(args),
    }
}

/// A whole number of 0 or more; the message says why another is not one.
pub(crate) fn whole<T: std::str::FromStr>(s: &str) -> Result<T, String> {
    let t = s.trim();
    let negative =
        t.len() > 1 && t.starts_with('-') && t[1..].chars().all(|c| c.is_ascii_digit() || c == '.');
    if negative {
        return Err(format!(
            "{t} is negative: a whole number of 0 or more is expected"
        ));
    }
    t.parse::<T>()
        .map_err(|_| "not a whole number of 0 or more (digits only), or too large".to_owned())
}

/// A whole number of 1 or more.
pub(crate) fn at_least_one(s: &str) -> Result<usize, String> {
    match whole::<usize>(s) {
        Ok(0) => Err("must be at least 1".into()),
        other => other,
    }
}

/// A worker-thread count: a whole number of 1 to
/// [`affcore::engine::threads::MAX_THREADS`].
pub(crate) fn thread_count(s: &str) -> Result<usize, String> {
    affcore::engine::threads::check_threads(whole::<usize>(s)?)
}

/// The fewest characters an access token given by hand may have.
pub(crate) const MIN_TOKEN_CHARS: usize = 16;

/// An access token given by hand (`--token`, `--live-token`): at least
/// [`MIN_TOKEN_CHARS`] characters that a URL carries as they are (an empty
/// or short one would let anyone in who guesses it).
pub(crate) fn access_token(s: &str) -> Result<String, String> {
    let url_safe = |c: char| c.is_ascii_alphanumeric() || "-_.~".contains(c);
    if s.chars().count() < MIN_TOKEN_CHARS || !s.chars().all(url_safe) {
        return Err(format!(
            "an access token has at least {MIN_TOKEN_CHARS} characters, each a letter, a \
             digit, `-`, `_`, `.` or `~` (it goes in a URL); leave it out for a fresh one"
        ));
    }
    Ok(s.to_owned())
}

pub(crate) fn parse_kebab<T: DeserializeOwned>(s: &str) -> Result<T, String> {
    serde_json::from_value(serde_json::Value::String(s.to_owned())).map_err(|e| e.to_string())
}
