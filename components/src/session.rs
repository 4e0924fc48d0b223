//! Users, robots and sessions as ECS data.
//!
//! - A **user** entity carries its perception source ([`Stimulus`]), what
//!   was perceived of it this chunk ([`Perception`]) and its
//!   [`AffectiveMemory`], whose Gamma-GWR is a network entity of its own
//!   ([`MemoryOf`] points back to the user). The memory belongs to the user,
//!   so it outlives any one session.
//! - A **robot** entity carries its personality ([`Cores`]), the chunk's
//!   mood inputs ([`MoodFusion`]) and its [`RobotMood`], whose Gamma-GWR is
//!   a network entity ([`MoodOf`] points back to the robot), and the session
//!   it is in ([`Engaged`]).
//! - A **session** entity is one interaction: a robot and a user
//!   ([`Session`]) and the time since it began ([`InteractionClock`]).
//!
//! Memory and mood networks learn through the GWR systems like any other
//! network (their neurons are entities); the systems of the affect chunk
//! only move data between these components.

use std::sync::Arc;

use bevy_ecs::prelude::*;

use crate::affect::PerceptBuffers;
use crate::affective_core::{AffectiveCores, CoreCondition};
use crate::memory::MemoryReadout;
use crate::mood::{MoodInputs, MoodOrder};
use crate::perception::{Chunk, Percept, PerceptionModel, PerceptionSource};
use affcore_gwr::Real;

/// The Perception-GWR and readout that every user is perceived through, and
/// the number of winners per chunk.
#[derive(Resource, Clone, Debug)]
pub struct Perceiver<F: Real> {
    /// The labelled Perception-GWR and its readout.
    pub model: Arc<PerceptionModel<F>>,
    /// Winners per chunk (the paper's 2).
    pub winners: usize,
}

/// Where a user's 500 ms chunks come from.
#[derive(Component)]
pub struct Stimulus(pub Box<dyn PerceptionSource>);

/// What was perceived of a user in the current chunk.
#[derive(Component, Debug)]
pub struct Perception<F> {
    /// What the source delivered.
    pub chunk: Chunk,
    /// The Perception-GWR's winners (empty unless `chunk` is a feature).
    pub percept: Percept<F>,
    /// Scratch space.
    pub buffers: PerceptBuffers<F>,
}

impl<F> Perception<F> {
    /// The user has left: nothing more is perceived of them.
    pub fn end(&mut self) {
        self.chunk = Chunk::Ended;
        self.percept.clear();
    }
}

impl<F> Default for Perception<F> {
    fn default() -> Self {
        Perception {
            chunk: Chunk::Ended,
            percept: Percept {
                prototypes: Vec::new(),
                affect: Vec::new(),
            },
            buffers: PerceptBuffers::default(),
        }
    }
}

/// A user's affective memory: its network entity and its read-out (each
/// user keeps its neurons' readouts, a [`MemoryReadout`], with it).
#[derive(Component, Clone, Copy, Debug)]
#[require(MemoryReadout)]
pub struct AffectiveMemory {
    /// The memory's Gamma-GWR (a network entity).
    pub network: Entity,
    /// Mean arousal-valence of the memory, once it has neurons.
    pub affect: Option<[f64; 2]>,
}

/// Marks a network entity as the affective memory of a user.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryOf(pub Entity);

/// A robot's personality: its affective cores.
#[derive(Component, Clone, Debug)]
pub struct Cores<F: Real> {
    /// Which traits these are.
    pub condition: CoreCondition,
    /// The cores themselves.
    pub cores: AffectiveCores<F>,
}

/// A robot's mood inputs for the current chunk, and how it learns them.
#[derive(Component, Clone, Debug)]
pub struct MoodFusion {
    /// This chunk's inputs.
    pub inputs: MoodInputs,
    /// Their order within a pass.
    pub order: MoodOrder,
    /// Passes per chunk.
    pub epochs: usize,
    /// What the time-perception core's clock counts.
    pub clock: crate::affect::CoreClock,
}

/// A robot's mood: its network entity and its read-out.
#[derive(Component, Clone, Copy, Debug)]
pub struct RobotMood {
    /// The mood's Gamma-GWR (a network entity).
    pub network: Entity,
    /// Mean arousal-valence over the mood neurons, once it has neurons.
    pub affect: Option<[f64; 2]>,
}

/// Marks a network entity as the mood of a robot.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct MoodOf(pub Entity);

/// The session a robot is in, if any.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Engaged(pub Option<Entity>);

/// One interaction between a robot and a user.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct Session {
    /// The robot.
    pub robot: Entity,
    /// The user.
    pub user: Entity,
}

/// Marks a session whose user leaves when its negotiation ends (a crowd's
/// participant; a study's participant stays for a second negotiation):
/// the user is no longer perceived and its memory stops learning.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Departs;

/// Chunks the session schedule has run in this World (the chunk that
/// faults name).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ChunkCount(pub usize);

/// A session's name in recordings and command sinks (`p03-baseline`).
#[derive(Component, Clone, Debug, PartialEq, Eq)]
pub struct SessionName(pub String);

/// Chunks since the session began (the time-perception clock).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct InteractionClock(pub usize);

/// Where a negotiation stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// An offer is out; the participant answers it this chunk.
    Proposing,
    /// The offer was rejected; the robot watches the participant's affect
    /// for this many more chunks before it updates its offer.
    Watching(usize),
    /// Accepted or aborted.
    Done,
}

/// A session's Ultimatum Game.
#[derive(Component, Clone, Debug)]
pub struct Negotiation {
    /// The current offer.
    pub offer: crate::negotiation::Split,
    /// Offers made so far.
    pub rounds: usize,
    /// Consecutive rejections.
    pub rejections: usize,
    /// Where it stands.
    pub phase: Phase,
    /// How it ended.
    pub outcome: Option<crate::negotiation::Outcome>,
    /// Chunks the robot watches after a rejection.
    pub watch: usize,
    /// The policy's last decision until its transition is complete: state,
    /// action, the offer it replaced, the mood before. It is learned when
    /// the answer ends the negotiation, or else at the next update, whose
    /// state (the mood after watching the reaction) is its next state.
    pub pending: Option<PendingUpdate>,
}

/// An offer update whose transition is not complete yet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PendingUpdate {
    /// The state the policy acted on.
    pub state: [f32; 4],
    /// Its action in [-1, 1].
    pub action: f32,
    /// The offer the update replaced.
    pub previous: crate::negotiation::Split,
    /// The robot's mood when it acted.
    pub mood: [f64; 2],
}

/// One offer made in a session (an entity of its own).
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct OfferMade {
    /// The session.
    pub session: Entity,
    /// 1 for the first offer.
    pub round: usize,
    /// The split offered.
    pub split: crate::negotiation::Split,
    /// The session's clock when it was made (chunks).
    pub chunk: usize,
    /// Whether the participant accepted it, once answered.
    pub accepted: Option<bool>,
    /// The robot's mood (arousal, valence) in the state its policy chose
    /// this offer in (none for the first offer, which no policy chose).
    pub mood: Option<[f64; 2]>,
}

/// How a simulated participant answers offers and reacts to them (a user's
/// component; defined with the participants, which need no ECS).
pub use crate::respondents::Respondent;
