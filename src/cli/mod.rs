//! The command line: one module per command.

use anyhow::Result;
use clap::{Parser, Subcommand};
use serde::de::DeserializeOwned;

pub mod check;
pub mod gwr;
pub mod mccnn;
pub mod merge;
pub mod recover;
pub mod run;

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
    /// GWR tools.
    #[command(subcommand)]
    Gwr(Box<gwr::GwrCommand>),
    /// The MCCNN: its data, training, evaluation and features.
    #[command(subcommand)]
    Mccnn(mccnn::MccnnCommand),
}

/// Parses the command line and runs its command.
pub fn main() -> Result<()> {
    match Cli::parse().command {
        Command::Run(args) => run::command(args),
        Command::Merge(args) => merge::command(args),
        Command::Check(args) => check::command(args),
        Command::Recover(args) => recover::command(args),
        Command::Gwr(command) => gwr::command(*command),
        Command::Mccnn(command) => mccnn::command(command),
    }
}

pub(crate) fn at_least_one(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(e.to_string()),
    }
}

pub(crate) fn parse_kebab<T: DeserializeOwned>(s: &str) -> Result<T, String> {
    serde_json::from_value(serde_json::Value::String(s.to_owned())).map_err(|e| e.to_string())
}
