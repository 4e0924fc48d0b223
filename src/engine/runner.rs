//! The scenario runner: `affcore run`. It plans the scenario, runs the
//! experiments that come before training (the media perception), trains
//! the networks in a World, runs every experiment of the scenario's
//! [`crate::engine::experiment::Registry`] on them, then the scenario's variants, and writes the
//! outputs.
//!
//! Outputs go to `--out` or `runs/<scenario name>/`: one `<network>.gwr.json`
//! per trained network, `summary.json` with every figure, `report.md`, and
//! each experiment's files. Nothing in them depends on the thread count, so
//! two runs with the same scenario and seed produce identical files.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};
use serde::{Deserialize, Serialize};

use crate::engine::experiment::{Context, Provided, Stage, Summaries};
use crate::engine::networks::{NetworkSummary, Networks};
use crate::engine::scenario::{LoadedScenario, PlanError};
use crate::engine::sensitivity::{Reading, Variant};
use crate::engine::shard::Shard;
use crate::error::{BoxError, chain_text, io_cause};
use crate::io::output::{OutputError, Staging, write_atomic};
use crate::learning::mccnn::perception::MediaPerception;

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
    /// The recording's encoding (replacing the scenario's).
    pub record_encoding: Option<crate::io::recording::Encoding>,
    /// Serve the study's channels live over the Foxglove WebSocket
    /// protocol.
    pub live: Option<crate::io::live::LiveSpec>,
    /// Play only this part of the crowd's sessions (and nothing but the
    /// networks and pre-training that the crowd needs).
    pub shard: Option<Shard>,
    /// Continue a stopped crowd from the sessions it finished (the crowd
    /// folder's `crowd-progress.json`); without one, the crowd runs from
    /// its start.
    pub resume: bool,
    /// The batched search's back-end for the large-scale GWR experiment
    /// (replacing the scenario's `backend`).
    pub backend: Option<crate::backends::bmu::BackendChoice>,
    /// Serve real participants instead of simulating them (the experiment
    /// that serves, the study, and nothing but the networks and what it
    /// reads).
    pub serve: Option<ServeSpec>,
}

/// How `affcore study serve` serves.
#[derive(Clone, Debug)]
pub struct ServeSpec {
    /// The address (loopback unless asked otherwise; port 0: any free one).
    pub addr: std::net::SocketAddr,
    /// The participant's access token (made when the address is not
    /// loopback and none is given).
    pub token: Option<String>,
    /// The study's data folder, written as it goes.
    pub data: PathBuf,
    /// A file the pages' addresses are written to once the server listens
    /// (for scripts that start it on port 0).
    pub urls: Option<PathBuf>,
}

/// What a run produced, as `summary.json` keeps it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// The seed used.
    pub seed: u64,
    /// The networks' precision (`f32`).
    pub precision: String,
    /// One entry per network, in scenario order.
    pub networks: Vec<NetworkSummary>,
    /// Each experiment's figures, under its section's key.
    #[serde(flatten)]
    pub experiments: Summaries,
    /// The findings under each `[[variant]]` (also `sensitivity.json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensitivity: Option<Sensitivity>,
}

/// The readings of a scenario's open choices, as `summary.json` keeps them.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Sensitivity {
    /// One row per reading, the scenario's own first.
    pub rows: Vec<Reading>,
}

/// Why a run did not finish. Each message names the file, the section or
/// network, the field and the value, as the command line prints it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The scenario, with the run's options, does not make a run: nothing
    /// was written.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The output folder, or a file that the run's options name, cannot be
    /// written; or the finished outputs could not be moved into place.
    #[error("{}{}", option.as_ref().map_or_else(String::new, |o| format!("{o}: ")), chain_text(error))]
    Output {
        /// The folder or file.
        path: PathBuf,
        /// The run's option that names it (`--record out.mcap`), if one
        /// does.
        option: Option<String>,
        /// What went wrong, with the system's error where there is one.
        error: OutputError,
    },
    /// The live view cannot listen on its address.
    #[error("{}", chain_text(error.as_ref()))]
    Live {
        /// What the server said, with its causes.
        error: BoxError,
    },
    /// The run started and failed: training a network, an experiment, or
    /// writing an output. The earlier results in `out` are as they were;
    /// this run's partial outputs are in `partial`.
    #[error(
        "the run did not finish; the earlier results in {} are as they were, and this \
         run's partial outputs are in {}: {}",
        out.display(),
        partial.display(),
        chain_text(error.as_ref())
    )]
    Unfinished {
        /// The section of the experiment that failed (none when the
        /// networks' training or the run's own outputs failed).
        section: Option<&'static str>,
        /// The output folder.
        out: PathBuf,
        /// The folder with this run's partial outputs.
        partial: PathBuf,
        /// What went wrong, with its causes.
        error: BoxError,
    },
}

impl RunError {
    /// The signal that stopped the run at a chunk boundary, where one did
    /// ([`crate::stop`]).
    pub fn stopped(&self) -> Option<crate::stop::Stopped> {
        match self {
            RunError::Unfinished { error, .. } => {
                crate::error::find_cause::<crate::stop::Stopped>(error.as_ref()).copied()
            }
            _ => None,
        }
    }

    /// The system's error, where the run failed on a file (one that the
    /// scenario names, an output, a recording) rather than on a setting or
    /// in a computation.
    pub fn io_error(&self) -> Option<&std::io::Error> {
        match self {
            RunError::Plan(e) => e.io_error(),
            RunError::Output { error, .. } => io_cause(error),
            RunError::Live { error } | RunError::Unfinished { error, .. } => {
                io_cause(error.as_ref())
            }
        }
    }
}

/// An experiment's error, marked with its section so that
/// [`RunError::Unfinished`] can name it. Its message is the error's own
/// and its sources the error's causes, so the message reads as before.
#[derive(Debug)]
struct InExperiment {
    section: &'static str,
    error: anyhow::Error,
}

impl std::fmt::Display for InExperiment {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Display::fmt(&self.error, f)
    }
}

impl std::error::Error for InExperiment {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.error.source()
    }
}

/// A refusal of the run's options, before anything is written.
fn refused(error: anyhow::Error) -> RunError {
    RunError::Plan(PlanError::new(error))
}

/// Runs a scenario and writes its outputs; returns the summary and the
/// output folder.
pub fn run(
    loaded: &LoadedScenario,
    options: &RunOptions,
) -> Result<(RunSummary, PathBuf), RunError> {
    let planned = loaded.plan_shard(options.seed, options.shard.unwrap_or(Shard::WHOLE))?;
    let final_out = options
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(&loaded.scenario.name));
    let source = loaded.source.display();
    if options.shard.is_some() && !loaded.has_section("crowd") {
        return Err(refused(anyhow::anyhow!(
            "{source}: --shard: the scenario has no `[crowd]` to split"
        )));
    }
    if options.serve.is_some() && !loaded.present().any(|(entry, _)| entry.serves()) {
        return Err(refused(anyhow::anyhow!(
            "{source}: study serve: the scenario has no `[study]` to serve"
        )));
    }
    if options.record.is_some() && !loaded.has_section("study") {
        return Err(refused(anyhow::anyhow!(
            "{source}: --record: the scenario has no `[study]` whose sessions it would record"
        )));
    }
    if let Some(record) = &options.record {
        crate::io::output::check_writable(record).map_err(|error| RunError::Output {
            path: record.clone(),
            option: Some(format!("--record {}", record.display())),
            error,
        })?;
    }
    if options.live.is_some() && !loaded.has_section("study") && !loaded.has_section("crowd") {
        return Err(refused(anyhow::anyhow!(
            "{source}: --live: the scenario has no `[study]` or `[crowd]` to serve"
        )));
    }
    // The live view listens from the start, so a viewer can connect while
    // the networks train; the study and the crowd stream into it.
    let live = match &options.live {
        Some(spec) => {
            let live = crate::io::live::Live::start(spec).map_err(|error| RunError::Live {
                error: error.into(),
            })?;
            eprintln!(
                "live view on {} (Foxglove: Open connection, Foxglove WebSocket), {}",
                live.url(&spec.addr.host),
                match spec.pace {
                    0.0 => "unpaced".to_owned(),
                    pace => format!("{pace}x real time"),
                }
            );
            Some(std::sync::Arc::new(live))
        }
        None => None,
    };
    // Everything is written into a fresh folder and moved into place once
    // complete, so a failed or killed run leaves the earlier results whole.
    let output = |error| RunError::Output {
        path: final_out.clone(),
        option: None,
        error,
    };
    let staging = Staging::begin(&final_out).map_err(output)?;
    let result = run_staged(loaded, options, planned, &staging, live.as_ref());
    if let Some(live) = &live {
        live.stop();
    }
    match result {
        Ok(summary) => {
            staging.commit().map_err(output)?;
            Ok((summary, final_out))
        }
        Err(error) => Err(RunError::Unfinished {
            section: error
                .chain()
                .find_map(|cause| cause.downcast_ref::<InExperiment>())
                .map(|e| e.section),
            out: final_out.clone(),
            partial: staging.dir().to_owned(),
            // A stop itself is boxed as itself: anyhow's box of it could
            // not be downcast, and the run's status would not say it was
            // stopped (a stop while the networks trained exited 1).
            error: match error.downcast::<crate::stop::Stopped>() {
                Ok(stopped) => Box::new(stopped),
                Err(error) => error.into(),
            },
        }),
    }
}

/// [`run`] writing into the stage of `staging`.
fn run_staged(
    loaded: &LoadedScenario,
    options: &RunOptions,
    planned: Vec<crate::engine::scenario::PlannedNetwork>,
    staging: &Staging,
    live: Option<&std::sync::Arc<crate::io::live::Live>>,
) -> Result<RunSummary> {
    let out = staging.dir().to_owned();
    let seed = options.seed.unwrap_or(loaded.scenario.seed);
    let untrained = Networks::default();
    let mut play = Play {
        loaded,
        options: options.clone(),
        live,
        staging,
        seed,
        out: out.clone(),
        networks: &untrained,
        stage: Stage::BeforeNetworks,
        variant: None,
        provided: Provided::default(),
        summaries: Summaries::default(),
        reports: Vec::new(),
        findings: Reading::default_run(),
    };
    play.all()?;
    let before = std::mem::take(&mut play.reports);
    let networks = crate::engine::networks::train(
        planned,
        play.provided.get::<MediaPerception>(),
        &out,
        options.progress,
    )?;
    let mut play = Play {
        networks: &networks,
        stage: Stage::OnNetworks,
        ..play
    };
    play.all()?;
    // The readings of the open choices, on the same networks (a shard of a
    // crowd plays none of them).
    let variants = if options.shard.is_some() || options.serve.is_some() {
        Vec::new()
    } else {
        crate::engine::sensitivity::variants(loaded)?
    };
    let sensitivity = if variants.is_empty() {
        None
    } else {
        Some(sensitivity(&variants, &play)?)
    };
    let sensitivity_section = sensitivity
        .as_deref()
        .map(|rows| crate::engine::sensitivity::report_section(&loaded.registry, rows))
        .transpose()?;
    let summary = RunSummary {
        scenario: loaded.scenario.name.clone(),
        seed,
        precision: "f32".to_owned(),
        networks: play.networks.save(&out)?,
        experiments: play.summaries,
        sensitivity: sensitivity.map(|rows| Sensitivity { rows }),
    };
    crate::io::output::write_json(&out.join("summary.json"), &summary)?;
    let mut sections = before;
    sections.push(networks_section(&summary.networks));
    sections.extend(play.reports);
    sections.extend(sensitivity_section);
    let report_path = out.join("report.md");
    write_atomic(&report_path, report(loaded, &summary, &sections).as_bytes())
        .with_context(|| format!("{}: cannot write", report_path.display()))?;
    Ok(summary)
}

/// Plays a scenario's experiments of one stage (or a variant's), keeping
/// what each makes.
struct Play<'a> {
    loaded: &'a LoadedScenario,
    options: RunOptions,
    /// The live view (the scenario's own run only).
    live: Option<&'a std::sync::Arc<crate::io::live::Live>>,
    /// The run's outputs on their way into place.
    staging: &'a Staging,
    seed: u64,
    /// The output folder (a variant's own).
    out: PathBuf,
    networks: &'a Networks,
    stage: Stage,
    variant: Option<&'a Variant>,
    /// What the experiments left (for a variant, the scenario's own run's
    /// until the variant runs them again).
    provided: Provided,
    summaries: Summaries,
    reports: Vec<String>,
    findings: Reading,
}

impl Play<'_> {
    /// Runs each experiment of the stage whose section the scenario has, in
    /// the registry's order.
    fn all(&mut self) -> Result<()> {
        let loaded = self.variant.map_or(self.loaded, |v| &v.loaded);
        for (entry, spec) in loaded.present() {
            let skipped = entry.stage() != self.stage
                || (self.options.shard.is_some() && !entry.in_shard())
                || (self.options.serve.is_some() && !served(loaded, entry.section()))
                || self
                    .variant
                    .is_some_and(|v| !v.reruns(entry.section(), entry.reads()));
            if skipped {
                continue;
            }
            let provided = self.provided.clone();
            let cx = Context {
                source: &loaded.source,
                dir: &loaded.dir,
                text: &loaded.text,
                scenario: &loaded.scenario,
                networks: self.networks,
                seed: self.seed,
                options: &self.options,
                live: self.live,
                outputs: self.staging,
                folder: self.out.join(loaded.experiment_folder(entry.section())),
                provided: &provided,
                loaded,
            };
            let report = entry
                .run(
                    spec,
                    &cx,
                    &mut self.summaries,
                    &mut self.findings.findings,
                    &mut self.provided,
                )
                .map_err(|error| {
                    anyhow::Error::new(InExperiment {
                        section: entry.section(),
                        error,
                    })
                })?;
            self.reports.push(report);
            if self.variant.is_some() && entry.varies() {
                self.findings.reran.push(entry.section().to_owned());
            }
        }
        Ok(())
    }
}

/// Whether a serve runs the experiment of `section`: the experiment that
/// serves, and those it reads.
fn served(loaded: &LoadedScenario, section: &str) -> bool {
    loaded
        .present()
        .filter(|(entry, _)| entry.serves())
        .any(|(entry, _)| entry.section() == section || entry.reads().contains(&section))
}

/// Runs every variant on the scenario's own networks, beside the scenario's
/// own run (`main`), and writes `sensitivity.json` and `sensitivity.png`;
/// returns the rows, the scenario's own first.
fn sensitivity(variants: &[Variant], main: &Play<'_>) -> Result<Vec<Reading>> {
    let mut rows = vec![main.findings.clone()];
    for (k, v) in variants.iter().enumerate() {
        eprintln!(
            "variant {} of {}: {} ({})",
            k + 1,
            variants.len(),
            v.spec.name,
            v.spec.choice
        );
        let mut play = Play {
            loaded: main.loaded,
            options: RunOptions {
                record: None,
                live: None,
                ..main.options.clone()
            },
            live: None,
            staging: main.staging,
            seed: main.seed,
            out: main.out.join("variants").join(&v.spec.name),
            networks: main.networks,
            stage: Stage::OnNetworks,
            variant: Some(v),
            provided: main.provided.clone(),
            summaries: Summaries::default(),
            reports: Vec::new(),
            findings: main.findings.for_variant(&v.spec),
        };
        play.all()
            .with_context(|| format!("variant `{}`", v.spec.name))?;
        if !play.reports.is_empty() {
            write_variant_report(main, v, &play)?;
        }
        rows.push(play.findings);
    }
    let path = main.out.join("sensitivity.json");
    crate::io::output::write_json(&path, &rows)?;
    crate::engine::sensitivity::figure(
        &main.out.join("sensitivity.png"),
        &main.loaded.registry,
        &rows,
    )?;
    Ok(rows)
}

/// A variant's `report.md`, in its folder: what it changes, then the
/// sections of the experiments it ran again.
fn write_variant_report(main: &Play<'_>, v: &Variant, play: &Play<'_>) -> Result<()> {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# {}: variant `{}`\n\n{} ({}).\n",
        main.loaded.scenario.name,
        v.spec.name,
        v.spec.description.trim().trim_end_matches('.'),
        v.spec.choice
    );
    let _ = writeln!(
        md,
        "Seed {}, the scenario's own networks; only the experiments the variant changes ran \
         again, and its row of the scenario's \"Sensitivity\" section sets them beside the \
         others.\n",
        main.seed
    );
    for section in &play.reports {
        md.push_str(section);
    }
    std::fs::create_dir_all(&play.out)
        .with_context(|| format!("{}: cannot create the folder", play.out.display()))?;
    let path = play.out.join("report.md");
    write_atomic(&path, md.as_bytes()).with_context(|| format!("{}: cannot write", path.display()))
}

/// `report.md`: the scenario's heading, then each section in turn.
fn report(loaded: &LoadedScenario, summary: &RunSummary, sections: &[String]) -> String {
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
    for section in sections {
        md.push_str(section);
    }
    md
}

/// The report's section on the trained networks: their sizes and errors,
/// the prototypes of networks on perceived clips, and the readouts.
fn networks_section(networks: &[NetworkSummary]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "## Self-organising networks\n");
    let _ = writeln!(
        md,
        "| network | base | K | samples | epochs | neurons | edges | qe_train | qe |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    for n in networks {
        let base = n.base.name();
        let figure = |v: Option<f64>| v.map_or_else(|| "loaded".to_owned(), |v| format!("{v:.6}"));
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            n.name,
            base,
            n.contexts,
            n.samples,
            n.epochs,
            n.neurons,
            n.edges,
            figure(n.qe_train),
            figure(n.qe)
        );
    }
    let _ = writeln!(
        md,
        "\n`qe_train` is the mean BMU distance over the last epoch (context rows \
         included when K > 0); `qe` the mean Euclidean distance of each sample to \
         its nearest neuron weight after training. Neurons after each epoch:\n"
    );
    for n in networks {
        let _ = writeln!(md, "- {}: {:?}", n.name, n.neurons_per_epoch);
    }
    perceived_section(&mut md, networks);
    readouts_section(&mut md, networks);
    md
}

/// The prototypes' arousal of networks on perceived clips.
fn perceived_section(md: &mut String, networks: &[NetworkSummary]) {
    let perceived: Vec<&NetworkSummary> = networks
        .iter()
        .filter(|n| n.prototype_arousal.is_some())
        .collect();
    if !perceived.is_empty() {
        let _ = writeln!(
            *md,
            "\n## Networks on perceived clips\n\nGenerated clips rendered into features \
             (or recorded clips through the MCCNN), perceived through the Perception-GWR (the labels of its winner neurons per \
             chunk) and learned by the network. The paper's excitatory core holds only \
             prototypes with arousal A > 0.3, its inhibitory core only A < 0.05.\n"
        );
        let _ = writeln!(
            *md,
            "| network | samples | neurons | lowest A | highest A | A > 0.3 | A < 0.05 |"
        );
        let _ = writeln!(*md, "|---|---|---|---|---|---|---|");
        for n in perceived {
            if let Some(a) = n.prototype_arousal {
                let _ = writeln!(
                    *md,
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
            *md,
            "\nClips start from a neutral expression (their onset), so a core learns some \
             near-neutral prototypes too; the table shows how far this run is from the \
             paper's clean separation."
        );
    }
}

/// The readouts that label networks on features.
fn readouts_section(md: &mut String, networks: &[NetworkSummary]) {
    let labelled: Vec<&NetworkSummary> = networks.iter().filter(|n| n.readout.is_some()).collect();
    if !labelled.is_empty() {
        let _ = writeln!(
            *md,
            "\n## Readouts\n\nNetworks on synthetic 200-d features carry arousal-valence \
             labels: the linear readout (the MCCNN's output layer), fitted by least \
             squares on other people's features and applied to each neuron's weight. \
             Its concordance (CCC) on people seen neither in training nor in fitting \
             (the paper's MCCNN reached 0.75 for arousal and 0.53 for valence on real \
             data). Networks on media features are labelled by the trained MCCNN's own \
             output layer; their CCC is the MCCNN's on the held-out clips:\n"
        );
        let _ = writeln!(*md, "| network | neurons | CCC arousal | CCC valence |");
        let _ = writeln!(*md, "|---|---|---|---|");
        for n in labelled {
            if let Some(r) = &n.readout {
                let _ = writeln!(
                    *md,
                    "| {} | {} | {:.3} | {:.3} |",
                    n.name, n.neurons, r.ccc_arousal, r.ccc_valence
                );
            }
        }
    }
}
