//! The batched BMU search in the engine: its parallel search, batched
//! training through the CPU back-end, the Perception-GWR's dense features,
//! and `affcore gwr bench-bmu`. The batched search's own tests against the
//! direct search sit beside it in `affcore-gwr`.

use affcore_gwr::Distance;
use affcore_gwr::search::batch::{BatchError, BatchIndex, Kernel};
use affcore_gwr::search::kernel::winners;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

pub fn random(n: usize, rng: &mut ChaCha8Rng) -> Vec<f32> {
    (0..n)
        .map(|_| (2.0 * affcore_components::perception::unit(rng) - 1.0) as f32)
        .collect()
}

pub fn alphas(rows: usize) -> Vec<f32> {
    // The Gamma-GWR's decaying context weights, normalised.
    let raw: Vec<f32> = (0..rows).map(|k| (-(k as f32)).exp()).collect();
    let sum: f32 = raw.iter().sum();
    raw.iter().map(|a| a / sum).collect()
}

#[test]
fn the_parallel_search_gives_the_one_thread_results() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (neurons, dim, queries) = (700, 40, 1000);
    let w = random(neurons * dim, &mut rng);
    let index = BatchIndex::new(&w, dim, &[1.0], Distance::WeightedSumNorm).expect("index");
    let q = index
        .prepare(&random(queries * dim, &mut rng))
        .expect("queries");
    let one = index.search(&q).expect("search");
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a pool");
        let many = pool
            .install(|| affcore::backends::bmu::search_parallel(&index, &q))
            .expect("search");
        assert_eq!(many, one, "{threads} threads");
    }
}

/// Batched training with the CPU back-end builds the network sequential
/// training builds, bit for bit, under both presets (the paper's removes
/// isolated neurons mid-batch, which renumbers the snapshot), and pushes
/// only changed neurons between batches.
#[test]
fn batched_training_equals_sequential_training() {
    use affcore::backends::bmu::CpuSearch;
    use affcore_gwr::bulk::{BatchPlan, BulkError, train_batched};
    use affcore_gwr::{GwrParams, Preset, Samples, TrainConfig, train};
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let data = Samples::new(5, random(5 * 4000, &mut rng)).expect("samples");
    for preset in [Preset::Reference, Preset::Paper] {
        let params = GwrParams {
            habituation_threshold: 0.3,
            // Short-lived edges under the paper's per-step pruning isolate
            // neurons (about 130 of 550 here), whose removal renumbers the
            // snapshot mid-batch.
            activation_threshold: if preset == Preset::Paper { 0.6 } else { 0.92 },
            max_age: if preset == Preset::Paper { 1 } else { 30 },
            options: preset.options(),
            ..GwrParams::reference()
        };
        let config = TrainConfig {
            epochs: 2,
            shuffle: true,
            seed: 3,
            ..TrainConfig::default()
        };
        let (want, want_epochs) = train(params, 0, &data, &config, |_| {}).expect("sequential");
        for plan in [
            BatchPlan {
                neurons_per_sample: 2,
                max_batch: 500,
            },
            BatchPlan {
                neurons_per_sample: 16,
                max_batch: 32,
            },
        ] {
            let mut search = CpuSearch::default();
            let (got, epochs, stats) =
                train_batched(params, 0, &data, &config, plan, &mut search, |_| {})
                    .expect("batched");
            let what = format!("{preset:?} {plan:?} {stats:?}");
            assert!(stats.batched > 1000, "{what}");
            assert!(stats.updated_neurons > 0, "{what}");
            assert_eq!(stats.steps, 8000, "{what}");
            assert_eq!(got.weights(), want.weights(), "{what}");
            assert_eq!(got.edges(), want.edges(), "{what}");
            assert_eq!(got.habituation(), want.habituation(), "{what}");
            assert_eq!(epochs, want_epochs, "{what}");
            if preset == Preset::Paper {
                assert!(stats.loads > 1, "removals force full loads: {what}");
            }
        }
    }
    let gamma = GwrParams {
        contexts: 2,
        ..GwrParams::reference()
    };
    let refused = train_batched(
        gamma,
        0,
        &data,
        &TrainConfig::default(),
        BatchPlan::default(),
        &mut CpuSearch::default(),
        |_| {},
    );
    assert!(matches!(refused, Err(BulkError::Contexts(2))));
}

/// 20,000 neurons and 600 queries of the synthetic affect features: dense,
/// far from the origin, where a dot-product form cancels and a partial
/// search is caught at once.
pub fn dense_features() -> (Vec<f32>, Vec<f32>) {
    use affcore_components::perception::{FeatureSpace, labelled_features};
    let space = FeatureSpace::new(11);
    let (w, _) = labelled_features(&space, 0, 24, 20_000, 5);
    let (q, _) = labelled_features(&space, 100, 24, 600, 6);
    let f32s = |v: Vec<f64>| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
    (f32s(w), f32s(q))
}

/// Asserts that every query's BMU in `got` is the direct search's.
pub fn assert_direct_bmus(got: &[affcore_gwr::Winners<f32>], w: &[f32], q: &[f32]) {
    use affcore_components::perception::FEATURE_DIM;
    let wrong: Vec<String> = got
        .iter()
        .enumerate()
        .filter_map(|(i, g)| {
            let x = &q[i * FEATURE_DIM..(i + 1) * FEATURE_DIM];
            let want = winners(w, FEATURE_DIM, x, &[1.0], Distance::WeightedSumNorm);
            (g.b != want.b).then(|| {
                format!(
                    "query {i}: {} ({}) for {} ({})",
                    g.b, g.d_b, want.b, want.d_b
                )
            })
        })
        .collect();
    assert!(
        wrong.is_empty(),
        "{} of {} differ: {:?}",
        wrong.len(),
        got.len(),
        &wrong[..wrong.len().min(5)]
    );
}

/// On the synthetic affect features the batched search finds the direct
/// search's winners: the dot-product form's cancellation must not pick
/// other candidates.
#[test]
fn batched_winners_match_on_dense_offset_features() {
    use affcore_components::perception::FEATURE_DIM;
    let (w, q) = dense_features();
    let index = BatchIndex::new(&w, FEATURE_DIM, &[1.0], Distance::WeightedSumNorm).expect("index");
    let got = index
        .search(&index.prepare(&q).expect("queries"))
        .expect("search");
    assert_direct_bmus(&got, &w, &q);
}

/// `affcore gwr bench-bmu` on the CPU alone, one thread, a 64-neuron
/// network of 8 values and one repeat of 16 queries, with `extra` after.
fn bench_bmu(dir: &std::path::Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "gwr",
        "bench-bmu",
        "--backend",
        "cpu",
        "--threads",
        "1",
        "--sizes",
        "64",
        "--dim",
        "8",
        "--queries",
        "16",
        "--repeats",
        "1",
    ];
    args.extend_from_slice(extra);
    crate::cli::affcore(&args, dir)
}

/// A kernel is taken only where the CPU runs it, and the fastest it runs
/// is the default; `gwr bench-bmu --kernel` times the one asked for and
/// names it, and refuses one that is not a kernel.
#[test]
fn kernels_are_chosen_by_what_the_cpu_runs() {
    let w = random(64 * 8, &mut ChaCha8Rng::seed_from_u64(3));
    let index = BatchIndex::new(&w, 8, &[1.0], Distance::WeightedSumNorm).expect("index");
    assert_eq!(index.kernel(), Kernel::best());
    assert!(Kernel::best().supported() && Kernel::Portable.supported());
    for kernel in Kernel::ALL {
        assert_eq!(kernel.name().parse::<Kernel>(), Ok(kernel));
        match index.clone().with_kernel(kernel) {
            Ok(other) => assert!(kernel.supported() && other.kernel() == kernel),
            Err(e) => {
                assert!(!kernel.supported());
                assert_eq!(e, BatchError::Unsupported(kernel));
                assert!(e.to_string().contains(kernel.name()), "{e}");
            }
        }
    }
    let dir = crate::common::temp_dir("bench-kernel");
    let bench = |kernel: &str| bench_bmu(&dir, &["--kernel", kernel]);
    let out = crate::cli::ok(&bench("portable"));
    assert!(out.contains("portable kernel"), "{out}");
    let bad = bench("sse");
    assert!(!bad.status.success());
    let e = String::from_utf8_lossy(&bad.stderr);
    assert!(e.contains("`sse` is not a kernel"), "{e}");
}

/// `gwr bench-bmu --peer`: a peer's timings of the same shapes give its
/// GFLOP/s and the CPU's ratio to them; a peer's file that does not match
/// the run is refused, naming the file and the field.
#[test]
fn bench_bmu_compares_with_a_peer_of_the_same_shapes() {
    use affcore::backends::bench::BenchResults;
    let dir = crate::common::temp_dir("bench-peer");
    let peer = |dim: usize, sizes: &str| {
        format!(
            "{{\"peer\": \"FAISS IndexFlatL2, k = 2\", \"version\": \"1.0\", \"threads\": 1, \
             \"sizes\": [{{\"neurons\": {sizes}, \"dim\": {dim}, \"queries\": 16, \
             \"seconds\": 0.001, \"gflops\": 0.016384}}]}}"
        )
    };
    std::fs::write(dir.join("peer.json"), peer(8, "64")).expect("writes");
    let run = |file: &str| bench_bmu(&dir, &["--json", "--peer", file]);
    let out = crate::cli::ok(&run("peer.json"));
    let r: BenchResults = serde_json::from_str(&out).expect("bench-bmu's JSON");
    assert_eq!(
        r.peer.as_deref(),
        Some("FAISS IndexFlatL2, k = 2 1.0, 1 thread(s)")
    );
    let size = &r.sizes[0];
    let peer_gflops = 2.0 * 8.0 * 64.0 * 16.0 / 0.001 / 1e9;
    assert!((size.peer_gflops.expect("the peer's GFLOP/s") - peer_gflops).abs() < 1e-12);
    let ratio = size.ratio_to_peer.expect("a ratio");
    assert!((ratio - size.cpu_gflops.expect("the CPU's GFLOP/s") / peer_gflops).abs() < 1e-9);
    for (name, text, says) in [
        (
            "dim.json",
            peer(4, "64"),
            "field `sizes[0].dim` = 4: this run measures 8",
        ),
        (
            "size.json",
            peer(8, "65"),
            "field `sizes`: no entry for 64 neurons",
        ),
        (
            "junk.json",
            "{\"peer\": 1}".to_owned(),
            "not a peer's results file",
        ),
    ] {
        std::fs::write(dir.join(name), text).expect("writes");
        let out = run(name);
        assert!(!out.status.success(), "{name}");
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(e.contains(name) && e.contains(says), "{name}: {e}");
    }
}
