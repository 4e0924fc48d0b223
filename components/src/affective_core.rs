//! The affective core: the robot's personality as Gamma-GWRs over
//! arousal-valence (K = 5; h_T 0.5, a_T 0.9, max age 5), trained once and
//! then consulted every chunk.
//!
//! - **Time perception** learns the decay y = exp(-tau t) of the robot's
//!   initial state (0.5, 0.5): patient (tau = 0.01) or impatient
//!   (tau = 0.08).
//! - **Social conditioning** learns what the robot perceived of high-arousal
//!   clips (excitatory) or low-arousal clips (inhibitory).
//!
//! # How a core is queried
//! The paper feeds the mood "5 BMUs from the social conditioning Gamma-GWR
//! and 2 BMUs from the time perception Gamma-GWR" per chunk without saying
//! BMUs of what. Here each core is a recurrent network that follows a
//! sequence, as it did in training, and answers with its k best units for
//! the current element (Gamma distance: weight and context rows, see
//! [`Network::recall`]):
//!
//! - the social-conditioning core follows what the robot perceives (the mean
//!   arousal-valence of the chunk's two Perception-GWR winners), so its
//!   answer is the acculturated version of the percept: an excitatory core
//!   can only answer with high-arousal prototypes, an inhibitory one with
//!   low-arousal ones, while the nearest of them still share the percept's
//!   valence. That is the paper's "amplifying or diminishing the impact of
//!   perception", and why the paper finds social conditioning moving the
//!   mood's arousal and not its valence. A chunk without a percept gets no
//!   social-conditioning input.
//! - the time-perception core follows the clock of the interaction: at the
//!   t-th chunk since the interaction began it hears y(t) (0.5, 0.5), the
//!   state it learned for that moment, and answers with the prototypes of
//!   that stage of the decay. An impatient core's answer sinks towards
//!   neutral within a few seconds; a patient core's stays near its start.
//!   The clock runs whether or not the user is perceived. In a
//!   negotiation it may count the participant's rejections instead
//!   ([`crate::affect::CoreClock`]), the clock of the pre-training decay.
//!
//! A core is frozen (recall only, as in the paper's study) or keeps
//! learning (each query is also a training step).

use serde::{Deserialize, Serialize};

use crate::clips::ArousalBand;
use crate::decay::{IMPATIENT_TAU, INITIAL_STATE, PATIENT_TAU};
use affcore_gwr::Real;
use affcore_gwr::{GwrError, Network};

/// The time-perception trait of a core.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TimePerception {
    /// Slow decay, tau = 0.01.
    Patient,
    /// Fast decay, tau = 0.08.
    Impatient,
}

impl TimePerception {
    /// Both traits, patient first.
    pub const ALL: [TimePerception; 2] = [TimePerception::Patient, TimePerception::Impatient];

    /// The decay rate tau.
    pub fn tau(self) -> f64 {
        match self {
            TimePerception::Patient => PATIENT_TAU,
            TimePerception::Impatient => IMPATIENT_TAU,
        }
    }

    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            TimePerception::Patient => "patient",
            TimePerception::Impatient => "impatient",
        }
    }
}

/// The social-conditioning trait of a core.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SocialConditioning {
    /// Conditioned on high-arousal stimuli.
    Excitatory,
    /// Conditioned on low-arousal stimuli.
    Inhibitory,
}

impl SocialConditioning {
    /// Both traits, excitatory first.
    pub const ALL: [SocialConditioning; 2] = [
        SocialConditioning::Excitatory,
        SocialConditioning::Inhibitory,
    ];

    /// The clips it is conditioned on.
    pub fn band(self) -> ArousalBand {
        match self {
            SocialConditioning::Excitatory => ArousalBand::High,
            SocialConditioning::Inhibitory => ArousalBand::Low,
        }
    }

    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            SocialConditioning::Excitatory => "excitatory",
            SocialConditioning::Inhibitory => "inhibitory",
        }
    }
}

/// BMUs the mood takes from the social-conditioning core per chunk.
pub const SOCIAL_BMUS: usize = 5;
/// BMUs the mood takes from the time-perception core per chunk.
pub const TIME_BMUS: usize = 2;

/// Whether a core keeps learning while it is consulted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Plasticity {
    /// Recall only: the weights stay as trained (the paper's study).
    #[default]
    Frozen,
    /// Every query is also a training step on the queried input.
    Learning,
}

/// What the time-perception core hears at chunk `t` of an interaction: the
/// initial state (0.5, 0.5) decayed by exp(-tau t).
pub fn time_query(tau: f64, t: usize) -> [f64; 2] {
    let y = (-tau * t as f64).exp();
    [INITIAL_STATE[0] * y, INITIAL_STATE[1] * y]
}

/// One core as a session consults it: its own copy of the trained network
/// (the recurrent context is the session's, and a learning core changes).
#[derive(Clone, Debug)]
pub struct AffectiveCore<F: Real> {
    network: Network<F>,
    plasticity: Plasticity,
    g: Vec<F>,
    x: Vec<F>,
}

impl<F: Real> AffectiveCore<F> {
    /// A core from its trained network (2-d: arousal-valence).
    pub fn new(network: Network<F>, plasticity: Plasticity) -> Self {
        AffectiveCore {
            network,
            plasticity,
            g: Vec::new(),
            x: Vec::new(),
        }
    }

    /// The network as it stands.
    pub fn network(&self) -> &Network<F> {
        &self.network
    }

    /// Follows one step of the sequence with input `query` and appends the
    /// (arousal, valence) of its `k` best units (weight row 0) to `out`.
    pub fn respond(
        &mut self,
        query: [f64; 2],
        k: usize,
        out: &mut Vec<[f64; 2]>,
    ) -> Result<(), GwrError> {
        self.x.clear();
        self.x.extend(query.iter().map(|&v| F::from_f64(v)));
        let ranked = match self.plasticity {
            Plasticity::Frozen => self.network.recall(&self.x, k, &mut self.g)?,
            Plasticity::Learning => self.network.rank(&self.x, k, &mut self.g)?,
        };
        for (i, _) in &ranked {
            let w = self.network.weight(*i);
            out.push([w[0].to_f64(), w[1].to_f64()]);
        }
        if self.plasticity == Plasticity::Learning {
            self.network.step(&self.x, &mut self.g)?;
        }
        Ok(())
    }
}

/// Which affective core a robot runs with: a time-perception trait, a
/// social-conditioning trait, both, or neither (No Core).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct CoreCondition {
    /// The time-perception trait, if any.
    pub time_perception: Option<TimePerception>,
    /// The social-conditioning trait, if any.
    pub social_conditioning: Option<SocialConditioning>,
}

impl CoreCondition {
    /// No affective core: the mood hears only perception and memory.
    pub const NO_CORE: CoreCondition = CoreCondition {
        time_perception: None,
        social_conditioning: None,
    };

    /// The paper's nine conditions, in its table's order after No Core:
    /// excitatory, inhibitory, patient, impatient, then the four
    /// combinations.
    pub fn paper_conditions() -> Vec<CoreCondition> {
        let mut all = vec![CoreCondition::NO_CORE];
        for s in SocialConditioning::ALL {
            all.push(CoreCondition {
                time_perception: None,
                social_conditioning: Some(s),
            });
        }
        for t in TimePerception::ALL {
            all.push(CoreCondition {
                time_perception: Some(t),
                social_conditioning: None,
            });
        }
        for t in TimePerception::ALL {
            for s in SocialConditioning::ALL {
                all.push(CoreCondition {
                    time_perception: Some(t),
                    social_conditioning: Some(s),
                });
            }
        }
        all
    }

    /// `no-core`, `patient`, `excitatory`, `impatient-inhibitory`, ...
    pub fn name(&self) -> String {
        match (self.time_perception, self.social_conditioning) {
            (None, None) => "no-core".to_owned(),
            (Some(t), None) => t.name().to_owned(),
            (None, Some(s)) => s.name().to_owned(),
            (Some(t), Some(s)) => format!("{}-{}", t.name(), s.name()),
        }
    }

    /// The paper's condition called `name` (what [`CoreCondition::name`]
    /// calls it).
    pub fn named(name: &str) -> Option<CoreCondition> {
        CoreCondition::paper_conditions()
            .into_iter()
            .find(|c| c.name() == name)
    }
}

/// The cores a robot consults: its personality. Each core is the robot's own
/// copy (its recurrent context follows this robot's interactions).
#[derive(Clone, Debug)]
pub struct AffectiveCores<F: Real> {
    /// The time-perception core and its trait.
    pub time_perception: Option<(TimePerception, AffectiveCore<F>)>,
    /// The social-conditioning core.
    pub social_conditioning: Option<AffectiveCore<F>>,
}

impl<F: Real> AffectiveCores<F> {
    /// No core at all.
    pub fn none() -> Self {
        AffectiveCores {
            time_perception: None,
            social_conditioning: None,
        }
    }

    /// Fills `inputs` for chunk `clock` of an interaction (0 for its first):
    /// the percept's winners (`perceived`, empty when the chunk was missed),
    /// the memory's mean, and each present core's answer (see the module
    /// documentation for the queries).
    pub fn gather(
        &mut self,
        clock: usize,
        perceived: &[[f64; 2]],
        memory: Option<[f64; 2]>,
        inputs: &mut crate::mood::MoodInputs,
    ) -> Result<(), GwrError> {
        inputs.clear();
        inputs.perception.extend_from_slice(perceived);
        inputs.memory = memory;
        if let (Some(core), Some(percept)) = (
            &mut self.social_conditioning,
            crate::perception::mean_affect(perceived),
        ) {
            core.respond(percept, SOCIAL_BMUS, &mut inputs.social_conditioning)?;
        }
        if let Some((time, core)) = &mut self.time_perception {
            core.respond(
                time_query(time.tau(), clock),
                TIME_BMUS,
                &mut inputs.time_perception,
            )?;
        }
        Ok(())
    }
}
