//! Mood formation: a Gamma-GWR (K = 10; h_T 0.5, a_T 0.9, max age 5) that
//! learns, per 500 ms chunk, up to ten arousal-valence inputs: the two
//! Perception-GWR winners, the affective memory's mean, five
//! social-conditioning BMUs and two time-perception BMUs. Inputs arrive
//! asynchronously: whichever are missing this chunk (no percept, no memory
//! yet, no core of that kind) are skipped, and the mood still learns the
//! rest. The mood is the mean arousal-valence over all mood neurons.
//!
//! # Epochs and order
//! The paper trains the mood "for 10 epochs taking as input, for every 500
//! milliseconds", the ten vectors; here each chunk's inputs are learned in
//! [`MOOD_EPOCHS`] passes as they arrive, so that the mood can be read after
//! every chunk of a live interaction.
//!
//! The paper does not give the order of the ten inputs within a pass. A
//! Gamma-GWR is order-sensitive twice over: each input's context is the BMU
//! of the input before it, and the last inputs of a pass adapt the map last.
//! [`MoodOrder::PAPER`] keeps the order in which the paper lists them and in
//! which they arise (perception, then the memory built from it, then the
//! robot's social conditioning, then its own time perception): the user's
//! expression comes first and the robot's disposition has the last word in
//! every pass, which is what lets the mood be the robot's appraisal rather
//! than a copy of the percept. Any other order can be configured; the tests
//! show the effect of reversing it.

use serde::{Deserialize, Serialize};

use affcore_gwr::Network;
use affcore_gwr::Real;

/// Passes over each chunk's inputs (the paper's 10 epochs).
pub const MOOD_EPOCHS: usize = 10;

/// One kind of mood input.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MoodInput {
    /// The Perception-GWR winners' arousal-valence (2).
    Perception,
    /// The affective memory's mean arousal-valence (1).
    Memory,
    /// The social-conditioning core's BMUs (5).
    SocialConditioning,
    /// The time-perception core's BMUs (2).
    TimePerception,
}

/// The order in which a chunk's inputs are learned within one pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MoodOrder(pub [MoodInput; 4]);

impl MoodOrder {
    /// Perception, memory, social conditioning, time perception.
    pub const PAPER: MoodOrder = MoodOrder([
        MoodInput::Perception,
        MoodInput::Memory,
        MoodInput::SocialConditioning,
        MoodInput::TimePerception,
    ]);

    /// The same four in the opposite order.
    pub fn reversed(self) -> MoodOrder {
        let [a, b, c, d] = self.0;
        MoodOrder([d, c, b, a])
    }

    /// Whether each input kind appears exactly once.
    pub fn is_permutation(&self) -> bool {
        let all = [
            MoodInput::Perception,
            MoodInput::Memory,
            MoodInput::SocialConditioning,
            MoodInput::TimePerception,
        ];
        all.iter()
            .all(|k| self.0.iter().filter(|o| *o == k).count() == 1)
    }
}

impl Default for MoodOrder {
    fn default() -> Self {
        MoodOrder::PAPER
    }
}

/// A chunk's mood inputs, by kind; an empty kind is missing this chunk.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MoodInputs {
    /// The Perception-GWR winners' arousal-valence.
    pub perception: Vec<[f64; 2]>,
    /// The affective memory's mean, once the memory exists.
    pub memory: Option<[f64; 2]>,
    /// The social-conditioning core's BMUs.
    pub social_conditioning: Vec<[f64; 2]>,
    /// The time-perception core's BMUs.
    pub time_perception: Vec<[f64; 2]>,
}

impl MoodInputs {
    /// Empties every kind.
    pub fn clear(&mut self) {
        self.perception.clear();
        self.memory = None;
        self.social_conditioning.clear();
        self.time_perception.clear();
    }

    /// The inputs of one kind.
    pub fn of(&self, kind: MoodInput) -> &[[f64; 2]] {
        match kind {
            MoodInput::Perception => &self.perception,
            MoodInput::Memory => self.memory.as_slice(),
            MoodInput::SocialConditioning => &self.social_conditioning,
            MoodInput::TimePerception => &self.time_perception,
        }
    }

    /// The present inputs in `order`.
    pub fn ordered(&self, order: MoodOrder) -> impl Iterator<Item = [f64; 2]> + '_ {
        order
            .0
            .into_iter()
            .flat_map(move |kind| self.of(kind).iter().copied())
    }

    /// Number of present inputs.
    pub fn len(&self) -> usize {
        self.perception.len()
            + usize::from(self.memory.is_some())
            + self.social_conditioning.len()
            + self.time_perception.len()
    }

    /// Whether no input is present.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The mood: mean arousal-valence (weight row 0) over all mood neurons.
pub fn mood_affect<F: Real>(mood: &Network<F>) -> [f64; 2] {
    let n = mood.len() as f64;
    let sum = (0..mood.len() as u32).fold([0.0, 0.0], |s, i| {
        let w = mood.weight(i);
        [s[0] + w[0].to_f64(), s[1] + w[1].to_f64()]
    });
    [sum[0] / n, sum[1] / n]
}
