//! The large-scale experiment's results as `results.json` and its report
//! section.

use std::fmt::Write as _;

use affcore_gwr::bulk::BulkStats;
use serde::{Deserialize, Serialize};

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
