//! `affcore gwr bench-bmu`: the batched BMU search on every back-end
//! across network sizes, where the GPU overtakes the CPU, and what share
//! of the device's memory bandwidth the GPU search reaches.
//!
//! Bandwidth: one batch must at least read every prepared weight once and
//! the queries, and write the results, so its floor is those bytes at the
//! device's own copy bandwidth (measured with a device-to-device copy). The
//! achieved bandwidth is the same bytes over the search's time; their ratio
//! is the share of the floor reached.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use affcore_components::synth::derive_seed;
use affcore_gwr::Distance;
use affcore_gwr::search::batch::{BatchError, BatchIndex, Kernel};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

use crate::backends::bmu::search_parallel;

/// Why the benchmark cannot run, or a peer's results cannot be compared.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// The batched search refuses the sizes or the kernel.
    #[error(transparent)]
    Batch(#[from] BatchError),
    /// The GPU back-end failed.
    #[cfg(feature = "wgpu")]
    #[error(transparent)]
    Gpu(#[from] crate::backends::gpu::GpuError),
    /// The peer's file cannot be read.
    #[error("{}: cannot read the peer's results", path.display())]
    PeerIo {
        /// The file.
        path: std::path::PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// The peer's file is not a results file.
    #[error("{}: not a peer's results file", path.display())]
    PeerFormat {
        /// The file.
        path: std::path::PathBuf,
        /// The parser's error.
        #[source]
        source: serde_json::Error,
    },
    /// The peer measured other sizes than this run.
    #[error("{}: {message}", path.display())]
    PeerMismatch {
        /// The file.
        path: std::path::PathBuf,
        /// The field (`sizes[0].dim`) and its value.
        message: String,
    },
}

type Result<T, E = BenchError> = std::result::Result<T, E>;

/// What to measure.
#[derive(Clone, Debug)]
pub struct BenchConfig {
    /// Network sizes (neurons), ascending.
    pub sizes: Vec<usize>,
    /// Values per neuron and query.
    pub dim: usize,
    /// Queries per batch.
    pub queries: usize,
    /// Timed repetitions per size (the best is kept).
    pub repeats: usize,
    /// Whether to time the CPU back-end too.
    pub cpu: bool,
    /// Whether to time the GPU back-end.
    pub gpu: bool,
    /// Another library's timings of the same shapes, to compare the CPU's with.
    pub peer: Option<PeerResults>,
    /// The CPU kernel (the fastest this CPU supports when `None`).
    pub kernel: Option<Kernel>,
}

/// One size's timings.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SizeResult {
    /// Neurons.
    pub neurons: usize,
    /// Multiply-adds of one batch (queries x neurons x dim).
    pub work: f64,
    /// CPU seconds per batch (best of the repeats).
    pub cpu_seconds: Option<f64>,
    /// CPU GFLOP/s (2 x dim per query-neuron pair).
    pub cpu_gflops: Option<f64>,
    /// GPU seconds per batch, upload of the queries and read-back included.
    pub gpu_seconds: Option<f64>,
    /// GPU GFLOP/s.
    pub gpu_gflops: Option<f64>,
    /// Bytes one batch must move at least (weights, queries, results).
    pub floor_bytes: f64,
    /// Those bytes over the GPU's time, bytes per second.
    pub gpu_bandwidth: Option<f64>,
    /// `gpu_bandwidth` over the device's copy bandwidth.
    pub share_of_copy_bandwidth: Option<f64>,
    /// The peer's GFLOP/s on the same shape (with `--peer`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peer_gflops: Option<f64>,
    /// The CPU's GFLOP/s over the peer's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ratio_to_peer: Option<f64>,
}

/// Another library's timings of the same shapes, as
/// `benches/reference/faiss_bmu.py` writes them (`bench-bmu --peer FILE`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PeerResults {
    /// What was measured (`FAISS IndexFlatL2, k = 2`).
    pub peer: String,
    /// Its version.
    pub version: String,
    /// Threads it ran on.
    pub threads: usize,
    /// One entry per network size.
    pub sizes: Vec<PeerSize>,
}

/// A peer's timing of one shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PeerSize {
    /// Neurons (indexed vectors).
    pub neurons: usize,
    /// Values per vector.
    pub dim: usize,
    /// Queries of the batch.
    pub queries: usize,
    /// Seconds for the batch (best of its repeats).
    pub seconds: f64,
    /// 2 x dim x neurons x queries / seconds / 1e9.
    pub gflops: f64,
}

impl PeerResults {
    /// Reads a peer's file and checks it against what this run measures:
    /// every size the run measures must be there, with the run's dim and
    /// queries, and a positive time.
    pub fn read(path: &Path, config: &BenchConfig) -> Result<PeerResults> {
        let text = std::fs::read_to_string(path).map_err(|source| BenchError::PeerIo {
            path: path.to_owned(),
            source,
        })?;
        let peer: PeerResults =
            serde_json::from_str(&text).map_err(|source| BenchError::PeerFormat {
                path: path.to_owned(),
                source,
            })?;
        let mismatch = |message: String| BenchError::PeerMismatch {
            path: path.to_owned(),
            message,
        };
        for &n in &config.sizes {
            let Some((i, s)) = peer.sizes.iter().enumerate().find(|(_, s)| s.neurons == n) else {
                return Err(mismatch(format!(
                    "field `sizes`: no entry for {n} neurons, which this run measures"
                )));
            };
            for (field, value, want) in [
                ("dim", s.dim, config.dim),
                ("queries", s.queries, config.queries),
            ] {
                if value != want {
                    return Err(mismatch(format!(
                        "field `sizes[{i}].{field}` = {value}: this run measures {want}"
                    )));
                }
            }
            if !(s.seconds.is_finite() && s.seconds > 0.0) {
                return Err(mismatch(format!(
                    "field `sizes[{i}].seconds` = {}: must be a positive time",
                    s.seconds
                )));
            }
        }
        Ok(peer)
    }

    /// The peer's time for a batch against `neurons`.
    fn seconds(&self, neurons: usize) -> Option<f64> {
        self.sizes
            .iter()
            .find(|s| s.neurons == neurons)
            .map(|s| s.seconds)
    }
}

/// The whole benchmark.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BenchResults {
    /// The CPU and its threads.
    pub cpu: String,
    /// The GPU adapter, if one was found.
    pub adapter: Option<String>,
    /// Whether that adapter is a CPU driver (lavapipe and the like).
    pub adapter_is_cpu_driver: bool,
    /// Why there is no GPU figure, if there is none.
    pub gpu_missing: Option<String>,
    /// Device-to-device copy bandwidth, bytes per second.
    pub copy_bandwidth: Option<f64>,
    /// Values per vector.
    pub dim: usize,
    /// Queries per batch.
    pub queries: usize,
    /// One entry per network size.
    pub sizes: Vec<SizeResult>,
    /// The smallest measured size at which the GPU was faster.
    pub crossover_neurons: Option<usize>,
    /// The peer compared with: what, its version and threads.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peer: Option<String>,
}

fn random(n: usize, rng: &mut ChaCha8Rng) -> Vec<f32> {
    (0..n)
        .map(|_| (2.0 * affcore_components::perception::unit(rng) - 1.0) as f32)
        .collect()
}

fn best(repeats: usize, mut f: impl FnMut() -> Result<()>) -> Result<f64> {
    f()?; // warm-up: first touch, pipeline and cache set-up
    let mut best = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        f()?;
        best = best.min(t.elapsed().as_secs_f64());
    }
    Ok(best)
}

/// The CPU back-end's best time for one batch of `queries` against `w`.
fn cpu_seconds(
    w: &[f32],
    dim: usize,
    queries: &[f32],
    repeats: usize,
    kernel: Kernel,
) -> Result<f64> {
    let index = BatchIndex::new(w, dim, &[1.0], Distance::WeightedSumNorm)?.with_kernel(kernel)?;
    best(repeats, || {
        search_parallel(&index, queries)?;
        Ok(())
    })
}

/// The GPU back-end's best time for one batch of `queries` against `w`,
/// where there is a GPU.
#[cfg(feature = "wgpu")]
fn gpu_seconds(
    gpu: Option<&std::sync::Arc<crate::backends::gpu::Gpu>>,
    w: &[f32],
    dim: usize,
    queries: &[f32],
    repeats: usize,
) -> Result<Option<f64>> {
    let Some(g) = gpu else {
        return Ok(None);
    };
    let layout = affcore_gwr::search::batch::Layout::new(dim, &[1.0], Distance::WeightedSumNorm)?;
    let n = w.len() / dim;
    let mut index = crate::backends::gpu::GpuIndex::new(std::sync::Arc::clone(g), layout, w, n)?;
    Ok(Some(best(repeats, || {
        index.search_prepared(queries)?;
        Ok(())
    })?))
}

/// The kernel asked for, or the fastest this CPU runs; one it cannot run
/// is the batched search's own error, naming the ones it can.
fn chosen_kernel(asked: Option<Kernel>) -> Result<Kernel> {
    let kernel = asked.unwrap_or_else(Kernel::best);
    if !kernel.supported() {
        return Err(BatchError::Unsupported(kernel).into());
    }
    Ok(kernel)
}

/// Runs the benchmark.
pub fn bench(config: &BenchConfig) -> Result<BenchResults> {
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(1, "bench-bmu"));
    let dim = config.dim;
    let largest = config.sizes.iter().copied().max().unwrap_or(2).max(2);
    let weights = random(largest * dim, &mut rng);
    let queries = random(config.queries * dim, &mut rng);
    let kernel = chosen_kernel(config.kernel)?;
    #[cfg(feature = "wgpu")]
    let (gpu, gpu_missing) = if config.gpu {
        match crate::backends::gpu::Gpu::open() {
            Ok(g) => (Some(std::sync::Arc::new(g)), None),
            Err(e) => (None, Some(e.to_string())),
        }
    } else {
        (None, Some("not asked for".to_owned()))
    };
    #[cfg(not(feature = "wgpu"))]
    let gpu_missing = Some("this build has no GPU back-end (the `wgpu` feature is off)".to_owned());
    #[cfg(feature = "wgpu")]
    let copy_bandwidth = match &gpu {
        Some(g) => Some(g.copy_bandwidth((largest * dim * 4) as u64, config.repeats.max(3))?),
        None => None,
    };
    #[cfg(not(feature = "wgpu"))]
    let copy_bandwidth: Option<f64> = None;
    let mut sizes = Vec::new();
    for &n in &config.sizes {
        let n = n.max(2);
        let w = &weights[..n * dim];
        let work = config.queries as f64 * n as f64 * dim as f64;
        let flops = |s: f64| 2.0 * work / s / 1e9;
        let floor_bytes = (n * dim * 4 + config.queries * dim * 4 + config.queries * 16) as f64;
        let cpu_seconds = if config.cpu {
            Some(cpu_seconds(w, dim, &queries, config.repeats, kernel)?)
        } else {
            None
        };
        #[cfg(feature = "wgpu")]
        let gpu_seconds = gpu_seconds(gpu.as_ref(), w, dim, &queries, config.repeats)?;
        #[cfg(not(feature = "wgpu"))]
        let gpu_seconds: Option<f64> = None;
        let gpu_bandwidth = gpu_seconds.map(|s| floor_bytes / s);
        let cpu_gflops = cpu_seconds.map(flops);
        // Counted as the CPU's are, from the peer's time.
        let peer_gflops = config.peer.as_ref().and_then(|p| p.seconds(n)).map(flops);
        sizes.push(SizeResult {
            neurons: n,
            work,
            cpu_seconds,
            cpu_gflops,
            gpu_seconds,
            gpu_gflops: gpu_seconds.map(flops),
            floor_bytes,
            gpu_bandwidth,
            share_of_copy_bandwidth: gpu_bandwidth.zip(copy_bandwidth).map(|(a, c)| a / c),
            peer_gflops,
            ratio_to_peer: cpu_gflops.zip(peer_gflops).map(|(a, b)| a / b),
        });
    }
    let crossover_neurons = sizes
        .iter()
        .find(|s| matches!((s.cpu_seconds, s.gpu_seconds), (Some(c), Some(g)) if g < c))
        .map(|s| s.neurons);
    #[cfg(feature = "wgpu")]
    let (adapter, adapter_is_cpu_driver) = match &gpu {
        Some(g) => (Some(g.adapter()), g.is_cpu_driver()),
        None => (None, false),
    };
    #[cfg(not(feature = "wgpu"))]
    let (adapter, adapter_is_cpu_driver) = (None, false);
    Ok(BenchResults {
        cpu: cpu_name(kernel),
        adapter,
        adapter_is_cpu_driver,
        gpu_missing,
        copy_bandwidth,
        dim,
        queries: config.queries,
        sizes,
        crossover_neurons,
        peer: config
            .peer
            .as_ref()
            .map(|p| format!("{} {}, {} thread(s)", p.peer, p.version, p.threads)),
    })
}

/// The results as a table.
pub fn table(r: &BenchResults) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "CPU: {}", r.cpu);
    match (&r.adapter, &r.gpu_missing) {
        (Some(a), _) => {
            let _ = writeln!(
                s,
                "GPU: {a}{}",
                if r.adapter_is_cpu_driver {
                    " -- a CPU driver: its figures are not a GPU's"
                } else {
                    ""
                }
            );
        }
        (None, Some(why)) => {
            let _ = writeln!(s, "GPU: none ({why})");
        }
        (None, None) => {}
    }
    if let Some(c) = r.copy_bandwidth {
        let _ = writeln!(s, "device copy bandwidth: {:.1} GB/s", c / 1e9);
    }
    let _ = writeln!(s, "{} queries of {} values a batch", r.queries, r.dim);
    if let Some(p) = &r.peer {
        let _ = writeln!(s, "peer: {p}");
    }
    let _ = write!(
        s,
        "{:>9} {:>11} {:>9} {:>11} {:>9} {:>10} {:>9}",
        "neurons", "cpu ms", "GFLOP/s", "gpu ms", "GFLOP/s", "GB/s", "of copy"
    );
    let _ = writeln!(
        s,
        "{}",
        if r.peer.is_some() {
            format!(" {:>12} {:>8}", "peer GFLOP/s", "cpu/peer")
        } else {
            String::new()
        }
    );
    let ms = |v: Option<f64>| v.map_or("-".to_owned(), |x| format!("{:.2}", 1e3 * x));
    let num =
        |v: Option<f64>, scale: f64| v.map_or("-".to_owned(), |x| format!("{:.1}", x / scale));
    for z in &r.sizes {
        let _ = write!(
            s,
            "{:>9} {:>11} {:>9} {:>11} {:>9} {:>10} {:>9}",
            z.neurons,
            ms(z.cpu_seconds),
            num(z.cpu_gflops, 1.0),
            ms(z.gpu_seconds),
            num(z.gpu_gflops, 1.0),
            z.gpu_bandwidth
                .map_or("-".to_owned(), |x| format!("{:.2}", x / 1e9)),
            z.share_of_copy_bandwidth
                .map_or("-".to_owned(), |x| format!("{:.1} %", 100.0 * x)),
        );
        let _ = writeln!(
            s,
            "{}",
            if r.peer.is_some() {
                format!(
                    " {:>12} {:>8}",
                    num(z.peer_gflops, 1.0),
                    z.ratio_to_peer
                        .map_or("-".to_owned(), |x| format!("{x:.2}"))
                )
            } else {
                String::new()
            }
        );
    }
    match (r.crossover_neurons, r.adapter.is_some()) {
        (Some(n), _) => {
            let _ = writeln!(s, "crossover: the GPU is faster from {n} neurons");
        }
        (None, true) => {
            let _ = writeln!(s, "crossover: the GPU was slower at every size measured");
        }
        (None, false) => {}
    }
    s
}

/// The CPU as `results.json` names it: model and worker threads.
pub fn cpu_name(kernel: Kernel) -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|info| {
            info.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_owned())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_owned());
    format!(
        "{model}, {} thread(s), {kernel} kernel",
        rayon::current_num_threads()
    )
}
