//! The MCCNN's data: labelled clips read from a folder, cut into 500 ms
//! chunks through the front ends, and split 60/20/20 by clip.
//!
//! A folder is either one that `affcore mccnn synth` wrote (a `labels.csv`
//! with `clip,actor,arousal,valence,audio,frames`, paths relative to the
//! folder, an empty `audio` or `frames` field for a missing modality) or a
//! RAVDESS-style folder (labels from the file names through the emotion
//! table). Every chunk of a clip carries the clip's label.

use std::path::{Path, PathBuf};

use crate::error::PathError;
use crate::io::media::MediaError;

/// Why a data folder cannot be read. Each message names the file, and in
/// `labels.csv` the line and the field.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DataError {
    /// The path is not a folder.
    #[error("{}: not a folder", path.display())]
    NotAFolder {
        /// The path.
        path: PathBuf,
    },
    /// A file cannot be read.
    #[error(transparent)]
    Io(#[from] PathError),
    /// A line of `labels.csv` is not a clip's labels.
    #[error("{at}: {message}")]
    Labels {
        /// The file and line (`data/labels.csv:3`).
        at: String,
        /// The column at fault, where one is.
        field: Option<&'static str>,
        /// What is wrong, with the value.
        message: String,
    },
    /// The folder or its labels hold nothing to learn from.
    #[error("{}: {what}", path.display())]
    Empty {
        /// The folder or file.
        path: PathBuf,
        /// What it lacks.
        what: String,
    },
    /// A clip's audio or frames cannot be read.
    #[error(transparent)]
    Media(#[from] MediaError),
}

fn labels(at: &str, field: Option<&'static str>, message: String) -> DataError {
    DataError::Labels {
        at: at.to_owned(),
        field,
        message,
    }
}

type Result<T, E = DataError> = std::result::Result<T, E>;
use rayon::prelude::*;

use affcore_components::media::MelSpectrogram;
use affcore_components::synth::derive_seed;

/// One labelled clip.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelledClip {
    /// Its name (unique in the folder).
    pub name: String,
    /// Who performs it.
    pub actor: String,
    /// Its WAV file, if any.
    pub audio: Option<PathBuf>,
    /// Its folder of face frames, if any.
    pub frames: Option<PathBuf>,
    /// Arousal in [-1, 1].
    pub arousal: f64,
    /// Valence in [-1, 1].
    pub valence: f64,
}

/// The clips of `dir`: its `labels.csv` if it has one, otherwise its
/// RAVDESS-style files.
pub fn read_clips(dir: &Path) -> Result<Vec<LabelledClip>> {
    if !dir.is_dir() {
        return Err(DataError::NotAFolder {
            path: dir.to_owned(),
        });
    }
    let labels = dir.join("labels.csv");
    if labels.is_file() {
        return read_labels(&labels, dir);
    }
    Ok(crate::io::media::ravdess_clips(dir)?
        .into_iter()
        .map(|c| LabelledClip {
            name: c.name,
            actor: c.actor.to_string(),
            audio: c.audio,
            frames: c.frames,
            arousal: c.arousal,
            valence: c.valence,
        })
        .collect())
}

const COLUMNS: [&str; 6] = ["clip", "actor", "arousal", "valence", "audio", "frames"];

fn read_labels(path: &Path, dir: &Path) -> Result<Vec<LabelledClip>> {
    let text =
        crate::resources::read_whole_string(path).map_err(PathError::at(path, "cannot read"))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(DataError::Empty {
            path: path.to_owned(),
            what: format!("empty (expected the header `{}`)", COLUMNS.join(",")),
        });
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    if names != COLUMNS {
        return Err(labels(
            &format!("{}:1", path.display()),
            None,
            format!("header `{header}`: expected `{}`", COLUMNS.join(",")),
        ));
    }
    let mut clips = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for (i, line) in lines {
        let at = format!("{}:{}", path.display(), i + 1);
        let clip = read_clip(&at, line, dir)?;
        if !seen.insert(clip.name.clone()) {
            return Err(labels(
                &at,
                Some("clip"),
                format!("field `clip` = `{}`: a second clip of that name", clip.name),
            ));
        }
        clips.push(clip);
    }
    if clips.is_empty() {
        return Err(DataError::Empty {
            path: path.to_owned(),
            what: "no clips".to_owned(),
        });
    }
    Ok(clips)
}

/// One line of `labels.csv` (`at` names its file and line): labels in
/// [-1, 1], files that exist under `dir`, a name, audio or frames.
fn read_clip(at: &str, line: &str, dir: &Path) -> Result<LabelledClip> {
    let fields: Vec<&str> = line.split(',').map(str::trim).collect();
    if fields.len() != COLUMNS.len() {
        return Err(labels(
            at,
            None,
            format!("{} fields, expected {}", fields.len(), COLUMNS.len()),
        ));
    }
    let number = |k: usize| -> Result<f64> {
        let v: f64 = fields[k].parse().map_err(|_| {
            labels(
                at,
                Some(COLUMNS[k]),
                format!("field `{}` = `{}`: not a number", COLUMNS[k], fields[k]),
            )
        })?;
        if !(-1.0..=1.0).contains(&v) {
            return Err(labels(
                at,
                Some(COLUMNS[k]),
                format!("field `{}` = {v}: must lie in [-1, 1]", COLUMNS[k]),
            ));
        }
        Ok(v)
    };
    let file = |k: usize| -> Result<Option<PathBuf>> {
        if fields[k].is_empty() {
            return Ok(None);
        }
        let p = dir.join(fields[k]);
        if !p.exists() {
            return Err(labels(
                at,
                Some(COLUMNS[k]),
                format!(
                    "field `{}` = `{}`: {} does not exist",
                    COLUMNS[k],
                    fields[k],
                    p.display()
                ),
            ));
        }
        Ok(Some(p))
    };
    let clip = LabelledClip {
        name: fields[0].to_owned(),
        actor: fields[1].to_owned(),
        arousal: number(2)?,
        valence: number(3)?,
        audio: file(4)?,
        frames: file(5)?,
    };
    if clip.name.is_empty() {
        return Err(labels(at, Some("clip"), "field `clip` is empty".to_owned()));
    }
    if clip.audio.is_none() && clip.frames.is_none() {
        return Err(labels(
            at,
            None,
            format!("clip `{}` has neither `audio` nor `frames`", clip.name),
        ));
    }
    Ok(clip)
}

/// One 500 ms chunk's inputs (raw front-end values, not normalised).
#[derive(Clone, Debug, PartialEq)]
pub struct ChunkInputs {
    /// Index of its clip.
    pub clip: usize,
    /// The 64 x 64 mean face, if the clip has frames this far.
    pub face: Option<Vec<f32>>,
    /// The 64 x 65 log-Mel spectrogram, if the clip has audio this far.
    pub audio: Option<Vec<f32>>,
}

/// The chunks of one clip: as many as the longer modality gives (a clip's
/// audio and frames rarely end at the same chunk); the shorter one is
/// missing in the chunks past its end.
pub(crate) fn clip_chunks(
    clip: &LabelledClip,
    index: usize,
    mel: &MelSpectrogram,
) -> Result<Vec<ChunkInputs>> {
    let audio = match &clip.audio {
        Some(p) => mel.chunks(&crate::io::media::read_wav(p)?),
        None => Vec::new(),
    };
    let faces = match &clip.frames {
        Some(p) => crate::io::media::read_mean_faces(p)?,
        None => Vec::new(),
    };
    let n = audio.len().max(faces.len());
    let mut audio = audio.into_iter();
    let mut faces = faces.into_iter();
    Ok((0..n)
        .map(|_| ChunkInputs {
            clip: index,
            face: faces.next(),
            audio: audio.next(),
        })
        .collect())
}

/// A folder's clips and all their chunks, in clip order.
pub struct Dataset {
    /// The folder.
    pub dir: PathBuf,
    /// The clips.
    pub clips: Vec<LabelledClip>,
    /// Every chunk of every clip.
    pub chunks: Vec<ChunkInputs>,
}

impl Dataset {
    /// Reads `dir` and runs every clip through the front ends (clips in
    /// parallel; the result does not depend on the thread count).
    pub fn load(dir: &Path) -> Result<Dataset> {
        let clips = read_clips(dir)?;
        let mel = MelSpectrogram::new();
        let per_clip: Vec<Vec<ChunkInputs>> = clips
            .par_iter()
            .enumerate()
            .map(|(i, c)| clip_chunks(c, i, &mel))
            .collect::<Result<_>>()?;
        let chunks: Vec<ChunkInputs> = per_clip.into_iter().flatten().collect();
        if chunks.is_empty() {
            return Err(DataError::Empty {
                path: dir.to_owned(),
                what: "the clips hold no 500 ms chunk of audio or frames".to_owned(),
            });
        }
        Ok(Dataset {
            dir: dir.to_path_buf(),
            clips,
            chunks,
        })
    }

    /// The label of a chunk.
    pub fn label(&self, chunk: &ChunkInputs) -> [f32; 2] {
        let c = &self.clips[chunk.clip];
        [c.arousal as f32, c.valence as f32]
    }

    /// A fingerprint of the clip names and labels (FNV-1a, 64 bits, hex):
    /// a model records its training data's, so that evaluating on the same
    /// folder uses the same held-out clips.
    pub fn fingerprint(&self) -> String {
        fingerprint(&self.clips)
    }
}

/// See [`Dataset::fingerprint`].
pub fn fingerprint(clips: &[LabelledClip]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for c in clips {
        let text = format!("{}\t{}\t{}\t{}\n", c.name, c.actor, c.arousal, c.valence);
        for b in text.bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    format!("{h:016x}")
}

/// Which part of the data.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum DataSplit {
    /// 60 % of the clips: what the network learns from.
    Train,
    /// 20 %: what picks the epoch to keep.
    Validation,
    /// 20 %: held out, for the reported scores.
    Test,
    /// Every clip (for data the model never saw).
    All,
}

/// What the 60/20/20 split divides.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum SplitBy {
    /// Clips: the held-out clips are by actors the network has seen.
    #[default]
    Clip,
    /// Actors: every clip of an actor falls in one split, so the held-out
    /// clips are by people the network has never seen.
    Actor,
}

/// The clips of each split (train, validation, test), 60/20/20: the clips
/// (or the actors, `by`) ordered by a hash of their name and `seed`, cut at
/// 60 % and 80 % (rounded; at least one in each when there are three or
/// more).
pub fn split(clips: &[LabelledClip], seed: u64, by: SplitBy) -> [Vec<usize>; 3] {
    let key = |c: &LabelledClip| match by {
        SplitBy::Clip => c.name.clone(),
        SplitBy::Actor => c.actor.clone(),
    };
    let mut keys: Vec<String> = clips.iter().map(key).collect();
    keys.sort_unstable();
    keys.dedup();
    let mut order: Vec<(u64, String)> = keys
        .into_iter()
        .map(|k| (derive_seed(seed, &k), k))
        .collect();
    order.sort_unstable();
    let n = order.len();
    let mut a = (n as f64 * 0.6).round() as usize;
    let mut b = (n as f64 * 0.8).round() as usize;
    if n >= 3 {
        a = a.clamp(1, n - 2);
        b = b.clamp(a + 1, n - 1);
    }
    let part: std::collections::HashMap<&str, usize> = order
        .iter()
        .enumerate()
        .map(|(i, (_, k))| (k.as_str(), usize::from(i >= a) + usize::from(i >= b)))
        .collect();
    let mut out: [Vec<usize>; 3] = Default::default();
    for (i, c) in clips.iter().enumerate() {
        out[part[key(c).as_str()]].push(i);
    }
    out
}
