//! The per-tick CSV log, written in whole rows so that a run stopped midway leaves complete rows.
//!
//! Rows are formatted into a buffer that only ever holds whole rows, and the buffer is written
//! at once. If a write fails (a full disk), the file is cut back to the end of the last write
//! that succeeded, so that it still ends on a whole row. A SIGKILL that lands inside a write can
//! still cut it short at a page boundary of the file (Linux checks for a fatal signal between
//! pages): the rows before are whole, the last one may not be.

use std::fs::File;
use std::io::{self, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use telesync_sim::{LogColumns, TickRecord};

/// Where a log's bytes go: a file that can be cut back to a length.
pub trait RowSink: Write {
    /// Cuts the sink back to its first `len` bytes and continues writing from there.
    fn truncate_to(&mut self, len: u64) -> io::Result<()>;
    /// Makes what was written durable.
    fn sync(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl RowSink for File {
    fn truncate_to(&mut self, len: u64) -> io::Result<()> {
        self.set_len(len)?;
        self.seek(SeekFrom::Start(len)).map(|_| ())
    }

    fn sync(&mut self) -> io::Result<()> {
        self.sync_all()
    }
}

/// A CSV file of tick records. Rows are formatted into a buffer and written whole, 64 KiB at a
/// time; `finish` writes the rest.
pub struct CsvLog<W: RowSink = File> {
    path: PathBuf,
    file: W,
    buffer: String,
    columns: LogColumns,
    /// Bytes of whole rows known written.
    committed: u64,
}

impl CsvLog<File> {
    /// Creates the file and writes the header for n joints, the task axes and k obstacles.
    pub fn create(path: &Path, n: usize, task_axes: &[usize], obstacles: usize) -> Result<Self> {
        let file =
            File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        Ok(Self::new(file, path, n, task_axes, obstacles))
    }
}

impl<W: RowSink> CsvLog<W> {
    /// A log into `file` (named `path` in errors) for n joints, the task axes and k obstacles.
    pub fn new(file: W, path: &Path, n: usize, task_axes: &[usize], obstacles: usize) -> Self {
        let columns = LogColumns::new(n, task_axes, obstacles);
        let mut buffer = String::with_capacity(1 << 17);
        buffer.push_str(&columns.names().join(","));
        buffer.push('\n');
        Self {
            path: path.to_path_buf(),
            file,
            buffer,
            columns,
            committed: 0,
        }
    }

    /// Appends one tick (the columns of [`LogColumns`]; an empty cell where there is no value).
    ///
    /// Numbers are written in their shortest form that reads back to the same f64 (`zmij`, the
    /// formatter serde_json uses); `inf` and `NaN` as `Display` writes them.
    pub fn row(&mut self, r: &TickRecord) -> Result<()> {
        let b = &mut self.buffer;
        let mut first = true;
        let mut number = zmij::Buffer::new();
        self.columns.values(r, |x| {
            if !std::mem::take(&mut first) {
                b.push(',');
            }
            if let Some(x) = x {
                b.push_str(number.format(x));
            }
        });
        b.push('\n');
        if self.buffer.len() >= 1 << 16 {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes the buffered rows; on a failed write, cuts the file back to its last whole row.
    fn flush(&mut self) -> Result<()> {
        let written = self
            .file
            .write_all(self.buffer.as_bytes())
            .and_then(|()| self.file.flush());
        if let Err(e) = written {
            let cut = self.file.truncate_to(self.committed);
            return Err(anyhow::Error::new(e)).with_context(|| match cut {
                Ok(()) => format!(
                    "cannot write {} (kept its {} bytes of whole rows)",
                    self.path.display(),
                    self.committed
                ),
                Err(c) => format!(
                    "cannot write {}, nor cut it back to its last whole row ({c})",
                    self.path.display()
                ),
            });
        }
        self.committed += self.buffer.len() as u64;
        self.buffer.clear();
        Ok(())
    }

    /// Writes what is buffered and closes the file.
    pub fn finish(mut self) -> Result<()> {
        self.flush()?;
        self.file
            .sync()
            .with_context(|| format!("cannot write {}", self.path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// A disk that fills up after `capacity` bytes, accepting part of the write that overflows.
    struct SmallDisk {
        bytes: Vec<u8>,
        capacity: usize,
    }

    impl Write for SmallDisk {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            let room = self.capacity - self.bytes.len();
            if room == 0 {
                return Err(io::Error::new(io::ErrorKind::StorageFull, "disk full"));
            }
            let n = room.min(buf.len());
            self.bytes.extend_from_slice(&buf[..n]);
            Ok(n)
        }

        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    impl RowSink for SmallDisk {
        fn truncate_to(&mut self, len: u64) -> io::Result<()> {
            self.bytes.truncate(len as usize);
            Ok(())
        }
    }

    #[test]
    fn a_full_disk_leaves_the_log_on_a_whole_row() {
        let disk = SmallDisk {
            bytes: Vec::new(),
            capacity: 300_000,
        };
        let mut log = CsvLog::new(disk, Path::new("log.csv"), 3, &[0, 1], 1);
        let (q, e) = ([0.1, -0.2, 0.3], [1e-3, -2e-3]);
        let truth = [(Vector3::new(-0.3, -0.28, 0.0), 0.02)];
        let mut failed = None;
        for k in 0..10_000 {
            let record = TickRecord {
                t: k as f64 * 0.002,
                q: &q,
                v: &q,
                target: &e,
                tool: &e,
                error: &e,
                tau: &q,
                tau_o: &q,
                measured: &[],
                truth: &truth,
                clearance: &q,
                objective: 0.5,
            };
            if let Err(error) = log.row(&record) {
                failed = Some(format!("{error:#}"));
                break;
            }
        }
        let message = failed.expect("the disk fills up");
        assert!(message.contains("disk full"), "{message}");
        let text = String::from_utf8(log.file.bytes.clone()).unwrap();
        assert!(text.len() > 100_000 && text.len() < 300_000);
        assert!(text.ends_with('\n'), "the log ends on a whole row");
        let mut lines = text.lines();
        let columns = lines.next().unwrap().split(',').count();
        assert!(lines.all(|l| l.split(',').count() == columns));
        println!(
            "full disk at 300 000 bytes: the log kept {} bytes of whole rows",
            text.len()
        );
    }

    /// A memory sink, for reading rows back.
    impl RowSink for Vec<u8> {
        fn truncate_to(&mut self, len: u64) -> io::Result<()> {
            self.truncate(len as usize);
            Ok(())
        }
    }

    #[test]
    fn every_cell_reads_back_to_the_number_logged() {
        let q = [0.1, -1.0 / 3.0, 2.5e-17];
        let v = [-7.25e12, f64::MIN_POSITIVE, -0.0];
        let e = [1e-3, -2.000000000000001e-3];
        let clearance = [f64::INFINITY, -f64::INFINITY, 0.07];
        let truth = [(Vector3::new(-0.3, -0.28, 0.0), 0.02)];
        let record = TickRecord {
            t: 0.006,
            q: &q,
            v: &v,
            target: &e,
            tool: &e,
            error: &e,
            tau: &q,
            tau_o: &v,
            measured: &[],
            truth: &truth,
            clearance: &clearance,
            objective: f64::NAN,
        };
        let mut log = CsvLog::new(Vec::new(), Path::new("log.csv"), 3, &[0, 1], 1);
        log.row(&record).unwrap();
        log.flush().unwrap();
        let text = String::from_utf8(log.file.clone()).unwrap();
        let row = text.lines().nth(1).unwrap();
        let mut expected = vec![record.t];
        for list in [&q[..], &v, &e, &e, &e, &q, &v] {
            expected.extend_from_slice(list);
        }
        let cells: Vec<&str> = row.split(',').collect();
        // t, 7 lists, two empty measured cells, the true obstacle, clearances, objective.
        assert_eq!(cells.len(), expected.len() + 4 + 3 + 1, "{row}");
        let number = |cell: &str| cell.parse::<f64>().unwrap();
        for (cell, x) in cells.iter().zip(&expected) {
            assert_eq!(number(cell).to_bits(), x.to_bits(), "{cell} for {x:e}");
        }
        let rest = &cells[expected.len()..];
        assert_eq!(&rest[..2], &["", ""], "no measurement: empty cells");
        assert_eq!((number(rest[2]), number(rest[3])), (-0.3, -0.28));
        for (cell, x) in rest[4..7].iter().zip(&clearance) {
            assert_eq!(number(cell), *x, "{cell}");
        }
        assert!(number(rest[7]).is_nan());
    }
}
