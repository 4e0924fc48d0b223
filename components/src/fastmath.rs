//! Branch-free kernels of the synthetic stimuli's hot loop: a `tanh` the
//! compiler vectorises (where libm's is one call per value) and the
//! dispatch that compiles a loop for AVX2 as well as for the baseline
//! target. Rust never fuses a multiplication and an addition, so both
//! builds of a loop give the same bits; only the baseline build is slower.

/// 1.5 * 2^52: added to a value below 2^51 in magnitude, it rounds it to an
/// integer held in the low bits of the sum's mantissa.
const SHIFT: f64 = 6_755_399_441_055_744.0;
/// ln 2 split in two (fdlibm's): the high part has 21 trailing zero bits,
/// so n * LN2_HI is exact for the |n| <= 64 used here.
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
/// Beyond this |x|, tanh x rounds to +-1 in f64 (from 19.06 on).
const SATURATED: f64 = 22.0;

/// `tanh(x)` to within a few units in the last place of libm's, branch-free
/// so that a loop over it vectorises: tanh |x| = e / (e + 2) with
/// e = expm1(2 |x|), and expm1 from a Cody-Waite reduction
/// 2 |x| = n ln 2 + r (|r| <= ln 2 / 2) and its Taylor polynomial to
/// r^13 / 13! (the next term is below 2e-17 relative), scaled by 2^n built
/// from the bits. Small |x| keep their relative accuracy (no 1 - 2/(e+1)
/// cancellation). NaN gives 1 with NaN's sign (the stimuli are finite).
#[inline(always)]
pub fn tanh(x: f64) -> f64 {
    let y = 2.0 * x.abs().min(SATURATED);
    let t = y * std::f64::consts::LOG2_E + SHIFT;
    let n = t - SHIFT;
    let r = (y - n * LN2_HI) - n * LN2_LO;
    // expm1(r) = r (1 + r/2 + r^2/6 + ... + r^12/13!), Horner's scheme.
    const C: [f64; 13] = [
        1.0,
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5_040.0,
        1.0 / 40_320.0,
        1.0 / 362_880.0,
        1.0 / 3_628_800.0,
        1.0 / 39_916_800.0,
        1.0 / 479_001_600.0,
        1.0 / 6_227_020_800.0,
    ];
    let mut q = C[12];
    for &c in C[..12].iter().rev() {
        q = q * r + c;
    }
    let p = r * q;
    // n = t - SHIFT exactly, an integer in 0..=64: its bits are t's less
    // SHIFT's, and 2^n's are (n + 1023) << 52.
    let k = t.to_bits().wrapping_sub(SHIFT.to_bits());
    let scale = f64::from_bits(k.wrapping_add(1023) << 52);
    // expm1(2|x|) = 2^n (1 + p) - 1, with no cancellation: p > -0.3.
    let e = scale * p + (scale - 1.0);
    (e / (e + 2.0)).copysign(x)
}

/// Whether the running CPU takes the AVX2 builds (detected once, then a
/// relaxed load).
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn avx2() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Units in the last place between `a` and `b` (same sign).
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        assert_eq!(a.is_sign_negative(), b.is_sign_negative(), "{a} {b}");
        a.to_bits().abs_diff(b.to_bits())
    }

    #[test]
    fn tanh_is_within_four_ulps_of_libm_from_the_subnormals_to_saturation() {
        let mut worst = (0, 0.0);
        let mut check = |x: f64| {
            let u = ulps(tanh(x), libm::tanh(x));
            if u > worst.0 {
                worst = (u, x);
            }
        };
        // A dense grid over the stimuli's range and past saturation.
        for i in -2_000_000..=2_000_000 {
            check(f64::from(i) * 1.2e-5);
        }
        // Every binade from the smallest normals up, where relative
        // accuracy is what counts.
        let mut x = f64::MIN_POSITIVE;
        while x < 30.0 {
            for s in [1.0, 1.37, 1.93] {
                check(x * s);
                check(-x * s);
            }
            x *= 2.0;
        }
        eprintln!(
            "largest difference from libm: {} ulps at x = {:e}",
            worst.0, worst.1
        );
        assert!(worst.0 <= 4, "{} ulps at x = {:e}", worst.0, worst.1);
        assert_eq!(tanh(0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(tanh(-0.0).to_bits(), (-0.0f64).to_bits());
        assert_eq!(tanh(1e300), 1.0);
        assert_eq!(tanh(-1e300), -1.0);
        assert_eq!(tanh(f64::INFINITY), 1.0);
    }
}
