//! The trained policy on disk: a safetensors file with the actor's four
//! tensors (`actor.hidden.weight` `[4, 50]`, `actor.hidden.bias` `[50]`,
//! `actor.output.weight` `[50, 1]`, `actor.output.bias` `[1]`, little-endian
//! f32) and one metadata entry, `affcore-policy` = `{"version":1,
//! "max_step":<the action range it was trained with>}` (one entry, because
//! the format stores metadata as an unordered map and the file must be the
//! same bytes for the same policy). Written to a temporary file and renamed
//! (complete or absent); loading checks the format, every name, dtype, shape
//! and value, and names the file and tensor of the first problem.

use std::path::Path;

use burn::prelude::*;
use safetensors::tensor::SafeTensors;

use super::ddpg::{Actor, HIDDEN, STATE, linear_from};
use crate::io::tensor_file::{
    field as field_error, format, metadata_entry, read_bytes, read_f32, write,
};

/// Why a policy file cannot be used.
pub use crate::io::tensor_file::TensorFileError as PolicyFileError;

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

fn values<const D: usize>(t: &Tensor<D>) -> Vec<f32> {
    t.clone()
        .into_data()
        .try_to_vec::<f32>()
        .unwrap_or_default()
}

/// Whether every weight and bias of `actor` is a finite number (training
/// that diverged leaves NaN or infinities).
pub fn is_finite(actor: &Actor) -> bool {
    [&actor.hidden, &actor.output].into_iter().all(|layer| {
        values(&layer.weight.val()).iter().all(|v| v.is_finite())
            && layer
                .bias
                .as_ref()
                .is_none_or(|b| values(&b.val()).iter().all(|v| v.is_finite()))
    })
}

/// Saves `actor` with its action range.
pub fn save(actor: &Actor, max_step: f64, path: &Path) -> Result<(), PolicyFileError> {
    let shown = path.display().to_string();
    let mut tensors: Vec<(String, Vec<usize>, Vec<f32>)> = Vec::new();
    for (name, layer) in [("hidden", &actor.hidden), ("output", &actor.output)] {
        let w = layer.weight.val();
        tensors.push((
            format!("actor.{name}.weight"),
            w.dims().to_vec(),
            values(&w),
        ));
        if let Some(b) = &layer.bias {
            let b = b.val();
            tensors.push((format!("actor.{name}.bias"), b.dims().to_vec(), values(&b)));
        }
    }
    let header = serde_json::to_string(&PolicyHeader {
        version: 1,
        max_step,
    })
    .map_err(|e| format(&shown, e))?;
    write(path, &tensors, METADATA_KEY, header)
}

/// Loads a policy saved by [`save`] onto `device`.
pub fn load(path: &Path, device: &Device) -> Result<PolicyFile, PolicyFileError> {
    let data = read_bytes(path)?;
    parse(&data, &path.display().to_string(), device)
}

/// The largest weight or bias a policy file may hold. The policy's state
/// lies in [-1, 1]^4, so with every weight within 1e6 its hidden units stay
/// below 5e6 and its output below 3e14: finite in single precision, where a
/// weight of 1e30 makes the offer NaN. Trained weights are of order 1.
pub const MAX_WEIGHT: f32 = 1e6;

/// Parses policy bytes; `shown` names the source in errors.
pub fn parse(data: &[u8], shown: &str, device: &Device) -> Result<PolicyFile, PolicyFileError> {
    let field = |field: &str, reason: String| field_error(shown, field, reason);
    let header = metadata_entry(data, shown, METADATA_KEY, "not an affcore policy file")?;
    let header = header.as_str();
    let header: PolicyHeader = serde_json::from_str(header)
        .map_err(|e| field(METADATA_KEY, format!("{e}: {header:?}")))?;
    if header.version != 1 {
        return Err(field(
            &format!("{METADATA_KEY}.version"),
            format!("is {}, expected 1", header.version),
        ));
    }
    let max_step = header.max_step;
    // The range pre-training accepts (`pretrain.env.max-step`): a step
    // is a share of the 100 points.
    if !(max_step.is_finite() && max_step > 0.0 && max_step <= 1.0) {
        return Err(field(
            &format!("{METADATA_KEY}.max_step"),
            format!("is {max_step}, expected a share of the points in (0, 1]"),
        ));
    }
    let tensors = SafeTensors::deserialize(data).map_err(|e| format(shown, e))?;
    let read = |name: &str, shape: &[usize]| read_f32(&tensors, shown, name, shape);
    let mut layers = Vec::with_capacity(2);
    let mut raw = Vec::with_capacity(2);
    for (name, [inputs, outputs]) in LAYERS {
        let weight = read(&format!("actor.{name}.weight"), &[inputs, outputs])?;
        let bias = read(&format!("actor.{name}.bias"), &[outputs])?;
        for (tensor, values) in [("weight", &weight), ("bias", &bias)] {
            if let Some(i) = values.iter().position(|v| v.abs() > MAX_WEIGHT) {
                return Err(field(
                    &format!("actor.{name}.{tensor}[{i}]"),
                    format!(
                        "is {}: a trained policy's weights lie within +-{MAX_WEIGHT:e} (larger \
                         ones overflow its offers)",
                        values[i]
                    ),
                ));
            }
        }
        raw.push((weight.clone(), bias.clone()));
        layers.push(linear_from(weight, bias, [inputs, outputs], device));
    }
    // Every tensor the actor has is there; one it does not have is a file
    // of another network (or of a later version), not one to run with
    // part of it ignored.
    let expected: Vec<String> = LAYERS
        .iter()
        .flat_map(|(name, _)| [format!("actor.{name}.weight"), format!("actor.{name}.bias")])
        .collect();
    if let Some(extra) = tensors
        .names()
        .into_iter()
        .filter(|n| !expected.iter().any(|e| e == *n))
        .min()
    {
        return Err(field(
            extra,
            format!(
                "a tensor the actor does not have (a policy file holds {} only)",
                expected.join(", ")
            ),
        ));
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
