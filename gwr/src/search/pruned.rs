//! The pruned search on a network's transposed heads (see
//! [`super::heads`]): the first pass of [`super::wide`]'s two-pass search,
//! bounding every neuron's key from the first [`HEAD`] values of its row,
//! computed sixteen neurons a block from the heads instead of neuron by
//! neuron from the rows; the second pass and the fallback are `wide.rs`'s.

use std::arch::x86_64::*;

use super::heads::HEAD;
use super::kernel::Winners;
use super::wide::{
    BOUNDS_F32, BOUNDS_F64, Best, PRUNE_MIN, PRUNED_AT_MOST, SKIP_AFTER_MISS, SKIP_BOUNDS, Shape,
    keys_f32, keys_f64, lower_f32, one_pass_f32, one_pass_f64, plain_winners_f32,
    plain_winners_f64, second_smallest, two_smallest, upper_f32,
};
use crate::real::Real;

/// The sum of the squares `square(0..32)` lane by lane, in the order of
/// `wide.rs`'s `reduce_f32` and `reduce_f64`: value `i` of each group of eight plus
/// the next groups' value `i` in group order, then the eight sums by the
/// pairwise tree (4, 2, 1).
macro_rules! vertical_tree {
    ($square:ident, $add:ident) => {{
        let t: [_; 8] = std::array::from_fn(|i| {
            $add(
                $add($add($square(i), $square(8 + i)), $square(16 + i)),
                $square(24 + i),
            )
        });
        let t4: [_; 4] = std::array::from_fn(|i| $add(t[i], t[i + 4]));
        $add($add(t4[0], t4[2]), $add(t4[1], t4[3]))
    }};
}

/// A query's head as the bounds of [`block_bounds_f32`] and
/// [`block_bounds_f64`] read it: its first [`HEAD`] values as `f32` (to
/// nearest from `f64`; infinite past `f32`'s range) and their largest
/// magnitude.
struct QueryHead {
    values: [f32; HEAD],
    magnitude: f32,
}

impl QueryHead {
    fn new<F: Real>(x: &[F]) -> QueryHead {
        let values: [f32; HEAD] = std::array::from_fn(|k| x[k].to_f64() as f32);
        let magnitude = values.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        QueryHead { values, magnitude }
    }
}

/// The bounds of one block of 16 neurons' heads (see [`super::heads`])
/// of an `f32` network: lane `l` is neuron `l`'s row-wise bound (`wide.rs`'s
/// `bounds_f32`), the same squares summed in the same order (its groups,
/// then its tree), bit for bit.
///
/// # Safety
/// The running CPU must support AVX-512F; `h` points at a block of
/// `HEAD * 16` values.
#[target_feature(enable = "avx512f,avx2,fma")]
#[inline]
unsafe fn block_bounds_f32(h: *const f32, _magnitudes: *const f32, q: &QueryHead) -> [__m512; 1] {
    // SAFETY: value k < HEAD of the block's 16 neurons lies at h + 16 k.
    let square = |k: usize| unsafe {
        let d = _mm512_sub_ps(_mm512_loadu_ps(h.add(16 * k)), _mm512_set1_ps(q.values[k]));
        _mm512_mul_ps(d, d)
    };
    [vertical_tree!(square, _mm512_add_ps)]
}

/// Lower bounds of the keys of one block of 16 neurons of an `f64`
/// network, computed in `f32` from the rounded heads `h` and their
/// magnitudes `m` (two vectors of eight `f64` bounds).
///
/// With `e_k = fl32(h_k - q_k)` over the head's 32 values, `S` their
/// squares summed (four chains of fused multiply-adds) and
/// `r = sqrt(S) (1 - 2^-16) - (m_h + m_q) 2^-19 - 2^-60`, clamped to
/// `[0, 2^100]` (a NaN to 0), the bound is `r^2 (1 - 2^-20)` in `f64`.
/// Why it never exceeds the key `K` of the `f64` rows, with `u = 2^-24`:
/// - rounding to `f32` moves each value by at most `u |h| / (1 - u)` (or
///   `2^-150` below `f32`'s normal range), so by the triangle inequality
///   `||w - x|| >= ||h - q|| - sqrt(32) (1.01 u (m_h + m_q) + 2^-149)`,
///   and `(m_h + m_q) 2^-19` is five times that;
/// - `|h_k - q_k| >= |e_k| / (1 + u)`, and `S`, at most eleven roundings a
///   term, is at most `||e||^2 (1 + 12 u) + 2^-145`, so
///   `||e|| >= sqrt(S) (1 - 8 u) - 2^-72`; the factor `1 - 2^-16 = 1 - 256 u`
///   covers these and the roundings of `r` itself, `2^-60` the absolute
///   terms;
/// - an `f32` difference that overflows means `|h_k - q_k| > 2^127`, so
///   `||w - x|| > 2^100`; an infinite magnitude (a value past `f32`'s range)
///   makes `r` 0 or NaN, so 0;
/// - the key sums the squares of the `f64` differences `fl64(w_k - x_k)`
///   (each within `2^-53` of `w_k - x_k`) with at most `dim + 16` roundings
///   a term, all of non-negative values, so `K >= (1 - 2^-24) ||w - x||^2`
///   over the head for `dim` below `2^28`, and `r^2 (1 - 2^-20)` rounded
///   twice in `f64` lies below that.
///
/// # Safety
/// The running CPU must support AVX-512F; `h` points at a block of
/// `HEAD * 16` values, `m` at its 16 magnitudes.
#[target_feature(enable = "avx512f,avx2,fma")]
#[inline]
unsafe fn block_bounds_f64(h: *const f32, m: *const f32, q: &QueryHead) -> [__m512d; 2] {
    // SAFETY: value k < HEAD of the block's 16 neurons lies at h + 16 k,
    // their magnitudes at m..m + 16.
    unsafe {
        let step = |k: usize, s: __m512| {
            let e = _mm512_sub_ps(_mm512_loadu_ps(h.add(16 * k)), _mm512_set1_ps(q.values[k]));
            _mm512_fmadd_ps(e, e, s)
        };
        let zero = _mm512_setzero_ps();
        let (mut s0, mut s1, mut s2, mut s3) = (zero, zero, zero, zero);
        for k in (0..HEAD).step_by(4) {
            s0 = step(k, s0);
            s1 = step(k + 1, s1);
            s2 = step(k + 2, s2);
            s3 = step(k + 3, s3);
        }
        let sum = _mm512_add_ps(_mm512_add_ps(s0, s1), _mm512_add_ps(s2, s3));
        let root = _mm512_mul_ps(_mm512_sqrt_ps(sum), _mm512_set1_ps(1.0 - 2f32.powi(-16)));
        let magnitude = _mm512_add_ps(_mm512_loadu_ps(m), _mm512_set1_ps(q.magnitude));
        let r = _mm512_sub_ps(
            _mm512_sub_ps(
                root,
                _mm512_mul_ps(magnitude, _mm512_set1_ps(2f32.powi(-19))),
            ),
            _mm512_set1_ps(2f32.powi(-60)),
        );
        // max(NaN, 0) is 0: the instruction returns its second operand
        // where either is NaN.
        let r = _mm512_min_ps(
            _mm512_max_ps(r, _mm512_setzero_ps()),
            _mm512_set1_ps(2f32.powi(100)),
        );
        let shrink = _mm512_set1_pd(1.0 - 2f64.powi(-20));
        let square = |half: __m256| {
            let r = _mm512_cvtps_pd(half);
            _mm512_mul_pd(_mm512_mul_pd(r, r), shrink)
        };
        [square(lower_f32(r)), square(upper_f32(r))]
    }
}

macro_rules! pruned_winners {
    (
        $name:ident, $plain:ident, $one_pass:ident, $t:ty, $keys:ident, $block:ident,
        $buffer:ident, $lanes:literal, $mask:ty, $set1:ident, $load:ident, $store:ident,
        $cmp:ident, $blend:ident, $iset1:ident, $iblend:ident, $int:ty
    ) => {
        /// The pruned search of [`plain_winners_f32`] with its first pass
        /// read from `heads` and `magnitudes`, the network's transposed
        /// heads of `weights` (see [`super::heads`]): bounds a block of 16
        /// neurons at a time, the two smallest kept lane by lane, and the
        /// kept neurons found by comparing each vector of bounds with T.
        /// The same winners and keys as the one-pass search, bit for bit.
        ///
        /// # Safety
        /// The running CPU must support AVX-512F, AVX2 and FMA.
        #[target_feature(enable = "avx512f,avx2,fma,popcnt")]
        pub unsafe fn $name(
            weights: &[$t],
            heads: &[f32],
            magnitudes: &[f32],
            dim: usize,
            x: &[$t],
        ) -> Winners<$t> {
            // Lanes a vector of bounds, and vectors a block of 16.
            const L: usize = $lanes;
            const PARTS: usize = 16 / L;
            let n = weights.len() / dim;
            let blocks = n.div_ceil(16);
            assert!(dim >= 64 && x.len() == dim && n >= 2);
            assert!(heads.len() == blocks * HEAD * 16 && magnitudes.len() == blocks * 16);
            let shape = Shape::new(dim);
            // SAFETY (every call): the CPU's features are the caller's
            // promise; each neuron lies below n, each block of heads inside
            // `heads` and `magnitudes`.
            if n < PRUNE_MIN || SKIP_BOUNDS.get() > 0 {
                return unsafe { $plain(weights, dim, x) };
            }
            let [k0, k1] = unsafe { $keys::<2>(weights, 0, x, &shape) };
            let mut best = Best::new(k0, k1);
            if k0.is_nan() || k1.is_nan() {
                return unsafe { $one_pass(weights, &shape, x, best) };
            }
            let vectors = blocks * PARTS;
            // The lanes of vector v that hold neurons.
            let valid = |v: usize| -> $mask {
                let left = n.saturating_sub(v * L);
                if left >= L {
                    <$mask>::MAX
                } else {
                    ((1u32 << left) - 1) as $mask
                }
            };
            let mut bounds = $buffer.take();
            if bounds.len() < vectors * L {
                bounds.resize(vectors * L, 0.0);
            }
            let query = QueryHead::new(x);
            // Lane by lane, the two smallest bounds and their vectors.
            let (mut min1, mut min2) = ($set1(<$t>::INFINITY), $set1(<$t>::INFINITY));
            let (mut at1, mut at2) = ($iset1(0), $iset1(0));
            for b in 0..blocks {
                let parts = unsafe {
                    $block(
                        heads.as_ptr().add(b * HEAD * 16),
                        magnitudes.as_ptr().add(b * 16),
                        &query,
                    )
                };
                for (p, bound) in parts.into_iter().enumerate() {
                    let v = b * PARTS + p;
                    unsafe { $store(bounds.as_mut_ptr().add(v * L), bound) };
                    let here = $iset1(v as $int);
                    let lt1 = $cmp::<_CMP_LT_OQ>(valid(v), bound, min1);
                    let lt2 = $cmp::<_CMP_LT_OQ>(valid(v), bound, min2);
                    min2 = $blend(lt1, $blend(lt2, min2, bound), min1);
                    at2 = $iblend(lt1, $iblend(lt2, at2, here), at1);
                    min1 = $blend(lt1, min1, bound);
                    at1 = $iblend(lt1, at1, here);
                }
            }
            let (mut v1, mut v2) = ([0.0 as $t; L], [0.0 as $t; L]);
            let (mut b1, mut b2) = ([0 as $int; L], [0 as $int; L]);
            unsafe {
                $store(v1.as_mut_ptr(), min1);
                $store(v2.as_mut_ptr(), min2);
                _mm512_storeu_si512(b1.as_mut_ptr().cast(), at1);
                _mm512_storeu_si512(b2.as_mut_ptr().cast(), at2);
            }
            let candidates = (0..L).flat_map(|l| {
                [
                    (v1[l], b1[l] as usize * L + l),
                    (v2[l], b2[l] as usize * L + l),
                ]
            });
            let [a, b] = two_smallest(candidates, <$t>::INFINITY);
            let [ka] = unsafe { $keys::<1>(weights, a, x, &shape) };
            let [kb] = unsafe { $keys::<1>(weights, b, x, &shape) };
            let t = $set1(second_smallest([(0, k0), (1, k1), (a, ka), (b, kb)]));
            // Kept: a bound that is not above T (a NaN bound is kept).
            let kept = |v: usize| -> $mask {
                $cmp::<_CMP_NGT_UQ>(valid(v), unsafe { $load(bounds.as_ptr().add(v * L)) }, t)
            };
            let count: u32 = (0..vectors).map(|v| kept(v).count_ones()).sum();
            if count as usize > n / PRUNED_AT_MOST {
                $buffer.set(bounds);
                SKIP_BOUNDS.set(SKIP_AFTER_MISS);
                return unsafe { $one_pass(weights, &shape, x, best) };
            }
            for v in 0..vectors {
                let mut m = kept(v);
                if v == 0 {
                    m &= !0b11;
                }
                while m != 0 {
                    let j = v * L + m.trailing_zeros() as usize;
                    let [k] = unsafe { $keys::<1>(weights, j, x, &shape) };
                    best.offer(j, k);
                    m &= m - 1;
                }
            }
            $buffer.set(bounds);
            best.winners()
        }
    };
}

pruned_winners!(
    pruned_winners_f32,
    plain_winners_f32,
    one_pass_f32,
    f32,
    keys_f32,
    block_bounds_f32,
    BOUNDS_F32,
    16,
    u16,
    _mm512_set1_ps,
    _mm512_loadu_ps,
    _mm512_storeu_ps,
    _mm512_mask_cmp_ps_mask,
    _mm512_mask_blend_ps,
    _mm512_set1_epi32,
    _mm512_mask_blend_epi32,
    i32
);
pruned_winners!(
    pruned_winners_f64,
    plain_winners_f64,
    one_pass_f64,
    f64,
    keys_f64,
    block_bounds_f64,
    BOUNDS_F64,
    8,
    u8,
    _mm512_set1_pd,
    _mm512_loadu_pd,
    _mm512_storeu_pd,
    _mm512_mask_cmp_pd_mask,
    _mm512_mask_blend_pd,
    _mm512_set1_epi64,
    _mm512_mask_blend_epi64,
    i64
);
