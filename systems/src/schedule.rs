//! The phase sets and the schedules built from them.

use affcore_components::Real;
use bevy_ecs::prelude::*;
use bevy_ecs::schedule::{LogLevel, ScheduleBuildSettings, ScheduleLabel, SingleThreadedExecutor};

use crate::gwr::*;

/// The phases of one GWR learning step, in order. Every network with a
/// sample this tick takes exactly one step.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GwrSystems {
    /// Moves each network's next sample (from its training stream or its
    /// online queue) into its step; seeds unseeded networks and spawns the
    /// entities of neurons that have none yet.
    Feed,
    /// Computes the global context G from the sample and the previous BMU.
    Context,
    /// Finds the BMU and second-best unit, stores P <- W_b, and decides
    /// between insertion and update.
    Search,
    /// Ages edges (every edge, or the BMU's on update steps).
    Age,
    /// Inserts a neuron between b and s where the step decided so, and
    /// spawns its entity.
    Insert,
    /// Adapts and habituates b and its neighbours on update steps.
    Adapt,
    /// Per-step pruning of edges older than the maximum age.
    Prune,
    /// Per-step removal of neurons left without an edge; despawns their
    /// entities and renumbers the survivors' slots.
    RemoveIsolated,
    /// Epoch and training boundaries of batch streams: end-of-epoch pruning,
    /// end-of-training removal (with despawning), epoch statistics.
    EndEpoch,
}

/// The schedule that runs one GWR step on every network with a sample.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct GwrStepSchedule;

/// Adds the GWR systems for precision `F` to `schedule`, in [`GwrSystems`]
/// order. One precision per schedule: the removal systems of two precisions
/// would both write [`affcore_components::ecs::NeuronSlot`].
pub fn add_gwr_systems<F: Real>(schedule: &mut Schedule) {
    use GwrSystems::*;
    schedule.configure_sets(
        (
            Feed,
            Context,
            Search,
            Age,
            Insert,
            Adapt,
            Prune,
            RemoveIsolated,
            EndEpoch,
        )
            .chain(),
    );
    schedule.add_systems((
        (
            reset_steps::<F>,
            feed_training_streams::<F>,
            feed_sample_queues::<F>,
        )
            .chain()
            .in_set(Feed),
        compute_context::<F>.in_set(Context),
        find_bmus::<F>.in_set(Search),
        age_edges::<F>.in_set(Age),
        insert_neurons::<F>.in_set(Insert),
        adapt_neurons::<F>.in_set(Adapt),
        prune_edges::<F>.in_set(Prune),
        remove_isolated_neurons::<F>.in_set(RemoveIsolated),
        finish_epochs::<F>.in_set(EndEpoch),
    ));
}

/// A schedule with the GWR systems for precision `F`, ambiguity detection
/// set to error. The phases are chained, so a multi-threaded executor would
/// only add overhead; parallelism is inside the systems.
pub fn gwr_step_schedule<F: Real>() -> Schedule {
    let mut schedule = strict_schedule(GwrStepSchedule);
    add_gwr_systems::<F>(&mut schedule);
    schedule
}

/// An empty schedule with ambiguity detection set to error, on the
/// single-threaded executor: its phases are chained, so a multi-threaded
/// executor would only add overhead; parallelism is inside the systems.
fn strict_schedule(label: impl ScheduleLabel) -> Schedule {
    let mut schedule = Schedule::new(label);
    schedule.set_build_settings(ScheduleBuildSettings {
        ambiguity_detection: LogLevel::Error,
        ..Default::default()
    });
    schedule.set_executor(SingleThreadedExecutor::new());
    schedule
}

/// The phases of one 500 ms chunk for every user and robot, in order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AffectSystems {
    /// Reads each user's chunk from its source and finds the
    /// Perception-GWR's winners.
    Perceive,
    /// Queues each user's winner prototypes into its affective memory.
    FeedMemory,
    /// Runs GWR steps until the memories have learned them.
    LearnMemory,
    /// Reads each memory's mean arousal-valence.
    ReadMemory,
    /// Each engaged robot gathers its mood inputs (perception, memory,
    /// cores).
    Gather,
    /// Queues each robot's mood inputs, every pass, into its mood.
    FeedMood,
    /// Runs GWR steps until the moods have learned them.
    LearnMood,
    /// Reads each robot's mood.
    ReadMood,
    /// Advances the sessions' clocks.
    Advance,
}

/// The schedule that runs one chunk.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct AffectChunkSchedule;

/// A schedule with the affect-chunk systems for precision `F`, ambiguity
/// detection set to error. Its learn phases run [`GwrStepSchedule`], which
/// [`install_affect_schedules`] adds to the World.
pub fn affect_chunk_schedule<F: Real>() -> Schedule {
    use AffectSystems::*;
    let mut schedule = strict_schedule(AffectChunkSchedule);
    schedule.configure_sets(
        (
            Perceive,
            FeedMemory,
            LearnMemory,
            ReadMemory,
            Gather,
            FeedMood,
            LearnMood,
            ReadMood,
            Advance,
        )
            .chain(),
    );
    use crate::affect::*;
    schedule.add_systems((
        perceive_users::<F>.in_set(Perceive),
        feed_affective_memories::<F>.in_set(FeedMemory),
        learn_queued_samples::<F>.in_set(LearnMemory),
        read_affective_memories::<F>.in_set(ReadMemory),
        gather_mood_inputs::<F>.in_set(Gather),
        feed_moods::<F>.in_set(FeedMood),
        learn_queued_samples::<F>.in_set(LearnMood),
        read_moods::<F>.in_set(ReadMood),
        advance_clocks::<F>.in_set(Advance),
    ));
    schedule
}

/// Adds the GWR step and affect chunk schedules for precision `F` to `world`.
pub fn install_affect_schedules<F: Real>(world: &mut World) {
    world.add_schedule(gwr_step_schedule::<F>());
    world.add_schedule(affect_chunk_schedule::<F>());
}

/// The phases of the Ultimatum Game, run after each affect chunk.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NegotiationSystems {
    /// Participants answer the offers that are out; rejections start the
    /// participants' reactions; a learning policy learns from the answer.
    Answer,
    /// Robots that have watched long enough update their offers.
    Update,
    /// Robots whose negotiation is over leave their session.
    End,
}

/// The schedule of one negotiation tick.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct NegotiationSchedule;

/// The negotiation systems in [`NegotiationSystems`] order, ambiguity
/// detection set to error.
pub fn negotiation_schedule() -> Schedule {
    use crate::negotiation::*;
    use NegotiationSystems::*;
    let mut schedule = strict_schedule(NegotiationSchedule);
    schedule.configure_sets((Answer, Update, End).chain());
    schedule.add_systems((
        answer_offers.in_set(Answer),
        update_offers.in_set(Update),
        end_negotiations.in_set(End),
    ));
    schedule
}

/// The schedule that turns sessions into NICO commands, run after each
/// negotiation tick (and once when sessions begin).
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct NicoSchedule;

/// The NICO output system.
pub fn nico_schedule() -> Schedule {
    let mut schedule = strict_schedule(NicoSchedule);
    schedule.add_systems(crate::nico::express_sessions);
    schedule
}

/// The phases of a crowd chunk.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CrowdSystems {
    /// Every open session runs its chunk, in parallel.
    Step,
    /// Their offers become entities.
    Offers,
}

/// The schedule of one crowd chunk.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct CrowdSchedule;

/// The crowd systems for precision `F` in [`CrowdSystems`] order.
pub fn crowd_schedule<F: affcore_components::Real>() -> Schedule {
    use crate::crowd::*;
    use CrowdSystems::*;
    let mut schedule = strict_schedule(CrowdSchedule);
    schedule.configure_sets((Step, Offers).chain());
    schedule.add_systems((
        step_crowd_sessions::<F>.in_set(Step),
        record_crowd_offers::<F>.in_set(Offers),
    ));
    schedule
}
