//! The ECS schedule trains the same maps as the World-free training on the
//! GWR specification's golden cases (whose figures `affcore-gwr`'s own tests
//! check against the independent implementation), and the shipped decay
//! trajectory is the one the engine generates.

use std::sync::Arc;

use affcore::engine::training::{TrainJob, train_in_world};
use affcore_gwr::{GwrParams, PaperModel, TrainConfig, train};

use crate::cases::{blobs_reference, paper_blobs_params};
use crate::common::{data, init_pools};

fn same_map_in_a_world(file: &str, params: GwrParams, epochs: usize) {
    let samples = data(file);
    let config = TrainConfig {
        epochs,
        ..TrainConfig::default()
    };
    let (net, history) = train(params, 0, &samples, &config, |_| {}).expect("training runs");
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
    assert_eq!(
        t.network, net,
        "{file}: the ECS path and the World-free path give identical maps"
    );
    let last = history.last().expect("one epoch at least");
    assert_eq!(t.qe_train().to_bits(), last.qe_train.to_bits(), "{file}");
}

#[test]
fn reference_plain_gwr_on_blobs_in_a_world() {
    same_map_in_a_world("gwr-blobs.csv", blobs_reference(0), 10);
}

#[test]
fn reference_gamma_gwr_k5_on_blobs_in_a_world() {
    same_map_in_a_world("gwr-blobs.csv", blobs_reference(5), 10);
}

#[test]
fn paper_preset_on_blobs_in_a_world() {
    same_map_in_a_world("gwr-blobs.csv", paper_blobs_params(), 10);
}

#[test]
fn paper_time_perception_core_on_patient_decay_in_a_world() {
    same_map_in_a_world("decay-patient.csv", PaperModel::TimePerception.params(), 10);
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
