//! What goes wrong inside a session chunk, as bevy messages.
//!
//! A system that meets bad data (a perception source with a non-finite
//! feature, a network that refuses a sample, a core that refuses its query,
//! a policy whose action is not a number) writes a [`Fault`] and carries on
//! with the other sessions; nothing is stored in a field that a later chunk
//! clears. The runner drains the faults after every chunk and stops the run
//! naming the session, the network and the chunk, or, where the scenario
//! asks, ends that session and reports it.

use bevy_ecs::prelude::*;

use affcore_gwr::GwrError;

/// One thing that went wrong in a chunk.
#[derive(Message, Clone, Debug, PartialEq)]
pub struct Fault {
    /// Where it happened.
    pub at: FaultSite,
    /// What happened.
    pub error: FaultError,
}

/// The entity a fault happened at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultSite {
    /// A user's perception.
    User(Entity),
    /// A network (an affective memory or a mood).
    Network(Entity),
    /// A robot (its cores).
    Robot(Entity),
    /// A session (its negotiation).
    Session(Entity),
}

/// What went wrong.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FaultError {
    /// A perception source delivered a feature that cannot be perceived
    /// (a value that is not a finite number).
    #[error("the perception source's feature was refused: {0}")]
    Feature(GwrError),
    /// A network refused the `sample`-th sample queued this chunk.
    #[error("sample {sample} of the chunk was refused: {error}")]
    Sample {
        /// The sample's position in the chunk's queue.
        sample: usize,
        /// Why.
        error: GwrError,
    },
    /// A network in batch training refused row `row` of its data set.
    #[error("row {row} of its data set was refused: {error}")]
    Row {
        /// The row's index in the data set.
        row: usize,
        /// Why.
        error: GwrError,
    },
    /// An affective core refused its query.
    #[error("an affective core refused its query: {0}")]
    Core(GwrError),
    /// The policy's action is not a finite number.
    #[error("the policy's action is {0}, not a finite number")]
    Policy(f32),
}

impl FaultSite {
    /// The entity.
    pub fn entity(self) -> Entity {
        match self {
            FaultSite::User(e)
            | FaultSite::Network(e)
            | FaultSite::Robot(e)
            | FaultSite::Session(e) => e,
        }
    }
}

/// Collects the faults of a parallel pass; [`FaultSink::write`] hands them
/// on in entity order, so that the messages do not depend on how the pass
/// was spread over threads. Faults are rare: a pass without one never
/// takes the lock.
#[derive(Debug, Default)]
pub struct FaultSink(std::sync::Mutex<Vec<Fault>>);

impl FaultSink {
    /// Records a fault.
    pub fn push(&self, at: FaultSite, error: FaultError) {
        self.0
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(Fault { at, error });
    }

    /// Writes the faults, in entity order.
    pub fn write(self, writer: &mut MessageWriter<Fault>) {
        let mut faults = self.0.into_inner().unwrap_or_else(|e| e.into_inner());
        faults.sort_by_key(|f| f.at.entity());
        for fault in faults {
            writer.write(fault);
        }
    }
}
