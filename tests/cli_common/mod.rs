//! Shared by the command-line tests: running the `gpcmod` binary.
#![allow(dead_code)]

use std::process::{Command, Output};

/// Runs gpcmod with `args`.
pub fn gpcmod(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gpcmod"))
        .args(args)
        .output()
        .expect("run gpcmod")
}

/// Runs gpcmod and asserts it succeeded, showing its stderr if not.
pub fn succeeds(args: &[&str]) -> Output {
    let out = gpcmod(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}
