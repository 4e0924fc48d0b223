//! The affect half of a session chunk as systems: every user is perceived,
//! its memory learns, every engaged robot gathers its mood inputs from its
//! user and its cores, and its mood learns them. The systems call the same
//! functions as the World-free
//! [`affcore_components::affect::AffectPipeline`], which a test holds them
//! to. Users and robots are independent of each other within a phase, so
//! each phase iterates them in parallel when there are many; what goes
//! wrong is written as a [`Fault`].

use affcore_components::affect::{CoreClock, read_chunk};
use affcore_components::ecs::{GwrNetwork, SampleQueue};
use affcore_components::fault::{Fault, FaultError, FaultSink, FaultSite};
use affcore_components::memory::MemoryReadout;
use affcore_components::mood::mood_affect;
use affcore_components::perception::{Chunk, PerceptionModel, WinnerIndex};
use affcore_components::session::{
    AffectiveMemory, ChunkCount, Cores, Engaged, InteractionClock, MemoryOf, MoodFusion, MoodOf,
    Negotiation, Perceiver, Perception, RobotMood, Session, Stimulus,
};
use affcore_gwr::Real;
use bevy_ecs::prelude::*;

/// The Perception-GWR's batched search of a chunk: the model its index was
/// built for (held, so that no other model can take its place unseen), the
/// winners a chunk and the index, and the chunk's queries and winners, kept
/// from chunk to chunk so that a steady crowd allocates nothing here.
pub struct PerceptionBatch<F: Real> {
    built: Option<(std::sync::Arc<PerceptionModel<F>>, usize, WinnerIndex)>,
    queries: Vec<f32>,
    found: Vec<affcore_gwr::Winners<f32>>,
}

impl<F: Real> Default for PerceptionBatch<F> {
    fn default() -> Self {
        PerceptionBatch {
            built: None,
            queries: Vec::new(),
            found: Vec::new(),
        }
    }
}

/// Perceive: reads each user's next chunk and finds its Perception-GWR
/// winners. The users' chunks are read in parallel; the features of all
/// of them are then searched as one batch (the sessions share the
/// Perception-GWR; [`crate::gwr::search_batch`] across the threads), and
/// each user's percept filled from its winners ([`WinnerIndex`]: a
/// session's winners do not depend on the other sessions or the thread
/// count). A feature that cannot be perceived is a fault (and the chunk
/// counts as missing).
pub fn perceive_users<F: Real>(
    perceiver: Res<Perceiver<F>>,
    mut batch: Local<PerceptionBatch<F>>,
    mut users: Query<(Entity, &mut Stimulus, &mut Perception<F>)>,
    mut faults: MessageWriter<Fault>,
) {
    let model = &*perceiver.model;
    let winners = perceiver.winners;
    let PerceptionBatch {
        built,
        queries,
        found,
    } = &mut *batch;
    let index = match built {
        Some((m, w, index)) if std::sync::Arc::ptr_eq(m, &perceiver.model) && *w == winners => {
            index
        }
        _ => {
            let index = WinnerIndex::new(model, winners);
            &built.insert((perceiver.model.clone(), winners, index)).2
        }
    };
    let batched = index.batch();
    let sink = FaultSink::default();
    for_each_network!(users, |(user, mut stimulus, mut perception)| {
        let perception = &mut *perception;
        perception.percept.clear();
        perception.chunk = match read_chunk(&mut *stimulus.0, &mut perception.buffers) {
            Ok(chunk) => {
                if chunk == Chunk::Feature && batched.is_none() {
                    index.perceive(model, perception.buffers.query(), &mut perception.percept);
                }
                chunk
            }
            Err(e) => {
                sink.push(FaultSite::User(user), FaultError::Feature(e));
                Chunk::Missing
            }
        };
    });
    sink.write(&mut faults);
    let Some(prepared) = batched else {
        return;
    };
    // A batched index is an f32 network's: the queries' values as they are.
    queries.clear();
    for (_, _, perception) in users.iter() {
        if perception.chunk == Chunk::Feature {
            queries.extend(perception.buffers.query().iter().map(|v| v.to_f64() as f32));
        }
    }
    found.clear();
    found.resize(queries.len() / prepared.query_len(), Default::default());
    // Whole queries with a winner each: nothing for the search to refuse.
    let searched = crate::gwr::search_batch(prepared, queries, found);
    debug_assert!(searched.is_ok(), "{searched:?}");
    let mut next = found.iter();
    for (_, _, mut perception) in users.iter_mut() {
        if perception.chunk != Chunk::Feature {
            continue;
        }
        if let Some(w) = next.next() {
            index.fill(model, w, &mut perception.percept);
        }
    }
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
                queue.push(prototype);
            }
        }
    });
}

/// Read memory: each user's memory mean through the readout, from the
/// neuron readouts the user keeps (their [`MemoryReadout`]), only the
/// neurons that moved computed again.
pub fn read_affective_memories<F: Real>(
    perceiver: Res<Perceiver<F>>,
    networks: Query<&GwrNetwork<F>>,
    mut users: Query<(&mut AffectiveMemory, &mut MemoryReadout)>,
) {
    let model = &perceiver.model;
    for_each_network!(users, |(mut memory, mut kept)| {
        let network = networks.get(memory.network).ok().and_then(|n| n.network());
        memory.affect = network.map(|n| kept.affect(n, model));
    });
}

/// Gather: each engaged robot assembles its mood inputs from its user's
/// percept and memory and from its cores, at its session's clock. A core
/// that refuses its query is a fault.
pub fn gather_mood_inputs<F: Real>(
    sessions: Query<(&Session, &InteractionClock, Option<&Negotiation>)>,
    users: Query<(&Perception<F>, &AffectiveMemory)>,
    mut robots: Query<(Entity, &Engaged, &mut Cores<F>, &mut MoodFusion)>,
    mut faults: MessageWriter<Fault>,
) {
    let sink = FaultSink::default();
    for_each_network!(robots, |(robot, engaged, mut cores, mut fusion)| {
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
            sink.push(FaultSite::Robot(robot), FaultError::Core(e));
        }
    });
    sink.write(&mut faults);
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
                queue.push(&[F::from_f64(av[0]), F::from_f64(av[1])]);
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

/// Advance: the clock of every session whose user is still there, and the
/// World's chunk count.
pub fn advance_clocks<F: Real>(
    users: Query<&Perception<F>>,
    mut sessions: Query<(&Session, &mut InteractionClock)>,
    mut count: ResMut<ChunkCount>,
) {
    count.0 += 1;
    for (session, mut clock) in &mut sessions {
        if users
            .get(session.user)
            .is_ok_and(|p| p.chunk != Chunk::Ended)
        {
            clock.0 += 1;
        }
    }
}
