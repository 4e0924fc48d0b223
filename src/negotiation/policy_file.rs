//! The trained policy on disk: a safetensors file with the actor's four
//! tensors (`actor.hidden.weight` [4, 50], `actor.hidden.bias` [50],
//! `actor.output.weight` [50, 1], `actor.output.bias` [1], little-endian
//! f32) and one metadata entry, `affcore-policy` = `{"version":1,
//! "max_step":<the action range it was trained with>}` (one entry, because
//! the format stores metadata as an unordered map and the file must be the
//! same bytes for the same policy). Written to a temporary file and renamed
//! (complete or absent); loading checks the format, every name, dtype, shape
//! and value, and names the file and tensor of the first problem.

use std::collections::HashMap;
use std::path::Path;

use burn::prelude::*;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use super::ddpg::{Actor, HIDDEN, STATE, linear_from};
use crate::output::write_atomic;

/// Why a policy file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum PolicyFileError {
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

/// A policy as saved: the actor and the action range.
pub struct PolicyFile {
    /// The actor.
    pub actor: Actor,
    /// Largest change of the participant's share per update.
    pub max_step: f64,
    /// The same actor as plain arrays (for many sessions at once).
    pub plain: affcore_components::negotiation::PlainActor,
}

/// The metadata key of the policy's header.
const METADATA_KEY: &str = "affcore-policy";

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PolicyHeader {
    version: u32,
    max_step: f64,
}

const LAYERS: [(&str, [usize; 2]); 2] = [("hidden", [STATE, HIDDEN]), ("output", [HIDDEN, 1])];

fn values(t: &Tensor<2>) -> Vec<f32> {
    t.clone()
        .into_data()
        .try_to_vec::<f32>()
        .unwrap_or_default()
}

fn bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Saves `actor` with its action range.
pub fn save(actor: &Actor, max_step: f64, path: &Path) -> Result<(), PolicyFileError> {
    let shown = path.display().to_string();
    let mut buffers: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    for (name, layer) in [("hidden", &actor.hidden), ("output", &actor.output)] {
        let w = layer.weight.val();
        buffers.push((
            format!("actor.{name}.weight"),
            w.dims().to_vec(),
            bytes(&values(&w)),
        ));
        if let Some(b) = &layer.bias {
            let b = b.val();
            let v = b
                .clone()
                .into_data()
                .try_to_vec::<f32>()
                .unwrap_or_default();
            buffers.push((format!("actor.{name}.bias"), b.dims().to_vec(), bytes(&v)));
        }
    }
    let mut views = Vec::with_capacity(buffers.len());
    for (name, shape, data) in &buffers {
        let view = TensorView::new(Dtype::F32, shape.clone(), data).map_err(|e| {
            PolicyFileError::Format {
                path: shown.clone(),
                reason: e.to_string(),
            }
        })?;
        views.push((name.clone(), view));
    }
    let header = serde_json::to_string(&PolicyHeader {
        version: 1,
        max_step,
    })
    .map_err(|e| PolicyFileError::Format {
        path: shown.clone(),
        reason: e.to_string(),
    })?;
    let metadata = HashMap::from([(METADATA_KEY.to_owned(), header)]);
    let encoded =
        safetensors::serialize(views, Some(metadata)).map_err(|e| PolicyFileError::Format {
            path: shown.clone(),
            reason: e.to_string(),
        })?;
    write_atomic(path, &encoded).map_err(|source| PolicyFileError::Io {
        path: shown,
        source,
    })
}

/// Loads a policy saved by [`save`] onto `device`.
pub fn load(path: &Path, device: &Device) -> Result<PolicyFile, PolicyFileError> {
    let shown = path.display().to_string();
    let data = std::fs::read(path).map_err(|source| PolicyFileError::Io {
        path: shown.clone(),
        source,
    })?;
    parse(&data, &shown, device)
}

/// Parses policy bytes; `shown` names the source in errors.
pub fn parse(data: &[u8], shown: &str, device: &Device) -> Result<PolicyFile, PolicyFileError> {
    let field = |field: &str, reason: String| PolicyFileError::Field {
        path: shown.to_owned(),
        field: field.to_owned(),
        reason,
    };
    let (_, metadata) = SafeTensors::read_metadata(data).map_err(|e| PolicyFileError::Format {
        path: shown.to_owned(),
        reason: e.to_string(),
    })?;
    let meta = metadata.metadata().clone().unwrap_or_default();
    let header = meta.get(METADATA_KEY).ok_or_else(|| {
        field(
            METADATA_KEY,
            "missing: not an affcore policy file".to_owned(),
        )
    })?;
    let header: PolicyHeader = serde_json::from_str(header)
        .map_err(|e| field(METADATA_KEY, format!("{e}: {header:?}")))?;
    if header.version != 1 {
        return Err(field(
            &format!("{METADATA_KEY}.version"),
            format!("is {}, expected 1", header.version),
        ));
    }
    let max_step = header.max_step;
    if !(max_step.is_finite() && max_step > 0.0) {
        return Err(field(
            &format!("{METADATA_KEY}.max_step"),
            format!("is {max_step}, expected a positive number"),
        ));
    }
    let tensors = SafeTensors::deserialize(data).map_err(|e| PolicyFileError::Format {
        path: shown.to_owned(),
        reason: e.to_string(),
    })?;
    let read = |name: &str, shape: &[usize]| -> Result<Vec<f32>, PolicyFileError> {
        let view = tensors
            .tensor(name)
            .map_err(|_| field(name, "missing".to_owned()))?;
        if view.dtype() != Dtype::F32 {
            return Err(field(
                name,
                format!("dtype {:?}, expected F32", view.dtype()),
            ));
        }
        if view.shape() != shape {
            return Err(field(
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
            return Err(field(name, format!("value {i} is {}", values[i])));
        }
        Ok(values)
    };
    let mut layers = Vec::with_capacity(2);
    let mut raw = Vec::with_capacity(2);
    for (name, [inputs, outputs]) in LAYERS {
        let weight = read(&format!("actor.{name}.weight"), &[inputs, outputs])?;
        let bias = read(&format!("actor.{name}.bias"), &[outputs])?;
        raw.push((weight.clone(), bias.clone()));
        layers.push(linear_from(weight, bias, [inputs, outputs], device));
    }
    let output_raw = raw
        .pop()
        .ok_or_else(|| field("actor", "no layers".to_owned()))?;
    let hidden_raw = raw
        .pop()
        .ok_or_else(|| field("actor", "no layers".to_owned()))?;
    let plain = affcore_components::negotiation::PlainActor::new(hidden_raw, output_raw, max_step)
        .ok_or_else(|| field("actor", "layer shapes do not match the actor".to_owned()))?;
    let output = layers
        .pop()
        .ok_or_else(|| field("actor", "no layers".to_owned()))?;
    let hidden = layers
        .pop()
        .ok_or_else(|| field("actor", "no layers".to_owned()))?;
    Ok(PolicyFile {
        actor: Actor::from_layers(hidden, output),
        max_step,
        plain,
    })
}
