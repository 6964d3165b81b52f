//! The run log: every logged signal of one run, held in memory column by column.
//!
//! [`RunLog`] is preallocated for the run's number of rows, so that [`RunLog::push_row`] never
//! allocates inside a control loop as long as the run stays within that capacity. At the end of a
//! run [`RunLog::write_csv`] writes it out atomically: a reader sees either no file (or the previous
//! one) or the complete new file, never a partial one. [`write_atomically`] is the same mechanism
//! for any other output (a `summary.json`, a plot).
//!
//! CSV format: one header row with the column names, then one row per sample; values are written in
//! Rust's shortest round-trip form (`{:?}` of `f64`: `0.1`, `1.0`, `-0.0`, `1e-7`, `NaN`, `inf`,
//! `-inf`), so parsing a field with `str::parse::<f64>` gives back the exact bits (except that
//! every NaN is written as `NaN`, losing its sign and payload). Header fields
//! containing a comma, a quote or a line break are quoted as in RFC 4180.

use std::fmt::Write as _;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use tdectl_files::temp::TempPath;

/// What can go wrong with a run log or an atomic write.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// A row passed to [`RunLog::push_row`] does not have one value per column.
    #[error("row has {got} values but the log has {expected} columns")]
    RowLength {
        /// The number of columns of the log.
        expected: usize,
        /// The number of values in the row.
        got: usize,
    },
    /// Two columns of a log have the same name.
    #[error("duplicate column name {column:?} in the run log")]
    DuplicateColumn {
        /// The repeated name.
        column: String,
    },
    /// Writing a file failed; nothing was left at `path` by this write.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file that was to be written.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: io::Error,
    },
}

/// An in-memory, column-oriented log of one run: `columns[j]` names the signal `data[j]`, and every
/// column has the same number of rows.
#[derive(Debug, Clone, PartialEq)]
pub struct RunLog {
    columns: Vec<String>,
    data: Vec<Vec<f64>>,
}

impl RunLog {
    /// A log with the given columns and room for `capacity_rows` rows before any allocation.
    ///
    /// A log with no columns holds no rows: it accepts empty rows and stays empty.
    ///
    /// # Panics
    /// If two columns have the same name (see [`RunLog::try_new`] for a non-panicking version).
    pub fn new(columns: Vec<String>, capacity_rows: usize) -> Self {
        match Self::try_new(columns, capacity_rows) {
            Ok(log) => log,
            Err(e) => panic!("{e}"),
        }
    }

    /// Like [`RunLog::new`], but a repeated column name is an error naming that column.
    pub fn try_new(columns: Vec<String>, capacity_rows: usize) -> Result<Self, LogError> {
        for (i, name) in columns.iter().enumerate() {
            if columns[..i].contains(name) {
                return Err(LogError::DuplicateColumn { column: name.clone() });
            }
        }
        let data = columns.iter().map(|_| Vec::with_capacity(capacity_rows)).collect();
        Ok(Self { columns, data })
    }

    /// Appends one row, one value per column in column order.
    ///
    /// Does not allocate while [`len`](Self::len) < [`capacity`](Self::capacity); past the capacity
    /// the columns grow (and allocate) as a `Vec` does. A row of the wrong length is an error and
    /// leaves the log unchanged.
    pub fn push_row(&mut self, row: &[f64]) -> Result<(), LogError> {
        if row.len() != self.columns.len() {
            return Err(LogError::RowLength { expected: self.columns.len(), got: row.len() });
        }
        for (col, &v) in self.data.iter_mut().zip(row) {
            col.push(v);
        }
        Ok(())
    }

    /// The column names, in order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// The values of the column called `name`, one per row, or `None` if there is no such column.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        let j = self.columns.iter().position(|c| c == name)?;
        Some(&self.data[j])
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.data.first().map_or(0, Vec::len)
    }

    /// Whether the log has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// How many rows the log holds without allocating.
    pub fn capacity(&self) -> usize {
        self.data.iter().map(Vec::capacity).min().unwrap_or(0)
    }

    /// Keeps the first `rows` rows (no-op if the log is shorter); the capacity is kept.
    pub fn truncate(&mut self, rows: usize) {
        for col in &mut self.data {
            col.truncate(rows);
        }
    }

    /// Removes every row; the capacity is kept.
    pub fn clear(&mut self) {
        self.truncate(0);
    }

    /// Reads a log written by [`write_csv`](Self::write_csv) (header of plain names, numeric
    /// cells); errors name the file, line and column.
    pub fn read_csv(path: &Path) -> Result<Self, String> {
        let text = tdectl_files::read_to_string(path, tdectl_files::Limit::Log)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let mut lines = text.lines();
        let header = lines.next().ok_or_else(|| format!("{}: empty file", path.display()))?;
        let columns: Vec<String> = header.split(',').map(|c| c.trim_matches('"').to_string()).collect();
        let mut log = Self::try_new(columns.clone(), 0).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut row = Vec::with_capacity(columns.len());
        for (k, line) in lines.enumerate() {
            row.clear();
            for (j, cell) in line.split(',').enumerate() {
                let v: f64 = cell.trim().parse().map_err(|_| {
                    format!(
                        "{}: line {}, column {} ({}): '{cell}' is not a number",
                        path.display(),
                        k + 2,
                        j + 1,
                        columns.get(j).map_or("?", |c| c.as_str())
                    )
                })?;
                row.push(v);
            }
            log.push_row(&row).map_err(|e| format!("{}: line {}: {e}", path.display(), k + 2))?;
        }
        Ok(log)
    }

    /// Writes the log as CSV (see the module documentation for the format) to `path`, atomically:
    /// through a temporary file in the same directory, renamed onto `path` once complete.
    pub fn write_csv(&self, path: &Path) -> Result<(), LogError> {
        write_atomically_with(path, |w| self.write_csv_to(w))
    }

    /// Writes the log as CSV to any writer (not atomic; [`write_csv`](Self::write_csv) is).
    pub fn write_csv_to(&self, w: &mut dyn Write) -> io::Result<()> {
        let mut w = BufWriter::with_capacity(1 << 16, w);
        for (j, name) in self.columns.iter().enumerate() {
            if j > 0 {
                w.write_all(b",")?;
            }
            write_csv_field(&mut w, name)?;
        }
        w.write_all(b"\n")?;
        let mut line = String::with_capacity(self.columns.len() * 24);
        for i in 0..self.len() {
            line.clear();
            for (j, col) in self.data.iter().enumerate() {
                if j > 0 {
                    line.push(',');
                }
                // `{:?}` of f64 is the shortest string that parses back to the same bits.
                let _ = write!(line, "{:?}", col[i]);
            }
            line.push('\n');
            w.write_all(line.as_bytes())?;
        }
        w.flush()
    }
}

fn write_csv_field(w: &mut impl Write, field: &str) -> io::Result<()> {
    if field.contains([',', '"', '\n', '\r']) {
        write!(w, "\"{}\"", field.replace('"', "\"\""))
    } else {
        w.write_all(field.as_bytes())
    }
}

/// Writes `bytes` to `path` atomically: into a new temporary file in the same directory, flushed to
/// disk, then renamed onto `path` (replacing any existing file). On any error the temporary file is
/// removed and `path` is left as it was.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), LogError> {
    write_atomically_with(path, |w| w.write_all(bytes))
}

/// Like [`write_atomically`], with the content produced by `write` (which may stream it).
pub fn write_atomically_with(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<(), LogError> {
    let err = |source| LogError::Io { path: path.to_path_buf(), source };
    let file_name = path
        .file_name()
        .ok_or_else(|| err(io::Error::new(io::ErrorKind::InvalidInput, "the path names no file")))?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let (file, tmp) = create_temp_beside(dir, file_name).map_err(err)?;
    // Registered: removed on every early return, on a panic in `write`, and on a signal.
    let tmp = TempPath::register(tmp);
    let result = (|| {
        let mut file = file;
        write(&mut file)?;
        file.sync_all()?;
        drop(file);
        fs::rename(tmp.path(), path)
    })();
    match result {
        Ok(()) => {
            tmp.keep();
            Ok(())
        }
        Err(e) => Err(err(e)),
    }
}

/// Creates a new, empty file `.<file_name>.<pid>.<n>.tmp` in `dir` that did not exist before.
fn create_temp_beside(dir: &Path, file_name: &std::ffi::OsStr) -> io::Result<(File, PathBuf)> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let mut name = std::ffi::OsString::from(".");
        name.push(file_name);
        name.push(format!(".{}.{n}.tmp", std::process::id()));
        let tmp = dir.join(name);
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => return Ok((f, tmp)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
}
