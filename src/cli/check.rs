//! `affcore check`: scenarios validated without running them.

use std::path::PathBuf;

use affcore::experiments::check_scenario;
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
/// section checked) and prints `ok`, or every error it finds in one pass:
/// each invalid field (each left out in turn so that the next shows), then
/// the first refusal of planning what is left. Every file is checked,
/// whatever the ones before it gave; the command fails, with the worst of
/// their statuses, if any is refused.
pub fn command(args: CheckArgs) -> Result<()> {
    let CheckArgs { scenarios } = args;
    let total = scenarios.len();
    let mut refused = 0;
    let mut status = 0;
    for path in scenarios {
        let mut errors: Vec<anyhow::Error> = Vec::new();
        let mut fine = None;
        match check_scenario(&path) {
            Err(e) => errors.push(e.into()),
            Ok(checked) => {
                errors.extend(checked.invalid.into_iter().map(anyhow::Error::from));
                if let Some(loaded) = checked.loaded {
                    match loaded.plan(None) {
                        Ok(planned) if errors.is_empty() => fine = Some((planned.len(), loaded)),
                        Ok(_) => {}
                        Err(e) => errors.push(e.into()),
                    }
                }
            }
        }
        match fine {
            Some((networks, loaded)) => out!(
                "{}: ok (scenario `{}`, {networks} network(s))",
                path.display(),
                loaded.scenario.name,
            ),
            None => {
                refused += 1;
                for e in &errors {
                    status = super::exit::worse(status, super::exit::code(e));
                    eprintln!("error: {}", super::exit::message(e));
                }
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
