//! `affcore._native.run`: a scenario run, as `affcore run` does it.

use std::path::PathBuf;

use affcore::backends::bmu::BackendChoice;
use affcore::engine::runner::{RunOptions, run as run_scenario};
use affcore::engine::scenario::ScenarioError;
use affcore::experiments::crowd::Shard;
use affcore::experiments::{default_scenario, load_scenario};
use affcore::io::recording::Encoding;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// An engine error as a Python exception: a file that is not there is a
/// `FileNotFoundError`, anything else a `RuntimeError`, both with the
/// engine's whole message (which names the file, the field and the value).
fn engine_error(e: anyhow::Error) -> PyErr {
    let message = format!("{e:#}");
    // A scenario that cannot be read is the caller's file or text.
    if let Some(scenario) = e.downcast_ref::<ScenarioError>() {
        return match scenario {
            ScenarioError::Io { error, .. } if error.kind() == std::io::ErrorKind::NotFound => {
                PyFileNotFoundError::new_err(message)
            }
            ScenarioError::Io { .. } => PyOSError::new_err(message),
            _ => PyValueError::new_err(message),
        };
    }
    let missing = e.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::NotFound)
    });
    if missing {
        PyFileNotFoundError::new_err(message)
    } else {
        PyRuntimeError::new_err(message)
    }
}

/// Runs `scenario` (the default scenario when None) and writes its outputs
/// to `out` (default `runs/<scenario name>/`); `seed` replaces the
/// scenario's, `record` records the study's sessions to an MCAP file,
/// `record_encoding` ("ros2", "json") its encoding, `shard` ("I/N") plays
/// part of the crowd, `backend` ("cpu", "wgpu",
/// "auto") picks the batched search's back-end. The process's worker
/// threads are sized by its first run or fit (`threads`, default every
/// core); results do not depend on them. Returns `summary.json`'s text and
/// the output folder.
#[pyfunction]
#[pyo3(signature = (scenario=None, out=None, seed=None, threads=None, record=None, shard=None, backend=None, record_encoding=None))]
#[allow(clippy::too_many_arguments)]
pub fn run(
    py: Python<'_>,
    scenario: Option<PathBuf>,
    out: Option<PathBuf>,
    seed: Option<u64>,
    threads: Option<usize>,
    record: Option<PathBuf>,
    shard: Option<&str>,
    backend: Option<&str>,
    record_encoding: Option<&str>,
) -> PyResult<(String, String)> {
    if threads == Some(0) {
        return Err(PyValueError::new_err("threads: must be at least 1"));
    }
    let shard = shard
        .map(Shard::parse)
        .transpose()
        .map_err(|e| PyValueError::new_err(format!("shard: {e}")))?;
    let backend = choice::<BackendChoice>("backend", backend, "\"cpu\", \"wgpu\", \"auto\"")?;
    let record_encoding =
        choice::<Encoding>("record_encoding", record_encoding, "\"ros2\", \"json\"")?;
    py.detach(|| {
        affcore::engine::threads::init_threads(threads);
        let loaded = match &scenario {
            Some(path) => load_scenario(path)?,
            None => default_scenario()?,
        };
        let options = RunOptions {
            out,
            seed,
            progress: false,
            record,
            record_encoding,
            live: None,
            shard,
            backend,
        };
        let (summary, dir) = run_scenario(&loaded, &options)?;
        let text = serde_json::to_string_pretty(&summary)?;
        Ok((text, dir.display().to_string()))
    })
    .map_err(engine_error)
}

/// A keyword's value by its serde name, or a `ValueError` naming the
/// argument, the value and the values allowed.
fn choice<T: serde::de::DeserializeOwned>(
    argument: &str,
    name: Option<&str>,
    allowed: &str,
) -> PyResult<Option<T>> {
    name.map(|name| {
        serde_json::from_value::<T>(serde_json::Value::String(name.into())).map_err(|_| {
            PyValueError::new_err(format!("{argument}: {name:?} is not one of {allowed}"))
        })
    })
    .transpose()
}
