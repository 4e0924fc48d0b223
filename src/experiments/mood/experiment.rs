//! The mood experiment behind the [`Experiment`] interface: its check, and
//! its replications run side by side.

use std::sync::Arc;

use affcore_components::perception::FeatureSpace;
use affcore_components::synth::derive_seed;
use anyhow::{Context as _, Result};
use rayon::prelude::*;

use super::findings::MoodFindings;
use super::{
    MoodExperimentSpec, MoodResults, MoodRun, Replications, report_section, results_of,
    run_sessions, write_outputs,
};
use crate::engine::experiment::{Context, Experiment, ExperimentError, Plan, RobotUse};
use crate::engine::scenario::StimulusSource;
use crate::learning::mccnn::perception::MediaPerception;

/// The mood experiment as one of a scenario's experiments.
pub struct Mood;

impl Experiment for Mood {
    const SECTION: &'static str = "mood-experiment";
    const ROBOT: RobotUse = RobotUse::FeaturesOrMedia;
    const FOLDER: &'static str = "mood";
    const VARIES: bool = true;
    type Spec = MoodExperimentSpec;
    type Output = MoodResults;
    type Summary = MoodResults;
    type Findings = MoodFindings;

    fn check(spec: &MoodExperimentSpec, plan: &Plan<'_>) -> Result<(), ExperimentError> {
        let source = plan.source.display();
        spec.validate()
            .with_context(|| format!("{source}: section `mood-experiment`"))?;
        if spec.source == StimulusSource::Media
            && plan.spec::<crate::experiments::media::Media>().is_none()
        {
            return Err(anyhow::anyhow!(
                "{source}: field `mood-experiment.source` = \"media\": the scenario has no \
                 `[media]` section"
            )
            .into());
        }
        Ok(())
    }

    /// Runs the replications side by side (replication 0 is the main run;
    /// each other one draws its own clips, in a World of its own) and writes
    /// the main run's outputs with the replications' tally.
    fn run(spec: &MoodExperimentSpec, cx: &Context<'_>) -> Result<MoodResults, ExperimentError> {
        let run = || -> Result<MoodResults> {
            let networks = super::robot_networks(cx, Self::SECTION)?;
            let space = Arc::new(FeatureSpace::new(derive_seed(cx.seed, "feature-space")));
            let media = cx.provided::<MediaPerception>();
            let bar = crate::engine::progress::bar(cx.options.progress, "replications");
            bar.set_length(spec.replications as u64);
            let runs: Vec<Result<(MoodRun, MoodResults)>> = (0..spec.replications)
                .into_par_iter()
                .map(|r| {
                    let name = match r {
                        0 => "mood-experiment".to_owned(),
                        r => format!("mood-experiment/replication-{r}"),
                    };
                    let seed = derive_seed(cx.seed, &name);
                    let run = run_sessions(spec, &networks, &space, media, seed, |_, _| {})
                        .map_err(ExperimentError::into_anyhow)?;
                    let results = results_of(spec, &run)?;
                    bar.inc(1);
                    Ok((run, results))
                })
                .collect();
            bar.finish_and_clear();
            let mut runs = runs.into_iter().collect::<Result<Vec<_>>>()?;
            let all: Vec<MoodResults> = runs.iter().map(|(_, r)| r.clone()).collect();
            let (run, mut results) = runs.swap_remove(0);
            if spec.replications > 1 {
                results.replications = Some(Replications::tally(&all));
            }
            write_outputs(&cx.folder, spec, &run, &results, &networks)?;
            Ok(results)
        };
        Ok(run().context("the mood experiment")?)
    }

    fn summary(output: &MoodResults) -> MoodResults {
        output.clone()
    }

    fn report(output: &MoodResults) -> String {
        report_section(output)
    }

    fn findings(output: &MoodResults) -> Option<MoodFindings> {
        Some(MoodFindings::of(output))
    }

    fn headline(summary: &MoodResults) -> Option<String> {
        let holding = summary.findings.iter().filter(|f| f.holds).count();
        Some(format!(
            "{holding} of the paper's {} findings hold; {} of its 16 significance cells \
             (8 conditions, arousal and valence) as the paper's",
            summary.findings.len(),
            summary.pattern_matches
        ))
    }
}
