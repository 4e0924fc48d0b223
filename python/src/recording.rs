//! `affcore._native.read_recording`: a finished recording's messages,
//! decoded by the engine ([`affcore::io::readback`]), as JSON text that the
//! Python layer turns into DataFrames.

use std::path::PathBuf;

use affcore::io::readback::{ReadError, read};
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// The messages of the recording at `path` (only those of `topics`, if
/// given) and its metadata, as JSON: `{"messages": [{"topic", "schema",
/// "log_time", "body"}...], "metadata": {name: [map...]}}`. A file that is
/// not there raises FileNotFoundError, one that cannot be read OSError, one
/// that is not a finished recording or holds a message that does not
/// decode ValueError, each naming the file.
#[pyfunction]
#[pyo3(signature = (path, topics=None))]
pub fn read_recording(
    py: Python<'_>,
    path: PathBuf,
    topics: Option<Vec<String>>,
) -> PyResult<String> {
    py.detach(|| {
        let messages = read(&path, topics.as_deref()).map_err(|e| {
            let message = e.to_string();
            match e {
                ReadError::Io { error, .. } if error.kind() == std::io::ErrorKind::NotFound => {
                    PyFileNotFoundError::new_err(message)
                }
                ReadError::Io { .. } => PyOSError::new_err(message),
                _ => PyValueError::new_err(message),
            }
        })?;
        serde_json::to_string(&messages)
            .map_err(|e| PyRuntimeError::new_err(format!("{}: {e}", path.display())))
    })
}
