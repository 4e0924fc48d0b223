//! MCCNN inference on one core (run with `cargo bench --bench mccnn`); the
//! Flex backend runs single-threaded, so these are one-core times.
//!
//! - `chunk_both`: one 500 ms chunk (mean face and Mel spectrogram) through
//!   both channels, the fusion and the output: the per-chunk latency of a
//!   live session (target: under 5 ms).
//! - `chunk_face`, `chunk_audio`: one channel alone.
//! - `batch_64`: 64 chunks in one batch (divide by 64 for the throughput of
//!   feature extraction).
//! - `front_end`: the Mel spectrogram of 500 ms of 16 kHz audio and the mean
//!   of 12 face frames, the work before the network.
//! - `resample_polyphase`, `resample_direct_per_tap`: one second of audio at 48,
//!   44.1 and 22.05 kHz to 16 kHz, by the polyphase table (with its
//!   construction) and by the direct evaluation it replaced (the kernel
//!   computed at every tap); 1 s over the time is the multiple of real time.

use affcore::learning::mccnn::network::{AUDIO_VALUES, FACE_VALUES};
use affcore::learning::mccnn::train::untrained;
use affcore::learning::mccnn::{Architecture, Mccnn};
use affcore_components::media::{
    CHUNK_SAMPLES, FACE_FRAMES, MelSpectrogram, SAMPLE_RATE, mean_faces, resample, resample_direct,
};
use divan::Bencher;

fn main() {
    divan::main();
}

fn inputs() -> (Vec<f32>, Vec<f32>) {
    let face = (0..FACE_VALUES)
        .map(|i| ((i * 37) % 256) as f32 / 255.0)
        .collect();
    let audio = (0..AUDIO_VALUES)
        .map(|i| ((i * 11) % 97) as f32 / 10.0 - 8.0)
        .collect();
    (face, audio)
}

fn net() -> Mccnn {
    Mccnn::new(untrained(Architecture::default(), 1))
}

#[divan::bench]
fn chunk_both(bencher: Bencher) {
    let (net, (face, audio)) = (net(), inputs());
    bencher.bench_local(|| net.predict([(Some(face.as_slice()), Some(audio.as_slice()))]));
}

#[divan::bench]
fn chunk_face(bencher: Bencher) {
    let (net, (face, _)) = (net(), inputs());
    bencher.bench_local(|| net.predict([(Some(face.as_slice()), None)]));
}

#[divan::bench]
fn chunk_audio(bencher: Bencher) {
    let (net, (_, audio)) = (net(), inputs());
    bencher.bench_local(|| net.predict([(None, Some(audio.as_slice()))]));
}

#[divan::bench]
fn batch_64(bencher: Bencher) {
    let (net, (face, audio)) = (net(), inputs());
    bencher.bench_local(|| {
        net.predict((0..64).map(|_| (Some(face.as_slice()), Some(audio.as_slice()))))
    });
}

#[divan::bench]
fn front_end(bencher: Bencher) {
    let mel = MelSpectrogram::new();
    let samples: Vec<f32> = (0..CHUNK_SAMPLES)
        .map(|i| (i as f32 * 0.05).sin() * 0.3)
        .collect();
    let frames: Vec<Vec<f32>> = (0..FACE_FRAMES).map(|_| inputs().0).collect();
    bencher.bench_local(|| (mel.chunk(&samples), mean_faces(&frames)));
}

/// One second of a 440 Hz tone at `rate`.
fn second_at(rate: u32) -> Vec<f32> {
    (0..rate)
        .map(|i| (std::f64::consts::TAU * 440.0 * f64::from(i) / f64::from(rate)).sin() as f32)
        .collect()
}

#[divan::bench(args = [48_000, 44_100, 22_050])]
fn resample_polyphase(bencher: Bencher, rate: u32) {
    let x = second_at(rate);
    bencher.bench_local(|| resample(&x, rate, SAMPLE_RATE));
}

#[divan::bench(args = [48_000, 44_100, 22_050], sample_count = 5)]
fn resample_direct_per_tap(bencher: Bencher, rate: u32) {
    let x = second_at(rate);
    bencher.bench_local(|| resample_direct(&x, rate, SAMPLE_RATE));
}
