//! One user's chunk through the whole affective pipeline, without a World:
//! perception (a source's fused feature, the Perception-GWR's winners), the
//! user's affective memory, the session's affective cores, and the mood.
//!
//! The ECS systems run the same functions ([`perceive_chunk`],
//! [`AffectiveCores::gather`], [`MemoryReadout::affect`], [`mood_affect`]) on users and
//! sessions as entities, with the memory and mood networks learning through
//! the GWR systems; this type is the reference they are tested against and
//! what the per-chunk benchmark measures.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::affective_core::AffectiveCores;
use crate::memory::MemoryReadout;
use crate::mood::{MOOD_EPOCHS, MoodInputs, MoodOrder, mood_affect};
use crate::perception::{
    Chunk, FEATURE_DIM, Percept, PerceptionModel, PerceptionSource, WinnerIndex,
};
use affcore_gwr::Real;
use affcore_gwr::{GwrError, GwrParams, OnlineNetwork, PaperModel};

/// How the pipeline turns chunks into mood.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct AffectConfig {
    /// Perception-GWR winners per chunk (the paper's 2).
    #[serde(default = "default_winners")]
    pub winners: usize,
    /// Passes over each chunk's mood inputs (the paper's 10 epochs).
    #[serde(default = "default_epochs")]
    pub mood_epochs: usize,
    /// The order of the mood inputs within a pass.
    #[serde(default)]
    pub order: MoodOrder,
    /// What the time-perception core's clock counts.
    #[serde(default)]
    pub clock: CoreClock,
}

/// What the time-perception core's clock counts: the t of the decay
/// y = exp(-tau t) that the core is queried at. The paper's time-steps are
/// not defined; its decay is "smooth over a minimum of 90 time-steps",
/// more than a negotiation of at most 20 offers has, so chunks are the
/// default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CoreClock {
    /// Chunks (500 ms each) since the interaction began, whether or not
    /// the user is perceived.
    #[default]
    Chunks,
    /// The participant's rejections so far in this negotiation: the clock
    /// of the pre-training's decay, which models a respondent rejecting
    /// consecutive unfair offers.
    Rejections,
}

fn default_winners() -> usize {
    2
}

fn default_epochs() -> usize {
    MOOD_EPOCHS
}

impl Default for AffectConfig {
    fn default() -> Self {
        AffectConfig {
            winners: default_winners(),
            mood_epochs: default_epochs(),
            order: MoodOrder::PAPER,
            clock: CoreClock::Chunks,
        }
    }
}

/// Scratch buffers for turning a source's chunk into a percept.
#[derive(Clone, Debug)]
pub struct PerceptBuffers<F> {
    feature: Vec<f64>,
    query: Vec<F>,
}

impl<F> Default for PerceptBuffers<F> {
    fn default() -> Self {
        PerceptBuffers {
            feature: Vec::new(),
            query: Vec::new(),
        }
    }
}

impl<F> PerceptBuffers<F> {
    /// The last chunk's feature as the Perception-GWR's query (what
    /// [`read_chunk`] wrote, when it read a feature).
    pub fn query(&self) -> &[F] {
        &self.query
    }
}

/// Reads one chunk from `source` into `buffers` (the feature and its
/// query, when the chunk has one). A feature with a value that is not a
/// finite number is refused.
pub fn read_chunk<F: Real>(
    source: &mut dyn PerceptionSource,
    buffers: &mut PerceptBuffers<F>,
) -> Result<Chunk, GwrError> {
    buffers.feature.resize(FEATURE_DIM, 0.0);
    let chunk = source.next_chunk(&mut buffers.feature);
    if chunk == Chunk::Feature {
        affcore_gwr::network::check_sample(&buffers.feature, FEATURE_DIM)?;
        buffers.query.clear();
        buffers
            .query
            .extend(buffers.feature.iter().map(|&v| F::from_f64(v)));
    }
    Ok(chunk)
}

/// Reads one chunk from `source` and, if it has a feature, writes the
/// Perception-GWR's winners (`index`'s) into `percept` (left empty
/// otherwise). A feature with a value that is not a finite number is
/// refused (the percept stays empty).
pub fn perceive_chunk<F: Real>(
    source: &mut dyn PerceptionSource,
    model: &PerceptionModel<F>,
    index: &WinnerIndex,
    buffers: &mut PerceptBuffers<F>,
    percept: &mut Percept<F>,
) -> Result<Chunk, GwrError> {
    percept.clear();
    let chunk = read_chunk(source, buffers)?;
    if chunk == Chunk::Feature {
        index.perceive(model, &buffers.query, percept);
    }
    Ok(chunk)
}

/// What one chunk did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChunkOutcome {
    /// Whether the user was perceived in this chunk.
    pub perceived: bool,
    /// The memory's mean after the chunk, once the memory exists.
    pub memory: Option<[f64; 2]>,
    /// The mood after the chunk, once the mood exists.
    pub mood: Option<[f64; 2]>,
}

/// One user with one session, without a World.
#[derive(Clone, Debug)]
pub struct AffectPipeline<F: Real> {
    model: Arc<PerceptionModel<F>>,
    config: AffectConfig,
    memory_params: GwrParams,
    mood_params: GwrParams,
    memory: OnlineNetwork<F>,
    memory_readout: MemoryReadout,
    cores: AffectiveCores<F>,
    clock: usize,
    rejections: usize,
    mood: OnlineNetwork<F>,
    index: WinnerIndex,
    buffers: PerceptBuffers<F>,
    percept: Percept<F>,
    inputs: MoodInputs,
    x: Vec<F>,
}

impl<F: Real> AffectPipeline<F> {
    /// A new robot (empty mood) with `cores`, meeting a new user (empty memory),
    /// memory and mood with the paper's parameters.
    pub fn new(
        model: Arc<PerceptionModel<F>>,
        cores: AffectiveCores<F>,
        config: AffectConfig,
    ) -> Result<Self, GwrError> {
        Self::with_params(
            model,
            cores,
            config,
            PaperModel::AffectiveMemory.params(),
            PaperModel::Mood.params(),
        )
    }

    /// The same with other memory and mood parameters.
    pub fn with_params(
        model: Arc<PerceptionModel<F>>,
        cores: AffectiveCores<F>,
        config: AffectConfig,
        memory: GwrParams,
        mood: GwrParams,
    ) -> Result<Self, GwrError> {
        Ok(AffectPipeline {
            index: WinnerIndex::new(&model, config.winners),
            model,
            config,
            memory_params: memory,
            mood_params: mood,
            memory: OnlineNetwork::new(memory, 0)?,
            memory_readout: MemoryReadout::default(),
            cores,
            clock: 0,
            rejections: 0,
            mood: OnlineNetwork::new(mood, 0)?,
            buffers: PerceptBuffers::default(),
            percept: Percept {
                prototypes: Vec::new(),
                affect: Vec::new(),
            },
            inputs: MoodInputs::default(),
            x: Vec::new(),
        })
    }

    /// Starts a new interaction with a new user: the memory starts empty and
    /// the cores' clock from zero; the mood carries on.
    pub fn meet(&mut self) -> Result<(), GwrError> {
        self.memory = OnlineNetwork::new(self.memory_params, 0)?;
        self.restart_clock();
        Ok(())
    }

    /// Starts a new session with the same user: the cores' clock from zero;
    /// memory and mood carry on.
    pub fn restart_clock(&mut self) {
        self.clock = 0;
        self.rejections = 0;
    }

    /// The participant rejected an offer (the clock of
    /// [`CoreClock::Rejections`]).
    pub fn rejected(&mut self) {
        self.rejections += 1;
    }

    /// Starts the mood afresh (the cores and the memory carry on).
    pub fn forget_mood(&mut self) -> Result<(), GwrError> {
        self.mood = OnlineNetwork::new(self.mood_params, 0)?;
        Ok(())
    }

    /// The mood network, once seeded.
    pub fn mood(&self) -> Option<&affcore_gwr::Network<F>> {
        self.mood.network()
    }

    /// The affective memory, once seeded.
    pub fn memory(&self) -> Option<&affcore_gwr::Network<F>> {
        self.memory.network()
    }

    /// The last chunk's mood inputs.
    pub fn inputs(&self) -> &MoodInputs {
        &self.inputs
    }

    /// Runs one chunk of `source`; `None` once the source has ended.
    pub fn chunk(
        &mut self,
        source: &mut dyn PerceptionSource,
    ) -> Result<Option<ChunkOutcome>, GwrError> {
        let chunk = perceive_chunk(
            source,
            &self.model,
            &self.index,
            &mut self.buffers,
            &mut self.percept,
        )?;
        if chunk == Chunk::Ended {
            return Ok(None);
        }
        let dim = self.model.network.dim();
        for prototype in self.percept.prototypes.chunks_exact(dim) {
            self.memory.learn(prototype)?;
        }
        let memory = self
            .memory
            .network()
            .map(|m| self.memory_readout.affect(m, &self.model));
        let t = match self.config.clock {
            CoreClock::Chunks => self.clock,
            CoreClock::Rejections => self.rejections,
        };
        self.cores
            .gather(t, &self.percept.affect, memory, &mut self.inputs)?;
        self.clock += 1;
        for _ in 0..self.config.mood_epochs {
            for av in self.inputs.ordered(self.config.order) {
                self.x.clear();
                self.x.extend(av.iter().map(|&v| F::from_f64(v)));
                self.mood.learn(&self.x)?;
            }
        }
        Ok(Some(ChunkOutcome {
            perceived: chunk == Chunk::Feature,
            memory,
            mood: self.mood.network().map(mood_affect),
        }))
    }
}
