//! The best-matching-unit search: distance kernels over contiguous neuron
//! storage.
//!
//! A network stores neuron i's K+1 rows (weight, then contexts) back to back,
//! `rows * dim` values per neuron, so one search streams one flat buffer. The
//! squared-distance kernel keeps 32 independent accumulator lanes so that the
//! compiler turns it into SIMD code with enough independent add chains to hide
//! the adder's latency; the search is compiled twice, for the baseline target
//! and for AVX2, and picks one at run time. Rust never contracts `a * b + c`
//! into a fused multiply-add, so both compilations round identically: results
//! do not depend on the CPU's features.

use super::params::Distance;
use crate::real::Real;

const LANES: usize = 32;
const TAIL_LANES: usize = 8;

/// The BMU b and the second-best unit s of one search, with their distances.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Winners<F> {
    /// Index of the best-matching unit.
    pub b: u32,
    /// Index of the second-best unit.
    pub s: u32,
    /// Distance d_b of the BMU.
    pub d_b: F,
    /// Distance d_s of the second-best unit.
    pub d_s: F,
}

#[inline(always)]
fn sum_lanes<F: Real, const N: usize>(mut acc: [F; N]) -> F {
    // A fixed pairwise tree, so that the rounding is the same on every target.
    let mut width = N;
    while width > 1 {
        width /= 2;
        for l in 0..width {
            acc[l] = acc[l] + acc[l + width];
        }
    }
    acc[0]
}

/// ||a - b||^2 over two slices of equal length.
#[inline(always)]
pub fn squared_euclidean<F: Real>(a: &[F], b: &[F]) -> F {
    debug_assert_eq!(a.len(), b.len());
    let (wide_a, rest_a) = a.as_chunks::<LANES>();
    let (wide_b, rest_b) = b.as_chunks::<LANES>();
    let mut acc = [F::ZERO; LANES];
    for (x, y) in wide_a.iter().zip(wide_b) {
        for l in 0..LANES {
            let d = x[l] - y[l];
            acc[l] += d * d;
        }
    }
    let (mid_a, tail_a) = rest_a.as_chunks::<TAIL_LANES>();
    let (mid_b, tail_b) = rest_b.as_chunks::<TAIL_LANES>();
    let mut acc8 = [F::ZERO; TAIL_LANES];
    for (x, y) in mid_a.iter().zip(mid_b) {
        for l in 0..TAIL_LANES {
            let d = x[l] - y[l];
            acc8[l] += d * d;
        }
    }
    let mut tail = F::ZERO;
    for (x, y) in tail_a.iter().zip(tail_b) {
        let d = *x - *y;
        tail += d * d;
    }
    sum_lanes(acc) + sum_lanes(acc8) + tail
}

/// || sum_k alpha_k (w_k - g_k) ||^2 for one neuron's rows `w` and the global
/// context `g`, both `alphas.len()` rows of `dim` values.
#[inline(always)]
fn squared_weighted_sum<F: Real>(w: &[F], g: &[F], alphas: &[F], dim: usize) -> F {
    let mut total = F::ZERO;
    let mut start = 0;
    while start < dim {
        let width = LANES.min(dim - start);
        let mut acc = [F::ZERO; LANES];
        for (k, &alpha) in alphas.iter().enumerate() {
            let wk = &w[k * dim + start..k * dim + start + width];
            let gk = &g[k * dim + start..k * dim + start + width];
            for l in 0..width {
                acc[l] += alpha * (wk[l] - gk[l]);
            }
        }
        let mut sq = [F::ZERO; LANES];
        for l in 0..width {
            sq[l] = acc[l] * acc[l];
        }
        total += sum_lanes(sq);
        start += width;
    }
    total
}

/// The distance key that the search compares (monotone in the distance) and
/// the conversion from key to distance.
#[inline(always)]
fn key<F: Real>(w: &[F], g: &[F], alphas: &[F], dim: usize, distance: Distance) -> F {
    if alphas.len() == 1 {
        // K = 0: alpha_0 = 1 and every measure reduces to ||w - x|| or its square.
        return squared_euclidean(w, g);
    }
    match distance {
        Distance::WeightedSumNorm => squared_weighted_sum(w, g, alphas, dim),
        Distance::SquaredRows => alphas.iter().enumerate().fold(F::ZERO, |acc, (k, &alpha)| {
            let row = k * dim..(k + 1) * dim;
            acc + alpha * squared_euclidean(&w[row.clone()], &g[row])
        }),
        Distance::SumOfNorms => alphas.iter().enumerate().fold(F::ZERO, |acc, (k, &alpha)| {
            let row = k * dim..(k + 1) * dim;
            acc + alpha * squared_euclidean(&w[row.clone()], &g[row]).sqrt()
        }),
    }
}

#[inline(always)]
fn key_to_distance<F: Real>(key: F, contexts: usize, distance: Distance) -> F {
    match (contexts, distance) {
        (_, Distance::SquaredRows) => key,
        (0, _) | (_, Distance::WeightedSumNorm) => key.sqrt(),
        (_, Distance::SumOfNorms) => key,
    }
}

/// Scans `n` keys in index order; ties go to the lower index.
#[inline(always)]
fn scan<F: Real>(n: usize, mut key_of: impl FnMut(usize) -> F) -> (u32, u32, F, F) {
    let k0 = key_of(0);
    let k1 = key_of(1);
    let (mut b, mut s, mut kb, mut ks) = if k1 < k0 {
        (1, 0, k1, k0)
    } else {
        (0, 1, k0, k1)
    };
    for i in 2..n {
        let k = key_of(i);
        if k < kb {
            s = b;
            ks = kb;
            b = i;
            kb = k;
        } else if k < ks {
            s = i;
            ks = k;
        }
    }
    (b as u32, s as u32, kb, ks)
}

#[inline(always)]
fn winners_inline<F: Real>(
    weights: &[F],
    dim: usize,
    g: &[F],
    alphas: &[F],
    distance: Distance,
) -> Winners<F> {
    let stride = alphas.len() * dim;
    let n = weights.len() / stride;
    let (b, s, kb, ks) = scan(n, |i| {
        key(
            &weights[i * stride..(i + 1) * stride],
            g,
            alphas,
            dim,
            distance,
        )
    });
    let contexts = alphas.len() - 1;
    Winners {
        b,
        s,
        d_b: key_to_distance(kb, contexts, distance),
        d_s: key_to_distance(ks, contexts, distance),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn winners_avx2<F: Real>(
    weights: &[F],
    dim: usize,
    g: &[F],
    alphas: &[F],
    distance: Distance,
) -> Winners<F> {
    winners_inline(weights, dim, g, alphas, distance)
}

/// The BMU and second-best unit of `g` (K+1 rows of `dim`) among the neurons
/// of `weights` (each `alphas.len() * dim` values). Needs two neurons or more.
pub fn winners<F: Real>(
    weights: &[F],
    dim: usize,
    g: &[F],
    alphas: &[F],
    distance: Distance,
) -> Winners<F> {
    debug_assert!(weights.len() >= 2 * alphas.len() * dim);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the running CPU supports AVX2, checked on the line above.
        return unsafe { winners_avx2(weights, dim, g, alphas, distance) };
    }
    winners_inline(weights, dim, g, alphas, distance)
}

#[inline(always)]
fn nearest_weight_inline<F: Real>(weights: &[F], rows: usize, dim: usize, x: &[F]) -> (u32, F) {
    let stride = rows * dim;
    let n = weights.len() / stride;
    let mut best = (0u32, squared_euclidean(&weights[..dim], x));
    for i in 1..n {
        let k = squared_euclidean(&weights[i * stride..i * stride + dim], x);
        if k < best.1 {
            best = (i as u32, k);
        }
    }
    (best.0, best.1.sqrt())
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn nearest_weight_avx2<F: Real>(weights: &[F], rows: usize, dim: usize, x: &[F]) -> (u32, F) {
    nearest_weight_inline(weights, rows, dim, x)
}

/// The neuron whose weight (row 0) is nearest to `x`, and the Euclidean
/// distance to it. Needs one neuron or more.
pub fn nearest_weight<F: Real>(weights: &[F], rows: usize, dim: usize, x: &[F]) -> (u32, F) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the running CPU supports AVX2, checked on the line above.
        return unsafe { nearest_weight_avx2(weights, rows, dim, x) };
    }
    nearest_weight_inline(weights, rows, dim, x)
}
