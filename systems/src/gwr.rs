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
use affcore_components::gwr::edges::remove_rows;
use affcore_components::gwr::{EpochStats, Network, Outcome};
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

/// Feed: takes the next sample of each unfinished training stream; gives
/// the neurons of networks added with storage their entities.
pub fn feed_training_streams<F: Real>(mut commands: Commands, mut networks: BatchNetworks<F>) {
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
    for (owner, network, _, _) in &mut networks {
        spawn_neuron_entities(&mut commands, owner, network);
    }
}

/// The networks that learn online from a [`SampleQueue`].
pub type OnlineNetworks<'w, 's, F> = Query<
    'w,
    's,
    (
        Entity,
        &'static mut GwrNetwork<F>,
        &'static mut SampleQueue<F>,
        &'static mut GwrStep<F>,
    ),
    Without<TrainingStream<F>>,
>;

/// Feed: takes the oldest queued sample of each online network; the first
/// two samples seed an unseeded network, whose two neurons get entities.
pub fn feed_sample_queues<F: Real>(mut commands: Commands, mut networks: OnlineNetworks<F>) {
    for_each_network!(networks, |(_, mut network, mut queue, mut step)| {
        while let Some(x) = queue.0.pop_front() {
            if let Some(net) = network.network() {
                match net.check_sample(&x) {
                    Err(e) => step.rejected = Some(e),
                    Ok(()) => {
                        step.input = x;
                        step.active = true;
                    }
                }
                return;
            }
            match network.seed_with(x, &mut queue.0) {
                Ok(Some(first)) => {
                    step.input = first;
                    step.active = true;
                    return;
                }
                Ok(None) => {}
                Err(e) => {
                    step.rejected = Some(e);
                    return;
                }
            }
        }
    });
    for (owner, network, _, _) in &mut networks {
        spawn_neuron_entities(&mut commands, owner, network);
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

/// Insert: a new neuron between b and s, and its entity.
pub fn insert_neurons<F: Real>(
    mut commands: Commands,
    mut networks: Query<(Entity, &mut GwrNetwork<F>, &mut GwrStep<F>)>,
) {
    for_each_network!(networks, |(_, mut network, mut step)| {
        let Some(w) = step.winners else { return };
        if !step.active || step.outcome != Outcome::Insert {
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
    for (owner, network, _) in &mut networks {
        spawn_neuron_entities(&mut commands, owner, network);
    }
}

/// Adapt: b and its neighbours move towards G and habituate.
pub fn adapt_neurons<F: Real>(mut networks: Query<(&mut GwrNetwork<F>, &GwrStep<F>)>) {
    for_each_network!(networks, |(mut network, step)| {
        let Some(w) = step.winners else { return };
        if !step.active || step.outcome != Outcome::Update {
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

/// Compacts the entity list like the storage and queues the removed
/// neurons' entities for despawning.
fn forget_removed<F: Real>(network: &mut GwrNetwork<F>, step: &mut GwrStep<F>, removed: &[u32]) {
    let Some(&first) = removed.first() else {
        return;
    };
    step.despawn.extend(
        removed
            .iter()
            .map(|&i| network.entities[i as usize])
            .filter(|&e| e != Entity::PLACEHOLDER),
    );
    remove_rows(&mut network.entities, 1, removed);
    step.renumbered_from = Some(step.renumbered_from.map_or(first, |r| r.min(first)));
}

/// Remove isolated: per-step removal of neurons without an edge, and of
/// their entities.
pub fn remove_isolated_neurons<F: Real>(
    mut commands: Commands,
    mut networks: Query<(&mut GwrNetwork<F>, &mut GwrStep<F>)>,
    mut slots: Query<&mut NeuronSlot>,
) {
    for_each_network!(networks, |(mut network, mut step)| {
        if !step.active {
            return;
        }
        let removed = match network.network_mut() {
            Some(net) => net.remove_isolated_after_step(),
            None => return,
        };
        forget_removed(&mut network, &mut step, &removed);
    });
    for (network, step) in &mut networks {
        despawn_neuron_entities(&mut commands, &network, step, &mut slots);
    }
}

/// End epoch: after the last sample of an epoch, the end-of-epoch pass and
/// the epoch's statistics; after the last epoch, the end-of-training pass
/// (and the despawning of the neurons it removes).
pub fn finish_epochs<F: Real>(
    mut commands: Commands,
    mut networks: Query<(&mut GwrNetwork<F>, &mut TrainingStream<F>, &mut GwrStep<F>)>,
    mut slots: Query<&mut NeuronSlot>,
) {
    for_each_network!(networks, |(mut network, mut stream, mut step)| {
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
        forget_removed(&mut network, &mut step, &removed);
    });
    for (network, _, step) in &mut networks {
        despawn_neuron_entities(&mut commands, &network, step, &mut slots);
    }
}

/// Spawns an entity for every slot that has none (in slot order, so entity
/// creation is deterministic). Reads the flag through a shared reference
/// first, so that networks without news are not marked changed.
fn spawn_neuron_entities<F: Real>(
    commands: &mut Commands,
    owner: Entity,
    mut network: Mut<GwrNetwork<F>>,
) {
    if !network.needs_spawn {
        return;
    }
    let network = &mut *network;
    network.needs_spawn = false;
    for (slot, entity) in network.entities.iter_mut().enumerate() {
        if *entity == Entity::PLACEHOLDER {
            *entity = commands
                .spawn((NeuronOf(owner), NeuronSlot(slot as u32)))
                .id();
        }
    }
}

/// Despawns the entities of removed neurons and tells the survivors that
/// moved their new slots.
fn despawn_neuron_entities<F: Real>(
    commands: &mut Commands,
    network: &GwrNetwork<F>,
    mut step: Mut<GwrStep<F>>,
    slots: &mut Query<&mut NeuronSlot>,
) {
    if !step.has_removals() {
        return;
    }
    for entity in step.despawn.drain(..) {
        commands.entity(entity).despawn();
    }
    let Some(from) = step.renumbered_from.take() else {
        return;
    };
    for (slot, &entity) in network.entities.iter().enumerate().skip(from as usize) {
        if let Ok(mut s) = slots.get_mut(entity) {
            s.0 = slot as u32;
        }
    }
}
