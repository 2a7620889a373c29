//! Each node's event log: one CSV line per transition or fault, with the scenario time and the
//! cause, flushed at once so that a node that is killed leaves every event it had logged.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::{Context, Result};

/// A node's event log (`time_s,event,detail`); without a file it writes to standard error.
pub struct EventLog {
    role: &'static str,
    file: Option<BufWriter<File>>,
}

impl EventLog {
    /// Logs of `role` into `path` (created), or to standard error with `None`.
    pub fn create(role: &'static str, path: Option<&Path>) -> Result<Self> {
        let file = match path {
            Some(p) => {
                let mut f = BufWriter::new(
                    File::create(p).with_context(|| format!("cannot create {}", p.display()))?,
                );
                writeln!(f, "time_s,event,detail")?;
                f.flush()?;
                Some(f)
            }
            None => None,
        };
        Ok(Self { role, file })
    }

    /// One event at scenario time `t` (s). Commas in `detail` become semicolons.
    pub fn event(&mut self, t: f64, event: &str, detail: &str) {
        let detail = detail.replace(',', ";");
        match &mut self.file {
            Some(f) => {
                // An event that cannot be written is reported once on standard error; the node
                // goes on, its safety does not depend on the log.
                if writeln!(f, "{t:.6},{event},{detail}")
                    .and_then(|_| f.flush())
                    .is_err()
                {
                    eprintln!(
                        "{}: cannot write the event log: {event} at {t:.3} s",
                        self.role
                    );
                }
            }
            None => eprintln!("{} {t:.6} {event} {detail}", self.role),
        }
    }
}

/// Reads an event log back: (time, event, detail) rows.
pub fn read_events(path: &Path) -> Result<Vec<(f64, String, String)>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let mut parts = line.splitn(3, ',');
        let t = parts.next().unwrap_or("");
        let event = parts.next().unwrap_or("");
        let detail = parts.next().unwrap_or("");
        let t: f64 = t
            .parse()
            .with_context(|| format!("{}:{}: expected a time, got {t:?}", path.display(), i + 1))?;
        rows.push((t, event.to_string(), detail.to_string()));
    }
    Ok(rows)
}
