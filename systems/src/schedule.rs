//! The phase sets and the schedules built from them.

use affcore_gwr::Real;
use bevy_ecs::prelude::*;
use bevy_ecs::schedule::{LogLevel, ScheduleBuildSettings, ScheduleLabel, SingleThreadedExecutor};

use crate::gwr::*;

/// The phases of a run of the GWR step schedule, in order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GwrSystems {
    /// Every training stream learns its budget of samples
    /// ([`crate::gwr::StreamBudget`]), one step a sample.
    Learn,
    /// The neuron entities follow the storage: new neurons get entities,
    /// removed ones lose theirs, moved ones learn their slots.
    Project,
}

/// The schedule that advances every network with a training stream (batch
/// training; online networks learn through [`SessionSchedule`]).
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct GwrStepSchedule;

/// Adds the GWR systems for precision `F` to `schedule`, in [`GwrSystems`]
/// order. One precision per schedule: the projections of two precisions
/// would both write [`affcore_components::ecs::NeuronSlot`].
pub fn add_gwr_systems<F: Real>(schedule: &mut Schedule) {
    use GwrSystems::*;
    schedule.configure_sets((Learn, Project).chain());
    schedule.add_systems((
        learn_training_streams::<F>.in_set(Learn),
        sync_neuron_entities::<F>.in_set(Project),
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

/// The phases of one 500 ms chunk of every session, in the order of the
/// paper's data flow. Every session runs through them: a study's
/// participants, a mood experiment's clips, the pre-training's sessions and
/// a crowd of 100,000 alike.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SessionSystems {
    /// Reads each user's chunk from its source and finds the
    /// Perception-GWR's winners.
    Perceive,
    /// Each user's affective memory learns its winner prototypes (queued,
    /// learned network by network, read out).
    Remember,
    /// Each engaged robot's affective cores appraise the chunk: its mood
    /// inputs from its user's percept and memory and from its cores.
    Appraise,
    /// Each robot's mood learns its inputs, every pass, and is read out;
    /// then the neuron entities of every memory and mood follow their
    /// storage, in one batch.
    Feel,
    /// The sessions' clocks advance.
    Advance,
    /// Participants answer the offers that are out; rejections start the
    /// participants' reactions; a learning policy learns from the answer.
    Answer,
    /// Robots that have watched long enough update their offers.
    Offer,
    /// Robots whose negotiation is over leave their session (and a
    /// departing user its World's perception).
    Leave,
    /// NICO acts on what changed (where the World has a NICO output).
    Express,
}

/// The schedule that runs one chunk of every session.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct SessionSchedule;

/// The session schedule for precision `F`, ambiguity detection set to
/// error. The negotiation phases run where the World has a
/// [`crate::negotiation::Policy`], NICO where it has a
/// [`crate::nico::NicoOutput`]; a World without them runs the affect
/// phases alone (a mood experiment).
pub fn session_schedule<F: Real>() -> Schedule {
    use crate::affect::*;
    use crate::negotiation::*;
    use SessionSystems::*;
    let mut schedule = strict_schedule(SessionSchedule);
    schedule.configure_sets(
        (
            Perceive, Remember, Appraise, Feel, Advance, Answer, Offer, Leave, Express,
        )
            .chain(),
    );
    schedule.configure_sets(
        (Answer, Offer, Leave).run_if(resource_exists::<crate::negotiation::Policy>),
    );
    schedule.configure_sets(Express.run_if(resource_exists::<crate::nico::NicoOutput>));
    schedule.add_systems((
        perceive_users::<F>.in_set(Perceive),
        (
            feed_affective_memories::<F>,
            learn_sample_queues::<F>,
            read_affective_memories::<F>,
        )
            .chain()
            .in_set(Remember),
        gather_mood_inputs::<F>.in_set(Appraise),
        (
            feed_moods::<F>,
            learn_sample_queues::<F>,
            sync_neuron_entities::<F>,
            read_moods::<F>,
        )
            .chain()
            .in_set(Feel),
        advance_clocks::<F>.in_set(Advance),
        answer_offers::<F>.in_set(Answer),
        update_offers::<F>.in_set(Offer),
        end_negotiations::<F>.in_set(Leave),
        crate::nico::express_sessions.in_set(Express),
    ));
    schedule
}

/// Adds the session schedule for precision `F` (and the GWR step schedule
/// of batch training) to `world`, with the [`Fault`] messages its systems
/// write and the chunk count.
///
/// [`Fault`]: affcore_components::fault::Fault
pub fn install_session_schedules<F: Real>(world: &mut World) {
    world.init_resource::<Messages<affcore_components::fault::Fault>>();
    world.init_resource::<affcore_components::session::ChunkCount>();
    world.add_schedule(gwr_step_schedule::<F>());
    world.add_schedule(session_schedule::<F>());
}

/// The schedule that turns sessions into NICO commands on its own (when
/// sessions begin, before their first chunk); after each chunk the
/// session schedule's Express phase does it.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct NicoSchedule;

/// The NICO output system.
pub fn nico_schedule() -> Schedule {
    let mut schedule = strict_schedule(NicoSchedule);
    schedule.add_systems(crate::nico::express_sessions);
    schedule
}
