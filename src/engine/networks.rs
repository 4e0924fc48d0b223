//! A scenario's networks, trained: the two waves of training in a World
//! (networks with data of their own, then networks that learn what a
//! trained one perceives), the readouts that label networks on features,
//! the lookups an experiment makes, and the figures and files of each
//! network.
//!
//! Runs are single precision: the sessions' networks are `f32`, as the
//! systems and the GPU search are. Double precision (the golden
//! comparisons) is `affcore gwr train --precision f64`.

use std::path::Path;
use std::sync::Arc;

use affcore_components::clips::generate_clips;
use affcore_components::perception::{
    FEATURE_DIM, FeatureSpace, PerceptionModel, Readout, labelled_features, perceive_clip,
};
use affcore_gwr::Real;
use affcore_gwr::{Network, ParamBase, Samples};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use crate::engine::scenario::StimulusSource;
use crate::engine::scenario::{PerceivedPlan, PlannedData, PlannedNetwork, ReadoutPlan};
use crate::engine::training::{TrainJob, Trained, TrainingError, train_in_world_until};
use crate::io::output::write_atomic;
use crate::learning::mccnn::perception::MediaPerception;

/// A trained network and, for networks on synthetic features, its readout
/// (its figures and the readout itself).
pub struct TrainedNetwork {
    /// The network, its history and its figures.
    pub trained: Trained<f32>,
    /// The readout that labels its neurons, if it was fitted here.
    pub readout: Option<(ReadoutSummary, Readout)>,
}

/// A scenario's networks in scenario order, each as planned and trained.
#[derive(Default)]
pub struct Networks {
    planned: Vec<PlannedNetwork>,
    trained: Vec<TrainedNetwork>,
}

/// A network that the run has not trained: the scenario does not name it,
/// or an experiment asked for it before the training.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("network `{name}` is not trained")]
#[non_exhaustive]
pub struct NotTrained {
    /// The network's name.
    pub name: String,
}

impl Networks {
    /// The trained network called `name`.
    pub fn get(&self, name: &str) -> Result<&TrainedNetwork, NotTrained> {
        self.planned
            .iter()
            .position(|p| p.name == name)
            .and_then(|i| self.trained.get(i))
            .ok_or_else(|| NotTrained {
                name: name.to_owned(),
            })
    }

    /// The network called `name` with its arousal-valence readout: a
    /// Perception-GWR.
    pub(crate) fn perception(&self, name: &str) -> Result<PerceptionModel<f32>> {
        let t = self.get(name)?;
        let readout = t
            .readout
            .as_ref()
            .map(|(_, r)| r.clone())
            .with_context(|| format!("network `{name}` has no readout"))?;
        Ok(PerceptionModel {
            network: t.trained.network.clone(),
            readout,
        })
    }

    /// Saves every network as `<name>.gwr.json` in `out` and returns their
    /// figures, in scenario order.
    pub(crate) fn save(&self, out: &Path) -> Result<Vec<NetworkSummary>> {
        let mut summaries = Vec::with_capacity(self.planned.len());
        for (p, t) in self.planned.iter().zip(&self.trained) {
            let file = format!("{}.gwr.json", p.name);
            affcore_gwr::file::save(&t.trained.network, &out.join(&file))?;
            let prototype_arousal = match p.data {
                PlannedData::Perceived(_) => Some(arousal_range(&t.trained.network)),
                PlannedData::Samples(_) | PlannedData::Media(_) | PlannedData::Saved(..) => None,
            };
            summaries.push(NetworkSummary {
                readout: t.readout.as_ref().map(|(summary, _)| summary.clone()),
                prototype_arousal,
                ..summarise(&t.trained, p, file)
            });
        }
        Ok(summaries)
    }
}

/// A network loaded from its file, as trained networks are kept (no
/// history, no training error, no samples).
fn loaded(name: &str, network: &Network<f32>) -> TrainedNetwork {
    TrainedNetwork {
        trained: Trained {
            name: name.to_owned(),
            network: network.clone(),
            history: Vec::new(),
            qe: f64::NAN,
            samples: 0,
        },
        readout: None,
    }
}

/// Trains the planned networks in a World, in two waves: networks with
/// data of their own (samples, or the MCCNN features of `media`), then
/// networks that learn what a wave-1 network perceives. Networks on
/// features get their readouts, written to `out`.
pub(crate) fn train(
    planned: Vec<PlannedNetwork>,
    media: Option<&MediaPerception>,
    out: &Path,
    progress: bool,
) -> Result<Networks> {
    let media_ref = || media.context("the scenario has no `[media]` section");
    let mut done: Vec<Option<TrainedNetwork>> = (0..planned.len()).map(|_| None).collect();
    for wave in 0..2 {
        let mut indices = Vec::new();
        let mut jobs = Vec::new();
        for (i, p) in planned.iter().enumerate() {
            match (&p.data, wave) {
                (PlannedData::Samples(data), 0) => jobs.push(job(p, data)),
                (PlannedData::Saved(network, _), 0) => {
                    done[i] = Some(loaded(&p.name, network));
                    continue;
                }
                (PlannedData::Media(split), 0) => {
                    let data = media_ref()?.samples(*split)?;
                    if data.len() < 2 {
                        anyhow::bail!(
                            "network `{}`: the {split:?} split of the media holds {} chunks; \
                             a map needs at least 2",
                            p.name,
                            data.len()
                        );
                    }
                    jobs.push(job(p, &data));
                }
                (PlannedData::Perceived(plan), 1) => {
                    let through = planned
                        .iter()
                        .zip(&done)
                        .find(|(q, _)| q.name == plan.through)
                        .and_then(|(_, t)| t.as_ref())
                        .map(|t| &t.trained.network)
                        .with_context(|| format!("network `{}` is not trained", plan.through))?;
                    let data = match plan.spec.source {
                        StimulusSource::Generated => perceived_samples(plan, through),
                        StimulusSource::Media => {
                            perceived_media_samples(plan, media_ref()?, through)
                        }
                    }
                    .with_context(|| format!("network `{}`: perceiving clips", p.name))?;
                    jobs.push(job(p, &data));
                }
                _ => continue,
            }
            indices.push(i);
        }
        if jobs.is_empty() {
            continue;
        }
        let bar = crate::engine::progress::bar(progress, "samples");
        let trained = train_in_world_until(jobs, |done, total| {
            bar.set_length(total);
            bar.set_position(done);
            crate::stop::check()
        })
        .map_err(|e| match e {
            TrainingError::Stopped(stopped) => anyhow::Error::from(stopped),
            e => e.into(),
        })?;
        bar.finish_and_clear();
        for (i, mut t) in indices.into_iter().zip(trained) {
            let p = &planned[i];
            let readout = match (&p.readout, &p.data) {
                (Some(plan), _) => Some(
                    label_with_readout(&mut t.network, plan, t.samples, out, &t.name)
                        .with_context(|| format!("network `{}`: fitting its readout", t.name))?,
                ),
                (None, PlannedData::Media(_)) => {
                    let m = media_ref()?;
                    let test = &m.results.test[0];
                    Some(save_readout(
                        &mut t.network,
                        m.readout.clone(),
                        [test.ccc_arousal, test.ccc_valence],
                        out,
                        &t.name,
                    )?)
                }
                (None, _) => None,
            };
            done[i] = Some(TrainedNetwork {
                trained: t,
                readout,
            });
        }
    }
    let trained = planned
        .iter()
        .zip(done)
        .map(|(p, t)| t.with_context(|| format!("network `{}` was not trained", p.name)))
        .collect::<Result<_>>()?;
    Ok(Networks { planned, trained })
}

/// The figures of one trained network, as `summary.json` stores them.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct NetworkSummary {
    /// Name.
    pub name: String,
    /// Base preset or model.
    pub base: ParamBase,
    /// K.
    pub contexts: usize,
    /// Epochs run.
    pub epochs: usize,
    /// Samples per epoch.
    pub samples: usize,
    /// Neurons after training.
    pub neurons: usize,
    /// Edges after training.
    pub edges: usize,
    /// Mean BMU distance over the last epoch (none for a loaded network).
    pub qe_train: Option<f64>,
    /// Mean distance of each sample to its nearest weight after training
    /// (none for a loaded network).
    pub qe: Option<f64>,
    /// Neurons after each epoch.
    pub neurons_per_epoch: Vec<usize>,
    /// The saved network it was loaded from (`data.network`), instead of
    /// trained.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loaded: Option<String>,
    /// The saved network, relative to the output folder.
    pub file: String,
    /// The readout that labels the neurons, for networks on synthetic features.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub readout: Option<ReadoutSummary>,
    /// Prototype arousal, for networks on perceived clips.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub prototype_arousal: Option<ArousalSummary>,
}

/// How the arousal of a network's prototypes (weight row 0) is spread.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct ArousalSummary {
    /// Lowest prototype arousal.
    pub min: f64,
    /// Highest prototype arousal.
    pub max: f64,
    /// Share of prototypes with arousal above 0.3 (the paper's excitatory core).
    pub above_0_3: f64,
    /// Share of prototypes with arousal below 0.05 (the paper's inhibitory core).
    pub below_0_05: f64,
}

/// A fitted readout and its held-out quality.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ReadoutSummary {
    /// Concordance of predicted and true arousal on people not seen in fitting.
    pub ccc_arousal: f64,
    /// The same for valence.
    pub ccc_valence: f64,
    /// The saved readout, relative to the output folder.
    pub file: String,
}

/// A readout file (`<network>.readout.json`): the 2 x dim weights and the
/// biases, with the held-out concordance they reached.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReadoutFile {
    /// `affcore-readout`.
    pub format: String,
    /// Feature dimensions.
    pub dim: usize,
    /// The arousal row, then the valence row.
    pub weights: Vec<f64>,
    /// Arousal and valence biases.
    pub bias: [f64; 2],
    /// Held-out concordance of the arousal read out.
    pub ccc_arousal: f64,
    /// Held-out concordance of the valence read out.
    pub ccc_valence: f64,
}

/// Fits the readout of a synthetic-feature network, labels its neurons with
/// it, and saves it.
fn label_with_readout<F: Real>(
    network: &mut Network<F>,
    plan: &ReadoutPlan,
    samples: usize,
    out: &Path,
    name: &str,
) -> Result<(ReadoutSummary, Readout)> {
    let space = FeatureSpace::new(plan.space_seed);
    let fit_n = samples.clamp(4000, 8000);
    let (x, y) = labelled_features(&space, plan.persons, plan.persons, fit_n, plan.seed);
    let readout = Readout::fit(&x, FEATURE_DIM, &y, 1e-3)?;
    let (tx, ty) = labelled_features(&space, 2 * plan.persons, 8, 2000, plan.seed ^ 1);
    let ccc = readout.concordance(&tx, &ty)?;
    save_readout(network, readout, ccc, out, name)
}

/// Labels the neurons of `network` with `readout` and saves the readout
/// with its held-out concordance `[ccc_arousal, ccc_valence]`.
fn save_readout<F: Real>(
    network: &mut Network<F>,
    readout: Readout,
    [ccc_arousal, ccc_valence]: [f64; 2],
    out: &Path,
    name: &str,
) -> Result<(ReadoutSummary, Readout)> {
    readout.label(network);
    let file = format!("{name}.readout.json");
    let json = serde_json::to_vec(&ReadoutFile {
        format: "affcore-readout".into(),
        dim: readout.dim(),
        weights: readout.weights.clone(),
        bias: readout.bias,
        ccc_arousal,
        ccc_valence,
    })?;
    let path = out.join(&file);
    write_atomic(&path, &json).with_context(|| format!("{}: cannot write", path.display()))?;
    Ok((
        ReadoutSummary {
            ccc_arousal,
            ccc_valence,
            file,
        },
        readout,
    ))
}

fn job<F: Real>(p: &PlannedNetwork, data: &Samples<f64>) -> TrainJob<F> {
    TrainJob {
        name: p.name.clone(),
        params: p.params,
        label_dim: 0,
        data: Arc::new(data.convert()),
        config: p.config,
    }
}

/// The 2-d samples of perceived clips: the winner labels of every chunk.
fn perceived_samples<F: Real>(plan: &PerceivedPlan, through: &Network<F>) -> Result<Samples<f64>> {
    let spec = &plan.spec;
    let space = Arc::new(FeatureSpace::new(plan.space_seed));
    let clips = generate_clips(
        spec.clips,
        spec.arousal,
        spec.chunks,
        crate::engine::persons::PERCEIVED_CLIPS,
        plan.seed,
    );
    let mut values = Vec::with_capacity(spec.clips * spec.chunks * spec.winners * 2);
    for (i, clip) in clips.iter().enumerate() {
        let seed = affcore_components::synth::derive_seed(plan.seed, &format!("clip-{i}"));
        for av in perceive_clip(&space, clip, through, spec.winners, seed) {
            values.extend(av);
        }
    }
    Ok(Samples::new(2, values)?)
}

/// The 2-d samples of recorded clips of the band (the `[media]` clips of
/// the train and validation splits) perceived through `through`: the
/// winner labels of every chunk.
fn perceived_media_samples<F: Real>(
    plan: &PerceivedPlan,
    media: &MediaPerception,
    through: &Network<F>,
) -> Result<Samples<f64>> {
    use crate::learning::mccnn::DataSplit;
    use affcore_components::perception::{RecordedSource, perceive_source};
    let spec = &plan.spec;
    let clips = media.pick(
        &[DataSplit::Train, DataSplit::Validation],
        spec.arousal,
        spec.clips,
        plan.seed,
    );
    if clips.is_empty() {
        anyhow::bail!(
            "no media clip of the train and validation splits has an arousal in the band {:?}",
            spec.arousal
        );
    }
    let mut values = Vec::new();
    for clip in clips {
        let mut source = RecordedSource::new(clip.features.clone(), plan.seed, 0.0);
        for av in perceive_source(&mut source, through, spec.winners) {
            values.extend(av);
        }
    }
    Ok(Samples::new(2, values)?)
}

/// The spread of arousal (weight row 0, value 0) over the neurons.
fn arousal_range<F: Real>(net: &Network<F>) -> ArousalSummary {
    let arousal: Vec<f64> = (0..net.len() as u32)
        .map(|i| net.weight(i)[0].to_f64())
        .collect();
    let share = |keep: &dyn Fn(f64) -> bool| {
        arousal.iter().filter(|&&a| keep(a)).count() as f64 / arousal.len() as f64
    };
    ArousalSummary {
        min: arousal.iter().copied().fold(f64::INFINITY, f64::min),
        max: arousal.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        above_0_3: share(&|a| a > 0.3),
        below_0_05: share(&|a| a < 0.05),
    }
}

fn summarise<F: Real>(t: &Trained<F>, p: &PlannedNetwork, file: String) -> NetworkSummary {
    NetworkSummary {
        name: t.name.clone(),
        base: p.base,
        contexts: p.params.contexts,
        epochs: t.history.len(),
        samples: t.samples,
        neurons: t.network.len(),
        edges: t.network.edge_count(),
        qe_train: Some(t.qe_train()).filter(|_| !t.history.is_empty()),
        qe: Some(t.qe).filter(|_| t.samples > 0),
        neurons_per_epoch: t.history.iter().map(|h| h.neurons).collect(),
        loaded: match &p.data {
            PlannedData::Saved(_, file) => Some(file.display().to_string()),
            _ => None,
        },
        file,
        readout: None,
        prototype_arousal: None,
    }
}
