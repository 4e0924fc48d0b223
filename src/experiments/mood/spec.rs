//! The `[mood-experiment]` section: its fields and their defaults, and its
//! checks.

use crate::error::{SettingError, refuse};
use affcore_components::affect::AffectConfig;
use affcore_components::affective_core::Plasticity;
use affcore_components::clips::ArousalBand;
use affcore_components::mood::MoodOrder;
use affcore_gwr::{GwrParams, PaperModel, ParamOverrides};

use anyhow::Result;
use serde::{Deserialize, Serialize};

/// Whether a robot's mood carries over from one clip to the next.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MoodCarryover {
    /// One mood for the whole sequence of clips.
    #[default]
    Continuous,
    /// A fresh mood for every clip.
    PerClip,
}

/// What the time-perception core's clock counts in the mood experiment (the
/// paper: impatience decays the mood "as the interaction progresses", the
/// cores trained on "a minimum of 90 time-steps").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClipClock {
    /// Chunks of the clip: every clip is an interaction of its own, its
    /// clock from zero (16 chunks a clip by default).
    #[default]
    Clip,
    /// Chunks of the whole sequence: the robot watches the clips as one
    /// interaction, its clock running on from clip to clip.
    Sequence,
}

/// Which moods the tests use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Sampling {
    /// The mood at the end of each clip (one sample per clip).
    #[default]
    ClipEnd,
    /// The mood after every chunk.
    EveryChunk,
}

/// The `[mood-experiment]` section of a scenario.
#[derive(Clone, Debug, Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "kebab-case")]
pub struct MoodExperimentSpec {
    /// Number of clips (the paper's 40).
    pub clips: usize,
    /// Chunks of 500 ms per clip.
    pub chunks: usize,
    /// Where the clips' affective targets lie.
    pub arousal: ArousalBand,
    /// Probability that a chunk has no usable feature.
    pub missing: f64,
    /// Whether the mood carries over between clips.
    pub mood: MoodCarryover,
    /// Which moods the tests use.
    pub sampling: Sampling,
    /// Whether the cores keep learning during the clips.
    pub cores: Plasticity,
    /// What the time-perception core's clock counts: `clip` (each clip's
    /// chunks) or `sequence` (the chunks of all the clips shown so far).
    pub clock: ClipClock,
    /// Perception-GWR winners per chunk.
    pub winners: usize,
    /// Passes over each chunk's mood inputs.
    pub mood_epochs: usize,
    /// Order of the mood inputs within a pass.
    pub order: MoodOrder,
    /// Overrides of the affective memory's parameters.
    pub memory_params: ParamOverrides,
    /// Overrides of the mood's parameters.
    pub mood_params: ParamOverrides,
    /// Runs of the whole experiment, each on its own clips (the first is
    /// the main run; the others show how much a result rests on the clips).
    pub replications: usize,
    /// Generated clips (default), or `media`: the `[media]` section's
    /// held-out clips of the band through the MCCNN (up to `clips` of
    /// them, each its own length; `chunks` does not apply).
    pub source: crate::experiments::media::StimulusSource,
}

impl Default for MoodExperimentSpec {
    /// Every field a scenario leaves out: the paper's 40 clips of 8 s over
    /// both arousal bands, its 2 Perception-GWR winners, 10 passes over each
    /// chunk's mood inputs, one run.
    fn default() -> Self {
        MoodExperimentSpec {
            clips: 40,
            chunks: 16,
            arousal: ArousalBand::Any,
            missing: 0.0,
            mood: MoodCarryover::default(),
            sampling: Sampling::default(),
            cores: Plasticity::default(),
            clock: ClipClock::default(),
            winners: 2,
            mood_epochs: 10,
            order: MoodOrder::default(),
            memory_params: ParamOverrides::default(),
            mood_params: ParamOverrides::default(),
            replications: 1,
            source: crate::experiments::media::StimulusSource::default(),
        }
    }
}

impl MoodExperimentSpec {
    /// The memory's parameters.
    pub fn memory(&self) -> GwrParams {
        self.memory_params
            .apply(PaperModel::AffectiveMemory.params())
    }
    /// The mood's parameters.
    pub fn mood(&self) -> GwrParams {
        self.mood_params.apply(PaperModel::Mood.params())
    }
    /// The pipeline settings.
    pub fn affect(&self) -> AffectConfig {
        AffectConfig {
            winners: self.winners,
            mood_epochs: self.mood_epochs,
            order: self.order,
            // No negotiation: the clock counts chunks of the clips.
            clock: affcore_components::affect::CoreClock::Chunks,
        }
    }

    /// Checks every number and the order; errors name the field.
    pub fn validate(&self) -> Result<(), SettingError> {
        let field = |name: &str, value: usize| -> Result<(), SettingError> {
            if value == 0 {
                refuse!(
                    format!("mood-experiment.{name}"),
                    "field `mood-experiment.{name}` = 0: must be at least 1"
                );
            }
            Ok(())
        };
        field("clips", self.clips)?;
        field("chunks", self.chunks)?;
        field("winners", self.winners)?;
        field("mood-epochs", self.mood_epochs)?;
        field("replications", self.replications)?;
        // Every replication's sessions are kept until the tally: the mood
        // of each of the nine conditions after every chunk of every clip
        // (40 bytes each), and the clips.
        crate::resources::check_memory_of_product(
            &[
                ("mood-experiment.clips", self.clips),
                ("mood-experiment.chunks", self.chunks),
                ("mood-experiment.replications", self.replications),
            ],
            9 * 40 + 32,
        )?;
        if !(0.0..=1.0).contains(&self.missing) {
            refuse!(
                "mood-experiment.missing",
                "field `mood-experiment.missing` = {}: must lie in [0, 1]",
                self.missing
            );
        }
        if !self.order.is_permutation() {
            refuse!(
                "mood-experiment.order",
                "field `mood-experiment.order` = {:?}: must name each of perception, memory, \
                 social-conditioning and time-perception once",
                self.order.0
            );
        }
        self.memory().validate().map_err(|e| {
            SettingError::within(
                "mood-experiment.memory-params",
                "field `mood-experiment.memory-params`",
                &e,
            )
        })?;
        self.mood().validate().map_err(|e| {
            SettingError::within(
                "mood-experiment.mood-params",
                "field `mood-experiment.mood-params`",
                &e,
            )
        })?;
        Ok(())
    }
}
