//! The `[crowd]` section: its fields and their defaults, its checks, and
//! the memory its sessions will take.

use crate::error::{SettingError, refuse};
use std::path::PathBuf;

use affcore_components::affective_core::CoreCondition;
use affcore_components::respondents::PopulationShare;
use anyhow::Result;
use serde::{Deserialize, Serialize};

use crate::defaults::{count, switch};
use crate::engine::sessions::SessionTiming;
use crate::experiments::study::default_population;

use super::Shard;

/// What a crowd does when a session faults (a feature, sample, query or
/// action that is not a number).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultHandling {
    /// The run stops, naming the session, the network and the chunk.
    #[default]
    Stop,
    /// That session ends where it is, its record says why, and the others
    /// go on; the results list the skipped sessions.
    Skip,
}

/// The `[crowd]` section of a scenario.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct CrowdSpec {
    /// A saved policy, relative to the scenario file; without it the
    /// policy the scenario's `[pretrain]` trains.
    #[serde(default)]
    pub policy: Option<PathBuf>,
    /// Concurrent sessions.
    pub sessions: usize,
    /// The robots' core conditions, assigned to sessions in turn.
    #[serde(default = "default_conditions")]
    pub conditions: Vec<String>,
    /// Chunks of each session's introduction round
    /// ([`SessionTiming::INTRODUCTION`]).
    #[serde(default = "count::<{ SessionTiming::INTRODUCTION }>")]
    pub introduction: usize,
    /// Chunks the robot watches a participant explain a rejection
    /// ([`SessionTiming::WATCH`]).
    #[serde(default = "count::<{ SessionTiming::WATCH }>")]
    pub watch: usize,
    /// What the time-perception core's clock counts: `chunks` (since the
    /// negotiation began) or the participant's `rejections` so far.
    #[serde(default)]
    pub clock: affcore_components::affect::CoreClock,
    /// Probability that a chunk of a participant is missing.
    #[serde(default)]
    pub missing: f64,
    /// Who the participants are (as in the study).
    #[serde(default = "default_population")]
    pub population: Vec<PopulationShare>,
    /// How the robot's first offer is drawn: `uniform` (up to 20 points) or
    /// `bonbons` (one to four whole bonbons).
    #[serde(default)]
    pub first_offer: affcore_components::negotiation::FirstOffer,
    /// The folder, inside the run's, for the crowd's files.
    #[serde(default)]
    pub folder: Option<String>,
    /// Whether the neurons of the sessions' memories and moods are
    /// entities (queryable and recordable), as everywhere else; `false`
    /// leaves them out, which saves their bookkeeping.
    #[serde(default = "switch::<true>")]
    pub neuron_entities: bool,
    /// What a fault in one session does: `stop` the run or `skip` that
    /// session.
    #[serde(default)]
    pub faults: FaultHandling,
    /// Whether every participant meets each robot: with C conditions,
    /// sessions pC to pC + C - 1 are participant p, the same person (the
    /// same acceptance model and traits, answer stream, face and voice, and
    /// first offer) meeting each condition in a session of its own, so the
    /// conditions' effects are paired differences. `false`: every session
    /// is a new person.
    #[serde(default)]
    pub paired: bool,
    /// Whether each personality plays a policy of its own: every condition
    /// but `no-core` plays the policy pre-trained with its cores
    /// (`pretrain.personalities`, or, beside a named `policy`, the file
    /// `<stem>-<condition>.safetensors`), `no-core` the main policy.
    /// `false`: every robot plays the one policy, as in the paper.
    #[serde(default)]
    pub personal_policies: bool,
}

pub(super) fn default_conditions() -> Vec<String> {
    vec![
        "no-core".to_owned(),
        "patient-excitatory".to_owned(),
        "impatient-inhibitory".to_owned(),
    ]
}

impl CrowdSpec {
    /// Checks that this machine can hold the sessions of `shard` (the
    /// sessions `i` with `i % N == I`), all open at once: about 175 KiB each
    /// at its peak (its memory and mood networks, its queues, its entities;
    /// measured by `cargo bench --bench crowd`).
    pub(crate) fn check_memory(&self, shard: Shard) -> Result<(), SettingError> {
        let held = self
            .sessions
            .saturating_sub(shard.part)
            .div_ceil(shard.count);
        let checked = crate::resources::check_memory(
            "crowd.sessions",
            self.sessions as u128,
            held as u128,
            175 * 1024,
        );
        if shard.count == 1 {
            return checked;
        }
        checked.map_err(|e| {
            e.prefixed(&format!(
                "--shard {}/{}: the shard holds {held} of the crowd's sessions",
                shard.part, shard.count
            ))
        })
    }

    /// How its sessions' time runs.
    pub fn timing(&self) -> SessionTiming {
        SessionTiming {
            introduction: self.introduction,
            watch: self.watch,
            clock: self.clock,
        }
    }

    /// Checks the numbers and names; errors name the field and the value.
    pub fn validate(&self) -> Result<(), SettingError> {
        if self.sessions == 0 {
            refuse!(
                "crowd.sessions",
                "field `crowd.sessions` = 0: must be at least 1"
            );
        }
        self.timing().validate("crowd")?;
        if !(0.0..1.0).contains(&self.missing) {
            refuse!(
                "crowd.missing",
                "field `crowd.missing` = {}: must lie in [0, 1)",
                self.missing
            );
        }
        if self.conditions.is_empty() {
            refuse!("crowd.conditions", "field `crowd.conditions` is empty");
        }
        for (i, name) in self.conditions.iter().enumerate() {
            if condition(name).is_none() {
                refuse!(
                    format!("crowd.conditions[{i}]"),
                    "field `crowd.conditions[{i}]` = {name:?}: not a core condition (no-core, \
                     patient, impatient, excitatory, inhibitory, or time-social such as \
                     patient-excitatory)"
                );
            }
        }
        crate::experiments::study::validate_population("crowd", &self.population)?;
        if self.paired && !self.sessions.is_multiple_of(self.conditions.len()) {
            refuse!(
                "crowd.sessions",
                "field `crowd.sessions` = {}: with `paired = true` it must be a multiple of the \
                 {} conditions (each participant meets every robot)",
                self.sessions,
                self.conditions.len()
            );
        }
        Ok(())
    }

    /// The participant that session `i` seats: `i` itself, or with
    /// `paired` the person who meets every condition in turn.
    pub fn person(&self, i: usize) -> usize {
        if self.paired {
            i / self.conditions.len().max(1)
        } else {
            i
        }
    }
}

/// The core condition called `name`.
pub fn condition(name: &str) -> Option<CoreCondition> {
    CoreCondition::named(name)
}
