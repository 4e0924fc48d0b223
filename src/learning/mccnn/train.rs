//! Training and evaluating the MCCNN.
//!
//! Mean squared error on (arousal, valence), Adam (Kingma and Ba; beta
//! 0.9 / 0.999, epsilon 1e-8, bias-corrected) on the parameters as plain
//! arrays, minibatches of the training split's chunks in an order drawn
//! from the seed and the epoch, and modality dropout: a chunk with both
//! modalities loses its face or its voice with probability
//! `modality-dropout` (half each), so that either channel alone still reads
//! affect. After every epoch the validation split's CCC is measured and the
//! parameters with the best mean of the two CCCs are kept; a checkpoint
//! with everything needed to go on (parameters, Adam moments, the best so
//! far, the history) is written. The shuffles and dropouts of an epoch
//! depend only on the seed and the epoch, and the Flex backend runs on one
//! thread, so a run resumed from a checkpoint ends with the same model as
//! one that never stopped.

use crate::error::{PathError, SettingError, refuse};
use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::prelude::*;
use burn::tensor::TensorData;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

use affcore_components::perception::unit;
use affcore_components::stats::ccc;
use affcore_components::synth::derive_seed;

use super::data::{ChunkInputs, DataError, DataSplit, Dataset, SplitBy, split};
use super::file::{
    Checkpoint, FileKind, Header, Model, ModelFileError, TrainingInfo, VERSION, load_checkpoint,
    save_checkpoint, save_model,
};
use super::network::{Architecture, Batch, Net, Normalisation, values};

/// Training settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct MccnnConfig {
    /// Filter counts.
    #[serde(default)]
    pub architecture: Architecture,
    /// Passes over the training split.
    #[serde(default = "epochs")]
    pub epochs: usize,
    /// Chunks per minibatch.
    #[serde(default = "batch")]
    pub batch: usize,
    /// Adam's learning rate.
    #[serde(default = "learning_rate")]
    pub learning_rate: f64,
    /// Probability that a chunk with both modalities loses one of them.
    #[serde(default = "modality_dropout")]
    pub modality_dropout: f64,
    /// Seed of the initial weights, the split, the shuffles and dropouts.
    #[serde(default)]
    pub seed: u64,
    /// Whether the split divides clips or actors.
    #[serde(default)]
    pub split_by: SplitBy,
}

fn epochs() -> usize {
    30
}
fn batch() -> usize {
    32
}
fn learning_rate() -> f64 {
    1e-3
}
fn modality_dropout() -> f64 {
    0.3
}

impl Default for MccnnConfig {
    fn default() -> Self {
        MccnnConfig {
            architecture: Architecture::default(),
            epochs: epochs(),
            batch: batch(),
            learning_rate: learning_rate(),
            modality_dropout: modality_dropout(),
            seed: 0,
            split_by: SplitBy::Clip,
        }
    }
}

/// Why the MCCNN cannot be trained, evaluated or read out. Each message
/// names the file or folder and the setting at fault.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MccnnError {
    /// A stop was asked for (SIGTERM, SIGINT); the last epoch's checkpoint
    /// is whole, and `--resume` continues from it.
    #[error("the training stopped after its last checkpoint")]
    Stopped(#[from] crate::stop::Stopped),
    /// A setting out of range.
    #[error(transparent)]
    Setting(#[from] SettingError),
    /// The data folder cannot be read.
    #[error(transparent)]
    Data(#[from] DataError),
    /// A model or checkpoint file cannot be read or written.
    #[error(transparent)]
    File(#[from] ModelFileError),
    /// The data do not fit what is asked: too few clips to split, a split
    /// without chunks, data or settings other than a checkpoint's or a
    /// model's.
    #[error("{}: {message}", path.display())]
    Mismatch {
        /// The data folder or the checkpoint.
        path: PathBuf,
        /// What does not fit.
        message: String,
    },
    /// The training loss is no longer finite.
    #[error("epoch {epoch}: the training loss is {loss}; lower `learning-rate` ({learning_rate})")]
    Diverged {
        /// The epoch (1-based).
        epoch: usize,
        /// The loss.
        loss: f64,
        /// The learning rate used.
        learning_rate: f64,
    },
    /// The backend's device cannot be used.
    #[error("--backend wgpu: {message}")]
    Device {
        /// Why.
        message: String,
    },
    /// A score cannot be computed from the predictions.
    #[error("{what}")]
    Score {
        /// The score.
        what: &'static str,
        /// Why.
        #[source]
        source: affcore_components::stats::StatsError,
    },
    /// An output file cannot be written.
    #[error(transparent)]
    Io(#[from] PathError),
}

fn mismatch(path: &Path, message: String) -> MccnnError {
    MccnnError::Mismatch {
        path: path.to_owned(),
        message,
    }
}

type Result<T, E = MccnnError> = std::result::Result<T, E>;

impl MccnnConfig {
    /// Checks every field; errors name it.
    pub fn validate(&self) -> Result<(), SettingError> {
        self.architecture.validate().map_err(|e| {
            SettingError::invalid("architecture", format!("field `architecture`: {e}"))
        })?;
        if self.epochs == 0 || self.epochs > 100_000 {
            refuse!(
                "epochs",
                "field `epochs` = {}: must lie in 1..=100000",
                self.epochs
            );
        }
        if self.batch == 0 || self.batch > 4096 {
            refuse!(
                "batch",
                "field `batch` = {}: must lie in 1..=4096",
                self.batch
            );
        }
        if !(self.learning_rate > 0.0 && self.learning_rate <= 1.0) {
            refuse!(
                "learning-rate",
                "field `learning-rate` = {}: must lie in (0, 1]",
                self.learning_rate
            );
        }
        if !(0.0..=1.0).contains(&self.modality_dropout) {
            refuse!(
                "modality-dropout",
                "field `modality-dropout` = {}: must lie in [0, 1]",
                self.modality_dropout
            );
        }
        Ok(())
    }
}

/// One epoch of training.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct EpochRecord {
    /// 1-based.
    pub epoch: usize,
    /// Mean training loss (MSE over arousal and valence).
    pub loss: f64,
    /// Validation CCC (arousal, valence).
    pub validation: [f64; 2],
}

/// CCC of predictions against labels, with what they were measured on.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scores {
    /// CCC of arousal.
    pub ccc_arousal: f64,
    /// CCC of valence.
    pub ccc_valence: f64,
    /// Clips.
    pub clips: usize,
    /// 500 ms chunks.
    pub chunks: usize,
}

impl Scores {
    /// Mean of the two CCCs.
    pub fn mean(&self) -> f64 {
        0.5 * (self.ccc_arousal + self.ccc_valence)
    }
}

/// Which modalities the network is given.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Modalities {
    /// Face and voice (what the chunk has).
    #[default]
    Both,
    /// The face channel alone.
    Face,
    /// The audio channel alone.
    Audio,
}

/// Which burn backend the network runs on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Backend {
    /// Flex, burn's pure-Rust CPU backend, on one thread: the same numbers
    /// on every machine.
    #[default]
    Cpu,
    /// burn's wgpu backend (a build with the `mccnn-wgpu` feature): the
    /// default adapter (`CUBECL_WGPU_DEFAULT_DEVICE` picks another). Its
    /// kernels sum in another order than the CPU's, so its models are close
    /// to, not bit-identical with, the CPU's.
    Wgpu,
}

impl Backend {
    /// The backend's device (without autodiff). The wgpu device is probed
    /// with a small computation, so that a machine without an adapter gets
    /// an error here rather than a panic later.
    pub fn device(self) -> Result<Device> {
        match self {
            Backend::Cpu => Ok(Device::flex()),
            Backend::Wgpu => wgpu_device(),
        }
    }
}

#[cfg(feature = "mccnn-wgpu")]
fn wgpu_device() -> Result<Device> {
    let probe = std::panic::catch_unwind(|| {
        let device = Device::wgpu(burn::tensor::DeviceKind::DefaultDevice);
        let t = Tensor::<1>::from_data(TensorData::new(vec![1.0f32, 2.0], [2]), &device);
        let sum = values(t.clone().sum());
        (device, sum)
    });
    match probe {
        Ok((device, sum)) if sum.first() == Some(&3.0) => Ok(device),
        Ok((_, sum)) => Err(MccnnError::Device {
            message: format!("the adapter computed 1 + 2 = {sum:?}"),
        }),
        Err(_) => Err(MccnnError::Device {
            message: "no usable wgpu adapter (see the message above)".to_owned(),
        }),
    }
}

#[cfg(not(feature = "mccnn-wgpu"))]
fn wgpu_device() -> Result<Device> {
    Err(MccnnError::Device {
        message: "this build has no burn wgpu backend (build with `--features mccnn-wgpu`)"
            .to_owned(),
    })
}

/// The network ready for inference.
pub struct Mccnn {
    /// The model it was built from.
    pub model: Model,
    net: Net,
    device: Device,
}

/// Features and affect of a list of chunks.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Predictions {
    /// Row-major `n` x 200 fused features.
    pub features: Vec<f32>,
    /// Arousal-valence per chunk.
    pub affect: Vec<[f32; 2]>,
}

/// Chunks per inference batch.
const INFERENCE_BATCH: usize = 64;

impl Mccnn {
    /// The model's network on the CPU.
    pub fn new(model: Model) -> Mccnn {
        Mccnn::on(model, &Device::flex())
    }

    /// The model's network on `device` (one without autodiff).
    pub fn on(model: Model, device: &Device) -> Mccnn {
        let net = Net::new(model.header.architecture, &model.params, device, false);
        Mccnn {
            model,
            net,
            device: device.clone(),
        }
    }

    /// The output layer as a readout of the fused features.
    pub fn readout(&self) -> affcore_components::perception::Readout {
        super::network::readout(&self.model.header.architecture, &self.model.params)
    }

    /// Features and affect of raw chunks (normalised here), batch by batch.
    pub fn predict<'a>(
        &self,
        chunks: impl IntoIterator<Item = (Option<&'a [f32]>, Option<&'a [f32]>)>,
    ) -> Predictions {
        let norm = self.model.header.normalisation;
        let mut out = Predictions::default();
        let mut batch = Batch::default();
        let flush = |batch: &mut Batch, out: &mut Predictions| {
            if batch.is_empty() {
                return;
            }
            let f = self.net.forward(batch, &self.device);
            out.features.extend(values(f.features));
            out.affect
                .extend(values(f.affect).chunks_exact(2).map(|p| [p[0], p[1]]));
            *batch = Batch::default();
        };
        for (face, audio) in chunks {
            batch.push(face, audio, &norm);
            if batch.len() == INFERENCE_BATCH {
                flush(&mut batch, &mut out);
            }
        }
        flush(&mut batch, &mut out);
        out
    }

    /// Predictions for chunks of a data set, with the given modalities.
    pub fn predict_chunks(&self, chunks: &[&ChunkInputs], modalities: Modalities) -> Predictions {
        self.predict(chunks.iter().map(|c| {
            let face = c.face.as_deref();
            let audio = c.audio.as_deref();
            match modalities {
                Modalities::Both => (face, audio),
                Modalities::Face => (face, None),
                Modalities::Audio => (None, audio),
            }
        }))
    }
}

/// The CCC of predictions for `chunks` of `data`.
pub(crate) fn scores(
    data: &Dataset,
    chunks: &[&ChunkInputs],
    predicted: &[[f32; 2]],
) -> Result<Scores> {
    let column = |k: usize| -> (Vec<f64>, Vec<f64>) {
        chunks
            .iter()
            .zip(predicted)
            .map(|(c, p)| (f64::from(data.label(c)[k]), f64::from(p[k])))
            .unzip()
    };
    let (ya, pa) = column(0);
    let (yv, pv) = column(1);
    let mut clips: Vec<usize> = chunks.iter().map(|c| c.clip).collect();
    clips.dedup();
    Ok(Scores {
        ccc_arousal: ccc(&pa, &ya).map_err(|source| MccnnError::Score {
            what: "CCC of arousal",
            source,
        })?,
        ccc_valence: ccc(&pv, &yv).map_err(|source| MccnnError::Score {
            what: "CCC of valence",
            source,
        })?,
        clips: clips.len(),
        chunks: chunks.len(),
    })
}

/// The clip indices of each split (train, validation, test) a training
/// configuration makes of `data`.
pub fn config_split(data: &Dataset, config: &MccnnConfig) -> [Vec<usize>; 3] {
    split(
        &data.clips,
        derive_seed(config.seed, "split"),
        config.split_by,
    )
}

/// The chunks of a split, in data order.
pub fn split_chunks<'a>(
    data: &'a Dataset,
    config: &MccnnConfig,
    which: DataSplit,
) -> Vec<&'a ChunkInputs> {
    let parts = config_split(data, config);
    let mut member = vec![false; data.clips.len()];
    let chosen: Vec<usize> = match which {
        DataSplit::Train => parts[0].clone(),
        DataSplit::Validation => parts[1].clone(),
        DataSplit::Test => parts[2].clone(),
        DataSplit::All => (0..data.clips.len()).collect(),
    };
    for c in chosen {
        member[c] = true;
    }
    data.chunks.iter().filter(|c| member[c.clip]).collect()
}

/// Adam on plain arrays.
struct Adam {
    lr: f64,
    m: Vec<Vec<f32>>,
    v: Vec<Vec<f32>>,
    t: u64,
}

impl Adam {
    const B1: f64 = 0.9;
    const B2: f64 = 0.999;
    const EPS: f64 = 1e-8;

    fn step(&mut self, params: &mut [Vec<f32>], grads: &[Option<Vec<f32>>]) {
        self.t += 1;
        let c1 = 1.0 - Self::B1.powf(self.t as f64);
        let c2 = 1.0 - Self::B2.powf(self.t as f64);
        let (b1, b2) = (Self::B1 as f32, Self::B2 as f32);
        let step = (self.lr / c1) as f32;
        let c2 = c2 as f32;
        let eps = Self::EPS as f32;
        for (((p, g), m), v) in params
            .iter_mut()
            .zip(grads)
            .zip(&mut self.m)
            .zip(&mut self.v)
        {
            // A parameter no gradient reached (its channel was absent from
            // the whole batch) has a zero gradient: its moments still decay.
            let zeros;
            let g = match g {
                Some(g) => g.as_slice(),
                None => {
                    zeros = vec![0.0; p.len()];
                    zeros.as_slice()
                }
            };
            for (((p, &g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
                *m = b1 * *m + (1.0 - b1) * g;
                *v = b2 * *v + (1.0 - b2) * g * g;
                *p -= step * *m / ((*v / c2).sqrt() + eps);
            }
        }
    }
}

/// Mean and standard deviation of the present inputs of one modality.
fn moments<'a>(inputs: impl Iterator<Item = &'a [f32]>) -> [f32; 2] {
    let (mut n, mut s, mut q) = (0u64, 0.0f64, 0.0f64);
    for x in inputs {
        for &v in x {
            n += 1;
            s += f64::from(v);
            q += f64::from(v) * f64::from(v);
        }
    }
    if n == 0 {
        return [0.0, 1.0];
    }
    let mean = s / n as f64;
    let var = (q / n as f64 - mean * mean).max(0.0);
    let sd = var.sqrt();
    [mean as f32, if sd > 1e-6 { sd as f32 } else { 1.0 }]
}

/// The checkpoint file of a model path: `MODEL.checkpoint`.
pub fn checkpoint_path(model: &Path) -> PathBuf {
    let mut name = model.as_os_str().to_owned();
    name.push(".checkpoint");
    PathBuf::from(name)
}

/// What training did.
#[derive(Clone, Debug)]
pub struct TrainedMccnn {
    /// The model written.
    pub model: Model,
    /// The epoch training started from (0 when fresh).
    pub resumed_from: usize,
    /// Seconds spent in this call.
    pub seconds: f64,
    /// Training chunks.
    pub train_chunks: usize,
    /// Validation chunks.
    pub validation_chunks: usize,
    /// Held-out scores of the model.
    pub test: Scores,
}

/// Progress of training.
pub enum TrainProgress<'a> {
    /// Total minibatches of this call.
    Start(u64),
    /// One minibatch done.
    Batch,
    /// One epoch done.
    Epoch(&'a EpochRecord),
}

/// Trains on `data` on the CPU and writes the model to `out` (and its
/// checkpoint after every epoch). With `resume`, a checkpoint of the same
/// settings and data continues where it stopped.
pub fn train(
    data: &Dataset,
    config: &MccnnConfig,
    out: &Path,
    resume: bool,
    progress: impl FnMut(TrainProgress<'_>),
) -> Result<TrainedMccnn> {
    train_on(data, config, out, resume, &Device::flex(), progress)
}

/// [`train`] on `device` (one without autodiff; training adds it).
pub fn train_on(
    data: &Dataset,
    config: &MccnnConfig,
    out: &Path,
    resume: bool,
    base: &Device,
    mut progress: impl FnMut(TrainProgress<'_>),
) -> Result<TrainedMccnn> {
    config.validate()?;
    let started = Instant::now();
    let arch = config.architecture;
    let [train_set, val_set, test_set] = three_splits(data, config)?;
    let normalisation = Normalisation {
        face: moments(train_set.iter().filter_map(|c| c.face.as_deref())),
        audio: moments(train_set.iter().filter_map(|c| c.audio.as_deref())),
    };
    let ck_path = checkpoint_path(out);
    let mut state = starting_state(data, config, normalisation, &ck_path, resume)?;
    let resumed_from = state.header.training.epochs_done;
    let norm = state.header.normalisation;
    let labels: Vec<[f32; 2]> = train_set.iter().map(|c| data.label(c)).collect();
    let batches = train_set.len().div_ceil(config.batch) as u64;
    progress(TrainProgress::Start(
        batches * config.epochs.saturating_sub(resumed_from) as u64,
    ));
    let device = base.clone().autodiff();
    let mut adam = Adam {
        lr: config.learning_rate,
        m: std::mem::take(&mut state.m),
        v: std::mem::take(&mut state.v),
        t: state.header.training.steps,
    };
    for epoch in resumed_from..config.epochs {
        let mut rng =
            ChaCha8Rng::seed_from_u64(derive_seed(config.seed, &format!("mccnn-epoch-{epoch}")));
        let order = shuffled(train_set.len(), &mut rng);
        let mut loss_sum = 0.0;
        for idx in order.chunks(config.batch) {
            crate::stop::check()?;
            let (batch, target) = minibatch(idx, &train_set, &labels, config, &norm, &mut rng);
            let net = Net::new(arch, &state.params, &device, true);
            let f = net.forward(&batch, &device);
            let y = Tensor::<2>::from_data(TensorData::new(target, [idx.len(), 2]), &device);
            let loss = (f.affect - y).powf_scalar(2.0).mean();
            let grads = loss.backward();
            loss_sum += f64::from(values(loss.detach()).first().copied().unwrap_or(f32::NAN))
                * idx.len() as f64;
            let g: Vec<Option<Vec<f32>>> = net
                .params
                .iter()
                .map(|p| p.grad(&grads).map(values))
                .collect();
            adam.step(&mut state.params, &g);
            progress(TrainProgress::Batch);
        }
        let loss = loss_sum / train_set.len() as f64;
        if !loss.is_finite() {
            return Err(MccnnError::Diverged {
                epoch: epoch + 1,
                loss,
                learning_rate: config.learning_rate,
            });
        }
        let current = Mccnn::on(
            Model {
                header: state.header.clone(),
                params: state.params.clone(),
            },
            base,
        );
        let predicted = current.predict_chunks(&val_set, Modalities::Both);
        let val = scores(data, &val_set, &predicted.affect)?;
        let record = EpochRecord {
            epoch: epoch + 1,
            loss,
            validation: [val.ccc_arousal, val.ccc_valence],
        };
        end_epoch(&mut state, &mut adam, &record, val.mean(), &ck_path)?;
        progress(TrainProgress::Epoch(&record));
    }
    let mut header = state.header.clone();
    header.kind = FileKind::Model;
    let model = Model {
        header,
        params: state.best.clone(),
    };
    save_model(&model, out)?;
    let net = Mccnn::on(model.clone(), base);
    let predicted = net.predict_chunks(&test_set, Modalities::Both);
    let test = scores(data, &test_set, &predicted.affect)?;
    Ok(TrainedMccnn {
        model,
        resumed_from,
        seconds: started.elapsed().as_secs_f64(),
        train_chunks: train_set.len(),
        validation_chunks: val_set.len(),
        test,
    })
}

/// The training, validation and test chunks, none of them empty.
fn three_splits<'a>(data: &'a Dataset, config: &MccnnConfig) -> Result<[Vec<&'a ChunkInputs>; 3]> {
    let sets = [DataSplit::Train, DataSplit::Validation, DataSplit::Test]
        .map(|which| split_chunks(data, config, which));
    if sets.iter().any(Vec::is_empty) {
        return Err(mismatch(
            &data.dir,
            format!(
                "{} clips: need at least 3 {}s (60/20/20 split into train, validation and test)",
                data.clips.len(),
                match config.split_by {
                    SplitBy::Clip => "clip",
                    SplitBy::Actor => "actor",
                }
            ),
        ));
    }
    Ok(sets)
}

/// 0..n in the order of a Fisher-Yates shuffle drawn from `rng`.
fn shuffled(n: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..order.len()).rev() {
        let j = (unit(rng) * (i + 1) as f64) as usize;
        order.swap(i, j.min(i));
    }
    order
}

/// One minibatch of the training chunks `idx`: their inputs (with modality
/// dropout drawn from `rng`) and their labels.
fn minibatch(
    idx: &[usize],
    train_set: &[&ChunkInputs],
    labels: &[[f32; 2]],
    config: &MccnnConfig,
    norm: &Normalisation,
    rng: &mut ChaCha8Rng,
) -> (Batch, Vec<f32>) {
    let mut batch = Batch::default();
    let mut target = Vec::with_capacity(idx.len() * 2);
    for &i in idx {
        let c = train_set[i];
        let (mut face, mut audio) = (c.face.as_deref(), c.audio.as_deref());
        if face.is_some() && audio.is_some() {
            let u = unit(rng);
            if u < config.modality_dropout / 2.0 {
                face = None;
            } else if u < config.modality_dropout {
                audio = None;
            }
        }
        batch.push(face, audio, norm);
        target.extend(labels[i]);
    }
    (batch, target)
}

/// The end of an epoch: its record in the history, the best parameters
/// kept if it scored best so far, and the checkpoint written (complete or
/// absent) with Adam's moments.
fn end_epoch(
    state: &mut Checkpoint,
    adam: &mut Adam,
    record: &EpochRecord,
    score: f64,
    ck_path: &Path,
) -> Result<()> {
    let t = &mut state.header.training;
    if score > t.best_score || t.best_epoch == 0 {
        t.best_score = score;
        t.best_epoch = record.epoch;
        state.best = state.params.clone();
    }
    t.epochs_done = record.epoch;
    t.steps = adam.t;
    t.history.push(record.clone());
    state.m = std::mem::take(&mut adam.m);
    state.v = std::mem::take(&mut adam.v);
    save_checkpoint(state, ck_path)?;
    adam.m = std::mem::take(&mut state.m);
    adam.v = std::mem::take(&mut state.v);
    Ok(())
}

/// Where training starts: the checkpoint at `ck_path` with `resume` (made
/// with the same settings, apart from the number of epochs, and the same
/// data), fresh parameters otherwise.
fn starting_state(
    data: &Dataset,
    config: &MccnnConfig,
    normalisation: Normalisation,
    ck_path: &Path,
    resume: bool,
) -> Result<Checkpoint> {
    Ok(if resume && ck_path.exists() {
        let ck = load_checkpoint(ck_path)?;
        let t = &ck.header.training;
        let mut expect = config.clone();
        expect.epochs = t.config.epochs;
        if t.config != expect {
            let json = |c: &MccnnConfig| serde_json::to_string(c).unwrap_or_default();
            return Err(mismatch(
                ck_path,
                format!(
                    "made with other settings ({}) than these ({}); train without --resume to \
                     start over",
                    json(&t.config),
                    json(config)
                ),
            ));
        }
        if t.data_fingerprint != data.fingerprint() {
            return Err(mismatch(
                ck_path,
                format!(
                    "made on other data (fingerprint {}, {} clips) than {} ({}, {} clips)",
                    t.data_fingerprint,
                    t.clips,
                    data.dir.display(),
                    data.fingerprint(),
                    data.clips.len()
                ),
            ));
        }
        let mut ck = ck;
        ck.header.training.config.epochs = config.epochs;
        ck
    } else {
        let arch = config.architecture;
        let params = arch.initialise(derive_seed(config.seed, "mccnn-init"));
        let zeros: Vec<Vec<f32>> = params.iter().map(|p| vec![0.0; p.len()]).collect();
        let header = Header {
            version: VERSION,
            kind: FileKind::Checkpoint,
            architecture: arch,
            normalisation,
            training: TrainingInfo {
                config: config.clone(),
                data_fingerprint: data.fingerprint(),
                clips: data.clips.len(),
                epochs_done: 0,
                steps: 0,
                best_epoch: 0,
                best_score: f64::NEG_INFINITY,
                history: Vec::new(),
            },
        };
        Checkpoint {
            header,
            best: params.clone(),
            m: zeros.clone(),
            v: zeros,
            params,
        }
    })
}

/// The chunks a model is evaluated on: `which` of `data`; the held-out
/// splits only when `data` is the model's training data.
pub(crate) fn evaluation_chunks<'a>(
    model: &Model,
    data: &'a Dataset,
    which: DataSplit,
) -> Result<Vec<&'a ChunkInputs>> {
    let t = &model.header.training;
    if which != DataSplit::All && t.data_fingerprint != data.fingerprint() {
        return Err(mismatch(
            &data.dir,
            format!(
                "not this model's training data (fingerprint {} of {} clips, the model's {} of \
                 {}), so its splits are unknown; use --split all",
                data.fingerprint(),
                data.clips.len(),
                t.data_fingerprint,
                t.clips
            ),
        ));
    }
    let chunks = split_chunks(data, &t.config, which);
    if chunks.is_empty() {
        return Err(mismatch(
            &data.dir,
            format!("the {which:?} split holds no chunk"),
        ));
    }
    Ok(chunks)
}

/// The scores of the model file `model` on `which` of the folder `data`.
pub fn evaluate(
    model: &Path,
    data: &Path,
    which: DataSplit,
    modalities: Modalities,
) -> Result<Scores> {
    evaluate_on(model, data, which, modalities, Backend::Cpu)
}

/// [`evaluate`] on a backend.
pub fn evaluate_on(
    model: &Path,
    data: &Path,
    which: DataSplit,
    modalities: Modalities,
    backend: Backend,
) -> Result<Scores> {
    with_predictions(
        model,
        data,
        which,
        modalities,
        backend,
        |data, chunks, p| scores(data, chunks, &p.affect),
    )
}

/// Runs `f` on the predictions of the model file `model` for `which` of
/// the folder `data` (with the data and the chunks predicted).
fn with_predictions<T>(
    model: &Path,
    data: &Path,
    which: DataSplit,
    modalities: Modalities,
    backend: Backend,
    f: impl FnOnce(&Dataset, &[&ChunkInputs], Predictions) -> Result<T>,
) -> Result<T> {
    let device = backend.device()?;
    let model = super::file::load_model(model)?;
    let data = Dataset::load(data)?;
    let chunks = evaluation_chunks(&model, &data, which)?;
    let net = Mccnn::on(model, &device);
    let predicted = net.predict_chunks(&chunks, modalities);
    f(&data, &chunks, predicted)
}

/// Writes `features.csv` (a header `f000,...,f199`, one row of fused
/// features per chunk) and `chunks.csv` (`clip,chunk,arousal,valence,
/// predicted_arousal,predicted_valence,face,audio`, row for row) into
/// `out`; returns the rows written.
pub fn write_features(
    model: &Path,
    data: &Path,
    which: DataSplit,
    out: &Path,
    backend: Backend,
) -> Result<usize> {
    with_predictions(
        model,
        data,
        which,
        Modalities::Both,
        backend,
        |data, chunks, p| write_feature_files(data, chunks, &p, out),
    )
}

fn write_feature_files(
    data: &Dataset,
    chunks: &[&ChunkInputs],
    predicted: &Predictions,
    out: &Path,
) -> Result<usize> {
    use std::fmt::Write as _;
    std::fs::create_dir_all(out).map_err(PathError::at(out, "cannot create"))?;
    let dim = affcore_components::perception::FEATURE_DIM;
    let mut features = (0..dim)
        .map(|k| format!("f{k:03}"))
        .collect::<Vec<_>>()
        .join(",");
    features.push('\n');
    let mut rows =
        String::from("clip,chunk,arousal,valence,predicted_arousal,predicted_valence,face,audio\n");
    let mut chunk_of_clip = 0;
    let mut last_clip = usize::MAX;
    for (i, c) in chunks.iter().enumerate() {
        if c.clip != last_clip {
            chunk_of_clip = 0;
            last_clip = c.clip;
        }
        let f = &predicted.features[i * dim..(i + 1) * dim];
        for (k, v) in f.iter().enumerate() {
            let _ = write!(features, "{}{v}", if k == 0 { "" } else { "," });
        }
        features.push('\n');
        let [a, v] = data.label(c);
        let [pa, pv] = predicted.affect[i];
        let _ = writeln!(
            rows,
            "{},{chunk_of_clip},{a},{v},{pa},{pv},{},{}",
            data.clips[c.clip].name,
            u8::from(c.face.is_some()),
            u8::from(c.audio.is_some())
        );
        chunk_of_clip += 1;
    }
    for (name, text) in [("features.csv", features), ("chunks.csv", rows)] {
        let path = out.join(name);
        crate::io::output::write_atomic(&path, text.as_bytes()).map_err(|source| {
            MccnnError::Io(PathError {
                path: path.clone(),
                what: "cannot write",
                source,
            })
        })?;
    }
    Ok(chunks.len())
}

/// A model with fresh weights from `seed` and no training (for
/// benchmarks and tests of the plumbing; its outputs mean nothing).
pub fn untrained(architecture: Architecture, seed: u64) -> Model {
    let config = MccnnConfig {
        architecture,
        seed,
        ..MccnnConfig::default()
    };
    Model {
        header: Header {
            version: VERSION,
            kind: FileKind::Model,
            architecture,
            normalisation: Normalisation::default(),
            training: TrainingInfo {
                config,
                data_fingerprint: String::new(),
                clips: 0,
                epochs_done: 0,
                steps: 0,
                best_epoch: 0,
                best_score: 0.0,
                history: Vec::new(),
            },
        },
        params: architecture.initialise(derive_seed(seed, "mccnn-init")),
    }
}
