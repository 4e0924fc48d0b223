//! Building and running the session World: users, robots and sessions with
//! their memory and mood networks, the way every runner, test and benchmark
//! builds them, and the one way every runner plays a chunk
//! ([`run_chunk`]: the session schedule, then its faults).

use std::sync::Arc;

use affcore_components::affect::{AffectConfig, CoreClock};
use affcore_components::affective_core::{AffectiveCores, CoreCondition};
use affcore_components::ecs::{GwrNetwork, SampleQueue};
use affcore_components::fault::{Fault, FaultSite};
use affcore_components::mood::MoodInputs;
use affcore_components::negotiation::Split;
use affcore_components::perception::{FEATURE_DIM, PerceptionModel, PerceptionSource};
use affcore_components::session::{
    AffectiveMemory, Cores, Engaged, InteractionClock, MemoryOf, MoodFusion, MoodOf, Negotiation,
    OfferMade, Perceiver, Perception, Phase, Respondent, RobotMood, Session, Stimulus,
};
use affcore_components::session::{ChunkCount, SessionName};
use affcore_gwr::Real;
use affcore_gwr::{GwrParams, PaperModel};
use affcore_systems::{SessionSchedule, install_session_schedules};
use bevy_ecs::prelude::{Entity, Messages, World};

/// Why a session World cannot be built or stepped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WorldError {
    /// A memory or mood network's parameters are refused.
    #[error(transparent)]
    Network(#[from] affcore_gwr::GwrError),
    /// The World has no session schedule.
    #[error("{message}: build the World with session_world")]
    Schedule {
        /// The scheduler's message.
        message: String,
    },
    /// A session faulted in the chunk: the message names the session, the
    /// network and the chunk.
    #[error("{message}")]
    Fault {
        /// The fault.
        fault: Fault,
        /// What it was, where.
        message: String,
    },
    /// A robot has no mood network to copy.
    #[error("robot {robot:?} has no mood network")]
    NoMood {
        /// The robot.
        robot: Entity,
    },
}

type Result<T, E = WorldError> = std::result::Result<T, E>;

/// A World with the perceiver and the session schedule.
pub fn session_world<F: Real>(model: Arc<PerceptionModel<F>>, winners: usize) -> World {
    let mut world = World::new();
    world.insert_resource(Perceiver { model, winners });
    install_session_schedules::<F>(&mut world);
    world
}

/// Runs one chunk of every session ([`SessionSchedule`]) and returns the
/// faults it wrote, in the order written. A World without the schedule is
/// an error, not a panic.
pub(crate) fn step_sessions(world: &mut World) -> Result<Vec<Fault>> {
    world
        .try_run_schedule(SessionSchedule)
        .map_err(|e| WorldError::Schedule {
            message: e.to_string(),
        })?;
    Ok(world
        .get_resource_mut::<Messages<Fault>>()
        .map(|mut m| m.drain().collect())
        .unwrap_or_default())
}

/// Runs one chunk of every session; the first fault stops it with an
/// error that names the session, the network and the chunk.
pub fn run_chunk(world: &mut World) -> Result<()> {
    let faults = step_sessions(world)?;
    match faults.first() {
        Some(fault) => Err(WorldError::Fault {
            fault: fault.clone(),
            message: describe_fault(world, fault),
        }),
        None => Ok(()),
    }
}

/// Whose a network is: a user's (its affective memory) or a robot's (its
/// mood).
enum NetworkOf {
    User(Entity),
    Robot(Entity),
}

fn network_of(world: &World, network: Entity) -> Option<NetworkOf> {
    if let Some(user) = world.get::<MemoryOf>(network) {
        return Some(NetworkOf::User(user.0));
    }
    world.get::<MoodOf>(network).map(|r| NetworkOf::Robot(r.0))
}

/// The session a fault belongs to, if any: a network's user or robot and
/// the session it is in.
pub fn fault_session(world: &mut World, fault: &Fault) -> Option<Entity> {
    let in_session_of = |world: &mut World, user: Entity| {
        let mut sessions = world.query::<(Entity, &Session)>();
        // The user's latest session (entities are spawned in order).
        sessions
            .iter(world)
            .filter(|(_, s)| s.user == user)
            .map(|(e, _)| e)
            .max()
    };
    let engaged = |world: &World, robot: Entity| world.get::<Engaged>(robot).and_then(|e| e.0);
    match fault.at {
        FaultSite::Session(session) => Some(session),
        FaultSite::User(user) => in_session_of(world, user),
        FaultSite::Robot(robot) => engaged(world, robot),
        FaultSite::Network(network) => match network_of(world, network)? {
            NetworkOf::User(user) => in_session_of(world, user),
            NetworkOf::Robot(robot) => engaged(world, robot),
        },
    }
}

/// A fault in words: the chunk, the session (by name where it has one),
/// the network or entity, and what went wrong.
pub fn describe_fault(world: &mut World, fault: &Fault) -> String {
    let chunk = world.get_resource::<ChunkCount>().map_or(0, |c| c.0);
    let session = fault_session(world, fault).map(|s| {
        world
            .get::<SessionName>(s)
            .map_or_else(|| format!("session {s}"), |n| format!("session {}", n.0))
    });
    let site = match fault.at {
        FaultSite::User(e) => format!("the perception of user {e}"),
        FaultSite::Robot(e) => format!("the cores of robot {e}"),
        FaultSite::Session(_) => "the negotiation".to_owned(),
        FaultSite::Network(e) => match network_of(world, e) {
            Some(NetworkOf::User(user)) => {
                format!("the affective memory (network {e}) of user {user}")
            }
            Some(NetworkOf::Robot(robot)) => format!("the mood (network {e}) of robot {robot}"),
            None => format!("network {e}"),
        },
    };
    match session {
        Some(s) => format!("chunk {chunk}, {s}, {site}: {}", fault.error),
        None => format!("chunk {chunk}, {site}: {}", fault.error),
    }
}

/// Spawns an empty online network (memory or mood) as an entity.
pub(crate) fn spawn_network<F: Real>(
    world: &mut World,
    params: GwrParams,
    dim: usize,
) -> Result<Entity> {
    let network = GwrNetwork::<F>::new(params, dim, 0)?;
    Ok(world.spawn((network, SampleQueue::<F>::default())).id())
}

/// Spawns a user perceived through `source`, with an empty affective
/// memory of `memory` parameters.
pub fn spawn_user<F: Real>(
    world: &mut World,
    source: Box<dyn PerceptionSource>,
    memory: GwrParams,
) -> Result<Entity> {
    let user = world
        .spawn((Stimulus(source), Perception::<F>::default()))
        .id();
    let network = spawn_network::<F>(world, memory, FEATURE_DIM)?;
    world.entity_mut(network).insert(MemoryOf(user));
    world.entity_mut(user).insert(AffectiveMemory {
        network,
        affect: None,
    });
    Ok(user)
}

/// Spawns a participant: a user perceived through `source`, with an empty
/// affective memory of the paper's parameters, who answers offers and
/// reacts to rejections as `respondent`.
pub fn spawn_participant<F: Real>(
    world: &mut World,
    source: Box<dyn PerceptionSource>,
    respondent: Respondent,
) -> Result<Entity> {
    let user = spawn_user::<F>(world, source, PaperModel::AffectiveMemory.params())?;
    world.entity_mut(user).insert(respondent);
    Ok(user)
}

/// Spawns a robot of `condition` with `cores` and an empty mood of the
/// paper's parameters, its time-perception core on `clock`; in no
/// session yet.
pub(crate) fn spawn_paper_robot<F: Real>(
    world: &mut World,
    condition: CoreCondition,
    cores: AffectiveCores<F>,
    clock: CoreClock,
) -> Result<Entity> {
    let affect = AffectConfig {
        clock,
        ..AffectConfig::default()
    };
    spawn_robot::<F>(world, condition, cores, affect, PaperModel::Mood.params())
}

/// Spawns a robot without affective cores (the paper's No Core
/// condition, as the pre-training's sessions negotiate with), with an empty
/// mood of the paper's parameters.
pub fn spawn_no_core_robot<F: Real>(world: &mut World) -> Result<Entity> {
    spawn_paper_robot::<F>(
        world,
        CoreCondition::NO_CORE,
        AffectiveCores::none(),
        CoreClock::Chunks,
    )
}

/// Gives `robot` a fresh, empty mood of `params` (despawning an old one).
pub(crate) fn renew_mood<F: Real>(
    world: &mut World,
    robot: Entity,
    params: GwrParams,
) -> Result<()> {
    if let Some(old) = world.get::<RobotMood>(robot).map(|m| m.network) {
        world.despawn(old);
    }
    let mood = spawn_network::<F>(world, params, 2)?;
    world.entity_mut(mood).insert(MoodOf(robot));
    world.entity_mut(robot).insert(RobotMood {
        network: mood,
        affect: None,
    });
    Ok(())
}

/// Spawns a robot with `cores` and an empty mood of `mood` parameters,
/// learning its inputs as `affect` says; in no session yet.
pub fn spawn_robot<F: Real>(
    world: &mut World,
    condition: CoreCondition,
    cores: AffectiveCores<F>,
    affect: AffectConfig,
    mood: GwrParams,
) -> Result<Entity> {
    let robot = world
        .spawn((
            Cores { condition, cores },
            MoodFusion {
                inputs: MoodInputs::default(),
                order: affect.order,
                epochs: affect.mood_epochs,
                clock: affect.clock,
            },
            Engaged(None),
        ))
        .id();
    renew_mood::<F>(world, robot, mood)?;
    Ok(robot)
}

/// Starts a session between `robot` and `user` (clock at zero).
pub fn start_session(world: &mut World, robot: Entity, user: Entity) -> Entity {
    let session = world
        .spawn((Session { robot, user }, InteractionClock(0)))
        .id();
    world.entity_mut(robot).insert(Engaged(Some(session)));
    session
}

/// Gives `to` a mood that starts as a copy of `from`'s (the study's
/// introduction round builds one mood that both sub-conditions start
/// from); an unseeded mood is copied as a fresh one.
pub(crate) fn copy_mood<F: Real>(world: &mut World, from: Entity, to: Entity) -> Result<()> {
    let source = world
        .get::<RobotMood>(from)
        .and_then(|m| world.get::<GwrNetwork<F>>(m.network))
        .ok_or(WorldError::NoMood { robot: from })?;
    let (params, seeded) = (*source.params(), source.network().cloned());
    renew_mood::<F>(world, to, params)?;
    if let Some(network) = seeded
        && let Some(mood) = world.get::<RobotMood>(to).map(|m| m.network)
    {
        world
            .entity_mut(mood)
            .insert(GwrNetwork::<F>::from_network(network));
    }
    let affect = world.get::<RobotMood>(from).and_then(|m| m.affect);
    if let Some(mut mood) = world.get_mut::<RobotMood>(to) {
        mood.affect = affect;
    }
    Ok(())
}

/// Starts a negotiation session between `robot` and `user`: the first
/// offer is out (an offer entity of its own), the robot watches `watch`
/// chunks after each rejection.
pub fn start_negotiation(
    world: &mut World,
    robot: Entity,
    user: Entity,
    offer: Split,
    watch: usize,
) -> Entity {
    let session = start_session(world, robot, user);
    world.entity_mut(session).insert(Negotiation {
        offer,
        rounds: 1,
        rejections: 0,
        phase: Phase::Proposing,
        outcome: None,
        watch: watch.max(1),
        pending: None,
    });
    world.spawn(OfferMade {
        session,
        round: 1,
        split: offer,
        chunk: 0,
        accepted: None,
        mood: None,
    });
    session
}
