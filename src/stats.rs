//! Order statistics: the one definition of a percentile behind every table, so that a median
//! printed by the sweep, the demo and the benchmarks means the same thing.

/// The `p` quantile (0..=1) of `values` by the nearest rank, the sorted value at (n − 1) p
/// rounded; NaN for no values.
pub fn percentile(values: &[f64], p: f64) -> f64 {
    percentiles(values, [p])[0]
}

/// Several quantiles of `values` by the nearest rank, as [`percentile`] gives each, sorting once.
pub fn percentiles<const K: usize>(values: &[f64], ps: [f64; K]) -> [f64; K] {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    ps.map(|p| match sorted.len() {
        0 => f64::NAN,
        n => sorted[((n - 1) as f64 * p).round() as usize],
    })
}

/// The median by the nearest rank (of an even count, the upper of the two middle values).
pub fn median(values: &[f64]) -> f64 {
    percentile(values, 0.5)
}

/// Median and 99th percentile of `values`, the pair every latency is reported as.
pub fn median_p99(values: &[f64]) -> (f64, f64) {
    let [median, p99] = percentiles(values, [0.5, 0.99]);
    (median, p99)
}

/// The mean of `values` and its standard error (the sample standard deviation over √n), the
/// pair a test of a mean against its spread needs; `None` for fewer than two values, whose
/// spread is unknown.
pub fn mean_and_standard_error(values: &[f64]) -> Option<(f64, f64)> {
    if values.len() < 2 {
        return None;
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let variance = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    Some((mean, (variance / n).sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_percentile_is_the_nearest_rank() {
        let v: Vec<f64> = (1..=101).rev().map(f64::from).collect();
        assert_eq!(median_p99(&v), (51.0, 100.0));
        assert_eq!(percentile(&[1.0, 2.0, 3.0, 4.0], 0.5), 3.0);
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(percentile(&[5.0], 0.99), 5.0);
        assert!(percentile(&[], 0.5).is_nan());
        assert_eq!(percentiles(&v, [0.5, 0.99, 1.0]), [51.0, 100.0, 101.0]);
    }

    #[test]
    fn the_mean_and_its_standard_error() {
        assert_eq!(mean_and_standard_error(&[1.0]), None);
        let (mean, se) = mean_and_standard_error(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(mean, 2.5);
        assert!((se - (5.0f64 / 3.0 / 4.0).sqrt()).abs() < 1e-15);
    }
}
