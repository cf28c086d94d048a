//! AUD and the nested square-root recursion against separate RLS estimators, and the order criteria on data of
//! known order.

use approx::assert_relative_eq;
use gpcmod::estimate::aud::Aud;
use gpcmod::estimate::nested_qr::NestedRls;
use gpcmod::estimate::order_criteria::{Criterion, RlsBank};
use gpcmod::estimate::rls::{Rls, RlsConfig};
use gpcmod::sim::signal::Signal;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// 2000 samples of a 3rd-order ARX under PRBS excitation, with noise.
fn data(noise: f64) -> Vec<(f64, f64)> {
    let (a, b) = ([-1.5, 0.7, -0.1], [1.0, 0.5, 0.2]);
    let mut u = Signal::Prbs {
        amplitude: 1.0,
        hold: 2,
        seed: 11,
    }
    .sampler(1.0)
    .unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let normal = Normal::new(0.0, noise.max(1e-300)).unwrap();
    let (mut ys, mut us) = (vec![0.0; 3], vec![0.0; 3]);
    let mut out = vec![];
    for _ in 0..2000 {
        let y: f64 = (0..3).map(|i| -a[i] * ys[i] + b[i] * us[i]).sum::<f64>()
            + if noise > 0.0 {
                normal.sample(&mut rng)
            } else {
                0.0
            };
        let ut = u.next().unwrap();
        out.push((y, ut));
        ys.rotate_right(1);
        ys[0] = y;
        us.rotate_right(1);
        us[0] = ut;
    }
    out
}

#[test]
fn aud_equals_a_separate_rls_of_each_order_shifted_by_n_minus_k_samples() {
    let (n, p0) = (6usize, 100.0);
    for (lambda, t) in [(1.0, 400usize), (0.95, 2000)] {
        let samples = data(0.05);
        let mut aud = Aud::new(n, lambda, p0).unwrap();
        for &(y, u) in &samples[..t] {
            aud.update(y, u).unwrap();
        }
        for k in 1..=n {
            // Classical exponentially weighted LS: γ = λ.
            let mut rls = Rls::new(RlsConfig {
                order: k,
                p0,
                forgetting: lambda,
                gamma: lambda,
                max_trace: f64::MAX,
                ..Default::default()
            })
            .unwrap();
            for &(y, u) in &samples[..t - (n - k)] {
                rls.update(y, u).unwrap();
            }
            let theta = aud.parameters(k).unwrap();
            for (x, y) in theta.iter().zip(rls.theta()) {
                assert_relative_eq!(*x, *y, epsilon = 1e-9, max_relative = 1e-9);
            }
        }
    }
}

#[test]
fn aud_loss_drops_until_the_true_order_then_plateaus() {
    let mut aud = Aud::new(6, 1.0, 100.0).unwrap();
    for (y, u) in data(0.05) {
        aud.update(y, u).unwrap();
    }
    let v: Vec<f64> = (1..=6).map(|k| aud.loss(k).unwrap()).collect();
    assert!(v[0] > 10.0 * v[2] && v[1] > 2.0 * v[2], "{v:?}");
    // Beyond the true order only the noise is left: within 2 %.
    for k in 3..6 {
        assert!((v[k] - v[2]).abs() < 0.02 * v[2], "{v:?}");
    }
    // σ² of the true order ≈ the noise variance 0.0025.
    assert_relative_eq!(v[2] / 2000.0, 0.0025, max_relative = 0.1);
}

#[test]
fn criteria_pick_the_true_order_on_noisy_data() {
    let mut bank = RlsBank::new(1, 8, 1.0, 100.0).unwrap();
    for (y, u) in data(0.05) {
        bank.update(y, u).unwrap();
    }
    assert_eq!(bank.best(Criterion::Bic), 3);
    assert_eq!(bank.best(Criterion::Pls), 3);
    // AIC and FPE penalise less: never below the true order.
    assert!(bank.best(Criterion::Aic) >= 3 && bank.best(Criterion::Fpe) >= 3);
    let c = bank.criteria();
    assert_relative_eq!(c[2].sigma2, 0.0025, max_relative = 0.1);
    // The bank's loss equals the AUD's up to the prior and the time shift.
    let mut aud = Aud::new(8, 1.0, 100.0).unwrap();
    for (y, u) in data(0.05) {
        aud.update(y, u).unwrap();
    }
    assert_relative_eq!(aud.loss(3).unwrap(), c[2].loss, max_relative = 0.02);
}

#[test]
fn bad_input_is_rejected() {
    assert!(Aud::new(0, 1.0, 1.0)
        .unwrap_err()
        .to_string()
        .contains("aud.n_max"));
    assert!(Aud::new(3, 1.5, 1.0)
        .unwrap_err()
        .to_string()
        .contains("aud.forgetting"));
    let mut aud = Aud::new(3, 1.0, 1.0).unwrap();
    assert!(aud.update(f64::NAN, 0.0).is_err());
    assert!(aud.parameters(4).is_err());
    assert!(RlsBank::new(3, 2, 1.0, 1.0).is_err());
}

#[test]
fn aud_windup_guard_holds_on_all_zero_data() {
    let mut aud = Aud::new(4, 0.95, 10.0).unwrap();
    for _ in 0..100_000 {
        aud.update(0.0, 0.0).unwrap();
    }
    assert!((1..=4).all(|k| aud.loss(k).unwrap().is_finite() && aud.loss(k).unwrap() > 0.0));
    // Excitation afterwards still identifies a first-order system.
    let (mut y, mut u1) = (0.0, 0.0);
    let mut u = Signal::Prbs {
        amplitude: 1.0,
        hold: 1,
        seed: 9,
    }
    .sampler(1.0)
    .unwrap();
    for _ in 0..500 {
        y = 0.5 * y + 2.0 * u1;
        let ut = u.next().unwrap();
        aud.update(y, ut).unwrap();
        u1 = ut;
    }
    let th = aud.parameters(1).unwrap();
    assert_relative_eq!(th[0], -0.5, epsilon = 1e-6);
    assert_relative_eq!(th[1], 2.0, epsilon = 1e-6);
}

#[test]
fn the_nested_square_root_recursion_equals_the_bank_of_separate_estimators() {
    for (lambda, noise) in [(1.0, 0.01), (0.999, 0.01), (0.99, 0.0)] {
        let mut bank = RlsBank::new(1, 12, lambda, 1000.0).unwrap();
        let mut nested = NestedRls::new(12, lambda, 1000.0).unwrap();
        let mut worst = 0.0f64;
        for (t, (y, u)) in data(noise).iter().enumerate() {
            bank.update(*y, *u).unwrap();
            nested.update(*y, *u).unwrap();
            if t % 97 == 0 || t == 1999 {
                for c in bank.criteria() {
                    let k = c.order;
                    let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-300);
                    worst = worst
                        .max(rel(nested.pls(k).unwrap(), c.pls))
                        .max(rel(nested.loss(k).unwrap(), c.loss));
                }
            }
        }
        assert!(worst < 1e-8, "λ = {lambda}: PLS/loss differ by {worst:e}");
        for k in 1..=12 {
            let (a, b) = (
                nested.parameters(k).unwrap(),
                bank.estimator(k).unwrap().theta().to_vec(),
            );
            for (x, y) in a.iter().zip(&b) {
                assert_relative_eq!(*x, *y, epsilon = 1e-7, max_relative = 1e-7);
            }
        }
        assert_relative_eq!(
            nested.n_eff(),
            bank.criteria()[0].loss / bank.criteria()[0].sigma2,
            max_relative = 1e-12
        );
    }
}

#[test]
fn aud_caught_up_to_the_last_sample_equals_the_bank() {
    for lambda in [1.0, 0.999] {
        let mut aud = Aud::new(12, lambda, 1000.0).unwrap();
        let mut nested = NestedRls::new(12, lambda, 1000.0).unwrap();
        let d = data(0.01);
        for (y, u) in &d {
            aud.update(*y, *u).unwrap();
            nested.update(*y, *u).unwrap();
        }
        let t = d.len() as i32;
        for k in 1..=12 {
            let (theta, loss) = aud.caught_up(k).unwrap();
            let bank_theta = nested.parameters(k).unwrap();
            // Exact for λ = 1. For λ < 1 the prior's weight after the
            // catch-up is λ^(t + n − k) against the bank's λᵗ, which moves
            // the loss by at most that difference times (|θ|² + 1)/p₀.
            let norm2: f64 = bank_theta.iter().map(|v| v * v).sum();
            let prior_gap =
                lambda.powi(t) * (1.0 - lambda.powi(12 - k as i32)) * (norm2 + 1.0) / 1000.0;
            let bank_loss = nested.loss(k).unwrap();
            assert!(
                (loss - bank_loss).abs() <= 1e-9 * bank_loss + prior_gap,
                "λ = {lambda}, order {k}: {loss} against {bank_loss} (prior gap {prior_gap:e})"
            );
            for (a, b) in theta.iter().zip(&bank_theta) {
                let tol = if lambda == 1.0 { 1e-7 } else { 1e-4 };
                assert_relative_eq!(*a, *b, epsilon = tol, max_relative = tol);
            }
            if k < 12 {
                // The lagged loss is not the bank's: the catch-up matters.
                assert!(
                    (aud.loss(k).unwrap() - bank_loss).abs() > 1e-6 * bank_loss + 10.0 * prior_gap
                );
            }
        }
    }
}
