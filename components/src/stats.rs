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
