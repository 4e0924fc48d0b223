//! Training data, epoch order and the ECS-free training loop.
//!
//! A data set is a flat row-major buffer. The epoch order is the file order,
//! or a fresh Fisher-Yates permutation each epoch drawn from the network's own
//! seeded ChaCha8 stream, so a run depends on its seed and on nothing else
//! (not on thread count or on which other networks train beside it).

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::network::{GwrError, Network};
use crate::params::GwrParams;
use crate::real::Real;

/// A set of samples of one dimension, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Samples<F> {
    dim: usize,
    values: Vec<F>,
}

impl<F: Real> Samples<F> {
    /// Wraps `values` as rows of `dim`; the length must be a multiple of `dim`.
    pub fn new(dim: usize, values: Vec<F>) -> Result<Self, GwrError> {
        if dim == 0 {
            return Err(GwrError::ZeroDimension);
        }
        if !values.len().is_multiple_of(dim) {
            return Err(GwrError::Dimension {
                expected: dim,
                found: values.len() % dim,
            });
        }
        Ok(Samples { dim, values })
    }
    /// Converts every value to another precision.
    pub fn convert<G: Real>(&self) -> Samples<G> {
        Samples {
            dim: self.dim,
            values: self
                .values
                .iter()
                .map(|v| G::from_f64(v.to_f64()))
                .collect(),
        }
    }
    /// Dimension of each sample.
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.values.len() / self.dim
    }
    /// No samples.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
    /// Sample `i`.
    pub fn get(&self, i: usize) -> &[F] {
        &self.values[i * self.dim..(i + 1) * self.dim]
    }
    /// All values, row-major.
    pub fn values(&self) -> &[F] {
        &self.values
    }
    /// The samples one after another.
    pub fn iter(&self) -> impl Iterator<Item = &[F]> {
        self.values.chunks_exact(self.dim)
    }
}

/// Which two samples seed a map.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Seeding {
    /// Samples 0 and 1.
    #[default]
    FirstTwo,
    /// Two distinct samples drawn with the seeded RNG.
    Random,
}

/// How a network is trained on a data set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct TrainConfig {
    /// Passes over the data.
    pub epochs: usize,
    /// Reshuffle the order each epoch (file order otherwise).
    pub shuffle: bool,
    /// Seed of the network's RNG (seeding draws and shuffles).
    pub seed: u64,
    /// Which samples seed the map.
    pub seeding: Seeding,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            epochs: 1,
            shuffle: false,
            seed: 0,
            seeding: Seeding::FirstTwo,
        }
    }
}

/// A uniform index in 0..n from one 64-bit draw (multiply-shift; exact and
/// portable, with a bias below 2^-40 for any realistic n).
fn below(rng: &mut ChaCha8Rng, n: usize) -> usize {
    ((u128::from(rng.next_u64()) * n as u128) >> 64) as usize
}

/// The order in which a network visits its samples, epoch after epoch.
#[derive(Clone, Debug)]
pub struct EpochOrder {
    rng: ChaCha8Rng,
    order: Vec<u32>,
    shuffle: bool,
}

impl EpochOrder {
    /// The order for `n` samples; draws from the RNG seeded with `seed`.
    pub fn new(n: usize, shuffle: bool, seed: u64) -> Self {
        EpochOrder {
            rng: ChaCha8Rng::seed_from_u64(seed),
            order: (0..n as u32).collect(),
            shuffle,
        }
    }

    /// The two seed samples' indices.
    pub fn seeds(&mut self, seeding: Seeding) -> (usize, usize) {
        let n = self.order.len();
        match seeding {
            Seeding::FirstTwo => (0, 1),
            Seeding::Random => {
                let first = below(&mut self.rng, n);
                let mut second = below(&mut self.rng, n - 1);
                if second >= first {
                    second += 1;
                }
                (first, second)
            }
        }
    }

    /// Starts an epoch: reshuffles if asked, and returns the order.
    pub fn next_epoch(&mut self) -> &[u32] {
        if self.shuffle {
            for i in (1..self.order.len()).rev() {
                let j = below(&mut self.rng, i + 1);
                self.order.swap(i, j);
            }
        }
        &self.order
    }

    /// The current epoch's order.
    pub fn current(&self) -> &[u32] {
        &self.order
    }
}

/// What one finished epoch left.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EpochStats {
    /// Epoch number, from 1.
    pub epoch: usize,
    /// Neurons after the epoch's end-of-epoch pass.
    pub neurons: usize,
    /// Edges after the epoch's end-of-epoch pass.
    pub edges: usize,
    /// Mean BMU (training) distance over the epoch's samples.
    pub qe_train: f64,
}

/// Builds a network from the configured seed samples of `data`.
pub fn seed_network<F: Real>(
    params: GwrParams,
    label_dim: usize,
    data: &Samples<F>,
    order: &mut EpochOrder,
    seeding: Seeding,
) -> Result<Network<F>, TrainError> {
    if data.len() < 2 {
        return Err(TrainError::TooFewSamples(data.len()));
    }
    let (a, b) = order.seeds(seeding);
    Ok(Network::from_seeds(
        params,
        label_dim,
        data.get(a),
        data.get(b),
    )?)
}

/// Why training could not run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TrainError {
    /// Fewer than the two samples that seed a map.
    #[error("training needs at least 2 samples, got {0}")]
    TooFewSamples(usize),
    /// A bad parameter or sample.
    #[error(transparent)]
    Gwr(#[from] GwrError),
}

/// The end of epoch `epoch` of `epochs`: the end-of-epoch pass, after the
/// last the end-of-training pass, and the epoch's figures (`qe_train`: the
/// mean BMU distance over its samples). Returns the figures and the
/// neurons the end of training removed (indices before removal,
/// ascending).
pub fn finish_epoch<F: Real>(
    net: &mut Network<F>,
    epoch: usize,
    epochs: usize,
    qe_train: f64,
) -> (EpochStats, Vec<u32>) {
    net.end_epoch();
    let removed = if epoch == epochs {
        net.end_training()
    } else {
        Vec::new()
    };
    let stats = EpochStats {
        epoch,
        neurons: net.len(),
        edges: net.edge_count(),
        qe_train,
    };
    (stats, removed)
}

/// Where batch training on a data set stands: the epochs to run, the
/// visiting order, the position in the current epoch and the figures of
/// the finished ones. [`Course::advance`] is the one driver of batch
/// training: [`train()`] runs a course to its end, and a World's training
/// streams advance theirs a budget of samples at a time.
#[derive(Clone, Debug)]
pub struct Course {
    /// Epochs to run.
    pub epochs: usize,
    /// The visiting order.
    pub order: EpochOrder,
    /// Epochs finished so far.
    pub epoch: usize,
    /// Position within the current epoch.
    pub cursor: usize,
    /// Sum of BMU distances so far in this epoch.
    pub epoch_distance: f64,
    /// One entry per finished epoch.
    pub history: Vec<EpochStats>,
}

impl Course {
    /// A course that starts its first epoch (the order is drawn now).
    pub fn new(epochs: usize, mut order: EpochOrder) -> Self {
        order.next_epoch();
        Course {
            epochs,
            order,
            epoch: 0,
            cursor: 0,
            epoch_distance: 0.0,
            // Grown as epochs finish: `epochs` may be far more than will run.
            history: Vec::with_capacity(epochs.min(1024)),
        }
    }

    /// All epochs are done.
    pub fn is_finished(&self) -> bool {
        self.epoch >= self.epochs
    }

    /// Steps taken so far on a data set of `samples` rows.
    pub fn steps(&self, samples: usize) -> u64 {
        (self.epoch * samples + self.cursor) as u64
    }

    /// Plays up to `budget` samples of `data` (the current epoch's order
    /// from the cursor on), one [`Network::step`] each; at the end of an
    /// epoch the end-of-epoch pass and its figures, after the last the
    /// end-of-training pass. `track(inserted, removed)` hears every
    /// structural change in order: after each step its inserted neuron and
    /// removed neurons, after the end of training the neurons it removed.
    /// Returns the steps taken; at a sample the network refuses, stops
    /// with the sample's row and the reason (the map keeps every step
    /// before it, and the cursor stays on the sample).
    pub fn advance<F: Real>(
        &mut self,
        net: &mut Network<F>,
        data: &Samples<F>,
        budget: usize,
        g: &mut Vec<F>,
        mut track: impl FnMut(Option<u32>, &[u32]),
    ) -> Result<usize, (usize, GwrError)> {
        let mut steps = 0;
        while steps < budget && !self.is_finished() {
            let order = self.order.current();
            let row = order[self.cursor] as usize;
            if let Some(&next) = order.get(self.cursor + 1) {
                prefetch(data.get(next as usize));
            }
            let report = net.step(data.get(row), g).map_err(|e| (row, e))?;
            track(report.inserted, &report.removed);
            self.epoch_distance += report.winners.d_b.to_f64();
            self.cursor += 1;
            steps += 1;
            if self.cursor < data.len() {
                continue;
            }
            self.epoch += 1;
            let qe_train = self.epoch_distance / data.len() as f64;
            let (stats, removed) = finish_epoch(net, self.epoch, self.epochs, qe_train);
            track(None, &removed);
            self.history.push(stats);
            self.cursor = 0;
            self.epoch_distance = 0.0;
            if !self.is_finished() {
                self.order.next_epoch();
            }
        }
        Ok(steps)
    }
}

/// Asks the CPU to bring `values` into its caches. The next sample of a
/// course lies wherever the epoch's order puts it, and a step's other reads
/// (the heads, the winners' rows) keep the hardware prefetcher from
/// following the samples: fetched during the current step, it is there when
/// its own step begins.
#[inline]
fn prefetch<F>(values: &[F]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let bytes = std::mem::size_of_val(values);
        let start = values.as_ptr().cast::<i8>();
        for offset in (0..bytes).step_by(64) {
            // SAFETY: a prefetch reads nothing; the address lies inside
            // `values`.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(start.wrapping_add(offset)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = values;
}

/// Trains a new network on `data` without a World: seeds it, runs
/// `config.epochs` epochs of [`Network::step`], the end-of-epoch pass after
/// each and the end-of-training pass after the last (a [`Course`] run to
/// its end). Calls `on_epoch` after every epoch.
///
/// ```
/// use affcore_gwr::datasets::gaussian_blobs;
/// use affcore_gwr::{GwrParams, Samples, TrainConfig, train};
///
/// // 300 points around 3 centres in 2-d, 5 epochs in file order.
/// let data = Samples::new(2, gaussian_blobs(3, 300, 2, 0.05, 7)).unwrap();
/// let config = TrainConfig { epochs: 5, ..TrainConfig::default() };
/// let (network, history) = train(GwrParams::reference(), 0, &data, &config, |_| {}).unwrap();
/// assert_eq!(history.len(), 5);
/// assert!(network.len() >= 2);
/// // Every sample now lies near one of the network's prototypes.
/// assert!(history[4].qe_train < 0.2);
/// ```
pub fn train<F: Real>(
    params: GwrParams,
    label_dim: usize,
    data: &Samples<F>,
    config: &TrainConfig,
    mut on_epoch: impl FnMut(&EpochStats),
) -> Result<(Network<F>, Vec<EpochStats>), TrainError> {
    let mut order = EpochOrder::new(data.len(), config.shuffle, config.seed);
    let mut net = seed_network(params, label_dim, data, &mut order, config.seeding)?;
    let mut course = Course::new(config.epochs, order);
    let mut g = Vec::new();
    while !course.is_finished() {
        // From the start of an epoch, one epoch's samples end it.
        course
            .advance(&mut net, data, data.len(), &mut g, |_, _| {})
            .map_err(|(_, e)| TrainError::Gwr(e))?;
        if let Some(stats) = course.history.last() {
            on_epoch(stats);
        }
    }
    Ok((net, course.history))
}

/// Mean Euclidean distance of each sample to the nearest neuron weight (row
/// 0 only), summed in sample order.
pub fn quantization_error<F: Real>(net: &Network<F>, data: &Samples<F>) -> f64 {
    let total: f64 = data.iter().map(|x| net.nearest_weight(x).1.to_f64()).sum();
    total / data.len() as f64
}

/// A network that learns online, one sample at a time, without a World: the
/// first sample waits, the second seeds the map with both, and then each is
/// stepped on in arrival order (the first, then the second, then every later
/// one), as the ECS online queue does.
#[derive(Clone, Debug)]
pub struct OnlineNetwork<F: Real> {
    params: GwrParams,
    label_dim: usize,
    first: Option<Vec<F>>,
    network: Option<Network<F>>,
    g: Vec<F>,
}

impl<F: Real> OnlineNetwork<F> {
    /// An empty network; `params` must be valid.
    pub fn new(params: GwrParams, label_dim: usize) -> Result<Self, GwrError> {
        params.validate()?;
        Ok(OnlineNetwork {
            params,
            label_dim,
            first: None,
            network: None,
            g: Vec::new(),
        })
    }

    /// Learns one sample.
    pub fn learn(&mut self, x: &[F]) -> Result<(), GwrError> {
        if let Some(net) = &mut self.network {
            net.step(x, &mut self.g)?;
            return Ok(());
        }
        match self.first.take() {
            None => {
                if x.is_empty() {
                    return Err(GwrError::ZeroDimension);
                }
                crate::network::check_sample(x, x.len())?;
                self.first = Some(x.to_vec());
            }
            Some(first) => {
                let mut net = Network::from_seeds(self.params, self.label_dim, &first, x)?;
                net.step(&first, &mut self.g)?;
                net.step(x, &mut self.g)?;
                self.network = Some(net);
            }
        }
        Ok(())
    }

    /// The map, once two samples have arrived.
    pub fn network(&self) -> Option<&Network<F>> {
        self.network.as_ref()
    }

    /// The map, once two samples have arrived.
    pub fn into_network(self) -> Option<Network<F>> {
        self.network
    }
}
