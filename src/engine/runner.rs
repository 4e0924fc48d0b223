//! The scenario runner: builds the World and schedule for a scenario, runs
//! it, and writes its outputs.
//!
//! Outputs go to `--out` or `runs/<scenario name>/`: one `<network>.gwr.json`
//! per trained network, `summary.json` with every figure, and `report.md`.
//! Nothing in them depends on the thread count, so two runs with the same
//! scenario and seed produce identical files.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use affcore_components::Real;
use affcore_components::clips::generate_clips;
use affcore_components::gwr::{Network, ParamBase, Samples};
use affcore_components::perception::{
    FEATURE_DIM, FeatureSpace, PerceptionModel, Readout, labelled_features, perceive_clip,
};
use affcore_components::synth::derive_seed;
use anyhow::{Context, Result};
use serde::Serialize;

use crate::engine::scenario::{
    LoadedScenario, PerceivedPlan, PlannedData, PlannedNetwork, Precision, ReadoutPlan,
};
use crate::engine::training::{TrainJob, Trained, train_in_world};
use crate::experiments::crowd::{
    CrowdResults, CrowdSpec, Shard, ShardFile, crowd_results, report_section as crowd_report,
    run_crowd, write_outputs as write_crowd_outputs, write_shard,
};
use crate::experiments::media::{MediaPerception, MediaResults, StimulusSource};
use crate::experiments::mood::{
    ExperimentNetworks, MoodExperimentSpec, MoodResults, MoodRun, Replications, report_section,
    results_of, run_sessions, write_outputs,
};
use crate::experiments::pretrain::{
    Evaluation, PretrainResults, PretrainSpec, Replication, assess, evaluate_baseline, pretrain,
    replicate, report_section as pretrain_report, start_states,
    write_outputs as write_pretrain_outputs,
};
use crate::experiments::study::report::{
    StudyReplication, paper_directions, write_outputs as study_outputs,
};
use crate::experiments::study::{
    StudyIo, StudySpec, report_section as study_report, results_of as study_results, run_study,
};
use crate::io::netfile;
use crate::io::nico::CommandSink;
use crate::io::output::write_atomic;
use crate::io::recording::{Recorder, RunInfo};
use crate::learning::sessions::{LoadedPolicy, SessionSettings, run_negotiations};
use rayon::prelude::*;

/// How to run a scenario.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Output folder (default `runs/<name>/`).
    pub out: Option<PathBuf>,
    /// Seed replacing the scenario's.
    pub seed: Option<u64>,
    /// Show a progress bar on a terminal.
    pub progress: bool,
    /// Record the study's sessions to this MCAP file (instead of, or
    /// without, the scenario's `[recording]`).
    pub record: Option<PathBuf>,
    /// Play only this part of the crowd's sessions (and nothing but the
    /// networks and pre-training that the crowd needs).
    pub shard: Option<Shard>,
    /// The batched search's back-end for the large-scale GWR experiment
    /// (replacing the scenario's `backend`).
    pub backend: Option<crate::backends::bmu::BackendChoice>,
}

/// The figures of one trained network, as `summary.json` stores them.
#[derive(Clone, Debug, Serialize)]
pub struct NetworkSummary {
    /// Name.
    pub name: String,
    /// Base preset or model.
    pub base: ParamBase,
    /// K.
    pub contexts: usize,
    /// Epochs run.
    pub epochs: usize,
    /// Samples per epoch.
    pub samples: usize,
    /// Neurons after training.
    pub neurons: usize,
    /// Edges after training.
    pub edges: usize,
    /// Mean BMU distance over the last epoch.
    pub qe_train: f64,
    /// Mean distance of each sample to its nearest weight after training.
    pub qe: f64,
    /// Neurons after each epoch.
    pub neurons_per_epoch: Vec<usize>,
    /// The saved network, relative to the output folder.
    pub file: String,
    /// The readout that labels the neurons, for networks on synthetic features.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub readout: Option<ReadoutSummary>,
    /// Prototype arousal, for networks on perceived clips.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub prototype_arousal: Option<ArousalSummary>,
}

/// How the arousal of a network's prototypes (weight row 0) is spread.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ArousalSummary {
    /// Lowest prototype arousal.
    pub min: f64,
    /// Highest prototype arousal.
    pub max: f64,
    /// Share of prototypes with arousal above 0.3 (the paper's excitatory core).
    pub above_0_3: f64,
    /// Share of prototypes with arousal below 0.05 (the paper's inhibitory core).
    pub below_0_05: f64,
}

/// A fitted readout and its held-out quality.
#[derive(Clone, Debug, Serialize)]
pub struct ReadoutSummary {
    /// Concordance of predicted and true arousal on people not seen in fitting.
    pub ccc_arousal: f64,
    /// The same for valence.
    pub ccc_valence: f64,
    /// The saved readout, relative to the output folder.
    pub file: String,
}

/// A readout file: the 2 x dim weights and the biases.
#[derive(Serialize)]
struct ReadoutFile<'a> {
    format: &'static str,
    dim: usize,
    weights: &'a [f64],
    bias: [f64; 2],
    ccc_arousal: f64,
    ccc_valence: f64,
}

/// Fits the readout of a synthetic-feature network, labels its neurons with
/// it, and saves it.
fn label_with_readout<F: Real>(
    network: &mut Network<F>,
    plan: &ReadoutPlan,
    samples: usize,
    out: &Path,
    name: &str,
) -> Result<(ReadoutSummary, Readout)> {
    let space = FeatureSpace::new(plan.space_seed);
    let fit_n = samples.clamp(4000, 8000);
    let (x, y) = labelled_features(&space, plan.persons, plan.persons, fit_n, plan.seed);
    let readout = Readout::fit(&x, FEATURE_DIM, &y, 1e-3)?;
    let (tx, ty) = labelled_features(&space, 2 * plan.persons, 8, 2000, plan.seed ^ 1);
    let ccc = readout.concordance(&tx, &ty)?;
    save_readout(network, readout, ccc, out, name)
}

/// Labels the neurons of `network` with `readout` and saves the readout
/// with its held-out concordance `[ccc_arousal, ccc_valence]`.
fn save_readout<F: Real>(
    network: &mut Network<F>,
    readout: Readout,
    [ccc_arousal, ccc_valence]: [f64; 2],
    out: &Path,
    name: &str,
) -> Result<(ReadoutSummary, Readout)> {
    readout.label(network);
    let file = format!("{name}.readout.json");
    let json = serde_json::to_vec(&ReadoutFile {
        format: "affcore-readout",
        dim: readout.dim(),
        weights: &readout.weights,
        bias: readout.bias,
        ccc_arousal,
        ccc_valence,
    })?;
    let path = out.join(&file);
    write_atomic(&path, &json).with_context(|| format!("{}: cannot write", path.display()))?;
    Ok((
        ReadoutSummary {
            ccc_arousal,
            ccc_valence,
            file,
        },
        readout,
    ))
}

/// What a run produced.
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// The seed used.
    pub seed: u64,
    /// "f32" or "f64".
    pub precision: &'static str,
    /// One entry per network, in scenario order.
    pub networks: Vec<NetworkSummary>,
    /// The mood-under-cores experiment, if the scenario has one (also in
    /// `results.json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mood_experiment: Option<MoodResults>,
    /// The pre-trained policy's figures, if the scenario has a `[pretrain]`
    /// section (the curve is in its `results.json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pretrain: Option<PretrainSummary>,
    /// The user study's figures per condition, if the scenario has a
    /// `[study]` section (every negotiation is in its `results.json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub study: Option<StudySummary>,
    /// The crowd's figures (every session is in its `sessions.csv`), or,
    /// for a shard, where its records went.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crowd: Option<CrowdSummary>,
    /// The large-scale GWR experiment's results (also its `results.json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub large_gwr: Option<crate::experiments::large_gwr::LargeGwrResults>,
    /// Its section of the report.
    #[serde(skip)]
    pub large_gwr_report: Option<String>,
    /// The MCCNN's figures, if the scenario has a `[media]` section (also
    /// `media/mccnn.json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub media: Option<MediaResults>,
    /// The findings under each `[[variant]]` (also `sensitivity.json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensitivity: Option<Sensitivity>,
}

/// The crowd as `summary.json` stores it.
#[derive(Clone, Debug, Serialize)]
pub struct CrowdSummary {
    /// The figures of the whole crowd (absent for a shard).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub results: Option<CrowdResults>,
    /// The shard this run played, if it was one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
    /// The report section.
    #[serde(skip)]
    pub report: String,
}

/// The user study's figures as `summary.json` stores them.
#[derive(Clone, Debug, Serialize)]
pub struct StudySummary {
    /// Participants.
    pub participants: usize,
    /// The paper's table's figures per condition.
    pub conditions: crate::experiments::study::report::Conditions,
    /// Hedges' g between the conditions.
    pub hedges_g: crate::experiments::study::report::EffectSizes,
    /// NICO commands made.
    pub nico: crate::experiments::study::NicoCounts,
    /// The recording, if the run made one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recording: Option<crate::io::recording::RecordingSummary>,
    /// The report section.
    #[serde(skip)]
    pub report: String,
    /// Its findings and its replications', for a sensitivity table.
    #[serde(skip)]
    pub findings: crate::experiments::sensitivity::StudyFindings,
}

/// The pre-trained policy's figures as `summary.json` stores them.
#[derive(Clone, Debug, Serialize)]
pub struct PretrainSummary {
    /// The trained policy without noise.
    #[serde(rename = "final")]
    pub final_: Evaluation,
    /// The fixed-increment baseline on the same episodes.
    pub baseline: Evaluation,
    /// The report section.
    #[serde(skip)]
    pub report: String,
    /// The saved policy.
    #[serde(skip)]
    pub policy_file: PathBuf,
    /// Its findings and its replications', for a sensitivity table.
    #[serde(skip)]
    pub findings: Option<crate::experiments::sensitivity::PretrainFindings>,
}

/// Runs a scenario and writes its outputs; returns the summary and the
/// output folder.
pub fn run(loaded: &LoadedScenario, options: &RunOptions) -> Result<(RunSummary, PathBuf)> {
    let planned = loaded.plan(options.seed)?;
    let out = options
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(&loaded.scenario.name));
    std::fs::create_dir_all(&out)
        .with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    let seed = options.seed.unwrap_or(loaded.scenario.seed);
    if options.shard.is_some() && loaded.scenario.crowd.is_none() {
        anyhow::bail!(
            "{}: --shard: the scenario has no `[crowd]` to split",
            loaded.source.display()
        );
    }
    if options.record.is_some() && loaded.scenario.study.is_none() {
        anyhow::bail!(
            "{}: --record: the scenario has no `[study]` whose sessions it would record",
            loaded.source.display()
        );
    }
    let summary = match loaded.scenario.precision {
        Precision::F32 => run_typed::<f32>(loaded, &planned, seed, &out, options)?,
        Precision::F64 => run_typed::<f64>(loaded, &planned, seed, &out, options)?,
    };
    let json = serde_json::to_vec_pretty(&summary)?;
    let summary_path = out.join("summary.json");
    write_atomic(&summary_path, &json)
        .with_context(|| format!("{}: cannot write", summary_path.display()))?;
    let report_path = out.join("report.md");
    write_atomic(&report_path, report(loaded, &summary).as_bytes())
        .with_context(|| format!("{}: cannot write", report_path.display()))?;
    Ok((summary, out))
}

fn job<F: Real>(p: &PlannedNetwork, data: &Samples<f64>) -> TrainJob<F> {
    TrainJob {
        name: p.name.clone(),
        params: p.params,
        label_dim: 0,
        data: Arc::new(data.convert()),
        config: p.config,
    }
}

/// The 2-d samples of perceived clips: the winner labels of every chunk.
fn perceived_samples<F: Real>(plan: &PerceivedPlan, through: &Network<F>) -> Result<Samples<f64>> {
    let spec = &plan.spec;
    let space = Arc::new(FeatureSpace::new(plan.space_seed));
    // People 10,000 and up: nobody whose features trained or fitted anything.
    let clips = generate_clips(spec.clips, spec.arousal, spec.chunks, 10_000, plan.seed);
    let mut values = Vec::with_capacity(spec.clips * spec.chunks * spec.winners * 2);
    for (i, clip) in clips.iter().enumerate() {
        let seed = affcore_components::synth::derive_seed(plan.seed, &format!("clip-{i}"));
        for av in perceive_clip(&space, clip, through, spec.winners, seed) {
            values.extend(av);
        }
    }
    Ok(Samples::new(2, values)?)
}

/// The 2-d samples of recorded clips of the band (the `[media]` clips of
/// the train and validation splits) perceived through `through`: the
/// winner labels of every chunk.
fn perceived_media_samples<F: Real>(
    plan: &PerceivedPlan,
    media: &MediaPerception,
    through: &Network<F>,
) -> Result<Samples<f64>> {
    use crate::learning::mccnn::Split;
    use affcore_components::perception::{RecordedSource, perceive_source};
    let spec = &plan.spec;
    let clips = media.pick(
        &[Split::Train, Split::Validation],
        spec.arousal,
        spec.clips,
        plan.seed,
    );
    if clips.is_empty() {
        anyhow::bail!(
            "no media clip of the train and validation splits has an arousal in the band {:?}",
            spec.arousal
        );
    }
    let mut values = Vec::new();
    for clip in clips {
        let mut source = RecordedSource::new(clip.features.clone(), plan.seed, 0.0);
        for av in perceive_source(&mut source, through, spec.winners) {
            values.extend(av);
        }
    }
    Ok(Samples::new(2, values)?)
}

fn run_typed<F: Real>(
    loaded: &LoadedScenario,
    planned: &[PlannedNetwork],
    seed: u64,
    out: &Path,
    options: &RunOptions,
) -> Result<RunSummary> {
    let progress = options.progress;
    // Media first: the networks on MCCNN features need them.
    let media = match &loaded.scenario.media {
        Some(spec) => Some(
            crate::experiments::media::prepare(spec, &loaded.dir, out, progress)
                .with_context(|| format!("{}: section `media`", loaded.source.display()))?,
        ),
        None => None,
    };
    let media_ref = || {
        media
            .as_ref()
            .context("the scenario has no `[media]` section")
    };
    // Wave 1: networks with data of their own; wave 2: networks that learn
    // what a wave-1 network perceives.
    let mut done: Vec<Option<TrainedEntry<F>>> = (0..planned.len()).map(|_| None).collect();
    for wave in 0..2 {
        let mut indices = Vec::new();
        let mut jobs = Vec::new();
        for (i, p) in planned.iter().enumerate() {
            match (&p.data, wave) {
                (PlannedData::Samples(data), 0) => jobs.push(job::<F>(p, data)),
                (PlannedData::Media(split), 0) => {
                    let data = media_ref()?.samples(*split)?;
                    if data.len() < 2 {
                        anyhow::bail!(
                            "network `{}`: the {split:?} split of the media holds {} chunks; \
                             a map needs at least 2",
                            p.name,
                            data.len()
                        );
                    }
                    jobs.push(job::<F>(p, &data));
                }
                (PlannedData::Perceived(plan), 1) => {
                    let through = done
                        .iter()
                        .flatten()
                        .find(|(t, _)| t.name == plan.through)
                        .map(|(t, _)| &t.network)
                        .with_context(|| format!("network `{}` is not trained", plan.through))?;
                    let data = match plan.spec.source {
                        StimulusSource::Generated => perceived_samples(plan, through),
                        StimulusSource::Media => {
                            perceived_media_samples(plan, media_ref()?, through)
                        }
                    }
                    .with_context(|| format!("network `{}`: perceiving clips", p.name))?;
                    jobs.push(job::<F>(p, &data));
                }
                _ => continue,
            }
            indices.push(i);
        }
        if jobs.is_empty() {
            continue;
        }
        let bar = crate::engine::progress::bar(progress, "samples");
        let trained = train_in_world(jobs, |done, total| {
            bar.set_length(total);
            bar.set_position(done);
        })?;
        bar.finish_and_clear();
        for (i, mut t) in indices.into_iter().zip(trained) {
            let p = &planned[i];
            let readout = match (&p.readout, &p.data) {
                (Some(plan), _) => Some(
                    label_with_readout(&mut t.network, plan, t.samples, out, &t.name)
                        .with_context(|| format!("network `{}`: fitting its readout", t.name))?,
                ),
                (None, PlannedData::Media(_)) => {
                    let m = media_ref()?;
                    let test = &m.results.test[0];
                    Some(save_readout(
                        &mut t.network,
                        m.readout.clone(),
                        [test.ccc_arousal, test.ccc_valence],
                        out,
                        &t.name,
                    )?)
                }
                (None, _) => None,
            };
            done[i] = Some((t, readout));
        }
    }
    let done_ref = (planned, &done[..], media.as_ref());
    let main = experiments::<F>(loaded, done_ref, seed, out, options, None)?;
    // The readings of the open choices, on the same networks (a shard of a
    // crowd plays none of them).
    let variants = if options.shard.is_some() {
        Vec::new()
    } else {
        crate::experiments::sensitivity::variants(loaded)?
    };
    let sensitivity = if variants.is_empty() {
        None
    } else {
        Some(sensitivity::<F>(
            &variants, &main, done_ref, seed, out, options,
        )?)
    };
    let Experiments {
        mood: mood_experiment,
        pretrain,
        study,
        crowd,
    } = main;
    let large = match &loaded.scenario.large_gwr {
        Some(spec) if options.shard.is_none() => {
            let backend = options.backend.unwrap_or(spec.backend);
            Some(
                crate::experiments::large_gwr::run_large_gwr(
                    spec,
                    seed,
                    backend,
                    &out.join(loaded.experiment_folder("large-gwr")),
                    options.progress,
                )
                .with_context(|| format!("{}: section `large-gwr`", loaded.source.display()))?,
            )
        }
        _ => None,
    };
    let (large_gwr, large_gwr_report) = match large {
        Some((results, report)) => (Some(results), Some(report)),
        None => (None, None),
    };
    let mut networks = Vec::with_capacity(planned.len());
    for (p, entry) in planned.iter().zip(done) {
        let (t, readout) =
            entry.with_context(|| format!("network `{}` was not trained", p.name))?;
        let readout = readout.map(|(summary, _)| summary);
        let file = format!("{}.gwr.json", t.name);
        netfile::save(&t.network, &out.join(&file))?;
        let prototype_arousal = match p.data {
            PlannedData::Perceived(_) => Some(arousal_range(&t.network)),
            PlannedData::Samples(_) | PlannedData::Media(_) => None,
        };
        networks.push(NetworkSummary {
            readout,
            prototype_arousal,
            ..summarise(&t, p, file)
        });
    }
    Ok(RunSummary {
        scenario: loaded.scenario.name.clone(),
        seed,
        precision: F::NAME,
        networks,
        mood_experiment,
        pretrain,
        study,
        crowd,
        large_gwr,
        large_gwr_report,
        media: media.map(|m| m.results),
        sensitivity,
    })
}

/// The experiments of one run: the scenario's own, or a variant's.
struct Experiments {
    mood: Option<MoodResults>,
    pretrain: Option<PretrainSummary>,
    study: Option<StudySummary>,
    crowd: Option<CrowdSummary>,
}

/// The trained networks and the media an experiment reads.
type Inputs<'a, F> = (
    &'a [PlannedNetwork],
    &'a Done<F>,
    Option<&'a MediaPerception>,
);

/// Runs the scenario's experiments (mood, pre-training, study, crowd) on
/// the trained networks; for a variant (with the default run's policy
/// file), only those its changes reach.
fn experiments<F: Real>(
    loaded: &LoadedScenario,
    (planned, done, media): Inputs<'_, F>,
    seed: u64,
    out: &Path,
    options: &RunOptions,
    variant: Option<(&crate::experiments::sensitivity::Variant, &Path)>,
) -> Result<Experiments> {
    let progress = options.progress;
    let runs = |section: &str| variant.is_none_or(|(v, _)| v.reruns(section));
    // With several experiments in one scenario each writes into a folder
    // of its own, so that their files keep their names.
    let folder = |name: &str| out.join(loaded.experiment_folder(name));
    let sharded = options.shard.is_some_and(|s| s.count > 1);
    let mood = match &loaded.scenario.mood_experiment {
        Some(spec) if !sharded && runs("mood-experiment") => Some(
            mood_experiment::<F>(
                spec,
                (planned, done),
                media,
                seed,
                &folder("mood"),
                progress,
            )
            .context("the mood experiment")?,
        ),
        _ => None,
    };
    let pretrain = match &loaded.scenario.pretrain {
        Some(spec) if runs("pretrain") => Some(
            pretrain_policy::<F>(spec, planned, done, seed, &folder("pretrain"), progress)
                .context("pre-training the negotiation policy")?,
        ),
        _ => None,
    };
    let policy_of = |named: &Option<PathBuf>, what: &str| -> Result<PathBuf> {
        match (named, &pretrain, variant) {
            (Some(file), _, _) => Ok(loaded.dir.join(file)),
            (None, Some(p), _) => Ok(p.policy_file.clone()),
            (None, None, Some((_, default))) => Ok(default.to_owned()),
            (None, None, None) => anyhow::bail!("the {what} has no policy to play"),
        }
    };
    let study = match &loaded.scenario.study {
        Some(spec) if !sharded && runs("study") => Some(
            user_study::<F>(
                loaded,
                (spec, planned, done),
                seed,
                &policy_of(&spec.policy, "study")?,
                &folder("study"),
                options,
            )
            .context("the user study")?,
        ),
        _ => None,
    };
    let crowd = match &loaded.scenario.crowd {
        Some(spec) if runs("crowd") => Some(
            crowd_run::<F>(
                loaded,
                (spec, planned, done),
                seed,
                &policy_of(&spec.policy, "crowd")?,
                &folder("crowd"),
                options,
            )
            .context("the crowd")?,
        ),
        _ => None,
    };
    Ok(Experiments {
        mood,
        pretrain,
        study,
        crowd,
    })
}

/// The findings of one run's experiments, each taken from `default` where
/// the run did not play it again.
fn findings_of(
    name: &str,
    choice: &str,
    run: &Experiments,
    default: Option<&crate::experiments::sensitivity::Findings>,
) -> crate::experiments::sensitivity::Findings {
    use crate::experiments::sensitivity::{CrowdFindings, Findings, MoodFindings};
    let mood = run.mood.as_ref().map(MoodFindings::of);
    let pretrain = run.pretrain.as_ref().map(|p| p.findings.clone());
    let study = run.study.as_ref().map(|s| s.findings.clone());
    let crowd = run
        .crowd
        .as_ref()
        .map(|c| c.results.as_ref().and_then(CrowdFindings::of));
    let reran = [
        ("mood-experiment", mood.is_some()),
        ("pretrain", pretrain.is_some()),
        ("study", study.is_some()),
        ("crowd", crowd.is_some()),
    ]
    .into_iter()
    .filter(|&(_, ran)| ran && default.is_some())
    .map(|(name, _)| name.to_owned())
    .collect();
    let mood = mood.or_else(|| default.and_then(|d| d.mood.clone()));
    let pretrain = pretrain.unwrap_or_else(|| default.and_then(|d| d.pretrain.clone()));
    let study = study.or_else(|| default.and_then(|d| d.study.clone()));
    let crowd = crowd.unwrap_or_else(|| default.and_then(|d| d.crowd.clone()));
    Findings {
        variant: name.to_owned(),
        choice: choice.to_owned(),
        set: Vec::new(),
        description: String::new(),
        reran,
        mood,
        pretrain,
        study,
        crowd,
    }
}

/// Runs every variant on the same networks, beside the default run
/// (`main`), and writes `sensitivity.json` and `sensitivity.png`.
fn sensitivity<F: Real>(
    variants: &[crate::experiments::sensitivity::Variant],
    main: &Experiments,
    inputs: Inputs<'_, F>,
    seed: u64,
    out: &Path,
    options: &RunOptions,
) -> Result<Sensitivity> {
    let default = findings_of("default", "(the scenario as written)", main, None);
    let policy = main.pretrain.as_ref().map(|p| p.policy_file.clone());
    let mut rows = vec![default.clone()];
    for (k, v) in variants.iter().enumerate() {
        eprintln!(
            "variant {} of {}: {} ({})",
            k + 1,
            variants.len(),
            v.spec.name,
            v.spec.choice
        );
        let dir = out.join("variants").join(&v.spec.name);
        let options = RunOptions {
            record: None,
            ..options.clone()
        };
        let no_policy = PathBuf::new();
        let run = experiments::<F>(
            &v.loaded,
            inputs,
            seed,
            &dir,
            &options,
            Some((v, policy.as_deref().unwrap_or(&no_policy))),
        )
        .with_context(|| format!("variant `{}`", v.spec.name))?;
        let mut row = findings_of(&v.spec.name, &v.spec.choice, &run, Some(&default));
        row.set = v
            .spec
            .set
            .iter()
            .map(|(key, value)| {
                format!(
                    "{key} = {}",
                    crate::experiments::sensitivity::value_text(value)
                )
            })
            .collect();
        row.description = v.spec.description.clone();
        rows.push(row);
    }
    let path = out.join("sensitivity.json");
    write_atomic(&path, &serde_json::to_vec_pretty(&rows)?)
        .with_context(|| format!("{}: cannot write", path.display()))?;
    crate::experiments::sensitivity::figure(&out.join("sensitivity.png"), &rows)?;
    Ok(Sensitivity {
        report: crate::experiments::sensitivity::report_section(&rows),
        rows,
    })
}

/// The readings of a scenario's open choices, as `summary.json` stores them.
#[derive(Clone, Debug, Serialize)]
pub struct Sensitivity {
    /// One row per reading, the scenario's own first.
    pub rows: Vec<crate::experiments::sensitivity::Findings>,
    /// The report section.
    #[serde(skip)]
    pub report: String,
}

/// Pre-trains the policy on start states perceived through the scenario's
/// Perception-GWR, and writes its outputs.
fn pretrain_policy<F: Real>(
    spec: &PretrainSpec,
    planned: &[PlannedNetwork],
    done: &Done<F>,
    seed: u64,
    out: &Path,
    progress: bool,
) -> Result<PretrainSummary> {
    let (trained_perception, readout) = planned
        .iter()
        .position(|p| p.name == spec.perception)
        .and_then(|i| done[i].as_ref())
        .with_context(|| format!("network `{}` is not trained", spec.perception))?;
    let perception = &trained_perception.network;
    let space = Arc::new(FeatureSpace::new(derive_seed(seed, "feature-space")));
    let seed = derive_seed(seed, "pretrain");
    let spec = &with_robot_mood(spec, perception, readout.as_ref(), &space)?;
    let starts = start_states(spec, perception, &space, seed);
    // Each replication draws from its own seed, so the thread count does
    // not change them.
    let further: Vec<Replication> = (0..spec.replications)
        .into_par_iter()
        .map(|i| {
            replicate(
                spec,
                perception,
                &space,
                derive_seed(seed, &format!("replication-{i}")),
            )
        })
        .collect::<Result<_>>()?;
    let bar = crate::engine::progress::bar(progress, "episodes");
    bar.set_length(spec.episodes as u64);
    let trained = pretrain(spec, &starts, seed, |done| bar.set_position(done as u64))?;
    bar.finish_and_clear();
    let main = assess(spec, &starts, seed, &trained);
    let mut results = PretrainResults {
        sensitivity: main.sensitivity,
        replications: std::iter::once(main).chain(further).collect(),
        final_: main.final_,
        baseline: evaluate_baseline(spec, &starts, seed),
        baseline_step: spec.baseline_step,
        start_states: [starts.len() - spec.random, spec.random],
        updates: trained.ddpg.updates,
        sessions: None,
        curve: trained.curve,
    };
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    write_pretrain_outputs(out, &results, &trained.ddpg, spec.env.max_step)?;
    if spec.sessions > 0 {
        let readout = readout
            .as_ref()
            .map(|(_, r)| r.clone())
            .with_context(|| format!("network `{}` has no readout", spec.perception))?;
        let model = Arc::new(PerceptionModel {
            network: perception.clone(),
            readout,
        });
        let file = out.join("policy.safetensors");
        let device = crate::learning::ddpg::learning_device();
        let loaded = crate::learning::policy_file::load(&file, &device)?;
        let policy: Box<dyn affcore_systems::negotiation::NegotiationPolicy> = if spec.online {
            Box::new(LoadedPolicy::learning(trained.ddpg, loaded.max_step))
        } else {
            Box::new(LoadedPolicy::frozen(loaded.actor, loaded.max_step))
        };
        let picks: Vec<[f64; 2]> = (0..spec.sessions)
            .map(|i| {
                starts[(derive_seed(seed, &format!("session-{i}")) % starts.len() as u64) as usize]
            })
            .collect();
        results.sessions = Some(run_negotiations(
            &model,
            &space,
            policy,
            SessionSettings {
                rewards: spec.rewards,
                reaction: spec.env,
                watch: spec.watch,
                participants: None,
            },
            &picks,
            derive_seed(seed, "sessions"),
        )?);
        // The results now include the sessions.
        let path = out.join("results.json");
        crate::io::output::write_atomic(&path, &serde_json::to_vec_pretty(&results)?)
            .with_context(|| format!("{}: cannot write", path.display()))?;
    }
    Ok(PretrainSummary {
        policy_file: out.join("policy.safetensors"),
        report: pretrain_report(&results, spec.episodes),
        findings: crate::experiments::sensitivity::PretrainFindings::of(&results.replications),
        final_: results.final_,
        baseline: results.baseline,
    })
}

/// `spec`, with the robot's pipeline on `perception` wired in where
/// `env.mood = "robot"` asks for it.
fn with_robot_mood<F: Real>(
    spec: &PretrainSpec,
    perception: &Network<F>,
    readout: Option<&(ReadoutSummary, Readout)>,
    space: &Arc<FeatureSpace>,
) -> Result<PretrainSpec> {
    let mut spec = spec.clone();
    if spec.env.mood == affcore_components::negotiation::EpisodeMoodSource::Robot {
        let readout = readout
            .map(|(_, r)| r.clone())
            .with_context(|| format!("network `{}` has no readout", spec.perception))?;
        spec.robot_mood = Some(Arc::new(crate::experiments::pretrain::RobotMoodMaker {
            model: Arc::new(PerceptionModel {
                network: perception.clone(),
                readout,
            }),
            space: space.clone(),
            watch: spec.watch,
        }));
    }
    Ok(spec)
}

/// A trained network and, for networks on synthetic features, its readout.
type TrainedEntry<F> = (Trained<F>, Option<(ReadoutSummary, Readout)>);
type Done<F> = [Option<TrainedEntry<F>>];

/// The Perception-GWR and the four cores an experiment names (perception,
/// patient, impatient, excitatory, inhibitory), from the trained networks.
fn experiment_networks<F: Real>(
    refs: [(&'static str, &str); 5],
    planned: &[PlannedNetwork],
    done: &Done<F>,
) -> Result<ExperimentNetworks<F>> {
    let get = |name: &str| -> Result<&TrainedEntry<F>> {
        planned
            .iter()
            .position(|p| p.name == name)
            .and_then(|i| done[i].as_ref())
            .with_context(|| format!("network `{name}` is not trained"))
    };
    let [
        (_, perception),
        (_, patient),
        (_, impatient),
        (_, excitatory),
        (_, inhibitory),
    ] = refs;
    let (trained, readout) = get(perception)?;
    let readout = readout
        .as_ref()
        .map(|(_, r)| r.clone())
        .with_context(|| format!("network `{perception}` has no readout"))?;
    let core = |name: &str| -> Result<Network<F>> { Ok(get(name)?.0.network.clone()) };
    Ok(ExperimentNetworks {
        perception: Arc::new(PerceptionModel {
            network: trained.network.clone(),
            readout,
        }),
        time: [core(patient)?, core(impatient)?],
        social: [core(excitatory)?, core(inhibitory)?],
    })
}

/// Runs the user study with the policy saved at `policy` and writes its
/// outputs (NICO's commands to the sink and the sessions to the recording
/// when asked for).
fn user_study<F: Real>(
    loaded: &LoadedScenario,
    (spec, planned, done): (&StudySpec, &[PlannedNetwork], &Done<F>),
    seed: u64,
    policy: &Path,
    out: &Path,
    options: &RunOptions,
) -> Result<StudySummary> {
    let networks = experiment_networks(spec.network_refs(), planned, done)?;
    let space = Arc::new(FeatureSpace::new(derive_seed(seed, "feature-space")));
    let device = crate::learning::ddpg::learning_device();
    let loaded_policy = crate::learning::policy_file::load(policy, &device)?;
    let frozen = Box::new(LoadedPolicy::frozen(
        loaded_policy.actor.clone(),
        loaded_policy.max_step,
    ));
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    let nico = loaded.scenario.nico.clone().unwrap_or_default();
    let recording = loaded.scenario.recording.clone().unwrap_or_default();
    let record_to = match (&options.record, &loaded.scenario.recording) {
        (Some(path), _) => Some(path.clone()),
        (None, Some(r)) => Some(out.join(&r.file)),
        (None, None) => None,
    };
    let recorder = match &record_to {
        Some(path) => Some(Recorder::create(
            path,
            &RunInfo {
                seed,
                scenario: loaded.scenario.name.clone(),
                source: (
                    loaded.source.file_name().map_or_else(
                        || "scenario.toml".to_owned(),
                        |n| n.to_string_lossy().into_owned(),
                    ),
                    loaded.text.clone(),
                ),
            },
            recording.face_images,
        )?),
        None => None,
    };
    let mut io = StudyIo {
        nico: nico.config(),
        limits: nico.load_limits(&loaded.dir)?,
        sink: match &nico.sink {
            Some(target) => Some(CommandSink::open(target, out)?),
            None => None,
        },
        recorder,
    };
    let run = run_study(
        spec,
        &networks,
        &space,
        frozen,
        derive_seed(seed, "study"),
        &mut io,
    );
    // The recording is finished whether or not the study succeeded.
    let recording = match io.recorder.take() {
        Some(r) => Some(r.finish(out)?),
        None => None,
    };
    let run = run?;
    let mut results = study_results(spec, &run);
    let bare_io = || StudyIo {
        nico: nico.config(),
        limits: io.limits.clone(),
        sink: None,
        recorder: None,
    };
    results.replications =
        study_replications(spec, &networks, &space, &loaded_policy, seed, bare_io)?;
    results.recording = recording;
    results.command_sink = io.sink.as_ref().map(|s| s.lines());
    study_outputs(out, &results)?;
    Ok(StudySummary {
        participants: results.participants,
        conditions: results.conditions,
        hedges_g: results.hedges_g,
        nico: results.nico,
        recording: results.recording.clone(),
        report: study_report(&results),
        findings: crate::experiments::sensitivity::StudyFindings::of(
            &StudyReplication {
                seed: derive_seed(seed, "study"),
                directions: paper_directions(&results.conditions),
                conditions: results.conditions,
                hedges_g: results.hedges_g,
            },
            &results.replications,
        ),
    })
}

/// The study's further runs with new participants (seeds derived from
/// `seed`), each with the same networks and a fresh copy of the policy,
/// NICO's commands going to a fresh `io()` (no sink, no recording).
fn study_replications<F: Real>(
    spec: &StudySpec,
    networks: &ExperimentNetworks<F>,
    space: &Arc<FeatureSpace>,
    policy: &crate::learning::policy_file::PolicyFile,
    seed: u64,
    io: impl Fn() -> StudyIo,
) -> Result<Vec<StudyReplication>> {
    (0..spec.replications)
        .map(|i| {
            let seed = derive_seed(seed, &format!("study-replication-{i}"));
            let frozen = LoadedPolicy::frozen(policy.actor.clone(), policy.max_step);
            let run = run_study(spec, networks, space, Box::new(frozen), seed, &mut io())?;
            let r = study_results(spec, &run);
            Ok(StudyReplication {
                seed,
                directions: paper_directions(&r.conditions),
                conditions: r.conditions,
                hedges_g: r.hedges_g,
            })
        })
        .collect()
}

/// Plays the crowd (or this run's shard of it) with the policy saved at
/// `policy` and writes its outputs (or the shard's records).
fn crowd_run<F: Real>(
    loaded: &LoadedScenario,
    (spec, planned, done): (&CrowdSpec, &[PlannedNetwork], &Done<F>),
    seed: u64,
    policy: &Path,
    out: &Path,
    options: &RunOptions,
) -> Result<CrowdSummary> {
    let networks = experiment_networks(spec.network_refs(), planned, done)?;
    let space = Arc::new(FeatureSpace::new(derive_seed(seed, "feature-space")));
    let device = crate::learning::ddpg::learning_device();
    let actor = crate::learning::policy_file::load(policy, &device)?.plain;
    let shard = options.shard.unwrap_or(Shard::WHOLE);
    let bar = crate::engine::progress::bar(options.progress, "sessions");
    let (records, timing) = run_crowd(
        spec,
        &networks,
        &space,
        actor,
        derive_seed(seed, "crowd"),
        shard,
        |done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        },
    )?;
    bar.finish_and_clear();
    eprintln!(
        "crowd: {} sessions, {} session-chunks in {:.2} s ({:.0} session-chunks/s on {} thread(s))",
        timing.sessions,
        timing.session_chunks,
        timing.seconds,
        timing.session_chunks as f64 / timing.seconds.max(1e-9),
        rayon::current_num_threads()
    );
    let name = &loaded.scenario.name;
    if shard.count > 1 {
        let path = write_shard(
            out,
            &ShardFile {
                format: crate::experiments::crowd::SHARD_FORMAT.to_owned(),
                scenario: name.clone(),
                seed,
                shard,
                crowd: spec.clone(),
                records,
            },
        )?;
        return Ok(CrowdSummary {
            results: None,
            shard: Some(shard),
            report: format!(
                "\n## Crowd: shard {}/{}\n\n{} of the crowd's {} sessions, their records in \
                 `{}`; `affcore merge` combines the shards into the crowd's results.\n",
                shard.part,
                shard.count,
                timing.sessions,
                spec.sessions,
                path.display()
            ),
        });
    }
    let results = crowd_results(spec, name, seed, &records);
    write_crowd_outputs(out, &results, &records)?;
    Ok(CrowdSummary {
        report: crowd_report(&results),
        results: Some(results),
        shard: None,
    })
}

/// Runs the mood experiment on the trained networks and writes its outputs.
fn mood_experiment<F: Real>(
    spec: &MoodExperimentSpec,
    (planned, done): (&[PlannedNetwork], &Done<F>),
    media: Option<&MediaPerception>,
    seed: u64,
    out: &Path,
    progress: bool,
) -> Result<MoodResults> {
    let networks = experiment_networks(spec.network_refs(), planned, done)?;
    let space = Arc::new(FeatureSpace::new(derive_seed(seed, "feature-space")));
    // Replication 0 is the main run; each other one draws its own clips.
    // They are independent Worlds, run side by side and collected in order.
    let bar = crate::engine::progress::bar(progress, "replications");
    bar.set_length(spec.replications as u64);
    let runs: Vec<Result<(MoodRun, MoodResults)>> = (0..spec.replications)
        .into_par_iter()
        .map(|r| {
            let name = match r {
                0 => "mood-experiment".to_owned(),
                r => format!("mood-experiment/replication-{r}"),
            };
            let run = run_sessions(
                spec,
                &networks,
                &space,
                media,
                derive_seed(seed, &name),
                |_, _| {},
            )?;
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
    write_outputs(out, spec, &run, &results, &networks)?;
    Ok(results)
}

/// The spread of arousal (weight row 0, value 0) over the neurons.
fn arousal_range<F: Real>(net: &Network<F>) -> ArousalSummary {
    let arousal: Vec<f64> = (0..net.len() as u32)
        .map(|i| net.weight(i)[0].to_f64())
        .collect();
    let share = |keep: &dyn Fn(f64) -> bool| {
        arousal.iter().filter(|&&a| keep(a)).count() as f64 / arousal.len() as f64
    };
    ArousalSummary {
        min: arousal.iter().copied().fold(f64::INFINITY, f64::min),
        max: arousal.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        above_0_3: share(&|a| a > 0.3),
        below_0_05: share(&|a| a < 0.05),
    }
}

fn summarise<F: Real>(t: &Trained<F>, p: &PlannedNetwork, file: String) -> NetworkSummary {
    NetworkSummary {
        name: t.name.clone(),
        base: p.base,
        contexts: p.params.contexts,
        epochs: p.config.epochs,
        samples: t.samples,
        neurons: t.network.len(),
        edges: t.network.edge_count(),
        qe_train: t.qe_train(),
        qe: t.qe,
        neurons_per_epoch: t.history.iter().map(|h| h.neurons).collect(),
        file,
        readout: None,
        prototype_arousal: None,
    }
}

fn report(loaded: &LoadedScenario, summary: &RunSummary) -> String {
    let mut md = String::new();
    let s = &loaded.scenario;
    let _ = writeln!(md, "# {}\n", s.name);
    if !s.description.is_empty() {
        let _ = writeln!(md, "{}\n", s.description.trim());
    }
    let _ = writeln!(
        md,
        "Seed {}, precision {}, scenario `{}`.\n",
        summary.seed,
        summary.precision,
        loaded.source.display()
    );
    if let Some(m) = &summary.media {
        md.push_str(&crate::experiments::media::report_section(m));
    }
    let _ = writeln!(md, "## Self-organising networks\n");
    let _ = writeln!(
        md,
        "| network | base | K | samples | epochs | neurons | edges | qe_train | qe |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    for n in &summary.networks {
        let base = serde_json::to_value(n.base)
            .ok()
            .and_then(|v| v.as_str().map(str::to_owned))
            .unwrap_or_default();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {:.6} | {:.6} |",
            n.name, base, n.contexts, n.samples, n.epochs, n.neurons, n.edges, n.qe_train, n.qe
        );
    }
    let _ = writeln!(
        md,
        "\n`qe_train` is the mean BMU distance over the last epoch (context rows \
         included when K > 0); `qe` the mean Euclidean distance of each sample to \
         its nearest neuron weight after training. Neurons after each epoch:\n"
    );
    for n in &summary.networks {
        let _ = writeln!(md, "- {}: {:?}", n.name, n.neurons_per_epoch);
    }
    let perceived: Vec<&NetworkSummary> = summary
        .networks
        .iter()
        .filter(|n| n.prototype_arousal.is_some())
        .collect();
    if !perceived.is_empty() {
        let _ = writeln!(
            md,
            "\n## Networks on perceived clips\n\nGenerated clips rendered into features \
             (or recorded clips through the MCCNN), perceived through the Perception-GWR (the labels of its winner neurons per \
             chunk) and learned by the network. The paper's excitatory core holds only \
             prototypes with arousal A > 0.3, its inhibitory core only A < 0.05.\n"
        );
        let _ = writeln!(
            md,
            "| network | samples | neurons | lowest A | highest A | A > 0.3 | A < 0.05 |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|");
        for n in perceived {
            if let Some(a) = n.prototype_arousal {
                let _ = writeln!(
                    md,
                    "| {} | {} | {} | {:.3} | {:.3} | {:.0} % | {:.0} % |",
                    n.name,
                    n.samples,
                    n.neurons,
                    a.min,
                    a.max,
                    100.0 * a.above_0_3,
                    100.0 * a.below_0_05
                );
            }
        }
        let _ = writeln!(
            md,
            "\nClips start from a neutral expression (their onset), so a core learns some \
             near-neutral prototypes too; the table shows how far this run is from the \
             paper's clean separation."
        );
    }
    let labelled: Vec<&NetworkSummary> = summary
        .networks
        .iter()
        .filter(|n| n.readout.is_some())
        .collect();
    if !labelled.is_empty() {
        let _ = writeln!(
            md,
            "\n## Readouts\n\nNetworks on synthetic 200-d features carry arousal-valence \
             labels: the linear readout (the MCCNN's output layer), fitted by least \
             squares on other people's features and applied to each neuron's weight. \
             Its concordance (CCC) on people seen neither in training nor in fitting \
             (the paper's MCCNN reached 0.75 for arousal and 0.53 for valence on real \
             data). Networks on media features are labelled by the trained MCCNN's own \
             output layer; their CCC is the MCCNN's on the held-out clips:\n"
        );
        let _ = writeln!(md, "| network | neurons | CCC arousal | CCC valence |");
        let _ = writeln!(md, "|---|---|---|---|");
        for n in labelled {
            if let Some(r) = &n.readout {
                let _ = writeln!(
                    md,
                    "| {} | {} | {:.3} | {:.3} |",
                    n.name, n.neurons, r.ccc_arousal, r.ccc_valence
                );
            }
        }
    }
    if let Some(results) = &summary.mood_experiment {
        md.push_str(&report_section(results));
    }
    if let Some(p) = &summary.pretrain {
        md.push_str(&p.report);
    }
    if let Some(s) = &summary.study {
        md.push_str(&s.report);
    }
    if let Some(c) = &summary.crowd {
        md.push_str(&c.report);
    }
    if let Some(r) = &summary.large_gwr_report {
        md.push_str(r);
    }
    if let Some(r) = &summary.sensitivity {
        md.push_str(&r.report);
    }
    md
}
