//! The `[media]` section: the clips (a folder, or generated), the model
//! (a file, or trained in the run), and their checks.

use crate::error::{SettingError, refuse};
use std::path::{Path, PathBuf};

use anyhow::Result;
use serde::{Deserialize, Serialize};

use crate::defaults::number;
use crate::learning::mccnn::train::{Backend, MccnnConfig};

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
    pub fn validate(&self, dir: &Path) -> Result<(), SettingError> {
        match (&self.data, &self.synth) {
            (Some(_), Some(_)) | (None, None) => {
                refuse!(
                    "media.data",
                    "fields `media.data` and `media.synth`: give exactly one"
                )
            }
            (Some(d), None) if !dir.join(d).is_dir() => refuse!(
                "media.data",
                "field `media.data` = {:?}: no such folder ({})",
                d.display().to_string(),
                dir.join(d).display()
            ),
            (_, Some(s)) if s.clips < 3 || s.actors == 0 || !(0.5..=600.0).contains(&s.seconds) => {
                refuse!(
                    "media.synth",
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
            refuse!(
                "media.model",
                "field `media.model` = {:?}: no such file ({})",
                m.display().to_string(),
                dir.join(m).display()
            );
        }
        self.train
            .validate()
            .map_err(|e| SettingError::within("media.train", "field `media.train`", &e))
    }
}
