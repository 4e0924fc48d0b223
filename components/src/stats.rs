//! Statistics for comparing conditions: the Mann-Whitney U test, Hedges' g
//! and the mean of paired differences with its confidence interval.
//!
//! The conventions follow SciPy's `mannwhitneyu`, so that figures can be
//! checked against it: the statistic is U of the first sample (ranks with
//! mid-ranks for ties); `Auto` uses the exact null distribution when there
//! are no ties and either sample has at most 8 values, and otherwise the
//! normal approximation with the tie correction and the continuity
//! correction; the two-sided p is twice the one-sided p of the larger U,
//! clipped to 1 (when every value is tied the variance is zero, and p is 1,
//! where SciPy returns NaN). The exact distribution is computed in integers (the
//! coefficients of a Gaussian binomial), so it has no rounding until the
//! final division.

/// Which difference the test looks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Alternative {
    /// The two distributions differ.
    TwoSided,
    /// The first sample tends to be smaller.
    Less,
    /// The first sample tends to be larger.
    Greater,
}

/// How the p-value is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Exact for small samples without ties, asymptotic otherwise.
    Auto,
    /// The exact null distribution (no ties allowed).
    Exact,
    /// The normal approximation with tie and continuity corrections.
    Asymptotic,
}

/// The result of a Mann-Whitney U test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MannWhitney {
    /// U of the first sample.
    pub u: f64,
    /// The p-value.
    pub p: f64,
    /// The method used (never `Auto`).
    pub method: Method,
}

/// Input the statistics cannot work with.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StatsError {
    /// A sample is empty or too small.
    #[error("sample {sample} has {len} values; at least {needed} are needed")]
    TooSmall {
        /// 1 or 2.
        sample: usize,
        /// Its length.
        len: usize,
        /// The minimum.
        needed: usize,
    },
    /// A value is NaN or infinite.
    #[error("sample {sample}, value {index} is {value}, not a finite number")]
    NonFinite {
        /// 1 or 2.
        sample: usize,
        /// Position in the sample.
        index: usize,
        /// The value.
        value: f64,
    },
    /// Paired samples of different lengths.
    #[error("paired samples differ in length: {x} and {y}")]
    LengthMismatch {
        /// Length of the first.
        x: usize,
        /// Length of the second.
        y: usize,
    },
    /// The exact method was asked for samples with ties.
    #[error("the exact Mann-Whitney distribution assumes no ties; the samples have ties")]
    TiesInExact,
    /// The exact method was asked for samples too large to count exactly.
    #[error("the exact Mann-Whitney distribution is limited to 120 values in all; got {0}")]
    TooLargeForExact(usize),
}

fn check(sample: usize, values: &[f64], needed: usize) -> Result<(), StatsError> {
    if values.len() < needed {
        return Err(StatsError::TooSmall {
            sample,
            len: values.len(),
            needed,
        });
    }
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(StatsError::NonFinite {
            sample,
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// Mid-ranks (1-based) of `values`, and the sizes of the groups of ties.
pub fn ranks(values: &[f64]) -> (Vec<f64>, Vec<usize>) {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![0.0; values.len()];
    let mut ties = Vec::new();
    let mut start = 0;
    while start < order.len() {
        let mut end = start + 1;
        while end < order.len() && values[order[end]] == values[order[start]] {
            end += 1;
        }
        // Positions start..end share the mean of ranks start+1 ..= end.
        let rank = (start + end + 1) as f64 / 2.0;
        for &i in &order[start..end] {
            ranks[i] = rank;
        }
        if end - start > 1 {
            ties.push(end - start);
        }
        start = end;
    }
    (ranks, ties)
}

/// A two-sample Kolmogorov-Smirnov test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KsTest {
    /// D, the largest distance between the two empirical distribution
    /// functions.
    pub statistic: f64,
    /// The two-sided p-value from Kolmogorov's limit distribution,
    /// P(K >= sqrt(m n / (m + n)) D) (SciPy's `kstwobign.sf`): for the
    /// large samples it is meant for, SciPy's `ks_2samp(method="asymp")`
    /// to within 1/sqrt(m n / (m + n)) of the p-value's scale.
    pub p_value: f64,
}

/// The two-sample Kolmogorov-Smirnov test of `x` against `y` (each at
/// least one finite value; ties across the samples are handled, both
/// distribution functions stepping together).
pub fn ks_two_sample(x: &[f64], y: &[f64]) -> Result<KsTest, StatsError> {
    check(1, x, 1)?;
    check(2, y, 1)?;
    let sorted = |v: &[f64]| {
        let mut v = v.to_vec();
        v.sort_unstable_by(f64::total_cmp);
        v
    };
    let (x, y) = (sorted(x), sorted(y));
    let (m, n) = (x.len() as f64, y.len() as f64);
    let (mut i, mut j, mut d) = (0, 0, 0.0f64);
    while i < x.len() && j < y.len() {
        let v = x[i].min(y[j]);
        while i < x.len() && x[i] <= v {
            i += 1;
        }
        while j < y.len() && y[j] <= v {
            j += 1;
        }
        d = d.max((i as f64 / m - j as f64 / n).abs());
    }
    let effective = m * n / (m + n);
    Ok(KsTest {
        statistic: d,
        p_value: kolmogorov_sf(effective.sqrt() * d),
    })
}

/// P(K >= lambda) for Kolmogorov's distribution: 2 sum (-1)^(k-1)
/// exp(-2 k^2 lambda^2) where it converges fast (lambda >= 1), else 1 less
/// the CDF's theta-function series sqrt(2 pi) / lambda sum
/// exp(-(2k-1)^2 pi^2 / (8 lambda^2)).
pub fn kolmogorov_sf(lambda: f64) -> f64 {
    if lambda <= 0.0 {
        return 1.0;
    }
    if lambda < 1.0 {
        let a = -std::f64::consts::PI.powi(2) / (8.0 * lambda * lambda);
        let cdf: f64 = (1..=8)
            .map(|k| (a * f64::from(2 * k - 1).powi(2)).exp())
            .sum::<f64>()
            * (2.0 * std::f64::consts::PI).sqrt()
            / lambda;
        return (1.0 - cdf).clamp(0.0, 1.0);
    }
    let sf: f64 = (1..=100)
        .map(|k| {
            let sign = if k % 2 == 1 { 1.0 } else { -1.0 };
            sign * (-2.0 * f64::from(k * k) * lambda * lambda).exp()
        })
        .sum();
    (2.0 * sf).clamp(0.0, 1.0)
}

/// Upper-tail probability of the standard normal, P(Z >= z).
pub fn normal_sf(z: f64) -> f64 {
    0.5 * libm::erfc(z / std::f64::consts::SQRT_2)
}

/// The exact null distribution of U for samples of sizes m and n: counts of
/// the arrangements with U = 0, 1, ..., m n (the coefficients of the Gaussian
/// binomial [m + n choose m]), built as prod_{i=1..m} (1 - q^{n+i}) / (1 - q^i).
fn exact_counts(m: usize, n: usize) -> Vec<i128> {
    let len = m * n + 1;
    let mut c = vec![0i128; len];
    c[0] = 1;
    for i in 1..=m {
        let up = n + i;
        for k in (up..len).rev() {
            c[k] -= c[k - up];
        }
        for k in i..len {
            c[k] += c[k - i];
        }
    }
    c
}

/// The two-sample Mann-Whitney U test of `x` against `y`.
///
/// ```
/// use affcore_components::stats::{Alternative, Method, mann_whitney_u};
///
/// let x = [1.0, 2.0, 3.0, 4.0];
/// let y = [5.0, 6.0, 7.0, 8.0];
/// let r = mann_whitney_u(&x, &y, Alternative::TwoSided, Method::Exact).unwrap();
/// assert_eq!(r.u, 0.0);
/// // SciPy: mannwhitneyu(x, y, method="exact").pvalue == 2/70.
/// assert!((r.p - 2.0 / 70.0).abs() < 1e-12);
/// ```
pub fn mann_whitney_u(
    x: &[f64],
    y: &[f64],
    alternative: Alternative,
    method: Method,
) -> Result<MannWhitney, StatsError> {
    check(1, x, 1)?;
    check(2, y, 1)?;
    let (n1, n2) = (x.len(), y.len());
    let all: Vec<f64> = x.iter().chain(y).copied().collect();
    let (ranks, ties) = ranks(&all);
    let r1: f64 = ranks[..n1].iter().sum();
    let u1 = r1 - (n1 * (n1 + 1)) as f64 / 2.0;
    let u2 = (n1 * n2) as f64 - u1;
    let u = match alternative {
        Alternative::Greater => u1,
        Alternative::Less => u2,
        Alternative::TwoSided => u1.max(u2),
    };
    let method = match method {
        Method::Auto if ties.is_empty() && n1.min(n2) <= 8 => Method::Exact,
        Method::Auto => Method::Asymptotic,
        other => other,
    };
    let one_sided = match method {
        Method::Exact => {
            if !ties.is_empty() {
                return Err(StatsError::TiesInExact);
            }
            if n1 + n2 > 120 {
                return Err(StatsError::TooLargeForExact(n1 + n2));
            }
            let counts = exact_counts(n1.min(n2), n1.max(n2));
            let total: i128 = counts.iter().sum();
            let from = u.round() as usize;
            let upper: i128 = counts[from.min(counts.len())..].iter().sum();
            upper as f64 / total as f64
        }
        _ => {
            let n = (n1 + n2) as f64;
            let tie_term: f64 = ties.iter().map(|&t| (t * t * t - t) as f64).sum();
            let sd = ((n1 * n2) as f64 / 12.0 * ((n + 1.0) - tie_term / (n * (n - 1.0)))).sqrt();
            let z = (u - (n1 * n2) as f64 / 2.0 - 0.5) / sd;
            if sd > 0.0 { normal_sf(z) } else { 1.0 }
        }
    };
    let p = match alternative {
        Alternative::TwoSided => 2.0 * one_sided,
        _ => one_sided,
    };
    Ok(MannWhitney {
        u: u1,
        p: p.clamp(0.0, 1.0),
        method,
    })
}

fn mean_and_variance(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let ss: f64 = values.iter().map(|v| (v - mean) * (v - mean)).sum();
    (mean, ss / (n - 1.0))
}

/// Hedges' g of `x` against `y`: the difference of means over the pooled
/// standard deviation (Cohen's d), times the small-sample correction
/// J = 1 - 3 / (4 (n1 + n2) - 9).
pub fn hedges_g(x: &[f64], y: &[f64]) -> Result<f64, StatsError> {
    check(1, x, 2)?;
    check(2, y, 2)?;
    let (m1, v1) = mean_and_variance(x);
    let (m2, v2) = mean_and_variance(y);
    Ok(pooled_g((m1, v1, x.len() as f64), (m2, v2, y.len() as f64)))
}

/// Hedges' g of two samples known only by their (mean, sample standard
/// deviation, size), as a published table gives them; the same formula as
/// [`hedges_g`].
pub fn hedges_g_of((m1, s1, n1): (f64, f64, f64), (m2, s2, n2): (f64, f64, f64)) -> f64 {
    pooled_g((m1, s1 * s1, n1), (m2, s2 * s2, n2))
}

/// Hedges' g from (mean, variance, size) of each side.
fn pooled_g((m1, v1, n1): (f64, f64, f64), (m2, v2, n2): (f64, f64, f64)) -> f64 {
    let pooled = (((n1 - 1.0) * v1 + (n2 - 1.0) * v2) / (n1 + n2 - 2.0)).sqrt();
    let d = (m1 - m2) / pooled;
    d * (1.0 - 3.0 / (4.0 * (n1 + n2) - 9.0))
}

/// The median (the mean of the two middle values for an even count).
pub fn median(values: &[f64]) -> Result<f64, StatsError> {
    check(1, values, 1)?;
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mid = sorted.len() / 2;
    Ok(if sorted.len().is_multiple_of(2) {
        (sorted[mid - 1] + sorted[mid]) / 2.0
    } else {
        sorted[mid]
    })
}

/// Lin's concordance correlation coefficient of `x` and `y` (population
/// moments): 2 cov / (var_x + var_y + (mean_x - mean_y)^2). 1 is perfect
/// agreement; it penalises bias and scale as well as scatter.
pub fn ccc(x: &[f64], y: &[f64]) -> Result<f64, StatsError> {
    check(1, x, 2)?;
    check(2, y, 2)?;
    if x.len() != y.len() {
        return Err(StatsError::LengthMismatch {
            x: x.len(),
            y: y.len(),
        });
    }
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let (mut vx, mut vy, mut cov) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        vx += (a - mx) * (a - mx);
        vy += (b - my) * (b - my);
        cov += (a - mx) * (b - my);
    }
    let (vx, vy, cov) = (vx / n, vy / n, cov / n);
    Ok(2.0 * cov / (vx + vy + (mx - my) * (mx - my)))
}

/// The mean of paired differences (one per participant who met both
/// conditions) with its two-sided 95 % confidence interval from Student's t
/// with n - 1 degrees of freedom (the paired t interval).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PairedDifference {
    /// Pairs.
    pub n: usize,
    /// The mean difference.
    pub mean: f64,
    /// The interval's lower end.
    pub low: f64,
    /// The interval's upper end.
    pub high: f64,
}

impl PairedDifference {
    /// Whether the interval excludes 0.
    pub fn excludes_zero(&self) -> bool {
        self.low > 0.0 || self.high < 0.0
    }
}

/// The mean of `differences` and its 95 % paired t interval (at least two
/// differences, all finite).
pub fn paired_difference(differences: &[f64]) -> Result<PairedDifference, StatsError> {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    check(1, differences, 2)?;
    let (mean, variance) = mean_and_variance(differences);
    let n = differences.len();
    let t = StudentsT::new(0.0, 1.0, (n - 1) as f64)
        .map(|d| d.inverse_cdf(0.975))
        .unwrap_or(f64::NAN);
    let half = t * (variance / n as f64).sqrt();
    Ok(PairedDifference {
        n,
        mean,
        low: mean - half,
        high: mean + half,
    })
}

#[cfg(test)]
mod tests {
    //! The statistics module against values computed by SciPy 1.17.1
    //! (`scipy.stats.mannwhitneyu`; Student's t quantiles from SciPy 1.14.1's
    //! `scipy.stats.t.ppf`) and pingouin 0.7.0
    //! (`pingouin.compute_effsize(x, y, eftype="hedges")`).

    use crate::stats::{
        Alternative, Method, StatsError, hedges_g, kolmogorov_sf, ks_two_sample, mann_whitney_u,
        median, ranks,
    };

    const SMALL_X: [f64; 5] = [1.1, 3.4, 2.2, 5.0, 0.3];
    const SMALL_Y: [f64; 6] = [4.1, 6.2, 5.5, 7.3, 3.9, 8.8];
    const TIES_X: [f64; 10] = [1.0, 2.0, 2.0, 3.0, 4.0, 4.0, 4.0, 5.0, 7.0, 9.0];
    const TIES_Y: [f64; 11] = [2.0, 3.0, 5.0, 5.0, 6.0, 7.0, 8.0, 8.0, 9.0, 10.0, 11.0];
    const LARGE_X: [f64; 40] = [
        0.20123, 0.498746, -0.074138, -0.690592, -0.254671, -0.791647, 0.260144, 1.540215,
        -0.292207, -0.420475, 0.689842, 0.556887, 0.305414, -0.730468, 0.170748, 0.895303,
        -1.144215, -0.257616, -1.701223, -1.089538, -1.641735, -0.035091, -1.067446, 0.471264,
        0.356751, 0.013069, -2.31676, -0.338693, 0.151499, 0.313309, -1.330136, -0.277753,
        -0.778519, -0.608837, 1.260899, -0.607535, 0.167478, 1.08439, -0.3836, 0.088298,
    ];
    const LARGE_Y: [f64; 35] = [
        0.110464, 0.063782, -1.225056, 0.07614, 1.358823, -1.547145, 0.859383, 0.119354, -0.64147,
        2.000417, 0.76226, -1.199289, 0.074516, 0.57669, -0.188782, 0.68291, -0.066517, 0.667248,
        1.438523, -0.675662, 0.203139, -0.463308, 0.127268, -1.187195, -0.579302, -0.196196,
        0.898764, 1.145222, -1.323528, -0.794642, 0.646903, -1.99242, -0.46317, -0.097287,
        1.257015,
    ];

    fn close(got: f64, want: f64) {
        assert!(
            (got - want).abs() <= 1e-12 * want.abs().max(1e-300),
            "{got} vs {want}"
        );
    }

    fn check(
        x: &[f64],
        y: &[f64],
        alternative: Alternative,
        method: Method,
        u: f64,
        p: f64,
        used: Method,
    ) {
        let r = mann_whitney_u(x, y, alternative, method).expect("test runs");
        assert_eq!(r.u, u);
        close(r.p, p);
        assert_eq!(r.method, used, "{alternative:?} {method:?}");
    }

    #[test]
    fn mann_whitney_small_samples_without_ties_are_exact() {
        use Alternative::*;
        use Method::*;
        let (x, y) = (&SMALL_X[..], &SMALL_Y[..]);
        check(x, y, TwoSided, Auto, 2.0, 0.017316017316017316, Exact);
        check(x, y, Less, Auto, 2.0, 0.008658008658008658, Exact);
        check(x, y, Greater, Auto, 2.0, 0.9956709956709956, Exact);
        check(
            x,
            y,
            TwoSided,
            Asymptotic,
            2.0,
            0.022478873366125265,
            Asymptotic,
        );
        check(
            x,
            y,
            Less,
            Asymptotic,
            2.0,
            0.011239436683062633,
            Asymptotic,
        );
        check(
            x,
            y,
            Greater,
            Asymptotic,
            2.0,
            0.9931445849609334,
            Asymptotic,
        );
    }

    #[test]
    fn mann_whitney_with_ties_uses_the_corrected_normal_approximation() {
        use Alternative::*;
        use Method::*;
        let (x, y) = (&TIES_X[..], &TIES_Y[..]);
        check(x, y, TwoSided, Auto, 25.5, 0.04009098069902492, Asymptotic);
        check(x, y, Less, Auto, 25.5, 0.02004549034951246, Asymptotic);
        check(x, y, Greater, Auto, 25.5, 0.9831480652451225, Asymptotic);
        assert_eq!(
            mann_whitney_u(x, y, TwoSided, Exact),
            Err(StatsError::TiesInExact)
        );
    }

    #[test]
    fn mann_whitney_large_samples() {
        use Alternative::*;
        use Method::*;
        let (x, y) = (&LARGE_X[..], &LARGE_Y[..]);
        check(x, y, TwoSided, Auto, 619.0, 0.39260610482897274, Asymptotic);
        check(x, y, Less, Auto, 619.0, 0.19630305241448637, Asymptotic);
        check(x, y, Greater, Auto, 619.0, 0.8066234477259333, Asymptotic);
        check(x, y, TwoSided, Exact, 619.0, 0.39479705863317277, Exact);
        check(x, y, Less, Exact, 619.0, 0.19739852931658639, Exact);
        check(x, y, Greater, Exact, 619.0, 0.8055331143361811, Exact);
    }

    #[test]
    fn mann_whitney_is_antisymmetric_and_refuses_bad_input() {
        let a = mann_whitney_u(&SMALL_X, &SMALL_Y, Alternative::Less, Method::Auto).expect("runs");
        let b =
            mann_whitney_u(&SMALL_Y, &SMALL_X, Alternative::Greater, Method::Auto).expect("runs");
        assert_eq!(a.u + b.u, 30.0);
        close(a.p, b.p);
        assert!(matches!(
            mann_whitney_u(&[], &SMALL_Y, Alternative::TwoSided, Method::Auto),
            Err(StatsError::TooSmall { sample: 1, .. })
        ));
        assert!(matches!(
            mann_whitney_u(
                &SMALL_X,
                &[1.0, f64::NAN],
                Alternative::TwoSided,
                Method::Auto
            ),
            Err(StatsError::NonFinite {
                sample: 2,
                index: 1,
                ..
            })
        ));
        // All values equal: no evidence of a difference.
        let r = mann_whitney_u(&[1.0; 9], &[1.0; 9], Alternative::TwoSided, Method::Auto)
            .expect("runs");
        assert_eq!((r.u, r.p), (40.5, 1.0));
    }

    #[test]
    fn hedges_g_matches_pingouin() {
        close(
            hedges_g(&SMALL_X, &SMALL_Y).expect("g"),
            -1.7366322621062786,
        );
        close(hedges_g(&TIES_X, &TIES_Y).expect("g"), -0.9530020356305859);
        close(
            hedges_g(&LARGE_X, &LARGE_Y).expect("g"),
            -0.23482700521728433,
        );
        assert!(hedges_g(&[1.0], &SMALL_Y).is_err());
    }

    #[test]
    fn ranks_and_medians() {
        let (r, ties) = ranks(&[3.0, 1.0, 3.0, 2.0, 3.0]);
        assert_eq!(r, vec![4.0, 1.0, 4.0, 2.0, 4.0]);
        assert_eq!(ties, vec![3]);
        assert_eq!(median(&[3.0, 1.0, 2.0]), Ok(2.0));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), Ok(2.5));
    }

    /// 600 cases of `.ci/mannwhitney_scipy.py` (sizes 3 to 12 on both sides,
    /// with and without ties, three alternatives), each with SciPy's
    /// `method="auto"` U, p and the method it chose; CI checks the table
    /// against the installed SciPy.
    #[test]
    fn auto_chooses_and_computes_as_scipy_at_every_size_from_3_to_12() {
        let text = std::fs::read_to_string(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../tests/data/mannwhitney-scipy.csv"
        )))
        .expect("reads");
        let mut lines = text.lines();
        assert_eq!(
            lines.next(),
            Some("n1,n2,alternative,x,y,u,p,method"),
            "header"
        );
        let mut cases = 0;
        let mut exact_at_8 = 0;
        for line in lines {
            let f: Vec<&str> = line.split(',').collect();
            assert_eq!(f.len(), 8, "{line}");
            let values = |s: &str| -> Vec<f64> {
                s.split(' ').map(|v| v.parse().expect("a number")).collect()
            };
            let (x, y) = (values(f[3]), values(f[4]));
            assert_eq!(
                (x.len(), y.len()),
                (f[0].parse().expect("n1"), f[1].parse().expect("n2"))
            );
            let alternative = match f[2] {
                "two-sided" => Alternative::TwoSided,
                "less" => Alternative::Less,
                "greater" => Alternative::Greater,
                other => panic!("alternative {other}"),
            };
            let want_method = match f[7] {
                "exact" => Method::Exact,
                "asymptotic" => Method::Asymptotic,
                other => panic!("method {other}"),
            };
            let (u, p): (f64, f64) = (f[5].parse().expect("u"), f[6].parse().expect("p"));
            let got = mann_whitney_u(&x, &y, alternative, Method::Auto).expect("test");
            assert_eq!(got.method, want_method, "{line}");
            assert_eq!(got.u, u, "{line}");
            assert!(
                (got.p - p).abs() <= 1e-12 + 1e-10 * p,
                "{line}: p {} vs SciPy's {p}",
                got.p
            );
            cases += 1;
            exact_at_8 += usize::from(x.len().min(y.len()) == 8 && want_method == Method::Exact);
        }
        assert_eq!(cases, 600);
        // The boundary: SciPy is exact when either sample has 8 values.
        assert!(exact_at_8 > 0);
    }

    #[test]
    fn a_paired_difference_has_the_paired_t_interval() {
        use crate::stats::paired_difference;
        // SciPy: scipy.stats.t.ppf(0.975, 4) = 2.7764451051977987; the
        // differences 1..5 have mean 3 and standard error sqrt(2.5 / 5).
        let d = paired_difference(&[1.0, 2.0, 3.0, 4.0, 5.0]).expect("five pairs");
        let half = 2.776_445_105_197_798_7 * (2.5f64 / 5.0).sqrt();
        assert_eq!(d.n, 5);
        close(d.mean, 3.0);
        assert!((d.low - (3.0 - half)).abs() < 1e-9, "{d:?}");
        assert!((d.high - (3.0 + half)).abs() < 1e-9, "{d:?}");
        assert!(d.excludes_zero());
        // Large samples approach the normal interval (SciPy: t.ppf(0.975,
        // 1999) = 1.9611514201705613).
        let wide: Vec<f64> = (0..2000)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let w = paired_difference(&wide).expect("2,000 pairs");
        let se = (2000.0f64 / 1999.0).sqrt() / 2000f64.sqrt();
        assert!(
            ((w.high - w.mean) / se - 1.961_151_420_170_561).abs() < 1e-9,
            "{w:?}"
        );
        assert!(!w.excludes_zero());
        // No spread: the interval is the point.
        let same = paired_difference(&[0.5, 0.5, 0.5]).expect("three pairs");
        assert_eq!((same.low, same.high), (0.5, 0.5));
        assert!(paired_difference(&[1.0]).is_err());
        assert!(paired_difference(&[1.0, f64::NAN]).is_err());
    }

    #[test]
    fn kolmogorovs_tail_matches_scipys_kstwobign() {
        // scipy.stats.kstwobign.sf, SciPy 1.17.1.
        for (lambda, sf) in [
            (0.2, 0.999999999999495),
            (0.5, 0.9639452436648751),
            (0.8, 0.5441424115741981),
            (1.0, 0.26999967167735456),
            (1.2, 0.11224966667072497),
            (1.36, 0.049485876755377876),
            (1.63, 0.009846364888486529),
            (2.0, 0.0006709252557796953),
            (3.0, 3.045995948942526e-08),
        ] {
            let ours = kolmogorov_sf(lambda);
            assert!(
                (ours - sf).abs() <= 1e-12 * sf.max(1e-3),
                "{lambda}: {ours} vs {sf}"
            );
        }
        assert_eq!(kolmogorov_sf(0.0), 1.0);
    }

    #[test]
    fn ks_statistic_matches_scipy_with_ties_across_the_samples() {
        // scipy.stats.ks_2samp(TIES_X, TIES_Y).statistic, SciPy 1.17.1.
        let ks = ks_two_sample(&TIES_X, &TIES_Y).expect("a test");
        assert!((ks.statistic - 0.5181818181818181).abs() < 1e-15, "{ks:?}");
        let same = ks_two_sample(&TIES_X, &TIES_X).expect("a test");
        assert_eq!((same.statistic, same.p_value), (0.0, 1.0));
        assert!(matches!(
            ks_two_sample(&[], &TIES_Y),
            Err(StatsError::TooSmall { sample: 1, .. })
        ));
        assert!(matches!(
            ks_two_sample(&TIES_X, &[1.0, f64::NAN]),
            Err(StatsError::NonFinite {
                sample: 2,
                index: 1,
                ..
            })
        ));
    }
}
