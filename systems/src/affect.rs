//! The affect chunk as systems: every user is perceived, its memory learns,
//! every engaged robot gathers its mood inputs from its user and its cores,
//! and its mood learns them; one run of the chunk schedule is one 500 ms
//! chunk for everyone. The systems call the same functions as the World-free
//! [`affcore_components::affect::AffectPipeline`], which a test holds them
//! to. Users and robots are independent of each other within a phase, so
//! each phase iterates them in parallel when there are many.

use affcore_components::Real;
use affcore_components::affect::{CoreClock, perceive_chunk};
use affcore_components::ecs::{GwrNetwork, SampleQueue};
use affcore_components::memory::memory_affect;
use affcore_components::mood::mood_affect;
use affcore_components::perception::Chunk;
use affcore_components::session::{
    AffectiveMemory, Cores, Engaged, InteractionClock, MemoryOf, MoodFusion, MoodOf, Negotiation,
    Perceiver, Perception, RobotMood, Session, Stimulus,
};
use bevy_ecs::prelude::*;

use crate::schedule::GwrStepSchedule;

/// Perceive: reads each user's next chunk and finds its Perception-GWR
/// winners.
pub fn perceive_users<F: Real>(
    perceiver: Res<Perceiver<F>>,
    mut users: Query<(&mut Stimulus, &mut Perception<F>)>,
) {
    let model = &*perceiver.model;
    let winners = perceiver.winners;
    for_each_network!(users, |(mut stimulus, mut perception)| {
        let perception = &mut *perception;
        perception.chunk = perceive_chunk(
            &mut *stimulus.0,
            model,
            winners,
            &mut perception.buffers,
            &mut perception.percept,
        );
    });
}

/// Feed memory: each memory queues its user's winner prototypes.
pub fn feed_affective_memories<F: Real>(
    perceiver: Res<Perceiver<F>>,
    users: Query<&Perception<F>>,
    mut memories: Query<(&MemoryOf, &mut SampleQueue<F>)>,
) {
    let dim = perceiver.model.network.dim();
    for_each_network!(memories, |(of, mut queue)| {
        if let Ok(perception) = users.get(of.0) {
            for prototype in perception.percept.prototypes.chunks_exact(dim) {
                queue.0.push_back(prototype.to_vec());
            }
        }
    });
}

/// Learn: runs GWR steps until every online network has learned its queue
/// (one sample per network per step).
pub fn learn_queued_samples<F: Real>(world: &mut World) {
    let mut queues = world.query::<&SampleQueue<F>>();
    while queues.iter(world).any(|q| !q.0.is_empty()) {
        world.run_schedule(GwrStepSchedule);
    }
}

/// Read memory: each user's memory mean through the readout.
pub fn read_affective_memories<F: Real>(
    perceiver: Res<Perceiver<F>>,
    networks: Query<&GwrNetwork<F>>,
    mut users: Query<&mut AffectiveMemory>,
) {
    let readout = &perceiver.model.readout;
    for_each_network!(users, |mut memory| {
        memory.affect = networks
            .get(memory.network)
            .ok()
            .and_then(|n| n.network())
            .map(|n| memory_affect(n, readout));
    });
}

/// Gather: each engaged robot assembles its mood inputs from its user's
/// percept and memory and from its cores, at its session's clock.
pub fn gather_mood_inputs<F: Real>(
    sessions: Query<(&Session, &InteractionClock, Option<&Negotiation>)>,
    users: Query<(&Perception<F>, &AffectiveMemory)>,
    mut robots: Query<(&Engaged, &mut Cores<F>, &mut MoodFusion)>,
) {
    for_each_network!(robots, |(engaged, mut cores, mut fusion)| {
        let fusion = &mut *fusion;
        fusion.inputs.clear();
        let Some((session, clock, game)) = engaged.0.and_then(|s| sessions.get(s).ok()) else {
            return;
        };
        let t = match fusion.clock {
            CoreClock::Chunks => clock.0,
            CoreClock::Rejections => game.map_or(0, |g| g.rejections),
        };
        let Ok((perception, memory)) = users.get(session.user) else {
            return;
        };
        if perception.chunk == Chunk::Ended {
            return;
        }
        if let Err(e) = cores.cores.gather(
            t,
            &perception.percept.affect,
            memory.affect,
            &mut fusion.inputs,
        ) {
            fusion.error = Some(e);
        }
    });
}

/// Feed mood: each mood queues its robot's inputs, all passes in order.
pub fn feed_moods<F: Real>(
    robots: Query<&MoodFusion>,
    mut moods: Query<(&MoodOf, &mut SampleQueue<F>)>,
) {
    for_each_network!(moods, |(of, mut queue)| {
        let Ok(fusion) = robots.get(of.0) else { return };
        for _ in 0..fusion.epochs {
            for av in fusion.inputs.ordered(fusion.order) {
                queue
                    .0
                    .push_back(vec![F::from_f64(av[0]), F::from_f64(av[1])]);
            }
        }
    });
}

/// Read mood: each robot's mood, the mean over its mood neurons.
pub fn read_moods<F: Real>(networks: Query<&GwrNetwork<F>>, mut robots: Query<&mut RobotMood>) {
    for_each_network!(robots, |mut mood| {
        mood.affect = networks
            .get(mood.network)
            .ok()
            .and_then(|n| n.network())
            .map(mood_affect);
    });
}

/// Advance: the clock of every session whose user is still there.
pub fn advance_clocks<F: Real>(
    users: Query<&Perception<F>>,
    mut sessions: Query<(&Session, &mut InteractionClock)>,
) {
    for (session, mut clock) in &mut sessions {
        if users
            .get(session.user)
            .is_ok_and(|p| p.chunk != Chunk::Ended)
        {
            clock.0 += 1;
        }
    }
}
