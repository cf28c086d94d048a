//! The estimator: convergence, the thesis's α/γ/ΔT form, the windup guard,
//! on-line resizing, and the adaptive controller around it.

use approx::assert_relative_eq;
use gpcmod::control::adaptive::{AdaptiveGpc, AdaptiveGpcConfig, N2Schedule, N2Switch};
use gpcmod::control::gpc::GpcConfig;
use gpcmod::estimate::rls::{Rls, RlsConfig};
use gpcmod::sim::signal::Signal;

/// y(t) = 1.5 y(t−1) − 0.7 y(t−2) + 1.0 u(t−1) + 0.5 u(t−2): θ = [−1.5, 0.7, 1.0, 0.5].
const TRUE: [f64; 4] = [-1.5, 0.7, 1.0, 0.5];

fn identify(cfg: RlsConfig, steps: usize) -> Rls {
    identify_behind(cfg, steps, 0)
}

/// RLS run on the plant of [`TRUE`] behind `delay` more samples of dead
/// time, y(t) = 1.5 y(t−1) − 0.7 y(t−2) + u(t−1−delay) + 0.5 u(t−2−delay),
/// under a PRBS.
fn identify_behind(cfg: RlsConfig, steps: usize, delay: usize) -> Rls {
    let mut rls = Rls::new(cfg).unwrap();
    let mut u = Signal::Prbs {
        amplitude: 1.0,
        hold: 3,
        seed: 7,
    }
    .sampler(1.0)
    .unwrap();
    let (mut y1, mut y2) = (0.0, 0.0);
    // u(t−1), u(t−2), … newest first.
    let mut u_past = vec![0.0; delay + 2];
    for _ in 0..steps {
        let y =
            -TRUE[0] * y1 - TRUE[1] * y2 + TRUE[2] * u_past[delay] + TRUE[3] * u_past[delay + 1];
        let ut = u.next().unwrap();
        rls.update(y, ut).unwrap();
        (y2, y1) = (y1, y);
        u_past.rotate_right(1);
        u_past[0] = ut;
    }
    rls
}

#[test]
fn converges_to_the_true_parameters_on_exciting_data() {
    let rls = identify(
        RlsConfig {
            order: 2,
            p0: 1e6,
            max_trace: 1e9,
            ..Default::default()
        },
        300,
    );
    for (t, e) in rls.theta().iter().zip(TRUE) {
        assert_relative_eq!(*t, e, epsilon = 1e-6);
    }
}

/// sᵀPs, the variance factor of the gain B̂(1), is the sum of P over B̂'s
/// block, and shrinks as the data pin the gain down.
#[test]
fn the_gain_variance_factor_sums_the_b_block_of_p() {
    let cfg = RlsConfig {
        order: 2,
        ..Default::default()
    };
    let early = identify(cfg.clone(), 1).gain_variance_factor();
    let rls = identify(cfg, 40);
    let d = rls.parameters();
    let p = rls.covariance();
    let b_block: f64 = (2..d)
        .flat_map(|i| (2..d).map(move |j| (i, j)))
        .map(|(i, j)| p[i * d + j])
        .sum();
    assert_relative_eq!(rls.gain_variance_factor(), b_block, max_relative = 1e-12);
    assert!(rls.gain_variance_factor() > 0.0);
    assert!(rls.gain_variance_factor() < 1e-3 * early, "{early}");
}

#[test]
fn thesis_gain_form_with_alpha_equal_delta_t_is_rls_with_scaled_gamma() {
    // α P φ e / (γ + ΔT φᵀPφ) with α = ΔT equals P φ e / (γ/ΔT + φᵀPφ).
    let thesis = identify(
        RlsConfig {
            order: 2,
            alpha: 0.01,
            delta_t: 0.01,
            gamma: 0.02,
            ..Default::default()
        },
        50,
    );
    let classic = identify(
        RlsConfig {
            order: 2,
            gamma: 2.0,
            ..Default::default()
        },
        50,
    );
    for (a, b) in thesis.theta().iter().zip(classic.theta()) {
        assert_relative_eq!(a, b, max_relative = 1e-9);
    }
    // α > ΔT could make P indefinite: rejected, naming the parameter.
    let err = Rls::new(RlsConfig {
        alpha: 1.0,
        delta_t: 0.01,
        ..Default::default()
    })
    .unwrap_err()
    .to_string();
    assert!(err.contains("estimator.alpha"), "{err}");
}

#[test]
fn windup_guard_keeps_p_bounded_on_all_zero_data() {
    // With forgetting and no excitation, P would grow as 0.95^{−t}: 1e2227 after 1e5 steps.
    let cfg = RlsConfig {
        order: 3,
        forgetting: 0.95,
        p0: 100.0,
        max_trace: 1e6,
        ..Default::default()
    };
    let mut rls = Rls::new(cfg).unwrap();
    let mut limited = 0;
    for _ in 0..100_000 {
        let s = rls.update(0.0, 0.0).unwrap();
        limited += s.trace_limited as usize;
    }
    assert!(rls.trace() <= 1e6 * (1.0 + 1e-12) && rls.trace() > 1e5);
    assert!(limited > 0);
    assert!(rls.theta().iter().all(|t| *t == 0.0));
    // Excitation afterwards still identifies the system, without blowing up.
    let mut u = Signal::Prbs {
        amplitude: 1.0,
        hold: 2,
        seed: 3,
    }
    .sampler(1.0)
    .unwrap();
    let (mut y1, mut y2, mut y3, mut u1) = (0.0, 0.0, 0.0, 0.0);
    for _ in 0..400 {
        let y = 0.5 * y1 + 0.2 * y2 - 0.1 * y3 + 2.0 * u1;
        let ut = u.next().unwrap();
        rls.update(y, ut).unwrap();
        (y3, y2, y1, u1) = (y2, y1, y, ut);
    }
    assert!(rls.theta().iter().all(|t| t.is_finite()));
    assert_relative_eq!(rls.b()[0], 2.0, epsilon = 1e-6);
}

#[test]
fn non_finite_measurements_are_rejected_without_change() {
    let mut rls = identify(
        RlsConfig {
            order: 2,
            ..Default::default()
        },
        20,
    );
    let before = rls.theta().to_vec();
    assert!(rls
        .update(f64::NAN, 0.0)
        .unwrap_err()
        .to_string()
        .contains("`y`"));
    assert!(rls
        .update(0.0, f64::INFINITY)
        .unwrap_err()
        .to_string()
        .contains("`u`"));
    assert_eq!(rls.theta(), &before[..]);
}

#[test]
fn resize_keeps_shared_coefficients_and_their_covariance() {
    let mut rls = identify(
        RlsConfig {
            order: 2,
            p0: 50.0,
            ..Default::default()
        },
        100,
    );
    let (theta, p) = (rls.theta().to_vec(), rls.covariance().to_vec());
    rls.resize(3).unwrap();
    assert_eq!(
        rls.theta(),
        &[theta[0], theta[1], 0.0, theta[2], theta[3], 0.0]
    );
    let p3 = rls.covariance();
    // Old index (block, lag) → new index block·3 + lag.
    let map = [0usize, 1, 3, 4];
    for (i, &ni) in map.iter().enumerate() {
        for (j, &nj) in map.iter().enumerate() {
            assert_eq!(p3[ni * 6 + nj], p[i * 4 + j]);
        }
    }
    for k in [2usize, 5] {
        assert_eq!(p3[k * 6 + k], 50.0);
        for j in (0..6).filter(|j| *j != k) {
            assert_eq!(p3[k * 6 + j], 0.0);
        }
    }
    rls.resize(1).unwrap();
    assert_eq!(rls.theta(), &[theta[0], theta[2]]);
    assert!(rls.resize(0).is_err());
}

#[test]
fn an_extended_b_finds_an_untold_sample_of_dead_time_as_a_zero_b1() {
    let rls = identify_behind(
        RlsConfig {
            order: 2,
            b_extra: 1,
            p0: 1e6,
            max_trace: 1e9,
            ..Default::default()
        },
        300,
        1,
    );
    assert_eq!((rls.order(), rls.nb(), rls.parameters()), (2, 3, 5));
    let want = [TRUE[0], TRUE[1], 0.0, TRUE[2], TRUE[3]];
    for (t, e) in rls.theta().iter().zip(want) {
        assert_relative_eq!(*t, e, epsilon = 1e-6);
    }
    assert_eq!(rls.b().len(), 3);
    assert_eq!(rls.covariance().len(), 25);
}

#[test]
fn restructuring_the_extended_b_keeps_the_shared_coefficients() {
    let mut rls = identify_behind(
        RlsConfig {
            order: 2,
            b_extra: 1,
            p0: 50.0,
            ..Default::default()
        },
        100,
        1,
    );
    let (theta, p) = (rls.theta().to_vec(), rls.covariance());
    rls.resize(3).unwrap();
    // na 3, nb 4: a₃ and b₄ are new.
    assert_eq!(rls.nb(), 4);
    assert_eq!(
        rls.theta(),
        &[theta[0], theta[1], 0.0, theta[2], theta[3], theta[4], 0.0]
    );
    rls.restructure(3, 0).unwrap();
    assert_eq!(
        rls.theta(),
        &[theta[0], theta[1], 0.0, theta[2], theta[3], theta[4]]
    );
    let p6 = rls.covariance();
    // Old index (block, lag) → new index block·3 + lag.
    let map = [0usize, 1, 3, 4, 5];
    for (i, &ni) in map.iter().enumerate() {
        for (j, &nj) in map.iter().enumerate() {
            assert_eq!(p6[ni * 6 + nj], p[i * 5 + j]);
        }
    }
    assert!(rls.restructure(3, 5).is_err());
    assert_eq!(rls.parameters(), 6);
}

#[test]
fn an_extended_b_takes_a_prior_of_two_per_order_and_refuses_other_lengths() {
    let cfg = |theta0: Vec<f64>| RlsConfig {
        order: 2,
        b_extra: 1,
        theta0: Some(theta0),
        ..Default::default()
    };
    let rls = Rls::new(cfg(TRUE.to_vec())).unwrap();
    assert_eq!(rls.theta(), &[TRUE[0], TRUE[1], TRUE[2], TRUE[3], 0.0]);
    let full = vec![-1.5, 0.7, 0.0, 1.0, 0.5];
    assert_eq!(Rls::new(cfg(full.clone())).unwrap().theta(), &full[..]);
    let err = Rls::new(cfg(vec![0.1; 3])).unwrap_err().to_string();
    assert!(err.contains("estimator.theta0"), "{err}");
    let err = Rls::new(RlsConfig {
        b_extra: 5,
        ..Default::default()
    })
    .unwrap_err()
    .to_string();
    assert!(err.contains("estimator.b_extra"), "{err}");
}

fn controller(order: usize) -> AdaptiveGpc {
    AdaptiveGpc::new(AdaptiveGpcConfig {
        h: 1.0,
        estimator: RlsConfig {
            order,
            theta0: Some(if order == 1 {
                vec![-0.8, 0.4]
            } else {
                vec![-0.8, 0.0, 0.4, 0.0]
            }),
            ..Default::default()
        },
        gpc: GpcConfig {
            n1: 1,
            n2: 5,
            nu: 1,
            lambda: 0.1,
            ..GpcConfig::default()
        },
        ..Default::default()
    })
    .unwrap()
}

/// A first-order loop y = 0.8 y + 0.4 u (+ measurement noise `noise(t)`)
/// whose controller has observer root `t_pole`; returns (Σ Δu², final true
/// output, the controller).
fn observed_loop(
    t_pole: f64,
    prefilter: bool,
    theta0: Option<Vec<f64>>,
    p0: f64,
    noise: impl Fn(usize) -> f64,
    steps: usize,
) -> (Vec<f64>, f64, AdaptiveGpc) {
    let mut c = AdaptiveGpc::new(AdaptiveGpcConfig {
        h: 1.0,
        estimator: RlsConfig {
            order: 1,
            theta0,
            p0,
            ..Default::default()
        },
        gpc: GpcConfig {
            n2: 5,
            t_pole,
            t_degree: 2,
            ..GpcConfig::default()
        },
        prefilter,
        ..Default::default()
    })
    .unwrap();
    let (mut y, mut u) = (0.0, 0.0);
    let w = vec![1.0; 5];
    let mut du = vec![];
    for t in 0..steps {
        y = 0.8 * y + 0.4 * u;
        let step = c.step(y + noise(t), 1.0, &w).unwrap();
        u = step.u;
        du.push(step.du);
    }
    (du, y, c)
}

/// A deterministic white-ish sequence in [−σ√3, σ√3] (variance σ²).
fn uniform_noise(sigma: f64) -> impl Fn(usize) -> f64 {
    move |t| {
        let x = (t as u64 + 1)
            .wrapping_mul(6_364_136_223_846_793_005)
            .rotate_left(29);
        sigma * 3f64.sqrt() * (2.0 * (x >> 11) as f64 / (1u64 << 53) as f64 - 1.0)
    }
}

#[test]
fn observer_leaves_the_noise_free_servo_response_unchanged() {
    let truth = || Some(vec![-0.8, 0.4]);
    let (plain, y_plain, _) = observed_loop(0.0, true, truth(), 1e3, |_| 0.0, 80);
    for prefilter in [true, false] {
        let (observed, y, c) = observed_loop(0.8, prefilter, truth(), 1e3, |_| 0.0, 80);
        for (a, b) in plain.iter().zip(&observed) {
            assert_relative_eq!(a, b, max_relative = 1e-9, epsilon = 1e-12);
        }
        assert_relative_eq!(y, y_plain, max_relative = 1e-9);
        assert_relative_eq!(c.estimator().theta()[0], -0.8, epsilon = 1e-9);
    }
}

#[test]
fn observer_filters_measurement_noise_out_of_the_input() {
    // The model held at the truth (a tiny P₀), σ = 0.01: the input's moves
    // under noise alone, with T = 1 and T = (1 − 0.8q⁻¹)².
    let truth = || Some(vec![-0.8, 0.4]);
    let energy = |t_pole: f64| {
        let (du, y, _) = observed_loop(t_pole, true, truth(), 1e-12, uniform_noise(0.01), 2000);
        assert!((y - 1.0).abs() < 0.05, "T root {t_pole}: y = {y}");
        du[100..].iter().map(|d| d * d).sum::<f64>()
    };
    let (plain, observed) = (energy(0.0), energy(0.8));
    assert!(
        observed < 0.2 * plain,
        "Σ Δu²: {observed:e} with T, {plain:e} without"
    );
}

#[test]
fn prefiltered_estimator_identifies_the_plant_from_a_cold_start() {
    // θ₀ = 0: probing, then control; the estimator sees y/T and u/T.
    let (_, y, c) = observed_loop(0.5, true, None, 1e4, |_| 0.0, 400);
    let theta = c.estimator().theta();
    assert_relative_eq!(theta[0], -0.8, epsilon = 1e-6);
    assert_relative_eq!(theta[1], 0.4, epsilon = 1e-6);
    assert_relative_eq!(y, 1.0, epsilon = 1e-6);
    assert!(c.estimator_filtered());
}

#[test]
fn adaptive_loop_tracks_a_first_order_plant() {
    // Plant y(t) = 0.8 y(t−1) + 0.4 u(t−1); model initialised at the truth.
    let mut c = controller(1);
    let (mut y, mut u) = (0.0, 0.0);
    let w = vec![1.0; 5];
    for _ in 0..60 {
        y = 0.8 * y + 0.4 * u;
        u = c.step(y, 1.0, &w).unwrap().u;
    }
    assert_relative_eq!(y, 1.0, epsilon = 1e-6);
    assert!(c.cost().j < 1e-20, "exact model, no prediction error");
}

#[test]
fn input_and_rate_limits_hold_and_do_not_wind_up() {
    let mut c = AdaptiveGpc::new(AdaptiveGpcConfig {
        h: 1.0,
        estimator: RlsConfig {
            order: 1,
            theta0: Some(vec![-0.8, 0.4]),
            ..Default::default()
        },
        gpc: GpcConfig {
            n1: 1,
            n2: 5,
            nu: 1,
            lambda: 0.01,
            ..GpcConfig::default()
        },
        u_min: -0.3,
        u_max: 0.3,
        du_max: 0.05,
        ..Default::default()
    })
    .unwrap();
    let (mut y, mut u, mut u_prev) = (0.0, 0.0, 0.0);
    let mut hit_max = false;
    for k in 0..200 {
        let w = if k < 100 { 5.0 } else { 0.0 }; // unreachable while saturated
        y = 0.8 * y + 0.4 * u;
        let s = c.step(y, w, &[w; 5]).unwrap();
        u = s.u;
        assert!((-0.3 - 1e-15..=0.3 + 1e-15).contains(&u));
        assert!((u - u_prev).abs() <= 0.05 + 1e-15);
        assert_relative_eq!(s.du, u - u_prev, epsilon = 1e-15);
        hit_max |= u == 0.3;
        u_prev = u;
        if k == 120 {
            // No windup: 20 samples after the setpoint drops, u has left the limit.
            assert!(u < 0.3, "u stuck at the limit: {u}");
        }
    }
    assert!(hit_max);
    assert!(y.abs() < 1e-3, "settles at the new setpoint: {y}");
}

#[test]
fn n2_schedule_switches_after_the_set_time_and_resets_on_a_setpoint_change() {
    let mut c = AdaptiveGpc::new(AdaptiveGpcConfig {
        h: 0.1,
        estimator: RlsConfig {
            order: 1,
            theta0: Some(vec![-0.8, 0.4]),
            ..Default::default()
        },
        gpc: GpcConfig {
            n1: 1,
            n2: 3,
            nu: 1,
            lambda: 0.1,
            ..GpcConfig::default()
        },
        n2_schedule: Some(N2Schedule {
            n2_final: 8,
            switch: N2Switch::AfterTime { seconds: 0.5 },
        }),
        ..Default::default()
    })
    .unwrap();
    let mut n2s = vec![];
    for k in 0..20 {
        let w = if k < 10 { 1.0 } else { -1.0 };
        n2s.push(c.step(0.0, w, &[w; 8]).unwrap().n2);
    }
    assert_eq!(&n2s[..5], &[3, 3, 3, 3, 3]);
    assert_eq!(n2s[6], 8);
    assert_eq!(
        n2s[10], 3,
        "back to the short horizon at the setpoint change"
    );
    assert_eq!(n2s[16], 8);
}

#[test]
fn order_change_is_bumpless_in_u() {
    let mut c = controller(1);
    let (mut y, mut u) = (0.0, 0.0);
    for _ in 0..30 {
        y = 0.8 * y + 0.4 * u;
        u = c.step(y, 1.0, &[1.0; 5]).unwrap().u;
    }
    let before = c.last_input();
    c.set_order(2).unwrap();
    assert_eq!(c.order(), 2);
    assert_eq!(c.last_input(), before);
    // The rebuilt regressor predicts the next output as before: no error spike.
    y = 0.8 * y + 0.4 * u;
    let s = c.step(y, 1.0, &[1.0; 5]).unwrap();
    assert!(s.error.abs() < 1e-9, "prediction error {}", s.error);
    assert!(
        (s.u - before).abs() < 1e-6,
        "u jumped from {before} to {}",
        s.u
    );
}

#[test]
fn bad_controller_configuration_is_rejected_by_name() {
    let err = |c: AdaptiveGpcConfig| AdaptiveGpc::new(c).unwrap_err().to_string();
    assert!(err(AdaptiveGpcConfig {
        estimator: RlsConfig {
            order: 0,
            ..Default::default()
        },
        ..Default::default()
    })
    .contains("estimator.order"));
    assert!(err(AdaptiveGpcConfig {
        gpc: GpcConfig {
            n1: 3,
            n2: 2,
            ..Default::default()
        },
        ..Default::default()
    })
    .contains("gpc.n2"));
    assert!(err(AdaptiveGpcConfig {
        gpc: GpcConfig {
            lambda: -0.1,
            ..Default::default()
        },
        ..Default::default()
    })
    .contains("gpc.lambda"));
    assert!(err(AdaptiveGpcConfig {
        u_min: 1.0,
        u_max: 0.0,
        ..Default::default()
    })
    .contains("u_min"));
    assert!(err(AdaptiveGpcConfig {
        h: f64::NAN,
        ..Default::default()
    })
    .contains("`h`"));
    assert!(err(AdaptiveGpcConfig {
        estimator: RlsConfig {
            forgetting: 1.5,
            ..Default::default()
        },
        ..Default::default()
    })
    .contains("estimator.forgetting"));
    let mut c = controller(1);
    assert!(c.step(f64::NAN, 0.0, &[0.0; 5]).is_err());
    assert!(c.step(0.0, f64::INFINITY, &[0.0; 5]).is_err());
}

#[test]
fn rounding_loss_of_positive_definiteness_is_caught_and_reset() {
    // Slowly varying, collinear regressors with forgetting: P becomes
    // ill-conditioned enough that rounding makes it indefinite.
    let mut rls = Rls::new(RlsConfig {
        order: 12,
        forgetting: 0.999,
        gamma: 0.999,
        max_trace: 1e12,
        ..Default::default()
    })
    .unwrap();
    let mut resets = 0;
    for k in 0u64..50_000 {
        let u = if (k * 2654435761) % 7 < 3 { 1.0 } else { -1.0 };
        let y = (0.01 * k as f64).sin() + 0.3 * u;
        let s = rls.update(y, u).unwrap();
        if s.covariance_reset {
            resets += 1;
        }
        assert!(rls.theta().iter().all(|t| t.is_finite()));
    }
    assert!(
        resets > 0,
        "the data did not provoke a loss of definiteness"
    );
    let d = 24;
    assert!((0..d).all(|i| rls.covariance()[i * d + i] > 0.0));
}

/// Data of the 2nd-order TRUE system under PRBS, newest first.
fn true_system_data(steps: usize) -> (Vec<f64>, Vec<f64>) {
    let mut u = Signal::Prbs {
        amplitude: 1.0,
        hold: 3,
        seed: 11,
    }
    .sampler(1.0)
    .unwrap();
    let (mut ys, mut us) = (vec![], vec![]);
    let (mut y1, mut y2, mut u1, mut u2) = (0.0, 0.0, 0.0, 0.0);
    for _ in 0..steps {
        let y = -TRUE[0] * y1 - TRUE[1] * y2 + TRUE[2] * u1 + TRUE[3] * u2;
        let ut = u.next().unwrap();
        ys.push(y);
        us.push(ut);
        (y2, y1, u2, u1) = (y1, y, u1, ut);
    }
    ys.reverse();
    us.reverse();
    (ys, us)
}

#[test]
fn refit_re_estimates_the_new_order_from_the_window() {
    let (ys, us) = true_system_data(200);
    // An order-1 estimator has seen the data (it cannot fit them).
    let mut under = Rls::new(RlsConfig {
        order: 1,
        p0: 1e6,
        max_trace: 1e12,
        ..Default::default()
    })
    .unwrap();
    for k in (0..ys.len()).rev() {
        under.update(ys[k], us[k]).unwrap();
    }
    let next_y = -TRUE[0] * ys[0] - TRUE[1] * ys[1] + TRUE[2] * us[0] + TRUE[3] * us[1];
    // The thesis's change: shared coefficients kept, the new ones start at zero.
    let mut resized = under.clone();
    resized.resize(2).unwrap();
    resized.set_history(&ys[..2], &us[..2]);
    let resized_error = (next_y - resized.predict()).abs();
    // Refit over the last 50 samples: the true model, and the regressor of the true past.
    let mut refit = under.clone();
    refit.refit(2, &ys, &us, 50).unwrap();
    assert_eq!(refit.order(), 2);
    for (got, want) in refit.theta().iter().zip(TRUE) {
        assert!((got - want).abs() < 1e-6, "θ = {:?}", refit.theta());
    }
    assert!((next_y - refit.predict()).abs() < 1e-6);
    assert!(
        resized_error > 1e-2,
        "resize alone predicts within {resized_error}"
    );
    // Fewer samples than the window (plus the order) shorten it; none keeps θ.
    let mut short = under.clone();
    short.refit(2, &ys[..10], &us[..10], 50).unwrap();
    assert!((next_y - short.predict()).abs() < 1e-3);
    let mut none = under.clone();
    none.refit(2, &[], &[], 50).unwrap();
    assert_eq!(none.theta()[0], under.theta()[0]);
    assert_eq!(none.theta()[1], 0.0);
}

/// Data scaled by a, refitted from P₀/a²: the same θ as the unscaled data
/// from P₀ (the prior weighs the same against the window), whatever its
/// ridge does to a short, ill-conditioned window.
#[test]
fn refit_from_a_scaled_prior_is_invariant_to_the_signal_level() {
    let (ys, us) = true_system_data(40);
    let start = || {
        Rls::new(RlsConfig {
            order: 1,
            p0: 1.0,
            max_trace: 1e12,
            theta0: Some(vec![-0.5, 0.2]),
            ..Default::default()
        })
        .unwrap()
    };
    let mut plain = start();
    plain.refit_from(2, &ys, &us, 6, 1.0).unwrap();
    for a in [0.1, 5.0] {
        let (ya, ua): (Vec<f64>, Vec<f64>) = (
            ys.iter().map(|y| a * y).collect(),
            us.iter().map(|u| a * u).collect(),
        );
        let mut scaled = start();
        scaled.refit_from(2, &ya, &ua, 6, 1.0 / (a * a)).unwrap();
        for (s, p) in scaled.theta().iter().zip(plain.theta()) {
            assert!(
                (s - p).abs() <= 1e-9 * p.abs().max(1.0),
                "a = {a}: {:?} against {:?}",
                scaled.theta(),
                plain.theta()
            );
        }
        // From the unscaled P₀ the ridge weighs differently: another θ.
        let mut unscaled = start();
        unscaled.refit_from(2, &ya, &ua, 6, 1.0).unwrap();
        assert!(unscaled
            .theta()
            .iter()
            .zip(plain.theta())
            .any(|(s, p)| (s - p).abs() > 1e-6));
    }
    assert!(start()
        .refit_from(2, &ys, &us, 6, 0.0)
        .unwrap_err()
        .to_string()
        .contains("estimator.p0"));
}

/// A controller with MOD and an extended B around y(t) = 0.9 y(t−1) +
/// 0.1 u(t−2), one sample of dead time it is not told.
fn extended_loop() -> gpcmod::order::controller::ModGpc {
    use gpcmod::order::machine::ModConfig;
    let cfg = AdaptiveGpcConfig {
        estimator: RlsConfig {
            order: 2,
            b_extra: 1,
            ..Default::default()
        },
        ..Default::default()
    };
    let m = ModConfig {
        n_min: 1,
        n_max: 4,
        ..ModConfig::default()
    };
    gpcmod::order::controller::ModGpc::new(cfg, Some(m)).unwrap()
}

/// Steps `c` from sample `k0` for `steps` samples on the plant state
/// (y, u(t−1), u(t−2)); returns the inputs.
fn run_extended(
    c: &mut gpcmod::order::controller::ModGpc,
    plant: &mut (f64, f64, f64),
    k0: usize,
    steps: usize,
) -> Vec<f64> {
    let w = vec![1.0; c.controller().config().max_n2()];
    let mut out = vec![];
    for k in k0..k0 + steps {
        let (y, u1, u2) = *plant;
        let u = c.step(k as f64 * 0.01, y, 1.0, &w).unwrap().control.u;
        *plant = (0.9 * y + 0.1 * u2, u, u1);
        out.push(u);
    }
    out
}

#[test]
fn an_extended_bs_state_round_trips_before_and_after_mod_ends_it() {
    use gpcmod::snapshot::{Restore, Save, SnapshotReader, SnapshotWriter};
    let mut c = extended_loop();
    let mut plant = (0.0, 0.0, 0.0);
    run_extended(&mut c, &mut plant, 0, 20);
    let mut k0 = 20;
    for (steps, extended) in [(180, true), (50, false)] {
        let est = c.controller().estimator();
        assert_eq!(est.nb() > est.order(), extended, "at sample {k0}");
        let mut w = SnapshotWriter::default();
        c.save(&mut w);
        let bytes = w.into_bytes();
        let at = plant;
        let first = run_extended(&mut c, &mut plant, k0, steps);
        // Into a fresh controller configured with the extension.
        let mut fresh = extended_loop();
        fresh.restore(&mut SnapshotReader::new(&bytes)).unwrap();
        let mut again = at;
        assert_eq!(first, run_extended(&mut fresh, &mut again, k0, steps));
        k0 += steps;
    }
    // The second state, saved after MOD's first look-ahead ended the
    // extension, held nb = na and went into a controller built with
    // nb = na + 1.
}
