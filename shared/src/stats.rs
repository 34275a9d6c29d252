//! The statistics of every figure the project prints: quantiles with linear interpolation,
//! median and interquartile range, the growth exponent of a log-log fit, and for paired
//! comparisons the Wilcoxon signed-rank test and a bootstrap interval of the median. One definition of
//! a median for the orchestrator's tables, the transport bench and the QP bench alike.

/// The `p`-quantile (`0 ≤ p ≤ 1`) of sorted values, linearly interpolated between the two
/// nearest ranks (type 7 of Hyndman and Fan, numpy's default); NaN for no values.
pub fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let x = p.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (x - lo as f64)
}

/// The `p`-quantile of `xs` in any order, as [`quantile_sorted`]; NaN for no values.
pub fn quantile(xs: &[f64], p: f64) -> f64 {
    quantile_sorted(&sorted(xs), p)
}

/// The median of `xs` in any order (the mean of the two middle values of an even count); NaN
/// for no values.
pub fn median(xs: &[f64]) -> f64 {
    quantile(xs, 0.5)
}

fn sorted(xs: &[f64]) -> Vec<f64> {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    v
}

/// Median and interquartile range (q3 − q1); NaN for no values.
pub fn median_iqr(xs: &[f64]) -> (f64, f64) {
    let v = sorted(xs);
    (
        quantile_sorted(&v, 0.5),
        quantile_sorted(&v, 0.75) - quantile_sorted(&v, 0.25),
    )
}

/// Median and quartiles `[q1, q3]`; NaN for no values.
pub fn median_quartiles(xs: &[f64]) -> (f64, [f64; 2]) {
    let v = sorted(xs);
    (
        quantile_sorted(&v, 0.5),
        [quantile_sorted(&v, 0.25), quantile_sorted(&v, 0.75)],
    )
}

/// Least-squares slope of log(y) over log(x): the exponent `a` of `y ∝ x^a`. Points with a
/// non-positive coordinate are left out; NaN with fewer than two distinct x.
pub fn fit_exponent(pts: &[(f64, f64)]) -> f64 {
    let l: Vec<(f64, f64)> = pts
        .iter()
        .filter(|p| p.0 > 0.0 && p.1 > 0.0)
        .map(|p| (p.0.ln(), p.1.ln()))
        .collect();
    let n = l.len() as f64;
    if n < 2.0 {
        return f64::NAN;
    }
    let (mx, my) = (
        l.iter().map(|p| p.0).sum::<f64>() / n,
        l.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = l.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = l.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx == 0.0 {
        return f64::NAN;
    }
    sxy / sxx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_between_ranks() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile_sorted(&v, 0.0), 1.0);
        assert_eq!(quantile_sorted(&v, 1.0), 4.0);
        assert_eq!(quantile_sorted(&v, 0.5), 2.5);
        assert_eq!(quantile_sorted(&v, 0.25), 1.75);
        assert_eq!(quantile_sorted(&[7.0], 0.3), 7.0);
        assert!(quantile_sorted(&[], 0.5).is_nan());
        // unsorted input is sorted first
        assert_eq!(median_iqr(&[4.0, 1.0, 3.0, 2.0]), (2.5, 1.5));
        assert_eq!(median_quartiles(&[5.0, 1.0, 3.0]), (3.0, [2.0, 4.0]));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(quantile(&[10.0, 0.0], 0.9), 9.0);
        assert!(median(&[]).is_nan());
        let (m, q) = median_quartiles(&[]);
        assert!(m.is_nan() && q[0].is_nan() && q[1].is_nan());
    }

    #[test]
    fn the_exponent_of_a_power_law_is_recovered() {
        let pts: Vec<(f64, f64)> = [1.0, 2.0, 4.0, 8.0]
            .iter()
            .map(|&x: &f64| (x, 3.0 * x.powf(1.5)))
            .collect();
        assert!((fit_exponent(&pts) - 1.5).abs() < 1e-12);
        assert!(fit_exponent(&[(1.0, 1.0)]).is_nan());
        assert!(
            fit_exponent(&[(2.0, 1.0), (2.0, 5.0)]).is_nan(),
            "one x: no slope"
        );
        assert!(fit_exponent(&[(0.0, 1.0), (-1.0, 2.0)]).is_nan());
    }
}

/// The Wilcoxon signed-rank test of paired differences.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignedRank {
    /// Differences that are not 0 (the zeros are left out, Wilcoxon's rule).
    pub n: usize,
    /// Sum of the ranks of the positive differences, `W+` (ties get their mean rank).
    pub w_plus: f64,
    /// Sum of the ranks of the negative differences, `W−`.
    pub w_minus: f64,
    /// The exact two-sided p-value of `W+` under the null hypothesis (every sign equally
    /// likely), counted over all `2^n` sign assignments of the ranks as given (ties included);
    /// 1 for no differences.
    pub p_two_sided: f64,
    /// The matched-pairs rank-biserial correlation `(W+ − W−) / (W+ + W−)`, in `[−1, 1]`.
    pub effect: f64,
}

/// The Wilcoxon signed-rank test of `d` (paired differences, NaN left out).
pub fn signed_rank(d: &[f64]) -> SignedRank {
    let mut nz: Vec<f64> = d
        .iter()
        .copied()
        .filter(|x| *x != 0.0 && !x.is_nan())
        .collect();
    nz.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    let n = nz.len();
    // mean ranks of ties, doubled so that they stay whole numbers
    let mut ranks2 = vec![0u64; n];
    let mut i = 0;
    while i < n {
        let mut j = i;
        while j + 1 < n && nz[j + 1].abs() == nz[i].abs() {
            j += 1;
        }
        // ranks i+1 … j+1, their mean doubled: (i + 1 + j + 1)
        for r in &mut ranks2[i..=j] {
            *r = (i + j + 2) as u64;
        }
        i = j + 1;
    }
    let w_plus2: u64 = nz
        .iter()
        .zip(&ranks2)
        .filter(|(x, _)| **x > 0.0)
        .map(|(_, r)| r)
        .sum();
    let total2: u64 = ranks2.iter().sum();
    let (w_plus, w_minus) = (w_plus2 as f64 / 2.0, (total2 - w_plus2) as f64 / 2.0);
    if n == 0 {
        return SignedRank {
            n,
            w_plus,
            w_minus,
            p_two_sided: 1.0,
            effect: 0.0,
        };
    }
    // ways[s]: the sign assignments whose positive ranks (doubled) sum to s
    let mut ways = vec![0f64; total2 as usize + 1];
    ways[0] = 1.0;
    let mut reach = 0usize;
    for &r in &ranks2 {
        let r = r as usize;
        for s in (0..=reach).rev() {
            if ways[s] > 0.0 {
                ways[s + r] += ways[s];
            }
        }
        reach += r;
    }
    let all: f64 = ways.iter().sum();
    let below: f64 = ways[..=w_plus2 as usize].iter().sum::<f64>() / all;
    let above: f64 = ways[w_plus2 as usize..].iter().sum::<f64>() / all;
    SignedRank {
        n,
        w_plus,
        w_minus,
        p_two_sided: (2.0 * below.min(above)).min(1.0),
        effect: (w_plus - w_minus) / (w_plus + w_minus),
    }
}

/// A percentile bootstrap interval of the median of `xs`: `resamples` resamples with
/// replacement, each index drawn by `index(n)` (uniform below `n`), and the `(1 − level) / 2`
/// and `(1 + level) / 2` quantiles of their medians; NaN for no values.
pub fn bootstrap_median_interval(
    xs: &[f64],
    level: f64,
    resamples: usize,
    mut index: impl FnMut(usize) -> usize,
) -> (f64, f64) {
    if xs.is_empty() || resamples == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mut medians = Vec::with_capacity(resamples);
    let mut sample = vec![0.0; xs.len()];
    for _ in 0..resamples {
        for v in sample.iter_mut() {
            *v = xs[index(xs.len()).min(xs.len() - 1)];
        }
        medians.push(median(&sample));
    }
    let m = sorted(&medians);
    (
        quantile_sorted(&m, (1.0 - level) / 2.0),
        quantile_sorted(&m, (1.0 + level) / 2.0),
    )
}

#[cfg(test)]
mod paired_tests {
    use super::*;

    /// The worked example of Wilcoxon's test in Hollander, Wolfe and Chicken, *Nonparametric
    /// Statistical Methods* (3rd ed., Example 3.1, Hamilton depression scale, 9 patients):
    /// differences (after − before) whose `T+` of the positive ones is 5, exact one-sided
    /// p = 0.020, so two-sided 0.039.
    #[test]
    #[allow(clippy::approx_constant)] // 3.14 is a patient's score, not π
    fn the_signed_rank_test_matches_a_published_example() {
        let before = [1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30];
        let after = [0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.06, 3.14, 1.29];
        let d: Vec<f64> = after.iter().zip(&before).map(|(a, b)| a - b).collect();
        let t = signed_rank(&d);
        assert_eq!((t.n, t.w_plus, t.w_minus), (9, 5.0, 40.0));
        // 2^9 = 512 sign assignments, 10 of them with W+ <= 5
        assert!((t.p_two_sided - 2.0 * 10.0 / 512.0).abs() < 1e-12, "{t:?}");
        assert!((t.effect - (5.0 - 40.0) / 45.0).abs() < 1e-12);
    }

    #[test]
    fn ties_get_mean_ranks_and_zeros_are_left_out() {
        // |d| = 1, 1, 2, 3 (a zero left out): ranks 1.5, 1.5, 3, 4
        let t = signed_rank(&[1.0, -1.0, 0.0, 2.0, -3.0]);
        assert_eq!((t.n, t.w_plus, t.w_minus), (4, 4.5, 5.5));
        let none = signed_rank(&[0.0, 0.0]);
        assert_eq!((none.n, none.p_two_sided), (0, 1.0));
    }

    #[test]
    fn a_bootstrap_of_one_value_is_that_value() {
        let mut k = 0usize;
        let (lo, hi) = bootstrap_median_interval(&[2.5], 0.95, 100, |n| {
            k += 1;
            k % n
        });
        assert_eq!((lo, hi), (2.5, 2.5));
        let (lo, hi) = bootstrap_median_interval(&[1.0, 2.0, 3.0], 0.95, 300, |n| {
            k = (k * 7 + 3) % 101;
            k % n
        });
        assert!(lo >= 1.0 && hi <= 3.0 && lo <= hi);
    }
}
