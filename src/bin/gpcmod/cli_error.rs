//! The CLI's error: a message, printed as `error: …` with exit code 1.

use std::fmt;
use std::path::Path;

/// A CLI error message.
#[derive(Debug)]
pub struct CliError(pub String);

impl CliError {
    /// An I/O error on `path`.
    pub fn io(path: &Path, e: std::io::Error) -> Self {
        CliError(format!("{}: {e}", path.display()))
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl From<gpcmod::Error> for CliError {
    fn from(e: gpcmod::Error) -> Self {
        CliError(e.to_string())
    }
}

impl From<std::io::Error> for CliError {
    fn from(e: std::io::Error) -> Self {
        CliError(e.to_string())
    }
}

impl From<csv::Error> for CliError {
    fn from(e: csv::Error) -> Self {
        CliError(e.to_string())
    }
}

impl From<serde_json::Error> for CliError {
    fn from(e: serde_json::Error) -> Self {
        CliError(e.to_string())
    }
}

/// Result alias.
pub type Result<T> = std::result::Result<T, CliError>;
