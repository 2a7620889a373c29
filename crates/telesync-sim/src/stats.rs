//! Small statistics helpers: seeded Gaussian noise and percentiles.

/// The seeded noise source, shared with the camera crates (`telesync_core::sensing`).
pub use telesync_core::sensing::Gaussian;

/// The p-th percentile (0–100) of `values` by nearest rank; sorts them. NaN for none.
pub fn percentile(values: &mut [f64], p: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(|a, b| a.total_cmp(b));
    let rank = ((p / 100.0) * values.len() as f64).ceil() as usize;
    values[rank.clamp(1, values.len()) - 1]
}
