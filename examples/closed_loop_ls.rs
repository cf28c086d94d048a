//! Least-squares losses V_n (`least_squares::arx_loss`) of orders n over
//! samples [k0, k1) of a scenario's closed-loop run: what the loop's data
//! can tell about the model order (docs/mod.md, "What the closed loop can
//! see"). Run:
//! `cargo run --release --example closed_loop_ls -- NAME K0 K1 N1,N2,… [key=value …]`
use gpcmod::estimate::least_squares::arx_loss;
use gpcmod::params::set;
use gpcmod::sim::scenario::find;
use gpcmod::sim::simulate;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 4 {
        eprintln!("usage: closed_loop_ls NAME K0 K1 N1,N2,… [key=value …]");
        std::process::exit(2);
    }
    let mut s = find(&args[0]).expect("a built-in scenario");
    let k0: usize = args[1].parse().expect("K0: a sample index");
    let k1: usize = args[2].parse().expect("K1: a sample index");
    for kv in &args[4..] {
        let (k, v) = kv.split_once('=').expect("key=value");
        set(&mut s.config, k, v).expect("a known key and a valid value");
    }
    let out = simulate(&s.config).expect("scenario runs");
    let k1 = k1.min(out.records.len());
    // Newest first, ending at sample k1 − 1; the rows before k0 only feed
    // the first regressors.
    let y: Vec<f64> = out.records[..k1].iter().rev().map(|r| r[0].y).collect();
    let u: Vec<f64> = out.records[..k1]
        .iter()
        .rev()
        .map(|r| r[0].control.u)
        .collect();
    println!("order  rows  LS loss V_n");
    for n in args[3].split(',') {
        let n: usize = n.parse().expect("orders: integers");
        match arx_loss(&y, &u, n, k1.saturating_sub(k0)) {
            Ok(f) => println!("{:5}  {:4}  {:.3e}", n, f.samples, f.loss),
            Err(e) => println!("{n:5}  {e}"),
        }
    }
}
