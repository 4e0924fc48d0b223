//! The Ultimatum Game as systems, run after each affect chunk: the
//! participant answers the offer that is out; after a rejection the robot
//! watches the participant's reaction (which flows through perception,
//! memory, cores and mood in the following chunks) and then its policy
//! updates the offer, which becomes a new offer entity.
//!
//! The policy is a seam ([`NegotiationPolicy`]): the learning back-end plugs
//! a trained actor in; tests plug in fixed policies. A robot plays the
//! World's policy, or the policy of its own personality where the World has
//! one ([`Policy::with_personal`]).

use affcore_components::affective_core::CoreCondition;
use affcore_components::fault::{Fault, FaultError, FaultSite};
use affcore_components::negotiation::{
    MAX_REJECTIONS, Outcome, PlainActor, RewardConfig, Split, Transition, policy_state,
    session_reward,
};
use affcore_components::session::{
    AffectiveMemory, Cores, Departs, Engaged, InteractionClock, Negotiation, OfferMade,
    PendingUpdate, Perception, Phase, Respondent, RobotMood, Session, Stimulus,
};
use affcore_gwr::Real;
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
/// learns from when it learns online; robots of some personalities may
/// play policies of their own (trained with their cores).
#[derive(Resource)]
pub struct Policy {
    /// The policy robots without a policy of their own play.
    pub policy: Box<dyn NegotiationPolicy>,
    /// The reward's weights.
    pub rewards: RewardConfig,
    /// Policies of their own: a robot of one of these conditions plays (and
    /// teaches) that condition's policy instead of `policy`.
    pub personal: Vec<(CoreCondition, Box<dyn NegotiationPolicy>)>,
}

impl Policy {
    /// One policy for every robot.
    pub fn new(policy: Box<dyn NegotiationPolicy>, rewards: RewardConfig) -> Policy {
        Policy {
            policy,
            rewards,
            personal: Vec::new(),
        }
    }

    /// The same, with `policy` played by robots of `condition` (replacing
    /// any it had).
    pub fn with_personal(
        mut self,
        condition: CoreCondition,
        policy: Box<dyn NegotiationPolicy>,
    ) -> Policy {
        self.personal.retain(|(c, _)| *c != condition);
        self.personal.push((condition, policy));
        self
    }

    /// The policy a robot of `condition` plays (`None`: a robot without
    /// cores of record plays the shared one).
    pub fn of(&mut self, condition: Option<CoreCondition>) -> &mut dyn NegotiationPolicy {
        let own = condition.and_then(|c| self.personal.iter().position(|(p, _)| *p == c));
        match own {
            Some(k) => &mut *self.personal[k].1,
            None => &mut *self.policy,
        }
    }

    /// Learning updates done so far, over every policy.
    pub fn updates(&self) -> usize {
        self.policy.updates()
            + self
                .personal
                .iter()
                .map(|(_, p)| p.updates())
                .sum::<usize>()
    }
}

/// Answer: each participant answers the offer that is out; a rejection
/// starts the robot's watching and the participant's reaction.
pub fn answer_offers<F: Real>(
    mut policy: ResMut<Policy>,
    mut sessions: Query<(&Session, &mut Negotiation)>,
    mut users: Query<(&mut Respondent, &mut Stimulus)>,
    robots: Query<(&RobotMood, Option<&Cores<F>>)>,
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
        // A live person who has not answered yet leaves the offer out.
        let Some(accepted) = respondent.answer(offer.split) else {
            continue;
        };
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
            let (mood, condition) = robot_state(&robots, session.robot);
            let mood = mood.unwrap_or(pending.mood);
            let next = policy_state(mood, offer.split);
            let rewards = policy.rewards;
            learn_update(
                policy.of(condition),
                &rewards,
                pending,
                offer.split,
                mood,
                next,
                game.outcome,
            );
        }
    }
}

/// Teaches the policy one update of the offer: `pending` (the state acted
/// on, the action, the offer it replaced, the mood then), the offer it made,
/// the mood after the participant's answer (and, if rejected, reaction),
/// the state that follows and how the negotiation ended, if it has.
fn learn_update(
    policy: &mut dyn NegotiationPolicy,
    rewards: &RewardConfig,
    pending: PendingUpdate,
    offer: Split,
    mood_after: [f64; 2],
    next: [f32; 4],
    outcome: Option<Outcome>,
) {
    let reward = session_reward(
        rewards,
        pending.previous,
        offer,
        pending.mood,
        mood_after,
        outcome,
    );
    policy.learn(Transition {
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
pub fn update_offers<F: Real>(
    mut commands: Commands,
    mut policy: ResMut<Policy>,
    mut sessions: Query<(Entity, &Session, &InteractionClock, &mut Negotiation)>,
    robots: Query<(&RobotMood, Option<&Cores<F>>)>,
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
        let (mood, condition) = robot_state(&robots, session.robot);
        let mood = mood.unwrap_or([0.0, 0.0]);
        let state = policy_state(mood, game.offer);
        let rewards = policy.rewards;
        let plays = policy.of(condition);
        // The last update's transition ends here, at the state the policy
        // acts on now, with the mood the participant's reaction produced
        // (as a pre-training step does).
        if let Some(pending) = game.pending.take() {
            learn_update(plays, &rewards, pending, game.offer, mood, state, None);
        }
        let action = plays.act(state);
        if !action.is_finite() {
            faults.write(Fault {
                at: FaultSite::Session(entity),
                error: FaultError::Policy(action),
            });
            continue;
        }
        let action = action.clamp(-1.0, 1.0);
        let previous = game.offer;
        game.offer = Split::offering(previous.participant + plays.max_step() * f64::from(action));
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

/// A robot's mood and personality, if it has them.
fn robot_state<F: Real>(
    robots: &Query<(&RobotMood, Option<&Cores<F>>)>,
    robot: Entity,
) -> (Option<[f64; 2]>, Option<CoreCondition>) {
    robots.get(robot).map_or((None, None), |(mood, cores)| {
        (mood.affect, cores.map(|c| c.condition))
    })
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
