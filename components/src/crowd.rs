//! A crowd session: one simulated participant and one robot negotiating,
//! with all of its state in one component so that thousands of sessions
//! step side by side, one parallel task per session and chunk.
//!
//! The participant's perception source, answers and affective memory, and
//! the robot's cores, mood and negotiation live together (the World-free
//! [`AffectPipeline`], held to the ECS pipeline bit for bit by the tests):
//! a session's chunk touches only its own data, so the sessions of a chunk
//! are independent and their results do not depend on how they are spread
//! over threads. The sessions and every offer are entities; the neurons of
//! a crowd session's memory and mood are contiguous storage inside it,
//! because per-neuron entities cost a schedule run per learning step, which
//! thousands of sessions cannot afford.
//!
//! A chunk of a session is what a chunk of the study is: the affect chunk
//! (perception, memory, cores, mood), then the negotiation's answer and
//! update, in that order.

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use crate::Real;
use crate::affect::AffectPipeline;
use crate::gwr::GwrError;
use crate::negotiation::{MAX_REJECTIONS, Outcome, PlainActor, Split, policy_state};
use crate::perception::{PerceptionSource, SyntheticSource};
use crate::respondents::{Participant, Style};

/// What happened to a session's offers in a chunk, in order (the offer
/// entities are updated and spawned from these after the parallel step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OfferEvent {
    /// The offer that was out was answered.
    Answered(bool),
    /// A new offer is out.
    Made {
        /// 1 for the first offer.
        round: usize,
        /// The split.
        split: Split,
        /// The session's chunk.
        chunk: usize,
    },
}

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
    /// How it ended (none: still running when the run stopped).
    pub outcome: Option<Outcome>,
    /// Rejections.
    pub rejections: usize,
    /// The participant's points of every offer.
    pub offers: Vec<f64>,
    /// The robot's mood at the end.
    pub mood: Option<[f64; 2]>,
    /// Chunks the session ran.
    pub chunks: usize,
}

/// Where a crowd session stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CrowdPhase {
    /// The introduction round, this many chunks left.
    Introduction(usize),
    /// An offer is out; it is answered after this chunk's affect.
    Proposing,
    /// Watching the participant explain a rejection, this many chunks left.
    Watching(usize),
    /// Accepted or aborted.
    Done,
}

/// One crowd session.
#[derive(Component)]
pub struct CrowdSession<F: Real> {
    /// Perception, memory, cores and mood.
    pub pipeline: AffectPipeline<F>,
    /// The participant's face and voice.
    pub source: SyntheticSource,
    /// How the participant answers and reacts.
    pub participant: Participant,
    /// The current offer.
    pub offer: Split,
    /// Where it stands.
    pub phase: CrowdPhase,
    /// Chunks the robot watches after a rejection.
    pub watch: usize,
    /// The results so far.
    pub record: CrowdRecord,
    /// This chunk's offer events.
    pub events: Vec<OfferEvent>,
    /// The offer entity that is out.
    pub last_offer: Option<Entity>,
    /// A core refused its query (the run stops on it).
    pub error: Option<GwrError>,
}

impl<F: Real> CrowdSession<F> {
    /// A session that starts with an introduction of `introduction` chunks
    /// (the participant's `intro` trajectory queued in `source`) and then
    /// offers `first` to the participant.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        pipeline: AffectPipeline<F>,
        source: SyntheticSource,
        participant: Participant,
        introduction: usize,
        first: Split,
        watch: usize,
        record: CrowdRecord,
    ) -> Self {
        let mut session = CrowdSession {
            pipeline,
            source,
            participant,
            offer: first,
            phase: CrowdPhase::Introduction(introduction),
            watch: watch.max(1),
            record,
            events: Vec::new(),
            last_offer: None,
            error: None,
        };
        if introduction == 0 {
            session.begin_negotiation();
        }
        session
    }

    fn begin_negotiation(&mut self) {
        self.pipeline.restart_clock();
        self.phase = CrowdPhase::Proposing;
        self.record.offers.push(points(self.offer));
        self.events.push(OfferEvent::Made {
            round: 1,
            split: self.offer,
            chunk: 0,
        });
    }

    /// Whether the session is over.
    pub fn is_done(&self) -> bool {
        self.phase == CrowdPhase::Done || self.error.is_some()
    }

    /// One chunk: the affect chunk, then the participant answers the offer
    /// that is out or the robot, having watched, updates it with `actor`.
    pub fn step(&mut self, actor: &PlainActor) {
        if self.is_done() {
            return;
        }
        self.record.chunks += 1;
        if let Err(e) = self.pipeline.chunk(&mut self.source) {
            self.error = Some(e);
            return;
        }
        let mood = self.pipeline.mood().map(crate::mood::mood_affect);
        match self.phase {
            CrowdPhase::Introduction(left) => {
                if left <= 1 {
                    self.begin_negotiation();
                } else {
                    self.phase = CrowdPhase::Introduction(left - 1);
                }
                return;
            }
            CrowdPhase::Proposing => {
                let accepted = self.participant.answer(self.offer.participant);
                self.events.push(OfferEvent::Answered(accepted));
                if accepted {
                    self.finish(Outcome::Accepted, mood);
                    return;
                }
                self.record.rejections += 1;
                self.pipeline.rejected();
                if self.record.rejections >= MAX_REJECTIONS {
                    self.finish(Outcome::Aborted, mood);
                    return;
                }
                let reaction = self.participant.react(self.offer.participant, self.watch);
                self.source.express(&reaction);
                self.phase = CrowdPhase::Watching(self.watch);
            }
            CrowdPhase::Watching(_) | CrowdPhase::Done => {}
        }
        // The update, in the same chunk as the answer (as the negotiation
        // systems order them).
        if let CrowdPhase::Watching(left) = self.phase {
            if left > 1 {
                self.phase = CrowdPhase::Watching(left - 1);
                return;
            }
            let state = policy_state(mood.unwrap_or([0.0, 0.0]), self.offer);
            let action = actor.act(state).clamp(-1.0, 1.0);
            self.offer =
                Split::offering(self.offer.participant + actor.max_step * f64::from(action));
            self.record.offers.push(points(self.offer));
            self.events.push(OfferEvent::Made {
                round: self.record.offers.len(),
                split: self.offer,
                chunk: self.record.chunks,
            });
            self.phase = CrowdPhase::Proposing;
        }
    }

    fn finish(&mut self, outcome: Outcome, mood: Option<[f64; 2]>) {
        self.record.outcome = Some(outcome);
        self.record.mood = mood;
        self.phase = CrowdPhase::Done;
    }

    /// The source's queued chunks (for tests).
    pub fn pending(&self) -> usize {
        self.source.pending()
    }
}

/// The participant's points of an offer.
fn points(split: Split) -> f64 {
    100.0 * split.participant
}
