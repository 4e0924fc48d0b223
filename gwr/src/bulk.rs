//! Training a large plain GWR (K = 0) with a batched best-matching-unit
//! search, step for step the same as [`crate::train()`].
//!
//! A GWR step needs the winners of its sample against the network as the
//! previous step left it, so a batch of samples cannot simply be searched
//! against one snapshot. This trainer searches a batch against the snapshot
//! (on any [`BmuSearch`] back-end, a GPU included) and then plays the steps
//! one by one, correcting each search exactly: the neurons that no step of
//! the batch has moved keep their snapshot distances, so the sample's best
//! two among them are the snapshot's b and s whenever neither has moved;
//! the winners are then the best two of those and of every neuron moved or
//! inserted since the snapshot, compared with the sequential kernel's keys
//! and tie rule ([`winners_among`]). When b or s has moved or gone, the step
//! searches the whole network directly. Removals renumber the snapshot's
//! neurons without moving them, so they stay usable until the batch ends.
//!
//! The result is the network [`crate::train()`] builds, bit for bit, except
//! where the back-end and the sequential kernel order two neurons whose
//! distances lie within rounding of each other. After a batch, the back-end
//! receives only the neurons the batch moved or inserted; after a removal it
//! is loaded again.

use crate::edges::renumbering;
use crate::network::{GwrError, Network, StepKind};
use crate::params::GwrParams;
use crate::search::kernel::{Winners, winners_among};
use crate::train::{
    EpochOrder, EpochStats, Samples, TrainConfig, TrainError, finish_epoch, seed_network,
};

/// A batched BMU search over one network's neurons, kept in step with the
/// network by full loads and incremental updates.
pub trait BmuSearch {
    /// Why the back-end failed.
    type Error: std::error::Error + Send + Sync + 'static;

    /// Replaces the searched neurons with all of `net`'s.
    fn load(&mut self, net: &Network<f32>) -> Result<(), Self::Error>;

    /// Brings the searched neurons up to date with `net` when only the
    /// neurons `changed` (current indices, each below `net.len()`) moved or
    /// were appended since the last load or update.
    fn update(&mut self, net: &Network<f32>, changed: &[u32]) -> Result<(), Self::Error>;

    /// The winners of each query in `queries` (one neuron's rows each,
    /// back to back), as indices of the loaded neurons.
    fn search(&mut self, queries: &[f32]) -> Result<Vec<Winners<f32>>, Self::Error>;
}

/// How the batches are sized and what the correction did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct BulkStats {
    /// Steps taken.
    pub steps: u64,
    /// Steps whose winners came from a batched search (and its correction).
    pub batched: u64,
    /// Steps that searched the whole network directly: the network was
    /// below the batching size, or b or s had moved since the snapshot.
    pub direct: u64,
    /// Batched searches run.
    pub batches: u64,
    /// Neurons sent to the back-end as incremental updates.
    pub updated_neurons: u64,
    /// Full loads of the back-end (the first, and after each removal).
    pub loads: u64,
}

/// Why batched training failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BulkError<E: std::error::Error + 'static> {
    /// The data or the parameters.
    #[error(transparent)]
    Train(#[from] TrainError),
    /// A Gamma-GWR: each query depends on the previous step's BMU.
    #[error(
        "batched training needs a plain GWR (contexts = 0), not {0} contexts: a Gamma-GWR's query \
         depends on the previous step's best-matching unit"
    )]
    Contexts(usize),
    /// The search back-end.
    #[error("BMU search back-end: {0}")]
    Backend(#[source] E),
}

impl<E: std::error::Error + 'static> From<GwrError> for BulkError<E> {
    fn from(e: GwrError) -> Self {
        BulkError::Train(TrainError::Gwr(e))
    }
}

/// What [`train_batched`] reports while it runs.
#[derive(Debug)]
pub enum Progress<'a> {
    /// Steps taken so far (after each batch).
    Steps(u64),
    /// An epoch ended (after its end-of-epoch pass).
    Epoch(&'a EpochStats, &'a Network<f32>),
}

/// A trained network, its epochs and what the batching did.
pub type BulkTrained = (Network<f32>, Vec<EpochStats>, BulkStats);

/// How many samples one batched search covers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct BatchPlan {
    /// One sample per this many neurons, so that the correction (each
    /// sample's distances to the neurons its batch moved, about six per
    /// step) stays small next to the search.
    pub neurons_per_sample: usize,
    /// The most samples in one batch.
    pub max_batch: usize,
}

impl Default for BatchPlan {
    fn default() -> Self {
        BatchPlan {
            neurons_per_sample: 256,
            max_batch: 1024,
        }
    }
}

impl BatchPlan {
    /// Samples in one batch for a network of `neurons`; below two, steps
    /// search directly.
    pub fn batch(&self, neurons: usize) -> usize {
        (neurons / self.neurons_per_sample.max(1)).min(self.max_batch)
    }
}

/// Snapshot bookkeeping for one batch.
struct Tracker {
    /// Snapshot index -> current index (`u32::MAX`: removed).
    current: Vec<u32>,
    /// Current index -> snapshot index (`u32::MAX`: inserted since).
    snapshot: Vec<u32>,
    /// Snapshot neurons moved since the snapshot.
    moved: Vec<bool>,
    /// Current indices moved or inserted since the snapshot.
    touched: Vec<u32>,
    /// Current index -> in `touched`.
    in_touched: Vec<bool>,
    /// Whether a removal happened (the back-end needs a full load).
    removed: bool,
}

impl Tracker {
    fn new(n: usize) -> Tracker {
        Tracker {
            current: (0..n as u32).collect(),
            snapshot: (0..n as u32).collect(),
            moved: vec![false; n],
            touched: Vec::new(),
            in_touched: vec![false; n],
            removed: false,
        }
    }

    fn clean(&self, s: u32) -> Option<u32> {
        let c = self.current[s as usize];
        (c != u32::MAX && !self.moved[s as usize]).then_some(c)
    }

    fn touch(&mut self, c: u32) {
        if !self.in_touched[c as usize] {
            self.in_touched[c as usize] = true;
            self.touched.push(c);
            let s = self.snapshot[c as usize];
            if s != u32::MAX {
                self.moved[s as usize] = true;
            }
        }
    }

    fn insert(&mut self, r: u32) {
        debug_assert_eq!(r as usize, self.snapshot.len());
        self.snapshot.push(u32::MAX);
        self.in_touched.push(false);
        self.touch(r);
    }

    fn remove(&mut self, removed: &[u32]) {
        self.removed = true;
        let map = renumbering(self.snapshot.len(), removed);
        for c in &mut self.current {
            if *c != u32::MAX {
                *c = map[*c as usize].unwrap_or(u32::MAX);
            }
        }
        let mut snapshot = Vec::with_capacity(self.snapshot.len() - removed.len());
        let mut in_touched = Vec::with_capacity(snapshot.capacity());
        for (old, new) in map.iter().enumerate() {
            if new.is_some() {
                snapshot.push(self.snapshot[old]);
                in_touched.push(self.in_touched[old]);
            }
        }
        self.snapshot = snapshot;
        self.in_touched = in_touched;
        self.touched = self
            .touched
            .iter()
            .filter_map(|&c| map[c as usize])
            .collect();
    }
}

/// One learning step with the winners given (the phases of
/// [`Network::step`] after the search), recording what it moved.
fn play(net: &mut Network<f32>, x: &[f32], w: &Winners<f32>, track: &mut Tracker) {
    let outcome = net.remember_and_decide(w);
    net.age_edges(w.b, outcome);
    match outcome {
        StepKind::Insert => {
            let r = net.insert(w, x);
            track.insert(r);
        }
        StepKind::Update => {
            net.adapt(w, x);
            track.touch(w.b);
            for j in net.edges().neighbours(w.b) {
                track.touch(j);
            }
        }
    }
    net.prune_after_step(w.b);
    let removed = net.remove_isolated_after_step();
    if !removed.is_empty() {
        track.remove(&removed);
    }
}

/// [`crate::train()`] with a batched search: the same seeding, epochs, order,
/// end-of-epoch and end-of-training passes, and the same network (see the
/// module's documentation), in batches that `plan` sizes.
pub fn train_batched<S: BmuSearch>(
    params: GwrParams,
    label_dim: usize,
    data: &Samples<f32>,
    config: &TrainConfig,
    plan: BatchPlan,
    search: &mut S,
    mut on_progress: impl FnMut(Progress<'_>),
) -> Result<BulkTrained, BulkError<S::Error>> {
    if params.contexts != 0 {
        return Err(BulkError::Contexts(params.contexts));
    }
    let mut order = EpochOrder::new(data.len(), config.shuffle, config.seed);
    let mut net = seed_network(params, label_dim, data, &mut order, config.seeding)?;
    let mut stats = BulkStats::default();
    let mut history = Vec::with_capacity(config.epochs);
    let mut g = Vec::new();
    let mut queries = Vec::new();
    let mut candidates = Vec::new();
    // Neurons changed since the back-end last saw the network (`None`: it
    // needs a full load).
    let mut pending: Option<Vec<u32>> = None;
    for epoch in 1..=config.epochs {
        let mut distance = 0.0f64;
        let epoch_order = order.next_epoch().to_vec();
        let mut at = 0;
        while at < epoch_order.len() {
            let batch = plan.batch(net.len());
            if batch < 2 {
                let x = data.get(epoch_order[at] as usize);
                let report = net.step(x, &mut g)?;
                distance += f64::from(report.winners.d_b);
                stats.steps += 1;
                stats.direct += 1;
                // Small networks are stepped directly; the back-end catches
                // up with a full load once batches begin.
                pending = None;
                at += 1;
                continue;
            }
            let part = &epoch_order[at..(at + batch).min(epoch_order.len())];
            queries.clear();
            for &i in part {
                let x = data.get(i as usize);
                net.check_sample(x)?;
                queries.extend_from_slice(x);
            }
            match pending.take() {
                Some(changed) => {
                    search.update(&net, &changed).map_err(BulkError::Backend)?;
                    stats.updated_neurons += changed.len() as u64;
                }
                None => {
                    search.load(&net).map_err(BulkError::Backend)?;
                    stats.loads += 1;
                }
            }
            let found = search.search(&queries).map_err(BulkError::Backend)?;
            stats.batches += 1;
            let mut track = Tracker::new(net.len());
            for (&i, snap) in part.iter().zip(&found) {
                let x = data.get(i as usize);
                let w = match (track.clean(snap.b), track.clean(snap.s)) {
                    (Some(b), Some(s)) => {
                        candidates.clear();
                        candidates.push(b);
                        candidates.push(s);
                        candidates.extend(track.touched.iter().copied());
                        stats.batched += 1;
                        winners_among(
                            net.weights(),
                            net.dim(),
                            x,
                            net.alphas(),
                            net.params().options.distance,
                            &candidates,
                        )
                    }
                    _ => {
                        stats.direct += 1;
                        net.find_winners(x)
                    }
                };
                distance += f64::from(w.d_b);
                stats.steps += 1;
                play(&mut net, x, &w, &mut track);
            }
            pending = (!track.removed).then_some(track.touched);
            at += part.len();
            on_progress(Progress::Steps(stats.steps));
        }
        let (epoch_stats, _) =
            finish_epoch(&mut net, epoch, config.epochs, distance / data.len() as f64);
        on_progress(Progress::Epoch(&epoch_stats, &net));
        history.push(epoch_stats);
    }
    Ok((net, history, stats))
}
