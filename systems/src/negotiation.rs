//! The Ultimatum Game as systems, run after each affect chunk: the
//! participant answers the offer that is out; after a rejection the robot
//! watches the participant's reaction (which flows through perception,
//! memory, cores and mood in the following chunks) and then its policy
//! updates the offer, which becomes a new offer entity.
//!
//! The policy is a seam ([`NegotiationPolicy`]): the learning back-end plugs
//! a trained actor in; tests plug in fixed policies.

use affcore_components::Real;
use affcore_components::fault::{Fault, FaultError, FaultSite};
use affcore_components::negotiation::{
    MAX_REJECTIONS, Outcome, PlainActor, RewardConfig, Split, Transition, policy_state,
    session_reward,
};
use affcore_components::session::{
    AffectiveMemory, Departs, Engaged, InteractionClock, Negotiation, OfferMade, PendingUpdate,
    Perception, Phase, Respondent, RobotMood, Session, Stimulus,
};
use bevy_ecs::prelude::*;

/// Chooses offer updates from the robot's state, and may learn.
pub trait NegotiationPolicy: Send + Sync {
    /// The update in [-1, 1] (times the action range) for a state
    /// (mood arousal, mood valence, robot share, participant share).
    fn act(&mut self, state: [f32; 4]) -> f32;
    /// The action range: the largest change of the participant's share.
    fn max_step(&self) -> f64;
    /// Learns from a transition of a live session (online learning);
    /// a frozen policy ignores it.
    fn learn(&mut self, transition: Transition) {
        let _ = transition;
    }
    /// Learning updates done so far (0 for a frozen policy).
    fn updates(&self) -> usize {
        0
    }
}

/// A frozen actor as plain arrays: what a crowd's robots play.
impl NegotiationPolicy for PlainActor {
    fn act(&mut self, state: [f32; 4]) -> f32 {
        PlainActor::act(self, state)
    }

    fn max_step(&self) -> f64 {
        self.max_step
    }
}

/// The policy every session's robot negotiates with, and the reward it
/// learns from when it learns online.
#[derive(Resource)]
pub struct Policy {
    /// The policy.
    pub policy: Box<dyn NegotiationPolicy>,
    /// The reward's weights.
    pub rewards: RewardConfig,
}

/// Answer: each participant answers the offer that is out; a rejection
/// starts the robot's watching and the participant's reaction.
pub fn answer_offers(
    mut policy: ResMut<Policy>,
    mut sessions: Query<(&Session, &mut Negotiation)>,
    mut users: Query<(&mut Respondent, &mut Stimulus)>,
    robots: Query<&RobotMood>,
    mut offers: Query<&mut OfferMade>,
) {
    for mut offer in &mut offers {
        if offer.accepted.is_some() {
            continue;
        }
        let Ok((session, mut game)) = sessions.get_mut(offer.session) else {
            continue;
        };
        if game.phase != Phase::Proposing {
            continue;
        }
        let Ok((mut respondent, mut stimulus)) = users.get_mut(session.user) else {
            continue;
        };
        let accepted = respondent.answer(offer.split);
        offer.accepted = Some(accepted);
        if accepted {
            game.outcome = Some(Outcome::Accepted);
            game.phase = Phase::Done;
        } else {
            game.rejections += 1;
            if game.rejections >= MAX_REJECTIONS {
                game.outcome = Some(Outcome::Aborted);
                game.phase = Phase::Done;
            } else {
                let reaction = respondent.react(offer.split, game.rejections, game.watch);
                stimulus.0.express(&reaction);
                game.phase = Phase::Watching(game.watch);
            }
        }
        // An update that ended the negotiation is learned now; one that was
        // rejected waits for the participant's reaction (`update_offers`).
        if game.outcome.is_some()
            && let Some(pending) = game.pending.take()
        {
            let mood = robots
                .get(session.robot)
                .ok()
                .and_then(|m| m.affect)
                .unwrap_or(pending.mood);
            let next = policy_state(mood, offer.split);
            learn_update(&mut policy, pending, offer.split, mood, next, game.outcome);
        }
    }
}

/// Teaches the policy one update of the offer: `pending` (the state acted
/// on, the action, the offer it replaced, the mood then), the offer it made,
/// the mood after the participant's answer (and, if rejected, reaction),
/// the state that follows and how the negotiation ended, if it has.
fn learn_update(
    policy: &mut Policy,
    pending: PendingUpdate,
    offer: Split,
    mood_after: [f64; 2],
    next: [f32; 4],
    outcome: Option<Outcome>,
) {
    let reward = session_reward(
        &policy.rewards,
        pending.previous,
        offer,
        pending.mood,
        mood_after,
        outcome,
    );
    policy.policy.learn(Transition {
        state: pending.state,
        action: pending.action,
        reward: reward as f32,
        next,
        done: outcome.is_some(),
    });
}

/// Update: after watching, each robot's policy updates its offer from its
/// mood and the rejected offer; the new offer is a new entity. An action
/// that is not a number is a fault (the offer stays as it was).
pub fn update_offers(
    mut commands: Commands,
    mut policy: ResMut<Policy>,
    mut sessions: Query<(Entity, &Session, &InteractionClock, &mut Negotiation)>,
    robots: Query<&RobotMood>,
    mut faults: MessageWriter<Fault>,
) {
    for (entity, session, clock, mut game) in &mut sessions {
        let Phase::Watching(left) = game.phase else {
            continue;
        };
        if left > 1 {
            game.phase = Phase::Watching(left - 1);
            continue;
        }
        let mood = robots
            .get(session.robot)
            .ok()
            .and_then(|m| m.affect)
            .unwrap_or([0.0, 0.0]);
        let state = policy_state(mood, game.offer);
        // The last update's transition ends here, at the state the policy
        // acts on now, with the mood the participant's reaction produced
        // (as a pre-training step does).
        if let Some(pending) = game.pending.take() {
            learn_update(&mut policy, pending, game.offer, mood, state, None);
        }
        let action = policy.policy.act(state);
        if !action.is_finite() {
            faults.write(Fault {
                at: FaultSite::Session(entity),
                error: FaultError::Policy(action),
            });
            continue;
        }
        let action = action.clamp(-1.0, 1.0);
        let previous = game.offer;
        game.offer =
            Split::offering(previous.participant + policy.policy.max_step() * f64::from(action));
        game.pending = Some(PendingUpdate {
            state,
            action,
            previous,
            mood,
        });
        game.rounds += 1;
        game.phase = Phase::Proposing;
        commands.spawn(OfferMade {
            session: entity,
            round: game.rounds,
            split: game.offer,
            chunk: clock.0,
            accepted: None,
            mood: Some(mood),
        });
    }
}

/// End: robots whose negotiation is over leave their session; the user of
/// a session that [`Departs`] leaves too: its source is dropped, it is no
/// longer perceived, and its affective memory (with its neuron entities)
/// is despawned, since nobody meets it again.
pub fn end_negotiations<F: Real>(
    mut commands: Commands,
    sessions: Query<(Entity, &Session, &Negotiation, Has<Departs>)>,
    mut robots: Query<&mut Engaged>,
    mut users: Query<(&mut Perception<F>, Option<&AffectiveMemory>), With<Stimulus>>,
) {
    for (entity, session, game, departs) in &sessions {
        if game.phase != Phase::Done {
            continue;
        }
        if let Ok(mut engaged) = robots.get_mut(session.robot)
            && engaged.0 == Some(entity)
        {
            engaged.0 = None;
        }
        if departs && let Ok((mut perception, memory)) = users.get_mut(session.user) {
            perception.end();
            commands.entity(session.user).remove::<Stimulus>();
            if let Some(memory) = memory {
                commands.entity(memory.network).despawn();
            }
        }
    }
}
