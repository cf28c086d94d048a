//! An RLS bank of orders 1..12 (zero start, P₀ = 1e6, no forgetting) fed
//! the first T seconds of a scenario's closed loop run with MOD off at a
//! fixed estimator order: the LS loss V_k and PLS of every order on the same
//! closed-loop data (docs/mod.md, "What the closed loop can see").
//! Run: `cargo run --release --example closed_loop_bank -- NAME ORDER T`
use gpcmod::estimate::order_criteria::RlsBank;
use gpcmod::sim::scenario::find;
use gpcmod::sim::simulate;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [name, order, t_end] = &args[..] else {
        eprintln!("usage: closed_loop_bank NAME ORDER T");
        std::process::exit(2);
    };
    let mut c = find(name).expect("a built-in scenario").config;
    for l in &mut c.loops {
        l.mod_config = None;
    }
    c.loops[0].controller.estimator.order = order.parse().expect("ORDER: an integer");
    let t_end: f64 = t_end.parse().expect("T: seconds");
    let out = simulate(&c).expect("scenario runs");
    let mut bank = RlsBank::new(1, 12, 1.0, 1e6).expect("bank");
    for row in out.records.iter().take_while(|r| r[0].t < t_end) {
        bank.update(row[0].y, row[0].control.u)
            .expect("finite data");
    }
    println!("order  LS loss V_k   PLS");
    for cr in bank.criteria() {
        println!("{:5}  {:.3e}  {:.3e}", cr.order, cr.loss, cr.pls);
    }
}
