//! The golden cases of the GWR specification, in f64, from an independent
//! implementation: neuron and edge counts exactly, errors to 1e-6. The
//! engine's integration tests check that its ECS schedule trains the same
//! maps on the same cases.

use affcore_gwr::{GwrParams, PaperModel, TrainConfig, quantization_error, train};

use crate::cases::{blobs_reference, paper_blobs_params};
use crate::common::data;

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
    assert_golden(file, (net.len(), net.edge_count(), qe_train, qe), &want);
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

/// FNV-1a over the bits of every stored value.
fn state_hash(net: &affcore_gwr::Network<f64>) -> u64 {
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
