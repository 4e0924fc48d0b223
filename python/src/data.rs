//! `affcore._native.features`: the engine's synthetic fused features, the
//! stand-in for the MCCNN's 200-d features that scenarios train the
//! Perception-GWR on.

use affcore::components::perception::{FEATURE_DIM, FeatureSpace, labelled_features};
use pyo3::prelude::*;

use crate::arrays::array;

/// `samples` fused features of arousal-valence drawn uniformly from
/// [-1, 1]^2, expressed in turn by the people `first_person ..
/// first_person + persons` of the feature space `space`, with the noise
/// stream `seed`: features (samples, 200) and their labels (samples, 2),
/// arousal then valence, both float64.
#[pyfunction]
#[pyo3(signature = (samples, persons=24, first_person=0, space=0, seed=0))]
pub fn features<'py>(
    py: Python<'py>,
    samples: usize,
    persons: u64,
    first_person: u64,
    space: u64,
    seed: u64,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let (x, y) = py.detach(|| {
        let space = FeatureSpace::new(space);
        labelled_features(&space, first_person, persons, samples, seed)
    });
    let y: Vec<f64> = y.into_iter().flatten().collect();
    Ok((
        array(py, x, [samples, FEATURE_DIM])?,
        array(py, y, [samples, 2])?,
    ))
}
