//! Small generated data sets: Gaussian blobs for GWR experiments, and a
//! stable seed derivation so that each network of a scenario draws from its
//! own stream.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};

/// A per-item seed from a run seed and the item's name (FNV-1a of the name,
/// mixed with splitmix64): stable across runs, builds and thread counts.
pub fn derive_seed(seed: u64, name: &str) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in name.bytes() {
        hash ^= u64::from(byte);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    let mut z = seed ^ hash;
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

fn unit(rng: &mut ChaCha8Rng) -> f64 {
    // 53 random bits in [0, 1).
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// `points` samples of `dim` values around `centers` centres drawn uniformly
/// in [0.2, 0.8]^dim, with isotropic Gaussian spread (Box-Muller), visiting
/// the centres in turn. Row-major.
pub fn gaussian_blobs(
    centers: usize,
    points: usize,
    dim: usize,
    spread: f64,
    seed: u64,
) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let means: Vec<f64> = (0..centers.max(1) * dim)
        .map(|_| 0.2 + 0.6 * unit(&mut rng))
        .collect();
    let mut out = Vec::with_capacity(points * dim);
    for p in 0..points {
        let c = p % centers.max(1);
        for d in 0..dim {
            let (u1, u2) = (1.0 - unit(&mut rng), unit(&mut rng));
            let normal = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
            out.push(means[c * dim + d] + spread * normal);
        }
    }
    out
}
