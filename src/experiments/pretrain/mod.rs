//! Offline pre-training of the negotiation policy ("Pre-Training Robot
//! Behaviour Model Off-line"): DDPG on the offline environment of
//! [`affcore_components::negotiation`], with start states from perceived
//! clips and 500 random arousal-valence samples; then evaluation on fresh
//! episodes without exploration noise, against a fixed-increment baseline
//! on the very same episodes.

mod analysis;
mod experiment;
pub mod findings;
pub mod policies;
mod report;
mod run;
mod spec;

pub use analysis::*;
pub use experiment::{Pretrain, PretrainRun, PretrainSummary};
pub use report::*;
pub use run::*;
pub use spec::*;
