//! `affcore._native.run`: a scenario run, as `affcore run` does it.

use std::path::PathBuf;

use affcore::backends::bmu::BackendChoice;
use affcore::engine::runner::{RunError, RunOptions, run as run_scenario};
use affcore::engine::scenario::ScenarioError;
use affcore::experiments::crowd::Shard;
use affcore::experiments::{default_scenario, load_scenario};
use affcore::io::recording::Encoding;
use pyo3::exceptions::{
    PyFileExistsError, PyFileNotFoundError, PyIsADirectoryError, PyNotADirectoryError, PyOSError,
    PyPermissionError, PyRuntimeError, PyValueError,
};
use pyo3::prelude::*;

/// A scenario that cannot be read as a Python exception: a file that is
/// not there is a `FileNotFoundError`, one that cannot be read an
/// `OSError`, one that is not a scenario a `ValueError`; each with the
/// engine's message, which names the file, the line and the field.
fn scenario_error(e: ScenarioError) -> PyErr {
    let message = e.to_string();
    match &e {
        ScenarioError::Io { error, .. } => io_exception(error.kind(), message),
        _ => PyValueError::new_err(message),
    }
}

/// A run that did not finish as a Python exception, with the engine's
/// message: a scenario that does not make a run (a setting, a file of
/// other parameters, an option it has nothing for) is a `ValueError`; a
/// file that cannot be read or written is an `OSError` of its kind
/// (`FileNotFoundError`, `PermissionError`, ...); a run that failed once
/// it started, on anything else, a `RuntimeError`.
fn run_error(e: RunError) -> PyErr {
    let message = format!("{e:#}");
    if let Some(io) = e.io_error() {
        return io_exception(io.kind(), message);
    }
    match e {
        RunError::Plan(_) => PyValueError::new_err(message),
        RunError::Output { .. } | RunError::Live { .. } => PyOSError::new_err(message),
        _ => PyRuntimeError::new_err(message),
    }
}

/// The `OSError` subclass that Python raises for a system error of `kind`.
fn io_exception(kind: std::io::ErrorKind, message: String) -> PyErr {
    use std::io::ErrorKind as K;
    match kind {
        K::NotFound => PyFileNotFoundError::new_err(message),
        K::PermissionDenied => PyPermissionError::new_err(message),
        K::AlreadyExists => PyFileExistsError::new_err(message),
        K::IsADirectory => PyIsADirectoryError::new_err(message),
        K::NotADirectory => PyNotADirectoryError::new_err(message),
        _ => PyOSError::new_err(message),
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
            Some(path) => load_scenario(path),
            None => default_scenario(),
        }
        .map_err(scenario_error)?;
        let options = RunOptions {
            out,
            seed,
            progress: false,
            record,
            record_encoding,
            live: None,
            shard,
            resume: false,
            backend,
            serve: None,
        };
        let (summary, dir) = run_scenario(&loaded, &options).map_err(run_error)?;
        let text = serde_json::to_string_pretty(&summary)
            .map_err(|e| PyRuntimeError::new_err(format!("summary.json: {e}")))?;
        Ok((text, dir.display().to_string()))
    })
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
