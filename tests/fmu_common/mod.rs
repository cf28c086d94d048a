//! Shared by the FMU tests: the library loaded through the C ABI, and
//! instances set up as a master would.
#![allow(dead_code)]

use gpcmod::fmi::ffi::import::{Library, Slave};
use gpcmod::fmi::master;
use gpcmod::fmi::models;
use std::sync::OnceLock;

pub const OK: i32 = 0;
pub const DISCARD: i32 = 2;
pub const ERROR: i32 = 3;

pub fn lib() -> &'static Library {
    static LIB: OnceLock<Library> = OnceLock::new();
    LIB.get_or_init(|| {
        let path = master::find_fresh_library().unwrap_or_else(|e| panic!("{e}"));
        Library::load(&path).expect("all FMI functions resolve")
    })
}

pub fn guid(model: &str) -> String {
    (models::by_identifier(model).unwrap().spec)().guid.clone()
}

pub fn vr(model: &str, name: &str) -> u32 {
    (models::by_identifier(model).unwrap().spec)().vr(name)
}

pub fn initialised<'a>(
    model: &str,
    name: &str,
    reals: &[(&str, f64)],
    ints: &[(&str, i32)],
) -> Slave<'a> {
    initialised_at(model, name, (0.0, None), reals, ints)
}

/// An instance set up for an experiment over `(start, stop)`, its
/// parameters set, initialised.
pub fn initialised_at<'a>(
    model: &str,
    name: &str,
    (start, stop): (f64, Option<f64>),
    reals: &[(&str, f64)],
    ints: &[(&str, i32)],
) -> Slave<'a> {
    let mut s = lib()
        .instantiate(name, &guid(model), Some("file:///tmp/gpcmod%20res/"), false)
        .unwrap();
    assert_eq!(s.setup_experiment(start, stop), OK);
    assert_eq!(s.enter_initialization_mode(), OK);
    for (n, v) in reals {
        assert_eq!(s.set_real(&[vr(model, n)], &[*v]), OK, "{n}");
    }
    for (n, v) in ints {
        assert_eq!(s.set_integer(&[vr(model, n)], &[*v]), OK, "{n}");
    }
    assert_eq!(s.exit_initialization_mode(), OK, "{:?}", s.messages());
    s
}

/// The environment variable `name` parsed, or `default`.
pub fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

pub fn last_error(s: &Slave<'_>) -> String {
    s.messages()
        .into_iter()
        .rev()
        .find(|m| m.0 == ERROR)
        .map(|m| m.2)
        .unwrap_or_default()
}
