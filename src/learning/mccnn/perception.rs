//! What the MCCNN made of a scenario's recorded clips (its `[media]`
//! section): every chunk's fused feature with its clip and split, the
//! output layer that labels them, and the figures of the model. Networks
//! train on these features and the mood experiment shows their clips.

use std::path::PathBuf;
use std::sync::Arc;

use affcore_components::clips::ArousalBand;
use affcore_components::perception::{FEATURE_DIM, Readout};
use affcore_components::synth::derive_seed;
use anyhow::Result;
use serde::{Deserialize, Serialize};

use super::data::DataSplit;
use super::train::Scores;

/// One clip's features.
#[derive(Clone, Debug)]
pub struct ClipFeatures {
    /// The clip's name.
    pub name: String,
    /// Its label (arousal, valence).
    pub label: [f64; 2],
    /// Its split.
    pub split: DataSplit,
    /// One fused feature per chunk.
    pub features: Arc<Vec<Vec<f64>>>,
}

/// What the MCCNN made of the clips.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MediaResults {
    /// The clips' folder.
    pub data: PathBuf,
    /// The model used.
    pub model: PathBuf,
    /// Whether it was trained in this run.
    pub trained_here: bool,
    /// Seconds the training took (when trained here).
    pub train_seconds: Option<f64>,
    /// Epochs the model was trained for and the one it keeps.
    pub epochs: [usize; 2],
    /// Clips per split (train, validation, test).
    pub clips: [usize; 3],
    /// Chunks in all.
    pub chunks: usize,
    /// Held-out scores with both channels, the face alone, the voice alone.
    pub test: [Scores; 3],
}

/// The media through the MCCNN.
pub struct MediaPerception {
    /// Every clip, in folder order.
    pub clips: Vec<ClipFeatures>,
    /// The MCCNN's output layer.
    pub readout: Readout,
    /// The model (a live study perceives its participants with it).
    pub model: super::file::Model,
    /// Figures for the report.
    pub results: MediaResults,
}

impl MediaPerception {
    /// The features of every chunk of a split, as GWR samples.
    pub(crate) fn samples(&self, which: DataSplit) -> Result<affcore_gwr::Samples<f64>> {
        let values: Vec<f64> = self
            .clips
            .iter()
            .filter(|c| which == DataSplit::All || c.split == which)
            .flat_map(|c| c.features.iter().flatten().copied())
            .collect();
        Ok(affcore_gwr::Samples::new(FEATURE_DIM, values)?)
    }

    /// Up to `count` clips of `splits` whose label lies in `band`, in an
    /// order drawn from `seed`.
    pub fn pick(
        &self,
        splits: &[DataSplit],
        band: ArousalBand,
        count: usize,
        seed: u64,
    ) -> Vec<&ClipFeatures> {
        let mut chosen: Vec<(u64, &ClipFeatures)> = self
            .clips
            .iter()
            .filter(|c| splits.contains(&c.split) && band.contains(c.label[0]))
            .map(|c| (derive_seed(seed, &c.name), c))
            .collect();
        chosen.sort_by_key(|(k, _)| *k);
        chosen.into_iter().take(count).map(|(_, c)| c).collect()
    }
}
