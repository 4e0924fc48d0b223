//! The media perception's run: the clips read or generated, the MCCNN
//! trained or loaded, every chunk's fused feature extracted.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, Result, bail};

use affcore_components::perception::FEATURE_DIM;

use crate::learning::mccnn::data::{DataSplit, Dataset};
use crate::learning::mccnn::file::load_model;
use crate::learning::mccnn::train::{Mccnn, Modalities, Scores, TrainProgress, scores, train_on};

use super::{ClipFeatures, MediaPerception, MediaResults, MediaSpec};

/// Reads or generates the clips, trains or loads the MCCNN, and extracts
/// every chunk's feature. Writes into `out` (`media/` of a run: the clips
/// when generated, the model when trained, `mccnn.json`); `shown` maps a
/// path written in `out` to the one it will have once the run's outputs
/// are in place (the results name those).
pub(super) fn prepare(
    spec: &MediaSpec,
    dir: &Path,
    out: &Path,
    progress: bool,
    shown: &dyn Fn(&Path) -> PathBuf,
) -> Result<MediaPerception> {
    spec.validate(dir)?;
    let media = out;
    let (data_dir, data) = clip_data(spec, dir, media)?;
    let device = spec.backend.device()?;
    let (model, model_path, train_seconds) = mccnn_for(spec, dir, media, &data, progress, &device)?;
    let training = &model.header.training;
    let parts = crate::learning::mccnn::train::config_split(&data, &training.config);
    let mut which = vec![DataSplit::Train; data.clips.len()];
    for (part, s) in parts
        .iter()
        .zip([DataSplit::Train, DataSplit::Validation, DataSplit::Test])
    {
        for &c in part {
            which[c] = s;
        }
    }
    let epochs = [training.epochs_done, training.best_epoch];
    let net = Mccnn::on(model, &device);
    let all: Vec<_> = data.chunks.iter().collect();
    let predicted = net.predict_chunks(&all, Modalities::Both);
    let mut per_clip: Vec<Vec<Vec<f64>>> = vec![Vec::new(); data.clips.len()];
    for (c, f) in data
        .chunks
        .iter()
        .zip(predicted.features.chunks_exact(FEATURE_DIM))
    {
        per_clip[c.clip].push(f.iter().map(|&v| f64::from(v)).collect());
    }
    let test: Vec<_> = data
        .chunks
        .iter()
        .filter(|c| which[c.clip] == DataSplit::Test)
        .collect();
    if test.is_empty() {
        bail!("{}: no held-out clips", data_dir.display());
    }
    let score = |m: Modalities| -> Result<Scores> {
        let p = net.predict_chunks(&test, m);
        Ok(scores(&data, &test, &p.affect)?)
    };
    let results = MediaResults {
        data: shown(&data_dir),
        model: shown(&model_path),
        trained_here: train_seconds.is_some(),
        train_seconds,
        epochs,
        clips: parts.each_ref().map(Vec::len),
        chunks: data.chunks.len(),
        test: [
            score(Modalities::Both)?,
            score(Modalities::Face)?,
            score(Modalities::Audio)?,
        ],
    };
    std::fs::create_dir_all(media)
        .with_context(|| format!("{}: cannot create", media.display()))?;
    let path = media.join("mccnn.json");
    crate::io::output::write_json(&path, &results)?;
    let clips = data
        .clips
        .iter()
        .zip(per_clip)
        .zip(which)
        .map(|((c, features), split)| ClipFeatures {
            name: c.name.clone(),
            label: [c.arousal, c.valence],
            split,
            features: Arc::new(features),
        })
        .collect();
    Ok(MediaPerception {
        clips,
        readout: net.readout(),
        model: net.model,
        results,
    })
}

/// The clips' folder and the clips: the scenario's, or generated into
/// `media/clips` (whose audio and frames go once read, unless kept).
pub(super) fn clip_data(spec: &MediaSpec, dir: &Path, media: &Path) -> Result<(PathBuf, Dataset)> {
    let data_dir = match (&spec.data, &spec.synth) {
        (Some(d), _) => dir.join(d),
        (None, Some(s)) => {
            let clips = media.join("clips");
            crate::io::media::write_synthetic(&clips, s.clips, s.seed, s.actors, s.seconds)?;
            clips
        }
        (None, None) => bail!("field `media`: no clips"),
    };
    let data = Dataset::load(&data_dir)?;
    if let Some(s) = &spec.synth
        && !s.keep
    {
        let files = data_dir.join("clips");
        std::fs::remove_dir_all(&files)
            .with_context(|| format!("{}: cannot remove", files.display()))?;
    }
    Ok((data_dir, data))
}

/// The MCCNN: the scenario's trained model, or one trained here on `data`
/// into `media/mccnn.safetensors`; with its file and the training's
/// seconds (none when loaded).
pub(super) fn mccnn_for(
    spec: &MediaSpec,
    dir: &Path,
    media: &Path,
    data: &Dataset,
    progress: bool,
    device: &burn::prelude::Device,
) -> Result<(crate::learning::mccnn::file::Model, PathBuf, Option<f64>)> {
    if let Some(m) = &spec.model {
        let path = dir.join(m);
        return Ok((load_model(&path)?, path, None));
    }
    let path = media.join("mccnn.safetensors");
    let bar = crate::engine::progress::bar(progress, "MCCNN batches");
    let t = train_on(data, &spec.train, &path, false, device, |p| match p {
        TrainProgress::Start(n) => bar.set_length(n),
        TrainProgress::Batch => bar.inc(1),
        TrainProgress::Epoch(_) => {}
    })
    .context("training the MCCNN")?;
    bar.finish_and_clear();
    let _ = std::fs::remove_file(crate::learning::mccnn::train::checkpoint_path(&path));
    Ok((t.model, path, Some(t.seconds)))
}
