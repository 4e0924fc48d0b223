//! Saving and loading trained networks.
//!
//! The format is one JSON object (documented in docs/gwr.md), chosen so that
//! a trained Perception-GWR can be read by other tools and diffed:
//! `format` = "affcore-gwr", `version` = 1, `precision`, `dim`, `label_dim`,
//! `params` (every GWR parameter and option, kebab-case), `neurons`,
//! `weights` (neuron-major, K+1 rows of `dim` values a neuron), `habituation`,
//! `labels`, `edges` (`[a, b, age]` with a < b, sorted) and `previous_bmu`
//! (the context state P, so that a loaded Gamma-GWR continues exactly).
//! Values are written as `f64`, which holds an `f32` exactly. [`save`]
//! writes to a fresh temporary file beside the target and renames it into
//! place, so a file is complete or absent.
//!
//! ```
//! use affcore_gwr::{Network, Preset};
//!
//! let net = Network::<f64>::from_seeds(Preset::Reference.params(), 0, &[0.0, 0.0], &[1.0, 1.0])?;
//! let text = affcore_gwr::file::to_json(&net);
//! let back: Network<f64> = affcore_gwr::file::parse(&text, "in memory".as_ref())?;
//! assert_eq!(back, net);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::borrow::Cow;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::network::Network;
use crate::params::GwrParams;
use crate::real::Real;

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
#[non_exhaustive]
pub enum FileError {
    /// The file cannot be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// The file is read but is not a valid network file.
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Which field is wrong, and how.
        message: String,
    },
}

impl FileError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            FileError::Io { path, .. } | FileError::Invalid { path, .. } => path,
        }
    }

    /// The error of reading or writing `path`.
    pub fn io(path: &Path, source: std::io::Error) -> FileError {
        FileError::Io {
            path: path.to_owned(),
            source,
        }
    }

    fn invalid(path: &Path, message: String) -> FileError {
        FileError::Invalid {
            path: path.to_owned(),
            message,
        }
    }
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

/// The file's text: one JSON object.
pub fn to_json<F: Real>(net: &Network<F>) -> String {
    // Plain numbers, strings and arrays: serialising them cannot fail.
    serde_json::to_string(&to_file(net)).unwrap_or_default()
}

/// Writes `net` to `path`: to a new temporary file beside it (created
/// exclusively, so a planted link is never followed), synced, then renamed
/// over `path`. A crash leaves the old file or none, never half of one.
/// A `path` that exists and is not a regular file is refused; a symbolic
/// link is followed, and its target written.
pub fn save<F: Real>(net: &Network<F>, path: &Path) -> Result<(), FileError> {
    let path: Cow<'_, Path> = match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => {
            Cow::Owned(path.canonicalize().map_err(|e| FileError::io(path, e))?)
        }
        _ => Cow::Borrowed(path),
    };
    let path = &*path;
    if let Ok(m) = std::fs::metadata(path)
        && !m.is_file()
    {
        return Err(FileError::io(
            path,
            std::io::Error::other(
                "exists and is not a regular file; a network is written only to a regular file",
            ),
        ));
    }
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    let io = |e| FileError::io(path, e);
    std::fs::create_dir_all(dir).map_err(io)?;
    let mut builder = tempfile::Builder::new();
    builder.prefix(".affcore-gwr-");
    // A new file's mode (0666 less the umask), as `File::create` gives,
    // not the temporary file's 0600.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(dir).map_err(io)?;
    tmp.write_all(to_json(net).as_bytes()).map_err(io)?;
    tmp.as_file().sync_all().map_err(io)?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    // The rename itself survives a crash once the folder is synced.
    #[cfg(unix)]
    std::fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(io)?;
    Ok(())
}

/// Reads a network file and checks every invariant, converting its values
/// to precision `F`.
pub fn load<F: Real>(path: &Path) -> Result<Network<F>, FileError> {
    let text = std::fs::read_to_string(path).map_err(|e| FileError::io(path, e))?;
    parse::<F>(&text, path)
}

/// Parses a network file's text; `path` names it in errors.
pub fn parse<F: Real>(text: &str, path: &Path) -> Result<Network<F>, FileError> {
    let fail = |message: String| FileError::invalid(path, message);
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
pub fn precision_of(path: &Path) -> Result<String, FileError> {
    let text = std::fs::read_to_string(path).map_err(|e| FileError::io(path, e))?;
    precision_in(&text, path)
}

/// The precision recorded in a network file's text; `path` names it in
/// errors.
pub fn precision_in(text: &str, path: &Path) -> Result<String, FileError> {
    #[derive(Deserialize)]
    struct Head {
        precision: String,
    }
    serde_json::from_str::<Head>(text)
        .map(|h| h.precision)
        .map_err(|e| FileError::invalid(path, format!("not an affcore network file: {e}")))
}
