//! Scans GPC tunings of the flexible-link scenarios and counts how many
//! reproduce the thesis's outcome (tracks / diverges). This is how the
//! built-in tuning of `src/scenario.rs` was chosen.
//!
//! Run: `cargo run --release --example tune_flexible_link`
use gpcmod::params::set;
use gpcmod::sim::scenario::{builtin, Expectation};
use gpcmod::sim::simulate;

fn matches(e: Expectation, diverged: bool, rms: f64) -> bool {
    e.holds(diverged, rms)
}

fn main() {
    let scenarios: Vec<_> = builtin()
        .into_iter()
        .filter(|s| matches!(s.config.plant, gpcmod::sim::PlantSpec::FlexibleLink { .. }))
        .collect();
    let mut results = vec![];
    for n2 in ["25", "30", "40"] {
        for lambda in ["1e-3", "1e-2"] {
            for u_max in ["inf", "50", "25"] {
                for p0 in ["10", "1e3", "1e6"] {
                    let mut hit = 0;
                    let mut missed = vec![];
                    for s in &scenarios {
                        let mut c = s.config.clone();
                        for (k, v) in [
                            ("gpc.n2", n2),
                            ("gpc.lambda", lambda),
                            ("gpc.u_max", u_max),
                            ("estimator.p0", p0),
                        ] {
                            set(&mut c, k, v).unwrap();
                        }
                        if u_max != "inf" {
                            set(&mut c, "gpc.u_min", &format!("-{u_max}")).unwrap();
                        }
                        let o = simulate(&c).unwrap();
                        if matches(s.thesis, o.summary.diverged, o.summary.rms_error_last_2s) {
                            hit += 1;
                        } else {
                            missed.push(s.name);
                        }
                    }
                    results.push((
                        hit,
                        format!(
                            "N2={n2} λ={lambda} |u|≤{u_max} P0={p0}: {hit}/{} (missed {})",
                            scenarios.len(),
                            missed.join(" ")
                        ),
                    ));
                }
            }
        }
    }
    results.sort_by_key(|r| std::cmp::Reverse(r.0));
    for (_, line) in results.iter().take(15) {
        println!("{line}");
    }
}
