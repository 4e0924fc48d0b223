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
use affcore_components::gwr::{Network, ParamBase};
use affcore_components::perception::{FEATURE_DIM, FeatureSpace, Readout, labelled_features};
use affcore_components::stats::ccc;
use anyhow::{Context, Result};
use serde::Serialize;

use crate::netfile;
use crate::output::write_atomic;
use crate::scenario::{LoadedScenario, PlannedNetwork, Precision, ReadoutPlan};
use crate::training::{TrainJob, Trained, train_in_world};

/// How to run a scenario.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Output folder (default `runs/<name>/`).
    pub out: Option<PathBuf>,
    /// Seed replacing the scenario's.
    pub seed: Option<u64>,
    /// Show a progress bar on a terminal.
    pub progress: bool,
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
) -> Result<ReadoutSummary> {
    let space = FeatureSpace::new(plan.space_seed);
    let fit_n = samples.clamp(4000, 8000);
    let (x, y) = labelled_features(&space, plan.persons, plan.persons, fit_n, plan.seed);
    let readout = Readout::fit(&x, FEATURE_DIM, &y, 1e-3)?;
    let (tx, ty) = labelled_features(&space, 2 * plan.persons, 8, 2000, plan.seed ^ 1);
    let predicted: Vec<[f64; 2]> = tx
        .chunks_exact(FEATURE_DIM)
        .map(|f| readout.apply(f))
        .collect();
    let column = |v: &[[f64; 2]], c: usize| v.iter().map(|p| p[c]).collect::<Vec<f64>>();
    let ccc_arousal = ccc(&column(&predicted, 0), &column(&ty, 0))?;
    let ccc_valence = ccc(&column(&predicted, 1), &column(&ty, 1))?;
    network.relabel(|w, label| {
        let av = readout.apply(w);
        label[0] = F::from_f64(av[0]);
        label[1] = F::from_f64(av[1]);
    });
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
    Ok(ReadoutSummary {
        ccc_arousal,
        ccc_valence,
        file,
    })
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
    let summary = match loaded.scenario.precision {
        Precision::F32 => run_typed::<f32>(loaded, &planned, seed, &out, options.progress)?,
        Precision::F64 => run_typed::<f64>(loaded, &planned, seed, &out, options.progress)?,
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

fn run_typed<F: Real>(
    loaded: &LoadedScenario,
    planned: &[PlannedNetwork],
    seed: u64,
    out: &Path,
    progress: bool,
) -> Result<RunSummary> {
    let jobs: Vec<TrainJob<F>> = planned
        .iter()
        .map(|p| TrainJob {
            name: p.name.clone(),
            params: p.params,
            label_dim: if p.readout.is_some() { 2 } else { 0 },
            data: Arc::new(p.data.convert()),
            config: p.config,
        })
        .collect();
    let bar = crate::progress::bar(progress, "samples");
    let trained = train_in_world(jobs, |done, total| {
        bar.set_length(total);
        bar.set_position(done);
    })?;
    bar.finish_and_clear();
    let mut networks = Vec::with_capacity(trained.len());
    for (mut t, p) in trained.into_iter().zip(planned) {
        let readout = match &p.readout {
            Some(plan) => Some(
                label_with_readout(&mut t.network, plan, p.data.len(), out, &t.name)
                    .with_context(|| format!("network `{}`: fitting its readout", t.name))?,
            ),
            None => None,
        };
        let file = format!("{}.gwr.json", t.name);
        netfile::save(&t.network, &out.join(&file))?;
        networks.push(NetworkSummary {
            readout,
            ..summarise(&t, p, file)
        });
    }
    Ok(RunSummary {
        scenario: loaded.scenario.name.clone(),
        seed,
        precision: F::NAME,
        networks,
    })
}

fn summarise<F: Real>(t: &Trained<F>, p: &PlannedNetwork, file: String) -> NetworkSummary {
    NetworkSummary {
        name: t.name.clone(),
        base: p.base,
        contexts: p.params.contexts,
        epochs: p.config.epochs,
        samples: p.data.len(),
        neurons: t.network.len(),
        edges: t.network.edge_count(),
        qe_train: t.qe_train(),
        qe: t.qe,
        neurons_per_epoch: t.history.iter().map(|h| h.neurons).collect(),
        file,
        readout: None,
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
             data):\n"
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
    md
}
