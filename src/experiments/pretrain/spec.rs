//! The `[pretrain]` section: its fields and their defaults, and its
//! checks.

use crate::error::{SettingError, refuse};
use std::sync::Arc;

use affcore_components::affective_core::CoreCondition;
use affcore_components::negotiation::{
    EpisodeMoodMaker, EpisodeMoodSource, PretrainEnvConfig, PretrainEpisode, RewardConfig,
};
use anyhow::Result;
use serde::Deserialize;

use crate::defaults::count;
use crate::engine::scenario::PerceivedSpec;
use crate::engine::sessions::SessionTiming;
use crate::learning::ddpg::DdpgConfig;

/// The `[pretrain]` section of a scenario.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct PretrainSpec {
    /// The Perception-GWR the clips are perceived through (a network of the
    /// scenario trained on `features`).
    pub perception: String,
    /// Clips perceived for start states (the paper's 20 videos).
    #[serde(default = "count::<{ PretrainSpec::CLIPS }>")]
    pub clips: usize,
    /// Chunks per clip.
    #[serde(default = "count::<{ PerceivedSpec::CHUNKS }>")]
    pub chunks: usize,
    /// Random standard-normal start states (the paper's 500).
    #[serde(default = "count::<{ PretrainSpec::RANDOM }>")]
    pub random: usize,
    /// Training episodes.
    #[serde(default = "count::<{ PretrainSpec::EPISODES }>")]
    pub episodes: usize,
    /// Evaluation episodes (no exploration noise).
    #[serde(default = "count::<{ PretrainSpec::EVALUATION }>")]
    pub evaluation: usize,
    /// The baseline policy's fixed increment of the participant's share.
    #[serde(default = "PretrainSpec::default_baseline_step")]
    pub baseline_step: f64,
    /// The environment's dynamics.
    #[serde(default)]
    pub env: PretrainEnvConfig,
    /// The reward's weights.
    #[serde(default)]
    pub rewards: RewardConfig,
    /// DDPG's hyper-parameters (its seed is derived from the run's).
    #[serde(default)]
    pub ddpg: DdpgConfig,
    /// Negotiation sessions played in the World with the saved policy,
    /// loaded back from its file (0: none).
    #[serde(default = "count::<{ PretrainSpec::SESSIONS }>")]
    pub sessions: usize,
    /// Chunks the robot watches the participant after a rejection
    /// ([`SessionTiming::WATCH`]).
    #[serde(default = "count::<{ SessionTiming::WATCH }>")]
    pub watch: usize,
    /// Whether the policy keeps learning during those sessions.
    #[serde(default)]
    pub online: bool,
    /// Further policies pre-trained as this one from other seeds (start
    /// states, episodes, weights and noise all drawn anew; the networks
    /// stay), to show how far the result rests on the seed.
    #[serde(default)]
    pub replications: usize,
    /// Personalities (core conditions, such as `patient-excitatory`) that
    /// get a policy of their own: pre-trained as the main one (the same
    /// start states, episodes, initial weights and noise), the robot in
    /// every episode carrying the condition's cores, so that its mood, and
    /// the reward it reads from it, are that personality's. Needs
    /// `env.mood = "robot"` and the scenario's `[robot]`; each is saved
    /// beside `policy.safetensors` as `policy-<condition>.safetensors`,
    /// which a crowd or study with `personal-policies = true` plays.
    #[serde(default)]
    pub personalities: Vec<String>,
    /// The robot's pipeline for `env.mood = "robot"`, set by the runner
    /// from the scenario's Perception-GWR (not a field of the file).
    #[serde(skip)]
    pub robot_mood: Option<Arc<dyn EpisodeMoodMaker>>,
}

impl PretrainSpec {
    /// An episode from `start` drawn from `seed`, its mood as `env.mood`
    /// says ([`pretrain`](super::pretrain) refuses the robot's mood without its pipeline).
    pub fn episode(&self, start: [f64; 2], seed: u64) -> PretrainEpisode {
        match (&self.robot_mood, self.env.mood) {
            (Some(maker), EpisodeMoodSource::Robot) => {
                PretrainEpisode::watched(self.env, start, seed, maker.make(seed))
            }
            _ => PretrainEpisode::new(self.env, start, seed),
        }
    }
}

impl PretrainSpec {
    /// Clips perceived for start states (the paper's 20 videos).
    pub const CLIPS: usize = 20;
    /// Random start states (the paper's 500).
    pub const RANDOM: usize = 500;
    /// Training episodes.
    pub const EPISODES: usize = 3000;
    /// Evaluation episodes.
    pub const EVALUATION: usize = 500;
    /// Sessions played with the saved policy.
    pub const SESSIONS: usize = 100;
    /// The baseline policy's increment.
    pub const BASELINE_STEP: f64 = 0.05;

    fn default_baseline_step() -> f64 {
        PretrainSpec::BASELINE_STEP
    }

    /// Checks the numbers; errors name the field.
    pub fn validate(&self) -> Result<(), SettingError> {
        self.validate_numbers()?;
        self.validate_personalities()?;
        self.validate_sizes()
    }

    /// Counts at least 1, rewards finite, rates and noise finite and not
    /// negative, the respondents' settings in range.
    fn validate_numbers(&self) -> Result<(), SettingError> {
        for (name, value) in [
            ("episodes", self.episodes),
            ("evaluation", self.evaluation),
            ("ddpg.batch", self.ddpg.batch),
            ("ddpg.replay", self.ddpg.replay),
        ] {
            if value == 0 {
                refuse!(
                    format!("pretrain.{name}"),
                    "field `pretrain.{name}` = 0: must be at least 1"
                );
            }
        }
        for (name, v) in [
            ("rewards.offer", self.rewards.offer),
            ("rewards.mood", self.rewards.mood),
            ("rewards.accepted", self.rewards.accepted),
            ("rewards.aborted", self.rewards.aborted),
        ] {
            if !v.is_finite() {
                refuse!(
                    format!("pretrain.{name}"),
                    "field `pretrain.{name}` = {v}: must be a finite number"
                );
            }
        }
        // Learning rates, noise and the environment's dynamics: a NaN or an
        // infinity here trains an all-NaN policy.
        for (name, v) in [
            ("ddpg.actor-lr", self.ddpg.actor_lr),
            ("ddpg.critic-lr", self.ddpg.critic_lr),
            ("ddpg.noise-start", self.ddpg.noise_start),
            ("ddpg.noise-end", self.ddpg.noise_end),
            ("env.decay", self.env.decay),
            ("env.fairness", self.env.fairness),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                refuse!(
                    format!("pretrain.{name}"),
                    "field `pretrain.{name}` = {v}: must be a finite number >= 0"
                );
            }
        }
        // Adam's step is the learning rate times a normalised gradient: a
        // rate past 1 only makes the networks diverge (1e30 did, minutes
        // into the run); the paper's are 1e-4 and 1e-3.
        for (name, v) in [
            ("ddpg.actor-lr", self.ddpg.actor_lr),
            ("ddpg.critic-lr", self.ddpg.critic_lr),
        ] {
            if v > 1.0 {
                refuse!(
                    format!("pretrain.{name}"),
                    "field `pretrain.{name}` = {v:?}: must lie in [0, 1] (the paper's: 1e-4 for \
                     the actor, 1e-3 for the critic)"
                );
            }
        }
        for (k, v) in self.env.unfair.iter().enumerate() {
            if !(-1.0..=1.0).contains(v) {
                refuse!(
                    format!("pretrain.env.unfair[{k}]"),
                    "field `pretrain.env.unfair[{k}]` = {v}: must lie in [-1, 1]"
                );
            }
        }
        if let Some(model) = self.env.respondent
            && let Err(e) = model.validate()
        {
            refuse!(
                "pretrain.env.respondent",
                "field `pretrain.env.respondent`: {e}"
            );
        }
        Ok(())
    }

    /// The replications, the memory the start states and the learning
    /// curve need, the shares of the points.
    fn validate_sizes(&self) -> Result<(), SettingError> {
        if self.replications > 1000 {
            refuse!(
                "pretrain.replications",
                "field `pretrain.replications` = {}: must be at most 1,000",
                self.replications
            );
        }
        // The start states (perceived chunks and random samples), and one
        // record of the learning curve per episode.
        crate::resources::check_memory(
            "pretrain.random",
            self.random as u128,
            self.random as u128 + (self.clips as u128) * (self.chunks as u128),
            16,
        )?;
        crate::resources::check_memory(
            "pretrain.episodes",
            self.episodes as u128,
            self.episodes as u128,
            64,
        )?;
        if self.clips + self.random == 0 {
            refuse!(
                "pretrain.clips",
                "fields `pretrain.clips` and `pretrain.random` are both 0: no start states"
            );
        }
        let unit = |name: &str, v: f64| -> Result<(), SettingError> {
            if !(0.0..=1.0).contains(&v) {
                refuse!(
                    format!("pretrain.{name}"),
                    "field `pretrain.{name}` = {v}: must lie in [0, 1]"
                );
            }
            Ok(())
        };
        unit("ddpg.gamma", f64::from(self.ddpg.gamma))?;
        unit("ddpg.tau", f64::from(self.ddpg.tau))?;
        unit("baseline-step", self.baseline_step)?;
        if !(self.env.max_step > 0.0 && self.env.max_step <= 1.0) {
            refuse!(
                "pretrain.env.max-step",
                "field `pretrain.env.max-step` = {}: must lie in (0, 1]",
                self.env.max_step
            );
        }
        Ok(())
    }
}

impl PretrainSpec {
    /// The personalities' conditions, in order; errors name the entry.
    pub(crate) fn personality_conditions(&self) -> Result<Vec<CoreCondition>, SettingError> {
        let mut seen = Vec::new();
        for (i, name) in self.personalities.iter().enumerate() {
            let at = format!("pretrain.personalities[{i}]");
            let field = format!("field `{at}` = {name:?}");
            let Some(c) = CoreCondition::named(name) else {
                refuse!(
                    at,
                    "{field}: not a core condition (patient, impatient, excitatory, inhibitory, \
                     or time-social such as patient-excitatory)"
                );
            };
            if c == CoreCondition::NO_CORE {
                refuse!(
                    at,
                    "{field}: the main policy is the No Core robot's (with `env.mood = \"robot\"`); \
                     list only personalities with cores"
                );
            }
            if seen.contains(&c) {
                refuse!(at, "{field}: listed twice");
            }
            seen.push(c);
        }
        Ok(seen)
    }

    fn validate_personalities(&self) -> Result<(), SettingError> {
        self.personality_conditions()?;
        if !self.personalities.is_empty() && self.env.mood != EpisodeMoodSource::Robot {
            refuse!(
                "pretrain.personalities",
                "field `pretrain.personalities` = {:?}: a personality acts through the robot's \
                 mood, so it needs `pretrain.env.mood = \"robot\"` (it is \"respondent\")",
                self.personalities
            );
        }
        Ok(())
    }
}
