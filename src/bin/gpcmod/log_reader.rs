//! Streaming reader for logged machine data (CSV with a header row), with
//! errors that name the file, line and column.

use crate::cli_error::{CliError, Result};
use std::cell::RefCell;
use std::collections::VecDeque;
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The file as the CSV parser reads it, noting where each line starts: a
/// line ends at "\n", "\r\n" or a lone "\r" (the parser takes all three
/// as row ends, but its own line count sees only "\n").
struct LineStarts {
    file: File,
    /// Bytes handed to the parser so far.
    offset: u64,
    /// The last byte handed over was a "\r" (a "\n" next is part of its line end).
    after_cr: bool,
    /// Offsets of the line starts handed over and not yet passed by a row.
    starts: RefCell<VecDeque<u64>>,
}

impl Read for LineStarts {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.file.read(buf)?;
        let mut starts = self.starts.borrow_mut();
        for (i, &b) in buf[..n].iter().enumerate() {
            // A "\r\n" line end's next line is taken to start at its "\n":
            // the parser places a row after one there.
            let at = self.offset + i as u64;
            if b == b'\r' || (b == b'\n' && !self.after_cr) {
                starts.push_back(at + 1);
            }
            self.after_cr = b == b'\r';
        }
        self.offset += n as u64;
        Ok(n)
    }
}

/// A log opened for streaming: the selected columns are returned per row as
/// numbers, in the order asked.
pub struct LogReader {
    path: PathBuf,
    reader: csv::Reader<LineStarts>,
    indices: Vec<usize>,
    names: Vec<String>,
    width: usize,
    record: csv::StringRecord,
    line: u64,
    /// Line starts before the current row.
    lines_passed: u64,
}

impl LogReader {
    /// Opens `path` and locates `columns` by header name.
    pub fn open(path: &Path, delimiter: u8, columns: &[String]) -> Result<Self> {
        // A FIFO or a device would block or never end.
        let meta = std::fs::metadata(path).map_err(|e| CliError::io(path, e))?;
        if !meta.is_file() {
            return Err(CliError(format!(
                "{}: not a regular file (a folder, a FIFO or a device)",
                path.display()
            )));
        }
        let file = File::open(path).map_err(|e| CliError::io(path, e))?;
        let file = LineStarts {
            file,
            offset: 0,
            after_cr: false,
            starts: RefCell::new(VecDeque::new()),
        };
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
        let mut by_name = std::collections::HashMap::with_capacity(header.len());
        for (i, h) in header.iter().enumerate() {
            if let Some(j) = by_name.insert(h.as_str(), i) {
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
            let i = *by_name.get(c.as_str()).ok_or_else(|| {
                const SHOWN: usize = 20;
                let more = match header.len().saturating_sub(SHOWN) {
                    0 => String::new(),
                    n => format!(" and {n} more"),
                };
                CliError(format!(
                    "{}:1: no column `{c}`; the header has: {}{more}{}",
                    path.display(),
                    header[..header.len().min(SHOWN)].join(", "),
                    other_delimiter_hint(&header, delimiter)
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
            lines_passed: 0,
        })
    }

    /// The line (from 1) of the byte at `offset`, which must not lie
    /// before the last one asked for.
    fn line_at(&mut self, offset: u64) -> u64 {
        let mut starts = self.reader.get_ref().starts.borrow_mut();
        while starts.front().is_some_and(|&s| s <= offset) {
            starts.pop_front();
            self.lines_passed += 1;
        }
        1 + self.lines_passed
    }

    /// Reads the next row and checks its shape, leaving its values
    /// unparsed (see [`LogReader::value`]); `None` at the end of the file.
    pub fn next_record(&mut self) -> Result<Option<u64>> {
        let read = self.reader.read_record(&mut self.record);
        let more = match read {
            Ok(more) => more,
            Err(e) => {
                let line = match e.position() {
                    Some(p) => self.line_at(p.byte()),
                    None => self.line + 1,
                };
                return Err(CliError(format!("{}:{line}: {e}", self.path.display())));
            }
        };
        if !more {
            return Ok(None);
        }
        self.line = match self.record.position() {
            Some(p) => self.line_at(p.byte()),
            None => self.line + 1,
        };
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
            let hint = if field.replacen(',', ".", 1).parse::<f64>().is_ok() {
                " (a decimal comma: the log's numbers must use a decimal point)"
            } else {
                ""
            };
            CliError(format!(
                "{}:{}:{col}: column `{name}`: `{field}` is not a number{hint}",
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

/// A hint for a header read as one column that another common delimiter
/// would split: " (it looks delimited by `;`: pass --delimiter ';')".
fn other_delimiter_hint(header: &[String], delimiter: u8) -> String {
    let [only] = header else {
        return String::new();
    };
    [b';', b'\t', b'|', b',']
        .into_iter()
        .filter(|&d| d != delimiter)
        .find(|&d| only.as_bytes().contains(&d))
        .map(|d| match d {
            b'\t' => " (it looks delimited by tabs: pass a tab as --delimiter, in bash \
                       --delimiter $'\\t')"
                .to_string(),
            d => {
                let d = char::from(d);
                format!(" (it looks delimited by `{d}`: pass --delimiter '{d}')")
            }
        })
        .unwrap_or_default()
}
