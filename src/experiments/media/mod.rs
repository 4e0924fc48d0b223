//! Media perception in a scenario: the `[media]` section.
//!
//! Clips (a folder of the user's, or generated into the run folder) go
//! through the MCCNN (a trained model named by the scenario, or one trained
//! in the run); every chunk's fused 200-d feature is kept with its clip and
//! split. Networks then train on those features (`data = { media = { split
//! = "train" } }`, labelled by the MCCNN's output layer as in the paper),
//! social conditioning perceives recorded clips of an arousal band
//! (`perceived = { ..., source = "media" }`), and the mood experiment shows
//! the held-out clips (`source = "media"`) in place of generated stimuli.

mod experiment;
mod report;
mod run;
mod spec;

pub use crate::engine::scenario::StimulusSource;
pub use crate::learning::mccnn::perception::{ClipFeatures, MediaPerception, MediaResults};
pub use experiment::Media;
pub use report::*;
use run::*;
pub use spec::*;
