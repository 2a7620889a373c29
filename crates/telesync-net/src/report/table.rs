//! A CSV of numbers with a header line, as the robot and the controller nodes write their
//! per-tick logs; a last partial row (a node killed mid-line) is dropped, any other bad row is
//! an error that names its line.

use std::path::Path;

use anyhow::{bail, Context, Result};

/// A CSV of numbers with a header line.
pub struct Table {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let mut lines = text.lines();
        let columns: Vec<String> = lines
            .next()
            .with_context(|| format!("{}: empty", path.display()))?
            .split(',')
            .map(str::to_string)
            .collect();
        let mut rows = Vec::new();
        for (i, line) in lines.enumerate() {
            let row: Result<Vec<f64>, _> = line.split(',').map(str::parse::<f64>).collect();
            match row {
                Ok(r) if r.len() == columns.len() => rows.push(r),
                // A node killed mid-line leaves a last partial row: it is not used.
                _ => {
                    if i + 2 < text.lines().count() {
                        bail!(
                            "{}:{}: expected {} numbers",
                            path.display(),
                            i + 2,
                            columns.len()
                        );
                    }
                }
            }
        }
        Ok(Self { columns, rows })
    }

    /// Index of column `name`.
    pub fn col(&self, name: &str) -> Result<usize> {
        self.columns
            .iter()
            .position(|c| c == name)
            .with_context(|| format!("no column {name}"))
    }
}
