//! The arm started from a model of its own closed-loop log. fig6.18-B's
//! run (the thesis's loop around the nonlinear arm) is the log. An RLS
//! of order 3 over each joint's (u, y) gives the model: the estimator
//! `gpcmod replay LOG --u u_J --y y_J --orders 1..3` runs, whose study.json
//! `orders[2].parameters` are the same θ. fig4.4's loop (the thesis's
//! tuning, MOD off) then starts from that model with P₀ = 10⁻² and takes
//! steps from rest: +A at joint 1 with −A or +A at joint 2, A from 0.1
//! to 2 rad. Prints each step's outcome: the RMS error over the last 2 s
//! against 5 % of the step, and the largest |w − y|.
//!
//! Run: `cargo run --release --example arm_prior -- [LOG_EXCHANGE]
//! [LOOP_EXCHANGE]`, each `immediate` (Gauss–Seidel, the default) or
//! `delayed` (Jacobi): the master the log was recorded behind, and the one
//! the loop runs behind (docs/fmu.md).
use gpcmod::estimate::rls::{Rls, RlsConfig};
use gpcmod::params::set;
use gpcmod::sim::scenario::find;
use gpcmod::sim::simulate;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let log_exchange = args.first().map_or("immediate", |s| s.as_str());
    let loop_exchange = args.get(1).map_or("immediate", |s| s.as_str());
    let mut log = find("fig6.18-B").expect("fig6.18-B").config;
    set(&mut log, "sim.exchange", log_exchange).expect("immediate or delayed");
    let run = simulate(&log).expect("the log runs");
    let models: Vec<Vec<f64>> = (0..2)
        .map(|j| {
            let cfg = RlsConfig {
                order: 3,
                p0: 1000.0,
                ..RlsConfig::default()
            };
            let joint = run.records.iter().map(|row| (row[j].y, row[j].control.u));
            Rls::over_record(cfg, joint)
                .expect("an RLS of order 3 over a finite log")
                .theta()
                .to_vec()
        })
        .collect();
    for (j, theta) in models.iter().enumerate() {
        let gain: f64 = theta[3..].iter().sum();
        let shown: Vec<String> = theta.iter().map(|t| format!("{t:.3e}")).collect();
        println!(
            "joint {}: θ = [{}], B̂(1) = {gain:.3e}",
            j + 1,
            shown.join(", ")
        );
    }
    for sign in [-1.0, 1.0] {
        for a in [0.1, 0.25, 0.5, 1.0, 2.0] {
            let mut cfg = find("fig4.4").expect("fig4.4").config;
            for (l, theta) in cfg.loops.iter_mut().zip(&models) {
                l.controller.estimator.theta0 = Some(theta.clone());
            }
            for (k, v) in [
                ("estimator.p0", "1e-2".to_string()),
                ("sim.exchange", loop_exchange.to_string()),
                ("setpoint1.kind", "step".to_string()),
                ("setpoint1.amplitude", a.to_string()),
                ("setpoint2.kind", "step".to_string()),
                ("setpoint2.amplitude", (sign * a).to_string()),
            ] {
                set(&mut cfg, k, &v).expect("a known key");
            }
            let o = simulate(&cfg).expect("runs");
            let joints: Vec<String> = o
                .summary
                .loops
                .iter()
                .map(|l| {
                    format!(
                        "RMS {:.2e} (bound {:.1e}), largest |w − y| {:.2}",
                        l.rms_error_last_2s,
                        0.05 * a,
                        l.max_abs_error
                    )
                })
                .collect();
            println!(
                "+{a} / {:+}: {}{}",
                sign * a,
                joints.join("; "),
                if o.summary.diverged { ", diverged" } else { "" }
            );
        }
    }
}
