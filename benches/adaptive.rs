//! Adaptive GPC step and a full closed-loop scenario (targets: order
//! 10 / N2 100 / Nu 3 ≤ 5 µs; order 6 / N2 20 / Nu 1 ≤ 1 µs; 10 s
//! flexible-link scenario ≤ 20 ms).

mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use gpcmod::control::adaptive::AdaptiveGpc;
use gpcmod::plant::flexible_link::{FlexibleLink, FlexibleLinkConfig};
use gpcmod::plant::Plant;
use gpcmod::sim::simulate;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use std::hint::black_box;

fn adaptive_step(c: &mut Criterion) {
    for (name, order, n2, nu, modes, t_pole) in [
        (
            "adaptive_step_order6_n2_20_nu1",
            6usize,
            20usize,
            1usize,
            2usize,
            0.0,
        ),
        // The observer T = (1 − 0.5q⁻¹)², on the predictor and the estimator.
        ("adaptive_step_order6_n2_20_nu1_observer", 6, 20, 1, 2, 0.5),
        ("adaptive_step_order10_n2_100_nu3", 10, 100, 3, 4, 0.0),
    ] {
        let mut cfg = common::controller_config(order, n2, nu);
        cfg.gpc.t_pole = t_pole;
        cfg.gpc.t_degree = 2;
        let mut ctrl = AdaptiveGpc::new(cfg).unwrap();
        let mut link = FlexibleLink::new(
            &FlexibleLinkConfig {
                modes,
                ..Default::default()
            },
            0.01,
        )
        .unwrap();
        let w = vec![0.1; n2];
        let mut y = [0.0; 8];
        let mut k = 0u64;
        c.bench_function(name, |b| {
            b.iter(|| {
                // The plant keeps the regressor realistic; its cost (~50 ns) is
                // measured separately in benches/plants.rs.
                k += 1;
                link.outputs(&mut y);
                let wk = if (k / 300) % 2 == 0 { 0.1 } else { -0.1 };
                let s = ctrl.step(black_box(y[0]), wk, &w).unwrap();
                link.step(&[s.u]).unwrap();
            })
        });
    }
}

/// MOD's configuration for an order-6 loop, its bounds pinned at 6 so that
/// it only evaluates (no order change disturbs the timing).
fn mod_pinned_at_6() -> gpcmod::order::machine::ModConfig {
    gpcmod::order::machine::ModConfig {
        n_min: 6,
        n_max: 6,
        ..Default::default()
    }
}

fn mod_at_order_6() -> gpcmod::order::machine::ModOrder {
    gpcmod::order::machine::ModOrder::new(mod_pinned_at_6(), 0.01, 6).unwrap()
}

fn mod_overhead(c: &mut Criterion) {
    // The same order-6 step with MOD evaluating every sample, as the loop and
    // the FMU run it (ModGpc: the adaptive step, MOD, its recent-data ring and
    // the once-per-epoch over-parametrisation check).
    let cfg = common::controller_config(6, 20, 1);
    let mut ctrl = gpcmod::order::controller::ModGpc::new(cfg, Some(mod_pinned_at_6())).unwrap();
    let mut link = FlexibleLink::new(
        &FlexibleLinkConfig {
            modes: 2,
            ..Default::default()
        },
        0.01,
    )
    .unwrap();
    let w = vec![0.1; 20];
    let mut y = [0.0; 8];
    let mut k = 0u64;
    c.bench_function("adaptive_step_order6_n2_20_nu1_with_mod", |b| {
        b.iter(|| {
            k += 1;
            link.outputs(&mut y);
            let wk = if (k / 300) % 2 == 0 { 0.1 } else { -0.1 };
            let s = ctrl.step(k as f64 * 0.01, black_box(y[0]), wk, &w).unwrap();
            link.step(&[s.control.u]).unwrap();
        })
    });

    // MOD's own cost per sample, alone: the difference of the two benches
    // above is within their run-to-run noise (±5 %).
    let mut ctrl = AdaptiveGpc::new(common::controller_config(6, 20, 1)).unwrap();
    let mut link = FlexibleLink::new(&FlexibleLinkConfig::default(), 0.01).unwrap();
    let errors: Vec<f64> = (0..4096u64)
        .map(|k| {
            link.outputs(&mut y);
            let wk = if (k / 300) % 2 == 0 { 0.1 } else { -0.1 };
            let s = ctrl.step(y[0], wk, &w).unwrap();
            link.step(&[s.u]).unwrap();
            s.error
        })
        .collect();
    let mut mod_order = mod_at_order_6();
    let mut k = 0usize;
    c.bench_function("mod_step_alone", |b| {
        b.iter(|| {
            k += 1;
            black_box(mod_order.step(k as f64 * 0.01, errors[k % errors.len()]))
        })
    });
}

/// The burst at an executed order change: re-estimating order 8 over the
/// 100-sample window of the presets (`Rls::refit`), on PRBS data of the
/// 2-mode link.
fn refit_at_a_change(c: &mut Criterion) {
    use gpcmod::estimate::rls::{Rls, RlsConfig};
    let mut link = FlexibleLink::new(
        &FlexibleLinkConfig {
            modes: 2,
            ..FlexibleLinkConfig::default()
        },
        0.01,
    )
    .unwrap();
    let mut u = gpcmod::sim::signal::Signal::Prbs {
        amplitude: 1.0,
        hold: 3,
        seed: 3,
    }
    .sampler(0.01)
    .unwrap();
    let (mut ys, mut us) = (vec![], vec![]);
    let mut y = [0.0; 2];
    for _ in 0..120 {
        link.outputs(&mut y);
        let uk = u.next().unwrap();
        link.step(&[uk]).unwrap();
        ys.push(y[0]);
        us.push(uk);
    }
    ys.reverse();
    us.reverse();
    let from = Rls::new(RlsConfig {
        order: 6,
        p0: 1e6,
        max_trace: 1e12,
        ..RlsConfig::default()
    })
    .unwrap();
    c.bench_function("refit_order6_to_8_window100", |b| {
        b.iter(|| {
            let mut r = from.clone();
            r.refit(8, black_box(&ys), black_box(&us), 100).unwrap();
            black_box(r.predict())
        })
    });
    // MOD's least-squares look-ahead, once per epoch: the current order 6
    // and the presets' n_max = 12 over the same 100 rows.
    c.bench_function("lookahead_orders6_and_12_window100", |b| {
        b.iter(|| {
            let low =
                gpcmod::estimate::least_squares::arx_loss(black_box(&ys), black_box(&us), 6, 100)
                    .unwrap();
            let high =
                gpcmod::estimate::least_squares::arx_loss(black_box(&ys), black_box(&us), 12, 100)
                    .unwrap();
            black_box((low.loss, high.loss))
        })
    });
    // MOD's output-error window test from order 8 (docs/mod.md): the
    // output-error fits of orders 2..=8 over the same 100 rows, with
    // measurement noise σ = 1e-3 on y (noise-free data end every fit at
    // its first steps), n_max = 12's dominant modes as the second start.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let normal = Normal::new(0.0, 1e-3).unwrap();
    let noisy: Vec<f64> = ys.iter().map(|y| y + normal.sample(&mut rng)).collect();
    c.bench_function("window_test_output_error_orders2_to_8_window100", |b| {
        b.iter(|| {
            let window = gpcmod::estimate::output_error::OutputErrorWindow::new(
                black_box(&noisy),
                black_box(&us),
                100,
                12,
            )
            .unwrap();
            (2..=8)
                .map(|k| window.loss(k).unwrap())
                .fold(f64::INFINITY, f64::min)
        })
    });
    // MOD's noise estimate, every refit_window samples: order n_max = 12
    // over the presets' 100 rows.
    c.bench_function("noise_estimate_order12_window100", |b| {
        b.iter(|| {
            gpcmod::estimate::least_squares::arx_loss(black_box(&ys), black_box(&us), 12, 100)
                .unwrap()
                .loss
        })
    });
}

fn scenario(c: &mut Criterion) {
    let cfg = gpcmod::sim::scenario::find("fig3.2").unwrap().config;
    c.bench_function("scenario_fig3.2_10s", |b| {
        b.iter(|| simulate(black_box(&cfg)).unwrap())
    });
}

criterion_group!(
    benches,
    adaptive_step,
    mod_overhead,
    refit_at_a_change,
    scenario
);
criterion_main!(benches);
