//! MCCNN files: safetensors with every parameter by name (little-endian
//! f32, the shapes of [`Architecture::parameters`]) and one metadata entry,
//! `affcore-mccnn`, a JSON header (format version, kind, architecture,
//! input normalisation, and how the model was trained).
//!
//! A **model** holds the parameters the validation split picked. A
//! **checkpoint** (written after every epoch next to the model, as
//! `MODEL.checkpoint`) holds the latest parameters, the Adam moments
//! (`adam.m.<name>`, `adam.v.<name>`) and the best parameters so far
//! (`best.<name>`), so that training resumes exactly where it stopped. Both
//! are written to a temporary file and renamed: complete or absent. Loading
//! checks the format, the header, every name, dtype, shape and value, and
//! names the file and the field of the first problem.

use std::path::Path;

use safetensors::tensor::SafeTensors;
use serde::{Deserialize, Serialize};

use super::network::{Architecture, Normalisation};
use super::train::{EpochRecord, MccnnConfig};
use crate::io::tensor_file::{field, format, metadata_entry, read_bytes, read_f32, write};

/// Why an MCCNN file cannot be used.
pub use crate::io::tensor_file::TensorFileError as ModelFileError;

/// The metadata key of the header.
pub const METADATA_KEY: &str = "affcore-mccnn";
/// The format version this build writes and reads.
pub const VERSION: u32 = 1;

/// What the file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FileKind {
    /// A trained model.
    Model,
    /// Training state after an epoch.
    Checkpoint,
}

/// How a model was trained (part of the header).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct TrainingInfo {
    /// The training configuration.
    pub config: MccnnConfig,
    /// Fingerprint of the training folder's clips (see
    /// [`super::data::fingerprint`]).
    pub data_fingerprint: String,
    /// Clips in the training folder.
    pub clips: usize,
    /// Epochs completed.
    pub epochs_done: usize,
    /// Adam steps taken.
    pub steps: u64,
    /// The epoch whose parameters the model holds (1-based).
    pub best_epoch: usize,
    /// Mean validation CCC of that epoch.
    pub best_score: f64,
    /// Every epoch so far.
    pub history: Vec<EpochRecord>,
}

/// The JSON header.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct Header {
    /// Format version.
    pub version: u32,
    /// Model or checkpoint.
    pub kind: FileKind,
    /// Filter counts.
    pub architecture: Architecture,
    /// Input normalisation.
    pub normalisation: Normalisation,
    /// Training record.
    pub training: TrainingInfo,
}

/// A trained MCCNN.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// The header (kind `model`).
    pub header: Header,
    /// Parameters in [`Architecture::parameters`] order.
    pub params: Vec<Vec<f32>>,
}

/// Training state after an epoch.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// The header (kind `checkpoint`).
    pub header: Header,
    /// The latest parameters.
    pub params: Vec<Vec<f32>>,
    /// Adam's first moments.
    pub m: Vec<Vec<f32>>,
    /// Adam's second moments.
    pub v: Vec<Vec<f32>>,
    /// The best parameters so far.
    pub best: Vec<Vec<f32>>,
}

fn encode(
    header: &Header,
    groups: &[(&str, &[Vec<f32>])],
    path: &Path,
) -> Result<(), ModelFileError> {
    let shapes = header.architecture.parameters();
    let mut tensors = Vec::new();
    for (prefix, values) in groups {
        for (shape, v) in shapes.iter().zip(values.iter()) {
            tensors.push((
                format!("{prefix}{}", shape.name),
                shape.shape.clone(),
                v.clone(),
            ));
        }
    }
    let json = serde_json::to_string(header).map_err(|e| format(&path.display().to_string(), e))?;
    write(path, &tensors, METADATA_KEY, json)
}

/// Saves a model.
pub fn save_model(model: &Model, path: &Path) -> Result<(), ModelFileError> {
    encode(&model.header, &[("", &model.params)], path)
}

/// Saves a checkpoint.
pub fn save_checkpoint(c: &Checkpoint, path: &Path) -> Result<(), ModelFileError> {
    encode(
        &c.header,
        &[
            ("", &c.params),
            ("adam.m.", &c.m),
            ("adam.v.", &c.v),
            ("best.", &c.best),
        ],
        path,
    )
}

struct Parsed<'a> {
    header: Header,
    tensors: SafeTensors<'a>,
    shown: String,
}

fn parse<'a>(data: &'a [u8], shown: &str, kind: FileKind) -> Result<Parsed<'a>, ModelFileError> {
    let tensors = SafeTensors::deserialize(data).map_err(|e| format(shown, e))?;
    let json = metadata_entry(data, shown, METADATA_KEY, "not an MCCNN file")?;
    let header: Header = serde_json::from_str(&json)
        .map_err(|e| field(shown, METADATA_KEY, format!("not a valid header: {e}")))?;
    if header.version != VERSION {
        return Err(field(
            shown,
            "version",
            format!("{}: this build reads version {VERSION}", header.version),
        ));
    }
    if header.kind != kind {
        let want = match kind {
            FileKind::Model => "a model (this is a checkpoint: resume training with it)",
            FileKind::Checkpoint => "a checkpoint (this is a trained model)",
        };
        return Err(field(
            shown,
            "kind",
            format!("{:?}: expected {want}", header.kind),
        ));
    }
    header
        .architecture
        .validate()
        .map_err(|e| field(shown, "architecture", e))?;
    let n = &header.normalisation;
    for (name, [m, s]) in [
        ("normalisation.face", n.face),
        ("normalisation.audio", n.audio),
    ] {
        if !m.is_finite() || !s.is_finite() || s <= 0.0 {
            return Err(field(
                shown,
                name,
                format!("[{m}, {s}]: the mean must be finite and the deviation positive"),
            ));
        }
    }
    Ok(Parsed {
        header,
        tensors,
        shown: shown.to_owned(),
    })
}

impl Parsed<'_> {
    fn group(&self, prefix: &str) -> Result<Vec<Vec<f32>>, ModelFileError> {
        let shown = &self.shown;
        let mut out = Vec::new();
        for shape in self.header.architecture.parameters() {
            let name = format!("{prefix}{}", shape.name);
            let values = read_f32(&self.tensors, shown, &name, &shape.shape)?;
            out.push(values);
        }
        Ok(out)
    }

    fn no_others(&self, prefixes: &[&str]) -> Result<(), ModelFileError> {
        let known: std::collections::HashSet<String> = prefixes
            .iter()
            .flat_map(|p| {
                self.header
                    .architecture
                    .parameters()
                    .into_iter()
                    .map(move |s| format!("{p}{}", s.name))
            })
            .collect();
        let mut names = self.tensors.names();
        names.sort();
        match names.into_iter().find(|n| !known.contains(*n)) {
            Some(n) => Err(field(&self.shown, n, "not a tensor of this architecture")),
            None => Ok(()),
        }
    }
}

/// Parses model bytes; `shown` names the source in errors.
pub fn parse_model(data: &[u8], shown: &str) -> Result<Model, ModelFileError> {
    let p = parse(data, shown, FileKind::Model)?;
    p.no_others(&[""])?;
    Ok(Model {
        params: p.group("")?,
        header: p.header,
    })
}

/// Loads a model saved by [`save_model`].
pub fn load_model(path: &Path) -> Result<Model, ModelFileError> {
    parse_model(&read_bytes(path)?, &path.display().to_string())
}

/// Loads a checkpoint saved by [`save_checkpoint`].
pub fn load_checkpoint(path: &Path) -> Result<Checkpoint, ModelFileError> {
    parse_checkpoint(&read_bytes(path)?, &path.display().to_string())
}

/// Parses checkpoint bytes; `shown` names the source in errors.
pub fn parse_checkpoint(data: &[u8], shown: &str) -> Result<Checkpoint, ModelFileError> {
    let p = parse(data, shown, FileKind::Checkpoint)?;
    p.no_others(&["", "adam.m.", "adam.v.", "best."])?;
    Ok(Checkpoint {
        params: p.group("")?,
        m: p.group("adam.m.")?,
        v: p.group("adam.v.")?,
        best: p.group("best.")?,
        header: p.header,
    })
}
