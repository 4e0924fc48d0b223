//! GWR learning as systems: every network drains its input (a training
//! stream's budget of samples, or an online queue) through the one step
//! function, [`affcore_gwr::Network::step`], in parallel across
//! networks when there are enough of them to pay for the task pool; then
//! the neuron entities follow the storage. Fusing the phases of a step and
//! the steps of a tick keeps one network in cache while it learns; a pass
//! per phase over every network would stream them all from memory once per
//! phase and sample.

use affcore_components::ecs::{GwrNetwork, NeuronOf, NeuronSlot, SampleQueue, TrainingStream};
use affcore_components::fault::{Fault, FaultError, FaultSink, FaultSite};
#[cfg(doc)]
use affcore_gwr::Network;
use affcore_gwr::Real;
use affcore_gwr::Winners;
use affcore_gwr::search::batch::{BatchError, BatchIndex, TASK_QUERIES};
use bevy_ecs::prelude::*;

/// Below this many networks a phase runs on one thread: the task pool's
/// scope costs more than one small network's step.
pub const PARALLEL_MIN_NETWORKS: usize = 16;

/// The winners of every prepared query in `queries` into `out` (one a
/// query), the batch split across the current rayon pool in parts of
/// [`TASK_QUERIES`] (whole tiles of the register kernels; one part on the
/// calling thread when there are no more queries or no more threads). Every
/// query's winners depend on that query alone, so the results are the same
/// for any thread count. Nothing is allocated once each thread has searched
/// a part.
pub fn search_batch(
    index: &BatchIndex,
    queries: &[f32],
    out: &mut [Winners<f32>],
) -> Result<(), BatchError> {
    let p = index.query_len();
    if !queries.len().is_multiple_of(p) {
        return Err(BatchError::QueryLength {
            expected: p,
            got: queries.len() % p,
        });
    }
    if out.len() * p != queries.len() {
        return Err(BatchError::OutLength {
            queries: queries.len() / p,
            got: out.len(),
        });
    }
    if out.len() <= TASK_QUERIES || rayon::current_num_threads() < 2 {
        return index.search_into(queries, out);
    }
    use rayon::prelude::*;
    queries
        .par_chunks(TASK_QUERIES * p)
        .zip(out.par_chunks_mut(TASK_QUERIES))
        .try_for_each(|(q, o)| index.search_into(q, o))
}

/// How many samples each training stream learns per run of the GWR step
/// schedule (4,096 unless a World says otherwise). The result does not
/// depend on it: a stream's samples are learned in order whatever the
/// split; it sets how often the runner hears progress and reads faults.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct StreamBudget(pub usize);

impl Default for StreamBudget {
    fn default() -> Self {
        StreamBudget(4096)
    }
}

/// The networks that train on a data set through a [`TrainingStream`].
pub type BatchNetworks<'w, 's, F> = Query<
    'w,
    's,
    (
        Entity,
        &'static mut GwrNetwork<F>,
        &'static mut TrainingStream<F>,
    ),
>;

/// Learn: every unfinished training stream advances by its budget of
/// samples, one [`Network::step`] a sample with the end-of-epoch and
/// end-of-training passes at their boundaries, the networks in parallel
/// when there are many. A network that refuses a sample writes a [`Fault`]
/// naming it and the sample's row, and stays on that sample.
pub fn learn_training_streams<F: Real>(
    mut networks: BatchNetworks<F>,
    budget: Option<Res<StreamBudget>>,
    mut faults: MessageWriter<Fault>,
) {
    let budget = budget.map_or(StreamBudget::default(), |b| *b).0;
    let sink = FaultSink::default();
    for_each_network!(networks, |(entity, mut network, mut stream)| {
        if stream.is_finished() {
            return;
        }
        if let Err((row, error)) = network.learn_stream(&mut stream, budget) {
            sink.push(FaultSite::Network(entity), FaultError::Row { row, error });
        }
    });
    sink.write(&mut faults);
}

/// The networks that learn online from a [`SampleQueue`].
pub type OnlineNetworks<'w, 's, F> = Query<
    'w,
    's,
    (
        Entity,
        &'static mut GwrNetwork<F>,
        &'static mut SampleQueue<F>,
    ),
    Without<TrainingStream<F>>,
>;

/// Learn: every online network learns its whole queue, one
/// [`Network::step`] a sample in arrival order (the first two seed an
/// unseeded network), the networks in parallel when there are many. A
/// network that refuses a sample writes a [`Fault`] naming it and the
/// sample; the faults of a chunk are written in entity order, whatever the
/// thread count. Only networks with samples are touched.
pub fn learn_sample_queues<F: Real>(
    mut networks: OnlineNetworks<F>,
    mut faults: MessageWriter<Fault>,
) {
    let sink = FaultSink::default();
    for_each_network!(networks, |(entity, mut network, mut queue)| {
        if queue.is_empty() {
            return;
        }
        if let Err((sample, error)) = network.learn_queue(&mut queue) {
            sink.push(
                FaultSite::Network(entity),
                FaultError::Sample { sample, error },
            );
        }
    });
    sink.write(&mut faults);
}

/// Whether neurons are projected as entities (on unless a World says
/// otherwise: a crowd may leave them out).
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct NeuronEntities(pub bool);

/// Project: brings every network's neuron entities in line with its
/// storage, in batches: the entities of removed neurons are despawned, the
/// survivors that moved learn their new slots, and every slot without an
/// entity gets one (in network and slot order, so entity creation is
/// deterministic). Networks without news are read, not marked changed.
pub fn sync_neuron_entities<F: Real>(
    mut commands: Commands,
    projection: Option<Res<NeuronEntities>>,
    mut networks: Query<(Entity, &mut GwrNetwork<F>)>,
    mut slots: Query<&mut NeuronSlot>,
) {
    let project = projection.is_none_or(|p| p.0);
    for (owner, mut network) in &mut networks {
        if !network.entities_stale() {
            continue;
        }
        let network = &mut *network;
        for entity in network.despawn.drain(..) {
            commands.entity(entity).despawn();
        }
        if let Some(from) = network.renumbered_from.take() {
            for (slot, &entity) in network.entities.iter().enumerate().skip(from as usize) {
                if let Ok(mut s) = slots.get_mut(entity) {
                    s.0 = slot as u32;
                }
            }
        }
        if !network.needs_spawn {
            continue;
        }
        network.needs_spawn = false;
        if !project {
            continue;
        }
        for (slot, entity) in network.entities.iter_mut().enumerate() {
            if *entity == Entity::PLACEHOLDER {
                *entity = commands
                    .spawn((NeuronOf(owner), NeuronSlot(slot as u32)))
                    .id();
            }
        }
    }
}
