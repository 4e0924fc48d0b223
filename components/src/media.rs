//! The MCCNN's front ends as pure math on samples and pixels: audio to a
//! 500 ms log-Mel spectrogram, face frames to a 64 x 64 greyscale mean face.
//!
//! Audio (the paper: 16 kHz, pre-emphasis, Hamming window, a Mel
//! spectrogram of 500 ms): any rate and channel count is mixed to mono and
//! resampled to 16 kHz with a polyphase windowed-sinc interpolator
//! (low-passed below the lower Nyquist frequency when downsampling), cut into chunks of 8,000
//! samples, pre-emphasised (`y[n] = x[n] - 0.97 x[n-1]`), and framed into 65
//! Hamming-windowed frames of 512 samples (32 ms) every 117 samples
//! (7.3 ms; 512 + 64 x 117 = 8,000), each a 512-point real FFT whose power
//! spectrum goes through 64 triangular Mel filters (HTK Mel scale, 0 to 8
//! kHz), then log(1e-6 + energy): 64 Mel bins x 65 frames.
//!
//! Faces (the paper: a 64 x 64 greyscale mean face of 12 frames, 500 ms at
//! 25 fps): each frame is converted to greyscale (ITU-R BT.601 luma),
//! resized to 64 x 64 by area averaging (each output pixel the mean of the
//! input pixels it covers, fractional edges weighted), scaled to [0, 1], and
//! 12 consecutive frames are averaged. Faces are expected pre-cropped.

use std::sync::Arc;

use realfft::{RealFftPlanner, RealToComplex};

/// The rate the audio channel works at.
pub const SAMPLE_RATE: u32 = 16_000;
/// Samples in one 500 ms chunk.
pub const CHUNK_SAMPLES: usize = 8_000;
/// Samples per analysis frame (and FFT size).
pub const FRAME: usize = 512;
/// Samples between frame starts.
pub const HOP: usize = 117;
/// Frames per chunk.
pub const FRAMES: usize = 65;
/// Mel bins.
pub const MEL_BINS: usize = 64;
/// Pre-emphasis coefficient.
pub const PRE_EMPHASIS: f32 = 0.97;
/// Side of the face image.
pub const FACE_SIDE: usize = 64;
/// Frames per mean face (500 ms at 25 fps).
pub const FACE_FRAMES: usize = 12;

/// Zero-crossings each side of the resampling kernel.
const TAPS: usize = 16;

/// Interleaved samples of `channels` channels mixed to mono.
pub fn mix_to_mono(interleaved: &[f32], channels: usize) -> Vec<f32> {
    let channels = channels.max(1);
    interleaved
        .chunks_exact(channels)
        .map(|frame| frame.iter().sum::<f32>() / channels as f32)
        .collect()
}

/// The resampling kernel at offset `t` input samples from the output
/// sample's centre: a sinc cut off at `cutoff` (in units of the input's
/// Nyquist frequency) under a Blackman window over [-half, half].
fn kernel(t: f64, cutoff: f64, half: f64) -> f64 {
    if t.abs() > half {
        return 0.0;
    }
    let arg = t * cutoff;
    let sinc = if arg.abs() < 1e-12 {
        1.0
    } else {
        (std::f64::consts::PI * arg).sin() / (std::f64::consts::PI * arg)
    };
    let u = (t / half + 1.0) / 2.0;
    let window = 0.42 - 0.5 * (std::f64::consts::TAU * u).cos()
        + 0.08 * (2.0 * std::f64::consts::TAU * u).cos();
    cutoff * sinc * window
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// `len to / from` rounded to the nearest integer (halves up), exactly.
fn output_len(len: usize, from: u64, to: u64) -> usize {
    let num = u128::from(len as u64) * u128::from(to) * 2 + u128::from(from);
    (num / (2 * u128::from(from))) as usize
}

/// The most kernel values a polyphase table may hold (16 MiB of `f32`);
/// rate pairs whose table would be larger (coprime rates far above the
/// target, which no audio file has) are evaluated directly.
const MAX_TABLE: usize = 1 << 22;

/// A rational resampler from `from` Hz to `to` Hz: the windowed sinc of
/// [`resample_direct`] (Blackman window, 16 zero-crossings a side, cut off
/// at the lower Nyquist frequency), tabulated once per phase.
///
/// With `to / from = up / down` in lowest terms, output sample `n` lies at
/// input position `n down / up`, whose fractional part is one of `up`
/// phases `p / up`; the kernel's values at each phase are computed once,
/// so an output sample costs one dot product of the input with a table row
/// instead of a sine and two cosines per tap. Positions are exact integers
/// (no drift over long files).
#[derive(Clone, Debug)]
pub struct Resampler {
    from: u32,
    to: u32,
    up: u64,
    down: u64,
    /// The first tap of every row, relative to the integer input position.
    first: i64,
    /// Taps per row.
    width: usize,
    /// `up` rows of `width` kernel values, row `p` for phase `p / up`;
    /// empty when the table would exceed [`MAX_TABLE`].
    table: Vec<f32>,
}

impl Resampler {
    /// The resampler from `from` Hz to `to` Hz (both positive).
    pub fn new(from: u32, to: u32) -> Resampler {
        let (f, t) = (u64::from(from.max(1)), u64::from(to.max(1)));
        let g = gcd(f, t);
        let (up, down) = (t / g, f / g);
        let cutoff = (t as f64 / f as f64).min(1.0);
        let half = TAPS as f64 / cutoff;
        let reach = half.ceil() as i64;
        let first = -reach;
        // Taps j in [-reach, reach + 1]: every j with |p / up - j| <= half.
        let width = (2 * reach + 2) as usize;
        let table = if from == to || (up as usize).saturating_mul(width) > MAX_TABLE {
            Vec::new()
        } else {
            (0..up)
                .flat_map(|p| {
                    let frac = p as f64 / up as f64;
                    (0..width as i64)
                        .map(move |j| kernel(frac - (first + j) as f64, cutoff, half) as f32)
                })
                .collect()
        };
        Resampler {
            from,
            to,
            up,
            down,
            first,
            width,
            table,
        }
    }

    /// The number of output samples for `len` input samples: `len to / from`
    /// rounded to the nearest integer (halves up).
    pub fn output_len(&self, len: usize) -> usize {
        output_len(len, self.down, self.up)
    }

    /// `x` resampled.
    pub fn process(&self, x: &[f32]) -> Vec<f32> {
        if self.from == self.to || x.is_empty() {
            return x.to_vec();
        }
        if self.table.is_empty() {
            return resample_direct(x, self.from, self.to);
        }
        let len = x.len() as i64;
        let out_len = self.output_len(x.len());
        let mut out = Vec::with_capacity(out_len);
        // The output sample's input position as integer part and phase.
        let (step_whole, step_phase) = ((self.down / self.up) as i64, self.down % self.up);
        let (mut whole, mut phase) = (0i64, 0u64);
        for _ in 0..out_len {
            let row = &self.table[phase as usize * self.width..][..self.width];
            let start = whole + self.first;
            let value = if start >= 0 && start + self.width as i64 <= len {
                dot(&x[start as usize..][..self.width], row)
            } else {
                // Near the edges, taps outside the input are silence.
                let lo = (-start).clamp(0, self.width as i64) as usize;
                let hi = (len - start).clamp(0, self.width as i64) as usize;
                if lo < hi {
                    let from = (start + lo as i64) as usize;
                    dot(&x[from..from + (hi - lo)], &row[lo..hi])
                } else {
                    0.0
                }
            };
            out.push(value);
            whole += step_whole;
            phase += step_phase;
            if phase >= self.up {
                phase -= self.up;
                whole += 1;
            }
        }
        out
    }
}

/// The dot product of two slices of equal length, in eight lanes so that
/// it vectorises.
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut lanes = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for l in 0..8 {
            lanes[l] += x[l] * y[l];
        }
    }
    lanes.iter().sum::<f32>() + tail
}

/// `x` at `from` Hz resampled to `to` Hz by a [`Resampler`] (windowed sinc,
/// Blackman window, 16 zero-crossings a side, cut-off at the lower Nyquist
/// frequency).
///
/// When the input is shorter than the table has rows (rates with many
/// phases, such as a coprime pair, on a short clip), building the table
/// would cost more than the resampling: the kernel is then evaluated
/// directly, as [`resample_direct`] (equal within 2e-6).
pub fn resample(x: &[f32], from: u32, to: u32) -> Vec<f32> {
    let (f, t) = (u64::from(from.max(1)), u64::from(to.max(1)));
    if (output_len(x.len(), f, t) as u64) < t / gcd(f, t) {
        return resample_direct(x, from, to);
    }
    Resampler::new(from, to).process(x)
}

/// The same resampling evaluated directly: the kernel computed in double
/// precision at every tap of every output sample. The tests' oracle for
/// [`Resampler`], and its fallback for rate pairs whose table would be too
/// large.
pub fn resample_direct(x: &[f32], from: u32, to: u32) -> Vec<f32> {
    if from == to || x.is_empty() {
        return x.to_vec();
    }
    let (f, t) = (u64::from(from.max(1)), u64::from(to.max(1)));
    let cutoff = (t as f64 / f as f64).min(1.0);
    let half = TAPS as f64 / cutoff;
    let out_len = output_len(x.len(), f, t);
    let mut out = Vec::with_capacity(out_len);
    for n in 0..out_len {
        // The exact position n from / to, as integer part and fraction.
        let pos = u128::from(n as u64) * u128::from(f);
        let centre = (pos / u128::from(t)) as f64 + (pos % u128::from(t)) as f64 / t as f64;
        let lo = (centre - half).ceil().max(0.0) as usize;
        let hi = ((centre + half).floor() as usize).min(x.len() - 1);
        let mut acc = 0.0f64;
        for (k, &v) in x.iter().enumerate().take(hi + 1).skip(lo) {
            acc += f64::from(v) * kernel(centre - k as f64, cutoff, half);
        }
        out.push(acc as f32);
    }
    out
}

/// The HTK Mel scale.
fn hz_to_mel(hz: f64) -> f64 {
    2595.0 * (1.0 + hz / 700.0).log10()
}

fn mel_to_hz(mel: f64) -> f64 {
    700.0 * (10f64.powf(mel / 2595.0) - 1.0)
}

/// The log-Mel spectrogram of 500 ms chunks (precomputed window, filters
/// and FFT plan).
pub struct MelSpectrogram {
    window: Vec<f32>,
    /// Per Mel bin, (first FFT bin, weights).
    filters: Vec<(usize, Vec<f32>)>,
    fft: Arc<dyn RealToComplex<f32>>,
}

impl std::fmt::Debug for MelSpectrogram {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MelSpectrogram")
            .field("frame", &FRAME)
            .field("hop", &HOP)
            .field("mel_bins", &MEL_BINS)
            .finish()
    }
}

impl Default for MelSpectrogram {
    fn default() -> Self {
        Self::new()
    }
}

impl MelSpectrogram {
    /// The paper's front end (see the module's documentation).
    pub fn new() -> MelSpectrogram {
        let window = (0..FRAME)
            .map(|n| {
                (0.54 - 0.46 * (std::f64::consts::TAU * n as f64 / (FRAME - 1) as f64).cos()) as f32
            })
            .collect();
        let bins = FRAME / 2 + 1;
        let nyquist = f64::from(SAMPLE_RATE) / 2.0;
        let top = hz_to_mel(nyquist);
        let edges: Vec<f64> = (0..MEL_BINS + 2)
            .map(|i| mel_to_hz(top * i as f64 / (MEL_BINS + 1) as f64))
            .collect();
        let bin_hz = |k: usize| k as f64 * f64::from(SAMPLE_RATE) / FRAME as f64;
        let filters = (0..MEL_BINS)
            .map(|m| {
                let (lo, centre, hi) = (edges[m], edges[m + 1], edges[m + 2]);
                let first = (0..bins).find(|&k| bin_hz(k) > lo).unwrap_or(bins - 1);
                let weights: Vec<f32> = (first..bins)
                    .take_while(|&k| bin_hz(k) < hi)
                    .map(|k| {
                        let f = bin_hz(k);
                        let w = if f <= centre {
                            (f - lo) / (centre - lo)
                        } else {
                            (hi - f) / (hi - centre)
                        };
                        w.max(0.0) as f32
                    })
                    .collect();
                (first, weights)
            })
            .collect();
        let fft = RealFftPlanner::<f32>::new().plan_fft_forward(FRAME);
        MelSpectrogram {
            window,
            filters,
            fft,
        }
    }

    /// The spectrogram of one chunk of 16 kHz mono samples (fewer than
    /// 8,000 are padded with silence, more are cut), `MEL_BINS x FRAMES`
    /// values, Mel bin by Mel bin (row-major, a row per bin).
    pub fn chunk(&self, samples: &[f32]) -> Vec<f32> {
        let mut x = vec![0.0f32; CHUNK_SAMPLES];
        let n = samples.len().min(CHUNK_SAMPLES);
        x[..n].copy_from_slice(&samples[..n]);
        // Pre-emphasis within the chunk (the first sample passes as is).
        for i in (1..CHUNK_SAMPLES).rev() {
            x[i] -= PRE_EMPHASIS * x[i - 1];
        }
        let mut out = vec![0.0f32; MEL_BINS * FRAMES];
        let mut frame = self.fft.make_input_vec();
        let mut spectrum = self.fft.make_output_vec();
        let mut power = vec![0.0f32; FRAME / 2 + 1];
        for t in 0..FRAMES {
            let start = t * HOP;
            for (i, v) in frame.iter_mut().enumerate() {
                *v = x[start + i] * self.window[i];
            }
            // Lengths match the plan, so the transform cannot fail.
            if self.fft.process(&mut frame, &mut spectrum).is_err() {
                continue;
            }
            for (p, c) in power.iter_mut().zip(&spectrum) {
                *p = c.norm_sqr();
            }
            for (m, (first, weights)) in self.filters.iter().enumerate() {
                let energy: f32 = weights
                    .iter()
                    .zip(&power[*first..])
                    .map(|(w, p)| w * p)
                    .sum();
                out[m * FRAMES + t] = (1e-6 + energy).ln();
            }
        }
        out
    }

    /// Spectrograms of every whole or partial 500 ms chunk of `samples`
    /// (16 kHz mono); a last chunk shorter than 250 ms is dropped.
    pub fn chunks(&self, samples: &[f32]) -> Vec<Vec<f32>> {
        samples
            .chunks(CHUNK_SAMPLES)
            .filter(|c| c.len() * 2 >= CHUNK_SAMPLES)
            .map(|c| self.chunk(c))
            .collect()
    }
}

/// One frame as 8-bit pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Channels per pixel: 1 (grey), 2 (grey, alpha), 3 (RGB) or 4 (RGBA).
    pub channels: usize,
    /// Row-major pixels.
    pub pixels: Vec<u8>,
}

/// A frame as a `FACE_SIDE x FACE_SIDE` greyscale image in [0, 1]
/// (BT.601 luma, area-averaged resize; alpha is ignored).
pub fn face_image(frame: &Frame) -> Vec<f32> {
    let (w, h, c) = (
        frame.width.max(1),
        frame.height.max(1),
        frame.channels.max(1),
    );
    let grey: Vec<f32> = frame
        .pixels
        .chunks_exact(c)
        .map(|p| match c {
            1 | 2 => f32::from(p[0]),
            _ => 0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2]),
        } / 255.0)
        .collect();
    let mut out = vec![0.0f32; FACE_SIDE * FACE_SIDE];
    let sx = w as f64 / FACE_SIDE as f64;
    let sy = h as f64 / FACE_SIDE as f64;
    // Per output column (row), the input columns (rows) it covers and
    // their weights.
    let spans = |scale: f64, len: usize| -> Vec<Vec<(usize, f64)>> {
        (0..FACE_SIDE)
            .map(|o| {
                let (a, b) = (o as f64 * scale, (o + 1) as f64 * scale);
                let mut v = Vec::new();
                let mut i = a.floor() as usize;
                while (i as f64) < b && i < len {
                    let lo = a.max(i as f64);
                    let hi = b.min((i + 1) as f64);
                    if hi > lo {
                        v.push((i, hi - lo));
                    }
                    i += 1;
                }
                if v.is_empty() {
                    v.push(((((a + b) / 2.0) as usize).min(len - 1), 1.0));
                }
                v
            })
            .collect()
    };
    let xs = spans(sx, w);
    let ys = spans(sy, h);
    for (oy, rows) in ys.iter().enumerate() {
        for (ox, cols) in xs.iter().enumerate() {
            let mut acc = 0.0f64;
            let mut total = 0.0f64;
            for &(y, wy) in rows {
                for &(x, wx) in cols {
                    acc += f64::from(grey[y * w + x]) * wy * wx;
                    total += wy * wx;
                }
            }
            out[oy * FACE_SIDE + ox] = (acc / total) as f32;
        }
    }
    out
}

/// The mean of consecutive groups of `FACE_FRAMES` face images (a last
/// group of fewer than half is dropped, a longer partial one averaged).
pub fn mean_faces(faces: &[Vec<f32>]) -> Vec<Vec<f32>> {
    faces
        .chunks(FACE_FRAMES)
        .filter(|g| g.len() * 2 >= FACE_FRAMES)
        .map(|group| {
            let mut mean = vec![0.0f32; FACE_SIDE * FACE_SIDE];
            for f in group {
                for (m, v) in mean.iter_mut().zip(f) {
                    *m += v;
                }
            }
            for m in &mut mean {
                *m /= group.len() as f32;
            }
            mean
        })
        .collect()
}
