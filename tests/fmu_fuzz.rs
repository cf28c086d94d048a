//! Random call sequences over the three FMUs through the C ABI, with an
//! oracle: no fmi2Fatal and no panic (caught at the boundary and logged as
//! an internal error), every call
//! bounded in time, finite outputs after every fmi2DoStep that returned
//! fmi2OK, no altered state blob accepted, and a state restored from its
//! blob continuing bit-identically.
//!
//! `cargo test --release --test fmu_fuzz` runs 2000 sequences (seconds);
//! `FMU_FUZZ_SEQUENCES=1000000 cargo test --release --test fmu_fuzz` is the
//! long run (docs/fmu.md gives its result). The seed is `FMU_FUZZ_SEED`
//! (default 1); a failure prints the sequence number to reproduce it.

mod fmu_common;

use fmu_common::*;
use gpcmod::fmi::ffi::import::Slave;
use gpcmod::fmi::models::KINDS;
use gpcmod::fmi::variables::{Causality, ModelSpec, VarType};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::{Duration, Instant};

const FATAL: i32 = 4;
const BOUND: Duration = Duration::from_secs(2);

/// A value from the set that breaks things: the variable's start, bounds and
/// just outside them, 0, ±1, the extremes, NaN, ±∞, a denormal.
fn value(rng: &mut ChaCha8Rng, spec: &ModelSpec, vr: usize) -> f64 {
    let v = &spec.variables[vr];
    let mut pool = vec![
        v.start,
        0.0,
        1.0,
        -1.0,
        1e308,
        -1e308,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        5e-324,
        0.5,
        1e-3,
        2.0,
        30.0,
    ];
    if let Some(m) = v.min {
        pool.extend([m, m - 1.0, m - 1e-9]);
    }
    if let Some(m) = v.max {
        pool.extend([m, m + 1.0]);
    }
    pool[rng.random_range(0..pool.len())]
}

fn step_sizes(spec: &ModelSpec) -> [f64; 5] {
    let h = spec.default_experiment.step;
    [h, 2.0 * h, 0.5 * h, 0.37 * h, 1e308]
}

struct Fuzz<'a> {
    slave: Slave<'a>,
    spec: &'static ModelSpec,
    t: f64,
}

impl Fuzz<'_> {
    fn check(&self, what: &str, status: i32, t0: Instant, seq: u64) {
        assert_ne!(
            status,
            FATAL,
            "sequence {seq}: {what} returned fmi2Fatal: {}",
            last_error(&self.slave)
        );
        let bug = last_error(&self.slave);
        assert!(
            !bug.contains("internal error"),
            "sequence {seq}: {what} panicked: {bug}"
        );
        assert!(
            t0.elapsed() < BOUND,
            "sequence {seq}: {what} took {:?}",
            t0.elapsed()
        );
    }

    fn outputs_finite(&mut self, seq: u64) {
        for (i, v) in self.spec.variables.iter().enumerate() {
            if v.causality != Causality::Output || v.ty != VarType::Real {
                continue;
            }
            let mut x = [0.0];
            if self.slave.get_real(&[i as u32], &mut x) == OK {
                assert!(
                    x[0].is_finite(),
                    "sequence {seq}: {} = {} after fmi2OK",
                    v.name,
                    x[0]
                );
            }
        }
    }

    /// `n` steps of h from the current time with the given inputs; the Real
    /// outputs after each, or None if a step was refused.
    fn run(&mut self, n: usize, inputs: &[(u32, f64)]) -> Option<Vec<f64>> {
        let h = self.spec.default_experiment.step;
        let mut out = vec![];
        for _ in 0..n {
            for (vr, x) in inputs {
                if self.slave.set_real(&[*vr], &[*x]) != OK {
                    return None;
                }
            }
            if self.slave.do_step(self.t, h) != OK {
                return None;
            }
            self.t += h;
            for (i, v) in self.spec.variables.iter().enumerate() {
                if v.causality == Causality::Output && v.ty == VarType::Real {
                    let mut x = [0.0];
                    self.slave.get_real(&[i as u32], &mut x);
                    out.push(x[0]);
                }
            }
        }
        Some(out)
    }
}

fn sequence(seq: u64, rng: &mut ChaCha8Rng) {
    let kind = &KINDS[rng.random_range(0..KINDS.len())];
    let spec = (kind.spec)();
    let slave = lib()
        .instantiate("fuzz", &spec.guid, None, rng.random_bool(0.1))
        .unwrap();
    let mut f = Fuzz {
        slave,
        spec,
        t: 0.0,
    };
    let inputs: Vec<u32> = (0..spec.variables.len())
        .filter(|&i| spec.variables[i].causality == Causality::Input)
        .map(|i| i as u32)
        .collect();
    for _ in 0..rng.random_range(5..60) {
        let t0 = Instant::now();
        let op = rng.random_range(0..100);
        let (what, status) = match op {
            0..=4 => {
                let stop = if rng.random_bool(0.5) {
                    Some([1.0, 10.0, -1e15, 1e308][rng.random_range(0..4)])
                } else {
                    None
                };
                let start = [0.0, -1e308, 1e12, 0.25][rng.random_range(0..4)];
                let s = f.slave.setup_experiment(start, stop);
                if s == OK {
                    f.t = start;
                }
                ("setup", s)
            }
            5..=9 => ("enter", f.slave.enter_initialization_mode()),
            10..=16 => ("exit", f.slave.exit_initialization_mode()),
            17..=39 => {
                let vr = rng.random_range(0..spec.variables.len() + 2);
                let x = if vr < spec.variables.len() {
                    value(rng, spec, vr)
                } else {
                    1.0
                };
                let ty = spec.variables.get(vr).map_or(VarType::Real, |v| v.ty);

                let s = match (ty.access(), rng.random_range(0..4)) {
                    (_, 0) => f.slave.set_real(&[vr as u32], &[x]),
                    ("Real", _) => f.slave.set_real(&[vr as u32], &[x]),
                    ("Boolean", _) => f.slave.set_boolean(&[vr as u32], &[x != 0.0]),
                    _ => f.slave.set_integer(&[vr as u32], &[x as i32]),
                };
                ("set", s)
            }
            40..=64 => {
                let dt = step_sizes(spec)[rng.random_range(0..5)];
                let at = if rng.random_bool(0.9) { f.t } else { f.t + 1.0 };
                for vr in &inputs {
                    let x = if rng.random_bool(0.8) {
                        rng.random_range(-1.0..1.0)
                    } else {
                        value(rng, spec, *vr as usize)
                    };
                    f.slave.set_real(&[*vr], &[x]);
                }
                let s = f.slave.do_step(at, dt);
                if s == OK {
                    f.t = at + dt;
                    f.outputs_finite(seq);
                }
                ("doStep", s)
            }
            65..=74 => {
                // Serialize, alter one byte, deserialize: refused; the
                // unaltered blob restores a state that continues bit for bit.
                let Ok(state) = f.slave.get_state() else {
                    continue;
                };
                let blob = f.slave.serialize(&state).expect("a state serializes");

                let mut bad = blob.clone();
                let i = rng.random_range(0..bad.len());
                bad[i] ^= 1 << rng.random_range(0..8);
                let t1 = Instant::now();
                assert!(
                    f.slave.deserialize(&bad).is_err(),
                    "sequence {seq}: an altered blob (byte {i}) was accepted"
                );
                assert!(t1.elapsed() < BOUND);
                let cut = rng.random_range(0..blob.len());
                assert!(
                    f.slave.deserialize(&blob[..cut]).is_err(),
                    "sequence {seq}: a truncated blob was accepted"
                );
                let ins: Vec<(u32, f64)> = inputs
                    .iter()
                    .map(|vr| (*vr, rng.random_range(-0.5..0.5)))
                    .collect();
                let t_saved = f.t;
                let first = f.run(5, &ins);
                let restored = f.slave.deserialize(&blob).unwrap_or_else(|_| {
                    panic!(
                        "sequence {seq}: its own blob refused: {}",
                        last_error(&f.slave)
                    )
                });
                f.slave.set_state(&restored);
                f.t = t_saved;
                let again = f.run(5, &ins);
                if let (Some(a), Some(b)) = (&first, &again) {
                    assert!(
                        a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                        "sequence {seq}: the restored state diverged"
                    );
                }
                f.slave.free_state(state);
                f.slave.free_state(restored);
                ("state", OK)
            }
            75..=79 => ("reset", {
                f.t = 0.0;
                f.slave.reset()
            }),
            80..=82 => ("terminate", f.slave.terminate()),
            83..=89 => (
                "logging",
                f.slave.set_debug_logging(rng.random_bool(0.5), &[]),
            ),
            _ => {
                let mut out = [0.0];
                let vr = rng.random_range(0..spec.variables.len() + 2) as u32;
                ("get", f.slave.get_real(&[vr], &mut out))
            }
        };
        f.check(what, status, t0, seq);
    }
}

#[test]
fn random_call_sequences_keep_the_oracle() {
    let n: u64 = env_or("FMU_FUZZ_SEQUENCES", 2000);
    let seed: u64 = env_or("FMU_FUZZ_SEED", 1);
    let only: Option<u64> = std::env::var("FMU_FUZZ_ONLY")
        .ok()
        .and_then(|v| v.parse().ok());
    for seq in only.map_or(0..n, |k| k..k + 1) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ seq);
        sequence(seq, &mut rng);
    }
}
