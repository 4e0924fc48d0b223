//! Building the affect World: users, robots and sessions with their memory
//! and mood networks, the way every runner, test and benchmark builds them.

use std::sync::Arc;

use affcore_components::Real;
use affcore_components::affect::AffectConfig;
use affcore_components::affective_core::{AffectiveCores, CoreCondition};
use affcore_components::ecs::{GwrNetwork, GwrStep, SampleQueue};
use affcore_components::gwr::GwrParams;
use affcore_components::mood::MoodInputs;
use affcore_components::negotiation::Split;
use affcore_components::perception::{FEATURE_DIM, PerceptionModel, PerceptionSource};
use affcore_components::session::{
    AffectiveMemory, Cores, Engaged, InteractionClock, MemoryOf, MoodFusion, MoodOf, Negotiation,
    OfferMade, Perceiver, Perception, Phase, RobotMood, Session, Stimulus,
};
use affcore_systems::install_affect_schedules;
use anyhow::{Context, Result};
use bevy_ecs::prelude::{Entity, World};

/// A World with the perceiver and the GWR and affect-chunk schedules.
pub fn affect_world<F: Real>(model: Arc<PerceptionModel<F>>, winners: usize) -> World {
    let mut world = World::new();
    world.insert_resource(Perceiver { model, winners });
    install_affect_schedules::<F>(&mut world);
    world
}

/// Spawns an empty online network (memory or mood) as an entity.
pub fn spawn_network<F: Real>(world: &mut World, params: GwrParams, dim: usize) -> Result<Entity> {
    let network = GwrNetwork::<F>::new(params, dim, 0)?;
    Ok(world
        .spawn((
            network,
            SampleQueue::<F>::default(),
            GwrStep::<F>::default(),
        ))
        .id())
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

/// Gives `robot` a fresh, empty mood of `params` (despawning an old one).
pub fn renew_mood<F: Real>(world: &mut World, robot: Entity, params: GwrParams) -> Result<()> {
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
                error: None,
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
pub fn copy_mood<F: Real>(world: &mut World, from: Entity, to: Entity) -> Result<()> {
    let source = world
        .get::<RobotMood>(from)
        .and_then(|m| world.get::<GwrNetwork<F>>(m.network))
        .with_context(|| format!("robot {from:?} has no mood network"))?;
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
    });
    session
}
