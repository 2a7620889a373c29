//! Small statistics helpers: seeded Gaussian noise and percentiles.

/// The seeded noise source, shared with the camera crates (`telesync_core::sensing`).
pub use telesync_core::sensing::Gaussian;

/// The p-th percentile (0–100) of `values` by nearest rank, found by selection in O(len) (a
/// run's summary takes two of one step time per tick); reorders them. NaN for none.
pub fn percentile(values: &mut [f64], p: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let rank = nearest_rank(values.len(), p);
    *values.select_nth_unstable_by(rank, |a, b| a.total_cmp(b)).1
}

/// The index, in sorted order, of the p-th percentile of `len` values by nearest rank.
fn nearest_rank(len: usize, p: f64) -> usize {
    let rank = ((p / 100.0) * len as f64).ceil() as usize;
    rank.clamp(1, len) - 1
}

/// The largest of `values` in the order of [`f64::total_cmp`] (the last one sorted), NaN for
/// none.
pub fn largest(values: &[f64]) -> f64 {
    values
        .iter()
        .copied()
        .max_by(|a, b| a.total_cmp(b))
        .unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_by_selection_are_those_of_the_sorted_values() {
        let mut noise = Gaussian::new(7);
        for len in [1, 2, 3, 10, 99, 100, 101, 1000] {
            // Repeated values, as timings rounded to the clock's resolution are.
            let values: Vec<f64> = (0..len).map(|_| (noise.sample() * 4.0).round()).collect();
            let mut sorted = values.clone();
            sorted.sort_by(|a, b| a.total_cmp(b));
            for p in [0.0, 1.0, 50.0, 99.0, 100.0] {
                // Nearest rank: the ⌈p/100 · len⌉-th smallest, the first for p = 0.
                let rank = ((p / 100.0 * len as f64).ceil() as usize).max(1);
                let mut unsorted = values.clone();
                assert_eq!(
                    percentile(&mut unsorted, p).to_bits(),
                    sorted[rank - 1].to_bits(),
                    "p{p} of {len} values"
                );
            }
            assert_eq!(largest(&values), *sorted.last().unwrap());
        }
        assert!(percentile(&mut [], 50.0).is_nan());
        assert!(largest(&[]).is_nan());
    }
}
