//! The GWR step as systems, one per phase of [`crate::GwrSystems`].
//!
//! Each system calls the matching phase function of
//! [`affcore_components::gwr::Network`] for every network with a sample this
//! tick, so the ECS path and the World-free [`Network::step`] are the same
//! math in the same order (a test holds them to bit-identical maps). The
//! per-network work runs in parallel across networks when there are enough
//! of them to pay for the task pool; with a handful it stays on one thread.

use affcore_components::Real;
use affcore_components::ecs::{
    GwrNetwork, GwrStep, NeuronOf, NeuronSlot, SampleQueue, TrainingStream,
};
use affcore_components::fault::{Fault, FaultError, FaultSink, FaultSite};
use affcore_components::gwr::{EpochStats, Network, StepKind};
use bevy_ecs::prelude::*;

/// Below this many networks a phase runs on one thread: the task pool's
/// scope costs more than one small network's step.
pub const PARALLEL_MIN_NETWORKS: usize = 16;

/// Feed: clears every network's step, so that a network with no input this
/// tick (an empty queue, a finished or removed stream: a frozen map) does
/// not step again on an old sample.
pub fn reset_steps<F: Real>(mut steps: Query<&mut GwrStep<F>>) {
    for_each_network!(steps, |mut step| step.reset());
}

/// The networks that train on a data set through a [`TrainingStream`].
pub type BatchNetworks<'w, 's, F> = Query<
    'w,
    's,
    (
        Entity,
        &'static mut GwrNetwork<F>,
        &'static mut TrainingStream<F>,
        &'static mut GwrStep<F>,
    ),
>;

/// Feed: takes the next sample of each unfinished training stream.
pub fn feed_training_streams<F: Real>(mut networks: BatchNetworks<F>) {
    for_each_network!(networks, |(_, network, stream, mut step)| {
        if stream.is_finished() || network.network().is_none() {
            return;
        }
        let index = stream.order.current()[stream.cursor] as usize;
        let step = &mut *step;
        step.input.clear();
        step.input.extend_from_slice(stream.data.get(index));
        step.active = true;
    });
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

fn ready<'a, F: Real>(network: &'a GwrNetwork<F>, step: &GwrStep<F>) -> Option<&'a Network<F>> {
    if step.active { network.network() } else { None }
}

/// Context: G from the sample and the previous BMU's rows.
pub fn compute_context<F: Real>(mut networks: Query<(&GwrNetwork<F>, &mut GwrStep<F>)>) {
    for_each_network!(networks, |(network, mut step)| {
        if let Some(net) = ready(network, &step) {
            let step = &mut *step;
            net.global_context(&step.input, &mut step.context);
        }
    });
}

/// Search: b and s, P <- W_b, and the insert-or-update decision.
pub fn find_bmus<F: Real>(mut networks: Query<(&mut GwrNetwork<F>, &mut GwrStep<F>)>) {
    for_each_network!(networks, |(mut network, mut step)| {
        if !step.active {
            return;
        }
        if let Some(net) = network.network_mut() {
            let winners = net.find_winners(&step.context);
            step.outcome = net.remember_and_decide(&winners);
            step.winners = Some(winners);
        }
    });
}

/// Age: edge aging according to the network's rule.
pub fn age_edges<F: Real>(mut networks: Query<(&mut GwrNetwork<F>, &GwrStep<F>)>) {
    for_each_network!(networks, |(mut network, step)| {
        if let (Some(w), true) = (step.winners, step.active)
            && let Some(net) = network.network_mut()
        {
            net.age_edges(w.b, step.outcome);
        }
    });
}

/// Insert: a new neuron between b and s (its entity comes at Project).
pub fn insert_neurons<F: Real>(mut networks: Query<(&mut GwrNetwork<F>, &mut GwrStep<F>)>) {
    for_each_network!(networks, |(mut network, mut step)| {
        let Some(w) = step.winners else { return };
        if !step.active || step.outcome != StepKind::Insert {
            return;
        }
        let network = &mut *network;
        if let Some(net) = network.network_mut() {
            let r = net.insert(&w, &step.context);
            network.entities.push(Entity::PLACEHOLDER);
            network.needs_spawn = true;
            step.inserted = Some(r);
        }
    });
}

/// Adapt: b and its neighbours move towards G and habituate.
pub fn adapt_neurons<F: Real>(mut networks: Query<(&mut GwrNetwork<F>, &GwrStep<F>)>) {
    for_each_network!(networks, |(mut network, step)| {
        let Some(w) = step.winners else { return };
        if !step.active || step.outcome != StepKind::Update {
            return;
        }
        if let Some(net) = network.network_mut() {
            net.adapt(&w, &step.context);
        }
    });
}

/// Prune: per-step removal of edges older than the maximum age.
pub fn prune_edges<F: Real>(mut networks: Query<(&mut GwrNetwork<F>, &mut GwrStep<F>)>) {
    for_each_network!(networks, |(mut network, mut step)| {
        let Some(w) = step.winners else { return };
        if !step.active {
            return;
        }
        if let Some(net) = network.network_mut() {
            step.pruned = net.prune_after_step(w.b);
        }
    });
}

/// Remove isolated: per-step removal of neurons without an edge (their
/// entities go at Project).
pub fn remove_isolated_neurons<F: Real>(mut networks: Query<(&mut GwrNetwork<F>, &GwrStep<F>)>) {
    for_each_network!(networks, |(mut network, step)| {
        if !step.active {
            return;
        }
        let removed = match network.network_mut() {
            Some(net) => net.remove_isolated_after_step(),
            None => return,
        };
        network.forget_removed(&removed);
    });
}

/// End epoch: after the last sample of an epoch, the end-of-epoch pass and
/// the epoch's statistics; after the last epoch, the end-of-training pass
/// (whose removed neurons' entities go at Project).
pub fn finish_epochs<F: Real>(
    mut networks: Query<(&mut GwrNetwork<F>, &mut TrainingStream<F>, &GwrStep<F>)>,
) {
    for_each_network!(networks, |(mut network, mut stream, step)| {
        let Some(w) = step.winners else { return };
        if !step.active {
            return;
        }
        let stream = &mut *stream;
        stream.epoch_distance += w.d_b.to_f64();
        stream.cursor += 1;
        if stream.cursor < stream.data.len() {
            return;
        }
        let Some(net) = network.network_mut() else {
            return;
        };
        net.end_epoch();
        stream.epoch += 1;
        let removed = if stream.is_finished() {
            net.end_training()
        } else {
            Vec::new()
        };
        let stats = EpochStats {
            epoch: stream.epoch,
            neurons: net.len(),
            edges: net.edge_count(),
            qe_train: stream.epoch_distance / stream.data.len() as f64,
        };
        stream.history.push(stats);
        stream.cursor = 0;
        stream.epoch_distance = 0.0;
        if !stream.is_finished() {
            stream.order.next_epoch();
        }
        network.forget_removed(&removed);
    });
}
