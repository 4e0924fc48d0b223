//! The `[study]` section: the groups and their sub-conditions, the
//! participants' population, the fields and their defaults, and the
//! checks.

use crate::error::{SettingError, refuse};
use std::path::PathBuf;

use affcore_components::affective_core::{CoreCondition, SocialConditioning, TimePerception};
use affcore_components::respondents::{AcceptanceModel, PopulationShare};
use anyhow::Result;
use serde::{Deserialize, Serialize};

use crate::defaults::count;
use crate::engine::sessions::SessionTiming;

/// The `[study]` section of a scenario.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct StudySpec {
    /// A saved policy (`policy.safetensors`), relative to the scenario
    /// file; without it the policy the scenario's `[pretrain]` trains.
    #[serde(default)]
    pub policy: Option<PathBuf>,
    /// Participants in the Patient High-arousal group (the paper's 16).
    #[serde(default = "count::<{ StudySpec::PATIENT_HIGH_AROUSAL }>")]
    pub patient_high_arousal: usize,
    /// Participants in the Impatient Low-arousal group (the paper's 15).
    #[serde(default = "count::<{ StudySpec::IMPATIENT_LOW_AROUSAL }>")]
    pub impatient_low_arousal: usize,
    /// Chunks of the introduction round ([`SessionTiming::INTRODUCTION`]).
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
    /// Probability that a chunk of a participant is missing (face or voice
    /// lost).
    #[serde(default)]
    pub missing: f64,
    /// Who the participants are: acceptance models and their shares.
    #[serde(default = "default_population")]
    pub population: Vec<PopulationShare>,
    /// How the robot's first offer is drawn: `uniform` (up to 20 points) or
    /// `bonbons` (one to four whole bonbons).
    #[serde(default)]
    pub first_offer: affcore_components::negotiation::FirstOffer,
    /// The folder, inside the run's, for the study's files (default: the
    /// run's own folder when the study is the scenario's only experiment,
    /// `study` otherwise).
    #[serde(default)]
    pub folder: Option<String>,
    /// Further studies of the same size with new participants (drawn from
    /// other seeds; the networks and the policy stay), to show how often
    /// each of the paper's directions appears at its sample size.
    #[serde(default)]
    pub replications: usize,
    /// Whether the two personalities play policies of their own, each
    /// pre-trained with its cores (`pretrain.personalities`, or, beside a
    /// named `policy`, `<stem>-<condition>.safetensors`); the baseline
    /// plays the main policy. `false`: one policy, as in the paper.
    #[serde(default)]
    pub personal_policies: bool,
    /// What a live study's robot perceives a consenting participant's face
    /// and voice with (`affcore study serve`; the simulated study's
    /// participants are rendered, not perceived).
    #[serde(default)]
    pub live_perception: LivePerception,
}

/// What a live study's robot perceives a participant with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LivePerception {
    /// The page's facial-expression model, its categories placed on the
    /// circumplex, through the Perception-GWR's prototype labelled
    /// nearest (meaningful on real faces with any scenario).
    #[default]
    Expressions,
    /// The scenario's MCCNN (its `[media]`) on the face's 64 x 64 crop and
    /// the chunk's audio; a chunk needs both a face and a voice. For a
    /// robot whose Perception-GWR was trained on that MCCNN's features.
    Mccnn,
}

/// The core conditions of the study's personalities, by name: those
/// `personal-policies = true` needs policies for.
pub fn personality_names() -> Vec<String> {
    StudyCondition::ALL
        .iter()
        .map(|c| c.cores().name())
        .filter(|n| n != "no-core")
        .collect()
}

/// The default participants: the respondent specification's models, in
/// shares that stand for people who know they are negotiating with a robot
/// that raises its offers (the paper saw them hold out): 40 % the paper's
/// own rule (nothing under 40 points; 10 % of 40-49; s of 50-69), 30 %
/// reference-dependent (logistic around 40 points, steepness 20, and the
/// best offer seen plus 5 points raises the bar), 20 % the Fehr-Schmidt
/// population (thresholds 0, 25, 33 and 44 points), 10 % who hold out for
/// half of the points and ask for half of every raise on top. The one-shot
/// logistic calibration (half of 10-20 % offers accepted) is left out: it
/// takes the robot's first, low offers, which the paper's participants
/// did not.
pub fn default_population() -> Vec<PopulationShare> {
    vec![
        PopulationShare {
            share: 0.4,
            acceptance: AcceptanceModel::Paper,
        },
        PopulationShare {
            share: 0.3,
            acceptance: AcceptanceModel::ReferenceDependent {
                s50: 0.4,
                k: 20.0,
                margin: 0.05,
            },
        },
        PopulationShare {
            share: 0.2,
            acceptance: AcceptanceModel::FehrSchmidtPopulation,
        },
        PopulationShare {
            share: 0.1,
            acceptance: AcceptanceModel::HoldOut {
                target: 0.5,
                greed: 0.5,
            },
        },
    ]
}

/// Checks a population (`section.population`): at least one kind with a
/// positive share, no negative shares, valid acceptance models; errors name
/// the field and the value.
pub(crate) fn validate_population(
    section: &str,
    population: &[PopulationShare],
) -> Result<(), SettingError> {
    if population.is_empty() {
        refuse!(
            format!("{section}.population"),
            "field `{section}.population` is empty: name at least one kind of participant"
        );
    }
    for (i, p) in population.iter().enumerate() {
        if !(p.share >= 0.0 && p.share.is_finite()) {
            refuse!(
                format!("{section}.population[{i}].share"),
                "field `{section}.population[{i}].share` = {}: must be at least 0",
                p.share
            );
        }
        p.acceptance.validate().map_err(|e| {
            SettingError::invalid(
                format!("{section}.population[{i}].acceptance"),
                format!("`{section}.population[{i}].acceptance`: {e}"),
            )
        })?;
    }
    if population.iter().map(|p| p.share).sum::<f64>() <= 0.0 {
        refuse!(
            format!("{section}.population"),
            "field `{section}.population`: the shares sum to 0"
        );
    }
    Ok(())
}

impl StudySpec {
    /// The paper's Patient High-arousal group.
    pub const PATIENT_HIGH_AROUSAL: usize = 16;
    /// The paper's Impatient Low-arousal group.
    pub const IMPATIENT_LOW_AROUSAL: usize = 15;

    /// The section's defaults (what a study with real participants
    /// reports its tables with: no simulated population).
    pub fn live() -> StudySpec {
        StudySpec {
            policy: None,
            patient_high_arousal: 0,
            impatient_low_arousal: 0,
            introduction: SessionTiming::INTRODUCTION,
            watch: SessionTiming::WATCH,
            clock: Default::default(),
            missing: 0.0,
            population: Vec::new(),
            first_offer: Default::default(),
            folder: None,
            replications: 0,
            personal_policies: false,
            live_perception: LivePerception::Expressions,
        }
    }

    /// How its sessions' time runs.
    pub fn timing(&self) -> SessionTiming {
        SessionTiming {
            introduction: self.introduction,
            watch: self.watch,
            clock: self.clock,
        }
    }

    /// Checks the numbers; errors name the field and the value.
    pub fn validate(&self) -> Result<(), SettingError> {
        self.timing().validate("study")?;
        // Every participant is seated at once, with the robots of the
        // introduction and the two sub-conditions: about three crowd
        // sessions' memory (175 KiB each, measured by the crowd benchmark).
        let seated = self
            .patient_high_arousal
            .saturating_add(self.impatient_low_arousal) as u128;
        for (field, value) in [
            ("study.patient-high-arousal", self.patient_high_arousal),
            ("study.impatient-low-arousal", self.impatient_low_arousal),
        ] {
            crate::resources::check_memory(field, value as u128, seated, 3 * 175 * 1024)?;
        }
        if self.replications > 1000 {
            refuse!(
                "study.replications",
                "field `study.replications` = {}: must be at most 1,000",
                self.replications
            );
        }
        if self.patient_high_arousal + self.impatient_low_arousal == 0 {
            refuse!(
                "study.patient-high-arousal",
                "fields `study.patient-high-arousal` and `study.impatient-low-arousal` are \
                 both 0: no participants"
            );
        }
        if !(0.0..1.0).contains(&self.missing) {
            refuse!(
                "study.missing",
                "field `study.missing` = {}: must lie in [0, 1)",
                self.missing
            );
        }
        validate_population("study", &self.population)?;
        Ok(())
    }
}

/// A condition group, and the robot its measured sub-condition uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Group {
    /// Patient time perception, excitatory social conditioning.
    PatientHighArousal,
    /// Impatient time perception, inhibitory social conditioning.
    ImpatientLowArousal,
}

impl Group {
    /// The group's measured robot.
    pub fn measured(self) -> StudyCondition {
        match self {
            Group::PatientHighArousal => StudyCondition::PatientHighArousal,
            Group::ImpatientLowArousal => StudyCondition::ImpatientLowArousal,
        }
    }

    /// A participant's two robots in the order they meet them.
    pub fn order(self, baseline_first: bool) -> [StudyCondition; 2] {
        if baseline_first {
            [StudyCondition::Baseline, self.measured()]
        } else {
            [self.measured(), StudyCondition::Baseline]
        }
    }

    /// The measured robot's cores.
    pub fn condition(self) -> CoreCondition {
        match self {
            Group::PatientHighArousal => CoreCondition {
                time_perception: Some(TimePerception::Patient),
                social_conditioning: Some(SocialConditioning::Excitatory),
            },
            Group::ImpatientLowArousal => CoreCondition {
                time_perception: Some(TimePerception::Impatient),
                social_conditioning: Some(SocialConditioning::Inhibitory),
            },
        }
    }
}

/// What a negotiation's robot was: the baseline or a group's measured one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StudyCondition {
    /// No Core.
    Baseline,
    /// Patient and excitatory.
    PatientHighArousal,
    /// Impatient and inhibitory.
    ImpatientLowArousal,
}

impl StudyCondition {
    /// The three, in the table's order.
    pub const ALL: [StudyCondition; 3] = [
        StudyCondition::Baseline,
        StudyCondition::PatientHighArousal,
        StudyCondition::ImpatientLowArousal,
    ];

    /// `baseline`, `patient_high_arousal`, `impatient_low_arousal`.
    pub fn key(self) -> &'static str {
        match self {
            StudyCondition::Baseline => "baseline",
            StudyCondition::PatientHighArousal => "patient_high_arousal",
            StudyCondition::ImpatientLowArousal => "impatient_low_arousal",
        }
    }

    /// As the paper's table names it.
    pub fn title(self) -> &'static str {
        match self {
            StudyCondition::Baseline => "Baseline",
            StudyCondition::PatientHighArousal => "Patient High-arousal",
            StudyCondition::ImpatientLowArousal => "Impatient Low-arousal",
        }
    }

    pub(super) fn cores(self) -> CoreCondition {
        match self {
            StudyCondition::Baseline => CoreCondition::NO_CORE,
            StudyCondition::PatientHighArousal => Group::PatientHighArousal.condition(),
            StudyCondition::ImpatientLowArousal => Group::ImpatientLowArousal.condition(),
        }
    }
}
