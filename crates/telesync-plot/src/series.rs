//! What the figures draw: one run's time series and snapshots of the arm, and how a run's ticks
//! are folded into them ([`SeriesFolder`], for `telesync run` and `telesync-net teleop` alike).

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

/// One tick of a run as the figures read it: task x-y of the target, tool and error (m, the
/// first two task coordinates), joint angles (rad), the clearance of each link (m).
pub struct TickRow<'a> {
    pub t: f64,
    pub q: &'a [f64],
    pub target: &'a [f64],
    pub tool: &'a [f64],
    pub error: &'a [f64],
    pub clearance: &'a [f64],
}

/// Folds a run's ticks, in time order, into its [`RunSeries`]: every
/// [`FIGURE_DECIMATION`](crate::FIGURE_DECIMATION)-th tick's values, a snapshot of the arm every
/// [`ANIMATION_INTERVAL`](crate::ANIMATION_INTERVAL) s, and the arm at the smallest clearance.
pub struct SeriesFolder {
    series: RunSeries,
    tick: usize,
    best: f64,
}

/// The first two entries of `v` (a 1-D task's y is 0).
fn xy(v: &[f64]) -> [f64; 2] {
    [
        v.first().copied().unwrap_or(f64::NAN),
        v.get(1).copied().unwrap_or(0.0),
    ]
}

impl SeriesFolder {
    /// An empty series labelled `label`, for an arm of `dof` joints.
    pub fn new(label: &str, dof: usize) -> Self {
        Self {
            series: RunSeries {
                label: label.to_string(),
                q: vec![Vec::new(); dof],
                ..Default::default()
            },
            tick: 0,
            best: f64::INFINITY,
        }
    }

    /// Adds the next tick. `arm` gives the arm's chain (base, joints, tool: m, x-y) and the
    /// obstacles (centre m, radius m) at `row.t`; it is called only for a tick that is kept as
    /// a snapshot or as the closest approach.
    pub fn push<F>(&mut self, row: &TickRow, arm: F)
    where
        F: FnOnce() -> (Vec<[f64; 2]>, Vec<([f64; 2], f64)>),
    {
        let s = &mut self.series;
        if self.tick.is_multiple_of(crate::FIGURE_DECIMATION) {
            s.t.push(row.t);
            s.target.push(xy(row.target));
            s.tool.push(xy(row.tool));
            s.error.push(xy(row.error));
            for (i, q) in row.q.iter().enumerate() {
                s.q[i].push(*q);
            }
        }
        self.tick += 1;
        let (link, clearance) =
            row.clearance
                .iter()
                .enumerate()
                .fold(
                    (0, f64::INFINITY),
                    |b, (i, &c)| if c < b.1 { (i, c) } else { b },
                );
        let snapshot = row.t + 1e-9 >= s.frames.len() as f64 * crate::ANIMATION_INTERVAL;
        if clearance < self.best || snapshot {
            let (chain, obstacles) = arm();
            let configuration = Configuration {
                t: row.t,
                chain,
                obstacles,
                clearance,
                link: link + 1,
            };
            if snapshot {
                s.frames.push(configuration.clone());
            }
            if clearance < self.best {
                self.best = clearance;
                s.closest = Some(configuration);
            }
        }
    }

    /// The series folded so far.
    pub fn finish(self) -> RunSeries {
        self.series
    }
}
