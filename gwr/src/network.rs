//! One GWR / Gamma-GWR network on contiguous storage, and the phases of its
//! learning step.
//!
//! The step is split into the phases that the ECS schedules as systems
//! (context, search, aging, insertion or adaptation, pruning, isolated-neuron
//! removal); [`Network::step`] runs the same functions in the same order, so
//! the math is usable without a World and both paths give identical maps.
//! The order within a step is the one the GWR specification fixes: global
//! context, distances, b and s, P <- W_b, aging, then insertion or update,
//! then per-step pruning and per-step isolated removal.

use crate::edges::{EdgeGraph, remove_rows};
use crate::params::{
    BmuOrder, ContextRule, Distance, EdgeAging, GwrParams, InvalidParam, IsolatedRemoval, Pruning,
};
use crate::real::Real;
use crate::search::heads::Heads;
use crate::search::kernel::{
    Winners, all_finite, blend, collapse, collapse2, gamma_distances, keeps_heads, move_towards,
    nearest_weight, weight_distances, winners_with_heads,
};

/// Why a network operation failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GwrError {
    /// A parameter is out of range.
    #[error(transparent)]
    Param(#[from] InvalidParam),
    /// An input vector of the wrong length.
    #[error("input has {found} values, the network expects {expected}")]
    Dimension {
        /// The network's input dimension.
        expected: usize,
        /// The input's length.
        found: usize,
    },
    /// An input value that is NaN or infinite.
    #[error("input value {index} is {value}, which is not a finite number")]
    NonFinite {
        /// Position within the vector.
        index: usize,
        /// The value, as text.
        value: String,
    },
    /// The network's input dimension is zero.
    #[error("a network needs an input dimension of at least 1")]
    ZeroDimension,
}

/// What a step did with the sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepKind {
    /// A new neuron was inserted between b and s; nothing was adapted.
    Insert,
    /// b and its neighbours were adapted and habituated.
    Update,
}

/// What one learning step found and changed.
#[derive(Clone, Debug, PartialEq)]
pub struct StepReport<F> {
    /// The BMU and second-best unit, with distances taken before any update.
    pub winners: Winners<F>,
    /// Insertion or update.
    pub outcome: StepKind,
    /// Index of the inserted neuron, if any.
    pub inserted: Option<u32>,
    /// Edges removed by per-step pruning.
    pub pruned: usize,
    /// Indices (before removal, ascending) of neurons removed for being isolated.
    pub removed: Vec<u32>,
}

/// One neuron found by a nearest-neuron query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nearest<'a, F> {
    /// The neuron's index.
    pub index: u32,
    /// Euclidean distance from the query to the neuron's weight.
    pub distance: F,
    /// The neuron's label vector (empty if the network has none).
    pub label: &'a [F],
}

/// Parameters converted once to the network's precision.
#[derive(Clone, Debug, PartialEq)]
struct Constants<F> {
    activation_threshold: F,
    habituation_threshold: F,
    tau_b: F,
    tau_n: F,
    kappa: F,
    habituation_floor: F,
    eps_b: F,
    eps_n: F,
    beta: F,
    one_minus_beta: F,
    factor: F,
    one_minus_factor: F,
}

impl<F: Real> Constants<F> {
    fn new(p: &GwrParams) -> Self {
        let f = F::from_f64;
        Constants {
            activation_threshold: f(p.activation_threshold),
            habituation_threshold: f(p.habituation_threshold),
            tau_b: f(p.tau_b),
            tau_n: f(p.tau_n),
            kappa: f(p.kappa),
            habituation_floor: f(1.0 - 1.0 / p.kappa),
            eps_b: f(p.eps_b),
            eps_n: f(p.eps_n),
            beta: f(p.beta),
            one_minus_beta: f(1.0 - p.beta),
            factor: f(p.new_node_factor),
            one_minus_factor: f(1.0 - p.new_node_factor),
        }
    }
}

/// A GWR network (K = 0) or Gamma-GWR network (K > 0) with at least two
/// neurons.
///
/// Storage is structure-of-arrays: `weights` holds every neuron's K+1 rows
/// back to back (`rows() * dim()` values a neuron), `habituation` one counter
/// a neuron, `labels` `label_dim()` values a neuron. This is the one copy of
/// each value; the ECS neuron entities refer to it by index. Two networks are
/// equal when every stored value is bit-for-bit the same.
///
/// Under the reference distance with contexts (K > 0), the network also
/// keeps each neuron's collapsed rows r_i = sum_k alpha_k W_{i,k} (`dim`
/// values a neuron), recomputed from the rows whenever they change: the
/// distance || sum_k alpha_k (W_{i,k} - G_k) || is then || r_i - g~ || with
/// g~ = sum_k alpha_k G_k, so a search reads `dim` values a neuron instead of
/// (K + 1) `dim`. The collapsed rows are a function of the weights, not a
/// stored part of the network (files and equality leave them out).
///
/// Where the pruned search runs (a CPU with AVX-512F, 32 neurons or more,
/// searched rows of 64 values or more), the network also keeps the heads of
/// its searched rows, transposed (`components/src/gwr/heads.rs`), rewritten
/// whenever a searched row changes; they too are a function of the weights.
#[derive(Clone, Debug)]
pub struct Network<F: Real> {
    params: GwrParams,
    dim: usize,
    label_dim: usize,
    alphas: Vec<F>,
    c: Constants<F>,
    weights: Vec<F>,
    habituation: Vec<F>,
    labels: Vec<F>,
    collapsed: Vec<F>,
    heads: Heads,
    edges: EdgeGraph,
    previous_bmu: Vec<F>,
    isolated_pending: bool,
    changes: Changes,
}

/// A point in a network's history of row changes ([`Network::revision`]):
/// a cache of values computed from the neurons' rows (a readout of each
/// neuron, a plot) keeps the revision it was computed at and asks
/// [`Network::changed_since`] which neurons to compute again.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Revision {
    layout: u64,
    count: u64,
}

/// Which neurons' rows changed when: each neuron's stamp is the count of
/// row changes at its last one. The layout names the neurons' numbering: it
/// is new for every network built or copied and after every removal, so a
/// revision of another network, or from before neurons were renumbered,
/// matches no later one.
#[derive(Debug)]
struct Changes {
    layout: u64,
    count: u64,
    stamps: Vec<u64>,
}

impl Changes {
    fn new(neurons: usize) -> Changes {
        Changes {
            layout: fresh_layout(),
            count: 0,
            stamps: vec![0; neurons],
        }
    }

    /// Neuron `i`'s rows have changed.
    fn touch(&mut self, i: u32) {
        self.count += 1;
        self.stamps[i as usize] = self.count;
    }

    /// A neuron was added after the others.
    fn push(&mut self) {
        self.count += 1;
        self.stamps.push(self.count);
    }

    /// The neurons `removed` are gone and the others renumbered.
    fn remove(&mut self, removed: &[u32]) {
        remove_rows(&mut self.stamps, 1, removed);
        self.layout = fresh_layout();
    }
}

impl Clone for Changes {
    /// A copy is another network: its revisions are its own.
    fn clone(&self) -> Changes {
        Changes {
            layout: fresh_layout(),
            count: self.count,
            stamps: self.stamps.clone(),
        }
    }
}

/// A layout no network has had.
fn fresh_layout() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// The heap a network holds, by what holds it: bytes of its buffers'
/// capacities (what an allocator counts, less its own overhead).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct HeapBytes {
    /// The neurons' K + 1 rows (weight and contexts).
    pub rows: usize,
    /// The collapsed rows the reference distance searches (empty otherwise).
    pub collapsed: usize,
    /// The pruned search's transposed heads (large networks only).
    pub heads: usize,
    /// Habituation counters.
    pub habituation: usize,
    /// Labels.
    pub labels: usize,
    /// The edge graph.
    pub edges: usize,
    /// The previous BMU's rows, the alphas and the neurons' change counts.
    pub other: usize,
}

impl HeapBytes {
    /// Everything.
    pub fn total(&self) -> usize {
        self.rows
            + self.collapsed
            + self.heads
            + self.habituation
            + self.labels
            + self.edges
            + self.other
    }
}

impl std::ops::AddAssign for HeapBytes {
    fn add_assign(&mut self, o: HeapBytes) {
        self.rows += o.rows;
        self.collapsed += o.collapsed;
        self.heads += o.heads;
        self.habituation += o.habituation;
        self.labels += o.labels;
        self.edges += o.edges;
        self.other += o.other;
    }
}

impl<F: Real> PartialEq for Network<F> {
    fn eq(&self, other: &Self) -> bool {
        self.params == other.params
            && self.dim == other.dim
            && self.label_dim == other.label_dim
            && self.weights == other.weights
            && self.habituation == other.habituation
            && self.labels == other.labels
            && self.edges == other.edges
            && self.previous_bmu == other.previous_bmu
    }
}

/// Makes room for `extra` more values, growing by an eighth of the length
/// at least: a map of a few dozen neurons of 11 rows (an affective memory)
/// then holds about 6 % more than it needs on average, not the 50 % of
/// doubling, and a large map still grows in amortised constant time.
fn grow<T>(values: &mut Vec<T>, extra: usize) {
    if values.capacity() - values.len() < extra {
        values.reserve_exact(extra.max(values.len() / 8));
    }
}

/// Whether a network with these parameters searches on collapsed rows: the
/// reference distance (the norm of the alpha-weighted sum) with K > 0. The
/// paper's squared distance and the sum of norms do not collapse to one row.
fn searches_collapsed(params: &GwrParams) -> bool {
    params.contexts > 0 && params.options.distance == Distance::WeightedSumNorm
}

/// Every neuron's collapsed rows (empty where the network does not search
/// on them).
fn collapsed_rows<F: Real>(params: &GwrParams, alphas: &[F], weights: &[F], dim: usize) -> Vec<F> {
    if !searches_collapsed(params) {
        return Vec::new();
    }
    let stride = alphas.len() * dim;
    let mut out = vec![F::ZERO; weights.len() / stride * dim];
    for (rows, r) in weights.chunks_exact(stride).zip(out.chunks_exact_mut(dim)) {
        collapse(rows, alphas, dim, r);
    }
    out
}

/// The rows a search compares, `dim` values a neuron, where it compares
/// one row a neuron: the collapsed rows (`collapsed` not empty), or a
/// GWR's weights (`rows` 1).
fn searched_rows<'a, F>(collapsed: &'a [F], weights: &'a [F], rows: usize) -> Option<&'a [F]> {
    if !collapsed.is_empty() {
        Some(collapsed)
    } else if rows == 1 {
        Some(weights)
    } else {
        None
    }
}

/// Checks that `x` has `dim` finite values.
pub fn check_sample<F: Real>(x: &[F], dim: usize) -> Result<(), GwrError> {
    if x.len() != dim {
        return Err(GwrError::Dimension {
            expected: dim,
            found: x.len(),
        });
    }
    // Only a bad sample is searched for its first bad value.
    if all_finite(x) {
        return Ok(());
    }
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(GwrError::NonFinite {
            index,
            value: x[index].to_string(),
        }),
        None => Ok(()),
    }
}

/// The values a network's parts hold (a row, the weights, the labels) for
/// `n` neurons of `rows` rows of `dim` values and `label_dim` labels; a
/// size that does not fit in memory's index (a `dim` of 2^63) is refused
/// before anything is multiplied.
fn part_sizes(
    n: usize,
    rows: usize,
    dim: usize,
    label_dim: usize,
) -> Result<(usize, usize, usize), PartsError> {
    let too_large = |field: &'static str, reason: String| PartsError::Field { field, reason };
    let row = rows.checked_mul(dim).ok_or_else(|| {
        too_large(
            "dim",
            format!("{dim} x {rows} rows is larger than any network"),
        )
    })?;
    let weights = n.checked_mul(row).ok_or_else(|| {
        too_large(
            "dim",
            format!("{n} neurons x {rows} rows x {dim} dims is larger than any network"),
        )
    })?;
    let labels = n.checked_mul(label_dim).ok_or_else(|| {
        too_large(
            "label_dim",
            format!("{n} neurons x {label_dim} is larger than any network"),
        )
    })?;
    Ok((row, weights, labels))
}

impl<F: Real> Network<F> {
    /// A network of two neurons with weights `first` and `second`, contexts 0,
    /// h = 1, and one edge between them; P = 0.
    pub fn from_seeds(
        params: GwrParams,
        label_dim: usize,
        first: &[F],
        second: &[F],
    ) -> Result<Self, GwrError> {
        params.validate()?;
        let dim = first.len();
        if dim == 0 {
            return Err(GwrError::ZeroDimension);
        }
        check_sample(first, dim)?;
        check_sample(second, dim)?;
        let rows = params.contexts + 1;
        let mut weights = vec![F::ZERO; 2 * rows * dim];
        weights[..dim].copy_from_slice(first);
        weights[rows * dim..rows * dim + dim].copy_from_slice(second);
        let mut edges = EdgeGraph::new(2);
        edges.connect(0, 1);
        let alphas: Vec<F> = params.alphas().into_iter().map(F::from_f64).collect();
        Ok(Network {
            collapsed: collapsed_rows(&params, &alphas, &weights, dim),
            heads: Heads::default(),
            alphas,
            c: Constants::new(&params),
            params,
            dim,
            label_dim,
            weights,
            habituation: vec![F::ONE; 2],
            labels: vec![F::ZERO; 2 * label_dim],
            edges,
            previous_bmu: vec![F::ZERO; rows * dim],
            isolated_pending: false,
            changes: Changes::new(2),
        }
        .with_heads())
    }

    /// Rebuilds a network from its parts, checking every invariant. Used by
    /// the file loader; the error names the offending part.
    #[expect(clippy::too_many_arguments, reason = "one argument per stored field")]
    pub fn from_parts(
        params: GwrParams,
        dim: usize,
        label_dim: usize,
        weights: Vec<F>,
        habituation: Vec<F>,
        labels: Vec<F>,
        edges: &[(u32, u32, u64)],
        previous_bmu: Vec<F>,
    ) -> Result<Self, PartsError> {
        params.validate().map_err(PartsError::Param)?;
        let bad = |field: &'static str, reason: String| Err(PartsError::Field { field, reason });
        if dim == 0 {
            return bad("dim", "must be at least 1".into());
        }
        let rows = params.contexts + 1;
        let n = habituation.len();
        if n < 2 {
            return bad("habituation", format!("has {n} neurons, a network needs 2"));
        }
        let (row_values, weight_values, label_values) = part_sizes(n, rows, dim, label_dim)?;
        if weights.len() != weight_values {
            return bad(
                "weights",
                format!(
                    "has {} values, {n} neurons x {rows} rows x {dim} dims need {weight_values}",
                    weights.len(),
                ),
            );
        }
        if labels.len() != label_values {
            return bad(
                "labels",
                format!("has {} values, expected {label_values}", labels.len()),
            );
        }
        if previous_bmu.len() != row_values {
            return bad(
                "previous_bmu",
                format!("has {} values, expected {row_values}", previous_bmu.len()),
            );
        }
        for (field, values) in [
            ("weights", &weights),
            ("labels", &labels),
            ("previous_bmu", &previous_bmu),
            ("habituation", &habituation),
        ] {
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return bad(field, format!("value {i} is {}", values[i]));
            }
        }
        let floor = F::from_f64(1.0 - 1.0 / params.kappa);
        if let Some(i) = habituation.iter().position(|&h| h < floor || h > F::ONE) {
            return bad(
                "habituation",
                format!("value {i} is {}, outside [1 - 1/kappa, 1]", habituation[i]),
            );
        }
        let mut graph = EdgeGraph::new(n);
        for (e, &(a, b, age)) in edges.iter().enumerate() {
            if a as usize >= n || b as usize >= n || a == b {
                return bad(
                    "edges",
                    format!("edge {e} ({a}, {b}) does not join two of the {n} neurons"),
                );
            }
            if graph.contains(a, b) {
                return bad("edges", format!("edge {e} ({a}, {b}) appears twice"));
            }
            graph.connect_aged(a, b, age);
        }
        let alphas: Vec<F> = params.alphas().into_iter().map(F::from_f64).collect();
        let changes = Changes::new(habituation.len());
        Ok(Network {
            collapsed: collapsed_rows(&params, &alphas, &weights, dim),
            heads: Heads::default(),
            alphas,
            c: Constants::new(&params),
            params,
            dim,
            label_dim,
            weights,
            habituation,
            labels,
            isolated_pending: !graph.isolated().is_empty(),
            changes,
            edges: graph,
            previous_bmu,
        }
        .with_heads())
    }

    /// The network with the heads its searches read, where it keeps them.
    fn with_heads(mut self) -> Self {
        self.rebuild_heads();
        self
    }

    /// Builds the heads of the searched rows anew, or drops them where the
    /// network does not keep them (too few neurons, rows too short, a CPU
    /// without the pruned search).
    fn rebuild_heads(&mut self) {
        let dim = self.dim;
        let keep = keeps_heads(self.len(), dim);
        self.heads = match searched_rows(&self.collapsed, &self.weights, self.rows()) {
            Some(rows) if keep => Heads::of(rows, dim),
            _ => Heads::default(),
        };
    }

    /// Writes neuron `i`'s head from its searched row (appending it for a
    /// neuron just inserted), where the network keeps heads.
    fn refresh_head(&mut self, i: u32) {
        if self.heads.is_empty() {
            return;
        }
        let dim = self.dim;
        if let Some(rows) = searched_rows(&self.collapsed, &self.weights, self.rows()) {
            self.heads
                .set(i as usize, &rows[i as usize * dim..(i as usize + 1) * dim]);
        }
    }

    /// The network's parameters.
    pub fn params(&self) -> &GwrParams {
        &self.params
    }
    /// Number of neurons N.
    pub fn len(&self) -> usize {
        self.habituation.len()
    }
    /// Always false: a network keeps at least two neurons.
    pub fn is_empty(&self) -> bool {
        self.habituation.is_empty()
    }
    /// Input dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// Number of context descriptors K.
    pub fn contexts(&self) -> usize {
        self.params.contexts
    }

    /// Where the network's rows stand now (see [`Revision`]).
    pub fn revision(&self) -> Revision {
        Revision {
            layout: self.changes.layout,
            count: self.changes.count,
        }
    }

    /// The neurons whose rows changed after `since`, ascending, new neurons
    /// included; `None` where neurons were removed or renumbered since then,
    /// or `since` is another network's, so that every neuron's values must be
    /// computed again.
    pub fn changed_since(&self, since: Revision) -> Option<impl Iterator<Item = u32> + '_> {
        (since.layout == self.changes.layout).then(|| {
            self.changes
                .stamps
                .iter()
                .enumerate()
                .filter(move |&(_, &stamp)| stamp > since.count)
                .map(|(i, _)| i as u32)
        })
    }

    /// The heap the network holds, by what holds it.
    pub fn heap_bytes(&self) -> HeapBytes {
        let of = |v: &Vec<F>| v.capacity() * std::mem::size_of::<F>();
        HeapBytes {
            rows: of(&self.weights),
            collapsed: of(&self.collapsed),
            heads: self.heads.heap_bytes(),
            habituation: of(&self.habituation),
            labels: of(&self.labels),
            edges: self.edges.heap_bytes(),
            other: of(&self.previous_bmu)
                + of(&self.alphas)
                + self.changes.stamps.capacity() * std::mem::size_of::<u64>(),
        }
    }

    /// Rows per neuron, K + 1.
    pub fn rows(&self) -> usize {
        self.params.contexts + 1
    }
    /// Length of each neuron's label vector (0 = no labels).
    pub fn label_dim(&self) -> usize {
        self.label_dim
    }
    /// Number of edges.
    pub fn edge_count(&self) -> usize {
        self.edges.len()
    }
    /// The edge graph.
    pub fn edges(&self) -> &EdgeGraph {
        &self.edges
    }
    /// The context coefficients alpha_0..alpha_K in this precision.
    pub fn alphas(&self) -> &[F] {
        &self.alphas
    }
    /// All neurons' rows, `rows() * dim()` values a neuron.
    pub fn weights(&self) -> &[F] {
        &self.weights
    }
    /// Neuron `i`'s weight w_i (row 0).
    pub fn weight(&self, i: u32) -> &[F] {
        let start = i as usize * self.rows() * self.dim;
        &self.weights[start..start + self.dim]
    }
    /// Neuron `i`'s K+1 rows: weight, then context descriptors c_i^1..c_i^K.
    pub fn neuron_rows(&self, i: u32) -> &[F] {
        let stride = self.rows() * self.dim;
        &self.weights[i as usize * stride..(i as usize + 1) * stride]
    }
    /// Every neuron's habituation h_i.
    pub fn habituation(&self) -> &[F] {
        &self.habituation
    }
    /// All labels, `label_dim()` values a neuron.
    pub fn labels(&self) -> &[F] {
        &self.labels
    }
    /// Neuron `i`'s label vector.
    pub fn label(&self, i: u32) -> &[F] {
        let start = i as usize * self.label_dim;
        &self.labels[start..start + self.label_dim]
    }
    /// The previous BMU's rows P (taken before that BMU was updated).
    pub fn previous_bmu(&self) -> &[F] {
        &self.previous_bmu
    }
    /// Every neuron's collapsed rows r_i = sum_k alpha_k W_{i,k}, `dim()`
    /// values a neuron, where the network searches on them (the reference
    /// distance with K > 0); empty otherwise.
    pub fn collapsed(&self) -> &[F] {
        &self.collapsed
    }

    /// Sets neuron `i`'s label.
    pub fn set_label(&mut self, i: u32, label: &[F]) {
        let start = i as usize * self.label_dim;
        self.labels[start..start + self.label_dim].copy_from_slice(label);
    }

    /// Gives every neuron a label vector of `label_dim` values, all zero
    /// (for a map trained without labels that a readout will label).
    pub fn set_label_dim(&mut self, label_dim: usize) {
        self.label_dim = label_dim;
        self.labels = vec![F::ZERO; self.len() * label_dim];
    }

    /// Recomputes every label from its neuron's weight (for the
    /// Perception-GWR: the MCCNN output layer applied to the 200-d weight).
    pub fn relabel(&mut self, mut readout: impl FnMut(&[F], &mut [F])) {
        let (rows, dim, ld) = (self.rows(), self.dim, self.label_dim);
        for (i, label) in self.labels.chunks_exact_mut(ld.max(1)).enumerate() {
            let start = i * rows * dim;
            readout(&self.weights[start..start + dim], label);
        }
    }

    /// Checks a sample's length and values.
    pub fn check_sample(&self, x: &[F]) -> Result<(), GwrError> {
        check_sample(x, self.dim)
    }

    /// Phase 1, context: writes the global context G (K+1 rows) for input `x`
    /// into `g`: G_0 = x, G_k from the previous BMU's rows P; where the
    /// network searches on collapsed rows, followed by g~ = sum_k alpha_k G_k
    /// (`dim` values more).
    pub fn global_context(&self, x: &[F], g: &mut Vec<F>) {
        let (dim, rows) = (self.dim, self.rows());
        let stride = rows * dim;
        let extra = if self.collapsed.is_empty() { 0 } else { dim };
        g.resize(stride + extra, F::ZERO);
        let (context, summary) = g.split_at_mut(stride);
        context[..dim].copy_from_slice(x);
        let p = &self.previous_bmu;
        let (beta, rest) = (self.c.beta, self.c.one_minus_beta);
        match self.params.options.context_rule {
            // G_k = beta P_k + (1 - beta) P_{k-1}: one pass over rows 1..K.
            ContextRule::PreviousRows => {
                let (anchor, previous) = (&p[dim..stride], &p[..stride - dim]);
                blend(&mut context[dim..], anchor, previous, beta, rest);
            }
            // G_k = beta P_0 + (1 - beta) P_{k-1}.
            ContextRule::PaperEq3 => {
                for (k, out) in context.chunks_exact_mut(dim).enumerate().skip(1) {
                    let previous = &p[(k - 1) * dim..k * dim];
                    blend(out, &p[..dim], previous, beta, rest);
                }
            }
        }
        if extra > 0 {
            collapse(context, &self.alphas, dim, summary);
        }
    }

    /// Phase 2, search: the BMU b and second-best s for the global context `g`
    /// (as [`Network::global_context`] writes it).
    pub fn find_winners(&self, g: &[F]) -> Winners<F> {
        self.searched(g, |neurons, query, alphas| {
            winners_with_heads(
                neurons,
                &self.heads,
                self.dim,
                query,
                alphas,
                self.params.options.distance,
            )
        })
    }

    /// Runs `search(neurons, query, alphas)` on what a search compares for
    /// the global context `g`: every neuron's K + 1 rows against G with the
    /// alphas, or, where the network keeps them, the collapsed rows against
    /// g~ with the one weight 1.
    fn searched<R>(&self, g: &[F], search: impl FnOnce(&[F], &[F], &[F]) -> R) -> R {
        let stride = self.rows() * self.dim;
        if self.collapsed.is_empty() {
            search(&self.weights, &g[..stride], &self.alphas)
        } else {
            search(&self.collapsed, &g[stride..], &[F::ONE])
        }
    }

    /// Phase 2, search (cont.): P <- W_b, taken before b is updated, and the
    /// decision: insert iff exp(-d_b) < a_T, h_b < h_T and N < max_nodes.
    pub fn remember_and_decide(&mut self, w: &Winners<F>) -> StepKind {
        let stride = self.rows() * self.dim;
        let start = w.b as usize * stride;
        self.previous_bmu
            .copy_from_slice(&self.weights[start..start + stride]);
        let activation = (-w.d_b).exp();
        let room = self.params.max_nodes.is_none_or(|max| self.len() < max);
        if activation < self.c.activation_threshold
            && self.habituation[w.b as usize] < self.c.habituation_threshold
            && room
        {
            StepKind::Insert
        } else {
            StepKind::Update
        }
    }

    /// Phase 3, aging: every edge (reference), or b's edges on a step without
    /// insertion (Marsland).
    pub fn age_edges(&mut self, b: u32, outcome: StepKind) {
        match self.params.options.aging {
            EdgeAging::EveryEdge => self.edges.age_all(),
            EdgeAging::Marsland => {
                if outcome == StepKind::Update {
                    self.edges.age_edges_of(b);
                }
            }
        }
    }

    /// Phase 4a, insertion: a new neuron r with rows f W_b + (1 - f) G, h = 1,
    /// the label of b; edge b-s replaced by b-r and s-r. Returns r.
    pub fn insert(&mut self, w: &Winners<F>, g: &[F]) -> u32 {
        let stride = self.rows() * self.dim;
        let start = w.b as usize * stride;
        let (f, rest) = (self.c.factor, self.c.one_minus_factor);
        grow(&mut self.weights, stride);
        let at = self.weights.len();
        self.weights.extend_from_within(start..start + stride);
        for (w, &target) in self.weights[at..].iter_mut().zip(&g[..stride]) {
            *w = f * *w + rest * target;
        }
        self.habituation.push(F::ONE);
        self.changes.push();
        if !self.collapsed.is_empty() {
            grow(&mut self.collapsed, self.dim);
            self.collapsed
                .resize(self.collapsed.len() + self.dim, F::ZERO);
            self.recollapse(self.habituation.len() as u32 - 1);
        }
        let label_start = w.b as usize * self.label_dim;
        self.labels
            .extend_from_within(label_start..label_start + self.label_dim);
        if self.heads.is_empty() && keeps_heads(self.len(), self.dim) {
            self.rebuild_heads();
        } else {
            self.refresh_head(self.len() as u32 - 1);
        }
        let r = self.edges.push_neuron();
        self.edges.disconnect(w.b, w.s);
        self.edges.connect(w.b, r);
        self.edges.connect(w.s, r);
        r
    }

    fn habituate(&mut self, i: u32, tau: F) {
        let h = &mut self.habituation[i as usize];
        let next = *h + tau * self.c.kappa * (F::ONE - *h) - tau;
        // Rounding can carry h one ulp past the fixed point 1 - 1/kappa.
        *h = if next < self.c.habituation_floor {
            self.c.habituation_floor
        } else {
            next
        };
    }

    /// Moves neuron `i`'s rows towards G; its collapsed rows and head are
    /// left to [`Network::refresh_moved`].
    fn move_towards(&mut self, i: u32, rate: F, g: &[F]) {
        let stride = self.rows() * self.dim;
        let rows = &mut self.weights[i as usize * stride..(i as usize + 1) * stride];
        move_towards(rows, rate, &g[..stride]);
        self.changes.touch(i);
    }

    /// Brings the collapsed rows and heads of the neurons an adaptation
    /// moved (b and its neighbours) in line with their rows. Each neuron's
    /// values are its own collapse's, so the order does not matter; 2-d
    /// rows are collapsed two neurons at a time, whose chains of additions
    /// are independent.
    fn refresh_moved(&mut self, b: u32) {
        let degree = self.edges.degree(b);
        let moved = |edges: &EdgeGraph, slot: usize| match slot {
            0 => b,
            _ => edges.neighbour_at(b, slot - 1),
        };
        if !self.collapsed.is_empty() {
            let mut slot = 0;
            if self.dim == 2 {
                while slot < degree {
                    let (i, j) = (moved(&self.edges, slot), moved(&self.edges, slot + 1));
                    self.recollapse_pair(i, j);
                    slot += 2;
                }
            }
            for slot in slot..=degree {
                self.recollapse(moved(&self.edges, slot));
            }
        }
        if !self.heads.is_empty() {
            for slot in 0..=degree {
                self.refresh_head(moved(&self.edges, slot));
            }
        }
    }

    /// [`Network::recollapse`] of two different neurons of 2-d rows, their
    /// sums interleaved (each in its own order: the same values).
    fn recollapse_pair(&mut self, i: u32, j: u32) {
        debug_assert!(self.dim == 2 && i != j);
        let stride = self.rows() * 2;
        let (wi, wj) = (i as usize * stride, j as usize * stride);
        let r = collapse2(
            [
                &self.weights[wi..wi + stride],
                &self.weights[wj..wj + stride],
            ],
            &self.alphas,
        );
        self.collapsed[i as usize * 2..i as usize * 2 + 2].copy_from_slice(&r[0]);
        self.collapsed[j as usize * 2..j as usize * 2 + 2].copy_from_slice(&r[1]);
    }

    /// Recomputes neuron `i`'s collapsed rows from its rows.
    fn recollapse(&mut self, i: u32) {
        let (dim, stride) = (self.dim, self.rows() * self.dim);
        let rows = &self.weights[i as usize * stride..(i as usize + 1) * stride];
        let r = &mut self.collapsed[i as usize * dim..(i as usize + 1) * dim];
        collapse(rows, &self.alphas, dim, r);
    }

    /// Phase 4b, adaptation and habituation: edge b-s created or refreshed to
    /// age 0; b habituated and moved towards G on every row (order per
    /// option); then every neighbour j of b moved with its current h_j and
    /// habituated with tau_n.
    pub fn adapt(&mut self, w: &Winners<F>, g: &[F]) {
        self.edges.connect(w.b, w.s);
        let b = w.b;
        match self.params.options.bmu_order {
            BmuOrder::HabituateThenAdapt => {
                self.habituate(b, self.c.tau_b);
                self.move_towards(b, self.c.eps_b * self.habituation[b as usize], g);
            }
            BmuOrder::AdaptThenHabituate => {
                self.move_towards(b, self.c.eps_b * self.habituation[b as usize], g);
                self.habituate(b, self.c.tau_b);
            }
        }
        for slot in 0..self.edges.degree(b) {
            let j = self.edges.neighbour_at(b, slot);
            self.move_towards(j, self.c.eps_n * self.habituation[j as usize], g);
            self.habituate(j, self.c.tau_n);
        }
        self.refresh_moved(b);
    }

    /// Phase 5, per-step pruning: removes edges older than max_age (only b's
    /// edges can have aged under Marsland's rule). Returns how many.
    pub fn prune_after_step(&mut self, b: u32) -> usize {
        if self.params.options.pruning != Pruning::EveryStep {
            return 0;
        }
        let max_age = self.params.max_age;
        let pruned = match self.params.options.aging {
            EdgeAging::Marsland => self.edges.prune_edges_of(b, max_age),
            EdgeAging::EveryEdge => self.edges.prune_all(max_age),
        };
        if pruned > 0 {
            self.isolated_pending = true;
        }
        pruned
    }

    /// Phase 6, per-step isolated removal: neurons without an edge are
    /// removed, unless fewer than two would remain. Returns the removed
    /// indices (before removal, ascending); survivors keep their order.
    pub fn remove_isolated_after_step(&mut self) -> Vec<u32> {
        if self.params.options.isolated != IsolatedRemoval::EveryStep || !self.isolated_pending {
            return Vec::new();
        }
        self.remove_isolated()
    }

    fn remove_isolated(&mut self) -> Vec<u32> {
        let isolated = self.edges.isolated();
        if isolated.is_empty() {
            self.isolated_pending = false;
            return isolated;
        }
        if self.len() - isolated.len() < 2 {
            // Keep-two rule: remove none, and look again after the next step.
            self.isolated_pending = true;
            return Vec::new();
        }
        let stride = self.rows() * self.dim;
        remove_rows(&mut self.weights, stride, &isolated);
        remove_rows(&mut self.habituation, 1, &isolated);
        self.changes.remove(&isolated);
        remove_rows(&mut self.labels, self.label_dim, &isolated);
        if !self.collapsed.is_empty() {
            remove_rows(&mut self.collapsed, self.dim, &isolated);
        }
        self.edges.remove_isolated_neurons(&isolated);
        self.isolated_pending = false;
        self.rebuild_heads();
        isolated
    }

    /// The end of an epoch: with end-of-epoch pruning, removes every edge
    /// older than max_age. Returns how many.
    pub fn end_epoch(&mut self) -> usize {
        if self.params.options.pruning != Pruning::EndOfEpoch {
            return 0;
        }
        let pruned = self.edges.prune_all(self.params.max_age);
        if pruned > 0 {
            self.isolated_pending = true;
        }
        pruned
    }

    /// The end of training: with end-of-training removal, removes the neurons
    /// without an edge (keeping two). Returns the removed indices.
    pub fn end_training(&mut self) -> Vec<u32> {
        if self.params.options.isolated != IsolatedRemoval::EndOfTraining {
            return Vec::new();
        }
        self.remove_isolated()
    }

    /// One learning step on sample `x`, all phases in order. `g` is scratch
    /// space for the global context (kept by the caller to avoid allocating).
    pub fn step(&mut self, x: &[F], g: &mut Vec<F>) -> Result<StepReport<F>, GwrError> {
        self.check_sample(x)?;
        self.global_context(x, g);
        let winners = self.find_winners(g);
        let outcome = self.remember_and_decide(&winners);
        self.age_edges(winners.b, outcome);
        let inserted = match outcome {
            StepKind::Insert => Some(self.insert(&winners, g)),
            StepKind::Update => {
                self.adapt(&winners, g);
                None
            }
        };
        let pruned = self.prune_after_step(winners.b);
        let removed = self.remove_isolated_after_step();
        Ok(StepReport {
            winners,
            outcome,
            inserted,
            pruned,
            removed,
        })
    }

    /// The `k` neurons nearest to `x` in the Gamma distance (the global
    /// context from `x` and the previous BMU, as a training step computes
    /// it), nearest first, ties by lower index, as `(index, distance)` pairs.
    /// Changes nothing; `g` is scratch space for the global context.
    pub fn rank(&self, x: &[F], k: usize, g: &mut Vec<F>) -> Result<Vec<(u32, F)>, GwrError> {
        self.check_sample(x)?;
        self.global_context(x, g);
        let measure = self.params.options.distance;
        let mut ranked = Vec::with_capacity(self.len());
        self.searched(g, |neurons, query, alphas| {
            gamma_distances(neurons, self.dim, query, alphas, measure, &mut ranked);
        });
        let order = |a: &(u32, F), b: &(u32, F)| {
            a.1.partial_cmp(&b.1)
                .unwrap_or(std::cmp::Ordering::Equal)
                .then(a.0.cmp(&b.0))
        };
        // A query asks for a few of hundreds: select, then sort the k.
        let k = k.min(ranked.len());
        if k > 0 && k < ranked.len() {
            ranked.select_nth_unstable_by(k - 1, order);
        }
        ranked.truncate(k);
        ranked.sort_by(order);
        Ok(ranked)
    }

    /// Recall without learning: [`Network::rank`], then P <- W_b, so that
    /// the next recall sees this input as its past. This is how a frozen
    /// recurrent network follows a sequence.
    pub fn recall(&mut self, x: &[F], k: usize, g: &mut Vec<F>) -> Result<Vec<(u32, F)>, GwrError> {
        let mut ranked = self.rank(x, k.max(1), g)?;
        let stride = self.rows() * self.dim;
        let start = ranked[0].0 as usize * stride;
        self.previous_bmu
            .copy_from_slice(&self.weights[start..start + stride]);
        ranked.truncate(k);
        Ok(ranked)
    }

    /// The neuron whose weight is nearest to `x` and the Euclidean distance.
    pub fn nearest_weight(&self, x: &[F]) -> (u32, F) {
        if self.rows() == 1 && !self.heads.is_empty() && x.len() == self.dim {
            // A GWR's weights are its searched rows: its pruned search, on
            // the same squared distances with the same tie rule, finds the
            // same neuron at the same distance.
            let w = self.plain_winners(x);
            return (w.b, w.d_b.sqrt());
        }
        nearest_weight(&self.weights, self.rows(), self.dim, x)
    }

    /// A GWR's search for `x` on its weights, with squared distances.
    fn plain_winners(&self, x: &[F]) -> Winners<F> {
        winners_with_heads(
            &self.weights,
            &self.heads,
            self.dim,
            x,
            &[F::ONE],
            Distance::SquaredRows,
        )
    }

    /// The `k` neurons whose weights are nearest to `x`, nearest first (ties
    /// by lower index), with their labels.
    pub fn nearest(&self, x: &[F], k: usize) -> Vec<Nearest<'_, F>> {
        let found = |(index, squared): (u32, F)| Nearest {
            index,
            distance: squared.sqrt(),
            label: self.label(index),
        };
        if self.rows() == 1 && x.len() == self.dim && (1..=2).contains(&k) && self.len() >= 2 {
            // The two nearest of a GWR are its search's winners: the same
            // squared distances, ties to the lower index as in the order
            // below (a Perception-GWR's per-chunk query).
            let w = self.plain_winners(x);
            return [(w.b, w.d_b), (w.s, w.d_s)][..k]
                .iter()
                .map(|&n| found(n))
                .collect();
        }
        let mut all = Vec::with_capacity(self.len());
        weight_distances(&self.weights, self.rows(), self.dim, x, &mut all);
        let k = k.min(all.len());
        let order = |a: &(F, u32), b: &(F, u32)| {
            a.0.partial_cmp(&b.0)
                .unwrap_or(std::cmp::Ordering::Equal)
                .then(a.1.cmp(&b.1))
        };
        // Per-chunk queries ask for 2 of hundreds: select, then sort the k.
        if k > 0 && k < all.len() {
            all.select_nth_unstable_by(k - 1, order);
        }
        all.truncate(k);
        all.sort_by(order);
        all.into_iter()
            .map(|(sq, index)| found((index, sq)))
            .collect()
    }
}

/// A stored network part that breaks an invariant.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PartsError {
    /// The stored parameters are invalid.
    #[error("field `params`: {0}")]
    Param(InvalidParam),
    /// A field's value is inconsistent.
    #[error("field `{field}`: {reason}")]
    Field {
        /// The field's name in the file format.
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::datasets::gaussian_blobs;
    use crate::params::PaperModel;

    /// A cache of every neuron's rows brought up to date after each step
    /// from [`Network::changed_since`] (all of them where it answers
    /// `None`) holds the network's rows, through insertions, moves and
    /// removals; most steps answer with a few neurons, not all.
    #[test]
    fn a_cache_that_follows_the_changed_neurons_keeps_every_neurons_rows() {
        // The mood's parameters (max age 5, pruning and removal every step)
        // on clusters visited in turn: neurons come and go.
        let params = PaperModel::Mood.params();
        let data = gaussian_blobs(6, 3000, 2, 0.05, 7);
        let mut net =
            Network::<f64>::from_seeds(params, 0, &data[..2], &data[2..4]).expect("seeds");
        let rows = |net: &Network<f64>, i: u32| net.neuron_rows(i).to_vec();
        let mut cache: Vec<Vec<f64>> = (0..net.len() as u32).map(|i| rows(&net, i)).collect();
        let mut since = net.revision();
        let (mut g, mut partial, mut whole, mut computed, mut removals) = (Vec::new(), 0, 0, 0, 0);
        for x in data.chunks_exact(2) {
            removals += net.step(x, &mut g).expect("steps").removed.len();
            match net.changed_since(since) {
                Some(changed) => {
                    cache.resize(net.len(), Vec::new());
                    for i in changed {
                        cache[i as usize] = rows(&net, i);
                        computed += 1;
                    }
                    partial += 1;
                }
                None => {
                    cache = (0..net.len() as u32).map(|i| rows(&net, i)).collect();
                    whole += 1;
                }
            }
            since = net.revision();
            assert_eq!(cache.len(), net.len());
            for (i, kept) in cache.iter().enumerate() {
                assert_eq!(kept, net.neuron_rows(i as u32), "neuron {i}");
            }
        }
        assert!(
            removals > 0 && whole > 0,
            "{removals} removals, {whole} whole"
        );
        assert!(partial > 10 * whole, "{partial} partial, {whole} whole");
        assert!(
            computed < 4 * partial,
            "{computed} neurons over {partial} steps"
        );
    }

    /// A revision names one network: a copy's, or a network's from before
    /// its neurons were renumbered, asks for every neuron.
    #[test]
    fn a_revision_is_one_networks() {
        let params = PaperModel::Mood.params();
        let net = Network::<f32>::from_seeds(params, 0, &[0.0, 0.0], &[1.0, 1.0]).expect("seeds");
        let copy = net.clone();
        assert!(
            net.changed_since(net.revision())
                .is_some_and(|mut c| c.next().is_none())
        );
        assert!(net.changed_since(copy.revision()).is_none());
        assert!(copy.changed_since(net.revision()).is_none());
        let other = Network::<f32>::from_seeds(params, 0, &[0.0, 0.0], &[1.0, 1.0]).expect("seeds");
        assert!(other.changed_since(net.revision()).is_none());
    }
}
