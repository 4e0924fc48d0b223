//! Every option on which the sources disagree changes what a map does.

use affcore_gwr::{
    BmuOrder, ContextRule, Distance, EdgeAging, GwrParams, IsolatedRemoval, Network, ParamBase,
    ParamOverrides, Preset, Pruning, TrainConfig, train,
};

use crate::common::data;

fn blobs(params: GwrParams, epochs: usize) -> Network<f64> {
    let config = TrainConfig {
        epochs,
        ..TrainConfig::default()
    };
    train(params, 0, &data("gwr-blobs.csv"), &config, |_| {})
        .expect("trains")
        .0
}

fn reference() -> GwrParams {
    GwrParams {
        activation_threshold: 0.95,
        ..GwrParams::reference()
    }
}

#[test]
fn the_papers_squared_distance_shrinks_the_map() {
    let mut squared = reference();
    squared.options.distance = Distance::SquaredRows;
    let (plain, sq) = (blobs(reference(), 10).len(), blobs(squared, 10).len());
    assert!(sq * 5 < plain, "squared distance: {sq} neurons vs {plain}");
}

#[test]
fn distance_and_context_options_differ_with_contexts() {
    let base = GwrParams {
        contexts: 3,
        ..reference()
    };
    let maps: Vec<Network<f64>> = [
        base,
        GwrParams {
            options: {
                let mut o = base.options;
                o.distance = Distance::SumOfNorms;
                o
            },
            ..base
        },
        GwrParams {
            options: {
                let mut o = base.options;
                o.context_rule = ContextRule::PaperEq3;
                o
            },
            ..base
        },
        GwrParams {
            options: {
                let mut o = base.options;
                o.bmu_order = BmuOrder::AdaptThenHabituate;
                o
            },
            ..base
        },
    ]
    .into_iter()
    .map(|p| blobs(p, 2))
    .collect();
    for i in 0..maps.len() {
        for j in i + 1..maps.len() {
            assert_ne!(maps[i].weights(), maps[j].weights(), "variants {i} and {j}");
        }
    }
}

#[test]
fn marsland_aging_keeps_a_map_that_reference_aging_prunes() {
    let short = GwrParams {
        max_age: 50,
        ..reference()
    };
    let paper = GwrParams {
        options: Preset::Paper.options(),
        ..short
    };
    let (every, marsland) = (blobs(short, 10).len(), blobs(paper, 10).len());
    assert!(
        2 * marsland > 3 * every,
        "Marsland {marsland} vs every-edge {every}"
    );
}

#[test]
fn isolated_neurons_stay_when_removal_is_never() {
    let mut never = GwrParams {
        max_age: 20,
        ..reference()
    };
    never.options.isolated = IsolatedRemoval::Never;
    let net = blobs(never, 3);
    assert!(
        !net.edges().isolated().is_empty(),
        "pruning with age 20 isolates neurons"
    );
    let mut removed = never;
    removed.options.isolated = IsolatedRemoval::EndOfTraining;
    assert!(blobs(removed, 3).edges().isolated().is_empty());
}

#[test]
fn per_step_pruning_bounds_every_age() {
    let mut p = GwrParams {
        max_age: 30,
        ..reference()
    };
    p.options.pruning = Pruning::EveryStep;
    p.options.aging = EdgeAging::EveryEdge;
    let data = data("gwr-blobs.csv");
    let mut net = Network::from_seeds(p, 0, data.get(0), data.get(1)).expect("valid");
    let mut g = Vec::new();
    for x in data.iter() {
        net.step(x, &mut g).expect("steps");
        assert!(net.edges().edges().iter().all(|e| e.age <= 30));
    }
}

#[test]
fn max_nodes_caps_growth() {
    let capped = GwrParams {
        max_nodes: Some(12),
        ..reference()
    };
    assert_eq!(blobs(capped, 5).len(), 12);
    assert!(blobs(reference(), 5).len() > 12);
}

fn three_neurons(edges: &[(u32, u32, u64)], isolated: IsolatedRemoval) -> Network<f64> {
    let mut p = reference();
    p.options.isolated = isolated;
    Network::from_parts(
        p,
        1,
        0,
        vec![0.0, 1.0, 2.0],
        vec![1.0; 3],
        Vec::new(),
        edges,
        vec![0.0],
    )
    .expect("valid parts")
}

#[test]
fn isolated_removal_keeps_two_neurons_and_the_order() {
    // End of training: neuron 2 has no edge and goes; the others stay in order.
    let mut net = three_neurons(&[(0, 1, 4)], IsolatedRemoval::EndOfTraining);
    assert_eq!(net.end_training(), vec![2]);
    assert_eq!(net.weights(), &[0.0, 1.0]);
    assert_eq!(net.edges().age(0, 1), Some(4));
    // No edge at all: removing the isolated would leave none, so none go.
    let mut net = three_neurons(&[], IsolatedRemoval::EndOfTraining);
    assert!(net.end_training().is_empty());
    assert_eq!(net.len(), 3);
    // Per step: the step's b-s edge joins 0 and 1 (nearest to 0.4), and the
    // neuron still without an edge is removed in that same step.
    let mut net = three_neurons(&[], IsolatedRemoval::EveryStep);
    let report = net.step(&[0.4], &mut Vec::new()).expect("steps");
    assert_eq!((report.winners.b, report.winners.s), (0, 1));
    assert_eq!(report.removed, vec![2]);
    assert_eq!(net.len(), 2);
    // Removal never: the isolated neuron stays.
    let mut net = three_neurons(&[], IsolatedRemoval::Never);
    net.step(&[0.4], &mut Vec::new()).expect("steps");
    assert!(net.end_training().is_empty());
    assert_eq!(net.len(), 3);
}

#[test]
fn overrides_replace_only_what_they_name() {
    let o = ParamOverrides {
        max_age: Some(7),
        aging: Some(EdgeAging::Marsland),
        ..ParamOverrides::default()
    };
    let p = o.apply(ParamBase::Mood.params());
    assert_eq!(p.max_age, 7);
    assert_eq!(p.contexts, 10);
    assert_eq!(p.activation_threshold, 0.9);
    assert_eq!(p.options.aging, EdgeAging::Marsland);
    assert_eq!(
        ParamOverrides::default().apply(GwrParams::reference()),
        GwrParams::reference()
    );
}

#[test]
fn invalid_parameters_are_named() {
    let bad = GwrParams {
        activation_threshold: 1.5,
        ..reference()
    };
    let err = bad.validate().expect_err("a_T above 1");
    assert_eq!(err.field, "activation-threshold");
    let bad = GwrParams {
        tau_b: 0.99,
        ..reference()
    };
    assert_eq!(
        bad.validate().expect_err("tau_b * kappa > 1").field,
        "tau-b"
    );
    let bad = GwrParams {
        max_nodes: Some(1),
        ..reference()
    };
    assert_eq!(bad.validate().expect_err("max_nodes 1").field, "max-nodes");
}

#[test]
fn nearest_returns_labels_in_distance_order() {
    let net = blobs(reference(), 1);
    // A label from the weight: here the weight's sum and difference.
    let mut labelled = net.clone();
    labelled.set_label_dim(2);
    labelled.relabel(|w, label| {
        label[0] = w[0] + w[1];
        label[1] = w[0] - w[1];
    });
    let x = [0.5, 0.5];
    let found = labelled.nearest(&x, 3);
    assert_eq!(found.len(), 3);
    assert!(found.windows(2).all(|p| p[0].distance <= p[1].distance));
    assert_eq!(found[0].index, labelled.nearest_weight(&x).0);
    let w = labelled.weight(found[0].index).to_vec();
    assert_eq!(found[0].label, &[w[0] + w[1], w[0] - w[1]]);
}

/// The one or two nearest neurons come from the network's search (a
/// Perception-GWR's per-chunk query); they must be the first of the order
/// by squared distance, then index, that the general path sorts by, with
/// the same distances: on maps with and without heads, in both precisions,
/// with duplicated neurons (ties to the lower index) and queries equal to
/// a neuron.
#[test]
fn the_nearest_two_are_the_first_of_the_sorted_order() {
    fn check<F: affcore_gwr::Real>(dim: usize, neurons: usize, seed: u64) {
        use affcore_gwr::search::kernel::squared_euclidean;
        let mut weights: Vec<F> =
            affcore_gwr::datasets::gaussian_blobs(6, neurons, dim, 0.05, seed)
                .into_iter()
                .map(F::from_f64)
                .collect();
        // Neuron 5 repeats neuron 3, neuron 9 repeats neuron 2.
        for (to, from) in [(5, 3), (9, 2)] {
            let row = weights[from * dim..(from + 1) * dim].to_vec();
            weights[to * dim..(to + 1) * dim].copy_from_slice(&row);
        }
        let net = Network::from_parts(
            GwrParams::reference(),
            dim,
            1,
            weights.clone(),
            vec![F::ONE; neurons],
            (0..neurons).map(|i| F::from_f64(i as f64)).collect(),
            &[(0, 1, 0)],
            weights[..dim].to_vec(),
        )
        .expect("a valid map");
        let queries = (0..neurons)
            .map(|i| weights[i * dim..(i + 1) * dim].to_vec())
            .chain((0..40).map(|q| {
                (0..dim)
                    .map(|j| F::from_f64(((q * 31 + j * 7) % 23) as f64 / 23.0 - 0.5))
                    .collect()
            }));
        for (q, x) in queries.enumerate() {
            let mut order: Vec<(F, u32)> = weights
                .chunks_exact(dim)
                .enumerate()
                .map(|(i, w)| (squared_euclidean(w, &x), i as u32))
                .collect();
            order.sort_by(|a, b| a.0.partial_cmp(&b.0).expect("finite").then(a.1.cmp(&b.1)));
            for k in 1..=3 {
                let found: Vec<(u32, u64, F)> = net
                    .nearest(&x, k)
                    .iter()
                    .map(|n| (n.index, n.distance.to_f64().to_bits(), n.label[0]))
                    .collect();
                let want: Vec<(u32, u64, F)> = order[..k]
                    .iter()
                    .map(|&(d, i)| (i, d.sqrt().to_f64().to_bits(), F::from_f64(f64::from(i))))
                    .collect();
                assert_eq!(
                    found, want,
                    "dim {dim}, {neurons} neurons, query {q}, k {k}"
                );
            }
        }
    }
    for (dim, neurons, seed) in [(200, 300, 1), (200, 20, 2), (2, 50, 3), (64, 40, 4)] {
        check::<f32>(dim, neurons, seed);
        check::<f64>(dim, neurons, seed);
    }
}
