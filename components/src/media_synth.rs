//! Synthetic audio-visual clips with arousal-valence labels, so that the
//! MCCNN's whole training path runs without a corpus.
//!
//! Each synthetic actor has its own face geometry, skin and background
//! tone, base pitch and voice noise. A clip has one arousal-valence label in
//! [-1, 1]^2 and is rendered as:
//!
//! - **face frames** (96 x 96 greyscale at 25 fps; the front end resizes
//!   them): an elliptic face whose mouth curves up with valence (a smile)
//!   and down against it, opens with arousal; whose eyes open wider with
//!   arousal; whose brows rise with arousal and tilt with valence; the head
//!   sways a little and every pixel carries noise;
//! - **voice-like audio** (22,050 Hz mono; the front end resamples it): a
//!   harmonic series whose pitch rises with arousal (+-35 % around the
//!   actor's), whose loudness and syllable rate (3 to 7 a second) rise with
//!   arousal, whose harmonics fall off more slowly with valence (a brighter
//!   voice), with vibrato and breath noise.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use crate::perception::{normal, unit};
use crate::synth::derive_seed;

/// Side of a generated face frame.
pub const FRAME_SIDE: usize = 96;
/// Frames per second.
pub const FPS: u32 = 25;
/// Audio rate of generated clips.
pub const AUDIO_RATE: u32 = 22_050;

/// One synthetic actor's face and voice.
#[derive(Clone, Debug, PartialEq)]
pub struct Actor {
    /// Face half-width and half-height, in frame fractions.
    pub face: (f64, f64),
    /// Eye spacing (fraction of the face width).
    pub eyes: f64,
    /// Mouth half-width (fraction of the face width).
    pub mouth: f64,
    /// Skin and background grey levels (0 to 255).
    pub skin: f64,
    /// Background grey level.
    pub background: f64,
    /// Base pitch in Hz.
    pub pitch: f64,
    /// Breath-noise level.
    pub breath: f64,
}

impl Actor {
    /// Actor `id` of the generator seeded with `seed`.
    pub fn new(seed: u64, id: u64) -> Actor {
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, &format!("actor-{id}")));
        Actor {
            face: (0.30 + 0.06 * unit(&mut rng), 0.38 + 0.06 * unit(&mut rng)),
            eyes: 0.36 + 0.12 * unit(&mut rng),
            mouth: 0.30 + 0.15 * unit(&mut rng),
            skin: 150.0 + 70.0 * unit(&mut rng),
            background: 20.0 + 60.0 * unit(&mut rng),
            pitch: 100.0 + 150.0 * unit(&mut rng),
            breath: 0.01 + 0.03 * unit(&mut rng),
        }
    }
}

fn clamp(v: f64) -> u8 {
    v.round().clamp(0.0, 255.0) as u8
}

/// Frame `t` (0-based) of a clip of `actor` showing (`arousal`, `valence`):
/// `FRAME_SIDE x FRAME_SIDE` grey pixels, row by row.
pub fn face_frame(
    actor: &Actor,
    arousal: f64,
    valence: f64,
    t: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<u8> {
    let n = FRAME_SIDE as f64;
    let time = t as f64 / f64::from(FPS);
    // A slow sway of the head.
    let (cx, cy) = (
        0.5 + 0.02 * (1.3 * time).sin(),
        0.5 + 0.015 * (0.9 * time + 1.0).sin(),
    );
    let (fw, fh) = actor.face;
    let eye_open = 0.025 + 0.035 * (arousal + 1.0) / 2.0;
    let brow_lift = 0.04 + 0.04 * (arousal + 1.0) / 2.0;
    let brow_tilt = 0.03 * valence;
    let mouth_curve = 0.07 * valence;
    let mouth_open = 0.005 + 0.04 * (arousal + 1.0) / 2.0;
    let mut out = Vec::with_capacity(FRAME_SIDE * FRAME_SIDE);
    for py in 0..FRAME_SIDE {
        for px in 0..FRAME_SIDE {
            let x = (px as f64 + 0.5) / n - cx;
            let y = (py as f64 + 0.5) / n - cy;
            let mut v = actor.background;
            if (x / fw).powi(2) + (y / fh).powi(2) <= 1.0 {
                v = actor.skin;
                let ex = actor.eyes * fw;
                let ey = -0.12;
                for side in [-1.0, 1.0] {
                    let dx = x - side * ex;
                    // Eyes: dark ellipses that open with arousal.
                    if (dx / 0.06).powi(2) + ((y - ey) / eye_open).powi(2) <= 1.0 {
                        v = 30.0;
                    }
                    // Brows: a short dark bar above each eye, raised with
                    // arousal and tilted with valence (inner end up for
                    // positive valence).
                    let brow_y = ey - eye_open - brow_lift + side * brow_tilt * dx / 0.07;
                    if dx.abs() < 0.07 && (y - brow_y).abs() < 0.012 {
                        v = 40.0;
                    }
                }
                // Mouth: a parabola y = my + curve (1 - (x/w)^2) (image y
                // grows downwards, so a positive curve is a smile), as thick
                // as the mouth is open.
                let mw = actor.mouth * fw;
                if x.abs() < mw {
                    let my = 0.17 + mouth_curve * (1.0 - (x / mw).powi(2));
                    if (y - my).abs() < 0.008 + mouth_open {
                        v = 60.0;
                    }
                }
            }
            out.push(clamp(v + 6.0 * normal(rng)));
        }
    }
    out
}

/// `seconds` of voice-like audio of `actor` expressing (`arousal`,
/// `valence`) at `AUDIO_RATE`.
pub fn voice(
    actor: &Actor,
    arousal: f64,
    valence: f64,
    seconds: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<f32> {
    let rate = f64::from(AUDIO_RATE);
    let n = (seconds * rate) as usize;
    let f0 = actor.pitch * (1.0 + 0.35 * arousal);
    let loudness = 0.08 + 0.22 * (arousal + 1.0) / 2.0;
    let syllables = 3.0 + 2.0 * (arousal + 1.0);
    // Harmonic k has amplitude k^-tilt: brighter (slower decay) with valence.
    let tilt = 1.6 - 0.6 * valence;
    let harmonics: Vec<f64> = (1..=12).map(|k| f64::from(k).powf(-tilt)).collect();
    let norm: f64 = harmonics.iter().sum();
    let vibrato = 5.0 + 1.5 * unit(rng);
    let phase0 = std::f64::consts::TAU * unit(rng);
    let mut phase = 0.0f64;
    (0..n)
        .map(|i| {
            let t = i as f64 / rate;
            let f = f0 * (1.0 + 0.01 * (std::f64::consts::TAU * vibrato * t).sin());
            phase += std::f64::consts::TAU * f / rate;
            // Syllables: a raised-cosine envelope with short gaps.
            let s = (syllables * t + phase0 / std::f64::consts::TAU).fract();
            let envelope = if s < 0.8 {
                (std::f64::consts::PI * s / 0.8).sin().powi(2)
            } else {
                0.0
            };
            let tone: f64 = harmonics
                .iter()
                .enumerate()
                .map(|(k, a)| a * ((k + 1) as f64 * phase).sin())
                .sum::<f64>()
                / norm;
            (loudness * envelope * tone + actor.breath * normal(rng)) as f32
        })
        .collect()
}

/// One generated clip's label.
#[derive(Clone, Debug, PartialEq)]
pub struct ClipLabel {
    /// Clip index.
    pub clip: usize,
    /// Actor index.
    pub actor: u64,
    /// Arousal in [-1, 1].
    pub arousal: f64,
    /// Valence in [-1, 1].
    pub valence: f64,
}

/// The labels of `clips` clips by `actors` actors (in turn), drawn
/// uniformly from [-1, 1]^2 with the generator's seed.
pub fn clip_labels(seed: u64, clips: usize, actors: u64) -> Vec<ClipLabel> {
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, "clip-labels"));
    (0..clips)
        .map(|clip| ClipLabel {
            clip,
            actor: clip as u64 % actors.max(1),
            arousal: 2.0 * unit(&mut rng) - 1.0,
            valence: 2.0 * unit(&mut rng) - 1.0,
        })
        .collect()
}

/// The random stream of clip `clip`'s rendering (its own, so clips can be
/// rendered in any order or in parallel).
pub fn clip_rng(seed: u64, clip: usize) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(derive_seed(seed, &format!("clip-{clip}")))
}

/// A RAVDESS emotion category (the third field of its file names).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Emotion {
    /// 01.
    Neutral,
    /// 02.
    Calm,
    /// 03.
    Happy,
    /// 04.
    Sad,
    /// 05.
    Angry,
    /// 06.
    Fearful,
    /// 07.
    Disgust,
    /// 08.
    Surprised,
}

impl Emotion {
    /// The category of a RAVDESS emotion code (1 to 8).
    pub fn from_code(code: u32) -> Option<Emotion> {
        Some(match code {
            1 => Emotion::Neutral,
            2 => Emotion::Calm,
            3 => Emotion::Happy,
            4 => Emotion::Sad,
            5 => Emotion::Angry,
            6 => Emotion::Fearful,
            7 => Emotion::Disgust,
            8 => Emotion::Surprised,
            _ => return None,
        })
    }

    /// (arousal, valence) in [-1, 1] at normal intensity: this project's
    /// placement of the category on Russell's circumplex (happy and
    /// surprised aroused and pleasant, calm calm and pleasant, sad calm
    /// and unpleasant, angry, fearful and disgust aroused and unpleasant,
    /// neutral slightly below the middle of the arousal axis). Strong
    /// intensity (code 02) moves arousal a quarter further from neutral's
    /// and valence a tenth further from 0 (see [`ravdess_label`]).
    pub fn arousal_valence(self) -> (f64, f64) {
        match self {
            Emotion::Neutral => (-0.35, 0.0),
            Emotion::Calm => (-0.65, 0.45),
            Emotion::Happy => (0.45, 0.8),
            Emotion::Sad => (-0.3, -0.7),
            Emotion::Angry => (0.65, -0.6),
            Emotion::Fearful => (0.6, -0.65),
            Emotion::Disgust => (0.3, -0.6),
            Emotion::Surprised => (0.7, 0.3),
        }
    }
}

/// The label of a RAVDESS clip from its emotion and intensity codes
/// (intensity 1 normal, 2 strong; neutral has only normal).
pub fn ravdess_label(emotion: u32, intensity: u32) -> Option<(Emotion, f64, f64)> {
    let e = Emotion::from_code(emotion)?;
    let (a, v) = e.arousal_valence();
    match intensity {
        1 => Some((e, a, v)),
        2 if e != Emotion::Neutral => {
            let (na, _) = Emotion::Neutral.arousal_valence();
            Some((
                e,
                (a + 0.25 * (a - na)).clamp(-1.0, 1.0),
                (1.1 * v).clamp(-1.0, 1.0),
            ))
        }
        _ => None,
    }
}
