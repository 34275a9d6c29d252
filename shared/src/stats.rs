//! The statistics of every figure the project prints: quantiles with linear interpolation,
//! median and interquartile range, and the growth exponent of a log-log fit. One definition of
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
