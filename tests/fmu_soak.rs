//! A soak through the C ABI: GpcMod from a cold start around FlexibleLink,
//! with measurement noise, a forgetting estimator and long quiet stretches
//! of the setpoint: every step fmi2OK, every output finite, memory flat.
//!
//! The test command runs 2·10⁵ steps; `FMU_SOAK_STEPS=10000000 cargo test
//! --release --test fmu_soak -- --nocapture` is the documented long run.

mod fmu_common;

use fmu_common::*;

/// Resident set size \[kB\] (Linux).
fn rss_kb() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    let pages: u64 = statm
        .split_whitespace()
        .nth(1)
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    pages * 4
}

#[test]
fn ten_million_steps_stay_finite_and_flat() {
    let steps: u64 = env_or("FMU_SOAK_STEPS", 200_000);
    let h = 0.01;
    let mut c = initialised("GpcMod", "c", &[("h", h), ("forgetting", 0.999)], &[]);
    let mut p = initialised("FlexibleLink", "p", &[], &[("modes", 1)]);
    let (w, y, u) = (vr("GpcMod", "w"), vr("GpcMod", "y"), vr("GpcMod", "u"));
    let (tau, tip) = (vr("FlexibleLink", "tau"), vr("FlexibleLink", "y_tip"));
    let outs: Vec<u32> = ["u", "yhat", "J", "dJ"]
        .iter()
        .map(|n| vr("GpcMod", n))
        .collect();
    let mut lcg: u64 = 7;
    let (mut yv, mut uv, mut ov) = ([0.0], [0.0], vec![0.0; outs.len()]);
    let mut rss_early = 0;
    for k in 0..steps {
        let t = k as f64 * h;
        // ±1, held for 100 s at a time: long quiet stretches for the forgetting estimator.
        let setpoint = if (k / 10_000) % 2 == 0 { 1.0 } else { -1.0 };
        lcg = lcg
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let noise = ((lcg >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2e-4;
        assert_eq!(p.get_real(&[tip], &mut yv), OK);
        assert_eq!(c.set_real(&[w, y], &[setpoint, yv[0] + noise]), OK);
        assert_eq!(c.do_step(t, h), OK, "step {k}: {}", last_error(&c));
        assert_eq!(c.get_real(&outs, &mut ov), OK);
        assert!(ov.iter().all(|v| v.is_finite()), "step {k}: {ov:?}");
        assert_eq!(c.get_real(&[u], &mut uv), OK);
        assert_eq!(p.set_real(&[tau], &uv), OK);
        assert_eq!(p.do_step(t, h), OK, "plant step {k}: {}", last_error(&p));
        if k == steps / 100 {
            rss_early = rss_kb();
        }
    }
    let rss_end = rss_kb();
    eprintln!("{steps} steps: RSS {rss_early} kB after 1 %, {rss_end} kB at the end");
    // Flat: within 5 % (and a page-rounding allowance of 256 kB).
    assert!(
        rss_end as f64 <= rss_early as f64 * 1.05 + 256.0,
        "memory grew: {rss_early} kB -> {rss_end} kB"
    );
}
