//! Streaming reader for logged machine data (CSV with a header row), with
//! errors that name the file, line and column.

use crate::cli_error::{CliError, Result};
use std::fs::File;
use std::path::{Path, PathBuf};

/// A log opened for streaming: the selected columns are returned per row as
/// numbers, in the order asked.
pub struct LogReader {
    path: PathBuf,
    reader: csv::Reader<File>,
    indices: Vec<usize>,
    names: Vec<String>,
    width: usize,
    record: csv::StringRecord,
    line: u64,
}

impl LogReader {
    /// Opens `path` and locates `columns` by header name.
    pub fn open(path: &Path, delimiter: u8, columns: &[String]) -> Result<Self> {
        let file = File::open(path).map_err(|e| CliError::io(path, e))?;
        let mut reader = csv::ReaderBuilder::new()
            .delimiter(delimiter)
            .flexible(true)
            .has_headers(true)
            .from_reader(file);
        let headers = reader
            .headers()
            .map_err(|e| {
                CliError(format!(
                    "{}: cannot read the header row: {e}",
                    path.display()
                ))
            })?
            .clone();
        let header: Vec<String> = headers
            .iter()
            .enumerate()
            .map(|(i, h)| {
                if i == 0 {
                    h.trim_start_matches('\u{feff}').trim().to_string()
                } else {
                    h.trim().to_string()
                }
            })
            .collect();
        if header.iter().all(|h| h.is_empty()) {
            return Err(CliError(format!("{}:1: empty header row", path.display())));
        }
        for (i, h) in header.iter().enumerate() {
            if let Some(j) = header[..i].iter().position(|g| g == h) {
                return Err(CliError(format!(
                    "{}:1: duplicate column `{h}` (columns {} and {})",
                    path.display(),
                    j + 1,
                    i + 1
                )));
            }
        }
        let mut indices = vec![];
        for c in columns {
            let i = header.iter().position(|h| h == c).ok_or_else(|| {
                CliError(format!(
                    "{}:1: no column `{c}`; the header has: {}",
                    path.display(),
                    header.join(", ")
                ))
            })?;
            indices.push(i);
        }
        Ok(LogReader {
            path: path.to_path_buf(),
            reader,
            indices,
            names: columns.to_vec(),
            width: header.len(),
            record: csv::StringRecord::new(),
            line: 1,
        })
    }

    /// Reads the next row and checks its shape, leaving its values
    /// unparsed (see [`LogReader::value`]); `None` at the end of the file.
    pub fn next_record(&mut self) -> Result<Option<u64>> {
        let more = self.reader.read_record(&mut self.record).map_err(|e| {
            let line = e.position().map_or(self.line + 1, |p| p.line());
            CliError(format!("{}:{line}: {e}", self.path.display()))
        })?;
        if !more {
            return Ok(None);
        }
        self.line = self.record.position().map_or(self.line + 1, |p| p.line());
        if self.record.len() != self.width {
            return Err(CliError(format!(
                "{}:{}: ragged row: {} fields, the header has {}",
                self.path.display(),
                self.line,
                self.record.len(),
                self.width
            )));
        }
        Ok(Some(self.line))
    }

    /// The current row's value of the `k`-th selected column: a finite
    /// number, or an error naming the line and column.
    pub fn value(&self, k: usize) -> Result<f64> {
        let (i, name) = (self.indices[k], &self.names[k]);
        let field = self.record.get(i).unwrap_or("").trim();
        let col = i + 1;
        if field.is_empty() {
            return Err(CliError(format!(
                "{}:{}:{col}: column `{name}` is empty",
                self.path.display(),
                self.line
            )));
        }
        let v: f64 = field.parse().map_err(|_| {
            CliError(format!(
                "{}:{}:{col}: column `{name}`: `{field}` is not a number",
                self.path.display(),
                self.line
            ))
        })?;
        if !v.is_finite() {
            return Err(CliError(format!(
                "{}:{}:{col}: column `{name}` is {field} (not finite)",
                self.path.display(),
                self.line
            )));
        }
        Ok(v)
    }

    /// Bytes consumed so far (for progress reporting).
    pub fn bytes_read(&self) -> u64 {
        self.reader.position().byte()
    }
}
