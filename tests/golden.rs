//! The golden cases of `spec/gwr.md`, in f64, from an independent
//! implementation: neuron and edge counts exactly, errors to 1e-6.

use affcore_components::gwr::{
    GwrParams, PaperModel, Preset, TrainConfig, quantization_error, train,
};

use crate::common::data;

struct Golden {
    neurons: usize,
    edges: usize,
    qe_train: f64,
    qe: f64,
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
    assert_eq!(
        (net.len(), net.edge_count()),
        (want.neurons, want.edges),
        "neurons and edges"
    );
    assert!(
        (qe_train - want.qe_train).abs() < 1e-6,
        "qe_train {qe_train} vs {}",
        want.qe_train
    );
    assert!((qe - want.qe).abs() < 1e-6, "qe {qe} vs {}", want.qe);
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
    let params = GwrParams {
        activation_threshold: 0.95,
        habituation_threshold: 0.2,
        max_age: 50,
        options: Preset::Paper.options(),
        ..GwrParams::reference()
    };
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
