//! The `adaptive` bench's order-6 loop (benches/adaptive.rs, `mod_overhead`)
//! run for N samples with or without MOD, for counting instructions where
//! wall-clock benches are too noisy (docs/performance.md):
//! `valgrind --tool=callgrind target/release/examples/step_cost with|without N [live] [probe]`.
#[path = "../benches/common/mod.rs"]
mod common;

use gpcmod::control::adaptive::AdaptiveGpc;
use gpcmod::order::controller::ModGpc;
use gpcmod::plant::flexible_link::{FlexibleLink, FlexibleLinkConfig};
use gpcmod::plant::Plant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let with_mod = match args.first().map(String::as_str) {
        Some("with") => true,
        Some("without") => false,
        _ => {
            eprintln!("usage: step_cost with|without N");
            std::process::exit(2);
        }
    };
    let n: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5000);
    let mut cfg = common::controller_config(6, 20, 1);
    // `probe`: start-up probing's per-sample test on (it is off in the benches' loop at rest).
    cfg.probing.enabled = args.iter().any(|a| a == "probe");
    if args.get(2).map(String::as_str) == Some("live") {
        let plant = gpcmod::sim::PlantSpec::FlexibleLink {
            link: FlexibleLinkConfig {
                modes: 2,
                ..Default::default()
            },
            h: 0.01,
            mode_change: None,
        };
        cfg.estimator.theta0 =
            gpcmod::sim::initial_theta(&plant, 0, 6, gpcmod::sim::EstimatorInit::PlantFamily, 1.0)
                .expect("plant model");
    }
    let pinned = gpcmod::order::machine::ModConfig {
        n_min: 6,
        n_max: 6,
        ..Default::default()
    };
    let mut with = ModGpc::new(cfg.clone(), Some(pinned)).expect("controller");
    let mut without = AdaptiveGpc::new(cfg).expect("controller");
    let mut link = FlexibleLink::new(
        &FlexibleLinkConfig {
            modes: 2,
            ..Default::default()
        },
        0.01,
    )
    .expect("plant");
    let w = vec![0.1; 20];
    let mut y = [0.0; 8];
    let mut sum = 0.0;
    for k in 1..=n {
        link.outputs(&mut y);
        let wk = if (k / 300) % 2 == 0 { 0.1 } else { -0.1 };
        let u = if with_mod {
            with.step(k as f64 * 0.01, y[0], wk, &w)
                .expect("step")
                .control
                .u
        } else {
            without.step(y[0], wk, &w).expect("step").u
        };
        link.step(&[u]).expect("plant step");
        sum += u;
    }
    println!("{n} samples, Σu = {sum:.6e}");
}
