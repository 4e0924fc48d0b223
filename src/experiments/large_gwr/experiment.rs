//! The large-scale GWR experiment behind the
//! [`Experiment`](crate::engine::experiment::Experiment) interface.

use anyhow::{Context, Result};

use super::{LargeGwrResults, LargeGwrSpec, report_section, run_large_gwr};
use crate::engine::experiment::ExperimentError;

/// The large-scale GWR experiment as one of a scenario's experiments.
pub struct LargeGwr;

impl crate::engine::experiment::Experiment for LargeGwr {
    const SECTION: &'static str = "large-gwr";
    const FOLDER: &'static str = "large-gwr";
    type Spec = LargeGwrSpec;
    type Output = LargeGwrResults;
    type Summary = LargeGwrResults;
    type Findings = ();

    fn check(
        spec: &LargeGwrSpec,
        plan: &crate::engine::experiment::Plan<'_>,
    ) -> Result<(), ExperimentError> {
        spec.params()
            .with_context(|| format!("{}: section `large-gwr`", plan.source.display()))?;
        Ok(())
    }

    fn run(
        spec: &LargeGwrSpec,
        cx: &crate::engine::experiment::Context<'_>,
    ) -> Result<LargeGwrResults, ExperimentError> {
        let backend = cx.options.backend.unwrap_or(spec.backend);
        Ok(
            run_large_gwr(spec, cx.seed, backend, &cx.folder, cx.options.progress)
                .with_context(|| format!("{}: section `large-gwr`", cx.source.display()))?,
        )
    }

    fn summary(output: &LargeGwrResults) -> LargeGwrResults {
        output.clone()
    }

    fn report(output: &LargeGwrResults) -> String {
        report_section(output)
    }
}
