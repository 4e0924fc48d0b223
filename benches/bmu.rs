//! Batched BMU search on the CPU: a batch of 200-d queries against 458
//! neurons (the paper's Perception-GWR) and against 100,000, K = 0, the
//! reference distance. Run with `cargo bench --bench bmu`.
//!
//! Throughput is reported as queries per second (divan's items) and, on
//! standard error, as GFLOP/s counting the 2 x dim floating-point
//! operations of each query-neuron dot product (as nearest-neighbour
//! libraries count them; the norms and the candidate bookkeeping are on
//! top). `search_direct` is the one-query-at-a-time search of the training
//! step, for comparison.

use affcore_gwr::Distance;
use affcore_gwr::search::batch::BatchIndex;
use affcore_gwr::search::kernel::winners;
use divan::Bencher;
use divan::counter::ItemsCount;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

fn main() {
    divan::main();
}

const DIM: usize = 200;

fn random(n: usize, seed: u64) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| (2.0 * affcore_components::perception::unit(&mut rng) - 1.0) as f32)
        .collect()
}

fn queries_for(neurons: usize) -> usize {
    if neurons > 10_000 { 512 } else { 4096 }
}

#[divan::bench(args = [458, 4000, 100_000], sample_count = 10, sample_size = 1)]
fn search_batched(bencher: Bencher, neurons: usize) {
    let w = random(neurons * DIM, 1);
    let index = BatchIndex::new(&w, DIM, &[1.0], Distance::WeightedSumNorm).expect("index");
    let q = queries_for(neurons);
    let queries = index.prepare(&random(q * DIM, 2)).expect("queries");
    let start = std::time::Instant::now();
    let runs = 3;
    for _ in 0..runs {
        divan::black_box(index.search(&queries).expect("search"));
    }
    let seconds = start.elapsed().as_secs_f64() / runs as f64;
    eprintln!(
        "batched {q} x {neurons} x {DIM}: {:.1} GFLOP/s, {:.0} queries/s (one thread)",
        2.0 * (DIM * neurons * q) as f64 / seconds / 1e9,
        q as f64 / seconds
    );
    bencher
        .counter(ItemsCount::new(q))
        .bench_local(|| index.search(&queries).expect("search"));
}

#[divan::bench(args = [458, 100_000], sample_count = 10, sample_size = 1)]
fn search_direct(bencher: Bencher, neurons: usize) {
    let w = random(neurons * DIM, 1);
    let q = queries_for(neurons) / 4;
    let queries = random(q * DIM, 2);
    bencher.counter(ItemsCount::new(q)).bench_local(|| {
        queries
            .chunks_exact(DIM)
            .map(|x| winners(&w, DIM, x, &[1.0], Distance::WeightedSumNorm))
            .collect::<Vec<_>>()
    });
}

#[divan::bench(args = [100_000], sample_count = 5, sample_size = 1)]
fn search_batched_2_threads(bencher: Bencher, neurons: usize) {
    let w = random(neurons * DIM, 1);
    let index = BatchIndex::new(&w, DIM, &[1.0], Distance::WeightedSumNorm).expect("index");
    let q = queries_for(neurons);
    let queries = index.prepare(&random(q * DIM, 2)).expect("queries");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("a pool");
    bencher.counter(ItemsCount::new(q)).bench_local(|| {
        pool.install(|| affcore::backends::bmu::search_parallel(&index, &queries).expect("search"))
    });
}
