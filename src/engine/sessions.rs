//! Negotiation sessions in the World: each simulated participant is a user
//! entity, each robot negotiates in a session entity, each offer is an
//! entity; every tick runs one affect chunk (the participant's reaction
//! flows through perception, memory, cores and mood) and then the
//! negotiation systems, with a policy loaded from its file.

use crate::error::ExperimentError;
use crate::error::{SettingError, refuse};
use std::sync::Arc;

use affcore_components::negotiation::{
    MAX_REJECTIONS, Outcome, PretrainEnvConfig, RewardConfig, Transition,
};
use affcore_components::perception::{FeatureSpace, PerceptionModel, SyntheticSource};
use affcore_components::respondents::{AcceptanceModel, Participant};
use affcore_components::session::{Negotiation, OfferMade, Phase, Respondent};
use affcore_components::synth::derive_seed;
use affcore_gwr::Real;
use affcore_systems::negotiation::{NegotiationPolicy, Policy};
use anyhow::Result;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

use crate::engine::world::{
    run_chunk, session_world, spawn_no_core_robot, spawn_participant, start_negotiation,
};
use crate::learning::ddpg::{Actor, Ddpg, act};

/// How a session's time runs, as the study, the crowd and the
/// pre-training share it: the introduction round, the chunks the robot
/// watches a participant after a rejection, and what the time-perception
/// core's clock counts. Each section keeps these as its own fields
/// (`study.watch`, `crowd.introduction`; serde's `flatten` would lose the
/// line numbers of their errors), each defaulting to the one constant
/// here.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SessionTiming {
    /// Chunks of the introduction round, in which the robot asks the
    /// participant about their excitement and builds its affective memory
    /// of them and its mood.
    pub introduction: usize,
    /// Chunks the robot watches a participant explain a rejection.
    pub watch: usize,
    /// What the time-perception core's clock counts.
    pub clock: affcore_components::affect::CoreClock,
}

impl SessionTiming {
    /// Chunks of the introduction round: 4 s, the short greeting in which
    /// NICO asks about the participant's excitement (the paper gives it no
    /// length; its affective memory holds one interaction of 5 to 8 s).
    pub const INTRODUCTION: usize = 8;
    /// Chunks the robot watches a participant's reaction to a rejected
    /// offer: 1.5 s.
    pub const WATCH: usize = 3;

    /// Checks the chunks; errors name `section`'s field and the value.
    pub fn validate(&self, section: &str) -> Result<(), SettingError> {
        crate::resources::check_chunks(&format!("{section}.introduction"), self.introduction)?;
        crate::resources::check_chunks(&format!("{section}.watch"), self.watch)?;
        if self.watch == 0 {
            refuse!(
                format!("{section}.watch"),
                "field `{section}.watch` = 0: must be at least 1"
            );
        }
        Ok(())
    }
}

impl Default for SessionTiming {
    fn default() -> Self {
        SessionTiming {
            introduction: SessionTiming::INTRODUCTION,
            watch: SessionTiming::WATCH,
            clock: affcore_components::affect::CoreClock::default(),
        }
    }
}

/// A trained actor as a session's policy; with a learner it keeps learning
/// from the sessions (online learning).
pub struct LoadedPolicy {
    actor: Actor,
    device: burn::prelude::Device,
    max_step: f64,
    learner: Option<Ddpg>,
}

impl LoadedPolicy {
    /// A frozen policy.
    pub fn frozen(actor: Actor, max_step: f64) -> LoadedPolicy {
        LoadedPolicy {
            actor,
            device: crate::learning::ddpg::learning_device(),
            max_step,
            learner: None,
        }
    }

    /// A policy that goes on learning with `learner` (whose actor it uses).
    pub fn learning(learner: Ddpg, max_step: f64) -> LoadedPolicy {
        LoadedPolicy {
            actor: learner.actor.clone(),
            device: crate::learning::ddpg::learning_device(),
            max_step,
            learner: Some(learner),
        }
    }
}

impl NegotiationPolicy for LoadedPolicy {
    fn act(&mut self, state: [f32; 4]) -> f32 {
        match &self.learner {
            Some(l) => l.act(state),
            None => act(&self.actor, state, &self.device),
        }
    }

    fn max_step(&self) -> f64 {
        self.max_step
    }

    fn learn(&mut self, transition: Transition) {
        if let Some(l) = &mut self.learner {
            l.observe(transition);
        }
    }

    fn updates(&self) -> usize {
        self.learner.as_ref().map_or(0, |l| l.updates)
    }
}

/// Figures over the sessions.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SessionFigures {
    /// Sessions run.
    pub sessions: usize,
    /// Mean participant share of the final offer.
    pub mean_offer: f64,
    /// Mean offers per negotiation.
    pub mean_rounds: f64,
    /// Share of negotiations accepted.
    pub acceptance_rate: f64,
    /// Mean robot payoff (its share when accepted, 0 when aborted).
    pub mean_payoff: f64,
    /// Offer entities made over all sessions.
    pub offers: usize,
    /// The policy's learning updates when the sessions ended (it learns
    /// online only when asked to).
    pub policy_updates: usize,
}

/// How the sessions are played.
#[derive(Clone, Copy, Debug)]
pub struct SessionSettings {
    /// The reward a learning policy learns from.
    pub rewards: RewardConfig,
    /// How participants react to rejected offers.
    pub reaction: PretrainEnvConfig,
    /// Chunks the robot watches the participant after a rejection.
    pub watch: usize,
    /// Simulated participants of this acceptance model; `None`: the
    /// pre-training environment's respondent.
    pub participants: Option<AcceptanceModel>,
}

/// Runs `starts.len()` negotiation sessions side by side, participant `i`
/// starting from affect `starts[i]`, each robot with no affective core.
pub fn run_negotiations<F: Real>(
    model: &Arc<PerceptionModel<F>>,
    space: &Arc<FeatureSpace>,
    policy: Box<dyn NegotiationPolicy>,
    settings: SessionSettings,
    starts: &[[f64; 2]],
    seed: u64,
) -> Result<SessionFigures, ExperimentError> {
    let SessionSettings {
        rewards,
        reaction,
        watch,
        participants,
    } = settings;
    let mut world = session_world(model.clone(), 2);
    world.insert_resource(Policy::new(policy, rewards));
    let mut sessions = Vec::with_capacity(starts.len());
    for (i, &start) in starts.iter().enumerate() {
        let source = SyntheticSource::new(
            space.clone(),
            crate::engine::persons::PRETRAIN_SESSIONS + i as u64,
            derive_seed(seed, &format!("participant-{i}")),
            0.0,
        );
        let respondent_seed = derive_seed(seed, &format!("respondent-{i}"));
        let respondent = match participants {
            None => Respondent::Pretrain {
                start,
                reaction,
                rng: ChaCha8Rng::seed_from_u64(respondent_seed),
            },
            Some(model) => Respondent::Participant(Participant::new(model, respondent_seed)),
        };
        let offer = reaction
            .first_offer
            .draw(&mut ChaCha8Rng::seed_from_u64(derive_seed(
                seed,
                &format!("first-offer-{i}"),
            )));
        let user = spawn_participant::<F>(&mut world, Box::new(source), respondent)?;
        let robot = spawn_no_core_robot::<F>(&mut world)?;
        let session = start_negotiation(&mut world, robot, user, offer, watch);
        sessions.push(session);
    }
    let most = MAX_REJECTIONS * (watch.max(1) + 1) + 2;
    for _ in 0..most {
        run_chunk(&mut world)?;
        let open = sessions.iter().any(|&s| {
            world
                .get::<Negotiation>(s)
                .is_some_and(|g| g.phase != Phase::Done)
        });
        if !open {
            break;
        }
    }
    let (mut offer, mut rounds, mut accepted, mut payoff) = (0.0, 0.0, 0.0, 0.0);
    for &s in &sessions {
        if let Some(g) = world.get::<Negotiation>(s) {
            offer += g.offer.participant;
            rounds += g.rounds as f64;
            if g.outcome == Some(Outcome::Accepted) {
                accepted += 1.0;
                payoff += g.offer.robot;
            }
        }
    }
    let offers = world.query::<&OfferMade>().iter(&world).count();
    let policy_updates = world.get_resource::<Policy>().map_or(0, Policy::updates);
    let n = sessions.len().max(1) as f64;
    Ok(SessionFigures {
        sessions: sessions.len(),
        mean_offer: offer / n,
        mean_rounds: rounds / n,
        acceptance_rate: accepted / n,
        mean_payoff: payoff / n,
        offers,
        policy_updates,
    })
}
