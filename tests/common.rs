//! Fixtures shared by the test modules.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use affcore_gwr::Samples;

/// The path of a data file shipped with the tests.
pub fn data_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// A data file shipped with the tests, parsed by the project's CSV reader.
pub fn data(name: &str) -> Samples<f64> {
    affcore::io::csv::read_csv(&data_path(name)).expect("test data parses")
}

/// A JSON file the engine wrote, read back as the type that wrote it (a
/// renamed or missing field fails here, not as `Null == Null`).
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> T {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_slice(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A fresh, empty folder under the system's temporary folder.
pub fn temp_dir(tag: &str) -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("affcore-test-{}-{tag}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Makes sure the compute task pool exists (tests run without an App).
pub fn init_pools() {
    affcore::engine::threads::init_threads(Some(2));
}

pub use crate::cases::paper_blobs_params;

/// A small labelled Perception-GWR (3,000 features of 8 people, 3 epochs)
/// with its readout, and the feature space it lives in; built once.
pub fn small_perception() -> (
    std::sync::Arc<affcore_components::perception::PerceptionModel<f32>>,
    std::sync::Arc<affcore_components::perception::FeatureSpace>,
) {
    use affcore_components::perception::{FeatureSpace, PerceptionModel};
    use std::sync::{Arc, OnceLock};
    type Fixture = (Arc<PerceptionModel<f32>>, Arc<FeatureSpace>);
    static MODEL: OnceLock<Fixture> = OnceLock::new();
    MODEL
        .get_or_init(|| {
            let space = Arc::new(FeatureSpace::new(11));
            let model = affcore::engine::training::synthetic_perception(&space, 8, 3000, 3)
                .expect("trains and fits");
            (Arc::new(model), space)
        })
        .clone()
}

/// The four cores trained on true affect (see
/// `ExperimentNetworks::with_cores_on_truth`) beside the small
/// Perception-GWR.
pub fn small_cores() -> affcore::experiments::mood::ExperimentNetworks<f32> {
    affcore::experiments::mood::ExperimentNetworks::with_cores_on_truth(small_perception().0)
        .expect("cores train")
}

/// Sends SIGTERM to `child` (what Slurm and Kubernetes send before they
/// kill a job), with the system's `kill`.
pub fn terminate(child: &std::process::Child) {
    let sent = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(sent.success(), "kill -TERM {}: {sent}", child.id());
}

/// A safetensors file's bytes with one more tensor, `name` (one f32), and
/// the same metadata.
pub fn with_extra_tensor(bytes: &[u8], name: &str) -> Vec<u8> {
    let (_, metadata) = safetensors::SafeTensors::read_metadata(bytes).expect("metadata");
    let tensors = safetensors::SafeTensors::deserialize(bytes).expect("tensors");
    let extra = [0u8; 4];
    let mut views: Vec<(String, safetensors::tensor::TensorView<'_>)> =
        tensors.tensors().into_iter().collect();
    views.push((
        name.to_owned(),
        safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![1], &extra)
            .expect("a view"),
    ));
    safetensors::serialize(views, metadata.metadata().clone()).expect("serialises")
}
