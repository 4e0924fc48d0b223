//! The media perception behind the
//! [`Experiment`](crate::engine::experiment::Experiment) interface: it runs
//! before the networks are trained, because networks on `media` data
//! learn its features.

use anyhow::{Context, Result};

use crate::engine::experiment::{
    Context as ExperimentContext, Experiment, ExperimentError, Plan, Provided, Stage,
};

use super::{MediaPerception, MediaResults, MediaSpec, prepare, report_section};

/// The media perception as an experiment: it runs before the networks are
/// trained, because networks on `media` data learn its features.
pub struct Media;

impl Experiment for Media {
    const SECTION: &'static str = "media";
    const FOLDER: &'static str = "media";
    const STAGE: Stage = Stage::BeforeNetworks;
    const IN_SHARD: bool = true;
    type Spec = MediaSpec;
    type Output = MediaPerception;
    type Summary = MediaResults;
    type Findings = ();

    fn check(spec: &MediaSpec, plan: &Plan<'_>) -> Result<(), ExperimentError> {
        spec.validate(plan.dir)
            .with_context(|| format!("{}: section `media`", plan.source.display()))?;
        Ok(())
    }

    fn run(
        spec: &MediaSpec,
        cx: &ExperimentContext<'_>,
    ) -> Result<MediaPerception, ExperimentError> {
        let perception = prepare(spec, cx.dir, &cx.folder, cx.options.progress, &|p| {
            cx.outputs.shown(p)
        })
        .with_context(|| format!("{}: section `media`", cx.source.display()))?;
        Ok(perception)
    }

    fn summary(output: &MediaPerception) -> MediaResults {
        output.results.clone()
    }

    fn report(output: &MediaPerception) -> String {
        report_section(&output.results)
    }

    fn provide(output: MediaPerception, provided: &mut Provided) {
        provided.insert(output);
    }
}
