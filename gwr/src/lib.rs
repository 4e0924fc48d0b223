//! Growing When Required networks (Marsland, Shapiro and Nehmzow, 2002) and
//! their Gamma form (Parisi et al., 2017), which adds K context rows to every
//! neuron so that a network learns sequences, not only points.
//!
//! One core serves both: a Gamma-GWR with K = 0 is the plain GWR. Every point
//! on which the paper this engine follows and the reference code disagree is
//! a named option ([`params`]), and two presets name the readings
//! ([`Preset::Reference`], [`Preset::Paper`]).
//!
//! - [`network`]: a network's contiguous storage (K + 1 rows a neuron,
//!   habituation, labels, the context state P) and one online step, split
//!   into the phases a scheduler can run apart.
//! - [`edges`]: the edge graph (pairs with an age, kept sorted).
//! - [`params`]: parameters, options and presets; [`params::GwrParams::validate`].
//! - [`mod@train`]: epochs over a sample set, seeded and deterministic;
//!   [`bulk`] trains the same network with batched searches.
//! - [`search`]: the best-matching-unit searches, sequential and batched,
//!   with their SIMD kernels.
//! - [`mod@file`]: network files (one JSON object) written atomically.
//! - [`datasets`]: generated data (Gaussian blobs).
//!
//! The crate has no ECS, no I/O beyond [`mod@file`], and no dependency on the
//! rest of affcore: the engine's perception, memories, cores and mood are
//! built on it, and so is the Python package's estimator.
//!
//! ```
//! use affcore_gwr::datasets::gaussian_blobs;
//! use affcore_gwr::{Preset, Samples, TrainConfig, train};
//!
//! // 600 points around three centres in the plane; ten shuffled epochs.
//! let samples = Samples::new(2, gaussian_blobs(3, 600, 2, 0.03, 1))?;
//! let config = TrainConfig { epochs: 10, shuffle: true, seed: 7, ..TrainConfig::default() };
//! let (network, _) = train(Preset::Reference.params(), 0, &samples, &config, |_| {})?;
//! // The prototype nearest a new point, and its squared distance.
//! let (neuron, distance) = network.nearest_weight(&[0.5, 0.5]);
//! assert!((neuron as usize) < network.len() && distance >= 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod bulk;
pub mod datasets;
pub mod edges;
pub mod file;
pub mod network;
pub mod params;
pub mod real;
pub mod search;
pub mod train;

pub use edges::{Edge, EdgeGraph};
pub use file::FileError;
pub use network::{
    GwrError, HeapBytes, Nearest, Network, PartsError, Revision, StepKind, StepReport,
};
pub use params::{
    BmuOrder, ContextRule, Distance, EdgeAging, GwrOptions, GwrParams, InvalidParam,
    IsolatedRemoval, PaperModel, ParamBase, ParamOverrides, Preset, Pruning,
};
pub use real::Real;
pub use search::kernel::Winners;
pub use train::{
    Course, EpochOrder, EpochStats, OnlineNetwork, Samples, Seeding, TrainConfig, TrainError,
    quantization_error, seed_network, train,
};
