//! `affcore check`: scenarios validated without running them.

use std::path::PathBuf;

use affcore::experiments::load_scenario;
use anyhow::Result;
use clap::Args;

/// `affcore check`'s arguments.
#[derive(Args)]
pub struct CheckArgs {
    /// Scenario files.
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
}

/// Plans each scenario (every field, parameter, data file and experiment
/// section checked) and prints one line each: `ok`, or its error. Every
/// file is checked, whatever the ones before it gave; the command fails,
/// with the worst of their statuses, if any is refused.
pub fn command(args: CheckArgs) -> Result<()> {
    let CheckArgs { scenarios } = args;
    let total = scenarios.len();
    let mut refused = 0;
    let mut status = 0;
    for path in scenarios {
        let checked = load_scenario(&path)
            .map_err(anyhow::Error::from)
            .and_then(|loaded| Ok((loaded.plan(None)?, loaded)));
        match checked {
            Ok((planned, loaded)) => out!(
                "{}: ok (scenario `{}`, {} network(s))",
                path.display(),
                loaded.scenario.name,
                planned.len()
            ),
            Err(e) => {
                refused += 1;
                status = super::exit::worse(status, super::exit::code(&e));
                eprintln!("error: {}", super::exit::message(&e));
            }
        }
    }
    if refused > 0 {
        return Err(super::exit::Reported(
            format!("{refused} of {total} scenario(s) refused (each above)"),
            status,
        )
        .into());
    }
    Ok(())
}
