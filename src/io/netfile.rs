//! Saving and loading trained networks.
//!
//! The format is one JSON object (documented in docs/gwr.md), chosen so that
//! a trained Perception-GWR can be read by other tools and diffed:
//! `format` = "affcore-gwr", `version` = 1, `precision`, `dim`, `label_dim`,
//! `params` (every GWR parameter and option, kebab-case), `neurons`,
//! `weights` (neuron-major, K+1 rows of `dim` values a neuron), `habituation`,
//! `labels`, `edges` (`[a, b, age]` with a < b, sorted) and `previous_bmu`
//! (the context state P, so that a loaded Gamma-GWR continues exactly).
//! Values are written as `f64`, which holds an `f32` exactly. Files are written
//! to a temporary name and renamed, so a file is complete or absent.

use std::path::{Path, PathBuf};

use affcore_components::Real;
use affcore_components::gwr::{GwrParams, Network};
use serde::{Deserialize, Serialize};

use crate::io::output::write_atomic;

/// The `format` field of a network file.
pub const FORMAT: &str = "affcore-gwr";
/// The `version` field this build writes and reads.
pub const VERSION: u32 = 1;

/// A network file as stored.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// "f32" or "f64": the precision the network was trained in.
    pub precision: String,
    /// Input dimension.
    pub dim: usize,
    /// Label length per neuron.
    pub label_dim: usize,
    /// Parameters and options.
    pub params: GwrParams,
    /// Number of neurons.
    pub neurons: usize,
    /// Neuron rows, neuron-major.
    pub weights: Vec<f64>,
    /// Habituation per neuron.
    pub habituation: Vec<f64>,
    /// Labels, `label_dim` per neuron.
    pub labels: Vec<f64>,
    /// Edges as `[a, b, age]`, a < b.
    pub edges: Vec<[u64; 3]>,
    /// The previous BMU's rows P.
    pub previous_bmu: Vec<f64>,
}

/// A network file that cannot be written or loaded.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct NetFileError {
    /// The file.
    pub path: PathBuf,
    /// What is wrong.
    pub message: String,
}

fn to_f64<F: Real>(values: &[F]) -> Vec<f64> {
    values.iter().map(|v| v.to_f64()).collect()
}

fn from_f64<F: Real>(values: &[f64]) -> Vec<F> {
    values.iter().map(|&v| F::from_f64(v)).collect()
}

/// The file form of a network.
pub fn to_file<F: Real>(net: &Network<F>) -> NetworkFile {
    NetworkFile {
        format: FORMAT.into(),
        version: VERSION,
        precision: F::NAME.into(),
        dim: net.dim(),
        label_dim: net.label_dim(),
        params: *net.params(),
        neurons: net.len(),
        weights: to_f64(net.weights()),
        habituation: to_f64(net.habituation()),
        labels: to_f64(net.labels()),
        edges: net
            .edges()
            .edges()
            .iter()
            .map(|e| [u64::from(e.a), u64::from(e.b), e.age])
            .collect(),
        previous_bmu: to_f64(net.previous_bmu()),
    }
}

/// Writes `net` to `path` atomically (temporary file, then rename).
pub fn save<F: Real>(net: &Network<F>, path: &Path) -> Result<(), NetFileError> {
    let fail = |message: String| NetFileError {
        path: path.to_owned(),
        message,
    };
    let json = serde_json::to_vec(&to_file(net)).map_err(|e| fail(e.to_string()))?;
    write_atomic(path, &json).map_err(|e| fail(e.to_string()))
}

/// Reads a network file and checks every invariant, converting its values
/// to precision `F`.
pub fn load<F: Real>(path: &Path) -> Result<Network<F>, NetFileError> {
    let text = std::fs::read_to_string(path).map_err(|e| NetFileError {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    parse::<F>(&text, path)
}

/// Parses a network file's text; `path` names it in errors.
pub fn parse<F: Real>(text: &str, path: &Path) -> Result<Network<F>, NetFileError> {
    let fail = |message: String| NetFileError {
        path: path.to_owned(),
        message,
    };
    let file: NetworkFile = serde_json::from_str(text)
        .map_err(|e| fail(format!("not an affcore network file: {e}")))?;
    if file.format != FORMAT {
        return Err(fail(format!(
            "field `format` is {:?}, expected {FORMAT:?}",
            file.format
        )));
    }
    if file.version != VERSION {
        return Err(fail(format!(
            "field `version` is {}, this build reads version {VERSION}",
            file.version
        )));
    }
    if file.precision != "f32" && file.precision != "f64" {
        return Err(fail(format!(
            "field `precision` is {:?}, expected \"f32\" or \"f64\"",
            file.precision
        )));
    }
    if file.habituation.len() != file.neurons {
        return Err(fail(format!(
            "field `neurons` is {} but `habituation` has {} values",
            file.neurons,
            file.habituation.len()
        )));
    }
    let mut edges = Vec::with_capacity(file.edges.len());
    for (i, &[a, b, age]) in file.edges.iter().enumerate() {
        let (Ok(a), Ok(b)) = (u32::try_from(a), u32::try_from(b)) else {
            return Err(fail(format!(
                "field `edges`: edge {i} has an index out of range"
            )));
        };
        if a >= b {
            return Err(fail(format!(
                "field `edges`: edge {i} is ({a}, {b}): the smaller index comes first, and a \
                 neuron has no edge to itself"
            )));
        }
        if let Some(&(pa, pb, _)) = edges.last()
            && (pa, pb) >= (a, b)
        {
            return Err(fail(format!(
                "field `edges`: edge {i} ({a}, {b}) follows ({pa}, {pb}): edges are sorted and \
                 each pair appears once"
            )));
        }
        edges.push((a, b, age));
    }
    Network::from_parts(
        file.params,
        file.dim,
        file.label_dim,
        from_f64(&file.weights),
        from_f64(&file.habituation),
        from_f64(&file.labels),
        &edges,
        from_f64(&file.previous_bmu),
    )
    .map_err(|e| fail(e.to_string()))
}

/// The precision recorded in a network file, without loading it whole.
pub fn precision_of(path: &Path) -> Result<String, NetFileError> {
    let text = std::fs::read_to_string(path).map_err(|e| NetFileError {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    precision_in(&text, path)
}

/// The precision recorded in a network file's text; `path` names it in
/// errors.
pub fn precision_in(text: &str, path: &Path) -> Result<String, NetFileError> {
    #[derive(Deserialize)]
    struct Head {
        precision: String,
    }
    serde_json::from_str::<Head>(text)
        .map(|h| h.precision)
        .map_err(|e| NetFileError {
            path: path.to_owned(),
            message: format!("not an affcore network file: {e}"),
        })
}
