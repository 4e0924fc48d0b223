//! Benchmarks of the GWR hot paths (run with `cargo bench --bench gwr`).
//!
//! - `bmu_search`: best and second-best unit, 458 neurons x 200 dims (the
//!   Perception-GWR's size) and 2-d inputs with K = 5 and K = 10 (100
//!   neurons, and 12 with K = 10: a mood's size), for
//!   queries around the neurons (as a network's own data meets it);
//!   `bmu_search_far`: the 458 x 200 map for queries far from every
//!   neuron, where the search's lower bounds prune nothing.
//! - `stream_weights`: summing the same weight buffer once with independent
//!   chains, the floor that a search streaming its weights from cache
//!   cannot beat.
//! - `train_step`: one full learning step (context, search, aging, update,
//!   pruning, removal) without a World, and the same step through the ECS
//!   schedule, whose difference is the ECS bookkeeping per step.
//! - `train_perception_size`: training on 20,000 samples x 200 dims for 50
//!   epochs with the paper preset, the Perception-GWR's workload.
//! - `crowd_tick`: one tick of 1,000 small online Gamma-GWRs (2-d, K = 10,
//!   mood-sized), each learning one sample: the parallel path across
//!   networks. Run it with `AFFCORE_BENCH_THREADS=1` and `=2` to compare.
//!
//! The networks are fixed (a_T = 0 never inserts), so every iteration does
//! the same work.

use std::hint::black_box;

use affcore_components::ecs::{GwrNetwork, SampleQueue};
use affcore_components::fault::Fault;
use affcore_gwr::datasets::gaussian_blobs;
use affcore_gwr::{GwrParams, Network, PaperModel, Samples, TrainConfig, train};
use bevy_ecs::message::Messages;
use bevy_ecs::schedule::{IntoScheduleConfigs, Schedule, SingleThreadedExecutor};
use bevy_ecs::world::World;
use divan::Bencher;

fn main() {
    // One thread unless AFFCORE_BENCH_THREADS says otherwise (`crowd_tick`
    // compares 1 and 2).
    let threads = std::env::var("AFFCORE_BENCH_THREADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    affcore::engine::threads::init_threads(Some(threads));
    divan::main();
}

/// (neurons, dim, contexts) of each benchmarked shape.
/// The last is a mood's size at a session's peak (12.7 neurons in the
/// crowd's census).
const SHAPES: [(usize, usize, usize); 4] = [(458, 200, 0), (100, 2, 5), (100, 2, 10), (12, 2, 10)];

fn fixed_network(neurons: usize, dim: usize, contexts: usize) -> Network<f32> {
    fixed_network_of(PaperModel::PerceptionGwr, neurons, dim, contexts, 1)
}

/// A fixed network with `model`'s parameters (a_T = 0: it never inserts) and
/// weights drawn with `seed`.
fn fixed_network_of(
    model: PaperModel,
    neurons: usize,
    dim: usize,
    contexts: usize,
    seed: u64,
) -> Network<f32> {
    let params = GwrParams {
        contexts,
        activation_threshold: 0.0,
        ..model.params()
    };
    let rows = contexts + 1;
    let weights: Vec<f32> = gaussian_blobs(16, neurons * rows, dim, 0.1, seed)
        .into_iter()
        .map(|v| v as f32)
        .collect();
    let edges: Vec<(u32, u32, u64)> = (1..neurons as u32).map(|i| (i - 1, i, 0)).collect();
    Network::from_parts(
        params,
        dim,
        0,
        weights,
        vec![1.0; neurons],
        Vec::new(),
        &edges,
        vec![0.0; rows * dim],
    )
    .expect("a valid network")
}

/// `n` queries around the fixed networks' neurons (the same 16 centres,
/// new points), as a network's own data meets it.
fn queries(dim: usize, n: usize) -> Vec<Vec<f32>> {
    let all = gaussian_blobs(16, 4096 + n, dim, 0.1, 1);
    all[4096 * dim..]
        .chunks_exact(dim)
        .map(|c| c.iter().map(|&v| v as f32).collect())
        .collect()
}

/// `n` queries around 16 other centres, far from every neuron of the
/// fixed networks.
fn far_queries(dim: usize, n: usize) -> Vec<Vec<f32>> {
    gaussian_blobs(16, n, dim, 0.1, 2)
        .chunks_exact(dim)
        .map(|c| c.iter().map(|&v| v as f32).collect())
        .collect()
}

fn shape_name(shape: &(usize, usize, usize)) -> String {
    format!("{}x{}_K{}", shape.0, shape.1, shape.2)
}

fn shape_of(name: &str) -> (usize, usize, usize) {
    *SHAPES
        .iter()
        .find(|s| shape_name(s) == name)
        .expect("a benchmarked shape")
}

#[divan::bench(args = SHAPES.iter().map(shape_name))]
fn bmu_search(bencher: Bencher, shape: &str) {
    let (n, dim, k) = shape_of(shape);
    search_with(bencher, fixed_network(n, dim, k), queries(dim, 64));
}

/// The search of the Perception-GWR-sized map for queries far from all
/// its neurons, where the lower bounds prune nothing.
#[divan::bench]
fn bmu_search_far(bencher: Bencher) {
    search_with(bencher, fixed_network(458, 200, 0), far_queries(200, 64));
}

fn search_with(bencher: Bencher, net: Network<f32>, qs: Vec<Vec<f32>>) {
    let contexts: Vec<Vec<f32>> = qs
        .iter()
        .map(|x| {
            let mut g = Vec::new();
            net.global_context(x, &mut g);
            g
        })
        .collect();
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % contexts.len();
        black_box(net.find_winners(black_box(&contexts[i])))
    });
}

/// Sums the buffer in sixteen independent 8-lane chains, so that the
/// adds' latency is hidden and the loads alone set the pace.
#[inline(always)]
fn sum_all(weights: &[f32]) -> [[f32; 8]; 16] {
    let (chunks, _) = weights.as_chunks::<128>();
    let mut acc = [[0f32; 8]; 16];
    for c in chunks {
        let (groups, _) = c.as_chunks::<8>();
        for j in 0..16 {
            for l in 0..8 {
                acc[j][l] += groups[j][l];
            }
        }
    }
    acc
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
fn sum_all_avx512(weights: &[f32]) -> [[f32; 8]; 16] {
    sum_all(weights)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sum_all_avx2(weights: &[f32]) -> [[f32; 8]; 16] {
    sum_all(weights)
}

/// Reads the 458 x 200 weights once (all but the last 80 values) with the
/// widest vectors the CPU has: the cache-bandwidth floor under a search of
/// that map.
#[divan::bench]
fn stream_weights(bencher: Bencher) {
    let net = fixed_network(458, 200, 0);
    let weights = net.weights();
    bencher.bench_local(|| {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: AVX-512F (and so AVX2) is present, checked on the line above.
            return black_box(unsafe { sum_all_avx512(black_box(weights)) });
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is present, checked on the line above.
            return black_box(unsafe { sum_all_avx2(black_box(weights)) });
        }
        black_box(sum_all(black_box(weights)))
    });
}

#[divan::bench(args = SHAPES.iter().map(shape_name))]
fn train_step(bencher: Bencher, shape: &str) {
    let (n, dim, k) = shape_of(shape);
    let mut net = fixed_network(n, dim, k);
    let qs = queries(dim, 64);
    let mut g = Vec::new();
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % qs.len();
        black_box(net.step(&qs[i], &mut g).expect("steps"))
    });
}

/// The systems by which online networks learn in a session's Remember and
/// Feel phases: each drains its queue through `Network::step`, then the
/// neuron entities follow. Run once, so the neurons have their entities.
fn online_schedule(world: &mut World) -> Schedule {
    world.init_resource::<Messages<Fault>>();
    // Chained systems: the single-threaded executor, as the session schedule
    // uses (the multi-threaded one adds about 10 us a run here).
    let mut schedule = Schedule::default();
    schedule.set_executor(SingleThreadedExecutor::new());
    schedule.add_systems(
        (
            affcore_systems::gwr::learn_sample_queues::<f32>,
            affcore_systems::gwr::sync_neuron_entities::<f32>,
        )
            .chain(),
    );
    schedule.run(world);
    schedule
}

#[divan::bench(args = SHAPES.iter().map(shape_name))]
fn train_step_ecs(bencher: Bencher, shape: &str) {
    let (n, dim, k) = shape_of(shape);
    let mut world = World::new();
    let entity = world
        .spawn((
            GwrNetwork::from_network(fixed_network(n, dim, k)),
            SampleQueue::<f32>::default(),
        ))
        .id();
    let mut schedule = online_schedule(&mut world);
    let qs = queries(dim, 64);
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % qs.len();
        if let Some(mut queue) = world.get_mut::<SampleQueue<f32>>(entity) {
            queue.push(&qs[i]);
        }
        schedule.run(&mut world);
    });
}

#[divan::bench(sample_count = 1, sample_size = 1)]
fn train_perception_size(bencher: Bencher) {
    let data = perception_size_data();
    let config = TrainConfig {
        epochs: 50,
        ..TrainConfig::default()
    };
    bencher.bench_local(|| {
        let (net, _) = train(
            PaperModel::PerceptionGwr.params(),
            0,
            &data,
            &config,
            |_| {},
        )
        .expect("trains");
        eprintln!(
            "perception-size map: {} neurons, {} edges",
            net.len(),
            net.edge_count()
        );
        black_box(net)
    });
}

/// The same training through the ECS schedule (what `affcore gwr train` runs).
#[divan::bench(sample_count = 1, sample_size = 1)]
fn train_perception_size_ecs(bencher: Bencher) {
    let data = std::sync::Arc::new(perception_size_data());
    bencher.bench_local(|| {
        let job = affcore::engine::training::TrainJob {
            name: "perception".into(),
            params: PaperModel::PerceptionGwr.params(),
            label_dim: 0,
            data: std::sync::Arc::clone(&data),
            config: TrainConfig {
                epochs: 50,
                ..TrainConfig::default()
            },
        };
        black_box(affcore::engine::training::train_in_world(vec![job], |_, _| {}).expect("trains"))
    });
}

/// 20,000 samples of 200 dims in 150 Gaussian blobs (spread 0.04): under the
/// paper preset's Perception-GWR row this grows to about 450 neurons, the
/// size the paper reports (458) for its real features.
fn perception_size_data() -> Samples<f32> {
    let values: Vec<f32> = gaussian_blobs(150, 20_000, 200, 0.04, 3)
        .into_iter()
        .map(|v| v as f32)
        .collect();
    Samples::new(200, values).expect("rows")
}

/// One tick of 1,000 online mood-sized networks (2-d, K = 10, 40 neurons),
/// each with one queued sample.
#[divan::bench]
fn crowd_tick(bencher: Bencher) {
    const NETWORKS: usize = 1000;
    let mut world = World::new();
    let entities: Vec<_> = (0..NETWORKS)
        .map(|i| {
            // Each network its own weights, so the work is not identical.
            let net = fixed_network_of(PaperModel::Mood, 40, 2, 10, 100 + i as u64);
            world
                .spawn((GwrNetwork::from_network(net), SampleQueue::<f32>::default()))
                .id()
        })
        .collect();
    let mut schedule = online_schedule(&mut world);
    let qs = queries(2, 64);
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % qs.len();
        for &e in &entities {
            if let Some(mut queue) = world.get_mut::<SampleQueue<f32>>(e) {
                queue.push(&qs[i]);
            }
        }
        schedule.run(&mut world);
    });
}
