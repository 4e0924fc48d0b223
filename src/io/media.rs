//! Media files for the MCCNN's front ends: WAV audio (any rate, depth and
//! channel count, to 16 kHz mono) and face frames (PNG or JPEG files, or a
//! folder of them in name order, at 25 fps). Every error names the file.

use std::path::{Path, PathBuf};

use crate::error::{BoxError, PathError, SettingError};
use affcore_components::media::{
    Frame, SAMPLE_RATE, face_image, mean_faces, mix_to_mono, resample,
};

/// Why a media file or folder was refused. Each message names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MediaError {
    /// A file or folder cannot be read, created or written.
    #[error(transparent)]
    Io(#[from] PathError),
    /// The bytes are not a readable WAV or image, or the WAV's samples are
    /// damaged.
    #[error("{}: {what}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What it is not (`not a readable WAV file`).
        what: &'static str,
        /// The decoder's error.
        #[source]
        source: BoxError,
    },
    /// The file reads, but a field of it (a header's, a sample's, a clip
    /// name's) holds a value it may not.
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The field (`sample_rate`, `emotion`), where one is at fault.
        field: Option<&'static str>,
        /// What is wrong, with the value.
        message: String,
    },
    /// A folder without the files it should hold.
    #[error("{}: {what}", path.display())]
    Empty {
        /// The folder.
        path: PathBuf,
        /// What it lacks.
        what: &'static str,
    },
    /// A request refused before anything is written: a count or a length
    /// out of range, or more than the machine holds.
    #[error(transparent)]
    Setting(#[from] SettingError),
}

impl MediaError {
    /// A decoder's or encoder's error. On bytes in memory a read past
    /// their end is a cut-off file, not the system's error.
    fn format(path: &Path, what: &'static str, source: impl Into<BoxError>) -> MediaError {
        MediaError::Format {
            path: path.to_owned(),
            what,
            source: source.into(),
        }
    }

    /// A writer's error: the system's where it could not write (`Ok` of
    /// the split), the encoder's otherwise.
    fn writing(
        path: &Path,
        what: &'static str,
        split: std::result::Result<std::io::Error, BoxError>,
    ) -> MediaError {
        match split {
            Ok(source) => MediaError::Io(PathError {
                path: path.to_owned(),
                what,
                source,
            }),
            Err(other) => MediaError::format(path, what, other),
        }
    }

    fn invalid(path: &Path, field: Option<&'static str>, message: String) -> MediaError {
        MediaError::Invalid {
            path: path.to_owned(),
            field,
            message,
        }
    }
}

type Result<T, E = MediaError> = std::result::Result<T, E>;

/// A WAV writer's error, split into the system's and the encoder's.
fn hound_split(e: hound::Error) -> std::result::Result<std::io::Error, BoxError> {
    match e {
        hound::Error::IoError(source) => Ok(source),
        other => Err(other.into()),
    }
}

/// An image writer's error, split into the system's and the encoder's.
fn image_split(e: image::ImageError) -> std::result::Result<std::io::Error, BoxError> {
    match e {
        image::ImageError::IoError(source) => Ok(source),
        other => Err(other.into()),
    }
}

/// The sample rates a WAV file may declare: from telephone-band 4 kHz to
/// 768 kHz, the highest rate recording hardware offers. A header outside
/// them is damaged or hostile (a 44 kB file that claims 1 Hz would be
/// resampled into hours of audio).
pub const WAV_RATES: std::ops::RangeInclusive<u32> = 4_000..=768_000;

/// The largest float sample a WAV file may hold: 16 times full scale.
pub const MAX_FLOAT_SAMPLE: f32 = 16.0;

/// A WAV file's samples as 16 kHz mono in [-1, 1].
pub fn read_wav(path: &Path) -> Result<Vec<f32>> {
    let bytes = crate::resources::read_whole(path)
        .map_err(PathError::at(path, "not a readable WAV file"))?;
    decode_wav(&bytes, path)
}

/// A WAV file's bytes as 16 kHz mono in [-1, 1]; `shown` names it in
/// errors.
pub fn decode_wav(bytes: &[u8], shown: &Path) -> Result<Vec<f32>> {
    let reader = hound::WavReader::new(std::io::Cursor::new(bytes))
        .map_err(|e| MediaError::format(shown, "not a readable WAV file", e))?;
    wav_samples(reader, shown)
}

fn wav_samples<R: std::io::Read>(mut reader: hound::WavReader<R>, path: &Path) -> Result<Vec<f32>> {
    let spec = reader.spec();
    if spec.channels == 0 {
        return Err(MediaError::invalid(
            path,
            Some("channels"),
            "field `channels` = 0: at least 1 expected".to_owned(),
        ));
    }
    if !WAV_RATES.contains(&spec.sample_rate) {
        return Err(MediaError::invalid(
            path,
            Some("sample_rate"),
            format!(
                "field `sample_rate` = {} Hz: {} to {} Hz expected (the rates audio is \
                 recorded at; a header outside them is damaged)",
                spec.sample_rate,
                WAV_RATES.start(),
                WAV_RATES.end()
            ),
        ));
    }
    let samples: Vec<f32> = match spec.sample_format {
        hound::SampleFormat::Float => reader
            .samples::<f32>()
            .collect::<Result<_, _>>()
            .map_err(|e| MediaError::format(path, "damaged sample data", e))?,
        hound::SampleFormat::Int => {
            if !(1..=32).contains(&spec.bits_per_sample) {
                return Err(MediaError::invalid(
                    path,
                    Some("bits_per_sample"),
                    format!(
                        "field `bits_per_sample` = {}: 1 to 32 expected",
                        spec.bits_per_sample
                    ),
                ));
            }
            let scale = 2f32.powi(i32::from(spec.bits_per_sample) - 1);
            reader
                .samples::<i32>()
                .map(|s| s.map(|v| v as f32 / scale))
                .collect::<Result<_, _>>()
                .map_err(|e| MediaError::format(path, "damaged sample data", e))?
        }
    };
    // Float WAV may hold NaN, infinities or values far past full scale,
    // which would reach every feature downstream (and overflow the
    // resampler's sums).
    if let Some(i) = samples.iter().position(|v| !v.is_finite()) {
        return Err(MediaError::invalid(
            path,
            None,
            format!(
                "sample {i} (channel {}) is {}: samples must be finite",
                i % usize::from(spec.channels),
                samples[i]
            ),
        ));
    }
    if let Some(i) = samples.iter().position(|v| v.abs() > MAX_FLOAT_SAMPLE) {
        return Err(MediaError::invalid(
            path,
            None,
            format!(
                "sample {i} (channel {}) is {}: full scale is +-1, and a sample past \
                 +-{MAX_FLOAT_SAMPLE} (24 dB over it) means a damaged or unnormalised file",
                i % usize::from(spec.channels),
                samples[i]
            ),
        ));
    }
    let mono = mix_to_mono(&samples, usize::from(spec.channels));
    Ok(resample(&mono, spec.sample_rate, SAMPLE_RATE))
}

/// The largest face frame read: 8,192 pixels a side, 256 MiB decoded (a
/// header that claims more is refused before anything is allocated).
pub const MAX_FRAME_SIDE: u32 = 8_192;

fn frame_limits() -> image::Limits {
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_FRAME_SIDE);
    limits.max_image_height = Some(MAX_FRAME_SIDE);
    limits.max_alloc = Some(256 << 20);
    limits
}

/// Refuses `clips` generated clips of `actors` actors that the machine
/// cannot hold: their labels and actors are held at once (the clips go to
/// disk one by one); the fields name the two settings in the message.
pub(crate) fn check_synth_sizes(
    [clips_field, actors_field]: [&str; 2],
    clips: usize,
    actors: u64,
) -> Result<(), crate::error::SettingError> {
    use affcore_components::media_synth::{Actor, ClipLabel};
    crate::resources::check_memory(
        clips_field,
        clips as u128,
        clips as u128,
        std::mem::size_of::<ClipLabel>() as u128,
    )?;
    crate::resources::check_memory(
        actors_field,
        u128::from(actors),
        u128::from(actors),
        std::mem::size_of::<Actor>() as u128,
    )
}

/// One image file as a frame.
pub(crate) fn read_frame(path: &Path) -> Result<Frame> {
    let bytes =
        crate::resources::read_whole(path).map_err(PathError::at(path, "cannot read the image"))?;
    decode_frame(&bytes, path)
}

/// An image's bytes (PNG or JPEG) as a frame; `shown` names it in errors.
pub fn decode_frame(bytes: &[u8], shown: &Path) -> Result<Frame> {
    const NOT_AN_IMAGE: &str = "not a readable PNG or JPEG image";
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| MediaError::format(shown, NOT_AN_IMAGE, e))?;
    reader.limits(frame_limits());
    let image = reader
        .decode()
        .map_err(|e| MediaError::format(shown, NOT_AN_IMAGE, e))?;
    let rgb = image.to_rgb8();
    Ok(Frame {
        width: rgb.width() as usize,
        height: rgb.height() as usize,
        channels: 3,
        pixels: rgb.into_raw(),
    })
}

/// The image files of a folder (`.png`, `.jpg`, `.jpeg`), in name order.
pub(crate) fn frame_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(PathError::at(dir, "cannot read the folder of frames"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(MediaError::Empty {
            path: dir.to_owned(),
            what: "no PNG or JPEG frames in the folder",
        });
    }
    Ok(files)
}

/// The 64 x 64 mean faces of a folder of pre-cropped face frames at 25
/// fps, one per 12 frames (500 ms).
pub fn read_mean_faces(dir: &Path) -> Result<Vec<Vec<f32>>> {
    let faces = frame_files(dir)?
        .iter()
        .map(|f| read_frame(f).map(|frame| face_image(&frame)))
        .collect::<Result<Vec<_>>>()?;
    Ok(mean_faces(&faces))
}

/// What `affcore mccnn synth` wrote.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SynthSummary {
    /// Clips written.
    pub clips: usize,
    /// Actors they were spread over.
    pub actors: u64,
    /// Seconds per clip.
    pub seconds: f64,
    /// The labels file.
    pub labels: PathBuf,
}

/// Writes `clips` generated clips into `out` as a user's data would look:
/// `clips/clip-NNNN/audio.wav` (22,050 Hz, 16-bit mono),
/// `clips/clip-NNNN/frames/frame-NNN.png` (96 x 96 grey, 25 fps) and
/// `labels.csv` (`clip,actor,arousal,valence,audio,frames`, paths relative
/// to `out`). Every clip draws from its own seed, so the files are the same
/// for any thread count.
pub fn write_synthetic(
    out: &Path,
    clips: usize,
    seed: u64,
    actors: u64,
    seconds: f64,
) -> Result<SynthSummary> {
    use affcore_components::media_synth::{
        AUDIO_RATE, Actor, FPS, FRAME_SIDE, clip_labels, clip_rng, face_frame, voice,
    };
    use rayon::prelude::*;
    if clips == 0 || actors == 0 || !(0.5..=600.0).contains(&seconds) {
        return Err(SettingError::invalid(
            "--clips",
            format!(
                "--clips ({clips}) and --actors ({actors}) must be at least 1 and --seconds \
                 ({seconds}) 0.5 to 600"
            ),
        )
        .into());
    }
    check_synth_sizes(["--clips", "--actors"], clips, actors)?;
    let labels = clip_labels(seed, clips, actors);
    let cast: Vec<Actor> = (0..actors).map(|a| Actor::new(seed, a)).collect();
    labels.par_iter().try_for_each(|l| -> Result<()> {
        let dir = out.join("clips").join(format!("clip-{:04}", l.clip));
        let frames_dir = dir.join("frames");
        std::fs::create_dir_all(&frames_dir)
            .map_err(PathError::at(&frames_dir, "cannot create"))?;
        let actor = &cast[l.actor as usize];
        let mut rng = clip_rng(seed, l.clip);
        let audio = voice(actor, l.arousal, l.valence, seconds, &mut rng);
        write_wav(
            &dir.join("audio.wav"),
            AUDIO_RATE,
            audio.iter().map(|v| (v.clamp(-1.0, 1.0) * 32_767.0) as i16),
        )?;
        let frames = (seconds * f64::from(FPS)).round() as usize;
        for t in 0..frames {
            let pixels = face_frame(actor, l.arousal, l.valence, t, &mut rng);
            let path = frames_dir.join(format!("frame-{t:03}.png"));
            let image = image::GrayImage::from_raw(FRAME_SIDE as u32, FRAME_SIDE as u32, pixels)
                .ok_or_else(|| {
                    MediaError::invalid(&path, None, "a frame of the wrong size".to_owned())
                })?;
            image
                .save(&path)
                .map_err(|e| MediaError::writing(&path, "cannot write", image_split(e)))?;
        }
        Ok(())
    })?;
    let mut csv = String::from("clip,actor,arousal,valence,audio,frames\n");
    for l in &labels {
        let dir = format!("clips/clip-{:04}", l.clip);
        csv.push_str(&format!(
            "{},{},{:.6},{:.6},{dir}/audio.wav,{dir}/frames\n",
            l.clip, l.actor, l.arousal, l.valence
        ));
    }
    let path = out.join("labels.csv");
    crate::io::output::write_atomic(&path, csv.as_bytes())
        .map_err(PathError::at(&path, "cannot write"))?;
    Ok(SynthSummary {
        clips,
        actors,
        seconds,
        labels: path,
    })
}

/// Writes `samples` as a mono 16-bit WAV file at `rate` Hz.
pub fn write_wav(path: &Path, rate: u32, samples: impl IntoIterator<Item = i16>) -> Result<()> {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: rate,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let failed = |e| MediaError::writing(path, "cannot write", hound_split(e));
    let mut writer = hound::WavWriter::create(path, spec).map_err(failed)?;
    for s in samples {
        writer.write_sample(s).map_err(failed)?;
    }
    writer.finalize().map_err(failed)
}

/// One clip of a RAVDESS-style folder.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MediaClip {
    /// The name without its modality field (`01-06-01-02-01-12`: vocal
    /// channel, emotion, intensity, statement, repetition, actor).
    pub name: String,
    /// Its WAV file, if there is one.
    pub audio: Option<PathBuf>,
    /// Its folder of face frames, if there is one.
    pub frames: Option<PathBuf>,
    /// The actor (seventh field).
    pub actor: u32,
    /// The emotion category.
    pub emotion: affcore_components::media_synth::Emotion,
    /// 1 normal, 2 strong.
    pub intensity: u32,
    /// Arousal in [-1, 1] (the category's table value).
    pub arousal: f64,
    /// Valence in [-1, 1].
    pub valence: f64,
}

/// The clips of a RAVDESS-style folder (searched to any depth): files
/// `MM-VV-EE-II-SS-RR-AA.wav` (modality, vocal channel, emotion, intensity,
/// statement, repetition, actor; two digits each) and folders of face
/// frames named the same way (pre-extracted from the videos), joined by
/// every field but the modality (audio-only and video files of one
/// performance differ only there), in name order. Names of
/// another shape are not clips and are skipped; a clip name with an unknown
/// emotion or intensity is an error that names the file and the field.
pub fn ravdess_clips(dir: &Path) -> Result<Vec<MediaClip>> {
    use affcore_components::media_synth::ravdess_label;
    let mut found: std::collections::BTreeMap<String, MediaClip> = Default::default();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(d) = pending.pop() {
        let entries = std::fs::read_dir(&d).map_err(PathError::at(&d, "cannot read the folder"))?;
        for entry in entries {
            let path = entry
                .map_err(PathError::at(&d, "cannot read the folder"))?
                .path();
            let is_dir = path.is_dir();
            let stem = if is_dir {
                path.file_name()
            } else if path
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| e.eq_ignore_ascii_case("wav"))
            {
                path.file_stem()
            } else {
                None
            };
            let Some(stem) = stem.and_then(|s| s.to_str()) else {
                continue;
            };
            let fields: Vec<&str> = stem.split('-').collect();
            let numeric = fields.len() == 7
                && fields
                    .iter()
                    .all(|f| f.len() == 2 && f.bytes().all(|b| b.is_ascii_digit()));
            if !numeric {
                if is_dir {
                    pending.push(path);
                }
                continue;
            }
            let code = |i: usize| fields[i].parse::<u32>().unwrap_or(0);
            let (emotion, intensity, actor) = (code(2), code(3), code(6));
            let Some((category, arousal, valence)) = ravdess_label(emotion, intensity) else {
                return Err(MediaError::invalid(
                    &path,
                    Some("emotion"),
                    format!(
                        "fields `emotion` = {emotion:02} and `intensity` = {intensity:02}: \
                         emotions are 01 to 08, intensities 01 or 02 (neutral only 01)"
                    ),
                ));
            };
            let key = fields[1..].join("-");
            let clip = found.entry(key.clone()).or_insert_with(|| MediaClip {
                name: key,
                audio: None,
                frames: None,
                actor,
                emotion: category,
                intensity,
                arousal,
                valence,
            });
            if is_dir {
                clip.frames = Some(path);
            } else {
                clip.audio = Some(path);
            }
        }
    }
    if found.is_empty() {
        return Err(MediaError::Empty {
            path: dir.to_owned(),
            what: "no RAVDESS-style clips (MM-VV-EE-II-SS-RR-AA.wav or frame folders)",
        });
    }
    Ok(found.into_values().collect())
}

/// The kinds a media file's refusal has: a missing file is the system's
/// error, damaged bytes the decoder's, a header out of range names its
/// field; the messages name the file.
#[cfg(test)]
mod tests {
    use super::*;

    /// A 16-bit mono WAV of `samples` at `rate`.
    fn wav(rate: u32, samples: &[i16]) -> Vec<u8> {
        let mut bytes = std::io::Cursor::new(Vec::new());
        let spec = hound::WavSpec {
            channels: 1,
            sample_rate: rate,
            bits_per_sample: 16,
            sample_format: hound::SampleFormat::Int,
        };
        let mut w = hound::WavWriter::new(&mut bytes, spec).expect("writer");
        for &s in samples {
            w.write_sample(s).expect("sample");
        }
        w.finalize().expect("finalise");
        bytes.into_inner()
    }

    #[test]
    fn a_missing_file_is_the_systems_error_and_damaged_bytes_the_decoders() {
        let missing = Path::new("/nonexistent/affcore/clip.wav");
        match read_wav(missing) {
            Err(MediaError::Io(io)) => {
                assert_eq!(io.path, missing);
                assert_eq!(io.source.kind(), std::io::ErrorKind::NotFound);
            }
            other => panic!("{other:?}"),
        }
        let e = decode_wav(b"RIFF1234", Path::new("a.wav")).expect_err("refused");
        assert!(matches!(e, MediaError::Format { .. }), "{e:?}");
        assert_eq!(e.to_string(), "a.wav: not a readable WAV file");
        let e = decode_frame(b"not an image", Path::new("f.png")).expect_err("refused");
        assert!(matches!(e, MediaError::Format { .. }), "{e:?}");
    }

    #[test]
    fn a_header_out_of_range_names_its_field_and_a_good_file_reads() {
        let e = decode_wav(&wav(1_000, &[0; 64]), Path::new("slow.wav")).expect_err("refused");
        match &e {
            MediaError::Invalid { field, .. } => assert_eq!(*field, Some("sample_rate")),
            other => panic!("{other:?}"),
        }
        assert!(
            e.to_string()
                .starts_with("slow.wav: field `sample_rate` = 1000 Hz: 4000 to 768000 Hz"),
            "{e}"
        );
        let samples = decode_wav(&wav(16_000, &[16_384; 160]), Path::new("ok.wav")).expect("reads");
        assert_eq!(samples.len(), 160);
        assert!((samples[80] - 0.5).abs() < 1e-6);
    }

    #[test]
    fn generated_clips_out_of_range_are_a_setting_refused() {
        let e = write_synthetic(Path::new("/nonexistent"), 0, 1, 1, 1.0).expect_err("refused");
        match e {
            MediaError::Setting(s) => assert_eq!(s.field(), "--clips"),
            other => panic!("{other:?}"),
        }
    }
}
