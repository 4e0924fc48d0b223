//! `affcore._native.run`: a scenario run, as `affcore run` does it.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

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
#[pyo3(signature = (scenario=None, out=None, seed=None, threads=None, record=None, shard=None, backend=None, record_encoding=None, progress=None))]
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
    progress: Option<Py<PyAny>>,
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
    let show = progress.is_some();
    let work = move || -> PyResult<(String, String)> {
        affcore::engine::threads::init_threads(threads);
        let loaded = match &scenario {
            Some(path) => load_scenario(path),
            None => default_scenario(),
        }
        .map_err(scenario_error)?;
        let options = RunOptions {
            out,
            seed,
            progress: show,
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
    };
    // The run goes on a thread of its own while this one, without the
    // interpreter lock, runs the interpreter's signal handlers every
    // 50 ms: Ctrl-C (KeyboardInterrupt) asks the run to stop at its next
    // chunk boundary, as SIGINT does the CLI's, and is raised once it has
    // (the study's recording closed whole, the outputs staged as for any
    // unfinished run). Progress goes to `progress(unit, position, length,
    // finished)` from the run's threads.
    affcore::stop::clear();
    let previous = progress.map(|callback| {
        let sink: affcore::engine::progress::Sink = Arc::new(move |u| {
            Python::attach(|py| {
                if let Err(e) = callback.call1(py, (u.unit, u.position, u.length, u.finished)) {
                    // A display that fails must not fail the run.
                    e.print(py);
                }
            });
        });
        affcore::engine::progress::set_sink(Some(sink))
    });
    let outcome = py.detach(|| {
        let runner = std::thread::Builder::new()
            .name("affcore-run".into())
            .spawn(work)
            .map_err(|e| PyRuntimeError::new_err(format!("starting the run's thread: {e}")))?;
        let mut interrupt = None;
        while !runner.is_finished() {
            std::thread::sleep(Duration::from_millis(50));
            if interrupt.is_none()
                && let Err(e) = Python::attach(|py| py.check_signals())
            {
                affcore::stop::request(libc::SIGINT);
                interrupt = Some(e);
            }
        }
        let result = runner
            .join()
            .map_err(|_| PyRuntimeError::new_err("the run's thread panicked"))?;
        match interrupt {
            Some(e) => Err(e),
            None => result,
        }
    });
    if let Some(previous) = previous {
        affcore::engine::progress::set_sink(previous);
    }
    affcore::stop::clear();
    outcome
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
