//! The native module of the Python package `affcore`: the engine's GWR and
//! Gamma-GWR networks and its scenario runner, called from Python.
//!
//! The Python layer (`python/affcore/`) gives the estimators their
//! scikit-learn shape and checks arrays before they come here; this module
//! converts them without copies where it can, releases the interpreter lock
//! while the engine works, and turns the engine's errors into Python
//! exceptions that name the parameter, file or field.

use pyo3::prelude::*;

mod arrays;
mod data;
mod network;
mod recording;
mod run;

/// `affcore._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<network::PyNetwork>()?;
    m.add_function(wrap_pyfunction!(network::resolve_params, m)?)?;
    m.add_function(wrap_pyfunction!(network::train, m)?)?;
    m.add_function(wrap_pyfunction!(network::online, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(recording::read_recording, m)?)?;
    m.add_function(wrap_pyfunction!(data::features, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_THREADS", affcore::engine::threads::MAX_THREADS)?;
    // The optional parts this build has (`maturin build --features ...`).
    let features: Vec<&str> = [("wgpu", cfg!(feature = "wgpu"))]
        .into_iter()
        .filter_map(|(name, on)| on.then_some(name))
        .collect();
    m.add("FEATURES", features)?;
    Ok(())
}
