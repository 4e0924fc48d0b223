//! The statistics module against values computed by SciPy 1.17.1
//! (`scipy.stats.mannwhitneyu`; Student's t quantiles from SciPy 1.14.1's
//! `scipy.stats.t.ppf`) and pingouin 0.7.0
//! (`pingouin.compute_effsize(x, y, eftype="hedges")`).

use affcore_components::stats::{
    Alternative, Method, StatsError, hedges_g, mann_whitney_u, median, ranks,
};

const SMALL_X: [f64; 5] = [1.1, 3.4, 2.2, 5.0, 0.3];
const SMALL_Y: [f64; 6] = [4.1, 6.2, 5.5, 7.3, 3.9, 8.8];
const TIES_X: [f64; 10] = [1.0, 2.0, 2.0, 3.0, 4.0, 4.0, 4.0, 5.0, 7.0, 9.0];
const TIES_Y: [f64; 11] = [2.0, 3.0, 5.0, 5.0, 6.0, 7.0, 8.0, 8.0, 9.0, 10.0, 11.0];
const LARGE_X: [f64; 40] = [
    0.20123, 0.498746, -0.074138, -0.690592, -0.254671, -0.791647, 0.260144, 1.540215, -0.292207,
    -0.420475, 0.689842, 0.556887, 0.305414, -0.730468, 0.170748, 0.895303, -1.144215, -0.257616,
    -1.701223, -1.089538, -1.641735, -0.035091, -1.067446, 0.471264, 0.356751, 0.013069, -2.31676,
    -0.338693, 0.151499, 0.313309, -1.330136, -0.277753, -0.778519, -0.608837, 1.260899, -0.607535,
    0.167478, 1.08439, -0.3836, 0.088298,
];
const LARGE_Y: [f64; 35] = [
    0.110464, 0.063782, -1.225056, 0.07614, 1.358823, -1.547145, 0.859383, 0.119354, -0.64147,
    2.000417, 0.76226, -1.199289, 0.074516, 0.57669, -0.188782, 0.68291, -0.066517, 0.667248,
    1.438523, -0.675662, 0.203139, -0.463308, 0.127268, -1.187195, -0.579302, -0.196196, 0.898764,
    1.145222, -1.323528, -0.794642, 0.646903, -1.99242, -0.46317, -0.097287, 1.257015,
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
    let b = mann_whitney_u(&SMALL_Y, &SMALL_X, Alternative::Greater, Method::Auto).expect("runs");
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
    let r =
        mann_whitney_u(&[1.0; 9], &[1.0; 9], Alternative::TwoSided, Method::Auto).expect("runs");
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
    let text =
        std::fs::read_to_string(crate::common::data_path("mannwhitney-scipy.csv")).expect("reads");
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
        let values =
            |s: &str| -> Vec<f64> { s.split(' ').map(|v| v.parse().expect("a number")).collect() };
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
    use affcore_components::stats::paired_difference;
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
