//! What a run may ask for. Each bound keeps a typed value from hanging the simulator or
//! exhausting memory (a 1 ps period asks for 3·10¹³ ticks; 10⁹ substeps never end), and each
//! error states it.

/// Longest run (s).
pub const MAX_DURATION_S: f64 = 3600.0;
/// Shortest and longest control period (s): 10 kHz to 10 Hz.
pub const PERIOD_S: (f64, f64) = (1e-4, 0.1);
/// Most control ticks in one run.
pub const MAX_TICKS: usize = 10_000_000;
/// Most plant integration steps per control period.
pub const MAX_SUBSTEPS: usize = 1000;
/// Most plant integration steps in one run (ticks × substeps).
pub const MAX_PLANT_STEPS: usize = 100_000_000;
/// Largest gravity component (m/s², ten g).
pub const MAX_GRAVITY: f64 = 98.1;

/// Number of control ticks of a run of `duration` at `period` (s).
pub fn ticks(duration: f64, period: f64) -> f64 {
    (duration / period).round()
}
