//! What the figures draw: one run's time series and snapshots of the arm.

/// One run's time series, as the figures need them.
#[derive(Debug, Clone, Default)]
pub struct RunSeries {
    pub label: String,
    /// Time (s).
    pub t: Vec<f64>,
    /// Slave target (m, task x-y).
    pub target: Vec<[f64; 2]>,
    /// Slave tool (m).
    pub tool: Vec<[f64; 2]>,
    /// Error target − tool (m).
    pub error: Vec<[f64; 2]>,
    /// Joint angles (rad), one vector per joint.
    pub q: Vec<Vec<f64>>,
    /// The arm and obstacle at this run's closest approach.
    pub closest: Option<Configuration>,
    /// Snapshots at a fixed interval, for the animation.
    pub frames: Vec<Configuration>,
}

/// A snapshot of the arm and the obstacles.
#[derive(Debug, Clone, Default)]
pub struct Configuration {
    pub t: f64,
    /// Base, every joint and the tool (m, x-y), in chain order.
    pub chain: Vec<[f64; 2]>,
    /// Obstacle centres and radii (m).
    pub obstacles: Vec<([f64; 2], f64)>,
    /// The smallest link clearance at that time (m) and the link (1-based).
    pub clearance: f64,
    pub link: usize,
}
