//! The experiments a scenario runs on its trained networks, one module
//! each, in the order of the paper. Each implements
//! [`Experiment`](crate::engine::experiment::Experiment) and is one line of
//! [`registry`].
//!
//! - [`media`]: recorded clips through the MCCNN (the `[media]` section).
//! - [`mood`]: the robot's mood under each affective core (Section 4).
//! - [`pretrain`]: offline pre-training of the negotiation policy.
//! - [`study`]: the user study with simulated participants (Section 6).
//! - [`crowd`]: thousands of concurrent sessions, sharded across machines.
//! - [`large_gwr`]: a GWR grown to 100,000 neurons with the batched search.

pub mod crowd;
pub mod large_gwr;
pub mod media;
pub mod mood;
pub mod pretrain;
pub mod study;

use std::path::Path;

use crate::engine::experiment::Registry;
use crate::engine::scenario::{LoadedScenario, ScenarioError};

/// The built-in experiments, in the order they run and are reported.
///
/// ```
/// let sections: Vec<&str> = affcore::experiments::registry().sections().collect();
/// assert_eq!(
///     sections,
///     ["media", "mood-experiment", "pretrain", "study", "crowd", "large-gwr"]
/// );
/// ```
pub fn registry() -> Registry {
    Registry::new()
        .with::<media::Media>()
        .with::<mood::Mood>()
        .with::<pretrain::Pretrain>()
        .with::<study::Study>()
        .with::<crowd::Crowd>()
        .with::<large_gwr::LargeGwr>()
}

/// Parses scenario text with the built-in experiments
/// ([`crate::engine::scenario::parse_scenario`] with [`registry`]).
pub fn parse_scenario(
    text: &str,
    source: &Path,
    dir: &Path,
) -> Result<LoadedScenario, ScenarioError> {
    crate::engine::scenario::parse_scenario(text, source, dir, &registry())
}

/// Reads a scenario file with the built-in experiments.
pub fn load_scenario(path: &Path) -> Result<LoadedScenario, ScenarioError> {
    crate::engine::scenario::load_scenario(path, &registry())
}

/// Every invalid field of the scenario file at `path`, in one pass, with
/// the built-in experiments (`affcore check`).
pub fn check_scenario(path: &Path) -> Result<crate::engine::scenario::Checked, ScenarioError> {
    crate::engine::scenario::check_scenario(path, &registry())
}

/// The default scenario with the built-in experiments.
pub fn default_scenario() -> Result<LoadedScenario, ScenarioError> {
    crate::engine::scenario::default_scenario(&registry())
}
