//! Generated clips: ground-truth arousal-valence trajectories over 500 ms
//! chunks, the stand-in for the paper's videos (KT Emotion, OMG-Emotion).
//!
//! A clip is one person expressing one affective context: the trajectory
//! starts near neutral, rises over the first 30 % of the chunks to the
//! context's target (onset), holds it with small fluctuations (apex, an AR(1)
//! jitter with standard deviation 0.05), and relaxes by a third over the last
//! 20 % (offset). Values are clipped to [-1, 1]. Targets are drawn from an
//! arousal band: `high` (arousal in [0.4, 1]) for the excitatory conditioning
//! clips, `low` (arousal in [-1, -0.2]) for the inhibitory ones, `any`
//! ([-1, 1]^2) for general contexts; valence is free in [-1, 1] in every band.
//!
//! A set of clips covers its band evenly: arousal and valence targets are
//! each stratified (one target in each of `count` equal slices of the
//! range, at a random place within it, the slices matched at random), so
//! that a few clips cannot lean by chance towards positive or negative
//! valence, or towards one end of the band. A conditioning set then differs
//! from another only in its arousal band.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use serde::Deserialize;

use crate::perception::{normal, unit};
use crate::synth::derive_seed;

/// Where a clip's affective target lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ArousalBand {
    /// Arousal in [0.4, 1].
    High,
    /// Arousal in [-1, -0.2].
    Low,
    /// Anywhere in [-1, 1]^2.
    Any,
}

impl ArousalBand {
    /// Whether an arousal lies in the band (for picking recorded clips by
    /// their label).
    pub fn contains(self, arousal: f64) -> bool {
        match self {
            ArousalBand::High => arousal >= 0.4,
            ArousalBand::Low => arousal <= -0.2,
            ArousalBand::Any => (-1.0..=1.0).contains(&arousal),
        }
    }
}

/// One clip: who expresses it and the true (arousal, valence) per chunk.
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    /// The person (an id for [`crate::perception::Person::sample`]).
    pub person: u64,
    /// The context's target (arousal, valence).
    pub target: [f64; 2],
    /// The true (arousal, valence) of each 500 ms chunk.
    pub chunks: Vec<[f64; 2]>,
}

/// 0..n in a random order (Fisher-Yates).
fn permutation(n: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        order.swap(i, j);
    }
    order
}

fn envelope(t: usize, chunks: usize) -> f64 {
    let x = (t as f64 + 0.5) / chunks as f64;
    if x < 0.3 {
        let s = x / 0.3;
        s * s * (3.0 - 2.0 * s)
    } else if x > 0.8 {
        1.0 - (x - 0.8) / 0.2 / 3.0
    } else {
        1.0
    }
}

/// `count` clips of `chunks` chunks from the band, by people `first_person`,
/// `first_person + 1`, ..., drawn from the stream of `seed`.
pub fn generate_clips(
    count: usize,
    band: ArousalBand,
    chunks: usize,
    first_person: u64,
    seed: u64,
) -> Vec<Clip> {
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, "clips"));
    let (low, width) = match band {
        ArousalBand::High => (0.4, 0.6),
        ArousalBand::Low => (-1.0, 0.8),
        ArousalBand::Any => (-1.0, 2.0),
    };
    let arousal_slices = permutation(count, &mut rng);
    let valence_slices = permutation(count, &mut rng);
    (0..count)
        .map(|i| {
            let slot =
                |slice: usize, rng: &mut ChaCha8Rng| (slice as f64 + unit(rng)) / count as f64;
            let arousal = low + width * slot(arousal_slices[i], &mut rng);
            let target = [arousal, -1.0 + 2.0 * slot(valence_slices[i], &mut rng)];
            let mut jitter = [0.0, 0.0];
            let trajectory = (0..chunks)
                .map(|t| {
                    let e = envelope(t, chunks);
                    let mut av = [0.0; 2];
                    for d in 0..2 {
                        jitter[d] = 0.7 * jitter[d] + 0.05 * 0.714 * normal(&mut rng);
                        av[d] = (e * target[d] + jitter[d]).clamp(-1.0, 1.0);
                    }
                    av
                })
                .collect();
            Clip {
                person: first_person + i as u64,
                target,
                chunks: trajectory,
            }
        })
        .collect()
}
