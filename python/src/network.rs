//! `affcore._native.Network`: a trained GWR or Gamma-GWR in float32 or
//! float64, and the functions that build one (batch training in the
//! engine's World, exactly as `affcore gwr train` does, and online
//! learning).

use std::collections::HashMap;
use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock};

use affcore::engine::training::{TrainFigures, TrainJob, TrainingError, train_in_world_until};
use affcore::gwr::{
    GwrParams, Network, OnlineNetwork, ParamBase, ParamOverrides, Samples, Seeding, TrainConfig,
};
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyValueError};
use pyo3::prelude::*;
use rayon::prelude::*;
use serde::Serialize;

use crate::arrays::{Matrix, Precision, array};

/// A network in the precision it was trained in.
#[derive(Clone)]
enum Net {
    F32(Network<f32>),
    F64(Network<f64>),
}

/// Runs `$body` with `$n` bound to the network, whatever its precision.
macro_rules! each {
    ($net:expr, $n:ident => $body:expr) => {
        match $net {
            Net::F32($n) => $body,
            Net::F64($n) => $body,
        }
    };
}

/// A trained GWR or Gamma-GWR (the engine's `Network`).
#[pyclass(module = "affcore._native", name = "Network")]
pub struct PyNetwork {
    net: Net,
}

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// `params` (a JSON object as [`resolve_params`] returns it) parsed and
/// checked.
fn parse_params(params: &str) -> PyResult<GwrParams> {
    let params: GwrParams =
        serde_json::from_str(params).map_err(|e| value_error(format!("parameters: {e}")))?;
    params.validate().map_err(|e| {
        value_error(format!(
            "parameter `{}` = {}: {}",
            e.field.replace('-', "_"),
            e.value,
            e.reason
        ))
    })?;
    Ok(params)
}

/// The full parameters of a network: `base` (a preset or one of the
/// paper's models, as `affcore gwr train --preset` and scenarios name them)
/// with `overrides` (a JSON object of kebab-case parameter names) applied
/// and checked; returned as a JSON object.
#[pyfunction]
pub fn resolve_params(base: &str, overrides: &str) -> PyResult<String> {
    let base: ParamBase =
        serde_json::from_value(serde_json::Value::String(base.into())).map_err(|_| {
            value_error(format!(
                "base: {base:?} is not one of reference, paper, perception-gwr, \
                 affective-memory, time-perception, social-conditioning, mood"
            ))
        })?;
    let overrides: ParamOverrides =
        serde_json::from_str(overrides).map_err(|e| value_error(format!("parameters: {e}")))?;
    let params = overrides.apply(base.params());
    let text = serde_json::to_string(&params).map_err(value_error)?;
    parse_params(&text)?;
    Ok(text)
}

/// Runs `f` on `threads` worker threads. The first call in a process sizes
/// the engine's pools (the ECS executor's and rayon's, every core by
/// default), as `--threads` does for the CLI; a later call with another
/// count runs rayon's work on a pool of that size. Results do not depend on
/// the count.
pub fn with_threads<R: Send>(threads: Option<usize>, f: impl FnOnce() -> R + Send) -> PyResult<R> {
    if let Some(n) = threads {
        affcore::engine::threads::check_threads(n)
            .map_err(|e| value_error(format!("threads = {n}: {e}")))?;
    }
    affcore::engine::threads::init_threads(threads);
    match threads {
        Some(n) if n != rayon::current_num_threads() => Ok(pool(n)?.install(f)),
        _ => Ok(f()),
    }
}

/// A rayon pool of `n` threads, built once per size and kept (a query in a
/// loop does not start threads every call).
fn pool(n: usize) -> PyResult<Arc<rayon::ThreadPool>> {
    static POOLS: OnceLock<Mutex<HashMap<usize, Arc<rayon::ThreadPool>>>> = OnceLock::new();
    let mut pools = POOLS
        .get_or_init(Mutex::default)
        .lock()
        .map_err(|_| value_error("threads: a thread pool was poisoned"))?;
    if let Some(pool) = pools.get(&n) {
        return Ok(Arc::clone(pool));
    }
    let pool = Arc::new(
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(value_error)?,
    );
    pools.insert(n, Arc::clone(&pool));
    Ok(pool)
}

/// The values of `x` in precision `F`, checked: at least `min_rows` rows of
/// `dim` (if given) finite values.
fn samples<F: Precision>(x: Matrix, dim: Option<usize>, min_rows: usize) -> PyResult<Samples<F>> {
    if x.dim == 0 {
        return Err(value_error(
            "X: rows have 0 values; a network needs at least 1",
        ));
    }
    if let Some(dim) = dim
        && x.dim != dim
    {
        return Err(value_error(format!(
            "X: rows have {} values, the network expects {dim}",
            x.dim
        )));
    }
    if x.rows < min_rows {
        return Err(value_error(format!(
            "X: has {} rows, at least {min_rows} are needed",
            x.rows
        )));
    }
    let width = x.dim;
    let values = F::take(x.values);
    check_finite(&values, width, "X")?;
    Samples::new(width, values).map_err(value_error)
}

/// Refuses the first value of `values` (rows of `width`) that is NaN or
/// infinite, naming `name`, its row and its column.
fn check_finite<F: Precision>(values: &[F], width: usize, name: &str) -> PyResult<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(at) => Err(value_error(format!(
            "{name}: row {}, column {} is {}, which is not a finite number",
            at / width.max(1),
            at % width.max(1),
            values[at]
        ))),
        None => Ok(()),
    }
}

/// What `train` returns beside the network: `affcore gwr train --json`'s
/// figures and each epoch's.
#[derive(Serialize)]
struct Fitted {
    #[serde(flatten)]
    figures: TrainFigures,
    history: Vec<affcore::gwr::EpochStats>,
}

fn train_as<F: Precision>(
    py: Python<'_>,
    params: GwrParams,
    x: Matrix,
    config: TrainConfig,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(Network<F>, String)> {
    let data = Arc::new(samples::<F>(x, None, 2)?);
    let job = TrainJob {
        name: "gwr".into(),
        params,
        label_dim: 0,
        data,
        config,
    };
    // Every few thousand samples the interpreter's signal handlers run, so
    // that Ctrl-C (KeyboardInterrupt) stops a long fit, and `progress` is
    // called with the samples learned and the total (an exception it
    // raises stops the fit too).
    let trained = py.detach(|| {
        with_threads(threads, || {
            train_in_world_until(vec![job], |done, total| {
                Python::attach(|py| {
                    py.check_signals()?;
                    if let Some(progress) = &progress {
                        progress.call1(py, (done, total))?;
                    }
                    Ok::<(), PyErr>(())
                })
            })
        })
    })?;
    let mut trained = trained.map_err(|e| match e {
        TrainingError::Stopped(interrupt) => interrupt,
        other => value_error(other),
    })?;
    let t = trained
        .pop()
        .ok_or_else(|| value_error("training produced no network"))?;
    let fitted = Fitted {
        figures: t.figures(),
        history: t.history,
    };
    let text = serde_json::to_string(&fitted).map_err(value_error)?;
    Ok((t.network, text))
}

/// Trains a new network on the rows of `x` in the engine's World, as
/// `affcore gwr train` does: seeded with rows 0 and 1 (or two drawn with
/// `seed` when `random_seeding`), `epochs` passes in row order (reshuffled
/// each epoch when `shuffle`), the end-of-epoch and end-of-training passes.
/// Returns the network and its figures as JSON (`neurons`, `edges`,
/// `qe_train`, `qe`, `history`). `progress(done, total)`, if given, is
/// called every few thousand samples.
#[pyfunction]
#[pyo3(signature = (params, x, precision, epochs, shuffle, seed, random_seeding, threads=None, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn train(
    py: Python<'_>,
    params: &str,
    x: &Bound<'_, PyAny>,
    precision: &str,
    epochs: usize,
    shuffle: bool,
    seed: u64,
    random_seeding: bool,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(PyNetwork, String)> {
    let params = parse_params(params)?;
    if epochs == 0 {
        return Err(value_error("epochs: must be at least 1"));
    }
    let config = TrainConfig {
        epochs,
        shuffle,
        seed,
        seeding: if random_seeding {
            Seeding::Random
        } else {
            Seeding::FirstTwo
        },
    };
    let x = Matrix::extract(x, "X")?;
    let (net, figures) = match precision {
        "f32" => {
            let (n, f) = train_as::<f32>(py, params, x, config, threads, progress)?;
            (Net::F32(n), f)
        }
        "f64" => {
            let (n, f) = train_as::<f64>(py, params, x, config, threads, progress)?;
            (Net::F64(n), f)
        }
        other => {
            return Err(value_error(format!(
                "precision: {other:?} is not \"f32\" or \"f64\""
            )));
        }
    };
    Ok((PyNetwork { net }, figures))
}

fn online_as<F: Precision>(py: Python<'_>, params: GwrParams, x: Matrix) -> PyResult<Network<F>> {
    let data = samples::<F>(x, None, 2)?;
    py.detach(|| {
        let mut online = OnlineNetwork::new(params, 0).map_err(value_error)?;
        for (i, x) in data.iter().enumerate() {
            online.learn(x).map_err(value_error)?;
            check_signals(i)?;
        }
        online
            .into_network()
            .ok_or_else(|| value_error("X: online learning needs at least 2 rows"))
    })
}

/// Every 4,096 steps of a long loop, the interpreter's signal handlers run
/// (so that Ctrl-C raises KeyboardInterrupt and stops it).
fn check_signals(step: usize) -> PyResult<()> {
    if step % 4096 == 4095 {
        Python::attach(|py| py.check_signals())
    } else {
        Ok(())
    }
}

/// A new network that learns the rows of `x` online, in order, as the
/// engine's `OnlineNetwork` does: seeded with rows 0 and 1, then one
/// learning step on every row (the first two included), with no
/// end-of-epoch pass.
#[pyfunction]
pub fn online(
    py: Python<'_>,
    params: &str,
    x: &Bound<'_, PyAny>,
    precision: &str,
) -> PyResult<PyNetwork> {
    let params = parse_params(params)?;
    let x = Matrix::extract(x, "X")?;
    let net = match precision {
        "f32" => Net::F32(online_as(py, params, x)?),
        "f64" => Net::F64(online_as(py, params, x)?),
        other => {
            return Err(value_error(format!(
                "precision: {other:?} is not \"f32\" or \"f64\""
            )));
        }
    };
    Ok(PyNetwork { net })
}

/// The `k` nearest neurons of each row of `x` in the network's distance,
/// nearest first (ties by lower index). A Gamma-GWR follows the rows as a
/// sequence from its current context (each row's best neuron becomes the
/// next row's past) on a copy, so the network is unchanged; a plain GWR has
/// no context and searches the rows in parallel.
fn search_as<F: Precision>(net: &Network<F>, x: &Samples<F>, k: usize) -> (Vec<i64>, Vec<F>) {
    let mut indices = Vec::with_capacity(x.len() * k);
    let mut distances = Vec::with_capacity(x.len() * k);
    let mut push = |ranked: Vec<(u32, F)>| {
        for (i, d) in ranked {
            indices.push(i64::from(i));
            distances.push(d);
        }
    };
    if net.contexts() == 0 {
        let ranked: Vec<Vec<(u32, F)>> = x
            .values()
            .par_chunks(x.dim())
            .map_init(Vec::new, |g, row| net.rank(row, k, g).unwrap_or_default())
            .collect();
        ranked.into_iter().for_each(&mut push);
    } else {
        let mut copy = net.clone();
        let mut g = Vec::new();
        for row in x.iter() {
            push(copy.recall(row, k, &mut g).unwrap_or_default());
        }
    }
    (indices, distances)
}

fn file_error(e: affcore_gwr::FileError) -> PyErr {
    match &e {
        affcore_gwr::FileError::Io { source, .. }
            if source.kind() == std::io::ErrorKind::NotFound =>
        {
            PyFileNotFoundError::new_err(e.to_string())
        }
        affcore_gwr::FileError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => value_error(e),
    }
}

#[pymethods]
impl PyNetwork {
    /// "f32" or "f64".
    #[getter]
    fn precision(&self) -> &'static str {
        match self.net {
            Net::F32(_) => "f32",
            Net::F64(_) => "f64",
        }
    }

    /// `Network(neurons=..., dim=..., contexts=..., label_dim=...,
    /// precision=...)`.
    fn __repr__(&self) -> String {
        format!(
            "Network(neurons={}, dim={}, contexts={}, label_dim={}, precision='{}')",
            self.__len__(),
            self.dim(),
            self.contexts(),
            self.label_dim(),
            self.precision()
        )
    }

    /// Number of neurons.
    fn __len__(&self) -> usize {
        each!(&self.net, n => n.len())
    }

    /// Values per input vector.
    #[getter]
    fn dim(&self) -> usize {
        each!(&self.net, n => n.dim())
    }

    /// Context descriptors K (0 for a plain GWR).
    #[getter]
    fn contexts(&self) -> usize {
        each!(&self.net, n => n.contexts())
    }

    /// Label values per neuron.
    #[getter]
    fn label_dim(&self) -> usize {
        each!(&self.net, n => n.label_dim())
    }

    /// Every parameter and option, as a JSON object (kebab-case names).
    fn params(&self) -> PyResult<String> {
        serde_json::to_string(each!(&self.net, n => n.params())).map_err(value_error)
    }

    /// Neuron rows, shape (neurons, K + 1, dim): row 0 the weight, rows
    /// 1..K the context descriptors.
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        each!(&self.net, n => array(py, n.weights().to_vec(), [n.len(), n.rows(), n.dim()]))
    }

    /// Habituation counters, shape (neurons,).
    fn habituation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        each!(&self.net, n => array(py, n.habituation().to_vec(), [n.len()]))
    }

    /// Labels, shape (neurons, label_dim).
    fn labels<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        each!(&self.net, n => array(py, n.labels().to_vec(), [n.len(), n.label_dim()]))
    }

    /// The previous best-matching unit's rows (the context state), shape
    /// (K + 1, dim).
    fn previous_bmu<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        each!(&self.net, n => array(py, n.previous_bmu().to_vec(), [n.rows(), n.dim()]))
    }

    /// Edges as rows `[a, b, age]` with a < b, sorted; shape (edges, 3).
    fn edges<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let edges = each!(&self.net, n => n.edges().edges());
        let mut values = Vec::with_capacity(edges.len() * 3);
        for e in &edges {
            let age = i64::try_from(e.age).unwrap_or(i64::MAX);
            values.extend([i64::from(e.a), i64::from(e.b), age]);
        }
        array(py, values, [edges.len(), 3])
    }

    /// Gives every neuron the label in the matching row of `labels`, shape
    /// (neurons, label_dim).
    fn set_labels(&mut self, labels: &Bound<'_, PyAny>) -> PyResult<()> {
        let labels = Matrix::extract(labels, "labels")?;
        fn set<F: Precision>(n: &mut Network<F>, labels: Matrix) -> PyResult<()> {
            if labels.rows != n.len() {
                return Err(value_error(format!(
                    "labels: has {} rows, the network has {} neurons",
                    labels.rows,
                    n.len()
                )));
            }
            let width = labels.dim;
            let values = F::take(labels.values);
            check_finite(&values, width, "labels")?;
            n.set_label_dim(width);
            for (i, label) in values.chunks_exact(width.max(1)).enumerate() {
                n.set_label(i as u32, &label[..width]);
            }
            Ok(())
        }
        each!(&mut self.net, n => set(n, labels))
    }

    /// One online learning step on each row of `x`, in order (no
    /// end-of-epoch pass).
    fn learn(&mut self, py: Python<'_>, x: &Bound<'_, PyAny>) -> PyResult<()> {
        let x = Matrix::extract(x, "X")?;
        fn learn<F: Precision>(py: Python<'_>, n: &mut Network<F>, x: Matrix) -> PyResult<()> {
            let data = samples::<F>(x, Some(n.dim()), 1)?;
            py.detach(|| {
                let mut g = Vec::new();
                for (i, row) in data.iter().enumerate() {
                    n.step(row, &mut g).map_err(value_error)?;
                    check_signals(i)?;
                }
                Ok(())
            })
        }
        each!(&mut self.net, n => learn(py, n, x))
    }

    /// The `k` nearest neurons of each row of `x`: indices (rows, k) as
    /// int64 and distances (rows, k) in the network's precision.
    #[pyo3(signature = (x, k, threads=None))]
    fn search<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        k: usize,
        threads: Option<usize>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let x = Matrix::extract(x, "X")?;
        let neurons = self.__len__();
        if k == 0 || k > neurons {
            return Err(value_error(format!(
                "k: is {k}, the network has {neurons} neurons (1 <= k <= {neurons})"
            )));
        }
        fn run<'py, F: Precision>(
            py: Python<'py>,
            n: &Network<F>,
            x: Matrix,
            k: usize,
            threads: Option<usize>,
        ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
            let rows = x.rows;
            let data = samples::<F>(x, Some(n.dim()), 0)?;
            let (i, d) = py.detach(|| with_threads(threads, || search_as(n, &data, k)))?;
            Ok((array(py, i, [rows, k])?, array(py, d, [rows, k])?))
        }
        each!(&self.net, n => run(py, n, x, k, threads))
    }

    /// The network in the engine's network file format (JSON text).
    fn to_json(&self) -> PyResult<String> {
        Ok(each!(&self.net, n => affcore_gwr::file::to_json(n)))
    }

    /// A network from network-file text; `source` names it in errors.
    #[staticmethod]
    #[pyo3(signature = (text, source="<text>"))]
    fn from_json(text: &str, source: &str) -> PyResult<PyNetwork> {
        let path = Path::new(source);
        let net = match affcore_gwr::file::precision_in(text, path)
            .map_err(value_error)?
            .as_str()
        {
            "f32" => Net::F32(affcore_gwr::file::parse(text, path).map_err(value_error)?),
            _ => Net::F64(affcore_gwr::file::parse(text, path).map_err(value_error)?),
        };
        Ok(PyNetwork { net })
    }

    /// Writes the network file to `path` (complete or absent).
    fn save(&self, path: std::path::PathBuf) -> PyResult<()> {
        each!(&self.net, n => affcore_gwr::file::save(n, &path)).map_err(file_error)
    }

    /// Reads a network file, in the precision it records.
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<PyNetwork> {
        // Read once, refused where the memory the process has cannot hold
        // it, then parsed in the precision it records.
        let text = affcore::resources::read_whole_string(&path)
            .map_err(|e| file_error(affcore_gwr::file::FileError::io(&path, e)))?;
        let net = match affcore_gwr::file::precision_in(&text, &path)
            .map_err(file_error)?
            .as_str()
        {
            "f32" => Net::F32(affcore_gwr::file::parse(&text, &path).map_err(file_error)?),
            _ => Net::F64(affcore_gwr::file::parse(&text, &path).map_err(file_error)?),
        };
        Ok(PyNetwork { net })
    }

    /// Whether two networks are equal (the same parameters, neurons,
    /// edges and context state, in the same precision).
    fn __eq__(&self, other: &PyNetwork) -> bool {
        match (&self.net, &other.net) {
            (Net::F32(a), Net::F32(b)) => a == b,
            (Net::F64(a), Net::F64(b)) => a == b,
            _ => false,
        }
    }

    /// Pickles as its network-file text.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_json = py.get_type::<PyNetwork>().getattr("from_json")?;
        Ok((from_json, (self.to_json()?,)))
    }

    /// A copy.
    fn copy(&self) -> PyNetwork {
        PyNetwork {
            net: self.net.clone(),
        }
    }
}
