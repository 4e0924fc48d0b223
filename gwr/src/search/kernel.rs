//! The best-matching-unit search: distance kernels over contiguous neuron
//! storage.
//!
//! A network stores neuron i's K+1 rows (weight, then contexts) back to back,
//! `rows * dim` values per neuron, so one search streams one flat buffer. The
//! squared-distance kernel keeps four independent 8-lane accumulators, so
//! that the compiler turns it into SIMD code with enough independent chains to
//! hide the latency, and accumulates with fused multiply-adds (one rounding per
//! element, half the floating-point instructions). The search is compiled
//! twice, for the baseline target and for AVX2 + FMA, and picks one at run
//! time. `mul_add` rounds the same whether the CPU fuses it in hardware or
//! the baseline build computes it in software, and the lane structure is the
//! same in both builds, so results do not depend on the CPU's features; only
//! the baseline build is slower. On a CPU with AVX-512F a plain search (one
//! row a neuron of two values, or of eight or more) runs the kernels of
//! `wide.rs`, which keep the same arithmetic in wider registers and give
//! the same bits.

use super::heads::{HEADS_MIN, HEADS_MIN_DIM, Heads};
use crate::params::Distance;
use crate::real::Real;

const LANES: usize = 32;
const TAIL_LANES: usize = 8;

/// The BMU b and the second-best unit s of one search, with their distances
/// (neurons 0 at distance 0 before a search fills them: the default).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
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

/// Defines a function written once and compiled twice, for the baseline
/// target and for AVX2 + FMA, the build chosen at run time. Both builds
/// inline the one body, and Rust never fuses a multiplication and an
/// addition, so they give the same bits; only the baseline build is slower.
macro_rules! baseline_and_avx2 {
    (
        $(#[$attr:meta])*
        $vis:vis fn $name:ident<F: Real>($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block
    ) => {
        $(#[$attr])*
        $vis fn $name<F: Real>($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn body<F: Real>($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,fma")]
            fn avx2<F: Real>($($arg: $ty),*) $(-> $ret)? {
                body($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            if has_avx2_fma() {
                // SAFETY: the running CPU supports AVX2 and FMA, checked on
                // the line above.
                return unsafe { avx2($($arg),*) };
            }
            body($($arg),*)
        }
    };
}

#[inline(always)]
fn sum_lanes<F: Real, const N: usize>(mut acc: [F; N]) -> F {
    // A fixed pairwise tree, so that the rounding is the same on every target.
    let mut width = N;
    while width > 1 {
        width /= 2;
        for l in 0..width {
            acc[l] += acc[l + width];
        }
    }
    acc[0]
}

/// One 8-lane step: acc += (x - y)^2, written so that each call becomes one
/// SIMD subtract, multiply and add.
#[inline(always)]
fn accumulate8<F: Real>(acc: &mut [F; TAIL_LANES], x: &[F; TAIL_LANES], y: &[F; TAIL_LANES]) {
    for l in 0..TAIL_LANES {
        let d = x[l] - y[l];
        acc[l] = d.mul_add(d, acc[l]);
    }
}

#[inline(always)]
fn reduce<F: Real>(acc: &[[F; TAIL_LANES]; GROUPS], tail: F) -> F {
    let mut total = [F::ZERO; TAIL_LANES];
    for group in acc {
        for l in 0..TAIL_LANES {
            total[l] += group[l];
        }
    }
    sum_lanes(total) + tail
}

const GROUPS: usize = LANES / TAIL_LANES;

/// ||a - b||^2 over two slices of equal length.
#[inline(always)]
pub fn squared_euclidean<F: Real>(a: &[F], b: &[F]) -> F {
    debug_assert_eq!(a.len(), b.len());
    if a.len() < TAIL_LANES {
        // Short vectors (the moods' and cores' 2-d rows): the tail alone,
        // the value the general path gives (its lane sums are all zero).
        let mut tail = F::ZERO;
        for (x, y) in a.iter().zip(b) {
            let d = *x - *y;
            tail = d.mul_add(d, tail);
        }
        return tail;
    }
    let (wide_a, rest_a) = a.as_chunks::<LANES>();
    let (wide_b, rest_b) = b.as_chunks::<LANES>();
    // Four independent 8-lane accumulators hide the adder's latency.
    let mut acc = [[F::ZERO; TAIL_LANES]; GROUPS];
    for (x, y) in wide_a.iter().zip(wide_b) {
        let (xs, _) = x.as_chunks::<TAIL_LANES>();
        let (ys, _) = y.as_chunks::<TAIL_LANES>();
        for j in 0..GROUPS {
            accumulate8(&mut acc[j], &xs[j], &ys[j]);
        }
    }
    let (mid_a, tail_a) = rest_a.as_chunks::<TAIL_LANES>();
    let (mid_b, tail_b) = rest_b.as_chunks::<TAIL_LANES>();
    for (j, (x, y)) in mid_a.iter().zip(mid_b).enumerate() {
        accumulate8(&mut acc[j % GROUPS], x, y);
    }
    let mut tail = F::ZERO;
    for (x, y) in tail_a.iter().zip(tail_b) {
        let d = *x - *y;
        tail = d.mul_add(d, tail);
    }
    reduce(&acc, tail)
}

/// ||a0 - b||^2 and ||a1 - b||^2 in one pass over `b`, each rounded exactly
/// as [`squared_euclidean`] rounds it. Two neurons at once load the query
/// once for both and keep two weight streams in flight.
#[inline(always)]
fn squared_euclidean_pair<F: Real>(a0: &[F], a1: &[F], b: &[F]) -> (F, F) {
    if b.len() < TAIL_LANES {
        return (squared_euclidean(a0, b), squared_euclidean(a1, b));
    }
    let (wide_0, rest_0) = a0.as_chunks::<LANES>();
    let (wide_1, rest_1) = a1.as_chunks::<LANES>();
    let (wide_b, rest_b) = b.as_chunks::<LANES>();
    let mut acc0 = [[F::ZERO; TAIL_LANES]; GROUPS];
    let mut acc1 = [[F::ZERO; TAIL_LANES]; GROUPS];
    for ((x0, x1), y) in wide_0.iter().zip(wide_1).zip(wide_b) {
        let (x0s, _) = x0.as_chunks::<TAIL_LANES>();
        let (x1s, _) = x1.as_chunks::<TAIL_LANES>();
        let (ys, _) = y.as_chunks::<TAIL_LANES>();
        for j in 0..GROUPS {
            accumulate8(&mut acc0[j], &x0s[j], &ys[j]);
            accumulate8(&mut acc1[j], &x1s[j], &ys[j]);
        }
    }
    let (mid_0, tail_0) = rest_0.as_chunks::<TAIL_LANES>();
    let (mid_1, tail_1) = rest_1.as_chunks::<TAIL_LANES>();
    let (mid_b, tail_b) = rest_b.as_chunks::<TAIL_LANES>();
    for (j, ((x0, x1), y)) in mid_0.iter().zip(mid_1).zip(mid_b).enumerate() {
        accumulate8(&mut acc0[j % GROUPS], x0, y);
        accumulate8(&mut acc1[j % GROUPS], x1, y);
    }
    let (mut tail0, mut tail1) = (F::ZERO, F::ZERO);
    for ((x0, x1), y) in tail_0.iter().zip(tail_1).zip(tail_b) {
        let (d0, d1) = (*x0 - *y, *x1 - *y);
        tail0 = d0.mul_add(d0, tail0);
        tail1 = d1.mul_add(d1, tail1);
    }
    (reduce(&acc0, tail0), reduce(&acc1, tail1))
}

/// || sum_k alpha_k (w_k - g_k) ||^2 for one neuron's rows `w` and the global
/// context `g`, both `alphas.len()` rows of `dim` values: 8-lane blocks of
/// dimensions, then the remaining dimensions one by one (2-d inputs, the
/// affective core's and mood's, take only that path).
#[inline(always)]
fn squared_weighted_sum<F: Real>(w: &[F], g: &[F], alphas: &[F], dim: usize) -> F {
    let blocks = dim / TAIL_LANES;
    let mut lanes = [F::ZERO; TAIL_LANES];
    for block in 0..blocks {
        let start = block * TAIL_LANES;
        let mut acc = [F::ZERO; TAIL_LANES];
        for (k, &alpha) in alphas.iter().enumerate() {
            let at = k * dim + start;
            let (wk, gk) = (&w[at..at + TAIL_LANES], &g[at..at + TAIL_LANES]);
            for l in 0..TAIL_LANES {
                acc[l] += alpha * (wk[l] - gk[l]);
            }
        }
        for l in 0..TAIL_LANES {
            lanes[l] = acc[l].mul_add(acc[l], lanes[l]);
        }
    }
    let mut tail = F::ZERO;
    for d in blocks * TAIL_LANES..dim {
        let mut acc = F::ZERO;
        for (k, &alpha) in alphas.iter().enumerate() {
            acc += alpha * (w[k * dim + d] - g[k * dim + d]);
        }
        tail = acc.mul_add(acc, tail);
    }
    sum_lanes(lanes) + tail
}

/// r = sum_k alpha_k rows_k for one neuron's (or the global context's)
/// `alphas.len()` rows of `dim` values, into `r`: the collapsed rows on
/// which the reference distance with contexts is a plain Euclidean distance,
/// || sum_k alpha_k (W_k - G_k) || = || r(W) - r(G) ||. The terms are added
/// in the order k = 0, 1, ..., K, multiply then add (no fused step), so the
/// value is the same on every CPU.
#[inline]
pub fn collapse<F: Real>(rows: &[F], alphas: &[F], dim: usize, r: &mut [F]) {
    debug_assert!(rows.len() >= alphas.len() * dim && r.len() == dim);
    if dim == 2 {
        // The moods' and cores' 2-d rows, unrolled (the same sums).
        let [acc] = collapse2([rows], alphas);
        r.copy_from_slice(&acc);
        return;
    }
    collapse_rows(rows, alphas, dim, r);
}

/// [`collapse`] of `N` neurons' 2-d rows at once: each neuron's sums in
/// [`collapse`]'s order (the same values), their chains interleaved (for
/// two or more, none waits on another).
#[inline]
pub fn collapse2<F: Real, const N: usize>(rows: [&[F]; N], alphas: &[F]) -> [[F; 2]; N] {
    let rows = rows.map(|r| &r[..alphas.len() * 2]);
    let mut acc = rows.map(|r| [alphas[0] * r[0], alphas[0] * r[1]]);
    for (k, &alpha) in alphas.iter().enumerate().skip(1) {
        for (acc, r) in acc.iter_mut().zip(&rows) {
            acc[0] += alpha * r[2 * k];
            acc[1] += alpha * r[2 * k + 1];
        }
    }
    acc
}

baseline_and_avx2! {
    /// [`collapse`]'s rows wider than 2, row after row.
    fn collapse_rows<F: Real>(rows: &[F], alphas: &[F], dim: usize, r: &mut [F]) {
        for (r, &w) in r.iter_mut().zip(&rows[..dim]) {
            *r = alphas[0] * w;
        }
        for (k, &alpha) in alphas.iter().enumerate().skip(1) {
            for (r, &w) in r.iter_mut().zip(&rows[k * dim..(k + 1) * dim]) {
                *r += alpha * w;
            }
        }
    }
}

baseline_and_avx2! {
    /// `out[i] = beta * a[i] + rest * b[i]` for every `i` (a Gamma-GWR's
    /// context rows): two multiplications and an addition, each rounded, in
    /// every build, so the same bits. Compiled for AVX2 as well.
    pub fn blend<F: Real>(out: &mut [F], a: &[F], b: &[F], beta: F, rest: F) {
        for ((o, &a), &b) in out.iter_mut().zip(a).zip(b) {
            *o = beta * a + rest * b;
        }
    }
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

/// The distance between a neuron (`alphas.len()` rows of `dim`) and the
/// global context `g`, the same value the search compares. For ranking all
/// neurons of a small network (the affective cores' k best units).
pub fn distance<F: Real>(w: &[F], g: &[F], alphas: &[F], dim: usize, distance: Distance) -> F {
    key_to_distance(key(w, g, alphas, dim, distance), alphas.len() - 1, distance)
}

/// The search loop. Heavy work stays out of closures: a closure that is not
/// inlined is compiled as a function of its own, without the caller's target
/// features (the small `offer` closure is always inlined).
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
    let k0 = key(&weights[..stride], g, alphas, dim, distance);
    let k1 = key(&weights[stride..2 * stride], g, alphas, dim, distance);
    let (mut b, mut s, mut kb, mut ks) = if k1 < k0 {
        (1, 0, k1, k0)
    } else {
        (0, 1, k0, k1)
    };
    // Ties go to the lower index: only a strictly smaller key displaces.
    let mut offer = |i: usize, k: F| {
        if k < ks {
            if k < kb {
                s = b;
                ks = kb;
                b = i;
                kb = k;
            } else {
                s = i;
                ks = k;
            }
        }
    };
    let mut i = 2;
    if alphas.len() == 1 {
        // K = 0: two neurons per pass (identical rounding, see the pair kernel).
        while i + 1 < n {
            let w0 = &weights[i * stride..(i + 1) * stride];
            let w1 = &weights[(i + 1) * stride..(i + 2) * stride];
            let (k0, k1) = squared_euclidean_pair(w0, w1, g);
            offer(i, k0);
            offer(i + 1, k1);
            i += 2;
        }
    }
    for (j, w) in weights.chunks_exact(stride).enumerate().skip(i) {
        offer(j, key(w, g, alphas, dim, distance));
    }
    let contexts = alphas.len() - 1;
    Winners {
        b: b as u32,
        s: s as u32,
        d_b: key_to_distance(kb, contexts, distance),
        d_s: key_to_distance(ks, contexts, distance),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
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
    if alphas.len() == 1
        && (dim >= TAIL_LANES || dim == 2)
        && super::wide::supported()
        && let Some(found) = plain_winners_avx512(weights, dim, &g[..dim])
    {
        return Winners {
            d_b: key_to_distance(found.d_b, 0, distance),
            d_s: key_to_distance(found.d_s, 0, distance),
            ..found
        };
    }
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: the running CPU supports AVX2 and FMA, checked on the line above.
        return unsafe { winners_avx2(weights, dim, g, alphas, distance) };
    }
    winners_baseline(weights, dim, g, alphas, distance)
}

/// Whether a network of `n` neurons whose searches compare one row of
/// `dim` values a neuron keeps [`Heads`] of its rows: where the pruned
/// search runs on this CPU (AVX-512F) and the network is large enough for it.
pub(crate) fn keeps_heads(n: usize, dim: usize) -> bool {
    #[cfg(target_arch = "x86_64")]
    if dim >= HEADS_MIN_DIM && n >= HEADS_MIN {
        return super::wide::supported();
    }
    let _ = (n, dim);
    false
}

/// [`winners`] for a network that keeps `heads` of `weights` (empty
/// `heads`: [`winners`] itself): the same winners and distances, bit for
/// bit; the pruned search reads its bounds from the heads.
pub(crate) fn winners_with_heads<F: Real>(
    weights: &[F],
    heads: &Heads,
    dim: usize,
    g: &[F],
    alphas: &[F],
    distance: Distance,
) -> Winners<F> {
    #[cfg(target_arch = "x86_64")]
    if !heads.is_empty() && alphas.len() == 1 && super::wide::supported() {
        let (h, m) = (heads.values(), heads.magnitudes());
        // SAFETY (both calls): the CPU supports what the AVX-512 path
        // needs, checked above.
        let found = if let (Some(w), Some(x)) = (view(weights), view(&g[..dim])) {
            Some(cast(unsafe {
                super::pruned::pruned_winners_f32(w, h, m, dim, x)
            }))
        } else if let (Some(w), Some(x)) = (view(weights), view(&g[..dim])) {
            Some(cast(unsafe {
                super::pruned::pruned_winners_f64(w, h, m, dim, x)
            }))
        } else {
            None
        };
        if let Some(found) = found {
            return Winners {
                d_b: key_to_distance(found.d_b, 0, distance),
                d_s: key_to_distance(found.d_s, 0, distance),
                ..found
            };
        }
    }
    winners(weights, dim, g, alphas, distance)
}

/// Winners of one precision as winners of another (between equal types:
/// exact).
fn cast<F: Real, G: Real>(w: Winners<G>) -> Winners<F> {
    Winners {
        b: w.b,
        s: w.s,
        d_b: F::from_f64(w.d_b.to_f64()),
        d_s: F::from_f64(w.d_s.to_f64()),
    }
}

/// The AVX-512 path of a plain search (one row a neuron of 2, or of 8 or
/// more, values) in `f32` or `f64`: the winners and their keys, the
/// portable kernel's bit for bit;
/// `None` for another scalar. The caller checks the CPU.
#[cfg(target_arch = "x86_64")]
fn plain_winners_avx512<F: Real>(weights: &[F], dim: usize, x: &[F]) -> Option<Winners<F>> {
    // SAFETY (both calls): the caller has checked the CPU.
    if let (Some(weights), Some(x)) = (view::<F, f32>(weights), view::<F, f32>(x)) {
        return Some(cast(unsafe {
            if dim == 2 {
                super::wide::plain_winners2_f32(weights, x)
            } else {
                super::wide::plain_winners_f32(weights, dim, x)
            }
        }));
    }
    if let (Some(weights), Some(x)) = (view::<F, f64>(weights), view::<F, f64>(x)) {
        return Some(cast(unsafe {
            if dim == 2 {
                super::wide::plain_winners2_f64(weights, x)
            } else {
                super::wide::plain_winners_f64(weights, dim, x)
            }
        }));
    }
    None
}

/// `values` as a slice of `G` when `F` is `G`; `None` otherwise.
#[cfg(target_arch = "x86_64")]
fn view<F: 'static, G: 'static>(values: &[F]) -> Option<&[G]> {
    (std::any::TypeId::of::<F>() == std::any::TypeId::of::<G>()).then(|| {
        // SAFETY: F and G are the same type (their TypeIds are equal).
        unsafe { std::slice::from_raw_parts(values.as_ptr().cast::<G>(), values.len()) }
    })
}

baseline_and_avx2! {
    /// `rows[i] += rate * (target[i] - rows[i])` for every `i`: a neuron moved
    /// towards its target. Compiled for AVX2 as well and chosen at run time;
    /// each value is a subtraction, a multiplication and an addition, each
    /// rounded, in every build (Rust does not fuse them), so the same bits.
    pub fn move_towards<F: Real>(rows: &mut [F], rate: F, target: &[F]) {
        for (w, &t) in rows.iter_mut().zip(target) {
            *w += rate * (t - *w);
        }
    }
}

baseline_and_avx2! {
    /// Whether every value of `x` is finite: every value looked at, without an
    /// early exit, so that it is a vector loop (compiled for AVX2 as well).
    pub fn all_finite<F: Real>(x: &[F]) -> bool {
        x.iter().fold(true, |all, v| all & v.is_finite())
    }
}

/// Whether the running CPU has AVX2 and FMA (detected once, then cached).
#[cfg(target_arch = "x86_64")]
#[inline]
fn has_avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// The search as compiled for the baseline target, whatever the CPU: the
/// reference that the dispatched search must match bit for bit.
pub fn winners_baseline<F: Real>(
    weights: &[F],
    dim: usize,
    g: &[F],
    alphas: &[F],
    distance: Distance,
) -> Winners<F> {
    winners_inline(weights, dim, g, alphas, distance)
}

baseline_and_avx2! {
    /// The neuron whose weight (row 0) is nearest to `x`, and the Euclidean
    /// distance to it. Needs one neuron or more.
    pub fn nearest_weight<F: Real>(weights: &[F], rows: usize, dim: usize, x: &[F]) -> (u32, F) {
        let stride = rows * dim;
        let mut best = (0u32, squared_euclidean(&weights[..dim], x));
        for (i, w) in weights.chunks_exact(stride).enumerate().skip(1) {
            let k = squared_euclidean(&w[..dim], x);
            if k < best.1 {
                best = (i as u32, k);
            }
        }
        (best.0, best.1.sqrt())
    }
}

baseline_and_avx2! {
    /// The squared Euclidean distance of `x` to every neuron's weight (row 0),
    /// as (distance, index) in neuron order, into `out` (the same values on
    /// every CPU, faster with AVX2 and FMA).
    pub fn weight_distances<F: Real>(
        weights: &[F],
        rows: usize,
        dim: usize,
        x: &[F],
        out: &mut Vec<(F, u32)>,
    ) {
        out.clear();
        for (i, w) in weights.chunks_exact(rows * dim).enumerate() {
            out.push((squared_euclidean(&w[..dim], x), i as u32));
        }
    }
}

baseline_and_avx2! {
    /// The Gamma distance of the global context `g` (K + 1 rows) to every
    /// neuron, as (index, distance) in neuron order, into `out` (the same
    /// values on every CPU, faster with AVX2 and FMA).
    pub fn gamma_distances<F: Real>(
        weights: &[F],
        dim: usize,
        g: &[F],
        alphas: &[F],
        measure: Distance,
        out: &mut Vec<(u32, F)>,
    ) {
        out.clear();
        for (i, w) in weights.chunks_exact(g.len()).enumerate() {
            out.push((i as u32, distance(w, g, alphas, dim, measure)));
        }
    }
}

#[inline(always)]
fn winners_among_inline<F: Real>(
    weights: &[F],
    dim: usize,
    g: &[F],
    alphas: &[F],
    distance: Distance,
    candidates: &[u32],
) -> Winners<F> {
    let stride = alphas.len() * dim;
    // (key, index) pairs compared lexicographically: the order the full
    // search's "only a strictly smaller key displaces" rule induces.
    let far = F::from_f64(f64::INFINITY);
    let mut best = (far, u32::MAX);
    let mut second = (far, u32::MAX);
    let less = |a: (F, u32), b: (F, u32)| a.0 < b.0 || (a.0 == b.0 && a.1 < b.1);
    for &i in candidates {
        let at = i as usize * stride;
        let k = (key(&weights[at..at + stride], g, alphas, dim, distance), i);
        if less(k, second) {
            if less(k, best) {
                second = best;
                best = k;
            } else {
                second = k;
            }
        }
    }
    let contexts = alphas.len() - 1;
    Winners {
        b: best.1,
        s: second.1,
        d_b: key_to_distance(best.0, contexts, distance),
        d_s: key_to_distance(second.0, contexts, distance),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn winners_among_avx2<F: Real>(
    weights: &[F],
    dim: usize,
    g: &[F],
    alphas: &[F],
    distance: Distance,
    candidates: &[u32],
) -> Winners<F> {
    winners_among_inline(weights, dim, g, alphas, distance, candidates)
}

/// The best and second-best of the distinct neurons `candidates` (two or
/// more), with exactly the keys, distances and tie rule of [`winners`]: over
/// a set that holds the full search's b and s, it returns the full search's
/// result bit for bit.
pub fn winners_among<F: Real>(
    weights: &[F],
    dim: usize,
    g: &[F],
    alphas: &[F],
    distance: Distance,
    candidates: &[u32],
) -> Winners<F> {
    debug_assert!(candidates.len() >= 2);
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: the running CPU supports AVX2 and FMA, checked on the line above.
        return unsafe { winners_among_avx2(weights, dim, g, alphas, distance, candidates) };
    }
    winners_among_inline(weights, dim, g, alphas, distance, candidates)
}
