//! The golden cases of the GWR specification, in f64, from an independent
//! implementation: neuron and edge counts exactly, errors to 1e-6. Each case
//! runs both World-free and through the ECS schedule.

use std::sync::Arc;

use affcore::engine::training::{TrainJob, train_in_world};
use affcore_components::gwr::{
    GwrParams, PaperModel, Preset, TrainConfig, quantization_error, train,
};

use crate::common::{data, init_pools, paper_blobs_params};

struct Golden {
    neurons: usize,
    edges: usize,
    qe_train: f64,
    qe: f64,
}

fn assert_golden(what: &str, got: (usize, usize, f64, f64), want: &Golden) {
    assert_eq!(
        (got.0, got.1),
        (want.neurons, want.edges),
        "{what}: neurons and edges"
    );
    assert!(
        (got.2 - want.qe_train).abs() < 1e-6,
        "{what}: qe_train {} vs {}",
        got.2,
        want.qe_train
    );
    assert!(
        (got.3 - want.qe).abs() < 1e-6,
        "{what}: qe {} vs {}",
        got.3,
        want.qe
    );
}

fn check(file: &str, params: GwrParams, epochs: usize, want: Golden) {
    let samples = data(file);
    let config = TrainConfig {
        epochs,
        ..TrainConfig::default()
    };
    let (net, history) = train(params, 0, &samples, &config, |_| {}).expect("training runs");
    let qe_train = history.last().expect("one epoch at least").qe_train;
    let qe = quantization_error(&net, &samples);
    assert_golden(
        "without a World",
        (net.len(), net.edge_count(), qe_train, qe),
        &want,
    );

    init_pools();
    let job = TrainJob {
        name: "golden".into(),
        params,
        label_dim: 0,
        data: Arc::new(samples),
        config,
    };
    let t = train_in_world(vec![job], |_, _| {})
        .expect("ECS training runs")
        .remove(0);
    assert_golden(
        "in a World",
        (t.network.len(), t.network.edge_count(), t.qe_train(), t.qe),
        &want,
    );
    assert_eq!(
        t.network, net,
        "the ECS path and the World-free path give identical maps"
    );
}

fn blobs_reference(contexts: usize) -> GwrParams {
    GwrParams {
        contexts,
        activation_threshold: 0.95,
        ..Preset::Reference.params()
    }
}

#[test]
fn reference_plain_gwr_on_blobs() {
    let want = Golden {
        neurons: 95,
        edges: 165,
        qe_train: 0.017139,
        qe: 0.017057,
    };
    check("gwr-blobs.csv", blobs_reference(0), 10, want);
}

#[test]
fn reference_gamma_gwr_k5_on_blobs() {
    let want = Golden {
        neurons: 66,
        edges: 114,
        qe_train: 0.016689,
        qe: 0.021999,
    };
    check("gwr-blobs.csv", blobs_reference(5), 10, want);
}

#[test]
fn paper_preset_on_blobs() {
    let params = paper_blobs_params();
    let want = Golden {
        neurons: 91,
        edges: 178,
        qe_train: 0.017850,
        qe: 0.017712,
    };
    check("gwr-blobs.csv", params, 10, want);
}

#[test]
fn paper_time_perception_core_on_patient_decay() {
    let params = PaperModel::TimePerception.params();
    let want = Golden {
        neurons: 2,
        edges: 1,
        qe_train: 0.039279,
        qe: 0.060027,
    };
    check("decay-patient.csv", params, 10, want);
}

#[test]
fn alphas_match_the_spec() {
    let alphas = GwrParams {
        contexts: 5,
        ..GwrParams::reference()
    }
    .alphas();
    let want = [0.6337, 0.2331, 0.0858, 0.0315, 0.0116, 0.0043];
    for (a, w) in alphas.iter().zip(want) {
        assert!((a - w).abs() < 5e-5, "{alphas:?}");
    }
    assert!((alphas.iter().sum::<f64>() - 1.0).abs() < 1e-12);
}

#[test]
fn generated_decay_matches_the_shipped_trajectory() {
    use affcore_components::decay::{INITIAL_STATE, PATIENT_TAU, decay_trajectory};
    let shipped = data("decay-patient.csv");
    let generated = decay_trajectory(&INITIAL_STATE, PATIENT_TAU, 100);
    assert_eq!(shipped.values().len(), generated.len());
    for (a, b) in shipped.values().iter().zip(&generated) {
        assert!((a - b).abs() < 1e-9);
    }
}

/// FNV-1a over the bits of every stored value.
fn state_hash(net: &affcore_components::gwr::Network<f64>) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bits: u64| {
        for byte in bits.to_le_bytes() {
            hash ^= u64::from(byte);
            hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for v in net
        .weights()
        .iter()
        .chain(net.habituation())
        .chain(net.previous_bmu())
    {
        eat(v.to_bits());
    }
    for e in net.edges().edges() {
        eat(u64::from(e.a) << 32 | u64::from(e.b));
        eat(e.age);
    }
    hash
}

/// Any change to the numerics (operation order, rounding, the kernel's lane
/// structure) changes this hash: such a change must be deliberate, and the
/// golden cases above must still hold when the constant is updated.
#[test]
fn golden_hash_over_four_thousand_steps() {
    let params = GwrParams {
        contexts: 2,
        ..blobs_reference(0)
    };
    let config = TrainConfig {
        epochs: 2,
        shuffle: true,
        seed: 11,
        ..TrainConfig::default()
    };
    let (net, _) = train(params, 0, &data("gwr-blobs.csv"), &config, |_| {}).expect("trains");
    assert_eq!(
        state_hash(&net),
        3_792_213_273_398_119_133,
        "state hash of {} neurons",
        net.len()
    );
}
