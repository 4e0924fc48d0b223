//! What the pipeline benchmarks share: the Perception-GWR trained on
//! 20,000 synthetic features of 24 people (10 epochs) with its readout, and
//! the four cores trained on true affect.

use std::sync::Arc;

use affcore::experiments::mood::ExperimentNetworks;
use affcore_components::perception::FeatureSpace;

/// The feature space (seed 2020) and the networks trained in it.
pub fn trained_networks() -> (ExperimentNetworks<f32>, Arc<FeatureSpace>) {
    let space = Arc::new(FeatureSpace::new(2020));
    let model = affcore::engine::training::synthetic_perception(&space, 24, 20_000, 10)
        .expect("trains and fits");
    eprintln!("Perception-GWR: {} neurons", model.network.len());
    let networks = ExperimentNetworks::with_cores_on_truth(Arc::new(model)).expect("cores train");
    (networks, space)
}
