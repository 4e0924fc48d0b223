//! The sequential search's AVX-512 path: the squared Euclidean keys of a
//! plain search (one row a neuron: a GWR, or a Gamma-GWR's collapsed rows)
//! with the arithmetic of [`super::kernel`]'s portable kernel, bit for bit.
//!
//! The portable kernel sums a neuron's squared differences in 32 lanes
//! (four groups of eight, one fused multiply-add an element), adds the
//! groups lane by lane in group order, reduces the eight lanes by a fixed
//! pairwise tree and adds the tail of fewer than eight values, summed one by
//! one. Here the 32 lanes are two 16-lane registers in `f32` (groups 0 and
//! 1, then 2 and 3) and four 8-lane registers in `f64`, so every lane sees
//! the same operations in the same order; the last blocks of eight values
//! are masked loads (the lanes they leave out add zero), and the reduction
//! follows the same tree. Four neurons are searched at once, sharing each
//! load of the query. Two-dimensional rows (the moods', the cores') take a
//! kernel of their own that computes sixteen neurons' keys (eight in
//! `f64`) side by side, each the portable kernel's two fused
//! multiply-adds.

use std::arch::x86_64::*;
use std::cell::Cell;

use super::kernel::Winners;
use crate::real::Real;

/// Neurons whose keys are computed together.
const GROUP: usize = 4;

/// Where a vector of `dim` values splits: `wide` blocks of 32, then up to
/// three blocks of eight, then a tail of fewer than eight.
#[derive(Clone, Copy)]
pub(super) struct Shape {
    dim: usize,
    wide: usize,
    mid: usize,
    tail_at: usize,
}

impl Shape {
    pub(super) fn new(dim: usize) -> Shape {
        let wide = dim / 32;
        let mid = (dim % 32) / 8;
        Shape {
            dim,
            wide,
            mid,
            tail_at: wide * 32 + mid * 8,
        }
    }

    /// The masks of the blocks of eight after the wide blocks, as 16-lane
    /// `f32` loads: the first register takes blocks 0 and 1, the second
    /// block 2.
    fn masks16(&self) -> (u16, u16) {
        match self.mid {
            0 => (0, 0),
            1 => (0x00ff, 0),
            2 => (0xffff, 0),
            _ => (0xffff, 0x00ff),
        }
    }
}

/// Whether the running CPU has what the AVX-512 path needs (detected once,
/// then cached by the standard library).
#[inline]
pub fn supported() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
        && std::arch::is_x86_feature_detected!("popcnt")
}

/// The best two of a search, offered keys in neuron order: only a strictly
/// smaller key displaces, so ties go to the lower index.
pub(super) struct Best<F> {
    b: u32,
    s: u32,
    kb: F,
    ks: F,
}

impl<F: PartialOrd + Copy> Best<F> {
    #[inline(always)]
    pub(super) fn new(k0: F, k1: F) -> Best<F> {
        if k1 < k0 {
            Best {
                b: 1,
                s: 0,
                kb: k1,
                ks: k0,
            }
        } else {
            Best {
                b: 0,
                s: 1,
                kb: k0,
                ks: k1,
            }
        }
    }

    /// The winners, with their keys as `d_b` and `d_s`.
    #[inline(always)]
    pub(super) fn winners(&self) -> Winners<F> {
        Winners {
            b: self.b,
            s: self.s,
            d_b: self.kb,
            d_s: self.ks,
        }
    }

    #[inline(always)]
    pub(super) fn offer(&mut self, i: usize, k: F) {
        if k < self.ks {
            if k < self.kb {
                self.s = self.b;
                self.ks = self.kb;
                self.b = i as u32;
                self.kb = k;
            } else {
                self.s = i as u32;
                self.ks = k;
            }
        }
    }
}

/// Adds the tail (values `shape.tail_at..dim`) one by one from zero, as
/// the portable kernel does.
#[inline(always)]
fn tail_sum<F: Real>(w: &[F], x: &[F], shape: &Shape) -> F {
    let mut tail = F::ZERO;
    for (a, b) in w[shape.tail_at..].iter().zip(&x[shape.tail_at..]) {
        let d = *a - *b;
        tail = d.mul_add(d, tail);
    }
    tail
}

/// Lanes 0..8 of `v`.
#[target_feature(enable = "avx512f,avx2,fma")]
#[inline]
pub(super) fn lower_f32(v: __m512) -> __m256 {
    _mm512_castps512_ps256(v)
}

/// Lanes 8..16 of `v`.
#[target_feature(enable = "avx512f,avx2,fma")]
#[inline]
pub(super) fn upper_f32(v: __m512) -> __m256 {
    _mm256_castpd_ps(_mm512_extractf64x4_pd::<1>(_mm512_castps_pd(v)))
}

/// The keys of neurons `i..i + N` (`f32`, rows of `shape.dim`).
///
/// # Safety
/// The running CPU must support AVX-512F; `(i + N) * dim <= weights.len()`
/// and `x.len() == dim`.
#[target_feature(enable = "avx512f,avx2,fma")]
#[inline]
pub(super) unsafe fn keys_f32<const N: usize>(
    weights: &[f32],
    i: usize,
    x: &[f32],
    shape: &Shape,
) -> [f32; N] {
    let dim = shape.dim;
    let base = weights[i * dim..(i + N) * dim].as_ptr();
    let xp = x.as_ptr();
    let mut lo = [_mm512_setzero_ps(); N];
    let mut hi = [_mm512_setzero_ps(); N];
    // SAFETY (every load below): block c reads values 32c..32c + 32 <= dim
    // of the query and of each of the N rows at base + j * dim; masked
    // loads read only their mask's lanes, all below tail_at <= dim.
    unsafe {
        for c in 0..shape.wide {
            let xl = _mm512_loadu_ps(xp.add(32 * c));
            let xh = _mm512_loadu_ps(xp.add(32 * c + 16));
            for j in 0..N {
                let p = base.add(j * dim + 32 * c);
                let dl = _mm512_sub_ps(_mm512_loadu_ps(p), xl);
                lo[j] = _mm512_fmadd_ps(dl, dl, lo[j]);
                let dh = _mm512_sub_ps(_mm512_loadu_ps(p.add(16)), xh);
                hi[j] = _mm512_fmadd_ps(dh, dh, hi[j]);
            }
        }
        let at = 32 * shape.wide;
        let (mask_lo, mask_hi) = shape.masks16();
        if mask_lo != 0 {
            let xl = _mm512_maskz_loadu_ps(mask_lo, xp.add(at));
            for (j, acc) in lo.iter_mut().enumerate() {
                let dl = _mm512_sub_ps(_mm512_maskz_loadu_ps(mask_lo, base.add(j * dim + at)), xl);
                *acc = _mm512_fmadd_ps(dl, dl, *acc);
            }
        }
        if mask_hi != 0 {
            let xh = _mm512_maskz_loadu_ps(mask_hi, xp.add(at + 16));
            for (j, acc) in hi.iter_mut().enumerate() {
                let p = base.add(j * dim + at + 16);
                let dh = _mm512_sub_ps(_mm512_maskz_loadu_ps(mask_hi, p), xh);
                *acc = _mm512_fmadd_ps(dh, dh, *acc);
            }
        }
    }
    let mut keys = [0.0f32; N];
    for j in 0..N {
        let row = &weights[(i + j) * dim..(i + j + 1) * dim];
        keys[j] = reduce_f32(lo[j], hi[j]) + tail_sum(row, x, shape);
    }
    keys
}

/// The 32 lanes `lo` (groups 0 and 1) and `hi` (groups 2 and 3) summed as
/// the portable kernel sums them: the groups added lane by lane in order,
/// then the eight lanes by the pairwise tree (4, 2, 1).
#[target_feature(enable = "avx512f,avx2,fma")]
#[inline]
fn reduce_f32(lo: __m512, hi: __m512) -> f32 {
    let total = _mm256_add_ps(
        _mm256_add_ps(_mm256_add_ps(lower_f32(lo), upper_f32(lo)), lower_f32(hi)),
        upper_f32(hi),
    );
    let t4 = _mm_add_ps(
        _mm256_castps256_ps128(total),
        _mm256_extractf128_ps::<1>(total),
    );
    let t2 = _mm_add_ps(t4, _mm_movehl_ps(t4, t4));
    _mm_cvtss_f32(_mm_add_ss(t2, _mm_movehdup_ps(t2)))
}

/// The lower bounds of the keys of neurons `i..i + N` (`f32`): their 32
/// lanes after the first block of 32 values, summed as [`reduce_f32`]
/// sums the lanes of a whole row. Every later step only adds a square to
/// a lane (or zero, a masked lane), rounding to nearest is monotone, and
/// the tail adds a sum of squares, so a neuron's key is never below its
/// bound.
///
/// # Safety
/// The running CPU must support AVX-512F; `(i + N) * dim <= weights.len()`,
/// `x.len() == dim` and `dim >= 32`.
#[target_feature(enable = "avx512f,avx2,fma")]
#[inline]
unsafe fn bounds_f32<const N: usize>(weights: &[f32], i: usize, x: &[f32], dim: usize) -> [f32; N] {
    let base = weights[i * dim..(i + N) * dim].as_ptr();
    let mut bounds = [0.0f32; N];
    // SAFETY: values 0..32 <= dim of the query and of each of the N rows.
    unsafe {
        let xl = _mm512_loadu_ps(x.as_ptr());
        let xh = _mm512_loadu_ps(x.as_ptr().add(16));
        for (j, bound) in bounds.iter_mut().enumerate() {
            let p = base.add(j * dim);
            let dl = _mm512_sub_ps(_mm512_loadu_ps(p), xl);
            let dh = _mm512_sub_ps(_mm512_loadu_ps(p.add(16)), xh);
            let zero = _mm512_setzero_ps();
            *bound = reduce_f32(_mm512_fmadd_ps(dl, dl, zero), _mm512_fmadd_ps(dh, dh, zero));
        }
    }
    bounds
}

/// The keys of neurons `i..i + N` (`f64`, rows of `shape.dim`).
///
/// # Safety
/// As [`keys_f32`].
#[target_feature(enable = "avx512f,avx2,fma")]
#[inline]
pub(super) unsafe fn keys_f64<const N: usize>(
    weights: &[f64],
    i: usize,
    x: &[f64],
    shape: &Shape,
) -> [f64; N] {
    let dim = shape.dim;
    let base = weights[i * dim..(i + N) * dim].as_ptr();
    let xp = x.as_ptr();
    let mut acc = [[_mm512_setzero_pd(); 4]; N];
    // SAFETY (every load below): block c reads values 32c..32c + 32 <= dim,
    // block m of eight values at 32 * wide + 8m < tail_at <= dim, of the
    // query and of each of the N rows at base + j * dim.
    unsafe {
        for c in 0..shape.wide {
            let mut xs = [_mm512_setzero_pd(); 4];
            for (q, v) in xs.iter_mut().enumerate() {
                *v = _mm512_loadu_pd(xp.add(32 * c + 8 * q));
            }
            for (j, a) in acc.iter_mut().enumerate() {
                let p = base.add(j * dim + 32 * c);
                for q in 0..4 {
                    let d = _mm512_sub_pd(_mm512_loadu_pd(p.add(8 * q)), xs[q]);
                    a[q] = _mm512_fmadd_pd(d, d, a[q]);
                }
            }
        }
        let at = 32 * shape.wide;
        for m in 0..shape.mid {
            let xm = _mm512_loadu_pd(xp.add(at + 8 * m));
            for (j, a) in acc.iter_mut().enumerate() {
                let d = _mm512_sub_pd(_mm512_loadu_pd(base.add(j * dim + at + 8 * m)), xm);
                a[m] = _mm512_fmadd_pd(d, d, a[m]);
            }
        }
    }
    let mut keys = [0.0f64; N];
    for (j, a) in acc.iter().enumerate() {
        let row = &weights[(i + j) * dim..(i + j + 1) * dim];
        keys[j] = reduce_f64(a) + tail_sum(row, x, shape);
    }
    keys
}

/// The 32 lanes `acc` (groups 0 to 3) summed as the portable kernel sums
/// them (see [`reduce_f32`]).
#[target_feature(enable = "avx512f,avx2,fma")]
#[inline]
fn reduce_f64(acc: &[__m512d; 4]) -> f64 {
    let total = _mm512_add_pd(_mm512_add_pd(_mm512_add_pd(acc[0], acc[1]), acc[2]), acc[3]);
    let t4 = _mm256_add_pd(
        _mm512_castpd512_pd256(total),
        _mm512_extractf64x4_pd::<1>(total),
    );
    let t2 = _mm_add_pd(_mm256_castpd256_pd128(t4), _mm256_extractf128_pd::<1>(t4));
    _mm_cvtsd_f64(_mm_add_sd(t2, _mm_unpackhi_pd(t2, t2)))
}

/// [`bounds_f32`] in `f64`.
///
/// # Safety
/// As [`bounds_f32`].
#[target_feature(enable = "avx512f,avx2,fma")]
#[inline]
unsafe fn bounds_f64<const N: usize>(weights: &[f64], i: usize, x: &[f64], dim: usize) -> [f64; N] {
    let base = weights[i * dim..(i + N) * dim].as_ptr();
    let mut bounds = [0.0f64; N];
    // SAFETY: values 0..32 <= dim of the query and of each of the N rows.
    unsafe {
        let mut xs = [_mm512_setzero_pd(); 4];
        for (q, v) in xs.iter_mut().enumerate() {
            *v = _mm512_loadu_pd(x.as_ptr().add(8 * q));
        }
        for (j, bound) in bounds.iter_mut().enumerate() {
            let p = base.add(j * dim);
            let mut acc = [_mm512_setzero_pd(); 4];
            for (q, a) in acc.iter_mut().enumerate() {
                let d = _mm512_sub_pd(_mm512_loadu_pd(p.add(8 * q)), xs[q]);
                *a = _mm512_fmadd_pd(d, d, _mm512_setzero_pd());
            }
            *bound = reduce_f64(&acc);
        }
    }
    bounds
}

/// Networks below this size are searched in one pass: the bounds' pass
/// would cost more than it saves.
pub(super) const PRUNE_MIN: usize = 32;

/// The second pass computes the kept neurons' keys one by one only when at
/// most one neuron in this many is kept; otherwise it searches them all in
/// groups (the same winners either way).
pub(super) const PRUNED_AT_MOST: usize = 8;

thread_local! {
    /// Each thread's buffer for the bounds of a pruned search, kept between
    /// searches.
    pub(super) static BOUNDS_F32: Cell<Vec<f32>> = const { Cell::new(Vec::new()) };
    pub(super) static BOUNDS_F64: Cell<Vec<f64>> = const { Cell::new(Vec::new()) };
    /// How many more large searches of this thread skip the bounds' pass
    /// after it last kept too many neurons (it then costs about half a
    /// one-pass search for nothing).
    pub(super) static SKIP_BOUNDS: Cell<u32> = const { Cell::new(0) };
}

/// Large searches that skip the bounds' pass after it kept too many
/// neurons, before it is tried again.
pub(super) const SKIP_AFTER_MISS: u32 = 15;

/// The neurons of the two smallest of `bounds` (bound, neuron), the
/// earlier offer first among equal bounds; neurons 0 and 1 stand in where
/// fewer than two bounds lie below `infinity`.
pub(super) fn two_smallest<F: PartialOrd + Copy>(
    bounds: impl Iterator<Item = (F, usize)>,
    infinity: F,
) -> [usize; 2] {
    let (mut first, mut second) = ((infinity, 0), (infinity, 1));
    for (v, j) in bounds {
        if v < second.0 {
            if v < first.0 {
                second = first;
                first = (v, j);
            } else {
                second = (v, j);
            }
        }
    }
    [first.1, second.1]
}

/// The second-smallest key of the distinct neurons of `keys` (neuron,
/// key) whose keys are numbers; a neuron listed twice has the same key
/// both times. Needs two such neurons.
pub(super) fn second_smallest<F: PartialOrd + Copy>(keys: [(usize, F); 4]) -> F {
    let mut first: Option<F> = None;
    let mut second: Option<F> = None;
    for (at, &(neuron, k)) in keys.iter().enumerate() {
        let is_number = k.partial_cmp(&k).is_some();
        if !is_number || keys[..at].iter().any(|&(seen, _)| seen == neuron) {
            continue;
        }
        match first {
            Some(f) if k < f => {
                second = Some(f);
                first = Some(k);
            }
            Some(_) => {
                if second.is_none_or(|s| k < s) {
                    second = Some(k);
                }
            }
            None => first = Some(k),
        }
    }
    second.expect("neurons 0 and 1 have numbers as keys")
}

macro_rules! plain_winners {
    ($name:ident, $one_pass:ident, $t:ty, $keys:ident, $bounds:ident, $buffer:ident) => {
        /// The BMU and second-best unit of `x` among the rows of `weights`
        /// (`dim >= 8` values each, two rows or more), with the keys and
        /// tie rule of the portable kernel, bit for bit. `d_b` and `d_s`
        /// hold the keys (squared distances): the caller converts them.
        ///
        /// A network of [`PRUNE_MIN`] neurons or more with rows of 64
        /// values or more is searched in two passes. The first reads each
        /// row's first 32 values: a lower bound of its key. The second
        /// computes the whole key, and offers it in neuron order, only
        /// where the bound does not exceed T, the second-smallest key of
        /// neurons 0 and 1 and of the two with the smallest bounds. A
        /// neuron it passes over has a key above T, so two others have
        /// smaller keys: it is neither winner, and the winners are the
        /// one-pass search's (whose offers of neurons 0 and 1 it keeps; it
        /// runs only when their keys are numbers). Where the bounds keep
        /// more than one neuron in [`PRUNED_AT_MOST`] (data without
        /// clusters, a query far from the map), the second pass is the
        /// one-pass search, and the thread's next [`SKIP_AFTER_MISS`] large
        /// searches are one-pass searches. Which path runs changes the
        /// time, never the winners.
        ///
        /// # Safety
        /// The running CPU must support AVX-512F, AVX2 and FMA.
        #[target_feature(enable = "avx512f,avx2,fma")]
        pub unsafe fn $name(weights: &[$t], dim: usize, x: &[$t]) -> Winners<$t> {
            assert!(dim >= 8 && x.len() == dim && weights.len() >= 2 * dim);
            let shape = Shape::new(dim);
            let n = weights.len() / dim;
            // SAFETY (every call): the CPU's features are the caller's
            // promise; each group of neurons lies below n.
            let [k0, k1] = unsafe { $keys::<2>(weights, 0, x, &shape) };
            let mut best = Best::new(k0, k1);
            let large = n >= PRUNE_MIN && shape.wide >= 2;
            let skip = if large { SKIP_BOUNDS.get() } else { 0 };
            if skip > 0 {
                SKIP_BOUNDS.set(skip - 1);
            }
            if large && skip == 0 && !k0.is_nan() && !k1.is_nan() {
                let mut bounds = $buffer.take();
                bounds.clear();
                let mut i = 0;
                while i + GROUP <= n {
                    // The rows' first values lie a row apart, a stride the
                    // hardware prefetcher does not follow: ask for the
                    // rows four groups ahead.
                    for j in i + 4 * GROUP..(i + 5 * GROUP).min(n) {
                        // SAFETY: prefetching reads nothing; j < n.
                        unsafe {
                            let p = weights.as_ptr().add(j * dim).cast::<i8>();
                            _mm_prefetch::<_MM_HINT_T0>(p);
                            _mm_prefetch::<_MM_HINT_T0>(p.add(64));
                        }
                    }
                    bounds.extend(unsafe { $bounds::<GROUP>(weights, i, x, dim) });
                    i += GROUP;
                }
                while i < n {
                    bounds.extend(unsafe { $bounds::<1>(weights, i, x, dim) });
                    i += 1;
                }
                let [a, b] = two_smallest(bounds.iter().copied().zip(0..), <$t>::INFINITY);
                let [ka] = unsafe { $keys::<1>(weights, a, x, &shape) };
                let [kb] = unsafe { $keys::<1>(weights, b, x, &shape) };
                let t = second_smallest([(0, k0), (1, k1), (a, ka), (b, kb)]);
                let kept = |bound: &$t| bound.partial_cmp(&t) != Some(std::cmp::Ordering::Greater);
                if bounds.iter().filter(|b| kept(b)).count() <= n / PRUNED_AT_MOST {
                    for (j, bound) in bounds.iter().enumerate().skip(2) {
                        if kept(bound) {
                            let [k] = unsafe { $keys::<1>(weights, j, x, &shape) };
                            best.offer(j, k);
                        }
                    }
                    $buffer.set(bounds);
                    return best.winners();
                }
                // The bounds leave too many neurons: the one pass below,
                // neuron by neuron in groups, is faster than their keys
                // one at a time (and the next searches skip the bounds).
                $buffer.set(bounds);
                SKIP_BOUNDS.set(SKIP_AFTER_MISS);
            }
            // SAFETY: as above.
            unsafe { $one_pass(weights, &shape, x, best) }
        }

        /// Offers neurons `2..` of `weights` to `best` (neurons 0 and 1's
        /// search), four at a time, and returns the winners.
        ///
        /// # Safety
        /// The running CPU must support AVX-512F, AVX2 and FMA.
        #[target_feature(enable = "avx512f,avx2,fma")]
        pub(super) unsafe fn $one_pass(
            weights: &[$t],
            shape: &Shape,
            x: &[$t],
            mut best: Best<$t>,
        ) -> Winners<$t> {
            let n = weights.len() / shape.dim;
            let mut i = 2;
            // SAFETY (every call): the CPU's features are the caller's
            // promise; each group of neurons lies below n.
            while i + GROUP <= n {
                let keys = unsafe { $keys::<GROUP>(weights, i, x, shape) };
                for (j, k) in keys.into_iter().enumerate() {
                    best.offer(i + j, k);
                }
                i += GROUP;
            }
            while i < n {
                let [k] = unsafe { $keys::<1>(weights, i, x, shape) };
                best.offer(i, k);
                i += 1;
            }
            best.winners()
        }
    };
}

plain_winners!(
    plain_winners_f32,
    one_pass_f32,
    f32,
    keys_f32,
    bounds_f32,
    BOUNDS_F32
);
plain_winners!(
    plain_winners_f64,
    one_pass_f64,
    f64,
    keys_f64,
    bounds_f64,
    BOUNDS_F64
);

/// Lanes `0..n` set (n at most 16).
fn lanes16(n: usize) -> u16 {
    if n >= 16 { u16::MAX } else { (1u16 << n) - 1 }
}

/// Offers the keys of `lanes` (neurons `i..i + 16`, or `i..i + 8`) in
/// order. Lanes outside `beats` (the keys below the second-best key when
/// the vector was compared) cannot displace anything: the second-best key
/// only falls.
#[inline(always)]
fn offer_lanes<F: PartialOrd + Copy>(best: &mut Best<F>, i: usize, keys: &[F], mut beats: u32) {
    while beats != 0 {
        let l = beats.trailing_zeros() as usize;
        best.offer(i + l, keys[l]);
        beats &= beats - 1;
    }
}

/// Offers a pass's keys (neurons `i..`, lanes `valid`). The first pass
/// starts the search from its neurons 0 and 1 as the one-pass search does
/// and offers its other lanes; a later pass offers the lanes that
/// `below(ks)` finds below the second-best key.
#[inline(always)]
fn offer_block<F: PartialOrd + Copy>(
    best: &mut Option<Best<F>>,
    i: usize,
    keys: &[F],
    valid: u32,
    below: impl FnOnce(F) -> u32,
) {
    match best {
        Some(best) => {
            let beats = below(best.ks);
            offer_lanes(best, i, keys, beats);
        }
        None => {
            let mut first_two = Best::new(keys[0], keys[1]);
            offer_lanes(&mut first_two, i, keys, valid & !0b11);
            *best = Some(first_two);
        }
    }
}

/// The BMU and second-best unit of `x` among 2-d rows (the moods', the
/// cores' and 2-d data's), sixteen neurons a pass: each key is the
/// portable kernel's fma(d1, d1, fma(d0, d0, 0)), the same bits; a pass
/// whose keys all lie at or above the second-best key offers nothing.
/// `d_b` and `d_s` hold the keys.
///
/// # Safety
/// The running CPU must support AVX-512F, AVX2 and FMA.
#[target_feature(enable = "avx512f,avx2,fma")]
pub unsafe fn plain_winners2_f32(weights: &[f32], x: &[f32]) -> Winners<f32> {
    assert!(x.len() == 2 && weights.len() >= 4 && weights.len().is_multiple_of(2));
    let n = weights.len() / 2;
    let (x0, x1) = (_mm512_set1_ps(x[0]), _mm512_set1_ps(x[1]));
    let even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
    let odd = _mm512_setr_epi32(1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31);
    let mut best: Option<Best<f32>> = None;
    let mut keys = [0.0f32; 16];
    let mut i = 0;
    while i < n {
        let valid = lanes16(n - i);
        // SAFETY: the masks keep every load inside rows i..n.
        let (a, b) = unsafe {
            let p = weights.as_ptr().add(2 * i);
            (
                _mm512_maskz_loadu_ps(lanes16(2 * (n - i)), p),
                _mm512_maskz_loadu_ps(lanes16((2 * (n - i)).saturating_sub(16)), p.add(16)),
            )
        };
        let d0 = _mm512_sub_ps(_mm512_permutex2var_ps(a, even, b), x0);
        let d1 = _mm512_sub_ps(_mm512_permutex2var_ps(a, odd, b), x1);
        let k = _mm512_fmadd_ps(d1, d1, _mm512_fmadd_ps(d0, d0, _mm512_setzero_ps()));
        // SAFETY: `keys` holds 16 values.
        unsafe { _mm512_storeu_ps(keys.as_mut_ptr(), k) };
        offer_block(&mut best, i, &keys, u32::from(valid), |ks| {
            u32::from(_mm512_mask_cmp_ps_mask::<_CMP_LT_OQ>(
                valid,
                k,
                _mm512_set1_ps(ks),
            ))
        });
        i += 16;
    }
    best.expect("two neurons or more").winners()
}

/// [`plain_winners2_f32`] in `f64`, eight neurons a pass.
///
/// # Safety
/// The running CPU must support AVX-512F, AVX2 and FMA.
#[target_feature(enable = "avx512f,avx2,fma")]
pub unsafe fn plain_winners2_f64(weights: &[f64], x: &[f64]) -> Winners<f64> {
    assert!(x.len() == 2 && weights.len() >= 4 && weights.len().is_multiple_of(2));
    let n = weights.len() / 2;
    let (x0, x1) = (_mm512_set1_pd(x[0]), _mm512_set1_pd(x[1]));
    let even = _mm512_setr_epi64(0, 2, 4, 6, 8, 10, 12, 14);
    let odd = _mm512_setr_epi64(1, 3, 5, 7, 9, 11, 13, 15);
    let mut best: Option<Best<f64>> = None;
    let mut keys = [0.0f64; 8];
    let mut i = 0;
    while i < n {
        let valid = lanes16(n - i) as u8;
        // SAFETY: the masks keep every load inside rows i..n.
        let (a, b) = unsafe {
            let p = weights.as_ptr().add(2 * i);
            (
                _mm512_maskz_loadu_pd(lanes16(2 * (n - i)) as u8, p),
                _mm512_maskz_loadu_pd(lanes16((2 * (n - i)).saturating_sub(8)) as u8, p.add(8)),
            )
        };
        let d0 = _mm512_sub_pd(_mm512_permutex2var_pd(a, even, b), x0);
        let d1 = _mm512_sub_pd(_mm512_permutex2var_pd(a, odd, b), x1);
        let k = _mm512_fmadd_pd(d1, d1, _mm512_fmadd_pd(d0, d0, _mm512_setzero_pd()));
        // SAFETY: `keys` holds 8 values.
        unsafe { _mm512_storeu_pd(keys.as_mut_ptr(), k) };
        offer_block(&mut best, i, &keys, u32::from(valid), |ks| {
            u32::from(_mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(
                valid,
                k,
                _mm512_set1_pd(ks),
            ))
        });
        i += 8;
    }
    best.expect("two neurons or more").winners()
}
