//! Media perception in a scenario: the `[media]` section.
//!
//! Clips (a folder of the user's, or generated into the run folder) go
//! through the MCCNN (a trained model named by the scenario, or one trained
//! in the run); every chunk's fused 200-d feature is kept with its clip and
//! split. Networks then train on those features (`data = { media = { split
//! = "train" } }`, labelled by the MCCNN's output layer as in the paper),
//! social conditioning perceives recorded clips of an arousal band
//! (`perceived = { ..., source = "media" }`), and the mood experiment shows
//! the held-out clips (`source = "media"`) in place of generated stimuli.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use affcore_components::perception::FEATURE_DIM;

use crate::defaults::number;
use crate::engine::experiment::{Context as ExperimentContext, Experiment, Plan, Provided, Stage};
use crate::learning::mccnn::data::{DataSplit, Dataset};
use crate::learning::mccnn::file::load_model;
use crate::learning::mccnn::train::{
    Backend, Mccnn, MccnnConfig, Modalities, Scores, TrainProgress, scores, train_on,
};

pub use crate::engine::scenario::StimulusSource;
pub use crate::learning::mccnn::perception::{ClipFeatures, MediaPerception, MediaResults};

/// Generated clips for a scenario (what `affcore mccnn synth` writes).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SynthMedia {
    /// Clips.
    pub clips: usize,
    /// Seed.
    #[serde(default)]
    pub seed: u64,
    /// Synthetic actors.
    #[serde(default = "number::<{ SynthMedia::ACTORS }>")]
    pub actors: u64,
    /// Seconds per clip.
    #[serde(default = "SynthMedia::default_seconds")]
    pub seconds: f64,
    /// Keep the generated WAV and PNG files once the front ends have read
    /// them (200 clips of 8 s are about 40,000 files and 380 MB); by
    /// default only their `labels.csv` stays.
    #[serde(default)]
    pub keep: bool,
}

impl SynthMedia {
    /// Synthetic actors.
    pub const ACTORS: u64 = 10;
    /// Seconds per clip.
    pub const SECONDS: f64 = 8.0;

    fn default_seconds() -> f64 {
        SynthMedia::SECONDS
    }
}

/// The `[media]` section.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct MediaSpec {
    /// A folder of labelled clips, relative to the scenario.
    #[serde(default)]
    pub data: Option<PathBuf>,
    /// Or clips generated into `<out>/media/clips`.
    #[serde(default)]
    pub synth: Option<SynthMedia>,
    /// A trained model, relative to the scenario; without one the MCCNN is
    /// trained in the run (`train`) and saved to `<out>/media/`.
    #[serde(default)]
    pub model: Option<PathBuf>,
    /// How to train it.
    #[serde(default)]
    pub train: MccnnConfig,
    /// The burn backend that trains and runs it.
    #[serde(default)]
    pub backend: Backend,
}

impl MediaSpec {
    /// Checks the section against the scenario folder; errors name the field.
    pub fn validate(&self, dir: &Path) -> Result<()> {
        match (&self.data, &self.synth) {
            (Some(_), Some(_)) | (None, None) => {
                bail!("fields `media.data` and `media.synth`: give exactly one")
            }
            (Some(d), None) if !dir.join(d).is_dir() => bail!(
                "field `media.data` = {:?}: no such folder ({})",
                d.display().to_string(),
                dir.join(d).display()
            ),
            (_, Some(s)) if s.clips < 3 || s.actors == 0 || !(0.5..=600.0).contains(&s.seconds) => {
                bail!(
                    "field `media.synth`: clips ({}) must be at least 3, actors ({}) at least 1, \
                     seconds ({}) 0.5 to 600",
                    s.clips,
                    s.actors,
                    s.seconds
                )
            }
            (_, Some(s)) => crate::io::media::check_synth_sizes(
                ["media.synth.clips", "media.synth.actors"],
                s.clips,
                s.actors,
            )?,
            _ => {}
        }
        if let Some(m) = &self.model
            && !dir.join(m).is_file()
        {
            bail!(
                "field `media.model` = {:?}: no such file ({})",
                m.display().to_string(),
                dir.join(m).display()
            );
        }
        self.train.validate().context("field `media.train`")
    }
}

/// Reads or generates the clips, trains or loads the MCCNN, and extracts
/// every chunk's feature. Writes into `out` (`media/` of a run: the clips
/// when generated, the model when trained, `mccnn.json`); `shown` maps a
/// path written in `out` to the one it will have once the run's outputs
/// are in place (the results name those).
pub fn prepare(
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
        scores(&data, &test, &p.affect)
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
        results,
    })
}

/// The clips' folder and the clips: the scenario's, or generated into
/// `media/clips` (whose audio and frames go once read, unless kept).
fn clip_data(spec: &MediaSpec, dir: &Path, media: &Path) -> Result<(PathBuf, Dataset)> {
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
fn mccnn_for(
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

/// The report's section on the MCCNN.
pub fn report_section(r: &MediaResults) -> String {
    let mut s = String::from("## Media perception (MCCNN)\n\n");
    s.push_str(&format!(
        "Clips from `{}` ({} train / {} validation / {} test, {} chunks of 500 ms); model `{}` \
         ({}, {} epochs, kept epoch {}).\n\n",
        r.data.display(),
        r.clips[0],
        r.clips[1],
        r.clips[2],
        r.chunks,
        r.model.display(),
        match r.train_seconds {
            Some(t) => format!("trained in this run in {t:.1} s"),
            None => "trained before".to_owned(),
        },
        r.epochs[0],
        r.epochs[1]
    ));
    s.push_str("| Held-out CCC | Arousal | Valence | Paper (real data) |\n|---|---|---|---|\n");
    for (name, sc, paper) in [
        ("Face and voice", &r.test[0], "0.75 / 0.53"),
        (
            "Face alone",
            &r.test[1],
            "0.68 / 0.57 (face channel, Aff-Wild + AFEW-VA)",
        ),
        ("Voice alone", &r.test[2], "-"),
    ] {
        s.push_str(&format!(
            "| {name} | {:.3} | {:.3} | {paper} |\n",
            sc.ccc_arousal, sc.ccc_valence
        ));
    }
    s.push('\n');
    s
}

/// The media perception as an experiment: it runs before the networks are
/// trained, because networks on `media` data learn its features.
pub struct Media;

impl Experiment for Media {
    const SECTION: &'static str = "media";
    const FOLDER: &'static str = "media";
    const STAGE: Stage = Stage::BeforeNetworks;
    const IN_SHARD: bool = true;
    type Spec = MediaSpec;
    type Output = MediaPerception;
    type Summary = MediaResults;
    type Findings = ();

    fn check(spec: &MediaSpec, plan: &Plan<'_>) -> Result<()> {
        spec.validate(plan.dir)
            .with_context(|| format!("{}: section `media`", plan.source.display()))
    }

    fn run(spec: &MediaSpec, cx: &ExperimentContext<'_>) -> Result<MediaPerception> {
        prepare(spec, cx.dir, &cx.folder, cx.options.progress, &|p| {
            cx.outputs.shown(p)
        })
        .with_context(|| format!("{}: section `media`", cx.source.display()))
    }

    fn summary(output: &MediaPerception) -> MediaResults {
        output.results.clone()
    }

    fn report(output: &MediaPerception) -> String {
        report_section(&output.results)
    }

    fn provide(output: MediaPerception, provided: &mut Provided) {
        provided.insert(output);
    }
}
