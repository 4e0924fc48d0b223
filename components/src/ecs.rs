//! The GWR as ECS data: a network is an entity, and so is each of its
//! neurons.
//!
//! The network entity owns the contiguous storage (a [`Network`]) that the
//! BMU search streams; it is the one writer of every neuron value. A neuron
//! entity carries [`NeuronOf`] (a bevy relationship to its network, whose
//! target [`Neurons`] lists them) and its [`NeuronSlot`], the index of its
//! rows in the storage, so neurons can be queried and recorded. The step's
//! transient state lives in [`GwrStep`], one per network, so that the phases
//! can run as separate systems.

use std::sync::Arc;

use bevy_ecs::prelude::*;

use crate::gwr::{
    EpochOrder, EpochStats, GwrError, GwrParams, Network, Samples, StepKind, Winners,
};
use crate::real::Real;

/// Links a neuron entity to its network entity.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
#[relationship(relationship_target = Neurons)]
pub struct NeuronOf(pub Entity);

/// The neuron entities of a network (kept by bevy from [`NeuronOf`]);
/// despawning the network despawns them.
#[derive(Component, Debug, Default)]
#[relationship_target(relationship = NeuronOf, linked_spawn)]
pub struct Neurons(Vec<Entity>);

impl Neurons {
    /// The neuron entities.
    pub fn entities(&self) -> &[Entity] {
        &self.0
    }
}

/// A neuron's index into its network's storage. Kept current by the system
/// that compacts the storage when neurons are removed.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct NeuronSlot(pub u32);

/// A network's human-readable name (the scenario's key for it).
#[derive(Component, Clone, Debug, PartialEq, Eq)]
pub struct NetworkName(pub String);

/// A GWR or Gamma-GWR network: its parameters and, once seeded by two
/// samples, its storage.
#[derive(Component, Debug)]
pub struct GwrNetwork<F: Real> {
    params: GwrParams,
    dim: usize,
    label_dim: usize,
    seed: Option<Vec<F>>,
    network: Option<Network<F>>,
    /// The neuron entity of each storage slot; `Entity::PLACEHOLDER` until
    /// a system spawns it.
    pub entities: Vec<Entity>,
    /// Some slot still has no entity (set by whatever adds neurons, cleared
    /// by the system that spawns them).
    pub needs_spawn: bool,
    /// Entities of removed neurons, not yet despawned.
    pub despawn: Vec<Entity>,
    /// Lowest slot whose neuron was renumbered by a removal and whose entity
    /// does not know it yet.
    pub renumbered_from: Option<u32>,
    /// Scratch space for the global context of online steps.
    context: Vec<F>,
}

impl<F: Real> GwrNetwork<F> {
    /// An empty network that seeds itself from its first two samples.
    pub fn new(params: GwrParams, dim: usize, label_dim: usize) -> Result<Self, GwrError> {
        params.validate()?;
        if dim == 0 {
            return Err(GwrError::ZeroDimension);
        }
        Ok(GwrNetwork {
            params,
            dim,
            label_dim,
            seed: None,
            network: None,
            entities: Vec::new(),
            needs_spawn: false,
            despawn: Vec::new(),
            renumbered_from: None,
            context: Vec::new(),
        })
    }

    /// Wraps an already seeded or trained network.
    pub fn from_network(network: Network<F>) -> Self {
        GwrNetwork {
            params: *network.params(),
            dim: network.dim(),
            label_dim: network.label_dim(),
            seed: None,
            entities: vec![Entity::PLACEHOLDER; network.len()],
            needs_spawn: true,
            despawn: Vec::new(),
            renumbered_from: None,
            context: Vec::new(),
            network: Some(network),
        }
    }

    /// The parameters.
    pub fn params(&self) -> &GwrParams {
        &self.params
    }
    /// Input dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// Label length.
    pub fn label_dim(&self) -> usize {
        self.label_dim
    }
    /// The storage, once seeded.
    pub fn network(&self) -> Option<&Network<F>> {
        self.network.as_ref()
    }
    /// The storage, once seeded, for writing. Structural changes made through
    /// this bypass the entity bookkeeping; use the systems for those.
    pub fn network_mut(&mut self) -> Option<&mut Network<F>> {
        self.network.as_mut()
    }
    /// Takes the storage out (for saving), leaving the network unseeded.
    pub fn into_network(self) -> Option<Network<F>> {
        self.network
    }

    /// Learns every sample of `queue`, oldest first, one [`Network::step`]
    /// each (the first two seed an unseeded network, as
    /// [`crate::gwr::OnlineNetwork`] does), keeping the entity list in step
    /// with the storage: a slot for every inserted neuron, the entities of
    /// removed ones queued for despawning. Returns the steps taken; at a
    /// sample the network refuses, stops with the sample's index in the
    /// queue and the reason, and drops the rest of the queue (the map keeps
    /// every step before it).
    pub fn learn_queue(&mut self, queue: &mut SampleQueue<F>) -> Result<usize, (usize, GwrError)> {
        let mut steps = 0;
        let learned = (0..queue.len()).try_for_each(|index| {
            steps += self.learn(queue.get(index)).map_err(|e| (index, e))?;
            Ok(())
        });
        queue.clear();
        learned?;
        Ok(steps)
    }

    /// Learns one sample; returns the steps taken: none for an unseeded
    /// network's first sample (kept as a seed), two for its second (the
    /// network is seeded with both and steps on each in turn), one after.
    fn learn(&mut self, x: &[F]) -> Result<usize, GwrError> {
        if self.network.is_some() {
            self.step(x)?;
            return Ok(1);
        }
        match self.seed.take() {
            None => {
                crate::gwr::network::check_sample(x, self.dim)?;
                self.seed = Some(x.to_vec());
                Ok(0)
            }
            Some(first) => {
                let net = Network::from_seeds(self.params, self.label_dim, &first, x)?;
                self.entities = vec![Entity::PLACEHOLDER; 2];
                self.needs_spawn = true;
                self.network = Some(net);
                self.step(&first)?;
                self.step(x)?;
                Ok(2)
            }
        }
    }

    /// One step of the seeded network on `x`, with its entity bookkeeping.
    fn step(&mut self, x: &[F]) -> Result<(), GwrError> {
        let Some(net) = self.network.as_mut() else {
            return Ok(());
        };
        let report = net.step(x, &mut self.context)?;
        if report.inserted.is_some() {
            self.entities.push(Entity::PLACEHOLDER);
            self.needs_spawn = true;
        }
        self.forget_removed(&report.removed);
        Ok(())
    }

    /// Compacts the entity list like the storage after the neurons of slots
    /// `removed` (ascending) were removed, and queues their entities for
    /// despawning.
    pub fn forget_removed(&mut self, removed: &[u32]) {
        let Some(&first) = removed.first() else {
            return;
        };
        self.despawn.extend(
            removed
                .iter()
                .map(|&i| self.entities[i as usize])
                .filter(|&e| e != Entity::PLACEHOLDER),
        );
        crate::gwr::edges::remove_rows(&mut self.entities, 1, removed);
        self.renumbered_from = Some(self.renumbered_from.map_or(first, |r| r.min(first)));
    }

    /// Whether the neuron entities lag behind the storage (neurons without
    /// an entity, removed neurons' entities, renumbered slots).
    pub fn entities_stale(&self) -> bool {
        self.needs_spawn || !self.despawn.is_empty() || self.renumbered_from.is_some()
    }
}

/// Samples waiting to be learned online, one per step, oldest first. Their
/// values lie back to back in one buffer that the queue keeps between
/// chunks, so queuing a sample allocates nothing once the buffer has grown
/// (a mood queues about 70 samples a chunk).
#[derive(Component, Debug)]
pub struct SampleQueue<F> {
    values: Vec<F>,
    ends: Vec<usize>,
}

impl<F> Default for SampleQueue<F> {
    fn default() -> Self {
        SampleQueue {
            values: Vec::new(),
            ends: Vec::new(),
        }
    }
}

impl<F: Copy> SampleQueue<F> {
    /// Queues a copy of `x` (of any length: the network checks it when it
    /// learns it).
    pub fn push(&mut self, x: &[F]) {
        self.values.extend_from_slice(x);
        self.ends.push(self.values.len());
    }
    /// Number of samples waiting.
    pub fn len(&self) -> usize {
        self.ends.len()
    }
    /// Whether no sample is waiting.
    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }
    /// The `i`-th waiting sample, oldest first.
    pub fn get(&self, i: usize) -> &[F] {
        let start = if i == 0 { 0 } else { self.ends[i - 1] };
        &self.values[start..self.ends[i]]
    }
    /// Drops every waiting sample (the buffer stays).
    pub fn clear(&mut self) {
        self.values.clear();
        self.ends.clear();
    }
}

/// Batch training on a data set for a number of epochs.
#[derive(Component, Debug)]
pub struct TrainingStream<F> {
    /// The data set (shared between networks that train on the same data).
    pub data: Arc<Samples<F>>,
    /// Epochs to run.
    pub epochs: usize,
    /// The visiting order.
    pub order: EpochOrder,
    /// Epochs finished so far.
    pub epoch: usize,
    /// Position within the current epoch.
    pub cursor: usize,
    /// Sum of BMU distances so far in this epoch.
    pub epoch_distance: f64,
    /// One entry per finished epoch.
    pub history: Vec<EpochStats>,
}

impl<F> TrainingStream<F> {
    /// A stream that starts its first epoch (the order is drawn now).
    pub fn new(data: Arc<Samples<F>>, epochs: usize, mut order: EpochOrder) -> Self {
        order.next_epoch();
        TrainingStream {
            data,
            epochs,
            order,
            epoch: 0,
            cursor: 0,
            epoch_distance: 0.0,
            history: Vec::new(),
        }
    }
    /// All epochs are done.
    pub fn is_finished(&self) -> bool {
        self.epoch >= self.epochs
    }
}

/// The transient state of one network's current step, passed between phases.
#[derive(Component, Debug)]
pub struct GwrStep<F> {
    /// The sample this step learns (valid while `active`).
    pub input: Vec<F>,
    /// Whether the network steps in this tick.
    pub active: bool,
    /// The global context G.
    pub context: Vec<F>,
    /// The search result.
    pub winners: Option<Winners<F>>,
    /// Insert or update.
    pub outcome: StepKind,
    /// Slot of the neuron inserted in this step.
    pub inserted: Option<u32>,
    /// Edges pruned in this step.
    pub pruned: usize,
}

impl<F> Default for GwrStep<F> {
    fn default() -> Self {
        GwrStep {
            input: Vec::new(),
            active: false,
            context: Vec::new(),
            winners: None,
            outcome: StepKind::Update,
            inserted: None,
            pruned: 0,
        }
    }
}

impl<F> GwrStep<F> {
    /// Clears the per-step results at the start of a tick.
    pub fn reset(&mut self) {
        self.active = false;
        self.winners = None;
        self.outcome = StepKind::Update;
        self.inserted = None;
        self.pruned = 0;
    }
}
