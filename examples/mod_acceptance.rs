//! MOD's acceptance rule over every built-in scenario with MOD on: no
//! divergence; each MOD loop's final order in [plant order, plant order + 2];
//! RMS tracking error over the last 2 s below the scenario family's bound
//! (0.05 for the link, 0.025 rad for the arm). Beside the plant's order it
//! prints the order its sampled u → y model shows once pole–zero pairs
//! closer than 0.02 are removed (`PlantSpec::loop_io_orders`, docs/mod.md),
//! and how many scenarios would pass against that order instead.
//! Run: `cargo run --release --example mod_acceptance -- [key=value …]`
//! (the overrides apply to every scenario, e.g. `mod.k_wait=5`).
use gpcmod::params::set;
use gpcmod::sim::scenario::{builtin, mod_acceptance};
use gpcmod::sim::simulate;

fn main() {
    let sets: Vec<String> = std::env::args().skip(1).collect();
    let (mut total, mut accepted, mut tracking, mut all_changes) = (0, 0, 0, 0);
    let mut accepted_io = 0;
    for mut s in builtin() {
        for kv in &sets {
            let (k, v) = kv.split_once('=').expect("key=value");
            set(&mut s.config, k, v).expect("a known key");
        }
        let o = simulate(&s.config).expect("scenario runs");
        let Some(ok) = mod_acceptance(&s.config, &o.summary) else {
            continue;
        };
        let plant = s.config.plant.loop_orders();
        let io = s
            .config
            .plant
            .loop_io_orders(gpcmod::sim::robustness::IO_CANCELLATION)
            .expect("plant model");
        let mod_loops = s.config.mod_loops();
        let finals: Vec<usize> = mod_loops
            .iter()
            .map(|&i| o.summary.loops[i].final_order)
            .collect();
        let changes: usize = mod_loops
            .iter()
            .map(|&i| o.summary.loops[i].order_changes.len())
            .sum();
        total += 1;
        accepted += ok as usize;
        all_changes += changes;
        let bound = gpcmod::sim::scenario::mod_rms_bound(&s.config.plant);
        let tracks = !o.summary.diverged
            && mod_loops
                .iter()
                .all(|&i| o.summary.loops[i].rms_error_last_2s <= bound);
        tracking += tracks as usize;
        // The same acceptance against the u → y order instead of the state order.
        accepted_io += (tracks
            && mod_loops
                .iter()
                .zip(&finals)
                .all(|(&i, &n)| n >= io[i] && n <= io[i] + 2)) as usize;
        println!(
            "{:22} {:8} diverged {:5}  final {:?} (plant {:?}, u→y {:?})  RMS last 2 s {:.2e}  changes {}",
            s.name,
            if ok { "accepted" } else { "-" },
            o.summary.diverged,
            finals,
            mod_loops.iter().map(|&i| plant[i]).collect::<Vec<_>>(),
            mod_loops.iter().map(|&i| io[i]).collect::<Vec<_>>(),
            o.summary.rms_error_last_2s,
            changes
        );
    }
    println!("accepted {accepted} of {total} scenarios with MOD on; {tracking} track (no divergence, RMS within the bound, any order); {all_changes} order changes in all");
    println!("against the u → y order instead of the state order: {accepted_io} of {total}");
}
