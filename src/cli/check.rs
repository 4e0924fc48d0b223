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
/// section checked) and prints one line each.
pub fn command(args: CheckArgs) -> Result<()> {
    let CheckArgs { scenarios } = args;
    for path in scenarios {
        let loaded = load_scenario(&path)?;
        let planned = loaded.plan(None)?;
        out!(
            "{}: ok (scenario `{}`, {} network(s))",
            path.display(),
            loaded.scenario.name,
            planned.len()
        );
    }
    Ok(())
}
