//! The MCCNN (multi-channel convolutional neural network): face and voice
//! fused into a 200-d feature and read out as arousal-valence.
//!
//! - [`network`]: the layers on burn.
//! - [`data`]: labelled clips, their chunks, the 60/20/20 split.
//! - [`train`](mod@train): training, evaluation and inference.
//! - [`file`](mod@file): model and checkpoint files.
//! - [`perception`]: the clips' features as a run keeps them.
//!
//! The `[media]` section of a scenario, which runs it on clips, is the
//! experiment [`crate::experiments::media`].

pub mod data;
pub mod file;
pub mod network;
pub mod perception;
pub mod train;

pub use data::{DataError, DataSplit, Dataset, LabelledClip};
pub use file::{Model, ModelFileError, load_model};
pub use network::Architecture;
pub use train::{Mccnn, MccnnConfig, Modalities, Scores, train};
