//! Prints a scenario's MOD order changes and a coarse trace.
//! Run: `cargo run --release --example mod_trace -- NAME [key=value …]`
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut s = gpcmod::sim::scenario::find(&args[1]).unwrap();
    for kv in &args[2..] {
        let (k, v) = kv.split_once('=').unwrap();
        gpcmod::params::set(&mut s.config, k, v).unwrap();
    }
    let o = gpcmod::sim::simulate(&s.config).unwrap();
    for (i, l) in o.summary.loops.iter().enumerate() {
        for c in &l.order_changes {
            println!(
                "loop {} t={:.3} {} -> {}: {}",
                i + 1,
                c.t,
                c.from,
                c.to,
                c.reason
            );
        }
        println!(
            "loop {} final order {} rms {:.2e} overshoot {:.2}",
            i + 1,
            l.final_order,
            l.rms_error_last_2s,
            l.overshoot
        );
    }
    let every = (o.records.len() / 25).max(1);
    for r in o.records.iter().step_by(every) {
        let line: Vec<String> = r
            .iter()
            .map(|l| {
                format!(
                    "y={:+.3} u={:+.2e} J={:.1e} dJ={:.1e} n={}",
                    l.y, l.control.u, l.control.j, l.control.j_dot, l.control.order
                )
            })
            .collect();
        println!("t={:.2} {}", r[0].t, line.join(" | "));
    }
    println!(
        "diverged {:?} {:?}",
        o.summary.diverged_at, o.summary.stop_reason
    );
}
