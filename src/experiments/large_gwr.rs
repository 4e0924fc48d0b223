//! The large-scale GWR experiment: a plain GWR grown on 200-d synthetic
//! affect features to about a hundred thousand neurons with the batched
//! search, then a million fresh features labelled with their
//! best-matching units, on every back-end the machine has.
//!
//! The chosen back-end trains the network and labels every query; each
//! other usable back-end labels the first `compare` queries, so that its
//! throughput and its agreement with the CPU are measured on the same
//! network. Throughput counts 2 x dim floating-point operations per
//! query-neuron pair (the dot-product form's multiply-adds), so that the
//! figures compare with published batched nearest-neighbour kernels.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use affcore_components::perception::{FEATURE_DIM, FeatureSpace, labelled_features};
use affcore_components::synth::derive_seed;
use affcore_gwr::bulk::{BatchPlan, BmuSearch, BulkStats, Progress, train_batched};
use affcore_gwr::search::batch::Kernel;
use affcore_gwr::{GwrParams, Network, ParamBase, ParamOverrides, Samples, TrainConfig, Winners};
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use crate::backends::bmu::{BackendChoice, CpuSearch, GpuAvailability, open_gpu};
use crate::defaults::{count, number};
use crate::engine::scenario::FeaturesSpec;

/// The `[large-gwr]` section of a scenario.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct LargeGwrSpec {
    /// Training samples (synthetic 200-d features of `persons` people).
    pub samples: usize,
    /// The network's neuron cap (the GWR's `max-nodes`).
    pub neurons: usize,
    /// Queries to label (fresh features of people not seen in training).
    pub queries: usize,
    /// Queries each back-end other than the chosen one labels (the first
    /// ones, at most one block), for its throughput and its agreement with
    /// the CPU.
    #[serde(default = "count::<{ LargeGwrSpec::COMPARE }>")]
    pub compare: usize,
    /// The parameters' base (a paper model or preset).
    #[serde(default = "default_base")]
    pub base: ParamBase,
    /// People expressing the features.
    #[serde(default = "number::<{ FeaturesSpec::PERSONS }>")]
    pub persons: u64,
    /// Training epochs.
    #[serde(default = "count::<{ LargeGwrSpec::EPOCHS }>")]
    pub epochs: usize,
    /// Parameters: the Perception-GWR's, with these overrides (by default an
    /// insertion threshold that makes nearly every habituated winner
    /// insert, so the map grows to its cap).
    #[serde(default = "default_params")]
    pub params: ParamOverrides,
    /// Batch sizing of the training search.
    #[serde(default)]
    pub batch: BatchPlan,
    /// Queries generated and labelled at a time (bounds the memory a
    /// million queries take). Each block is drawn from its own seed, so
    /// another block size draws other queries.
    #[serde(default = "count::<{ LargeGwrSpec::BLOCK }>")]
    pub block: usize,
    /// Which back-end trains and labels (`--backend` overrides it).
    #[serde(default)]
    pub backend: BackendChoice,
    /// Under `auto`, a GPU is chosen when one search of the labelling
    /// (queries per dispatch x neurons x values) reaches this many
    /// multiply-adds.
    #[serde(default = "default_gpu_min_work")]
    pub gpu_min_work: f64,
}

fn default_base() -> ParamBase {
    ParamBase::PerceptionGwr
}
impl LargeGwrSpec {
    /// Queries each other back-end labels.
    pub const COMPARE: usize = 1024;
    /// Queries generated and labelled at a time.
    pub const BLOCK: usize = 65_536;
    /// Training epochs.
    pub const EPOCHS: usize = 1;
}
fn default_params() -> ParamOverrides {
    ParamOverrides {
        activation_threshold: Some(0.9999),
        ..ParamOverrides::default()
    }
}
fn default_gpu_min_work() -> f64 {
    // A dispatch and its read-back cost tens of microseconds; the CPU does
    // 2^24 multiply-adds in about half a millisecond.
    16_777_216.0
}

/// One back-end's labelling, as `results.json` stores it.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct BackendResult {
    /// `cpu` or `wgpu`.
    pub name: String,
    /// The device: the CPU's model and threads, or the GPU adapter (a CPU
    /// driver such as lavapipe says so).
    pub adapter: String,
    /// Queries it labelled.
    pub queries: usize,
    /// Wall-clock seconds of the labelling (upload, search, read-back).
    pub seconds: f64,
    /// Queries per second.
    pub queries_per_second: f64,
    /// 2 x dim x neurons x queries / seconds / 1e9.
    pub gflops: f64,
    /// Share of its queries whose BMU is the CPU's.
    pub bmu_agreement_with_cpu: f64,
}

/// How the network was grown.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct TrainingResult {
    /// The back-end that searched.
    pub backend: String,
    /// Training samples.
    pub samples: usize,
    /// Epochs.
    pub epochs: usize,
    /// Seconds.
    pub seconds: f64,
    /// What the batching did.
    #[serde(flatten)]
    pub stats: BulkStats,
    /// Edges at the end.
    pub edges: usize,
}

/// `results.json` of the experiment.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct LargeGwrResults {
    /// Neurons of the grown network.
    pub neurons: usize,
    /// Queries labelled by the chosen back-end.
    pub queries: usize,
    /// Values per neuron and query.
    pub dim: usize,
    /// The back-end the run chose, and why.
    pub chosen: String,
    /// Mean distance of a query to its BMU (chosen back-end).
    pub mean_distance: f64,
    /// Share of the neurons that are some query's BMU.
    pub neurons_hit: f64,
    /// How the network was grown.
    pub training: TrainingResult,
    /// Every back-end that labelled, the chosen one first.
    pub backends: Vec<BackendResult>,
    /// Back-ends that could have been compared but failed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub skipped: Vec<Skipped>,
    /// The chosen back-end's BMUs of the first `compare` queries against
    /// the sequential search of a GWR step.
    pub sequential: SequentialCheck,
}

/// The first `compare` queries searched one at a time by the search a GWR
/// step runs (`kernel::winners`), against the chosen back-end's BMUs.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SequentialCheck {
    /// Queries compared.
    pub queries: usize,
    /// Share of them whose BMU the chosen back-end and the sequential
    /// search agree on.
    pub bmu_agreement: f64,
    /// The largest difference of their BMU distances, relative to the
    /// sequential search's.
    pub max_relative_distance_difference: f64,
    /// Seconds the sequential search took (one query a task, on the
    /// rayon pool).
    pub seconds: f64,
}

/// A compared back-end that failed, and why.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Skipped {
    /// `cpu` or `wgpu`.
    pub name: String,
    /// The error.
    pub reason: String,
}

/// A back-end ready to train and label.
enum Engine {
    Cpu(CpuSearch),
    #[cfg(feature = "wgpu")]
    Gpu(crate::backends::bmu::GpuSearch),
}

impl Engine {
    fn name(&self) -> &'static str {
        match self {
            Engine::Cpu(_) => "cpu",
            #[cfg(feature = "wgpu")]
            Engine::Gpu(_) => "wgpu",
        }
    }

    fn load(&mut self, net: &Network<f32>) -> Result<()> {
        match self {
            Engine::Cpu(s) => s.load(net)?,
            #[cfg(feature = "wgpu")]
            Engine::Gpu(s) => s.load(net)?,
        }
        Ok(())
    }

    fn search(&mut self, queries: &[f32]) -> Result<Vec<Winners<f32>>> {
        Ok(match self {
            Engine::Cpu(s) => s.search(queries)?,
            #[cfg(feature = "wgpu")]
            Engine::Gpu(s) => s.search(queries)?,
        })
    }

    fn train(
        &mut self,
        params: GwrParams,
        data: &Samples<f32>,
        config: &TrainConfig,
        plan: BatchPlan,
        progress: bool,
    ) -> Result<(Network<f32>, BulkStats)> {
        let bar = crate::engine::progress::bar(progress, "steps");
        bar.set_length((data.len() * config.epochs) as u64);
        let show = |p: Progress<'_>| {
            if let Progress::Steps(n) = p {
                bar.set_position(n);
            }
        };
        let (net, _, stats) = match self {
            Engine::Cpu(s) => train_batched(params, 0, data, config, plan, s, show)?,
            #[cfg(feature = "wgpu")]
            Engine::Gpu(s) => train_batched(params, 0, data, config, plan, s, show)?,
        };
        bar.finish_and_clear();
        Ok((net, stats))
    }
}

pub use crate::backends::bench::cpu_name;

impl LargeGwrSpec {
    /// Checks the section and returns the network's parameters.
    pub fn params(&self) -> Result<GwrParams> {
        if self.samples < 2 || self.neurons < 2 || self.queries == 0 || self.block == 0 {
            bail!(
                "fields `samples` ({}), `neurons` ({}), `queries` ({}) and `block` ({}): need at \
                 least 2, 2, 1 and 1",
                self.samples,
                self.neurons,
                self.queries,
                self.block
            );
        }
        let params = GwrParams {
            max_nodes: Some(self.neurons),
            ..self.params.apply(self.base.params())
        };
        params.validate().context("field `params`")?;
        if params.contexts != 0 {
            bail!(
                "field `params.contexts` = {}: the large experiment grows a plain GWR (0)",
                params.contexts
            );
        }
        Ok(params)
    }
}

/// Block `block` of the run's queries (fresh people, one seed per block):
/// the same values whichever back-end asks.
fn query_block(space: &FeatureSpace, spec: &LargeGwrSpec, seed: u64, block: usize) -> Vec<f32> {
    let start = block * spec.block;
    let n = spec.block.min(spec.queries - start);
    let (values, _) = labelled_features(
        space,
        crate::engine::persons::LARGE_GWR_QUERIES + block as u64 * spec.persons,
        spec.persons,
        n,
        derive_seed(seed, &format!("large-gwr-queries-{block}")),
    );
    values.iter().map(|&v| v as f32).collect()
}

/// Runs the experiment and writes `results.json` into `out`.
pub fn run_large_gwr(
    spec: &LargeGwrSpec,
    seed: u64,
    backend: BackendChoice,
    out: &Path,
    progress: bool,
) -> Result<LargeGwrResults> {
    let space = FeatureSpace::new(derive_seed(seed, "feature-space"));
    let gpu = usable_gpu(backend);
    let (chosen_gpu, chosen) = choose_backend(spec, backend, gpu.as_ref());

    let make = |use_gpu: bool| -> Engine {
        #[cfg(feature = "wgpu")]
        if use_gpu && let Some(g) = &gpu {
            return Engine::Gpu(crate::backends::bmu::GpuSearch::new(
                std::sync::Arc::clone(g),
                spec.neurons,
            ));
        }
        let _ = use_gpu;
        Engine::Cpu(CpuSearch::default())
    };
    let mut primary = make(chosen_gpu);
    let (net, training) = grow(&mut primary, spec, &space, seed, progress)?;

    // The chosen back-end labels every query.
    let compare = spec.compare.min(spec.queries).min(spec.block);
    let Labelled {
        first,
        sample,
        hits,
        distance,
        seconds: primary_seconds,
    } = label_queries(&mut primary, &net, &space, spec, seed, compare, progress)?;
    let sequential = sequential_check(&net, &sample, &first);
    let mut backends = vec![throughput(
        primary.name(),
        adapter_of(&primary, gpu.as_ref()),
        net.len(),
        spec.queries,
        primary_seconds,
    )];

    // Every other back-end labels the first `compare` queries; agreement
    // is the share of those whose BMU the GPU and the CPU agree on.
    let mut bmus = [None, None]; // cpu, wgpu
    bmus[usize::from(chosen_gpu)] = Some(first.iter().map(|w| w.b).collect());
    let mut others = Vec::new();
    if chosen_gpu {
        others.push(make(false));
    } else if gpu.is_some() && backend == BackendChoice::Auto {
        others.push(make(true));
    }
    let skipped = compare_others(
        others,
        &net,
        &sample,
        gpu.as_ref(),
        &mut bmus,
        &mut backends,
    );
    if let [Some(cpu), Some(wgpu)] = &bmus {
        let agree = cpu.iter().zip(wgpu).filter(|(a, b)| a == b).count();
        for b in backends.iter_mut().filter(|b| b.name == "wgpu") {
            b.bmu_agreement_with_cpu = agree as f64 / compare.max(1) as f64;
        }
    }
    let results = LargeGwrResults {
        neurons: net.len(),
        queries: spec.queries,
        dim: FEATURE_DIM,
        chosen,
        mean_distance: distance / spec.queries as f64,
        neurons_hit: hits.iter().filter(|&&h| h).count() as f64 / net.len() as f64,
        training,
        backends,
        skipped,
        sequential,
    };
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    let path = out.join("results.json");
    crate::io::output::write_json(&path, &results)?;
    Ok(results)
}

/// Grows the network on the chosen back-end, timed.
fn grow(
    primary: &mut Engine,
    spec: &LargeGwrSpec,
    space: &FeatureSpace,
    seed: u64,
    progress: bool,
) -> Result<(Network<f32>, TrainingResult)> {
    let params = spec.params()?;
    let data = training_data(spec, space, seed)?;
    eprintln!(
        "large-gwr: growing a GWR to at most {} neurons on {} samples ({} back-end)",
        spec.neurons,
        spec.samples,
        primary.name()
    );
    let config = TrainConfig {
        epochs: spec.epochs,
        shuffle: true,
        seed: derive_seed(seed, "large-gwr"),
        ..TrainConfig::default()
    };
    let started = Instant::now();
    let (net, stats) = primary.train(params, &data, &config, spec.batch, progress)?;
    let train_seconds = started.elapsed().as_secs_f64();
    let training = TrainingResult {
        backend: primary.name().to_owned(),
        samples: spec.samples,
        epochs: spec.epochs,
        seconds: train_seconds,
        stats,
        edges: net.edge_count(),
    };
    eprintln!(
        "large-gwr: {} neurons after {} steps in {train_seconds:.1} s; labelling {} queries",
        net.len(),
        stats.steps,
        spec.queries
    );
    Ok((net, training))
}

/// The training samples: `spec.samples` features of `spec.persons` people.
fn training_data(spec: &LargeGwrSpec, space: &FeatureSpace, seed: u64) -> Result<Samples<f32>> {
    let (train_values, _) = labelled_features(
        space,
        0,
        spec.persons,
        spec.samples,
        derive_seed(seed, "large-gwr-train"),
    );
    Ok(Samples::new(
        FEATURE_DIM,
        train_values.iter().map(|&v| v as f32).collect(),
    )?)
}

/// The GPU this run can use, if any (a warning where one was wanted and
/// none is there).
fn usable_gpu(backend: BackendChoice) -> Option<crate::backends::bmu::GpuHandle> {
    match open_gpu() {
        GpuAvailability::Missing(why) => {
            if backend != BackendChoice::Cpu {
                eprintln!("warning: {why}; the batched search runs on the CPU");
            }
            None
        }
        #[cfg(feature = "wgpu")]
        GpuAvailability::Found(gpu) => Some(gpu),
    }
}

/// Every back-end besides the chosen one labels the `sample` queries: its
/// BMUs go into `bmus` (cpu, wgpu) and its throughput into `backends`. A
/// back-end that is only compared cannot fail the run: it is returned as
/// skipped, with the reason.
fn compare_others(
    others: Vec<Engine>,
    net: &Network<f32>,
    sample: &[f32],
    gpu: Option<&crate::backends::bmu::GpuHandle>,
    bmus: &mut [Option<Vec<u32>>; 2],
    backends: &mut Vec<BackendResult>,
) -> Vec<Skipped> {
    let compare = sample.len() / FEATURE_DIM;
    let mut skipped = Vec::new();
    for mut engine in others {
        match time_search(&mut engine, net, sample) {
            Ok((found, seconds)) => {
                bmus[usize::from(engine.name() == "wgpu")] =
                    Some(found.iter().map(|w| w.b).collect());
                backends.push(throughput(
                    engine.name(),
                    adapter_of(&engine, gpu),
                    net.len(),
                    compare,
                    seconds,
                ));
            }
            Err(e) => {
                eprintln!("warning: the {} back-end was skipped: {e:#}", engine.name());
                skipped.push(Skipped {
                    name: engine.name().to_owned(),
                    reason: format!("{e:#}"),
                });
            }
        }
    }
    skipped
}

/// Loads `net` into `engine` (not timed, as for the chosen back-end) and
/// times its search of `queries`.
fn time_search(
    engine: &mut Engine,
    net: &Network<f32>,
    queries: &[f32],
) -> Result<(Vec<Winners<f32>>, f64)> {
    engine.load(net)?;
    let t = Instant::now();
    let found = engine.search(queries)?;
    Ok((found, t.elapsed().as_secs_f64()))
}

/// A back-end's row: `queries` searched in `seconds` over `neurons`.
fn throughput(
    name: &str,
    adapter: String,
    neurons: usize,
    queries: usize,
    seconds: f64,
) -> BackendResult {
    BackendResult {
        name: name.to_owned(),
        adapter,
        queries,
        seconds,
        queries_per_second: queries as f64 / seconds.max(1e-12),
        gflops: 2.0 * FEATURE_DIM as f64 * neurons as f64 * queries as f64
            / seconds.max(1e-12)
            / 1e9,
        bmu_agreement_with_cpu: 1.0,
    }
}

/// The name of the device an engine searches on.
fn adapter_of(engine: &Engine, gpu: Option<&crate::backends::bmu::GpuHandle>) -> String {
    #[cfg(not(feature = "wgpu"))]
    let _ = gpu;
    match engine {
        Engine::Cpu(_) => cpu_name(Kernel::best()),
        #[cfg(feature = "wgpu")]
        Engine::Gpu(_) => gpu.map_or_else(String::new, |g| g.adapter()),
    }
}

/// What labelling every query with the chosen back-end gives.
struct Labelled {
    /// The winners of the first `compare` queries.
    first: Vec<Winners<f32>>,
    /// Those queries, for the other back-ends.
    sample: Vec<f32>,
    /// Which neurons are some query's BMU.
    hits: Vec<bool>,
    /// The sum of the BMU distances.
    distance: f64,
    /// Seconds in the search (the queries' generation not counted).
    seconds: f64,
}

/// Labels the experiment's queries, block by block, with `primary`.
fn label_queries(
    primary: &mut Engine,
    net: &Network<f32>,
    space: &FeatureSpace,
    spec: &LargeGwrSpec,
    seed: u64,
    compare: usize,
    progress: bool,
) -> Result<Labelled> {
    primary.load(net)?;
    let blocks = spec.queries.div_ceil(spec.block);
    let mut first = Vec::with_capacity(compare);
    // The first `compare` queries, kept for the other back-ends.
    let mut sample = Vec::new();
    let mut hits = vec![false; net.len()];
    let mut distance = 0.0f64;
    let mut primary_seconds = 0.0;
    let bar = crate::engine::progress::bar(progress, "queries");
    bar.set_length(spec.queries as u64);
    for block in 0..blocks {
        let q = query_block(space, spec, seed, block);
        if block == 0 {
            sample = q[..compare * FEATURE_DIM].to_vec();
        }
        let t = Instant::now();
        let found = primary.search(&q)?;
        primary_seconds += t.elapsed().as_secs_f64();
        for w in &found {
            hits[w.b as usize] = true;
            distance += f64::from(w.d_b);
        }
        bar.inc(found.len() as u64);
        let start = block * spec.block;
        if start < compare {
            let take = (compare - start).min(found.len());
            first.extend_from_slice(&found[..take]);
        }
    }
    bar.finish_and_clear();
    Ok(Labelled {
        first,
        sample,
        hits,
        distance,
        seconds: primary_seconds,
    })
}

/// `sample`'s queries searched by the sequential search of a GWR step,
/// against the winners the chosen back-end found for them (`chosen`).
fn sequential_check(
    net: &Network<f32>,
    sample: &[f32],
    chosen: &[Winners<f32>],
) -> SequentialCheck {
    use rayon::prelude::*;
    let started = Instant::now();
    let found: Vec<Winners<f32>> = sample
        .par_chunks(FEATURE_DIM)
        .map(|q| {
            affcore_gwr::search::kernel::winners(
                net.weights(),
                FEATURE_DIM,
                q,
                net.alphas(),
                net.params().options.distance,
            )
        })
        .collect();
    let seconds = started.elapsed().as_secs_f64();
    let agree = found.iter().zip(chosen).filter(|(w, c)| w.b == c.b).count();
    let max_relative_distance_difference = found
        .iter()
        .zip(chosen)
        .map(|(w, c)| (f64::from(c.d_b) - f64::from(w.d_b)).abs() / f64::from(w.d_b).max(1e-12))
        .fold(0.0, f64::max);
    SequentialCheck {
        queries: found.len(),
        bmu_agreement: agree as f64 / found.len().max(1) as f64,
        max_relative_distance_difference,
        seconds,
    }
}

/// Which back-end labels the queries (`true`: the GPU), and why: the one
/// asked for, or with `auto` the GPU when there is a hardware adapter and
/// a search is at least `gpu-min-work` multiply-adds.
fn choose_backend(
    spec: &LargeGwrSpec,
    backend: BackendChoice,
    gpu: Option<&crate::backends::bmu::GpuHandle>,
) -> (bool, String) {
    #[cfg(feature = "wgpu")]
    let work = spec.block.min(spec.queries) as f64 * spec.neurons as f64 * FEATURE_DIM as f64;
    #[cfg(feature = "wgpu")]
    let choice = match (gpu, backend) {
        (None, _) => (false, "cpu: no GPU adapter".to_owned()),
        (Some(_), BackendChoice::Cpu) => (false, "cpu: asked for".to_owned()),
        (Some(_), BackendChoice::Wgpu) => (true, "wgpu: asked for".to_owned()),
        (Some(g), BackendChoice::Auto) if g.is_cpu_driver() => (
            false,
            format!("cpu: the adapter {} is a CPU driver", g.adapter()),
        ),
        (Some(_), BackendChoice::Auto) if work < spec.gpu_min_work => (
            false,
            format!(
                "cpu: {work:.3e} multiply-adds a search, below gpu-min-work {:.3e}",
                spec.gpu_min_work
            ),
        ),
        (Some(_), BackendChoice::Auto) => (true, "wgpu: auto".to_owned()),
    };
    #[cfg(not(feature = "wgpu"))]
    let choice = {
        let _ = (spec, backend, gpu);
        (false, "cpu: no GPU back-end in this build".to_owned())
    };
    choice
}

/// The experiment's section of `report.md`.
pub fn report_section(r: &LargeGwrResults) -> String {
    let mut md = String::new();
    let t = &r.training;
    let _ = writeln!(
        md,
        "\n## Large-scale GWR\n\nA plain GWR grown to {} neurons ({} edges) on {} synthetic \
         {}-d affect features in {:.1} s on the {} back-end ({} steps: {} from batched searches \
         corrected exactly, {} direct; {} batches; {} neurons updated incrementally, {} full \
         loads), then {} fresh features labelled with their best-matching units (mean distance \
         {:.4}; {:.1} % of the neurons are some query's BMU). Back-end: {}.\n",
        r.neurons,
        t.edges,
        t.samples,
        r.dim,
        t.seconds,
        t.backend,
        t.stats.steps,
        t.stats.batched,
        t.stats.direct,
        t.stats.batches,
        t.stats.updated_neurons,
        t.stats.loads,
        r.queries,
        r.mean_distance,
        100.0 * r.neurons_hit,
        r.chosen
    );
    let _ = writeln!(
        md,
        "| back-end | device | queries | seconds | queries/s | GFLOP/s | BMU agreement with CPU |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for b in &r.backends {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.2} | {:.0} | {:.1} | {:.4} |",
            b.name,
            b.adapter,
            b.queries,
            b.seconds,
            b.queries_per_second,
            b.gflops,
            b.bmu_agreement_with_cpu
        );
    }
    for k in &r.skipped {
        let _ = writeln!(md, "\nSkipped: {} ({}).", k.name, k.reason);
    }
    let q = &r.sequential;
    let _ = writeln!(
        md,
        "\nAgainst the sequential search of a GWR step, on the first {} queries: BMU \
         agreement {:.4}, BMU distances within {:.1e} of each other (relative); {:.2} s.",
        q.queries, q.bmu_agreement, q.max_relative_distance_difference, q.seconds
    );
    md.push_str(
        "\nGFLOP/s counts 2 x dim operations per query-neuron pair. A back-end other than \
         the chosen one labels only the first queries (`compare`); agreement is measured on \
         those.\n",
    );
    md
}

/// The large-scale GWR experiment as one of a scenario's experiments.
pub struct LargeGwr;

impl crate::engine::experiment::Experiment for LargeGwr {
    const SECTION: &'static str = "large-gwr";
    const FOLDER: &'static str = "large-gwr";
    type Spec = LargeGwrSpec;
    type Output = LargeGwrResults;
    type Summary = LargeGwrResults;
    type Findings = ();

    fn check(spec: &LargeGwrSpec, plan: &crate::engine::experiment::Plan<'_>) -> Result<()> {
        spec.params()
            .map(|_| ())
            .with_context(|| format!("{}: section `large-gwr`", plan.source.display()))
    }

    fn run(
        spec: &LargeGwrSpec,
        cx: &crate::engine::experiment::Context<'_>,
    ) -> Result<LargeGwrResults> {
        let backend = cx.options.backend.unwrap_or(spec.backend);
        run_large_gwr(spec, cx.seed, backend, &cx.folder, cx.options.progress)
            .with_context(|| format!("{}: section `large-gwr`", cx.source.display()))
    }

    fn summary(output: &LargeGwrResults) -> LargeGwrResults {
        output.clone()
    }

    fn report(output: &LargeGwrResults) -> String {
        report_section(output)
    }
}
