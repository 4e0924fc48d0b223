//! Properties that hold for any valid parameters and any input sequence.

use std::collections::BTreeSet;

use affcore_gwr::Real;
use affcore_gwr::search::kernel::collapse;
use affcore_gwr::{
    BmuOrder, ContextRule, Distance, EdgeAging, GwrOptions, GwrParams, IsolatedRemoval, Network,
    Pruning,
};
use proptest::prelude::*;

fn options() -> impl Strategy<Value = GwrOptions> {
    (
        prop_oneof![
            Just(Distance::WeightedSumNorm),
            Just(Distance::SquaredRows),
            Just(Distance::SumOfNorms)
        ],
        prop_oneof![Just(ContextRule::PreviousRows), Just(ContextRule::PaperEq3)],
        prop_oneof![Just(EdgeAging::EveryEdge), Just(EdgeAging::Marsland)],
        prop_oneof![Just(Pruning::EndOfEpoch), Just(Pruning::EveryStep)],
        prop_oneof![
            Just(IsolatedRemoval::EndOfTraining),
            Just(IsolatedRemoval::EveryStep),
            Just(IsolatedRemoval::Never)
        ],
        prop_oneof![
            Just(BmuOrder::HabituateThenAdapt),
            Just(BmuOrder::AdaptThenHabituate)
        ],
    )
        .prop_map(
            |(distance, context_rule, aging, pruning, isolated, bmu_order)| GwrOptions {
                distance,
                context_rule,
                aging,
                pruning,
                isolated,
                bmu_order,
            },
        )
}

fn params() -> impl Strategy<Value = GwrParams> {
    (
        0usize..4,
        0.3f64..0.999,
        0.05f64..0.95,
        0.05f64..0.9,
        1u32..20,
        prop::option::of(2usize..40),
        options(),
    )
        .prop_map(
            |(contexts, a_t, h_t, tau_b, max_age, max_nodes, options)| GwrParams {
                contexts,
                activation_threshold: a_t,
                habituation_threshold: h_t,
                tau_b,
                max_age,
                max_nodes,
                options,
                ..GwrParams::reference()
            },
        )
}

fn case() -> impl Strategy<Value = (GwrParams, usize, Vec<f64>, usize)> {
    (params(), 1usize..4, 1usize..3).prop_flat_map(|(p, dim, epochs)| {
        (
            Just(p),
            Just(dim),
            prop::collection::vec(-2.0f64..2.0, 2 * dim..120 * dim).prop_map(move |mut v| {
                v.truncate(v.len() / dim * dim);
                v
            }),
            Just(epochs),
        )
    })
}

fn assert_invariants<F: Real>(net: &Network<F>, params: &GwrParams) -> Result<(), TestCaseError> {
    let n = net.len();
    prop_assert!(n >= 2, "{n} neurons");
    if let Some(max) = params.max_nodes {
        prop_assert!(n <= max.max(2), "{n} neurons above max_nodes {max}");
    }
    let floor = F::from_f64(1.0 - 1.0 / params.kappa);
    for &h in net.habituation() {
        prop_assert!(
            h >= floor && h <= F::ONE,
            "habituation {h} outside [{floor}, 1]"
        );
    }
    prop_assert!(
        net.weights().iter().all(|w| w.is_finite()),
        "a weight is not finite"
    );
    let edges: BTreeSet<(u32, u32)> = net.edges().edges().iter().map(|e| (e.a, e.b)).collect();
    prop_assert_eq!(edges.len(), net.edge_count());
    let mut links = 0;
    for i in 0..n as u32 {
        let mut seen = BTreeSet::new();
        for j in net.edges().neighbours(i) {
            prop_assert!(
                (j as usize) < n && j != i,
                "edge {i}-{j} leaves the live neurons"
            );
            prop_assert!(seen.insert(j), "edge {i}-{j} twice");
            prop_assert!(
                edges.contains(&(i.min(j), i.max(j))),
                "edge {i}-{j} one-sided"
            );
            links += 1;
        }
    }
    prop_assert_eq!(links, 2 * edges.len(), "every edge is seen from both ends");
    // The collapsed rows follow the weights exactly: after every insertion,
    // adaptation and removal they are what the rows give.
    let searches_collapsed =
        params.contexts > 0 && params.options.distance == Distance::WeightedSumNorm;
    if searches_collapsed {
        let (dim, alphas) = (net.dim(), net.alphas());
        let mut r = vec![F::ZERO; dim];
        prop_assert_eq!(net.collapsed().len(), n * dim);
        for i in 0..n as u32 {
            collapse(net.neuron_rows(i), alphas, dim, &mut r);
            prop_assert!(
                net.collapsed()[i as usize * dim..][..dim] == r[..],
                "neuron {i}'s collapsed rows are stale"
            );
        }
    } else {
        prop_assert!(net.collapsed().is_empty());
    }
    Ok(())
}

fn run_case<F: Real>(
    params: GwrParams,
    dim: usize,
    values: &[f64],
    epochs: usize,
) -> Result<(), TestCaseError> {
    let samples: Vec<Vec<F>> = values
        .chunks_exact(dim)
        .map(|c| c.iter().map(|&v| F::from_f64(v)).collect())
        .collect();
    let mut net = Network::from_seeds(params, 0, &samples[0], &samples[1]).expect("valid");
    assert_invariants(&net, &params)?;
    let mut g = Vec::new();
    for epoch in 0..epochs {
        for x in &samples {
            net.step(x, &mut g).expect("finite input");
            assert_invariants(&net, &params)?;
        }
        net.end_epoch();
        if epoch + 1 == epochs {
            net.end_training();
        }
        assert_invariants(&net, &params)?;
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn any_sequence_keeps_the_map_valid((params, dim, values, epochs) in case()) {
        run_case::<f64>(params, dim, &values, epochs)?;
        run_case::<f32>(params, dim, &values, epochs)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// A Gamma-GWR under the reference distance searches on its collapsed
    /// rows: the same distances as the K + 1 rows give, to rounding, and the
    /// same winners wherever the two are not within rounding of a tie.
    #[test]
    fn collapsed_search_matches_the_rows(
        (neurons, dim, contexts) in (2usize..40, 1usize..70, 1usize..11),
        seed in 0u64..1000,
    ) {
        use affcore_gwr::search::kernel::winners;
        use affcore_gwr::datasets::gaussian_blobs;
        let params = GwrParams { contexts, ..GwrParams::reference() };
        let rows = contexts + 1;
        let weights: Vec<f64> = gaussian_blobs(3, neurons * rows, dim, 0.3, seed);
        let previous: Vec<f64> = gaussian_blobs(1, rows, dim, 0.3, seed + 1);
        let x: Vec<f64> = gaussian_blobs(1, 1, dim, 0.3, seed + 2);
        let net = Network::from_parts(
            params, dim, 0, weights, vec![1.0; neurons], Vec::new(), &[(0, 1, 0)], previous,
        ).expect("valid parts");
        let mut g = Vec::new();
        net.global_context(&x, &mut g);
        prop_assert_eq!(g.len(), (rows + 1) * dim);
        let collapsed = net.find_winners(&g);
        let full = winners(net.weights(), dim, &g[..rows * dim], net.alphas(), params.options.distance);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-3);
        prop_assert!(close(collapsed.d_b, full.d_b), "{} vs {}", collapsed.d_b, full.d_b);
        prop_assert!(close(collapsed.d_s, full.d_s), "{} vs {}", collapsed.d_s, full.d_s);
        if !close(full.d_b, full.d_s) {
            prop_assert_eq!(collapsed.b, full.b);
        }
    }

    /// The run-time-dispatched search (AVX-512, or AVX2 + FMA, where
    /// present) and the baseline build find the same units with
    /// bit-identical distances, in both precisions. The dimensions cover
    /// every split of a row (blocks of 32, up to three blocks of eight, a
    /// tail) and the Perception-GWR's 200.
    #[test]
    fn dispatched_search_matches_the_baseline_build(
        (neurons, dim, contexts) in (2usize..40, prop_oneof![1usize..70, Just(200usize)], 0usize..4),
        seed in 0u64..1000,
        distance in prop_oneof![Just(Distance::WeightedSumNorm), Just(Distance::SquaredRows), Just(Distance::SumOfNorms)],
    ) {
        use affcore_gwr::search::kernel::{winners, winners_baseline};
        use affcore_gwr::datasets::gaussian_blobs;
        let rows = contexts + 1;
        let weights = gaussian_blobs(3, neurons * rows, dim, 0.3, seed);
        let g = gaussian_blobs(1, rows, dim, 0.3, seed + 1);
        let alphas = GwrParams { contexts, ..GwrParams::reference() }.alphas();
        let a = winners(&weights, dim, &g, &alphas, distance);
        let b = winners_baseline(&weights, dim, &g, &alphas, distance);
        prop_assert_eq!((a.b, a.s), (b.b, b.s));
        prop_assert_eq!(a.d_b.to_bits(), b.d_b.to_bits());
        prop_assert_eq!(a.d_s.to_bits(), b.d_s.to_bits());
        let single = |v: &[f64]| v.iter().map(|&v| v as f32).collect::<Vec<f32>>();
        let (weights, g, alphas) = (single(&weights), single(&g), single(&alphas));
        let a = winners(&weights, dim, &g, &alphas, distance);
        let b = winners_baseline(&weights, dim, &g, &alphas, distance);
        prop_assert_eq!((a.b, a.s), (b.b, b.s));
        prop_assert_eq!(a.d_b.to_bits(), b.d_b.to_bits());
        prop_assert_eq!(a.d_s.to_bits(), b.d_s.to_bits());
    }
}

/// A search's winners and the bits of their distances (`f32` distances
/// widened exactly).
fn bits<F: Real>(w: &affcore_gwr::Winners<F>) -> (u32, u32, u64, u64) {
    (w.b, w.s, w.d_b.to_f64().to_bits(), w.d_s.to_f64().to_bits())
}

/// The dispatched search against the baseline build on many queries of
/// wide-ranging values, where a reordered rounding would show: 2-d rows
/// (sixteen or eight neurons a pass), the Perception-GWR's 200 and an odd
/// 45, in both precisions, networks of 257 and 37 neurons.
#[test]
fn dispatched_search_rounds_as_the_baseline_build_on_many_queries() {
    use affcore_gwr::search::kernel::{winners, winners_baseline};
    use rand_chacha::rand_core::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    for (dim, neurons, queries) in [
        (2, 257, 4000),
        (2, 37, 2000),
        (200, 37, 300),
        (200, 257, 300),
        (64, 100, 300),
        (45, 257, 300),
    ] {
        let mut draw = |n: usize| -> Vec<f64> {
            (0..n)
                .map(|_| rng.random::<f64>() * 10f64.powi(rng.random_range(-3..3)))
                .collect()
        };
        let weights = draw(neurons * dim);
        let single: Vec<f32> = weights.iter().map(|&v| v as f32).collect();
        for q in 0..queries {
            let x = draw(dim);
            for distance in [Distance::WeightedSumNorm, Distance::SquaredRows] {
                let a = winners(&weights, dim, &x, &[1.0], distance);
                let b = winners_baseline(&weights, dim, &x, &[1.0], distance);
                let what = format!("dim {dim}, {neurons} neurons, query {q}");
                assert_eq!(bits(&a), bits(&b), "{what}");
                let x: Vec<f32> = x.iter().map(|&v| v as f32).collect();
                let a = winners(&single, dim, &x, &[1.0], distance);
                let b = winners_baseline(&single, dim, &x, &[1.0], distance);
                assert_eq!(bits(&a), bits(&b), "{what} (f32)");
            }
        }
    }
}

/// The 2-d search of a small network (the moods' and the cores', one pass
/// of sixteen or eight neurons, whose winners come from the pass's vector
/// minimum) against the baseline build: 2 to 40 neurons with repeated
/// neurons and queries equal to one, where ties must go to the lower index,
/// and neurons at NaN, where the search falls back to the scan, in both
/// precisions.
#[test]
fn the_small_two_d_search_keeps_the_scans_winners_and_ties() {
    use affcore_gwr::search::kernel::{winners, winners_baseline};
    use rand_chacha::rand_core::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
    for neurons in 2..=40usize {
        for trial in 0..40 {
            // Values on a coarse grid, so that equal keys are common.
            let mut weights: Vec<f64> = (0..neurons * 2)
                .map(|_| f64::from(rng.random_range(-3i32..=3)) * 0.25)
                .collect();
            if trial % 8 == 7 {
                let at = rng.random_range(0..neurons);
                weights[2 * at + rng.random_range(0..2)] = f64::NAN;
            }
            let mut queries: Vec<[f64; 2]> = (0..6)
                .map(|_| {
                    [
                        0.25 * f64::from(rng.random_range(-4i32..=4)),
                        0.1 * rng.random::<f64>(),
                    ]
                })
                .collect();
            let of = rng.random_range(0..neurons);
            queries.push([weights[2 * of], weights[2 * of + 1]]);
            let single: Vec<f32> = weights.iter().map(|&v| v as f32).collect();
            for (q, x) in queries.iter().enumerate() {
                let what = format!("{neurons} neurons, trial {trial}, query {q}");
                for distance in [Distance::WeightedSumNorm, Distance::SquaredRows] {
                    let a = winners(&weights, 2, x, &[1.0], distance);
                    let b = winners_baseline(&weights, 2, x, &[1.0], distance);
                    assert_eq!(bits(&a), bits(&b), "{what}");
                    let x = [x[0] as f32, x[1] as f32];
                    let a = winners(&single, 2, &x, &[1.0f32], distance);
                    let b = winners_baseline(&single, 2, &x, &[1.0f32], distance);
                    assert_eq!(bits(&a), bits(&b), "{what} (f32)");
                }
            }
        }
    }
}

/// The two-pass search of large rows (bounds from the first 32 values,
/// then whole keys where a bound does not exceed the threshold) on
/// clustered 200-d maps, where most neurons are passed over, with
/// duplicated neurons and queries equal to a neuron, whose ties must go to
/// the lower index as in the one-pass search.
#[test]
fn the_pruned_search_keeps_the_winners_and_ties_of_the_full_one() {
    use affcore_gwr::datasets::gaussian_blobs;
    use affcore_gwr::search::kernel::{winners, winners_baseline};
    for (seed, neurons) in [(1u64, 300usize), (2, 33), (3, 1000)] {
        let dim = 200;
        let mut weights = gaussian_blobs(12, neurons, dim, 0.05, seed);
        // Neurons 5, 17 and the last repeat neuron 3; neuron 9 repeats 0.
        for (copy, of) in [(5, 3), (17, 3), (neurons - 1, 3), (9, 0)] {
            let row = weights[of * dim..(of + 1) * dim].to_vec();
            weights[copy * dim..(copy + 1) * dim].copy_from_slice(&row);
        }
        let mut queries = gaussian_blobs(12, 200, dim, 0.05, seed + 10);
        for of in [0, 3, 9, 17] {
            queries.extend_from_slice(&weights[of * dim..(of + 1) * dim]);
        }
        let single: Vec<f32> = weights.iter().map(|&v| v as f32).collect();
        for (q, x) in queries.chunks_exact(dim).enumerate() {
            let what = format!("seed {seed}, {neurons} neurons, query {q}");
            let a = winners(&weights, dim, x, &[1.0], Distance::WeightedSumNorm);
            let b = winners_baseline(&weights, dim, x, &[1.0], Distance::WeightedSumNorm);
            assert_eq!(bits(&a), bits(&b), "{what}");
            let x: Vec<f32> = x.iter().map(|&v| v as f32).collect();
            let a = winners(&single, dim, &x, &[1.0f32], Distance::WeightedSumNorm);
            let b = winners_baseline(&single, dim, &x, &[1.0f32], Distance::WeightedSumNorm);
            assert_eq!(bits(&a), bits(&b), "{what} (f32)");
        }
        // A query equal to neuron 3 has it and its first copy as winners.
        let x = &single[3 * dim..4 * dim];
        let w = winners(&single, dim, x, &[1.0f32], Distance::WeightedSumNorm);
        assert_eq!((w.b, w.s, w.d_b, w.d_s), (3, 5, 0.0, 0.0), "seed {seed}");
    }
}

/// Trains a network on `data` for `epochs` epochs in file order and, before
/// every step, holds its search to the baseline build's search of the rows
/// it compares (a GWR's weights, a Gamma-GWR's collapsed rows), bit for
/// bit, and its nearest weight to the kernel's. Returns the largest size
/// reached, the insertions and the removals.
fn search_as_the_baseline_through_training<F: Real>(
    params: GwrParams,
    dim: usize,
    data: &[F],
    epochs: usize,
) -> (usize, usize, usize) {
    use affcore_gwr::search::kernel::{nearest_weight, winners_baseline};
    let mut net = Network::from_seeds(params, 0, &data[..dim], &data[dim..2 * dim]).expect("seeds");
    let (mut largest, mut inserted, mut removed) = (0, 0, 0);
    let mut g = Vec::new();
    let distance = params.options.distance;
    for epoch in 0..epochs {
        for (i, x) in data.chunks_exact(dim).enumerate() {
            let what = format!(
                "{}, epoch {epoch}, sample {i}, {} neurons",
                F::NAME,
                net.len()
            );
            net.global_context(x, &mut g);
            let found = net.find_winners(&g);
            let want = if net.collapsed().is_empty() {
                winners_baseline(net.weights(), dim, &g[..dim], &[F::ONE], distance)
            } else {
                let stride = net.rows() * dim;
                winners_baseline(net.collapsed(), dim, &g[stride..], &[F::ONE], distance)
            };
            assert_eq!(bits(&found), bits(&want), "{what}");
            let near = net.nearest_weight(x);
            let want = nearest_weight(net.weights(), net.rows(), dim, x);
            assert_eq!(
                (near.0, near.1.to_f64().to_bits()),
                (want.0, want.1.to_f64().to_bits()),
                "{what}"
            );
            let report = net.step(x, &mut g).expect("a valid sample");
            inserted += usize::from(report.inserted.is_some());
            removed += report.removed.len();
            largest = largest.max(net.len());
        }
    }
    // A copy, and the same network rebuilt from its parts, search alike.
    let parts = Network::from_parts(
        params,
        dim,
        0,
        net.weights().to_vec(),
        net.habituation().to_vec(),
        Vec::new(),
        &net.edges()
            .edges()
            .iter()
            .map(|e| (e.a, e.b, e.age))
            .collect::<Vec<_>>(),
        net.previous_bmu().to_vec(),
    )
    .expect("the trained network's parts");
    for x in data.chunks_exact(dim).take(200) {
        net.global_context(x, &mut g);
        let want = bits(&net.find_winners(&g));
        assert_eq!(bits(&net.clone().find_winners(&g)), want);
        assert_eq!(bits(&parts.find_winners(&g)), want);
    }
    (largest, inserted, removed)
}

/// Where a network keeps transposed heads of its searched rows for the
/// pruned search (AVX-512F, 32 neurons or more, rows of 64 values or more),
/// they follow every move, insertion and removal: at every step of
/// training, the network's search finds the baseline build's winners, bit
/// for bit, for a 200-d GWR and a 64-d Gamma-GWR (K 10, collapsed rows), in
/// both precisions; a copy and the network rebuilt from its parts too.
#[test]
fn a_training_network_searches_as_the_baseline_build_at_every_step() {
    use affcore_gwr::PaperModel;
    use affcore_gwr::datasets::gaussian_blobs;
    for (model, dim, epochs) in [
        (PaperModel::PerceptionGwr, 200, 3),
        (PaperModel::AffectiveMemory, 64, 2),
    ] {
        let mut params = model.params();
        params.max_age = 2;
        let data = gaussian_blobs(80, 1500, dim, 0.02, 7);
        let single: Vec<f32> = data.iter().map(|&v| v as f32).collect();
        for (largest, inserted, removed) in [
            search_as_the_baseline_through_training(params, dim, &data, epochs),
            search_as_the_baseline_through_training(params, dim, &single, epochs),
        ] {
            println!(
                "{model:?}: {largest} neurons at most, {inserted} inserted, {removed} removed"
            );
            assert!(
                largest >= 100 && removed > 0,
                "{model:?}: {largest} neurons, {removed} removed"
            );
        }
    }
}

/// An `f64` network's heads are rounded to `f32`, and its bounds carry a
/// margin for that rounding. Here the rounding moves the true winner's head
/// away from the query (every value of the neuron just above
/// 1 + 2^-24 rounds up to 1 + 2^-23, the query's just below rounds down to
/// 1), while two decoys whose heads round onto the query's set T only a
/// little above the winner's key: without the margin the winner's bound
/// would exceed T and it would be passed over. Values past `f32`'s range
/// (infinite heads, differences that overflow in `f32`) must be searched
/// alike.
#[test]
fn an_f64_network_keeps_winners_that_rounding_its_heads_would_hide() {
    use affcore_gwr::search::kernel::winners_baseline;
    let (dim, n) = (64, 40);
    let base = 1.0 + 2f64.powi(-24);
    let eps = 2f64.powi(-40);
    let x: Vec<f64> = vec![base - eps; dim];
    let mut weights = Vec::new();
    for i in 0..n {
        let mut row: Vec<f64> = (0..dim)
            .map(|k| 5.0 + (i * dim + k) as f64 * 1e-3)
            .collect();
        match i {
            // Decoys: the query moved by 2^-35 in one value; their heads
            // round onto the query's.
            0 | 1 => {
                row = x.clone();
                row[40 + i] += 2f64.powi(-35);
            }
            // The winner: every value 2 eps above the query.
            17 => row = vec![base + eps; dim],
            _ => {}
        }
        weights.extend(row);
    }
    let far = |scale: f64| -> (Vec<f64>, Vec<f64>) {
        let weights: Vec<f64> = (0..n * dim)
            .map(|v| scale * (1.0 + (v % 97) as f64 / 97.0) * if v % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let x: Vec<f64> = (0..dim).map(|k| -scale * (1.0 + k as f64 / 64.0)).collect();
        (weights, x)
    };
    let mut cases = vec![(weights, x)];
    // Past f32's range: infinite heads; differences that overflow in f32.
    cases.push(far(1e39));
    cases.push(far(3e38));
    for (case, (weights, x)) in cases.into_iter().enumerate() {
        let params = GwrParams::reference();
        let net = Network::from_parts(
            params,
            dim,
            0,
            weights.clone(),
            vec![1.0; n],
            Vec::new(),
            &[(0, 1, 0)],
            vec![0.0; dim],
        )
        .expect("valid parts");
        let mut g = Vec::new();
        net.global_context(&x, &mut g);
        let found = net.find_winners(&g);
        let want = winners_baseline(&weights, dim, &x, &[1.0], params.options.distance);
        assert_eq!(bits(&found), bits(&want), "case {case}");
        if case == 0 {
            assert_eq!((found.b, found.s), (17, 0));
        }
    }
}
