//! The large-scale run: the network grown with the batched search on the
//! chosen back-end, the queries labelled in blocks, the other back-ends
//! timed on the first queries, and the sequential check.

use std::path::Path;
use std::time::Instant;

use affcore_components::perception::{FEATURE_DIM, FeatureSpace, labelled_features};
use affcore_components::synth::derive_seed;
use affcore_gwr::bulk::{BatchPlan, BmuSearch, BulkStats, Progress, train_batched};
use affcore_gwr::search::batch::Kernel;
use affcore_gwr::{GwrParams, Network, Samples, TrainConfig, Winners};
use anyhow::{Context, Result};

use crate::backends::bmu::{BackendChoice, CpuSearch, GpuAvailability, open_gpu};

use super::{
    BackendResult, LargeGwrResults, LargeGwrSpec, SequentialCheck, Skipped, TrainingResult,
    cpu_name,
};

/// A back-end ready to train and label.
pub(super) enum Engine {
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
        bar.set_length((data.len() as u64).saturating_mul(config.epochs as u64));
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

/// Block `block` of the run's queries (fresh people, one seed per block):
/// the same values whichever back-end asks.
pub(super) fn query_block(
    space: &FeatureSpace,
    spec: &LargeGwrSpec,
    seed: u64,
    block: usize,
) -> Vec<f32> {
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
pub(super) fn run_large_gwr(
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
pub(super) fn grow(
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
pub(super) fn training_data(
    spec: &LargeGwrSpec,
    space: &FeatureSpace,
    seed: u64,
) -> Result<Samples<f32>> {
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
pub(super) fn usable_gpu(backend: BackendChoice) -> Option<crate::backends::bmu::GpuHandle> {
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
pub(super) fn compare_others(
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
pub(super) fn time_search(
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
pub(super) fn throughput(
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
pub(super) fn adapter_of(engine: &Engine, gpu: Option<&crate::backends::bmu::GpuHandle>) -> String {
    #[cfg(not(feature = "wgpu"))]
    let _ = gpu;
    match engine {
        Engine::Cpu(_) => cpu_name(Kernel::best()),
        #[cfg(feature = "wgpu")]
        Engine::Gpu(_) => gpu.map_or_else(String::new, |g| g.adapter()),
    }
}

/// What labelling every query with the chosen back-end gives.
pub(super) struct Labelled {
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
pub(super) fn label_queries(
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
        crate::stop::check()?;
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
pub(super) fn sequential_check(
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
pub(super) fn choose_backend(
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
