//! The GWR systems on a bare World with a schedule built in the test: batch
//! streams and online queues through their learning systems and the neuron
//! projection.

use std::collections::BTreeSet;
use std::sync::Arc;

use affcore::engine::training::{TrainJob, TrainingError, train_in_world, train_in_world_until};
use affcore_components::ecs::{
    GwrNetwork, NeuronOf, NeuronSlot, Neurons, SampleQueue, TrainingStream,
};
use affcore_components::fault::{Fault, FaultError, FaultSite};
use affcore_gwr::{GwrError, GwrParams, PaperModel, Samples, TrainConfig, train};
use affcore_systems::gwr::{
    NeuronEntities, PARALLEL_MIN_NETWORKS, StreamBudget, learn_sample_queues, sync_neuron_entities,
};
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

/// Online learning as the session schedule runs it: every queue learned,
/// then the neuron entities brought in line.
fn online_schedule() -> Schedule {
    let mut schedule = Schedule::default();
    schedule.set_build_settings(ScheduleBuildSettings {
        ambiguity_detection: LogLevel::Error,
        ..Default::default()
    });
    schedule.add_systems((learn_sample_queues::<f64>, sync_neuron_entities::<f64>).chain());
    schedule
}

fn online_world() -> World {
    let mut world = World::new();
    world.init_resource::<Messages<Fault>>();
    world
}

/// A World whose training streams learn `budget` samples a run.
fn stream_world(budget: usize) -> World {
    let mut world = online_world();
    world.insert_resource(StreamBudget(budget));
    world
}

fn spawn_online(world: &mut World, params: GwrParams, dim: usize) -> Entity {
    world
        .spawn((
            GwrNetwork::<f64>::new(params, dim, 0).expect("valid parameters"),
            SampleQueue::<f64>::default(),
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
    use affcore_gwr::{EpochOrder, Seeding, seed_network};
    let mut order = EpochOrder::new(samples.len(), false, 0);
    let net = seed_network(params, 0, samples, &mut order, Seeding::FirstTwo).expect("seeds");
    world
        .spawn((
            GwrNetwork::from_network(net),
            TrainingStream::new(Arc::clone(samples), epochs, order),
        ))
        .id()
}

/// Queues the samples one a tick (each learned in its tick), checking the
/// entities after every tick; returns the most neurons the map had.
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
            .push(x);
        schedule.run(world);
        assert!(
            world
                .get::<SampleQueue<f64>>(net)
                .expect("queue")
                .is_empty()
        );
        assert_entities_match(world, net);
        let n = world
            .get::<GwrNetwork<f64>>(net)
            .and_then(|g| g.network().map(|n| n.len()));
        most = most.max(n.unwrap_or(0));
    }
    most
}

fn batch_one_epoch(params: GwrParams, samples: &Samples<f64>) -> affcore_gwr::Network<f64> {
    let config = TrainConfig::default();
    train(params, 0, samples, &config, |_| {})
        .expect("trains")
        .0
}

#[test]
fn neurons_are_spawned_and_despawned_as_entities() {
    init_pools();
    let mut world = online_world();
    let mut schedule = online_schedule();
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
    let mut world = online_world();
    let mut schedule = online_schedule();
    let params = paper_blobs_params();
    let net = spawn_online(&mut world, params, 2);
    let samples = data("gwr-blobs.csv");
    feed_and_drain(&mut world, &mut schedule, net, &samples);
    let gwr = world.get::<GwrNetwork<f64>>(net).expect("network");
    assert_eq!(gwr.network(), Some(&batch_one_epoch(params, &samples)));
}

#[test]
fn a_bad_sample_is_a_fault_and_changes_nothing() {
    init_pools();
    let mut world = online_world();
    let mut schedule = online_schedule();
    let net = spawn_online(&mut world, GwrParams::reference(), 2);
    for x in [vec![0.1, 0.2], vec![0.3, 0.4], vec![0.5, 0.6]] {
        world
            .get_mut::<SampleQueue<f64>>(net)
            .expect("queue")
            .push(&x);
    }
    schedule.run(&mut world);
    let before = world
        .get::<GwrNetwork<f64>>(net)
        .and_then(|g| g.network().cloned());
    assert!(before.is_some());
    for (bad, want_dim) in [(vec![1.0], true), (vec![f64::NAN, 0.0], false)] {
        let mut queue = world.get_mut::<SampleQueue<f64>>(net).expect("queue");
        queue.push(&bad);
        queue.push(&[0.7, 0.8]);
        schedule.run(&mut world);
        let faults: Vec<Fault> = world.resource_mut::<Messages<Fault>>().drain().collect();
        assert_eq!(faults.len(), 1, "one fault: {faults:?}");
        assert_eq!(faults[0].at, FaultSite::Network(net));
        match &faults[0].error {
            FaultError::Sample {
                sample: 0,
                error:
                    GwrError::Dimension {
                        expected: 2,
                        found: 1,
                    },
            } => assert!(want_dim),
            FaultError::Sample {
                sample: 0,
                error: GwrError::NonFinite { index: 0, .. },
            } => assert!(!want_dim),
            other => panic!("expected a refused sample, got {other:?}"),
        }
        // The bad sample and what followed it in the chunk are not learned.
        let after = world
            .get::<GwrNetwork<f64>>(net)
            .and_then(|g| g.network().cloned());
        assert_eq!(before, after);
        assert!(
            world
                .get::<SampleQueue<f64>>(net)
                .expect("queue")
                .is_empty()
        );
    }
    // The faults are gone once read: a clean tick writes none.
    schedule.run(&mut world);
    assert!(
        world
            .resource_mut::<Messages<Fault>>()
            .drain()
            .next()
            .is_none()
    );
}

#[test]
fn many_online_networks_learn_in_parallel_as_each_alone() {
    init_pools();
    let samples = data("gwr-blobs.csv");
    let count = PARALLEL_MIN_NETWORKS + 4;
    let params = |i: usize| GwrParams {
        contexts: i % 3,
        ..paper_blobs_params()
    };
    let mut world = online_world();
    let mut schedule = online_schedule();
    let nets: Vec<Entity> = (0..count)
        .map(|i| spawn_online(&mut world, params(i), 2))
        .collect();
    // Ten samples a tick, each network from its own offset.
    for tick in 0..30 {
        for (i, &net) in nets.iter().enumerate() {
            let mut queue = world.get_mut::<SampleQueue<f64>>(net).expect("queue");
            for k in 0..10 {
                let row = (i * 7 + tick * 10 + k) % samples.len();
                queue.push(samples.get(row));
            }
        }
        schedule.run(&mut world);
    }
    for (i, &net) in nets.iter().enumerate() {
        let mut alone =
            affcore_gwr::OnlineNetwork::<f64>::new(params(i), 0).expect("valid parameters");
        for tick in 0..30 {
            for k in 0..10 {
                let row = (i * 7 + tick * 10 + k) % samples.len();
                alone.learn(samples.get(row)).expect("learns");
            }
        }
        assert_eq!(
            world.get::<GwrNetwork<f64>>(net).and_then(|g| g.network()),
            alone.network(),
            "network {i}"
        );
        assert_entities_match(&mut world, net);
    }
}

#[test]
fn neuron_entities_can_be_left_out() {
    init_pools();
    let mut world = online_world();
    world.insert_resource(NeuronEntities(false));
    let mut schedule = online_schedule();
    let net = spawn_online(&mut world, paper_blobs_params(), 2);
    let samples = data("gwr-blobs.csv");
    let mut queue = world.get_mut::<SampleQueue<f64>>(net).expect("queue");
    for x in samples.iter().take(200) {
        queue.push(x);
    }
    schedule.run(&mut world);
    let len = world
        .get::<GwrNetwork<f64>>(net)
        .and_then(|g| g.network().map(|n| n.len()))
        .expect("seeded");
    assert!(len > 2);
    assert_eq!(world.query::<&NeuronOf>().iter(&world).count(), 0);
}

#[test]
fn ambiguity_detection_is_an_error() {
    init_pools();
    // The GWR systems alone are fully ordered.
    let mut world = stream_world(1);
    let mut schedule = test_schedule();
    assert!(schedule.initialize(&mut world).is_ok());

    // A system that writes the networks without an order is refused.
    fn meddle(mut networks: Query<&mut GwrNetwork<f64>>) {
        for mut network in &mut networks {
            network.needs_spawn = true;
        }
    }
    let mut world = stream_world(1);
    let mut schedule = test_schedule();
    schedule.add_systems(meddle.after(GwrSystems::Learn));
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
    init_pools();
    // A short max age prunes at each epoch end; the end of training then
    // removes the neurons left without an edge.
    let params = GwrParams {
        max_age: 30,
        ..GwrParams::reference()
    };
    let samples = Arc::new(data("gwr-blobs.csv"));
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
    // One sample a run, the entities checked as the map grows and shrinks.
    let mut world = stream_world(1);
    let mut schedule = test_schedule();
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
    assert_eq!(stream.history().len(), 2);
    assert_eq!(
        world
            .get::<GwrNetwork<f64>>(entity)
            .and_then(|g| g.network()),
        Some(&pure)
    );
    // Any budget learns the same map: 37 samples a run (the epoch and the
    // end of training fall inside a run) and all of it in one run.
    for budget in [37, 1 << 20] {
        let mut world = stream_world(budget);
        let mut schedule = test_schedule();
        let entity = spawn_stream(&mut world, params, &samples, 2);
        let mut runs = 0;
        while !world
            .get::<TrainingStream<f64>>(entity)
            .expect("stream")
            .is_finished()
        {
            schedule.run(&mut world);
            assert_entities_match(&mut world, entity);
            runs += 1;
        }
        assert_eq!(runs, ticks.div_ceil(budget), "budget {budget}");
        let network = world.get::<GwrNetwork<f64>>(entity).expect("network");
        assert_eq!(network.network(), Some(&pure), "budget {budget}");
        let stream = world.get::<TrainingStream<f64>>(entity).expect("stream");
        assert_eq!(
            stream.history(),
            pure_history(params, &samples, 2),
            "budget {budget}"
        );
    }
}

/// The epoch figures of training `params` on `samples` without a World.
fn pure_history(
    params: GwrParams,
    samples: &Samples<f64>,
    epochs: usize,
) -> Vec<affcore_gwr::EpochStats> {
    let config = TrainConfig {
        epochs,
        ..TrainConfig::default()
    };
    train(params, 0, samples, &config, |_| {})
        .expect("trains")
        .1
}

#[test]
fn a_network_without_input_does_not_step() {
    init_pools();
    let mut world = stream_world(1);
    let mut schedule = test_schedule();
    let samples = Arc::new(data("gwr-blobs.csv"));
    let entity = spawn_stream(&mut world, GwrParams::reference(), &samples, 1);
    for _ in 0..100 {
        schedule.run(&mut world);
    }
    assert_eq!(
        world
            .get::<TrainingStream<f64>>(entity)
            .expect("stream")
            .steps(),
        100
    );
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
}

#[test]
fn a_refused_row_stops_batch_training_naming_the_network_and_row() {
    init_pools();
    // Row 7 of the data is not a number: the stream learns rows 0 to 6,
    // writes a fault naming the row and stays on it.
    let mut values = data("gwr-blobs.csv").values()[..2 * 40].to_vec();
    values[2 * 7 + 1] = f64::NAN;
    let samples = Arc::new(Samples::new(2, values).expect("rows"));
    let mut world = stream_world(16);
    let mut schedule = test_schedule();
    let entity = spawn_stream(&mut world, GwrParams::reference(), &samples, 1);
    for _ in 0..2 {
        schedule.run(&mut world);
        let faults: Vec<Fault> = world.resource_mut::<Messages<Fault>>().drain().collect();
        assert_eq!(faults.len(), 1, "{faults:?}");
        assert_eq!(faults[0].at, FaultSite::Network(entity));
        assert!(
            matches!(
                faults[0].error,
                FaultError::Row {
                    row: 7,
                    error: GwrError::NonFinite { index: 1, .. }
                }
            ),
            "{:?}",
            faults[0].error
        );
        let stream = world.get::<TrainingStream<f64>>(entity).expect("stream");
        assert_eq!(stream.steps(), 7);
    }
    // The runner stops with the network and the row named.
    let job = TrainJob {
        name: "memory".into(),
        params: GwrParams::reference(),
        label_dim: 0,
        data: samples,
        config: TrainConfig::default(),
    };
    let error = train_in_world(vec![job.clone()], |_, _| {}).expect_err("refused");
    assert!(
        matches!(&error, TrainingError::Fault { network, .. } if network == "memory"),
        "{error:?}"
    );
    let message = format!("{error:#}");
    assert!(
        message.contains("network `memory`") && message.contains("row 7 of its data set"),
        "{message}"
    );
    // A progress callback that stops the training gets its own error back.
    let clean = TrainJob {
        data: Arc::new(
            Samples::new(2, data("gwr-blobs.csv").values()[..2 * 40].to_vec()).expect("rows"),
        ),
        ..job
    };
    let stopped = train_in_world_until(vec![clean], |_, _| Err("a deadline")).expect_err("stops");
    assert!(
        matches!(stopped, TrainingError::Stopped("a deadline")),
        "{stopped:?}"
    );
}
