//! Media files for the MCCNN's front ends: WAV audio (any rate, depth and
//! channel count, to 16 kHz mono) and face frames (PNG or JPEG files, or a
//! folder of them in name order, at 25 fps). Every error names the file.

use std::path::{Path, PathBuf};

use affcore_components::media::{
    Frame, SAMPLE_RATE, face_image, mean_faces, mix_to_mono, resample,
};
use anyhow::{Context, Result, bail};

/// A WAV file's samples as 16 kHz mono in [-1, 1].
pub fn read_wav(path: &Path) -> Result<Vec<f32>> {
    let mut reader = hound::WavReader::open(path)
        .with_context(|| format!("{}: not a readable WAV file", path.display()))?;
    let spec = reader.spec();
    if spec.channels == 0 || spec.sample_rate == 0 {
        bail!(
            "{}: field `channels` = {}, `sample_rate` = {}: both must be positive",
            path.display(),
            spec.channels,
            spec.sample_rate
        );
    }
    let samples: Vec<f32> = match spec.sample_format {
        hound::SampleFormat::Float => reader
            .samples::<f32>()
            .collect::<Result<_, _>>()
            .with_context(|| format!("{}: damaged sample data", path.display()))?,
        hound::SampleFormat::Int => {
            if !(1..=32).contains(&spec.bits_per_sample) {
                bail!(
                    "{}: field `bits_per_sample` = {}: 1 to 32 expected",
                    path.display(),
                    spec.bits_per_sample
                );
            }
            let scale = 2f32.powi(i32::from(spec.bits_per_sample) - 1);
            reader
                .samples::<i32>()
                .map(|s| s.map(|v| v as f32 / scale))
                .collect::<Result<_, _>>()
                .with_context(|| format!("{}: damaged sample data", path.display()))?
        }
    };
    let mono = mix_to_mono(&samples, usize::from(spec.channels));
    Ok(resample(&mono, spec.sample_rate, SAMPLE_RATE))
}

/// One image file as a frame.
pub fn read_frame(path: &Path) -> Result<Frame> {
    let image = image::open(path)
        .with_context(|| format!("{}: not a readable PNG or JPEG image", path.display()))?;
    let rgb = image.to_rgb8();
    Ok(Frame {
        width: rgb.width() as usize,
        height: rgb.height() as usize,
        channels: 3,
        pixels: rgb.into_raw(),
    })
}

/// The image files of a folder (`.png`, `.jpg`, `.jpeg`), in name order.
pub fn frame_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot read the folder of frames", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        bail!("{}: no PNG or JPEG frames in the folder", dir.display());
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
