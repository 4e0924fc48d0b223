//! Batch training of networks inside a World.
//!
//! Each network becomes an entity with a [`TrainingStream`]; each run of
//! the GWR step schedule advances every stream by its budget of samples
//! ([`StreamBudget`]) until every stream is done, and the neurons become
//! entities as they are inserted. Networks train side by side
//! and independently, so a network's result does not depend on what trains
//! beside it nor on the thread count.

use crate::error::ExperimentError;
use std::sync::Arc;

use affcore_components::ecs::{GwrNetwork, NetworkName, TrainingStream};
use affcore_components::fault::Fault;
use affcore_gwr::Real;
use affcore_gwr::{EpochOrder, EpochStats, GwrParams, Network, Samples, TrainConfig, seed_network};
use affcore_systems::gwr::StreamBudget;
use affcore_systems::gwr_step_schedule;
use anyhow::Result;
use bevy_ecs::message::Messages;
use bevy_ecs::world::World;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Refuses a training of `epochs` epochs on `samples` samples of `dim`
/// values (with at most `max_nodes` neurons) that the process could not
/// keep each epoch's figures of, or whose nearest-neuron searches would
/// take more than [`crate::resources::MAX_MULTIPLY_ADDS`] (taking the
/// network as large as `max_nodes`, or as the data when unlimited).
/// `field` names the setting in the error.
pub fn check_training(
    field: &str,
    epochs: usize,
    samples: usize,
    dim: usize,
    max_nodes: Option<usize>,
) -> Result<(), crate::error::SettingError> {
    use crate::resources::{check_memory, check_work, product};
    check_memory(
        field,
        epochs as u128,
        epochs as u128,
        std::mem::size_of::<EpochStats>() as u128,
    )?;
    let neurons = max_nodes.unwrap_or(samples).max(2);
    check_work(
        field,
        epochs as u128,
        product(&[samples, epochs, neurons, dim]),
    )
}
/// One network to train.
#[derive(Clone, Debug)]
pub struct TrainJob<F> {
    /// The network's name.
    pub name: String,
    /// Its parameters.
    pub params: GwrParams,
    /// Label length per neuron (0 = none).
    pub label_dim: usize,
    /// Its data.
    pub data: Arc<Samples<F>>,
    /// Epochs, order and seed.
    pub config: TrainConfig,
}

/// A trained network and its figures.
#[derive(Debug)]
pub struct Trained<F: Real> {
    /// The network's name.
    pub name: String,
    /// The map.
    pub network: Network<F>,
    /// One entry per epoch.
    pub history: Vec<EpochStats>,
    /// Mean distance of each sample to the nearest weight after training.
    pub qe: f64,
    /// Samples per epoch.
    pub samples: usize,
}

impl<F: Real> Trained<F> {
    /// Mean BMU distance over the last epoch.
    pub fn qe_train(&self) -> f64 {
        self.history.last().map_or(f64::NAN, |s| s.qe_train)
    }

    /// Its size and errors, as `affcore gwr train --json` prints them.
    pub fn figures(&self) -> TrainFigures {
        TrainFigures {
            neurons: self.network.len(),
            edges: self.network.edge_count(),
            qe_train: self.qe_train(),
            qe: self.qe,
        }
    }
}

/// A trained network's size and errors (`affcore gwr train --json`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainFigures {
    /// Neurons.
    pub neurons: usize,
    /// Edges.
    pub edges: usize,
    /// Mean BMU distance over the last epoch.
    pub qe_train: f64,
    /// Mean distance of each sample to the nearest weight after training.
    pub qe: f64,
}

/// Mean Euclidean distance of each sample to its nearest neuron weight,
/// computed in parallel and summed in sample order (deterministic).
pub fn quantization_error<F: Real>(net: &Network<F>, data: &Samples<F>) -> f64 {
    let distances: Vec<f64> = data
        .values()
        .par_chunks(data.dim())
        .map(|x| net.nearest_weight(x).1.to_f64())
        .collect();
    distances.iter().sum::<f64>() / data.len() as f64
}

/// Why training in a World stopped. `E` is the progress callback's error
/// ([`train_in_world_until`]); [`train_in_world`]'s cannot fail.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrainingError<E = std::convert::Infallible> {
    /// A network cannot be seeded from its data (fewer than two samples,
    /// or too few distinct ones).
    #[error("network `{network}`: {error}")]
    Seed {
        /// The network's name.
        network: String,
        /// Why.
        error: affcore_gwr::TrainError,
    },
    /// A learning step met a value that it cannot learn (a non-finite or
    /// overflowing feature, with its row).
    #[error("network `{network}`: {error}")]
    Fault {
        /// The network's name.
        network: String,
        /// What the step met.
        error: affcore_components::fault::FaultError,
    },
    /// The progress callback stopped the training with its error.
    #[error("{0}")]
    Stopped(E),
    /// The World lost what it was given: a bug in the engine.
    #[error("the training World is broken: {0}")]
    Internal(String),
}

/// Trains every job in one World. `on_progress(done, total)` is called
/// every few thousand ticks, counted in samples.
pub fn train_in_world<F: Real>(
    jobs: Vec<TrainJob<F>>,
    mut on_progress: impl FnMut(u64, u64),
) -> Result<Vec<Trained<F>>, TrainingError> {
    train_in_world_until(jobs, |done, total| {
        on_progress(done, total);
        Ok(())
    })
}

/// [`train_in_world`] with a progress callback that may stop the training:
/// its error (an interrupt, a deadline) ends the run and is returned as
/// [`TrainingError::Stopped`].
pub fn train_in_world_until<F: Real, E>(
    jobs: Vec<TrainJob<F>>,
    mut on_progress: impl FnMut(u64, u64) -> Result<(), E>,
) -> Result<Vec<Trained<F>>, TrainingError<E>> {
    let mut world = World::new();
    world.init_resource::<Messages<Fault>>();
    world.init_resource::<StreamBudget>();
    let mut entities = Vec::with_capacity(jobs.len());
    let mut total = 0u64;
    for job in jobs {
        let mut order = EpochOrder::new(job.data.len(), job.config.shuffle, job.config.seed);
        let net = seed_network(
            job.params,
            job.label_dim,
            &job.data,
            &mut order,
            job.config.seeding,
        )
        .map_err(|error| TrainingError::Seed {
            network: job.name.clone(),
            error,
        })?;
        total =
            total.saturating_add((job.config.epochs as u64).saturating_mul(job.data.len() as u64));
        let entity = world
            .spawn((
                NetworkName(job.name),
                GwrNetwork::from_network(net),
                TrainingStream::new(job.data, job.config.epochs, order),
            ))
            .id();
        entities.push(entity);
    }
    let mut schedule = gwr_step_schedule::<F>();
    schedule
        .initialize(&mut world)
        .map_err(|e| TrainingError::Internal(format!("building the GWR schedule: {e}")))?;
    let mut streams = world.query::<&TrainingStream<F>>();
    loop {
        schedule.run(&mut world);
        let fault = world.resource_mut::<Messages<Fault>>().drain().next();
        if let Some(fault) = fault {
            let network = world
                .get::<NetworkName>(fault.at.entity())
                .map_or_else(String::new, |n| n.0.clone());
            return Err(TrainingError::Fault {
                network,
                error: fault.error,
            });
        }
        let done: u64 = streams.iter(&world).map(TrainingStream::steps).sum();
        on_progress(done, total).map_err(TrainingError::Stopped)?;
        if streams.iter(&world).all(TrainingStream::is_finished) {
            break;
        }
    }
    let vanished = |what: &str| TrainingError::Internal(format!("a {what} vanished"));
    let mut out = Vec::with_capacity(entities.len());
    for entity in entities {
        let mut e = world.entity_mut(entity);
        let name = e.take::<NetworkName>().map(|n| n.0).unwrap_or_default();
        let stream = e
            .take::<TrainingStream<F>>()
            .ok_or_else(|| vanished("training stream"))?;
        let network = e
            .take::<GwrNetwork<F>>()
            .and_then(GwrNetwork::into_network)
            .ok_or_else(|| vanished("network"))?;
        let qe = quantization_error(&network, &stream.data);
        out.push(Trained {
            name,
            network,
            history: stream.course.history,
            qe,
            samples: stream.data.len(),
        });
    }
    Ok(out)
}

/// Trains a network of one of the paper's models on `values` (rows of
/// `dim`), without a World, in file order for `epochs` epochs.
pub(crate) fn train_paper_model(
    model: affcore_gwr::PaperModel,
    dim: usize,
    values: Vec<f64>,
    epochs: usize,
) -> Result<Network<f32>> {
    let data = Samples::new(dim, values)?.convert::<f32>();
    let config = TrainConfig {
        epochs,
        ..TrainConfig::default()
    };
    let (network, _) = affcore_gwr::train(model.params(), 0, &data, &config, |_| {})?;
    Ok(network)
}

/// A Perception-GWR trained for `epochs` epochs on `samples` synthetic
/// features of people 0..`persons`, labelled by a readout fitted on the
/// next `persons` people (`samples` features, ridge 1e-3), without a World;
/// for tests and benchmarks (scenarios train it as a `features` network).
pub fn synthetic_perception(
    space: &affcore_components::perception::FeatureSpace,
    persons: u64,
    samples: usize,
    epochs: usize,
) -> Result<affcore_components::perception::PerceptionModel<f32>, ExperimentError> {
    use affcore_components::perception::{
        FEATURE_DIM, PerceptionModel, Readout, labelled_features,
    };
    use affcore_gwr::PaperModel;
    let (x, _) = labelled_features(space, 0, persons, samples, 1);
    let mut network = train_paper_model(PaperModel::PerceptionGwr, FEATURE_DIM, x, epochs)?;
    let (fx, fy) = labelled_features(space, persons, persons, samples, 2);
    let readout = Readout::fit(&fx, FEATURE_DIM, &fy, 1e-3)?;
    readout.label(&mut network);
    Ok(PerceptionModel { network, readout })
}
