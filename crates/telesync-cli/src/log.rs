//! The per-tick CSV log, written in whole rows so that a run stopped midway leaves complete rows.

use std::fmt::Write as _;
use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use telesync_sim::TickRecord;

/// A CSV file of tick records. Rows are formatted into a buffer and written whole, 64 KiB at a
/// time; `finish` writes the rest.
pub struct CsvLog {
    path: PathBuf,
    file: File,
    buffer: String,
    obstacles: usize,
}

const AXES: [&str; 3] = ["x", "y", "z"];

impl CsvLog {
    /// Creates the file and writes the header for n joints, the task axes and k obstacles.
    pub fn create(path: &Path, n: usize, task_axes: &[usize], obstacles: usize) -> Result<Self> {
        let file =
            File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        let mut header = String::from("t");
        let joints = |h: &mut String, name: &str| {
            for i in 1..=n {
                let _ = write!(h, ",{name}{i}");
            }
        };
        joints(&mut header, "q");
        joints(&mut header, "v");
        for name in ["target", "tool", "error"] {
            for &a in task_axes {
                let _ = write!(header, ",{name}_{}", AXES[a]);
            }
        }
        joints(&mut header, "tau");
        joints(&mut header, "tau_o");
        for k in 1..=obstacles {
            let _ = write!(header, ",obstacle{k}_measured_x,obstacle{k}_measured_y,obstacle{k}_true_x,obstacle{k}_true_y");
        }
        joints(&mut header, "clearance");
        header.push_str(",objective\n");
        let mut log = Self {
            path: path.to_path_buf(),
            file,
            buffer: String::with_capacity(1 << 17),
            obstacles,
        };
        log.buffer.push_str(&header);
        Ok(log)
    }

    /// Appends one tick. Measured obstacles are matched to the true ones by proximity; a true
    /// obstacle the camera does not see has empty measured cells.
    pub fn row(&mut self, r: &TickRecord) -> Result<()> {
        let b = &mut self.buffer;
        let _ = write!(b, "{}", r.t);
        for list in [r.q, r.v, r.target, r.tool, r.error, r.tau, r.tau_o] {
            for x in list {
                let _ = write!(b, ",{x}");
            }
        }
        for k in 0..self.obstacles {
            let truth = r.truth.get(k).map(|(p, _)| *p);
            let measured = truth.and_then(|p| {
                r.measured
                    .iter()
                    .min_by(|a, c| (a.position - p).norm().total_cmp(&(c.position - p).norm()))
            });
            match measured {
                Some(m) => {
                    let _ = write!(b, ",{},{}", m.position.x, m.position.y);
                }
                None => b.push_str(",,"),
            }
            match truth {
                Some(p) => {
                    let _ = write!(b, ",{},{}", p.x, p.y);
                }
                None => b.push_str(",,"),
            }
        }
        for x in r.clearance {
            let _ = write!(b, ",{x}");
        }
        let _ = writeln!(b, ",{}", r.objective);
        if self.buffer.len() >= 1 << 16 {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<()> {
        self.file
            .write_all(self.buffer.as_bytes())
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        self.buffer.clear();
        Ok(())
    }

    /// Writes what is buffered and closes the file.
    pub fn finish(mut self) -> Result<()> {
        self.flush()?;
        self.file.sync_all().ok();
        Ok(())
    }
}
