//! File output that never leaves a half-written result behind.

use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::cli_error::{CliError, Result};

/// Several files written to temporary names and renamed into place only
/// when all of them are complete: a failure part-way leaves none of them,
/// nor the folders made for them.
#[derive(Default)]
pub struct Staged {
    files: Vec<(PathBuf, PathBuf)>,
    /// Folders this staging made, removed again if it is not committed.
    made: Vec<PathBuf>,
}

impl Staged {
    /// Writes the content of `path` to a temporary sibling.
    pub fn write(
        &mut self,
        path: &Path,
        fill: impl FnOnce(&mut dyn Write) -> Result<()>,
    ) -> Result<()> {
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let mut missing = dir;
        while !missing.exists() {
            self.made.push(missing.to_path_buf());
            match missing.parent() {
                Some(up) if !up.as_os_str().is_empty() => missing = up,
                _ => break,
            }
        }
        fs::create_dir_all(dir).map_err(|e| CliError::io(dir, e))?;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp: PathBuf = dir.join(format!(".{name}.{}.tmp", std::process::id()));
        let result = (|| {
            let file = fs::File::create(&tmp).map_err(|e| CliError::io(&tmp, e))?;
            let mut w = BufWriter::new(file);
            fill(&mut w)?;
            w.flush().map_err(|e| CliError::io(&tmp, e))?;
            Ok(())
        })();
        match result {
            Ok(()) => {
                self.files.push((tmp, path.to_path_buf()));
                Ok(())
            }
            Err(e) => {
                let _ = fs::remove_file(&tmp);
                Err(e)
            }
        }
    }

    /// Renames every staged file into place.
    pub fn commit(mut self) -> Result<()> {
        self.made.clear();
        for (tmp, path) in std::mem::take(&mut self.files) {
            fs::rename(&tmp, &path).map_err(|e| CliError::io(&path, e))?;
        }
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        for (tmp, _) in &self.files {
            let _ = fs::remove_file(tmp);
        }
        // The deepest first; a folder something else has written into stays.
        self.made
            .sort_by_key(|d| std::cmp::Reverse(d.components().count()));
        for d in &self.made {
            let _ = fs::remove_dir(d);
        }
    }
}

/// Refuses an output folder that cannot become one (it, or the nearest of
/// its ancestors that exists, is not a folder), before a long run rather
/// than after it.
pub fn check_out_dir(dir: &Path) -> Result<()> {
    let mut d = dir;
    loop {
        if d.exists() {
            return if d.is_dir() {
                Ok(())
            } else {
                Err(CliError(format!(
                    "--out {}: {} is not a folder",
                    dir.display(),
                    d.display()
                )))
            };
        }
        match d.parent() {
            Some(up) if !up.as_os_str().is_empty() => d = up,
            _ => return Ok(()),
        }
    }
}

/// Writes `path` through a temporary sibling and renames it into place, so
/// that an error part-way leaves no file at `path`.
pub fn write_atomic(path: &Path, fill: impl FnOnce(&mut dyn Write) -> Result<()>) -> Result<()> {
    let mut staged = Staged::default();
    staged.write(path, fill)?;
    staged.commit()
}

/// Writes to stdout. A closed pipe (`gpcmod … | head`) ends the program
/// quietly, as a Unix filter does; another write error ends it with a
/// message and a non-zero exit. Rust's `print!` panics on both.
pub fn stdout(args: std::fmt::Arguments<'_>) {
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(args).and_then(|()| out.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: writing to stdout: {e}");
        std::process::exit(1);
    }
}

/// `print!` through [`stdout`].
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::output::stdout(format_args!($($arg)*))
    };
}

/// `println!` through [`stdout`].
macro_rules! outln {
    () => {
        $crate::output::stdout(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::output::stdout(format_args!("{}\n", format_args!($($arg)*)))
    };
}
