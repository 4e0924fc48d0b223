//! The experiment "Mood Formation under Affective Core Influence": the same
//! generated clips are shown to nine robots at once, one per core condition
//! (No Core; excitatory; inhibitory; patient; impatient; the four time x
//! social combinations), and each robot's mood is compared with the No Core
//! robot's by a two-sided Mann-Whitney U test, for arousal and for valence.
//!
//! Each clip is a new user (a new person with an empty affective memory)
//! meeting every robot in a session of its own; the robots' moods run side by
//! side in one World, one chunk schedule run per 500 ms. By default a robot's
//! mood carries on from clip to clip (one robot watching a sequence of
//! videos, as in the paper) and is sampled at the end of each clip, so each
//! condition has one mood sample per clip (40, the sample size that the
//! paper's U statistics imply); both are scenario options.

mod analysis;
mod experiment;
pub mod findings;
mod report;
mod run;
mod spec;

pub(crate) use analysis::results_of;
pub use analysis::{
    Comparison, ConditionResult, ConditionTally, Finding, FindingTally, MoodResults, Replications,
    findings,
};
pub use experiment::Mood;
pub(crate) use report::write_outputs;
pub use report::{PAPER_TABLE, report_section};
pub use run::*;
pub use spec::*;
