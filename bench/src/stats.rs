//! Percentiles of a sample of durations.

/// Summary of a sample, in microseconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dist {
    /// Number of values.
    pub count: usize,
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest value.
    pub max: f64,
    /// Mean.
    pub mean: f64,
}

/// The summary of `values` (nearest-rank percentiles), `None` when empty.
pub fn dist(mut values: Vec<f64>) -> Option<Dist> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let rank = |q: f64| {
        let i = (q * values.len() as f64).ceil() as usize;
        values[i.clamp(1, values.len()) - 1]
    };
    Some(Dist {
        count: values.len(),
        p50: rank(0.50),
        p99: rank(0.99),
        max: values[values.len() - 1],
        mean: values.iter().sum::<f64>() / values.len() as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles() {
        let d = dist((1..=100).map(f64::from).collect()).unwrap();
        assert_eq!((d.count, d.p50, d.p99, d.max), (100, 50.0, 99.0, 100.0));
        assert!((d.mean - 50.5).abs() < 1e-12);
        assert_eq!(dist(vec![7.0]).unwrap().p99, 7.0);
        assert!(dist(Vec::new()).is_none());
    }
}
