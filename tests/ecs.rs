//! The GWR systems on a bare World with a schedule built in the test.

use std::collections::BTreeSet;
use std::sync::Arc;

use affcore::training::{TrainJob, train_in_world};
use affcore_components::ecs::{GwrNetwork, GwrStep, NeuronOf, NeuronSlot, Neurons, SampleQueue};
use affcore_components::gwr::{GwrError, GwrParams, PaperModel, Samples, TrainConfig, train};
use affcore_systems::gwr::PARALLEL_MIN_NETWORKS;
use affcore_systems::{GwrSystems, add_gwr_systems};
use bevy_ecs::prelude::*;
use bevy_ecs::schedule::{LogLevel, ScheduleBuildSettings};

use crate::common::{data, init_pools, paper_blobs_params};

fn test_schedule() -> Schedule {
    let mut schedule = Schedule::default();
    schedule.set_build_settings(ScheduleBuildSettings {
        ambiguity_detection: LogLevel::Error,
        ..Default::default()
    });
    add_gwr_systems::<f64>(&mut schedule);
    schedule
}

fn spawn_online(world: &mut World, params: GwrParams, dim: usize) -> Entity {
    world
        .spawn((
            GwrNetwork::<f64>::new(params, dim, 0).expect("valid parameters"),
            SampleQueue::<f64>::default(),
            GwrStep::<f64>::default(),
        ))
        .id()
}

/// Neuron entities and storage agree: one live entity per slot, each with
/// its slot index and a link to its network, and nothing left over.
fn assert_entities_match(world: &mut World, net: Entity) {
    let gwr = world.get::<GwrNetwork<f64>>(net).expect("network");
    let Some(storage) = gwr.network() else {
        assert!(gwr.entities.is_empty());
        return;
    };
    let entities = gwr.entities.clone();
    let len = storage.len();
    assert_eq!(entities.len(), len);
    for (slot, &e) in entities.iter().enumerate() {
        assert_eq!(
            world.get::<NeuronSlot>(e),
            Some(&NeuronSlot(slot as u32)),
            "slot of {e}"
        );
        assert_eq!(world.get::<NeuronOf>(e), Some(&NeuronOf(net)));
    }
    let listed: BTreeSet<Entity> = world
        .get::<Neurons>(net)
        .map(|n| n.entities().iter().copied().collect())
        .unwrap_or_default();
    assert_eq!(listed, entities.iter().copied().collect::<BTreeSet<_>>());
    let mut all = world.query::<&NeuronOf>();
    let owned = all.iter(world).filter(|o| o.0 == net).count();
    assert_eq!(owned, len, "no neuron entity outlives its neuron");
}

/// A network seeded from samples 0 and 1 that trains on `samples` in file
/// order for `epochs` epochs.
fn spawn_stream(
    world: &mut World,
    params: GwrParams,
    samples: &Arc<Samples<f64>>,
    epochs: usize,
) -> Entity {
    use affcore_components::ecs::TrainingStream;
    use affcore_components::gwr::{EpochOrder, Seeding, seed_network};
    let mut order = EpochOrder::new(samples.len(), false, 0);
    let net = seed_network(params, 0, samples, &mut order, Seeding::FirstTwo).expect("seeds");
    world
        .spawn((
            GwrNetwork::from_network(net),
            TrainingStream::new(Arc::clone(samples), epochs, order),
            GwrStep::<f64>::default(),
        ))
        .id()
}

fn feed_and_drain(
    world: &mut World,
    schedule: &mut Schedule,
    net: Entity,
    samples: &Samples<f64>,
) -> usize {
    let mut most = 0;
    for x in samples.iter() {
        world
            .get_mut::<SampleQueue<f64>>(net)
            .expect("queue")
            .0
            .push_back(x.to_vec());
        schedule.run(world);
        assert_entities_match(world, net);
        let n = world
            .get::<GwrNetwork<f64>>(net)
            .and_then(|g| g.network().map(|n| n.len()));
        most = most.max(n.unwrap_or(0));
    }
    // The seeding step trains the first sample and queues the second again.
    while !world
        .get::<SampleQueue<f64>>(net)
        .expect("queue")
        .0
        .is_empty()
    {
        schedule.run(world);
        assert_entities_match(world, net);
    }
    most
}

fn batch_one_epoch(
    params: GwrParams,
    samples: &Samples<f64>,
) -> affcore_components::gwr::Network<f64> {
    let config = TrainConfig::default();
    train(params, 0, samples, &config, |_| {})
        .expect("trains")
        .0
}

#[test]
fn neurons_are_spawned_and_despawned_as_entities() {
    init_pools();
    let mut world = World::new();
    let mut schedule = test_schedule();
    let params = PaperModel::TimePerception.params();
    let net = spawn_online(&mut world, params, 2);
    let samples = data("decay-patient.csv");
    let most = feed_and_drain(&mut world, &mut schedule, net, &samples);
    let gwr = world.get::<GwrNetwork<f64>>(net).expect("network");
    let final_len = gwr.network().expect("seeded").len();
    assert!(
        most > final_len,
        "the age limit removed neurons ({most} -> {final_len})"
    );
    // Online learning of a sequence is one epoch of batch learning.
    assert_eq!(gwr.network(), Some(&batch_one_epoch(params, &samples)));
    // Despawning the network despawns its neurons.
    world.despawn(net);
    assert_eq!(world.query::<&NeuronOf>().iter(&world).count(), 0);
}

#[test]
fn online_learning_equals_one_batch_epoch_on_blobs() {
    init_pools();
    let mut world = World::new();
    let mut schedule = test_schedule();
    let params = paper_blobs_params();
    let net = spawn_online(&mut world, params, 2);
    let samples = data("gwr-blobs.csv");
    feed_and_drain(&mut world, &mut schedule, net, &samples);
    let gwr = world.get::<GwrNetwork<f64>>(net).expect("network");
    assert_eq!(gwr.network(), Some(&batch_one_epoch(params, &samples)));
}

#[test]
fn a_bad_sample_is_rejected_and_changes_nothing() {
    init_pools();
    let mut world = World::new();
    let mut schedule = test_schedule();
    let net = spawn_online(&mut world, GwrParams::reference(), 2);
    for x in [vec![0.1, 0.2], vec![0.3, 0.4], vec![0.5, 0.6]] {
        world
            .get_mut::<SampleQueue<f64>>(net)
            .expect("queue")
            .0
            .push_back(x);
    }
    for _ in 0..3 {
        schedule.run(&mut world);
    }
    let before = world
        .get::<GwrNetwork<f64>>(net)
        .and_then(|g| g.network().cloned());
    assert!(before.is_some());
    for (bad, want_dim) in [(vec![1.0], true), (vec![f64::NAN, 0.0], false)] {
        world
            .get_mut::<SampleQueue<f64>>(net)
            .expect("queue")
            .0
            .push_back(bad);
        schedule.run(&mut world);
        let step = world.get::<GwrStep<f64>>(net).expect("step");
        match &step.rejected {
            Some(GwrError::Dimension {
                expected: 2,
                found: 1,
            }) => assert!(want_dim),
            Some(GwrError::NonFinite { index: 0, .. }) => assert!(!want_dim),
            other => panic!("expected a rejection, got {other:?}"),
        }
        let after = world
            .get::<GwrNetwork<f64>>(net)
            .and_then(|g| g.network().cloned());
        assert_eq!(before, after);
    }
}

#[test]
fn ambiguity_detection_is_an_error() {
    init_pools();
    // The GWR systems alone are fully ordered.
    let mut world = World::new();
    let mut schedule = test_schedule();
    assert!(schedule.initialize(&mut world).is_ok());

    // A system that writes the networks without an order is refused.
    fn meddle(mut networks: Query<&mut GwrStep<f64>>) {
        for mut step in &mut networks {
            step.active = false;
        }
    }
    let mut world = World::new();
    let mut schedule = test_schedule();
    schedule.add_systems(meddle.after(GwrSystems::Feed));
    assert!(schedule.initialize(&mut world).is_err());
}

#[test]
fn many_networks_in_parallel_match_each_alone() {
    init_pools();
    let samples = data("gwr-blobs.csv");
    let count = PARALLEL_MIN_NETWORKS + 4;
    let jobs: Vec<TrainJob<f64>> = (0..count)
        .map(|i| TrainJob {
            name: format!("n{i}"),
            params: GwrParams {
                contexts: i % 3,
                activation_threshold: 0.9 + 0.004 * i as f64,
                ..GwrParams::reference()
            },
            label_dim: 0,
            data: Arc::new(
                Samples::new(2, samples.values()[..2 * (300 + 20 * i)].to_vec()).expect("rows"),
            ),
            config: TrainConfig {
                epochs: 2,
                shuffle: true,
                seed: i as u64,
                ..TrainConfig::default()
            },
        })
        .collect();
    let together = train_in_world(jobs.clone(), |_, _| {}).expect("trains");
    for (job, t) in jobs.into_iter().zip(&together) {
        let alone = train(job.params, 0, &job.data, &job.config, |_| {})
            .expect("trains")
            .0;
        assert_eq!(t.network, alone, "network {}", job.name);
    }
}

#[test]
fn a_trained_stream_keeps_its_entities_through_end_of_training_removal() {
    use affcore_components::ecs::TrainingStream;
    init_pools();
    let mut world = World::new();
    let mut schedule = test_schedule();
    // A short max age prunes at each epoch end; the end of training then
    // removes the neurons left without an edge.
    let params = GwrParams {
        max_age: 30,
        ..GwrParams::reference()
    };
    let samples = Arc::new(data("gwr-blobs.csv"));
    let entity = spawn_stream(&mut world, params, &samples, 2);
    let ticks = 2 * samples.len();
    for tick in 0..ticks {
        if tick + 1 == ticks {
            let before = world
                .get::<GwrNetwork<f64>>(entity)
                .and_then(|g| g.network().map(|n| n.len()));
            schedule.run(&mut world);
            let after = world
                .get::<GwrNetwork<f64>>(entity)
                .and_then(|g| g.network().map(|n| n.len()));
            assert!(
                after < before,
                "end of training removed neurons: {before:?} -> {after:?}"
            );
        } else {
            schedule.run(&mut world);
        }
        if tick % 97 == 0 || tick + 1 == ticks {
            assert_entities_match(&mut world, entity);
        }
    }
    let stream = world.get::<TrainingStream<f64>>(entity).expect("stream");
    assert!(stream.is_finished());
    assert_eq!(stream.history.len(), 2);
    let (pure, _) = train(
        params,
        0,
        &samples,
        &TrainConfig {
            epochs: 2,
            ..TrainConfig::default()
        },
        |_| {},
    )
    .expect("trains");
    assert_eq!(
        world
            .get::<GwrNetwork<f64>>(entity)
            .and_then(|g| g.network()),
        Some(&pure)
    );
}

#[test]
fn a_network_without_input_does_not_step() {
    use affcore_components::ecs::TrainingStream;
    init_pools();
    let mut world = World::new();
    let mut schedule = test_schedule();
    let samples = Arc::new(data("gwr-blobs.csv"));
    let entity = spawn_stream(&mut world, GwrParams::reference(), &samples, 1);
    for _ in 0..100 {
        schedule.run(&mut world);
    }
    // Freeze the map mid-epoch: without its stream it must not change.
    world.entity_mut(entity).remove::<TrainingStream<f64>>();
    let frozen = world
        .get::<GwrNetwork<f64>>(entity)
        .and_then(|g| g.network().cloned());
    for _ in 0..10 {
        schedule.run(&mut world);
    }
    let after = world
        .get::<GwrNetwork<f64>>(entity)
        .and_then(|g| g.network().cloned());
    assert_eq!(frozen, after);
    assert!(!world.get::<GwrStep<f64>>(entity).expect("step").active);
}
