//! Generated data sets for experiments, examples and tests (as
//! scikit-learn's `make_blobs`), seeded and the same on every machine.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};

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
