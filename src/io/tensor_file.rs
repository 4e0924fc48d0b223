//! What the project's safetensors files (the negotiation policy, the MCCNN)
//! share: their error, the little-endian f32 encoding, writing with one
//! JSON metadata entry (to a temporary file, then renamed: complete or
//! absent), and reading a tensor with its dtype, shape and values checked.

use std::collections::HashMap;
use std::path::Path;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

/// Why a tensor file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum TensorFileError {
    /// The file cannot be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The reason.
        source: std::io::Error,
    },
    /// The file is not a safetensors file.
    #[error("{path}: not a safetensors file: {reason}")]
    Format {
        /// The file.
        path: String,
        /// The reason.
        reason: String,
    },
    /// A field of the file is wrong.
    #[error("{path}: field `{field}`: {reason}")]
    Field {
        /// The file.
        path: String,
        /// The tensor or metadata key.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
}

/// A [`TensorFileError::Field`].
pub fn field(path: &str, field: &str, reason: impl Into<String>) -> TensorFileError {
    TensorFileError::Field {
        path: path.to_owned(),
        field: field.to_owned(),
        reason: reason.into(),
    }
}

/// A [`TensorFileError::Format`].
pub fn format(path: &str, reason: impl ToString) -> TensorFileError {
    TensorFileError::Format {
        path: path.to_owned(),
        reason: reason.to_string(),
    }
}

/// Little-endian bytes of f32 values.
pub fn le_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Writes f32 tensors (name, shape, values) and one metadata entry `key` =
/// `header` to `path`, through a temporary file.
pub fn write(
    path: &Path,
    tensors: &[(String, Vec<usize>, Vec<f32>)],
    key: &str,
    header: String,
) -> Result<(), TensorFileError> {
    let shown = path.display().to_string();
    let bytes: Vec<Vec<u8>> = tensors.iter().map(|(_, _, v)| le_bytes(v)).collect();
    let mut views = Vec::with_capacity(tensors.len());
    for ((name, shape, _), data) in tensors.iter().zip(&bytes) {
        let view =
            TensorView::new(Dtype::F32, shape.clone(), data).map_err(|e| format(&shown, e))?;
        views.push((name.clone(), view));
    }
    let metadata = HashMap::from([(key.to_owned(), header)]);
    let encoded = safetensors::serialize(views, Some(metadata)).map_err(|e| format(&shown, e))?;
    crate::io::output::write_atomic(path, &encoded).map_err(|source| TensorFileError::Io {
        path: shown,
        source,
    })
}

/// Reads a whole file (errors name it).
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, TensorFileError> {
    crate::resources::read_whole(path).map_err(|source| TensorFileError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// The metadata entry `key` of safetensors bytes; `missing` says what the
/// file is not when it has none.
pub fn metadata_entry(
    data: &[u8],
    shown: &str,
    key: &str,
    missing: &str,
) -> Result<String, TensorFileError> {
    let (_, metadata) = SafeTensors::read_metadata(data).map_err(|e| format(shown, e))?;
    metadata
        .metadata()
        .as_ref()
        .and_then(|m| m.get(key).cloned())
        .ok_or_else(|| field(shown, key, format!("missing: {missing}")))
}

/// Tensor `name` as f32 values, checked to be F32, of `shape` and finite.
pub fn read_f32(
    tensors: &SafeTensors<'_>,
    shown: &str,
    name: &str,
    shape: &[usize],
) -> Result<Vec<f32>, TensorFileError> {
    let view = tensors
        .tensor(name)
        .map_err(|_| field(shown, name, "missing"))?;
    if view.dtype() != Dtype::F32 {
        return Err(field(
            shown,
            name,
            format!("dtype {:?}, expected F32", view.dtype()),
        ));
    }
    if view.shape() != shape {
        return Err(field(
            shown,
            name,
            format!("shape {:?}, expected {shape:?}", view.shape()),
        ));
    }
    let values: Vec<f32> = view
        .data()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(field(shown, name, format!("value {i} is {}", values[i])));
    }
    Ok(values)
}
