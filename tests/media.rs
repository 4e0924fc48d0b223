//! The MCCNN's front ends: mono mixing, resampling, the 64 x 65 log-Mel
//! spectrogram of a 500 ms chunk, and the 64 x 64 greyscale mean face.

use affcore_components::media::{
    CHUNK_SAMPLES, FACE_SIDE, FRAMES, Frame, MEL_BINS, MelSpectrogram, Resampler, SAMPLE_RATE,
    face_image, mean_faces, mix_to_mono, resample, resample_direct,
};

use crate::common::data_path;

fn tone(freq: f64, rate: u32, seconds: f64, amplitude: f32) -> Vec<f32> {
    let n = (f64::from(rate) * seconds) as usize;
    (0..n)
        .map(|i| {
            amplitude * (std::f64::consts::TAU * freq * i as f64 / f64::from(rate)).sin() as f32
        })
        .collect()
}

fn rms(x: &[f32]) -> f32 {
    (x.iter().map(|v| v * v).sum::<f32>() / x.len() as f32).sqrt()
}

/// The largest difference of 1 s at 16 kHz from a 440 Hz tone of
/// amplitude 0.5, away from the edges.
fn error_from_tone(x: &[f32]) -> f32 {
    let want = tone(440.0, SAMPLE_RATE, 1.0, 0.5);
    x[400..15_600]
        .iter()
        .zip(&want[400..15_600])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max)
}

#[test]
fn channels_are_mixed_to_mono() {
    assert_eq!(mix_to_mono(&[1.0, 3.0, -2.0, 2.0], 2), vec![2.0, 0.0]);
    assert_eq!(mix_to_mono(&[0.5, 0.25], 1), vec![0.5, 0.25]);
}

#[test]
fn resampling_keeps_a_tone_and_removes_what_lies_above_nyquist() {
    for from in [44_100u32, 48_000, 8_000, 22_050] {
        let x = tone(440.0, from, 1.0, 0.5);
        let y = resample(&x, from, SAMPLE_RATE);
        assert_eq!(y.len(), SAMPLE_RATE as usize, "from {from} Hz");
        // Away from the edges, within 1 % of the amplitude.
        let worst = error_from_tone(&y);
        assert!(worst < 0.005, "from {from} Hz: worst error {worst}");
    }
    // A 12 kHz tone cannot exist at 16 kHz: the low-pass removes it.
    let high = resample(&tone(12_000.0, 48_000, 0.5, 0.5), 48_000, SAMPLE_RATE);
    assert!(rms(&high[400..7_600]) < 0.01, "{}", rms(&high[400..7_600]));
    assert_eq!(resample(&[1.0, 2.0], 16_000, 16_000), vec![1.0, 2.0]);
}

#[test]
fn a_tone_lights_its_mel_bin_and_silence_is_the_floor() {
    let mel = MelSpectrogram::new();
    let silence = mel.chunk(&[0.0; CHUNK_SAMPLES]);
    assert_eq!(silence.len(), MEL_BINS * FRAMES);
    let floor = (1e-6f32).ln();
    assert!(silence.iter().all(|&v| (v - floor).abs() < 1e-6));
    let mean_row =
        |s: &[f32], m: usize| s[m * FRAMES..(m + 1) * FRAMES].iter().sum::<f32>() / FRAMES as f32;
    let mut peaks = Vec::new();
    for freq in [300.0, 1_000.0, 4_000.0] {
        let s = mel.chunk(&tone(freq, SAMPLE_RATE, 0.5, 0.3));
        let peak = (0..MEL_BINS)
            .max_by(|&a, &b| mean_row(&s, a).total_cmp(&mean_row(&s, b)))
            .expect("bins");
        peaks.push(peak);
    }
    assert!(peaks[0] < peaks[1] && peaks[1] < peaks[2], "{peaks:?}");
    // Louder is more energy in the same bin; a short chunk is padded.
    let quiet = mel.chunk(&tone(1_000.0, SAMPLE_RATE, 0.5, 0.03));
    let loud = mel.chunk(&tone(1_000.0, SAMPLE_RATE, 0.5, 0.3));
    assert!(mean_row(&loud, peaks[1]) > mean_row(&quiet, peaks[1]) + 4.0);
    assert_eq!(mel.chunk(&[0.1; 100]).len(), MEL_BINS * FRAMES);
    // 1.3 s: two whole chunks and a 300 ms one (kept); 1.1 s: the 100 ms tail is dropped.
    assert_eq!(mel.chunks(&vec![0.0; 20_800]).len(), 3);
    assert_eq!(mel.chunks(&vec![0.0; 17_600]).len(), 2);
}

#[test]
fn faces_become_64_by_64_grey_and_are_averaged_in_twelves() {
    // A uniform RGB frame: BT.601 luma.
    let rgb = Frame {
        width: 100,
        height: 80,
        channels: 3,
        pixels: [200u8, 100, 50].repeat(8000),
    };
    let grey = face_image(&rgb);
    assert_eq!(grey.len(), FACE_SIDE * FACE_SIDE);
    let want = (0.299 * 200.0 + 0.587 * 100.0 + 0.114 * 50.0) / 255.0;
    assert!(grey.iter().all(|&v| (v - want).abs() < 1e-5));
    // A 128 x 128 checkerboard of single pixels averages to grey.
    let checker: Vec<u8> = (0..128 * 128)
        .map(|i| if (i % 128 + i / 128) % 2 == 0 { 255 } else { 0 })
        .collect();
    let small = face_image(&Frame {
        width: 128,
        height: 128,
        channels: 1,
        pixels: checker,
    });
    assert!(small.iter().all(|&v| (v - 0.5).abs() < 1e-5));
    // A 64 x 64 grey frame passes unchanged; alpha is ignored.
    let ramp: Vec<u8> = (0..64 * 64).flat_map(|i| [(i % 256) as u8, 7]).collect();
    let same = face_image(&Frame {
        width: 64,
        height: 64,
        channels: 2,
        pixels: ramp,
    });
    for (i, v) in same.iter().enumerate() {
        assert!((v - (i % 256) as f32 / 255.0).abs() < 1e-6);
    }
    let frames: Vec<Vec<f32>> = (0..30)
        .map(|i| vec![i as f32; FACE_SIDE * FACE_SIDE])
        .collect();
    let means = mean_faces(&frames);
    assert_eq!(means.len(), 3, "12 + 12 + a group of 6 (half) is kept");
    assert!((means[0][0] - 5.5).abs() < 1e-6 && (means[2][0] - 26.5).abs() < 1e-6);
    assert_eq!(
        mean_faces(&frames[..17]).len(),
        1,
        "a group of 5 is dropped"
    );
}

#[test]
fn wav_files_of_any_rate_depth_and_channels_become_16_khz_mono() {
    let dir = crate::common::temp_dir("media-wav");
    let cases: [(u32, u16, u16, hound::SampleFormat); 3] = [
        (44_100, 2, 16, hound::SampleFormat::Int),
        (8_000, 1, 24, hound::SampleFormat::Int),
        (48_000, 3, 32, hound::SampleFormat::Float),
    ];
    for (rate, channels, bits, format) in cases {
        let path = dir.join(format!("tone-{rate}-{channels}-{bits}.wav"));
        let spec = hound::WavSpec {
            channels,
            sample_rate: rate,
            bits_per_sample: bits,
            sample_format: format,
        };
        let mut w = hound::WavWriter::create(&path, spec).expect("writer");
        for v in tone(440.0, rate, 1.0, 0.5) {
            for _ in 0..channels {
                match format {
                    hound::SampleFormat::Float => w.write_sample(v).expect("sample"),
                    hound::SampleFormat::Int => {
                        let scale = 2f32.powi(i32::from(bits) - 1);
                        w.write_sample((v * scale) as i32).expect("sample")
                    }
                }
            }
        }
        w.finalize().expect("finalize");
        let x = affcore::io::media::read_wav(&path).expect("reads");
        assert_eq!(x.len(), 16_000, "{}", path.display());
        let worst = error_from_tone(&x);
        assert!(worst < 0.006, "{}: {worst}", path.display());
    }
    let bad = dir.join("broken.wav");
    std::fs::write(&bad, b"RIFF\x10\x00\x00\x00WAVEjunk").expect("writes");
    let err = format!(
        "{:#}",
        affcore::io::media::read_wav(&bad).expect_err("refused")
    );
    assert!(err.contains("broken.wav"), "{err}");
    // A float WAV holding NaN is refused, naming the sample and channel.
    let nan = dir.join("nan.wav");
    let spec = hound::WavSpec {
        channels: 2,
        sample_rate: 16_000,
        bits_per_sample: 32,
        sample_format: hound::SampleFormat::Float,
    };
    let mut w = hound::WavWriter::create(&nan, spec).expect("writer");
    for v in [0.1f32, 0.2, 0.3, f32::NAN, 0.5, 0.6] {
        w.write_sample(v).expect("sample");
    }
    w.finalize().expect("finishes");
    let err = format!(
        "{:#}",
        affcore::io::media::read_wav(&nan).expect_err("refused")
    );
    assert!(
        err.contains("nan.wav") && err.contains("sample 3 (channel 1) is NaN"),
        "{err}"
    );
}

#[test]
fn a_folder_of_frames_becomes_mean_faces() {
    let dir = crate::common::temp_dir("media-frames");
    for i in 0..24u8 {
        let value = if i < 12 { 40 } else { 200 };
        let img = image::RgbImage::from_pixel(96, 96, image::Rgb([value, value, value]));
        img.save(dir.join(format!("frame-{i:03}.png")))
            .expect("saves");
    }
    std::fs::write(dir.join("notes.txt"), "not a frame").expect("writes");
    let faces = affcore::io::media::read_mean_faces(&dir).expect("reads");
    assert_eq!(faces.len(), 2);
    assert!(faces[0].iter().all(|&v| (v - 40.0 / 255.0).abs() < 1e-5));
    assert!(faces[1].iter().all(|&v| (v - 200.0 / 255.0).abs() < 1e-5));
    std::fs::write(dir.join("frame-999.png"), b"\x89PNG broken").expect("writes");
    let err = format!(
        "{:#}",
        affcore::io::media::read_mean_faces(&dir).expect_err("refused")
    );
    assert!(err.contains("frame-999.png"), "{err}");
    let empty = crate::common::temp_dir("media-empty");
    let err = format!(
        "{:#}",
        affcore::io::media::read_mean_faces(&empty).expect_err("refused")
    );
    assert!(err.contains("no PNG or JPEG"), "{err}");
}

/// `affcore mccnn synth` writes clips a user's data would look like, the
/// same every time, whose voices carry arousal and faces valence.
#[test]
fn generated_clips_carry_their_labels() {
    let dir = crate::common::temp_dir("media-synth");
    for out in ["a", "b"] {
        crate::cli::ok(&crate::cli::affcore(
            &[
                "mccnn", "synth", "--out", out, "--clips", "16", "--seed", "4", "--actors", "4",
            ],
            &dir,
        ));
    }
    let labels = std::fs::read_to_string(dir.join("a/labels.csv")).expect("labels");
    assert_eq!(
        labels,
        std::fs::read_to_string(dir.join("b/labels.csv")).expect("labels")
    );
    let wav = |o: &str| std::fs::read(dir.join(o).join("clips/clip-0007/audio.wav")).expect("wav");
    assert_eq!(wav("a"), wav("b"), "the same seed writes the same audio");
    let mel = MelSpectrogram::new();
    let (mut arousal, mut energy, mut valence, mut smile) = (vec![], vec![], vec![], vec![]);
    for line in labels.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), 6, "{line}");
        let audio = affcore::io::media::read_wav(&dir.join("a").join(f[4])).expect("audio");
        let chunks = mel.chunks(&audio);
        assert_eq!(chunks.len(), 4, "2 s are four 500 ms chunks");
        let faces = affcore::io::media::read_mean_faces(&dir.join("a").join(f[5])).expect("faces");
        assert_eq!(faces.len(), 4, "50 frames are four mean faces of 12");
        arousal.push(f[2].parse::<f64>().expect("arousal"));
        valence.push(f[3].parse::<f64>().expect("valence"));
        // Loudness (the spectrogram's energy also follows pitch and
        // brightness, through the pre-emphasis).
        energy.push(f64::from(rms(&audio)));
        // The mouth's centre sits lower (a smile) with valence: the dark
        // rows of the lower face's middle column, weighted by height.
        let face = &faces[0];
        let (mut weight, mut dark) = (0.0, 0.0);
        for y in 36..60 {
            let d = 1.0 - f64::from(face[y * FACE_SIDE + FACE_SIDE / 2]);
            weight += d * y as f64;
            dark += d;
        }
        smile.push(weight / dark);
    }
    let r = |a: &[f64], b: &[f64]| {
        let (ma, mb) = (
            a.iter().sum::<f64>() / a.len() as f64,
            b.iter().sum::<f64>() / b.len() as f64,
        );
        let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
        let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
        let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
        cov / (va * vb).sqrt()
    };
    assert!(
        r(&arousal, &energy) > 0.7,
        "arousal-energy r = {}",
        r(&arousal, &energy)
    );
    assert!(
        r(&valence, &smile) > 0.5,
        "valence-mouth r = {}",
        r(&valence, &smile)
    );
    let bad = crate::cli::affcore(&["mccnn", "synth", "--out", "c", "--clips", "0"], &dir);
    assert!(!bad.status.success());
}

/// A RAVDESS-style folder: clips found at any depth, audio and frame
/// folders of one performance joined across modalities, labels from the
/// documented table, other names skipped, bad codes named.
#[test]
fn a_ravdess_style_folder_is_read_with_its_labels() {
    use affcore_components::media_synth::{Emotion, ravdess_label};
    let dir = crate::common::temp_dir("media-ravdess");
    let actor = dir.join("Actor_01");
    std::fs::create_dir_all(actor.join("01-01-03-02-01-01-01")).expect("frames folder");
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 48_000,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    for name in [
        "03-01-03-02-01-01-01",
        "03-01-01-01-02-02-01",
        "03-01-04-01-01-01-01",
    ] {
        let mut w =
            hound::WavWriter::create(actor.join(format!("{name}.wav")), spec).expect("writer");
        for _ in 0..4800 {
            w.write_sample(0i16).expect("sample");
        }
        w.finalize().expect("finalize");
    }
    std::fs::write(actor.join("README.txt"), "not a clip").expect("writes");
    std::fs::write(actor.join("notes-01.wav"), "not a clip name").expect("writes");
    let clips = affcore::io::media::ravdess_clips(&dir).expect("reads");
    assert_eq!(clips.len(), 3, "{clips:?}");
    let happy = clips
        .iter()
        .find(|c| c.emotion == Emotion::Happy)
        .expect("happy");
    assert!(
        happy.audio.is_some() && happy.frames.is_some(),
        "joined across modalities: {happy:?}"
    );
    assert_eq!((happy.intensity, happy.actor), (2, 1));
    let (_, a, v) = ravdess_label(3, 2).expect("label");
    assert_eq!((happy.arousal, happy.valence), (a, v));
    assert!(
        a > Emotion::Happy.arousal_valence().0,
        "strong intensity is more aroused"
    );
    let sad = clips
        .iter()
        .find(|c| c.emotion == Emotion::Sad)
        .expect("sad");
    assert!(sad.arousal < 0.0 && sad.valence < 0.0 && sad.frames.is_none());
    assert!(
        ravdess_label(1, 2).is_none(),
        "neutral has no strong intensity"
    );
    std::fs::write(actor.join("03-01-09-01-01-01-01.wav"), "").expect("writes");
    let err = format!(
        "{:#}",
        affcore::io::media::ravdess_clips(&dir).expect_err("refused")
    );
    assert!(
        err.contains("03-01-09-01-01-01-01.wav") && err.contains("emotion") && err.contains("09"),
        "{err}"
    );
}

/// Deterministic noise in [-0.5, 0.5] (a full-band signal).
fn noise(n: usize, seed: u64) -> Vec<f32> {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..n)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32 - 0.5
        })
        .collect()
}

#[test]
fn the_polyphase_resampler_is_the_direct_windowed_sinc() {
    // Common rates both ways, a ratio with many phases (160 / 441), a
    // coprime one (16,000 phases), and a tiny input shorter than the kernel.
    for (from, to, len) in [
        (44_100u32, 16_000u32, 4_410usize),
        (48_000, 16_000, 4_800),
        (22_050, 16_000, 2_205),
        (8_000, 16_000, 800),
        (11_025, 16_000, 1_103),
        (96_000, 16_000, 9_600),
        (44_101, 16_000, 4_410),
        (16_000, 44_100, 1_600),
        (44_100, 16_000, 7),
    ] {
        let x = noise(len, u64::from(from));
        let fast = Resampler::new(from, to).process(&x);
        let slow = resample_direct(&x, from, to);
        assert_eq!(fast.len(), slow.len(), "{from} -> {to}");
        assert_eq!(fast.len(), Resampler::new(from, to).output_len(len));
        let worst = fast
            .iter()
            .zip(&slow)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        // Single-precision table and sums against double precision.
        assert!(worst < 2e-6, "{from} -> {to}: worst difference {worst}");
    }
    // Output lengths round len to / from to the nearest sample.
    assert_eq!(Resampler::new(44_100, 16_000).output_len(44_100), 16_000);
    assert_eq!(Resampler::new(48_000, 16_000).output_len(4), 1);
    assert_eq!(Resampler::new(48_000, 16_000).output_len(1), 0);
    assert_eq!(Resampler::new(48_000, 16_000).output_len(2), 1);
}

/// The samples of a float WAV file as they are.
fn float_wav(name: &str) -> Vec<f32> {
    let mut reader = hound::WavReader::open(data_path(name)).expect("reference WAV");
    assert_eq!(reader.spec().sample_rate, SAMPLE_RATE);
    reader
        .samples::<f32>()
        .collect::<Result<_, _>>()
        .expect("samples")
}

/// The root-mean-square difference of `a` from `b` over `b`'s RMS, away
/// from `edge` samples at both ends.
fn relative_rms(a: &[f32], b: &[f32], edge: usize) -> f32 {
    let (a, b) = (&a[edge..a.len() - edge], &b[edge..b.len() - edge]);
    let diff: Vec<f32> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    rms(&diff) / rms(b)
}

#[test]
fn recorded_sound_resamples_as_soxr_does() {
    // Inputs recorded with espeak-ng and sox, references from soxr at its
    // very-high quality (.ci/frontends_reference.py, rechecked in CI).
    for (input, reference, tolerance) in [
        (
            "frontends/sweep-44100.wav",
            "frontends/sweep-soxr-16000.wav",
            2e-4,
        ),
        (
            "frontends/speech-22050.wav",
            "frontends/speech-soxr-16000.wav",
            0.02,
        ),
    ] {
        let ours = affcore::io::media::read_wav(&data_path(input)).expect("reads");
        let soxr = float_wav(reference);
        assert_eq!(ours.len(), soxr.len(), "{input}");
        let error = relative_rms(&ours, &soxr, 64);
        eprintln!("{input}: relative RMS difference from soxr {error}");
        assert!(
            error < tolerance,
            "{input}: relative RMS difference {error}"
        );
    }
    // The speech differs more because it has energy up to 11 kHz: the two
    // low-pass filters' transition bands below 8 kHz differ (this one's
    // Blackman window rolls off from about 6.5 kHz). Below that, the
    // spectrograms of the two resamplings agree.
    let ours =
        affcore::io::media::read_wav(&data_path("frontends/speech-22050.wav")).expect("reads");
    let soxr = float_wav("frontends/speech-soxr-16000.wav");
    let mel = MelSpectrogram::new();
    let (a, b) = (mel.chunks(&ours), mel.chunks(&soxr));
    // Mel bins whose upper edge lies below 6.5 kHz (HTK scale, 66 edges
    // from 0 to 8 kHz).
    let mel_of = |hz: f64| 2595.0 * (1.0 + hz / 700.0).log10();
    let below = ((MEL_BINS + 1) as f64 * mel_of(6_500.0) / mel_of(8_000.0)).floor() as usize - 2;
    assert_eq!(below, 58);
    let mut worst = 0.0f32;
    for (x, y) in a.iter().zip(&b) {
        for i in 0..(below + 1) * FRAMES {
            // Away from the 1e-6 floor, where the energy is the signal's.
            if y[i] > -6.0 {
                worst = worst.max((x[i] - y[i]).abs());
            }
        }
    }
    eprintln!("speech below 6.5 kHz: worst log-Mel difference from soxr's {worst}");
    // 0.05 in the log is 5 % of a bin's energy.
    assert!(
        worst < 0.05,
        "worst log-Mel difference below 6.5 kHz {worst}"
    );
}

/// The reference spectrogram rows of `.ci/frontends_reference.py`: per
/// chunk, 64 Mel bins of 65 log energies.
fn librosa_spectrogram() -> Vec<Vec<f32>> {
    let rows = crate::common::data("frontends/speech-spectrogram-librosa.csv");
    assert_eq!(rows.dim(), 2 + FRAMES);
    let mut chunks: Vec<Vec<f32>> = Vec::new();
    for row in rows.iter() {
        let chunk = row[0] as usize;
        if chunks.len() <= chunk {
            chunks.push(Vec::with_capacity(MEL_BINS * FRAMES));
        }
        chunks[chunk].extend(row[2..].iter().map(|&v| v as f32));
    }
    chunks
}

#[test]
fn the_spectrogram_of_recorded_speech_is_librosas() {
    let speech =
        affcore::io::media::read_wav(&data_path("frontends/speech-soxr-16000.wav")).expect("reads");
    let ours = MelSpectrogram::new().chunks(&speech);
    let theirs = librosa_spectrogram();
    assert_eq!(ours.len(), theirs.len());
    let (mut worst, mut worst_loud) = (0.0f32, 0.0f32);
    for (a, b) in ours.iter().zip(&theirs) {
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            worst = worst.max((x - y).abs());
            // Bins well above the 1e-6 floor, where single precision is
            // relative to the energy.
            if *y > -6.0 {
                worst_loud = worst_loud.max((x - y).abs());
            }
        }
    }
    eprintln!("spectrogram: worst {worst}, worst above the floor {worst_loud}");
    assert!(worst < 1e-3, "worst log-energy difference {worst}");
    assert!(
        worst_loud < 1e-4,
        "worst log-energy difference above the floor {worst_loud}"
    );
}

#[test]
fn a_wav_header_outside_audio_rates_is_refused() {
    let dir = crate::common::temp_dir("media-rate");
    for rate in [1u32, 3_999, 768_001] {
        let path = dir.join(format!("rate-{rate}.wav"));
        let spec = hound::WavSpec {
            channels: 1,
            sample_rate: rate,
            bits_per_sample: 16,
            sample_format: hound::SampleFormat::Int,
        };
        let mut w = hound::WavWriter::create(&path, spec).expect("writer");
        for i in 0..100 {
            w.write_sample(i as i16).expect("sample");
        }
        w.finalize().expect("finishes");
        let err = format!(
            "{:#}",
            affcore::io::media::read_wav(&path).expect_err("refused")
        );
        assert!(
            err.contains(&format!("rate-{rate}.wav"))
                && err.contains(&format!("field `sample_rate` = {rate} Hz")),
            "{err}"
        );
    }
}
