//! File output that never leaves a half-written result behind.

use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

use crate::cli_error::{CliError, Result};

/// The temporary files and the folders of every [`Staged`] that is neither
/// committed nor dropped: what an interrupt removes before the program ends.
static PENDING: Mutex<Pending> = Mutex::new(Pending {
    files: Vec::new(),
    folders: Vec::new(),
});

struct Pending {
    files: Vec<PathBuf>,
    folders: Vec<PathBuf>,
}

impl Pending {
    fn lock() -> MutexGuard<'static, Pending> {
        // A panic elsewhere while the lock was held leaves the lists whole:
        // each change to them is a single push or retain.
        PENDING
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    fn forget(&mut self, files: &[PathBuf], folders: &[PathBuf]) {
        self.files.retain(|f| !files.contains(f));
        self.folders.retain(|d| !folders.contains(d));
    }
}

/// Removes `files`, then the `folders` that are empty, the deepest first.
fn remove(files: &[PathBuf], folders: &[PathBuf]) {
    for f in files {
        let _ = fs::remove_file(f);
    }
    let mut folders: Vec<&PathBuf> = folders.iter().collect();
    folders.sort_by_key(|d| std::cmp::Reverse(d.components().count()));
    for d in folders {
        // A folder something else has written into stays.
        let _ = fs::remove_dir(d);
    }
}

/// On SIGINT or SIGTERM, removes every partial output file and the
/// folders made for it, then ends the program by the signal itself, as it
/// would have ended without the handler (a shell sees status 128 + the
/// signal's number). A commit in progress completes first, so an interrupt
/// leaves either all of a result's files or none. A signal the program
/// started with ignored stays ignored: a shell runs a background job
/// (`gpcmod … &` in a script) with SIGINT ignored so that the terminal's
/// Ctrl-C does not stop it, and a handler would undo that.
pub fn remove_partial_output_on_interrupt() {
    #[cfg(unix)]
    {
        // Not SIGHUP: `nohup` ignores it for a run that should outlive its
        // terminal, and a handler would undo that.
        use signal_hook::consts::{SIGINT, SIGTERM};
        let ignored = inherited_ignored_signals();
        let handled: Vec<i32> = [SIGINT, SIGTERM]
            .into_iter()
            .filter(|&s| ignored & (1 << (s - 1)) == 0)
            .collect();
        if handled.is_empty() {
            return;
        }
        let Ok(mut signals) = signal_hook::iterator::Signals::new(handled) else {
            // Without the handler an interrupt ends the program as it would
            // have anyway; only the clean-up is lost.
            return;
        };
        std::thread::spawn(move || {
            if let Some(signal) = signals.forever().next() {
                let pending = Pending::lock();
                remove(&pending.files, &pending.folders);
                if !pending.files.is_empty() {
                    eprintln!("interrupted: partial output removed");
                }
                // The lock stays held: no staging starts after the clean-up.
                // Dying by the signal tells a parent shell or scheduler that
                // the run was stopped, not that it failed.
                let _ = signal_hook::low_level::emulate_default_handler(signal);
                std::process::exit(128 + signal);
            }
        });
    }
}

/// The signals this process started with ignored, as the kernel's mask
/// (bit s − 1 for signal s), read from `/proc/self/status`'s `SigIgn` line:
/// no system call needs `unsafe` for it. Where that file does not exist
/// (not Linux), none.
#[cfg(unix)]
fn inherited_ignored_signals() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|status| parse_ignored_signals(&status))
        .unwrap_or(0)
}

/// The `SigIgn` mask of a `/proc/PID/status` text.
#[cfg(unix)]
fn parse_ignored_signals(status: &str) -> Option<u64> {
    let mask = status
        .lines()
        .find_map(|line| line.strip_prefix("SigIgn:"))?;
    u64::from_str_radix(mask.trim(), 16).ok()
}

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
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if let Some(d) = not_a_folder(dir) {
            return Err(CliError(format!(
                "{}: {} is not a folder",
                path.display(),
                d.display()
            )));
        }
        let tmp: PathBuf = dir.join(format!(".{name}.{}.tmp", std::process::id()));
        // The folders and the empty file are made under the lock, so that an
        // interrupt removes all of them or finds none yet; the content is
        // written outside it.
        let file = {
            let mut pending = Pending::lock();
            let mut missing = dir;
            let mut made = Vec::new();
            while !missing.exists() {
                made.push(missing.to_path_buf());
                match missing.parent() {
                    Some(up) if !up.as_os_str().is_empty() => missing = up,
                    _ => break,
                }
            }
            pending.folders.extend(made.iter().cloned());
            self.made.extend(made);
            pending.files.push(tmp.clone());
            // The user's path in the message, not the temporary one's.
            let created = fs::create_dir_all(dir)
                .map_err(|e| CliError::io(dir, e))
                .and_then(|()| fs::File::create(&tmp).map_err(|e| CliError::io(path, e)));
            if created.is_err() {
                pending.forget(std::slice::from_ref(&tmp), &[]);
            }
            created?
        };
        let result = (|| {
            let mut w = BufWriter::new(file);
            fill(&mut w)?;
            w.flush().map_err(|e| CliError::io(path, e))?;
            Ok(())
        })()
        .map_err(|e: CliError| {
            // A write error from inside `fill` (a full disk, a file size
            // limit) names the file it was writing.
            let shown = path.display().to_string();
            if e.0.contains(&shown) {
                e
            } else {
                CliError(format!("{shown}: {}", e.0))
            }
        });
        match result {
            Ok(()) => {
                self.files.push((tmp, path.to_path_buf()));
                Ok(())
            }
            Err(e) => {
                let _ = fs::remove_file(&tmp);
                Pending::lock().forget(std::slice::from_ref(&tmp), &[]);
                Err(e)
            }
        }
    }

    /// Renames every staged file into place. An interrupt waits until all
    /// of them are. A target that is a folder is refused before any rename
    /// (the one failure a rename within a folder meets in practice), so a
    /// refused commit leaves the previous result as it was; a rename that
    /// fails after others (a disk error) leaves the files renamed so far.
    pub fn commit(mut self) -> Result<()> {
        if let Some((_, path)) = self.files.iter().find(|(_, path)| path.is_dir()) {
            return Err(CliError(format!(
                "{}: is a folder; the output file cannot replace it",
                path.display()
            )));
        }
        let mut pending = Pending::lock();
        let files = std::mem::take(&mut self.files);
        let made = std::mem::take(&mut self.made);
        let tmps: Vec<PathBuf> = files.iter().map(|(tmp, _)| tmp.clone()).collect();
        pending.forget(&tmps, &made);
        for (i, (tmp, path)) in files.iter().enumerate() {
            if let Err(e) = fs::rename(tmp, path) {
                // The files not yet in place are this commit's to remove,
                // and the folders made for them that are left empty. Those
                // renamed before stay: the previous files they replaced are
                // gone (a disk error part-way, which the folder check above
                // leaves as the only cause).
                let rest: Vec<PathBuf> = tmps[i..].to_vec();
                remove(&rest, &made);
                return Err(CliError::io(path, e));
            }
        }
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        let mut pending = Pending::lock();
        let tmps: Vec<PathBuf> = self.files.iter().map(|(tmp, _)| tmp.clone()).collect();
        remove(&tmps, &self.made);
        pending.forget(&tmps, &self.made);
    }
}

/// A private folder for files the program needs only while it runs (the
/// demo's unpacked FMU binary): removed with its files when dropped, on an
/// error part-way included, and by an interrupt.
pub struct Scratch {
    dir: PathBuf,
    files: Vec<PathBuf>,
}

impl Scratch {
    /// Makes `dir`, which must not exist yet (a folder already there may
    /// hold someone else's files).
    pub fn new(dir: PathBuf) -> Result<Self> {
        let mut pending = Pending::lock();
        fs::create_dir(&dir).map_err(|e| CliError::io(&dir, e))?;
        pending.folders.push(dir.clone());
        Ok(Self {
            dir,
            files: Vec::new(),
        })
    }

    /// The path of `name` in the folder, which the folder's removal takes
    /// with it.
    pub fn file(&mut self, name: &str) -> PathBuf {
        let path = self.dir.join(name);
        Pending::lock().files.push(path.clone());
        self.files.push(path.clone());
        path
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let mut pending = Pending::lock();
        let folders = [self.dir.clone()];
        remove(&self.files, &folders);
        pending.forget(&self.files, &folders);
    }
}

/// Refuses an output folder that cannot become one (it, or the nearest of
/// its ancestors that exists, is not a folder), before a long run rather
/// than after it.
pub fn check_out_dir(dir: &Path) -> Result<()> {
    not_a_folder(dir).map_or(Ok(()), |d| {
        Err(CliError(format!(
            "--out {}: {} is not a folder",
            dir.display(),
            d.display()
        )))
    })
}

/// The nearest of `dir` and its ancestors that exists, if it is not a
/// folder (so `dir` cannot be made).
fn not_a_folder(dir: &Path) -> Option<&Path> {
    let mut d = dir;
    loop {
        if d.exists() {
            return (!d.is_dir()).then_some(d);
        }
        match d.parent() {
            Some(up) if !up.as_os_str().is_empty() => d = up,
            _ => return None,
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

#[cfg(test)]
mod tests {
    use super::*;

    fn private_folder(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("gpcmod-output-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir(&d).unwrap();
        d
    }

    #[cfg(unix)]
    #[test]
    fn the_ignored_signals_are_read_from_the_status_mask() {
        let status =
            "Name:\tgpcmod\nSigBlk:\t0000000000000000\nSigIgn:\t0000000000000006\nSigCgt:\t0\n";
        // Bits 1 and 2: SIGINT (2) and SIGQUIT (3).
        assert_eq!(parse_ignored_signals(status), Some(0b110));
        assert_eq!(parse_ignored_signals("Name:\tx\n"), None);
        assert_eq!(parse_ignored_signals("SigIgn:\tzz\n"), None);
    }

    #[test]
    fn a_scratch_folder_goes_with_its_files_when_the_work_fails_part_way() {
        let base = private_folder("scratch");
        let dir = base.join("work");
        let failing = || -> Result<()> {
            let mut scratch = Scratch::new(dir.clone())?;
            fs::write(scratch.file("a.so"), b"binary").map_err(|e| CliError::io(&dir, e))?;
            assert!(dir.join("a.so").is_file());
            Err(CliError("the comparison failed".into()))
        };
        assert!(failing().is_err());
        assert!(!dir.exists(), "{} was left behind", dir.display());
        let pending = Pending::lock();
        assert!(!pending.folders.contains(&dir) && !pending.files.contains(&dir.join("a.so")));
        drop(pending);
        fs::remove_dir_all(&base).unwrap();
    }

    #[test]
    fn a_scratch_folder_that_exists_is_refused_and_kept() {
        let base = private_folder("existing");
        fs::write(base.join("theirs"), b"x").unwrap();
        let e = Scratch::new(base.clone())
            .err()
            .expect("an existing folder is refused");
        assert!(e.to_string().contains(&base.display().to_string()), "{e}");
        assert!(base.join("theirs").is_file());
        fs::remove_dir_all(&base).unwrap();
    }
}
