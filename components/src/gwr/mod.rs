//! GWR and Gamma-GWR: one core, with every point on which the paper and the
//! reference code disagree a named option (see [`params`]).

pub mod batch;
pub mod bulk;
pub mod edges;
pub(crate) mod heads;
pub mod kernel;
pub mod network;
pub mod packed;
pub mod params;
#[cfg(target_arch = "x86_64")]
mod pruned;
pub mod train;
#[cfg(target_arch = "x86_64")]
mod wide;

pub use edges::{Edge, EdgeGraph};
pub use kernel::Winners;
pub use network::{GwrError, Nearest, Network, PartsError, StepKind, StepReport};
pub use params::{
    BmuOrder, ContextRule, Distance, EdgeAging, GwrOptions, GwrParams, InvalidParam,
    IsolatedRemoval, PaperModel, ParamBase, ParamOverrides, Preset, Pruning,
};
pub use train::{
    Course, EpochOrder, EpochStats, OnlineNetwork, Samples, Seeding, TrainConfig, TrainError,
    quantization_error, seed_network, train,
};
