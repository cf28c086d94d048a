//! Runs every built-in scenario and prints its summary against the
//! expectation (a quick overview; the assertions live in tests/scenarios.rs).
//!
//! Run: `cargo run --release --example all_scenarios [-- key=value …]`
fn main() {
    let sets: Vec<String> = std::env::args().skip(1).collect();
    let filter = std::env::var("ONLY").ok();
    for mut s in gpcmod::sim::scenario::builtin() {
        if let Some(f) = &filter {
            if !s.name.starts_with(f.as_str()) {
                continue;
            }
        }
        for kv in &sets {
            let (k, v) = kv.split_once('=').unwrap();
            gpcmod::params::set(&mut s.config, k, v).unwrap();
        }
        let t0 = std::time::Instant::now();
        let o = gpcmod::sim::simulate(&s.config).unwrap();
        let m = &o.summary;
        let rms: Vec<String> = m
            .loops
            .iter()
            .map(|l| format!("{:.4}", l.rms_error_last_2s))
            .collect();
        let os: Vec<String> = m
            .loops
            .iter()
            .map(|l| format!("{:.2}", l.overshoot))
            .collect();
        let j: Vec<String> = m
            .loops
            .iter()
            .map(|l| format!("{:.1e}", l.final_j))
            .collect();
        println!(
            "{:10} ours={:?} | div={} at={:?} rms={:?} os={:?} J={:?} ({:.0} ms)",
            s.name,
            s.ours,
            m.diverged,
            m.diverged_at,
            rms,
            os,
            j,
            t0.elapsed().as_secs_f64() * 1e3
        );
    }
}
