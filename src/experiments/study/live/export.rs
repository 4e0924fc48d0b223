//! A live study's recorded chunks as an MCCNN training folder
//! (`affcore study export`), as the paper labelled RAVDESS and SAVEE with
//! its face channel: every chunk in which a participant's face was found
//! and their voice heard becomes a one-chunk clip, labelled with the
//! arousal-valence the expression net gave its face, its actor the
//! participant's pseudonym (so `--split-by actor` keeps people apart).
//!
//! The folder is the one `affcore mccnn synth` writes and `affcore mccnn
//! train` reads: `labels.csv` (`clip,actor,arousal,valence,audio,frames`)
//! and, per clip, `clips/<clip>/audio.wav` (the chunk's 500 ms, 16-bit,
//! at the page's rate) and `clips/<clip>/frames/` (the 64 x 64 grey face,
//! 12 frames: the chunk's mean face is the crop itself).

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result, bail};
use serde_json::Value;

use super::records::DataFolder;
use crate::error::PathError;

/// What an export wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Exported {
    /// Clips written (one per chunk with a face and a voice).
    pub clips: usize,
    /// Participants whose recordings gave at least one.
    pub participants: usize,
    /// Chunks left out: no face, or silent.
    pub left_out: usize,
    /// Recordings not read: none kept, or cut short (`.partial`: recover
    /// it first).
    pub unread: Vec<String>,
    /// The labels file.
    pub labels: PathBuf,
}

/// Frames written per clip: a whole 500 ms at 25 fps.
const FRAMES: usize = affcore_components::media::FACE_FRAMES;

/// One chunk from a recording.
struct Chunk {
    number: u64,
    affect: [f64; 2],
    rate: u32,
    samples: Vec<i16>,
    voiced: bool,
    crop: Vec<u8>,
}

/// Writes the chunks of every participant's recording in the data folder
/// `data` into `out`.
pub fn export(data: &Path, out: &Path) -> Result<Exported> {
    let folder = DataFolder::open_any(data)?;
    let mut rows = String::from("clip,actor,arousal,valence,audio,frames\n");
    let mut exported = Exported {
        clips: 0,
        participants: 0,
        left_out: 0,
        unread: Vec::new(),
        labels: out.join("labels.csv"),
    };
    for p in &folder.records.participants {
        let Some(rel) = &p.recording else {
            exported.unread.push(format!("{}: no recording", p.id));
            continue;
        };
        let path = folder.dir().join(rel);
        if !path.is_file() {
            exported.unread.push(format!(
                "{}: {} is missing (a `.partial` one is recovered with `affcore recover`)",
                p.id,
                path.display()
            ));
            continue;
        }
        let (chunks, left_out) = read_chunks(&path)?;
        exported.left_out += left_out;
        if !chunks.is_empty() {
            exported.participants += 1;
        }
        for c in chunks {
            let clip = format!("{}-c{:04}", p.id, c.number);
            let dir = out.join("clips").join(&clip);
            write_clip(&dir, &c)?;
            rows.push_str(&format!(
                "{clip},{},{:.6},{:.6},clips/{clip}/audio.wav,clips/{clip}/frames\n",
                p.id, c.affect[0], c.affect[1]
            ));
            exported.clips += 1;
        }
    }
    if exported.clips == 0 {
        bail!(
            "{}: no recorded chunk has both a face and a voice (participants who consented \
             to the camera and the microphone, in a study with a `[recording]`)",
            data.display()
        );
    }
    crate::io::output::write_atomic(&exported.labels, rows.as_bytes())
        .map_err(PathError::at(&exported.labels, "cannot write"))?;
    Ok(exported)
}

/// The chunks of a recording with a face and a voice, and how many it
/// left out.
fn read_chunks(path: &Path) -> Result<(Vec<Chunk>, usize)> {
    let bytes = crate::resources::read_whole(path).map_err(PathError::at(path, "cannot read"))?;
    let shown = path.display();
    let mut chunks = Vec::new();
    let mut left_out = 0;
    // A face's crop follows its chunk's message.
    let mut waiting: Option<Chunk> = None;
    for message in crate::io::recover::read_messages(&bytes, path)? {
        let topic = message.topic.as_str();
        let encoding = message.encoding.as_str();
        match topic {
            "/participant/sensed" => {
                let v = decode(encoding, "affcore_msgs/msg/Sensed", &message.data)
                    .with_context(|| format!("{shown}: {topic}"))?;
                if let Some(c) = waiting.take() {
                    bail!("{shown}: chunk {} has no face image", c.number);
                }
                match chunk_of(&v) {
                    Some(c) if c.voiced => waiting = Some(c),
                    _ => left_out += 1,
                }
            }
            "/participant/face/image" => {
                let v = decode(encoding, "foxglove_msgs/msg/RawImage", &message.data)
                    .with_context(|| format!("{shown}: {topic}"))?;
                let Some(mut c) = waiting.take() else {
                    // The face of a chunk left out (silent).
                    continue;
                };
                c.crop = image_bytes(&v).with_context(|| format!("{shown}: {topic}"))?;
                let side = affcore_components::media::FACE_SIDE;
                if c.crop.len() != side * side {
                    bail!(
                        "{shown}: {topic}: {} bytes, not a {side} x {side} face",
                        c.crop.len()
                    );
                }
                chunks.push(c);
            }
            _ => {}
        }
    }
    if let Some(c) = waiting {
        bail!("{shown}: chunk {} has no face image", c.number);
    }
    Ok((chunks, left_out))
}

/// A message as JSON: CDR by its ROS 2 definition, or JSON.
fn decode(encoding: &str, ty: &str, data: &[u8]) -> Result<Value> {
    Ok(match encoding {
        "cdr" => crate::io::ros2::decode(ty, data)?,
        "json" => serde_json::from_slice(data)?,
        other => bail!("message encoding {other:?}, not cdr or json"),
    })
}

/// A chunk with a face, from its `Sensed` message (`None` without one).
fn chunk_of(v: &Value) -> Option<Chunk> {
    if v["face"] != Value::Bool(true) {
        return None;
    }
    let number = v["chunk"].as_u64()?;
    let affect = [
        v["affect"]["arousal"].as_f64()?,
        v["affect"]["valence"].as_f64()?,
    ];
    let rate = u32::try_from(v["sample_rate"].as_u64().unwrap_or(0)).ok()?;
    let samples: Vec<i16> = v["samples"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|s| s.as_i64().and_then(|s| i16::try_from(s).ok()))
                .collect()
        })
        .unwrap_or_default();
    let rms = v["rms"].as_f64().unwrap_or(0.0);
    Some(Chunk {
        number,
        affect,
        voiced: rate > 0 && !samples.is_empty() && rms >= f64::from(super::perception::SILENCE_RMS),
        rate,
        samples,
        crop: Vec::new(),
    })
}

/// An image message's pixels: a list of bytes (CDR) or base64 (JSON).
fn image_bytes(v: &Value) -> Result<Vec<u8>> {
    use base64::Engine as _;
    match &v["data"] {
        Value::Array(a) => a
            .iter()
            .map(|b| {
                b.as_u64()
                    .and_then(|b| u8::try_from(b).ok())
                    .context("a pixel that is not a byte")
            })
            .collect(),
        Value::String(s) => Ok(base64::engine::general_purpose::STANDARD.decode(s)?),
        _ => bail!("no pixels"),
    }
}

fn write_clip(dir: &Path, c: &Chunk) -> Result<()> {
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).map_err(PathError::at(&frames, "cannot create"))?;
    crate::io::media::write_wav(&dir.join("audio.wav"), c.rate, c.samples.iter().copied())?;
    // The face encoded once, written as every frame.
    use image::ImageEncoder as _;
    let side = affcore_components::media::FACE_SIDE as u32;
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&c.crop, side, side, image::ExtendedColorType::L8)
        .context("a face of the wrong size")?;
    for t in 0..FRAMES {
        let path = frames.join(format!("frame-{t:03}.png"));
        std::fs::write(&path, &png).map_err(PathError::at(&path, "cannot write"))?;
    }
    Ok(())
}
