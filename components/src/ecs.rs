//! The GWR as ECS data: a network is an entity, and so is each of its
//! neurons.
//!
//! The network entity owns the contiguous storage (a [`Network`]) that the
//! BMU search streams; it is the one writer of every neuron value. A neuron
//! entity carries [`NeuronOf`] (a bevy relationship to its network, whose
//! target [`Neurons`] lists them) and its [`NeuronSlot`], the index of its
//! rows in the storage, so neurons can be queried and recorded. A network
//! learns through [`GwrNetwork::learn_queue`] (online, a queue of samples)
//! or [`GwrNetwork::learn_stream`] (batch, a [`TrainingStream`]), each one
//! [`Network::step`] a sample, which keep the neuron entity list in step
//! with the storage.

use std::sync::Arc;

use bevy_ecs::prelude::*;

use affcore_gwr::Real;
use affcore_gwr::{Course, EpochOrder, EpochStats, GwrError, GwrParams, Network, Samples};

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
    /// [`affcore_gwr::OnlineNetwork`] does), keeping the entity list in step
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
                affcore_gwr::network::check_sample(x, self.dim)?;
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
        let GwrNetwork {
            network: Some(net),
            context,
            ..
        } = self
        else {
            return Ok(());
        };
        let report = net.step(x, context)?;
        self.follow(report.inserted, &report.removed);
        Ok(())
    }

    /// Advances `stream` by up to `budget` samples ([`Course::advance`]),
    /// keeping the entity list in step with the storage as
    /// [`GwrNetwork::learn_queue`] does. Returns the steps taken; at a
    /// sample the network refuses, stops with the sample's row and the
    /// reason (the stream stays on it). An unseeded network takes no step.
    pub fn learn_stream(
        &mut self,
        stream: &mut TrainingStream<F>,
        budget: usize,
    ) -> Result<usize, (usize, GwrError)> {
        let GwrNetwork {
            network: Some(net),
            context,
            entities,
            needs_spawn,
            despawn,
            renumbered_from,
            ..
        } = self
        else {
            return Ok(0);
        };
        let mut book = Book {
            entities,
            needs_spawn,
            despawn,
            renumbered_from,
        };
        stream
            .course
            .advance(net, &stream.data, budget, context, |inserted, removed| {
                book.follow(inserted, removed)
            })
    }

    /// The entity list after a step that inserted `inserted` and removed
    /// `removed`.
    fn follow(&mut self, inserted: Option<u32>, removed: &[u32]) {
        Book {
            entities: &mut self.entities,
            needs_spawn: &mut self.needs_spawn,
            despawn: &mut self.despawn,
            renumbered_from: &mut self.renumbered_from,
        }
        .follow(inserted, removed);
    }

    /// Whether the neuron entities lag behind the storage (neurons without
    /// an entity, removed neurons' entities, renumbered slots).
    pub fn entities_stale(&self) -> bool {
        self.needs_spawn || !self.despawn.is_empty() || self.renumbered_from.is_some()
    }
}

/// The entity bookkeeping of a [`GwrNetwork`], borrowed apart from its
/// storage so that a step can report to it.
struct Book<'a> {
    entities: &'a mut Vec<Entity>,
    needs_spawn: &'a mut bool,
    despawn: &'a mut Vec<Entity>,
    renumbered_from: &'a mut Option<u32>,
}

impl Book<'_> {
    /// A slot for an inserted neuron; for removed ones (slots ascending) the
    /// list compacted like the storage and their entities queued for
    /// despawning.
    fn follow(&mut self, inserted: Option<u32>, removed: &[u32]) {
        if inserted.is_some() {
            self.entities.push(Entity::PLACEHOLDER);
            *self.needs_spawn = true;
        }
        let Some(&first) = removed.first() else {
            return;
        };
        self.despawn.extend(
            removed
                .iter()
                .map(|&i| self.entities[i as usize])
                .filter(|&e| e != Entity::PLACEHOLDER),
        );
        affcore_gwr::edges::remove_rows(self.entities, 1, removed);
        *self.renumbered_from = Some(self.renumbered_from.map_or(first, |r| r.min(first)));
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
    /// Bytes of heap the queue's buffers hold.
    pub fn heap_bytes(&self) -> usize {
        self.values.capacity() * std::mem::size_of::<F>()
            + self.ends.capacity() * std::mem::size_of::<usize>()
    }
}

/// Batch training on a data set for a number of epochs: the data and the
/// [`Course`] through it.
#[derive(Component, Debug)]
pub struct TrainingStream<F> {
    /// The data set (shared between networks that train on the same data).
    pub data: Arc<Samples<F>>,
    /// Where the training stands.
    pub course: Course,
}

impl<F: Real> TrainingStream<F> {
    /// A stream that starts its first epoch (the order is drawn now).
    pub fn new(data: Arc<Samples<F>>, epochs: usize, order: EpochOrder) -> Self {
        TrainingStream {
            data,
            course: Course::new(epochs, order),
        }
    }
    /// All epochs are done.
    pub fn is_finished(&self) -> bool {
        self.course.is_finished()
    }
    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.course.steps(self.data.len())
    }
    /// One entry per finished epoch.
    pub fn history(&self) -> &[EpochStats] {
        &self.course.history
    }
}
