//! Each transition of the MOD state machine (docs/mod.md), driven with
//! synthetic prediction errors so that J and J̇ are known exactly.

use approx::assert_relative_eq;
use gpcmod::order::machine::{LoopSample, ModConfig, ModOrder, ModState, Modelling};

const H: f64 = 0.01;

/// A config with simple numbers: T_U = 0.5 s, T_C ∈ [1, 2] s, K_wait = 3,
/// NUDT = 5, NODT = 4, orders 2..=10.
fn cfg() -> ModConfig {
    ModConfig {
        t_u: 0.5,
        t_c_min: 1.0,
        t_c_max: 2.0,
        k_wait: 3,
        nudt: 5,
        nodt: 4,
        n_min: 2,
        n_max: 10,
        dum: 2,
        dom: 1,
        ..ModConfig::flexible_link()
    }
}

/// An error whose square over one sample gives J̇ = jdot (J̇ = e²/h).
fn err_for(jdot: f64) -> f64 {
    (jdot * H).sqrt()
}

#[test]
fn under_modelling_is_accepted_after_k_wait_samples_and_grows_the_order() {
    let mut m = ModOrder::new(cfg(), H, 4).unwrap();
    let e = err_for(1.0); // J̇ = 1 ≥ J̇_RU = 1e-3; J reaches 1e-2 ≥ J_RU = 1e-4 at once
    assert!(m.step(0.00, e).is_none());
    assert_eq!(
        m.state(),
        ModState::Pending {
            kind: Modelling::Under,
            count: 1
        }
    );
    assert!(m.step(0.01, e).is_none());
    let change = m
        .step(0.02, e)
        .expect("accepted at the third consecutive indication");
    assert_eq!((change.from, change.to), (4, 6));
    assert!(change.reason.starts_with("under"), "{}", change.reason);
    assert!(change.reason.contains("J = "), "{}", change.reason);
    assert_eq!(m.state(), ModState::Settling { remaining: 5 });
    assert_eq!(m.t_order(), 0.0);
}

#[test]
fn an_indication_that_stops_resets_the_count() {
    let mut m = ModOrder::new(cfg(), H, 4).unwrap();
    m.step(0.00, err_for(1.0));
    m.step(0.01, err_for(1.0));
    // J stays ≥ J_RU but J̇ falls below J̇_RU: no indication.
    m.step(0.02, 0.0);
    assert_eq!(m.state(), ModState::Watching);
    assert!(m.step(0.03, err_for(1.0)).is_none());
    assert_eq!(
        m.state(),
        ModState::Pending {
            kind: Modelling::Under,
            count: 1
        }
    );
}

#[test]
fn settling_blocks_evaluation_then_a_new_epoch_starts() {
    let mut m = ModOrder::new(cfg(), H, 4).unwrap();
    for k in 0..3 {
        m.step(k as f64 * H, err_for(1.0));
    }
    // NUDT = 5 samples of waiting: even huge errors change nothing.
    for k in 0..5 {
        assert!(m.step(0.1 + k as f64 * H, err_for(100.0)).is_none());
    }
    assert_eq!(m.state(), ModState::Watching);
    assert_eq!(m.cost().j, 0.0, "the epoch's J restarts after the wait");
    assert_eq!(m.order(), 6);
}

#[test]
fn over_modelling_in_the_rise_phase_shrinks_the_order() {
    let mut m = ModOrder::new(cfg(), H, 8).unwrap();
    // Past T_U (so not under), before T_C: J ≥ J_RO = 1e-6 and J̇ ≥ J̇_RO = 1e-5,
    // but J̇ < J̇_RU = 1e-3.
    let mut change = None;
    for k in 0..100 {
        let e = if k < 60 { 0.0 } else { err_for(1e-4) };
        if let Some(c) = m.step(k as f64 * H, e) {
            change = Some((k, c));
            break;
        }
    }
    let (k, c) = change.expect("over-modelling detected");
    assert!(k >= 60 + 2, "needs K_wait samples: fired at {k}");
    assert_eq!((c.from, c.to), (8, 7));
    assert!(c.reason.starts_with("over (t < T_C)"), "{}", c.reason);
    assert_eq!(m.state(), ModState::Settling { remaining: 4 });
}

#[test]
fn correct_modelling_at_t_c_converges_and_over_modelling_after_t_c_uses_the_zero_slope_bounds() {
    // The thesis's decisions (no noise estimate): the zero-slope rule is −DOM.
    let thesis = ModConfig {
        noise_estimate: false,
        ..cfg()
    };
    let mut m = ModOrder::new(thesis, H, 6).unwrap();
    // Tiny errors: J ≪ J_Zm; at t = T_Cmin the slope is zero → Converged.
    for k in 0..=100 {
        assert!(m.step(k as f64 * H, 1e-9).is_none());
    }
    assert_eq!(m.state(), ModState::Converged);
    assert_eq!(m.modelling(), Modelling::Correct);
    // After T_C: J ≥ J_ZO = 1e-8 and J̇ ≥ J̇_ZO = 1e-8 (but far below J̇_RU) → over.
    let e = err_for(1e-6);
    let mut fired = None;
    for k in 0..50 {
        if let Some(c) = m.step(1.01 + k as f64 * H, e) {
            fired = Some(c);
            break;
        }
    }
    let c = fired.expect("zero-slope over-modelling");
    assert!(c.reason.starts_with("over (t ≥ T_C)"), "{}", c.reason);
    assert_eq!((c.from, c.to), (6, 5));
}

#[test]
fn a_converged_loop_whose_error_rises_reopens_its_epoch_instead_of_dropping_an_order() {
    // The default (noise estimate on): the same rise after Converged starts
    // the epoch over; its J rules' over indications are not acted on, and
    // the look-ahead waits NODT samples for a window of the new behaviour.
    let mut m = converged_at(6, cfg());
    let rows = 100; // a full refit buffer
    assert!(
        m.lookahead_due(rows).is_some(),
        "the converged epoch's check"
    );
    let e = err_for(1e-6);
    assert!(m.step(1.01, e).is_none());
    assert_eq!(m.state(), ModState::Watching);
    assert_eq!(m.t_order(), 0.0);
    assert_eq!(m.modelling(), Modelling::Undecided);
    // The rise continues through the re-opened epoch's rise phase, where
    // J ≥ J_RO and J̇ ≥ J̇_RO would be over: nothing is executed.
    let mut t = 1.02;
    for _ in 0..150 {
        assert!(m.step(t, err_for(1e-4)).is_none(), "t = {t}");
        t += H;
    }
    assert_eq!(m.order(), 6);
    // NODT = 4 samples in, the look-ahead may judge the new window.
    let mut m = converged_at(6, cfg());
    m.step(1.01, e);
    for k in 0..4 {
        assert!(m.lookahead_due(rows).is_none(), "sample {k}");
        m.step(1.02 + k as f64 * H, 1e-9);
    }
    assert!(m.lookahead_due(rows).is_some());
    // Under-modelling is still acted on in it, at once after K_wait.
    let mut m = converged_at(4, cfg());
    m.step(1.01, e);
    let fired = (0..10).find_map(|k| m.step(1.02 + k as f64 * H, err_for(10.0)));
    assert_eq!(fired.map(|c| (c.from, c.to)), Some((4, 6)));
}

#[test]
fn a_converged_loop_still_detects_a_new_under_modelling() {
    // A mode that appears late: under-modelling is watched at any t once converged.
    let mut m = ModOrder::new(cfg(), H, 4).unwrap();
    for k in 0..=150 {
        m.step(k as f64 * H, 1e-9);
    }
    assert_eq!(m.state(), ModState::Converged);
    let mut fired = None;
    for k in 0..10 {
        if let Some(c) = m.step(1.6 + k as f64 * H, err_for(10.0)) {
            fired = Some(c);
            break;
        }
    }
    assert_eq!(fired.map(|c| (c.from, c.to)), Some((4, 6)));
}

#[test]
fn order_bounds_clamp_the_steps_and_a_change_at_a_bound_is_not_made() {
    let mut m = ModOrder::new(ModConfig { dum: 6, ..cfg() }, H, 8).unwrap();
    let mut c = None;
    for k in 0..3 {
        c = m.step(k as f64 * H, err_for(1.0));
    }
    assert_eq!(c.map(|c| c.to), Some(10), "8 + 6 clamped to n_max = 10");
    let mut m = ModOrder::new(cfg(), H, 10).unwrap();
    for k in 0..10 {
        assert!(
            m.step(k as f64 * H, err_for(1.0)).is_none(),
            "already at n_max"
        );
    }
    assert_eq!(m.order(), 10);
}

#[test]
fn disabled_mod_never_changes_anything() {
    let mut m = ModOrder::new(
        ModConfig {
            enabled: false,
            ..cfg()
        },
        H,
        4,
    )
    .unwrap();
    for k in 0..500 {
        assert!(m.step(k as f64 * H, err_for(1.0)).is_none());
    }
    assert_eq!(m.order(), 4);
}

#[test]
fn bad_parameters_are_rejected_by_name() {
    let err = |c: ModConfig, n0: usize| ModOrder::new(c, H, n0).unwrap_err().to_string();
    assert!(err(
        ModConfig {
            n_min: 5,
            n_max: 4,
            ..cfg()
        },
        4
    )
    .contains("mod.n_min"));
    assert!(err(
        ModConfig {
            t_c_max: 0.5,
            ..cfg()
        },
        4
    )
    .contains("mod.t_c_max"));
    assert!(err(ModConfig { t_u: 1.5, ..cfg() }, 4).contains("mod.t_u"));
    assert!(err(
        ModConfig {
            j_ru: f64::NAN,
            ..cfg()
        },
        4
    )
    .contains("mod.j_ru"));
    assert!(err(ModConfig { dum: 0, ..cfg() }, 4).contains("mod.dum"));
    assert!(err(
        ModConfig {
            cancellation_tolerance: -1e-3,
            ..cfg()
        },
        4
    )
    .contains("mod.cancellation_tolerance"));
    assert!(err(
        ModConfig {
            noise_std: -1e-4,
            ..cfg()
        },
        4
    )
    .contains("mod.noise_std"));
    assert!(err(
        ModConfig {
            refit_window: 1_000_000,
            ..cfg()
        },
        4
    )
    .contains("mod.refit_window"));
    assert!(err(cfg(), 12).contains("estimator.order"));
    assert!(ModConfig::preset("hydraulic").is_ok());
    assert!(ModConfig::preset("excavator")
        .unwrap_err()
        .to_string()
        .contains("mod.preset"));
}

/// Drives a fresh MOD at order `n` to Converged with tiny errors past T_C.
fn converged_at(n: usize, c: ModConfig) -> ModOrder {
    let mut m = ModOrder::new(c, H, n).unwrap();
    for k in 0..=100 {
        assert!(m.step(k as f64 * H, 1e-9).is_none());
    }
    assert_eq!(m.state(), ModState::Converged);
    m
}

#[test]
fn a_converged_model_is_checked_once_per_epoch_for_common_factors() {
    let mut m = ModOrder::new(cfg(), H, 6).unwrap();
    // Not before correct modelling is verified.
    m.step(0.0, 1e-9);
    assert!(!m.structure_check_due());
    let mut m = converged_at(6, cfg());
    assert!(m.structure_check_due());
    // No pair: nothing happens, and the check is not asked for again this epoch.
    assert!(m.structure(1.01, 0, f64::INFINITY).is_none());
    assert!(!m.structure_check_due());
    assert_eq!(m.state(), ModState::Converged);
    // A pair in the next epoch's converged model: over-modelling, −DOM at once.
    let mut m = converged_at(6, cfg());
    let c = m.structure(1.01, 2, 1e-4).expect("over-parametrised");
    assert_eq!((c.from, c.to), (6, 5));
    assert!(
        c.reason
            .starts_with("over (estimated model): 2 pole–zero pair(s)"),
        "{}",
        c.reason
    );
    assert_eq!(m.modelling(), Modelling::Over);
    assert_eq!(m.state(), ModState::Settling { remaining: 4 });
    // The step is min(DOM, pairs): a common factor of degree k makes the
    // model k orders too high, and no more.
    let three = ModConfig { dom: 3, ..cfg() };
    let c = converged_at(8, three).structure(1.01, 2, 1e-4).unwrap();
    assert_eq!((c.from, c.to), (8, 6));
    let c = converged_at(8, three).structure(1.01, 5, 1e-4).unwrap();
    assert_eq!((c.from, c.to), (8, 5));
    // The new epoch is checked again once it converges.
    for k in 0..4 {
        m.step(1.02 + k as f64 * H, 0.0);
    }
    for k in 0..=100 {
        m.step(1.1 + k as f64 * H, 1e-9);
    }
    assert!(m.structure_check_due());
    // At n_min nothing is executed and the state stays as it was: Converged,
    // or Watching when the check came at T_C without verified correct modelling.
    let mut m = converged_at(2, cfg());
    assert!(m.structure(1.01, 2, 1e-4).is_none());
    assert_eq!(m.state(), ModState::Converged);
    let mut m = ModOrder::new(cfg(), H, 2).unwrap();
    // J above J_Zm, J̇ zero: T_C at T_Cmin, neither correct nor mis-modelled.
    m.step(0.0, 1e-3);
    for k in 1..=100 {
        m.step(k as f64 * H, 0.0);
    }
    assert_eq!(m.state(), ModState::Watching);
    assert!(m.structure_check_due());
    assert!(m.structure(1.01, 2, 1e-4).is_none());
    assert_eq!(m.state(), ModState::Watching);
    let m = converged_at(
        6,
        ModConfig {
            cancellation_tolerance: 0.0,
            ..cfg()
        },
    );
    assert!(!m.structure_check_due());
}

#[test]
fn a_stable_loop_that_keeps_an_under_modelling_level_of_error_after_t_c_grows_the_order() {
    // No rise-phase over-modelling (J_RO out of reach); J̇ = 1e-4 < J̇_RU, so
    // nothing fires before T_C; J passes J_RU = 1e-4 at 1 s, T_C = T_Cmax = 2 s
    // (the slope never reaches J̇_Zm).
    let c = ModConfig { j_ro: 1.0, ..cfg() };
    let run = |c: ModConfig| {
        let mut m = ModOrder::new(c, H, 4).unwrap();
        (0..400).find_map(|k| m.step(k as f64 * H, err_for(1e-4)))
    };
    let change = run(c).expect("under after T_C");
    assert!(
        change.reason.starts_with("under (t ≥ T_C)"),
        "{}",
        change.reason
    );
    assert_eq!((change.from, change.to), (4, 6));
    assert!(change.t >= 2.0 - 1e-9, "{}", change.t);
    // Without it, the zero-slope over-modelling guard reads the same J as over.
    let change = run(ModConfig {
        under_after_t_c: false,
        ..c
    })
    .expect("over after T_C");
    assert!(
        change.reason.starts_with("over (t ≥ T_C)"),
        "{}",
        change.reason
    );
    assert_eq!((change.from, change.to), (4, 3));
}

/// The over-modelling errors of `over_modelling_in_the_rise_phase_shrinks_the_order`
/// with the input at a limit in the samples `saturated(k)` says: the sample
/// the change came at, the change, and MOD after it.
fn over_with_saturation(
    c: ModConfig,
    saturated: impl Fn(usize) -> bool,
) -> (usize, gpcmod::order::machine::OrderChange, ModOrder) {
    let mut m = ModOrder::new(c, H, 8).unwrap();
    for k in 0..100 {
        let e = if k < 60 { 0.0 } else { err_for(1e-4) };
        if let Some(c) = m.step_with_input(
            k as f64 * H,
            e,
            LoopSample {
                input_saturated: saturated(k),
                running_away: false,
            },
        ) {
            assert!(c.reason.starts_with("over (t < T_C)"), "{}", c.reason);
            return (k, c, m);
        }
    }
    panic!("no change");
}

#[test]
fn an_over_indication_while_the_input_mostly_sits_at_a_limit_grows_the_order() {
    // The indication is accepted at k = 62 (63 samples in the epoch). With
    // the input saturated in the first 32 of them (50.8 % > 50 %) it is read
    // as under: +DUM, NUDT; with 31 (49.2 %) it is believed: −DOM, NODT.
    let (k, _, m) = over_with_saturation(cfg(), |k| k < 32);
    assert_eq!(k, 62);
    assert_eq!(m.order(), 10);
    assert_eq!(m.state(), ModState::Settling { remaining: 5 });
    assert_eq!(m.modelling(), Modelling::Under);
    let (_, _, m) = over_with_saturation(cfg(), |k| k < 31);
    assert_eq!(m.order(), 7);
    assert_eq!(m.state(), ModState::Settling { remaining: 4 });
    // The log says why.
    let (_, change, _) = over_with_saturation(cfg(), |_| true);
    assert_eq!((change.from, change.to), (8, 10));
    assert!(
        change
            .reason
            .ends_with("read as under: the input sat at a limit in 100 % of the epoch (> 50 %)"),
        "{}",
        change.reason
    );
    // 1 switches the rule off; the epoch's count restarts at a change.
    let off = ModConfig {
        over_saturation_limit: 1.0,
        ..cfg()
    };
    let (_, _, m) = over_with_saturation(off, |_| true);
    assert_eq!(m.order(), 7);
    assert_eq!(m.saturation_fraction(), 0.0);
}

#[test]
fn the_saturation_limit_must_be_a_fraction() {
    for bad in [-0.1, 1.5, f64::NAN] {
        let c = ModConfig {
            over_saturation_limit: bad,
            ..cfg()
        };
        let e = ModOrder::new(c, H, 4).unwrap_err().to_string();
        assert!(e.contains("mod.over_saturation_limit"), "{e}");
    }
}

/// Prediction errors of a correct model under output noise σ seen through
/// Â = 1 + a₁q⁻¹ + …: e = Â(q⁻¹)v, variance σ²(1 + Σaᵢ²).
fn noisy_errors(sigma: f64, a: &[f64], samples: usize) -> Vec<f64> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let normal = Normal::new(0.0, sigma).unwrap();
    let v: Vec<f64> = (0..samples + a.len())
        .map(|_| normal.sample(&mut rng))
        .collect();
    (0..samples)
        .map(|k| {
            let now = k + a.len();
            v[now]
                + a.iter()
                    .enumerate()
                    .map(|(i, ai)| ai * v[now - 1 - i])
                    .sum::<f64>()
        })
        .collect()
}

#[test]
fn the_noise_floor_keeps_a_correct_noisy_model_from_reading_as_mis_modelled() {
    // An integrating plant's Â ≈ (1 − q⁻¹)²: 1 + Σaᵢ² = 6. σ = 1e-4 gives
    // a floor of 6e-8 per sample (J̇ ≈ 6e-6 > J̇_ZO = 1e-8 and J̇_RO = 1e-5 at
    // its peaks).
    let a = [-2.0, 1.0];
    let errors = noisy_errors(1e-4, &a, 400);
    let run = |noise_std: f64, extra: f64| {
        let mut m = ModOrder::new(ModConfig { noise_std, ..cfg() }, H, 4).unwrap();
        for (k, e) in errors.iter().enumerate() {
            m.set_estimated_a(&a);
            let e = if k >= 250 { e + extra } else { *e };
            if let Some(c) = m.step_with_input(k as f64 * H, e, LoopSample::default()) {
                return (Some(c), m.state());
            }
        }
        (None, m.state())
    };
    // Told nothing, MOD reads the noise as mis-modelling.
    let (change, _) = run(0.0, 0.0);
    assert!(change.is_some(), "the noise-free thresholds fire on noise");
    // Told σ, it converges and keeps the order.
    let (change, state) = run(1e-4, 0.0);
    assert!(change.is_none(), "{change:?}");
    assert_eq!(state, ModState::Converged);
    // A real under-modelling error on top of the noise is still seen.
    let (change, _) = run(1e-4, 0.1);
    let change = change.expect("under-modelling through the noise");
    assert!(change.reason.starts_with("under"), "{}", change.reason);
    assert_eq!((change.from, change.to), (4, 6));
}

#[test]
fn a_loop_that_runs_away_at_its_input_limit_grows_the_order_at_once() {
    // Tiny prediction errors (a well-predicted runaway: no cost guard fires)
    // and the input held at a limit while |w − y| grows.
    let away = LoopSample {
        input_saturated: true,
        running_away: true,
    };
    let held = LoopSample {
        input_saturated: true,
        running_away: false,
    };
    let run = |c: ModConfig, pattern: &dyn Fn(usize) -> LoopSample| {
        let mut m = ModOrder::new(c, H, 4).unwrap();
        (0..50).find_map(|k| {
            m.step_with_input(k as f64 * H, 1e-6, pattern(k))
                .map(|c| (k, c))
        })
    };
    // K_wait = 3 consecutive samples.
    let (k, change) = run(cfg(), &|_| away).expect("runaway");
    assert_eq!(k, 2);
    assert_eq!((change.from, change.to), (4, 6));
    assert!(
        change
            .reason
            .starts_with("under (runaway): the input at its limits for 3 samples"),
        "{}",
        change.reason
    );
    // An interruption restarts the count.
    let (k, _) = run(cfg(), &|k| if k == 2 { held } else { away }).unwrap();
    assert_eq!(k, 5);
    // Off, or never running away: nothing happens.
    let off = ModConfig {
        runaway_guard: false,
        ..cfg()
    };
    assert!(run(off, &|_| away).is_none());
    assert!(run(cfg(), &|_| held).is_none());
    // At n_max nothing is executed and a converged MOD stays converged.
    let mut m = converged_at(10, cfg());
    for k in 0..6 {
        assert!(m.step_with_input(1.01 + k as f64 * H, 1e-9, away).is_none());
    }
    assert_eq!(m.state(), ModState::Converged);
    // Not while settling after a change: the count starts with the new epoch.
    let mut m = ModOrder::new(cfg(), H, 4).unwrap();
    for k in 0..3 {
        m.step_with_input(k as f64 * H, 1e-6, away);
    }
    assert_eq!(m.state(), ModState::Settling { remaining: 5 });
    let fired: Vec<usize> = (3..19)
        .filter(|&k| m.step_with_input(k as f64 * H, 1e-6, away).is_some())
        .collect();
    assert_eq!(
        fired,
        vec![10, 18],
        "5 settling samples, then K_wait, each time"
    );
}

#[test]
fn an_epoch_past_t_c_with_the_input_mostly_at_its_limits_grows_the_order_once() {
    // Tiny prediction errors (no cost guard fires; J̇ stays above J̇_Zm, so
    // T_C comes at T_Cmax = 2 s) and the input at a limit in every sample:
    // past T_C the epoch is under-modelling by itself.
    let at = |saturated: bool| LoopSample {
        input_saturated: saturated,
        running_away: false,
    };
    let mut m = ModOrder::new(cfg(), H, 4).unwrap();
    let mut changes = vec![];
    for k in 0..400 {
        if let Some(c) = m.step_with_input(k as f64 * H, 1e-6, at(true)) {
            changes.push((k, c));
        }
    }
    assert_eq!(changes.len(), 1, "{changes:?}");
    let (k, c) = &changes[0];
    assert_eq!(
        *k, 203,
        "at the first end of a block of NODT = 4 samples past T_C = 2 s"
    );
    assert_eq!((c.from, c.to), (4, 6));
    assert!(
        c.reason.starts_with(
            "under (saturated epoch): past T_C the input at its limits in more than 50 % of the last NODT = 4 samples and in 100 % of the epoch's 204"
        ),
        "{}",
        c.reason
    );
    // The next epoch saturates as much: the rule has fired. Free samples
    // from k = 400 re-arm it; saturated again from k = 700, it fires once
    // the epoch's fraction is back above 50 % as well.
    let mut again = None;
    for k in 400..1400 {
        let saturated = !(400..700).contains(&k);
        if let Some(c) = m.step_with_input(k as f64 * H, 1e-6, at(saturated)) {
            again = Some(k);
            assert!(
                c.reason.starts_with("under (saturated epoch)"),
                "{}",
                c.reason
            );
            break;
        }
    }
    let again = again.expect("re-armed");
    assert!(again > 800, "fired at {again}");
    // 1 switches it off.
    let off = ModConfig {
        over_saturation_limit: 1.0,
        ..cfg()
    };
    let mut m = ModOrder::new(off, H, 4).unwrap();
    assert!((0..400).all(|k| m.step_with_input(k as f64 * H, 1e-6, at(true)).is_none()));
}

/// Least losses V_0 … V_10 of a window that order 4 misses by 7.7e-8 and
/// order 6 explains (the 2-mode link's step transient, docs/mod.md).
const WEAK_MODE: [f64; 11] = [
    1.0, 1.0, 1.0, 1.0, 7.7e-8, 3e-8, 2e-28, 1e-29, 1e-29, 1e-29, 1e-29,
];

/// An output-error loss that no window's reference fits within the noise:
/// the output-error window test does not apply, the least-squares one runs.
fn no_output_error(_k: usize) -> gpcmod::error::Result<f64> {
    Ok(f64::INFINITY)
}

/// A fresh MOD at order 4 (`cfg()`) that has run the look-ahead over
/// `rows` rows whose least losses V_k are `v[k]` (the caller's side).
fn look_ahead_from_4(
    v: &[f64],
    rows: usize,
) -> (ModOrder, Option<gpcmod::order::machine::OrderChange>) {
    let mut m = ModOrder::new(cfg(), H, 4).unwrap();
    let change = m
        .lookahead(0.59, rows, &mut |k| Ok(v[k]), &mut no_output_error)
        .unwrap();
    (m, change)
}

#[test]
fn the_look_ahead_is_asked_for_once_per_epoch_outside_settling_below_n_max() {
    let mut m = ModOrder::new(cfg(), H, 4).unwrap();
    // It asks for fits up to n_max.
    // Over the newest min(W, buffered − n_max) rows, once they are at
    // least 2 per parameter of n_max (2·2·10 = 40).
    assert_eq!(m.lookahead_due(1000), Some(100));
    assert_eq!(m.lookahead_due(50), Some(40));
    assert_eq!(m.lookahead_due(49), None);
    // Nothing found: not asked again in this epoch.
    let nothing = [1.0, 1.0, 1.0, 1.0, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6];
    assert!(m
        .lookahead(0.1, 40, &mut |k| Ok(nothing[k]), &mut no_output_error)
        .unwrap()
        .is_none());
    assert_eq!(m.lookahead_due(1000), None);
    assert_eq!(m.state(), ModState::Watching);
    // Off, or without a refit buffer to fit, or at n_max: never asked.
    for off in [
        ModConfig {
            lookahead_ratio: 0.0,
            ..cfg()
        },
        ModConfig {
            refit_window: 0,
            ..cfg()
        },
    ] {
        assert_eq!(ModOrder::new(off, H, 4).unwrap().lookahead_due(1000), None);
    }
    assert_eq!(
        ModOrder::new(cfg(), H, 10).unwrap().lookahead_due(1000),
        None
    );
    // A failing fit is passed on, and spends the epoch's check.
    let mut m = ModOrder::new(cfg(), H, 4).unwrap();
    let mut failing = |_k: usize| -> gpcmod::error::Result<f64> {
        Err(gpcmod::error::Error::invalid(
            "least_squares.window",
            3,
            "too few rows",
        ))
    };
    assert!(m
        .lookahead(0.1, 40, &mut failing, &mut no_output_error)
        .is_err());
    assert_eq!(m.lookahead_due(1000), None);
    assert_eq!(m.order(), 4);
}

#[test]
fn the_look_ahead_goes_to_the_first_order_that_explains_the_window_within_dum() {
    // V_4 = 7.7e-8 above the correct-modelling bound max(J_Zm, J_Znl) =
    // 1e-9, V_10 = 1e-29 < 1e-3·V_4: under-modelling. V_5 = 3e-8 misses
    // the window, V_6 = 2e-28 ≤ max(1e-9, V_10/1e-3) explains it: 4 → 6.
    let (m, c) = look_ahead_from_4(&WEAK_MODE, 54);
    let c = c.expect("under");
    assert_eq!((c.from, c.to), (4, 6));
    assert!(
        c.reason.contains("least squares over the last 54 samples"),
        "{}",
        c.reason
    );
    assert!(c.reason.contains("V_4 = 7.700e-8"), "{}", c.reason);
    assert!(
        c.reason.contains("V_6 = 2.000e-28 is the first within it"),
        "{}",
        c.reason
    );
    assert_eq!(m.modelling(), Modelling::Under);
    assert_eq!(m.state(), ModState::Settling { remaining: 5 });
    assert_eq!(m.proven_order(), 6);
    // The first adequate order below n + DUM is taken: 4 → 5, when V_5 is
    // within the bound and 1e-3·V_4 = 7.7e-11 both.
    let v5 = [
        1.0, 1.0, 1.0, 1.0, 7.7e-8, 5e-11, 1e-28, 1e-29, 1e-29, 1e-29, 1e-29,
    ];
    assert_eq!(look_ahead_from_4(&v5, 54).1.unwrap().to, 5);
    // Within the absolute bound but not a ratio better than V_4: a window
    // small in absolute terms still needs the order that explains it.
    let v5_small = [
        1.0, 1.0, 1.0, 1.0, 7.7e-8, 1e-10, 1e-28, 1e-29, 1e-29, 1e-29, 1e-29,
    ];
    assert_eq!(look_ahead_from_4(&v5_small, 54).1.unwrap().to, 6);
    // None within DUM: the thesis's step, +DUM, and that much is proven.
    let far = [
        1.0, 1.0, 1.0, 1.0, 7.7e-8, 5e-8, 3e-8, 1e-8, 1e-29, 1e-29, 1e-29,
    ];
    let (mut m, c) = look_ahead_from_4(&far, 54);
    let c = c.unwrap();
    assert_eq!((c.to, m.proven_order()), (6, 6));
    assert!(
        c.reason.contains("no order up to n + DUM = 6"),
        "{}",
        c.reason
    );
    // The new epoch is judged again once its wait is over.
    for k in 0..5 {
        assert!(m.step(0.6 + k as f64 * H, 0.0).is_none());
    }
    assert_eq!(m.lookahead_due(1000), Some(100));
}

#[test]
fn the_look_ahead_needs_both_a_miss_and_a_much_better_largest_model() {
    let run = |v_n: f64, v_max: f64| {
        let mut v = [v_n; 11];
        v[10] = v_max;
        look_ahead_from_4(&v, 54).1
    };
    // Just short of the ratio, or a current loss at the bound: no change.
    assert!(run(1e-6, 1.01e-9).is_none());
    assert!(run(1e-9, 0.0).is_none());
    assert!(run(1e-6, 0.99e-9).is_some());
}

#[test]
fn no_decrease_goes_below_the_order_the_look_ahead_proved() {
    let (mut m, c) = look_ahead_from_4(&WEAK_MODE, 54);
    assert_eq!(c.unwrap().to, 6);
    // Settle (NUDT = 5), then a rise-phase over indication for K_wait = 3
    // samples (J ≥ J_RO = 1e-6, J̇ ≥ J̇_RO = 1e-5) would take 6 → 5 (DOM = 1):
    // at the proven order it is not executed.
    for k in 0..5 {
        m.step(0.6 + k as f64 * H, 0.0);
    }
    let mut t = 0.65;
    for _ in 0..10 {
        assert!(m.step(t, err_for(2e-5).max(1.5e-3)).is_none(), "at {t}");
        t += H;
    }
    assert_eq!(m.order(), 6);
    assert_eq!(m.modelling(), Modelling::Over);
    // The same indication without a proven order is executed.
    let mut fresh = ModOrder::new(cfg(), H, 6).unwrap();
    let mut change = None;
    let mut t = 0.0;
    for _ in 0..10 {
        change = change.or(fresh.step(t, err_for(2e-5).max(1.5e-3)));
        t += H;
    }
    let c = change.expect("over-modelling executed");
    assert_eq!((c.from, c.to), (6, 5));
}

#[test]
fn the_look_ahead_stands_on_the_noise_floor_when_told_the_noise() {
    // σ = 1e-4 with Σâ² = 0 gives f = 1e-8 per sample; over 50 rows the
    // bound is 1e-9 + 2·50·1e-8 ≈ 1e-6: a loss of 5e-7 is noise.
    let noisy = ModConfig {
        noise_std: 1e-4,
        ..cfg()
    };
    let run = |v_n: f64| {
        let mut v = [v_n; 11];
        v[10] = 1e-12;
        let mut m = ModOrder::new(noisy, H, 4).unwrap();
        m.set_estimated_a(&[0.0; 4]);
        m.step(0.0, 0.0);
        m.lookahead(0.1, 50, &mut |k| Ok(v[k]), &mut no_output_error)
            .unwrap()
    };
    assert!(run(5e-7).is_none());
    assert!(run(5e-6).is_some());
}

#[test]
fn the_look_ahead_ratio_is_validated() {
    for bad in [-1e-3, 1.5, f64::NAN] {
        let e = ModConfig {
            lookahead_ratio: bad,
            ..cfg()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("mod.lookahead_ratio"), "{e}");
    }
}

#[test]
fn the_thresholds_scale_with_the_square_of_the_setpoint_peak() {
    // cfg() keeps the flexible-link preset's reference amplitude of 1.
    let mut m = ModOrder::new(cfg(), H, 4).unwrap();
    // Until a non-zero setpoint is seen: the thesis's absolute thresholds.
    assert_eq!(m.threshold_scale(), 1.0);
    m.observe_setpoint(0.0);
    assert_eq!(m.threshold_scale(), 1.0);
    // A tiny step is scaled to the floor, 1 % of the reference.
    m.observe_setpoint(1e-4);
    assert_relative_eq!(m.threshold_scale(), 1e-4, max_relative = 1e-12);
    m.observe_setpoint(0.5);
    assert_relative_eq!(m.threshold_scale(), 0.25, max_relative = 1e-12);
    m.observe_setpoint(-2.0);
    assert_relative_eq!(m.threshold_scale(), 4.0, max_relative = 1e-12);
    // The peak is kept; a non-finite w is ignored.
    m.observe_setpoint(0.1);
    m.observe_setpoint(f64::NAN);
    assert_relative_eq!(m.threshold_scale(), 4.0, max_relative = 1e-12);
    // 0 keeps the thesis's absolute thresholds.
    let mut absolute = ModOrder::new(
        ModConfig {
            reference_amplitude: 0.0,
            ..cfg()
        },
        H,
        4,
    )
    .unwrap();
    absolute.observe_setpoint(3.0);
    assert_eq!(absolute.threshold_scale(), 1.0);
    let e = ModConfig {
        reference_amplitude: -1.0,
        ..cfg()
    }
    .validate()
    .unwrap_err();
    assert!(e.to_string().contains("mod.reference_amplitude"), "{e}");
}

#[test]
fn a_loop_scaled_in_amplitude_makes_the_same_decisions() {
    // The same prediction errors, times the setpoint amplitude A: on a
    // linear plant that is what a step of A instead of 1 gives. Under-
    // modelling first (J̇ = 0.25), then, after the wait, a rise-phase over
    // indication (J̇ = 2.25e-4), then quiet.
    let log = |a: f64, reference: f64| {
        let mut m = ModOrder::new(
            ModConfig {
                reference_amplitude: reference,
                ..cfg()
            },
            H,
            4,
        )
        .unwrap();
        let mut changes = vec![];
        for k in 0..400 {
            let base = match k {
                0..=19 => 0.05,
                40..=60 => 1.5e-3,
                _ => 0.0,
            };
            m.observe_setpoint(a);
            if let Some(c) = m.step(k as f64 * H, a * base) {
                changes.push((k, c.from, c.to));
            }
        }
        changes
    };
    let unit = log(1.0, 1.0);
    assert!(unit.len() >= 2, "{unit:?}");
    for a in [0.1, 0.3, 2.0, 5.0] {
        assert_eq!(log(a, 1.0), unit, "A = {a}");
    }
    // With the thesis's absolute thresholds a small step changes nothing.
    assert_ne!(log(0.1, 0.0), unit);
}

#[test]
fn a_near_cancelled_pair_the_look_ahead_window_needs_is_left_alone() {
    // σ̂² = 1e-6 over 100 rows; n_max = 10; the bound for one order is
    // σ̂²·χ²₀.₉₉(2) ≈ 9.2e-6. The window: V_6 = V_10 = 1e-4 (no
    // under-modelling), orders below 5 far worse (informative), V_5 − V_6 = x.
    let judged = |x: f64| {
        let mut m = converged_at(6, cfg());
        let rows = 100;
        m.set_noise_estimate(1e-6 * (rows - 20) as f64, rows);
        assert!(m.lookahead_due(rows).is_some());
        let v6 = 1e-4;
        let loss = &mut |k: usize| {
            Ok(if k >= 6 {
                v6
            } else if k == 5 {
                v6 + x
            } else {
                1.0
            })
        };
        assert!(m
            .lookahead(1.01, rows, loss, &mut no_output_error)
            .unwrap()
            .is_none());
        assert!(m.structure_check_due());
        m.structure(1.02, 1, 1e-4)
    };
    // 1e-2 is ~1000 bounds: the pair is the plant's own, nothing changes.
    assert!(judged(1e-2).is_none());
    // 1e-4, ~11 bounds: enough for the window test to keep order 6, not
    // enough to clear the pair (the colour noise leaves in one more order).
    let c = judged(1e-4).expect("a common factor");
    assert_eq!((c.from, c.to), (6, 5));
    // Without the noise estimate (the thesis's decisions) the pair alone decides.
    let mut m = converged_at(
        6,
        ModConfig {
            noise_estimate: false,
            ..cfg()
        },
    );
    assert!(m.structure(1.02, 1, 1e-4).is_some());
}

#[test]
fn the_first_noise_estimate_is_due_once_the_largest_fit_leaves_its_degrees_of_freedom() {
    use gpcmod::order::machine::{NOISE_ESTIMATE_DOF, NOISE_ESTIMATE_WINDOWS};
    // n_max = 10, refit window 100: the order-10 fit over the newest
    // buffered − 10 rows needs 20 + ν rows, whatever the look-ahead needs.
    let c = cfg();
    let mut m = ModOrder::new(c, H, 4).unwrap();
    let first = c.n_max + 2 * c.n_max + NOISE_ESTIMATE_DOF;
    assert_eq!(m.noise_estimate_due(first - 1), None);
    assert_eq!(
        m.noise_estimate_due(first),
        Some(2 * c.n_max + NOISE_ESTIMATE_DOF)
    );
    assert_eq!(m.noise_estimate_due(500), Some(c.refit_window));
    m.set_noise_estimate(1e-6 * (c.refit_window - 2 * c.n_max) as f64, c.refit_window);
    assert_relative_eq!(m.noise_std(), 1e-3, max_relative = 1e-12);
    // Then every NOISE_ESTIMATE_WINDOWS windows, not every sample.
    for k in 0..NOISE_ESTIMATE_WINDOWS * c.refit_window {
        assert_eq!(m.noise_estimate_due(500), None, "sample {k}");
        m.step(k as f64 * H, 1e-9);
    }
    assert_eq!(m.noise_estimate_due(500), Some(c.refit_window));
    // Told the noise, MOD estimates nothing.
    let told = ModOrder::new(
        ModConfig {
            noise_std: 1e-3,
            ..c
        },
        H,
        4,
    )
    .unwrap();
    assert_eq!(told.noise_estimate_due(500), None);
}

/// MOD converged at `n` (`cfg()` with DOM = `dom`), σ̂ = 1e-3 from a
/// 100-row window, that has run the look-ahead with least-squares losses
/// `arx(k)` and output-error losses `oe(k)`.
fn window_judged(
    n: usize,
    dom: usize,
    arx: &dyn Fn(usize) -> f64,
    oe: &dyn Fn(usize) -> f64,
) -> Option<gpcmod::order::machine::OrderChange> {
    let mut m = converged_at(n, ModConfig { dom, ..cfg() });
    let rows = 100;
    m.set_noise_estimate(1e-6 * (rows - 20) as f64, rows);
    assert!(m.lookahead_due(rows).is_some());
    m.lookahead(1.01, rows, &mut |k| Ok(arx(k)), &mut |k| Ok(oe(k)))
        .unwrap()
}

#[test]
fn the_output_error_window_test_takes_an_over_modelled_loop_to_the_order_the_noise_leaves() {
    // ARX losses under output noise keep falling with the order: the
    // least-squares window test finds nothing to drop (V_k − V_8 is many
    // bounds for every k < 8), and V_10 is not 1000× below V_8.
    let arx = |k: usize| {
        if k >= 8 {
            1e-4
        } else {
            1e-4 * (1.0 + (8 - k) as f64)
        }
    };
    assert!(window_judged(8, 1, &arx, &|_| f64::INFINITY).is_none());
    // Output error: order 4 leaves the noise (100 σ²), each order above it
    // gains ~3σ², orders below it miss a mode.
    let oe = |k: usize| match k {
        0..=3 => 1e-3,
        _ => 1e-4 - 3e-6 * (k - 4) as f64,
    };
    let c = window_judged(8, 1, &arx, &oe).expect("over-modelled");
    assert_eq!((c.from, c.to), (8, 4));
    assert!(c.reason.contains("output error"), "{}", c.reason);
    // An order-3 fit within the bound but off the DOM = 2 grid from 8
    // (8, 6, 4, 2): the smallest grid order within it, 4.
    let oe3 = |k: usize| match k {
        0..=2 => 1e-3,
        _ => 1e-4 - 3e-6 * (k - 3) as f64,
    };
    assert_eq!(window_judged(8, 1, &arx, &oe3).unwrap().to, 3);
    assert_eq!(window_judged(8, 2, &arx, &oe3).unwrap().to, 4);
}

#[test]
fn the_output_error_window_test_stands_down_when_its_reference_misses_the_noise() {
    let arx = |k: usize| {
        if k >= 8 {
            1e-4
        } else {
            1e-4 * (1.0 + (8 - k) as f64)
        }
    };
    // Order 8's output error is 10× the noise over the window (a nonlinear
    // plant's simulation error, a local minimum): the test does not apply
    // and the least-squares one decides (here: nothing).
    let poor = |k: usize| if k >= 4 { 1e-3 } else { 1e-2 };
    assert!(window_judged(8, 1, &arx, &poor).is_none());
    // A local minimum at 8 above order 6's loss: the reference takes
    // order 6's (an order-8 model holds it), and 4 is within the bound.
    let local = |k: usize| match k {
        0..=3 => 1e-3,
        8 => 5e-4,
        _ => 1e-4,
    };
    assert_eq!(window_judged(8, 1, &arx, &local).unwrap().to, 4);
    // A quiet window, order 2 as good as 8: not informative, no change.
    let quiet = |_k: usize| 1e-4;
    assert!(window_judged(8, 1, &arx, &quiet).is_none());
}

/// The sample index (from 0) at which `m`'s look-ahead first falls due,
/// stepping it with zero errors (nothing else to decide) for at most
/// `limit` samples.
fn samples_to_lookahead(m: &mut ModOrder, limit: usize) -> Option<usize> {
    (0..limit).find(|&k| {
        m.step(k as f64 * H, 0.0);
        m.lookahead_due(1000).is_some()
    })
}

#[test]
fn the_look_ahead_a_hand_over_asks_for_falls_due_nodt_samples_later_and_survives_a_snapshot() {
    use gpcmod::snapshot::{Restore, Save, SnapshotReader, SnapshotWriter};
    let mut m = ModOrder::new(cfg(), H, 4).unwrap();
    // Without a hand-over the epoch's own look-ahead is due at once.
    assert!(m.lookahead_due(1000).is_some());
    m.hand_over();
    assert!(m.lookahead_due(1000).is_none());
    assert_eq!(samples_to_lookahead(&mut m, 2), None);
    let mut w = SnapshotWriter::default();
    m.save(&mut w);
    let bytes = w.into_bytes();
    let mut fresh = ModOrder::new(cfg(), H, 4).unwrap();
    fresh.restore(&mut SnapshotReader::new(&bytes)).unwrap();
    // NODT = 4 samples from the hand-over: two are gone, the second
    // of the remaining two makes it due, in both.
    assert_eq!(samples_to_lookahead(&mut m, 10), Some(1));
    assert_eq!(samples_to_lookahead(&mut fresh, 10), Some(1));
}
