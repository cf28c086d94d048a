//! The simulator running what `GpcMod.fmu` runs from its start values: two
//! controllers with the library's defaults (`use_fmu_defaults`, θ₀ = 0) and
//! only `h` = 5 ms and the valve's ±0.5 limits set, around the hydraulic arm
//! on steps of +0.5 and −0.5 rad — the loop `tools/fmu_check.py
//! --arm-cold-start` runs through fmpy and libcosim, here in milliseconds.
//! Prints each joint's RMS error over the last 2 s against 5 % of the step
//! and its largest |w − y|, then every order change.
//!
//! Run: `cargo run --release --example fmu_defaults -- [immediate|delayed]
//! [SECONDS] [step=A] [key=value …]`: `step=A` makes the steps +A and −A
//! rad; the other overrides are `gpcmod params` keys and apply to both
//! controllers, e.g. `gpc.lambda=0.05`.
use gpcmod::params::set;
use gpcmod::sim::robustness::use_fmu_defaults;
use gpcmod::sim::scenario::find;
use gpcmod::sim::{simulate, Setpoint};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let exchange = args.first().map_or("immediate", |s| s.as_str());
    let seconds: f64 = args.get(1).map_or(10.0, |s| s.parse().expect("seconds"));
    let step: f64 = args
        .iter()
        .skip(2)
        .find_map(|kv| kv.strip_prefix("step="))
        .map_or(0.5, |a| a.parse().expect("step=A: a number"));
    let mut cfg = find("fig4.4").expect("fig4.4").config;
    for (l, step) in cfg.loops.iter_mut().zip([step, -step]) {
        l.controller.h = 0.005;
        l.controller.u_min = -0.5;
        l.controller.u_max = 0.5;
        l.setpoint = Setpoint::Step {
            amplitude: step,
            start: 0.0,
            offset: 0.0,
        };
    }
    use_fmu_defaults(&mut cfg);
    cfg.duration = seconds;
    set(&mut cfg, "sim.exchange", exchange).expect("immediate or delayed");
    for kv in args.iter().skip(2).filter(|kv| !kv.starts_with("step=")) {
        let (k, v) = kv.split_once('=').expect("key=value");
        set(&mut cfg, k, v).expect("a known key");
    }
    let o = simulate(&cfg).expect("runs");
    for (i, l) in o.summary.loops.iter().enumerate() {
        println!(
            "joint {}: RMS error (last 2 s) {:.2e} rad (bound {:.1e}), largest |w − y| {:.2} rad, final order {}, {} order changes, time to track {:?}",
            i + 1,
            l.rms_error_last_2s,
            0.05 * step.abs(),
            l.max_abs_error,
            l.final_order,
            l.order_changes.len(),
            l.time_to_track
        );
    }
    for (i, l) in o.summary.loops.iter().enumerate() {
        for c in &l.order_changes {
            println!(
                "  joint {} at {:.3} s: {} → {}: {}",
                i + 1,
                c.t,
                c.from,
                c.to,
                c.reason
            );
        }
    }
    if o.summary.diverged {
        println!("diverged: {:?}", o.summary.stop_reason);
    }
}
