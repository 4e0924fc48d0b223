//! The GPU back-end against the CPU kernel, on whatever adapter wgpu finds
//! (in CI, Mesa's CPU Vulkan driver): the same winners except exact ties,
//! distances within 1e-5 relative, on several shapes, ragged batches and
//! K > 0; resident weights updated in place and grown; batched training on
//! the GPU equal to sequential training.
//!
//! Without an adapter these tests say so and pass, unless
//! `AFFCORE_REQUIRE_GPU=1` (set by CI, which installs the driver) makes a
//! missing adapter a failure.

#![cfg(feature = "wgpu")]

use std::sync::Arc;

use affcore::backends::bmu::GpuSearch;
use affcore::backends::gpu::{Gpu, GpuIndex, RaggedIndex};
use affcore_gwr::bulk::{BatchPlan, train_batched};
use affcore_gwr::search::batch::Layout;
use affcore_gwr::search::kernel::winners;
use affcore_gwr::{Distance, GwrParams, Preset, Samples, TrainConfig, Winners, train};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use crate::batch::{alphas, random};

fn gpu() -> Option<Arc<Gpu>> {
    static GPU: std::sync::OnceLock<Result<Arc<Gpu>, String>> = std::sync::OnceLock::new();
    let found = GPU.get_or_init(|| Gpu::open().map(Arc::new).map_err(|e| e.to_string()));
    match found {
        Ok(gpu) => Some(Arc::clone(gpu)),
        Err(e) => {
            assert!(
                std::env::var("AFFCORE_REQUIRE_GPU").as_deref() != Ok("1"),
                "AFFCORE_REQUIRE_GPU=1 but no adapter: {e}"
            );
            eprintln!("no GPU adapter, GPU parity not checked: {e}");
            None
        }
    }
}

/// Same winners as the direct search unless the two candidates are tied to
/// within `tol`; distances within 1e-5 relative.
fn agree(got: &Winners<f32>, want: &Winners<f32>, what: &str) {
    let close = |a: f32, b: f32| (a - b).abs() <= 1e-5 * b.abs().max(1e-6);
    assert!(
        close(got.d_b, want.d_b),
        "{what}: d_b {} vs {}",
        got.d_b,
        want.d_b
    );
    assert!(
        close(got.d_s, want.d_s),
        "{what}: d_s {} vs {}",
        got.d_s,
        want.d_s
    );
    if (want.d_s - want.d_b).abs() > 1e-5 * want.d_b.abs().max(1e-6) {
        assert_eq!((got.b, got.s), (want.b, want.s), "{what}");
    }
}

#[test]
fn batched_gpu_search_matches_the_cpu_kernel() {
    let Some(gpu) = gpu() else { return };
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    for &(neurons, dim, rows, queries) in &[
        (2, 1, 1, 3),
        (33, 200, 1, 65),
        (1000, 200, 1, 130),
        (257, 64, 1, 1),
        (101, 7, 3, 70),
        (300, 16, 11, 64),
    ] {
        for distance in [Distance::WeightedSumNorm, Distance::SquaredRows] {
            let a = alphas(rows);
            let w = random(neurons * rows * dim, &mut rng);
            let q = random(queries * rows * dim, &mut rng);
            let layout = Layout::new(dim, &a, distance).expect("layout");
            let mut index = GpuIndex::new(Arc::clone(&gpu), layout, &w, neurons).expect("index");
            let got = index.search(&q).expect("search");
            assert_eq!(got.len(), queries);
            for (i, g) in got.iter().enumerate() {
                let want = winners(
                    &w,
                    dim,
                    &q[i * rows * dim..(i + 1) * rows * dim],
                    &a,
                    distance,
                );
                agree(
                    g,
                    &want,
                    &format!("{neurons}x{dim} K={} {distance:?} query {i}", rows - 1),
                );
            }
        }
    }
}

#[test]
fn resident_weights_update_in_place_and_grow() {
    let Some(gpu) = gpu() else { return };
    let mut rng = ChaCha8Rng::seed_from_u64(32);
    let (dim, rows) = (24, 2);
    let a = alphas(rows);
    let stride = dim * rows;
    let mut w = random(40 * stride, &mut rng);
    let layout = Layout::new(dim, &a, Distance::WeightedSumNorm).expect("layout");
    // Capacity 40: the pushes below double the buffer twice.
    let mut index = GpuIndex::new(Arc::clone(&gpu), layout.clone(), &w, 40).expect("index");
    let before = index.uploaded_bytes();
    for i in [0usize, 7, 39] {
        let v = random(stride, &mut rng);
        w[i * stride..(i + 1) * stride].copy_from_slice(&v);
        index.set(i, &v).expect("set");
    }
    for _ in 0..100 {
        let v = random(stride, &mut rng);
        w.extend_from_slice(&v);
        index.push(&v).expect("push");
    }
    // Only the changed neurons went up: 103 neurons of dim values.
    assert_eq!(index.uploaded_bytes() - before, (103 * dim * 4) as u64);
    let q = random(50 * stride, &mut rng);
    let got = index.search(&q).expect("search");
    let mut fresh = GpuIndex::new(Arc::clone(&gpu), layout, &w, 140).expect("fresh");
    let again = fresh.search(&q).expect("fresh search");
    assert_eq!(got, again);
    for (i, g) in got.iter().enumerate() {
        let want = winners(
            &w,
            dim,
            &q[i * stride..(i + 1) * stride],
            &a,
            Distance::WeightedSumNorm,
        );
        agree(g, &want, &format!("query {i}"));
    }
}

#[test]
fn ragged_gpu_search_matches_one_search_per_network() {
    let Some(gpu) = gpu() else { return };
    let mut rng = ChaCha8Rng::seed_from_u64(33);
    for &(sessions, dim, rows, slot) in &[
        (1, 3, 1, 2),
        (150, 16, 2, 60),
        (70, 200, 1, 40),
        (65, 8, 11, 30),
    ] {
        let a = alphas(rows);
        let stride = dim * rows;
        let layout = Layout::new(dim, &a, Distance::WeightedSumNorm).expect("layout");
        let mut ragged =
            RaggedIndex::new(Arc::clone(&gpu), layout, sessions, slot).expect("ragged");
        let mut nets = Vec::new();
        for i in 0..sessions {
            let n = 2 + (i * 7) % (slot - 1);
            let w = random(n * stride, &mut rng);
            ragged.set_network(i, &w).expect("set");
            nets.push(w);
        }
        // A second round: some networks replaced, one grown.
        for i in (0..sessions).step_by(3) {
            let n = 2 + (i * 5 + 1) % (slot - 1);
            nets[i] = random(n * stride, &mut rng);
            ragged.set_network(i, &nets[i]).expect("reset");
        }
        let q = random(sessions * stride, &mut rng);
        let got = ragged.search(&q).expect("search");
        for (i, g) in got.iter().enumerate() {
            let want = winners(
                &nets[i],
                dim,
                &q[i * stride..(i + 1) * stride],
                &a,
                Distance::WeightedSumNorm,
            );
            agree(g, &want, &format!("session {i} of {sessions}"));
        }
    }
    let layout = Layout::new(4, &[1.0], Distance::WeightedSumNorm).expect("layout");
    let mut ragged = RaggedIndex::new(gpu, layout, 2, 5).expect("ragged");
    assert!(
        ragged.search(&[0.0; 8]).is_err(),
        "unset networks are refused"
    );
    assert!(
        ragged.set_network(0, &[0.0; 24]).is_err(),
        "6 neurons do not fit a slot of 5"
    );
}

#[test]
fn batched_training_on_the_gpu_equals_sequential_training() {
    let Some(gpu) = gpu() else { return };
    let mut rng = ChaCha8Rng::seed_from_u64(34);
    let data = Samples::new(6, random(6 * 3000, &mut rng)).expect("samples");
    let params = GwrParams {
        activation_threshold: 0.9,
        habituation_threshold: 0.3,
        max_age: 40,
        options: Preset::Paper.options(),
        ..GwrParams::reference()
    };
    let config = TrainConfig {
        epochs: 2,
        shuffle: true,
        seed: 5,
        ..TrainConfig::default()
    };
    let (want, _) = train(params, 0, &data, &config, |_| {}).expect("sequential");
    let plan = BatchPlan {
        neurons_per_sample: 4,
        max_batch: 64,
    };
    let mut search = GpuSearch::new(gpu, 16);
    let (got, _, stats) =
        train_batched(params, 0, &data, &config, plan, &mut search, |_| {}).expect("batched");
    assert!(stats.batched > 1000, "{stats:?}");
    assert_eq!(got.weights(), want.weights());
    assert_eq!(got.edges(), want.edges());
    assert_eq!(got.habituation(), want.habituation());
}

/// The same on the synthetic affect features (20,000 neurons: several
/// dispatch ranges).
#[test]
fn gpu_winners_match_on_dense_offset_features() {
    use affcore_components::perception::FEATURE_DIM;
    let Some(gpu) = gpu() else { return };
    let (w, q) = crate::batch::dense_features();
    let layout = Layout::new(FEATURE_DIM, &[1.0], Distance::WeightedSumNorm).expect("layout");
    let mut index = GpuIndex::new(gpu, layout, &w, 20_000).expect("index");
    let got = index.search(&q).expect("search");
    crate::batch::assert_direct_bmus(&got, &w, &q);
}

/// Networks longer than one dispatch's range are searched to their last
/// neuron (a driver's loop limit once cut the search short), in the batched
/// and the ragged search, with ragged networks ending in different ranges.
#[test]
fn networks_longer_than_one_dispatch_are_searched_in_full() {
    let Some(gpu) = gpu() else { return };
    let mut rng = ChaCha8Rng::seed_from_u64(35);
    let dim = 200;
    let layout = Layout::new(dim, &[1.0], Distance::WeightedSumNorm).expect("layout");
    for n in [6000usize, 20_000] {
        let w = random(n * dim, &mut rng);
        let mut index = GpuIndex::new(Arc::clone(&gpu), layout.clone(), &w, n).expect("index");
        let picks = [0, n / 2, n - 33, n - 1];
        let q: Vec<f32> = picks
            .iter()
            .flat_map(|&p| w[p * dim..(p + 1) * dim].iter().copied())
            .collect();
        let got = index.search(&q).expect("search");
        let found: Vec<(u32, f32)> = got.iter().map(|g| (g.b, g.d_b)).collect();
        let want: Vec<(u32, f32)> = picks.iter().map(|&p| (p as u32, 0.0)).collect();
        assert_eq!(found, want, "{n} neurons");
    }
    let sizes = [2usize, 400, 5000, 163];
    let mut ragged = RaggedIndex::new(Arc::clone(&gpu), layout, sizes.len(), 5000).expect("ragged");
    let mut q = Vec::new();
    let mut nets = Vec::new();
    for (i, &n) in sizes.iter().enumerate() {
        let w = random(n * dim, &mut rng);
        ragged.set_network(i, &w).expect("set");
        q.extend_from_slice(&w[(n - 1) * dim..n * dim]);
        nets.push(w);
    }
    let got = ragged.search(&q).expect("search");
    for (i, (g, &n)) in got.iter().zip(&sizes).enumerate() {
        assert_eq!(
            (g.b, g.d_b),
            ((n - 1) as u32, 0.0),
            "network {i} of {n} neurons"
        );
        let want = winners(
            &nets[i],
            dim,
            &q[i * dim..(i + 1) * dim],
            &[1.0],
            Distance::WeightedSumNorm,
        );
        agree(g, &want, &format!("network {i}"));
    }
}
