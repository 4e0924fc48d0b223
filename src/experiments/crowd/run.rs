//! The crowd's run: its participants drawn, every session built in one
//! World and played chunk by chunk, faults handled, and each session's
//! record.

use crate::error::ExperimentError;
use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::sync::Arc;

use affcore_components::affective_core::{CoreCondition, Plasticity};
use affcore_components::negotiation::{MAX_REJECTIONS, Outcome, PlainActor, RewardConfig, Split};
use affcore_components::perception::{FeatureSpace, SyntheticSource};
use affcore_components::respondents::{Participant, Style, draw_acceptance};
use affcore_components::session::{
    Departs, Engaged, Negotiation, OfferMade, Perception, Phase, Respondent, RobotMood, Stimulus,
};
use affcore_components::synth::derive_seed;
use affcore_gwr::Real;
use affcore_systems::gwr::NeuronEntities;
use affcore_systems::negotiation::Policy;
use anyhow::{Context, Result, bail};
use bevy_ecs::prelude::{Component, Entity, World};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

use crate::engine::world::{
    describe_fault, fault_session, session_world, spawn_paper_robot, spawn_participant,
    start_negotiation, start_session, step_sessions,
};
use crate::experiments::mood::ExperimentNetworks;

use super::{CrowdSpec, FaultHandling, Shard, condition};

/// What a crowd session produced (one row of the results).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrowdRecord {
    /// The session's index in the whole crowd (not just its shard).
    pub index: usize,
    /// The robot's core condition (`no-core`, `patient-excitatory`, ...).
    pub condition: String,
    /// The participant's acceptance model.
    pub acceptance: String,
    /// Commanding or fawning.
    pub style: Style,
    /// How it ended (none: still running when the run stopped, or skipped
    /// for a fault).
    pub outcome: Option<Outcome>,
    /// Rejections.
    pub rejections: usize,
    /// The participant's points of every offer.
    pub offers: Vec<f64>,
    /// The robot's mood (arousal, valence) in the state each update was
    /// chosen in: one for each offer after the first.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub moods: Vec<[f64; 2]>,
    /// The robot's mood at the end.
    pub mood: Option<[f64; 2]>,
    /// Chunks the session ran.
    pub chunks: usize,
    /// The fault it was skipped for (with `faults = "skip"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fault: Option<String>,
}

/// The frozen actors a crowd's robots play: one for every robot, and
/// possibly some personalities' own.
#[derive(Clone, Debug, PartialEq)]
pub struct CrowdPolicies {
    /// What robots without a policy of their own play.
    pub shared: PlainActor,
    /// Personalities' own policies.
    pub personal: Vec<(CoreCondition, PlainActor)>,
}

impl From<PlainActor> for CrowdPolicies {
    fn from(shared: PlainActor) -> Self {
        CrowdPolicies {
            shared,
            personal: Vec::new(),
        }
    }
}

impl CrowdPolicies {
    /// The actor the robots of the condition called `name` play.
    pub fn of(&self, name: &str) -> &PlainActor {
        let own = condition(name).and_then(|c| self.personal.iter().find(|(p, _)| *p == c));
        own.map_or(&self.shared, |(_, actor)| actor)
    }

    /// The World's [`Policy`]: the shared actor and the personal ones.
    fn policy(&self) -> Policy {
        self.personal.iter().fold(
            Policy::new(Box::new(self.shared.clone()), RewardConfig::default()),
            |policy, (c, actor)| policy.with_personal(*c, Box::new(actor.clone())),
        )
    }
}

/// Throughput of a crowd run (not part of its results: it depends on the
/// machine).
#[derive(Clone, Copy, Debug)]
pub struct CrowdTiming {
    /// Sessions played.
    pub sessions: usize,
    /// Session-chunks run.
    pub session_chunks: usize,
    /// Wall-clock seconds of the chunks.
    pub seconds: f64,
}

/// Where a crowd stands after a chunk.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CrowdTick {
    /// The chunk, from 0.
    pub chunk: usize,
    /// The sessions played.
    pub sessions: usize,
    /// Sessions over (negotiation ended, or stopped by a fault).
    pub done: usize,
    /// Negotiations ended with an accepted offer.
    pub accepted: usize,
    /// Sessions a fault stopped.
    pub faulted: usize,
}

/// Plays the crowd's sessions of `shard`; returns their records in index
/// order and the timing. `progress` after every chunk.
pub fn run_crowd<F: Real>(
    spec: &CrowdSpec,
    networks: &ExperimentNetworks<F>,
    space: &Arc<FeatureSpace>,
    policies: CrowdPolicies,
    seed: u64,
    shard: Shard,
    progress: impl FnMut(&CrowdTick),
) -> Result<(Vec<CrowdRecord>, CrowdTiming), ExperimentError> {
    let mut world = build_crowd(spec, networks, space, &policies, seed, shard)?;
    play_crowd::<F>(&mut world, spec, progress)
}

/// A crowd session's seat, on its user: who it is, the robot it meets and
/// the first offer it will get.
#[derive(Component, Clone, Debug)]
pub struct CrowdSeat {
    /// The session's index in the whole crowd.
    pub index: usize,
    /// The robot's core condition.
    pub condition: CoreCondition,
    /// The robot.
    pub robot: Entity,
    /// The introduction's session, while it runs.
    pub introduction: Option<Entity>,
    /// The negotiation's session, once it began.
    pub negotiation: Option<Entity>,
    /// The first offer.
    pub first: Split,
    /// The fault the session was skipped for.
    pub fault: Option<String>,
    /// Chunks run while the session was open (whether or not its
    /// participant was perceived in them).
    pub chunks: usize,
    /// Its negotiation ended or it was skipped.
    pub done: bool,
}

/// The draws of crowd session `i`: its participant (acceptance model,
/// style and answers), its perception source (introduced for the
/// introduction round) and the robot's first offer, each from its own
/// stream of `seed`.
pub struct CrowdParticipant {
    /// The simulated participant.
    pub participant: Participant,
    /// Its face and voice, already expressing the introduction.
    pub source: SyntheticSource,
    /// The robot's first offer.
    pub first: Split,
}

/// Crowd session `i`'s participant as drawn (before its introduction) and
/// the robot's first offer: what the session's record must agree with,
/// which `affcore merge` replays. Every draw comes from the seat's person
/// ([`CrowdSpec::person`]).
pub fn drawn_participant(spec: &CrowdSpec, seed: u64, i: usize) -> (Participant, Split) {
    let i = spec.person(i);
    let mut draws = ChaCha8Rng::seed_from_u64(derive_seed(seed, &format!("crowd-participant-{i}")));
    let acceptance = draw_acceptance(&spec.population, &mut draws);
    let participant = Participant::new(
        acceptance,
        derive_seed(seed, &format!("crowd-respondent-{i}")),
    );
    let first = spec
        .first_offer
        .draw(&mut ChaCha8Rng::seed_from_u64(derive_seed(
            seed,
            &format!("crowd-first-offer-{i}"),
        )));
    (participant, first)
}

/// Draws crowd session `i`'s participant, source and first offer.
pub fn draw_participant(
    spec: &CrowdSpec,
    space: &Arc<FeatureSpace>,
    seed: u64,
    i: usize,
) -> CrowdParticipant {
    let (mut participant, first) = drawn_participant(spec, seed, i);
    let i = spec.person(i);
    let mut source = SyntheticSource::new(
        space.clone(),
        crate::engine::persons::CROWD + i as u64,
        derive_seed(seed, &format!("crowd-face-and-voice-{i}")),
        spec.missing,
    );
    source.express(&participant.introduce(spec.introduction));
    CrowdParticipant {
        participant,
        source,
        first,
    }
}

/// The World of the crowd's sessions of `shard`, every session at its
/// start: a user (the participant), a robot of the session's condition and
/// the introduction's session (or, without an introduction, the
/// negotiation's), as in the study.
pub fn build_crowd<F: Real>(
    spec: &CrowdSpec,
    networks: &ExperimentNetworks<F>,
    space: &Arc<FeatureSpace>,
    policies: &CrowdPolicies,
    seed: u64,
    shard: Shard,
) -> Result<World, ExperimentError> {
    build_crowd_without(
        spec,
        networks,
        space,
        policies,
        seed,
        shard,
        &BTreeSet::new(),
    )
}

/// [`build_crowd`] without the sessions in `finished` (those a stopped run
/// finished, which a resumed one takes as recorded). A session's record
/// does not depend on which others share its World, so the rest play as
/// they would have.
pub fn build_crowd_without<F: Real>(
    spec: &CrowdSpec,
    networks: &ExperimentNetworks<F>,
    space: &Arc<FeatureSpace>,
    policies: &CrowdPolicies,
    seed: u64,
    shard: Shard,
    finished: &BTreeSet<usize>,
) -> Result<World, ExperimentError> {
    spec.validate()?;
    spec.check_memory(shard)?;
    let mut world = session_world(networks.perception.clone(), 2);
    world.insert_resource(policies.policy());
    world.insert_resource(NeuronEntities(spec.neuron_entities));
    let conditions: Vec<CoreCondition> = spec
        .conditions
        .iter()
        .map(|c| condition(c).with_context(|| format!("unknown condition {c:?}")))
        .collect::<Result<_>>()?;
    for i in (0..spec.sessions).filter(|&i| shard.holds(i) && !finished.contains(&i)) {
        let core = conditions[i % conditions.len()];
        let CrowdParticipant {
            participant,
            source,
            first,
        } = draw_participant(spec, space, seed, i);
        let user = spawn_participant::<F>(
            &mut world,
            Box::new(source),
            Respondent::Participant(participant),
        )?;
        let robot = spawn_paper_robot::<F>(
            &mut world,
            core,
            networks.cores(core, Plasticity::Frozen),
            spec.clock,
        )?;
        let mut seat = CrowdSeat {
            index: i,
            condition: core,
            robot,
            introduction: None,
            negotiation: None,
            first,
            fault: None,
            chunks: 0,
            done: false,
        };
        if spec.introduction > 0 {
            seat.introduction = Some(start_session(&mut world, robot, user));
        } else {
            begin_negotiation(&mut world, user, &mut seat, spec.watch);
        }
        world.entity_mut(user).insert(seat);
    }
    Ok(world)
}

/// The introduction is over: its session goes, the negotiation's begins
/// with the first offer out, and the participant leaves when it ends.
pub(super) fn begin_negotiation(
    world: &mut World,
    user: Entity,
    seat: &mut CrowdSeat,
    watch: usize,
) {
    if let Some(intro) = seat.introduction.take() {
        world.despawn(intro);
    }
    let session = start_negotiation(world, seat.robot, user, seat.first, watch);
    world.entity_mut(session).insert(Departs);
    seat.negotiation = Some(session);
}

/// A session skipped for a fault ends where it is: its robot leaves, its
/// user is no longer perceived, its negotiation (if any) is over.
pub(super) fn abandon<F: Real>(world: &mut World, user: Entity, why: String) {
    let Some(mut seat) = world.get_mut::<CrowdSeat>(user) else {
        return;
    };
    if seat.fault.is_some() {
        return;
    }
    seat.fault = Some(why);
    let (robot, negotiation) = (seat.robot, seat.negotiation);
    if let Some(intro) = seat.introduction.take() {
        world.despawn(intro);
    }
    if let Some(mut game) = negotiation.and_then(|s| world.get_mut::<Negotiation>(s)) {
        game.phase = Phase::Done;
    }
    if let Some(mut engaged) = world.get_mut::<Engaged>(robot) {
        engaged.0 = None;
    }
    if let Some(mut perception) = world.get_mut::<Perception<F>>(user) {
        perception.end();
    }
    world.entity_mut(user).remove::<Stimulus>();
}

/// One chunk of the crowd; a fault stops the run or skips its session.
pub(super) fn crowd_chunk<F: Real>(world: &mut World, handling: FaultHandling) -> Result<()> {
    for fault in step_sessions(world)? {
        let why = describe_fault(world, &fault);
        let user = fault_session(world, &fault)
            .and_then(|s| world.get::<affcore_components::session::Session>(s))
            .map(|s| s.user);
        let index = user
            .and_then(|u| world.get::<CrowdSeat>(u))
            .map(|s| s.index);
        let (Some(user), Some(index)) = (user, index) else {
            bail!("{why} (in no crowd session)");
        };
        let why = format!("crowd session {index}: {why}");
        if handling == FaultHandling::Stop {
            bail!("{why}");
        }
        abandon::<F>(world, user, why);
    }
    Ok(())
}

/// A crowd stopped at a chunk boundary (SIGTERM, SIGINT): the records of
/// the sessions it finished, in index order, which a resumed run takes as
/// recorded.
#[derive(Debug, thiserror::Error)]
#[error("{} of the {sessions} sessions finished", finished.len())]
pub struct CrowdStopped {
    /// The signal.
    #[source]
    pub stopped: crate::stop::Stopped,
    /// The finished sessions' records.
    pub finished: Vec<CrowdRecord>,
    /// The sessions played.
    pub sessions: usize,
}

/// Runs the crowd in `world` until every session is done (on the current
/// rayon pool); returns the records in index order and the timing. A stop
/// asked for ([`crate::stop`]) ends it after the chunk with
/// [`CrowdStopped`].
pub fn play_crowd<F: Real>(
    world: &mut World,
    spec: &CrowdSpec,
    mut progress: impl FnMut(&CrowdTick),
) -> Result<(Vec<CrowdRecord>, CrowdTiming), ExperimentError> {
    let most = spec.introduction + MAX_REJECTIONS * (spec.watch + 1) + 2;
    let start = std::time::Instant::now();
    let mut seats = world.query::<(Entity, &mut CrowdSeat)>();
    let total = seats.iter(world).count();
    let mut games = world.query::<(Entity, &Negotiation)>();
    for chunk in 0..most {
        if chunk > 0 && chunk == spec.introduction {
            let users: Vec<Entity> = seats
                .iter(world)
                .filter(|(_, s)| s.introduction.is_some())
                .map(|(e, _)| e)
                .collect();
            for user in users {
                let Some(mut seat) = world.get::<CrowdSeat>(user).cloned() else {
                    continue;
                };
                begin_negotiation(world, user, &mut seat, spec.watch);
                world.entity_mut(user).insert(seat);
            }
        }
        crowd_chunk::<F>(world, spec.faults)?;
        let mut accepted = 0;
        let over: HashSet<Entity> = games
            .iter(world)
            .filter(|(_, g)| g.phase == Phase::Done)
            .inspect(|(_, g)| accepted += usize::from(g.outcome == Some(Outcome::Accepted)))
            .map(|(e, _)| e)
            .collect();
        let (mut done, mut faulted) = (0, 0);
        for (_, mut seat) in seats.iter_mut(world) {
            if !seat.done {
                seat.chunks += 1;
                seat.done =
                    seat.fault.is_some() || seat.negotiation.is_some_and(|n| over.contains(&n));
            }
            done += usize::from(seat.done);
            faulted += usize::from(seat.fault.is_some());
        }
        progress(&CrowdTick {
            chunk,
            sessions: total,
            done,
            accepted,
            faulted,
        });
        if chunk + 1 >= spec.introduction && done == total {
            break;
        }
        if let Some(stopped) = crate::stop::requested() {
            let finished: HashSet<usize> = seats
                .iter(world)
                .filter(|(_, s)| s.done)
                .map(|(_, s)| s.index)
                .collect();
            let mut records = crowd_records(world);
            records.retain(|r| finished.contains(&r.index));
            return Err(CrowdStopped {
                stopped,
                finished: records,
                sessions: total,
            }
            .into());
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    let records = crowd_records(world);
    let session_chunks = records.iter().map(|r| r.chunks).sum();
    Ok((
        records,
        CrowdTiming {
            sessions: total,
            session_chunks,
            seconds,
        },
    ))
}

/// The records of a played crowd, in index order: each negotiation's
/// outcome, its offers (from the offer entities), the robot's mood.
pub(super) fn crowd_records(world: &mut World) -> Vec<CrowdRecord> {
    type Made = (usize, f64, Option<[f64; 2]>);
    let mut offers: BTreeMap<Entity, Vec<Made>> = BTreeMap::new();
    for offer in world.query::<&OfferMade>().iter(world) {
        offers.entry(offer.session).or_default().push((
            offer.round,
            100.0 * offer.split.participant,
            offer.mood,
        ));
    }
    let mut seats = world.query::<(&CrowdSeat, &Respondent)>();
    let mut records: Vec<CrowdRecord> = seats
        .iter(world)
        .map(|(seat, respondent)| {
            let (acceptance, style) = match respondent {
                Respondent::Participant(p) => (p.model.name().to_owned(), p.style),
                Respondent::Pretrain { .. } | Respondent::Live { .. } => {
                    (String::new(), Style::Commanding)
                }
            };
            let game = seat.negotiation.and_then(|s| world.get::<Negotiation>(s));
            let mut made = seat
                .negotiation
                .and_then(|s| offers.remove(&s))
                .unwrap_or_default();
            made.sort_by_key(|&(round, ..)| round);
            CrowdRecord {
                index: seat.index,
                condition: seat.condition.name(),
                acceptance,
                style,
                outcome: game
                    .filter(|_| seat.fault.is_none())
                    .and_then(|g| g.outcome),
                rejections: game.map_or(0, |g| g.rejections),
                offers: made.iter().map(|&(_, points, _)| points).collect(),
                moods: made.iter().filter_map(|&(.., mood)| mood).collect(),
                mood: world.get::<RobotMood>(seat.robot).and_then(|m| m.affect),
                chunks: seat.chunks,
                fault: seat.fault.clone(),
            }
        })
        .collect();
    records.sort_by_key(|r| r.index);
    records
}
