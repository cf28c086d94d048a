//! Every built-in scenario shows the outcome it states (`ours`); where that
//! differs from the thesis the scenario says why (docs/thesis-errata.md, S*).

use gpcmod::params::set;
use gpcmod::sim::scenario::{builtin, find};
use gpcmod::sim::simulate;

#[test]
fn every_scenario_shows_its_stated_outcome() {
    let mut failures = vec![];
    for s in builtin() {
        let o = simulate(&s.config).unwrap();
        let m = &o.summary;
        let ok = s.ours.holds(m.diverged, m.rms_error_last_2s);
        if !ok {
            failures.push(format!(
                "{}: expected {:?}, got diverged={} rms={:e}",
                s.name, s.ours, m.diverged, m.rms_error_last_2s
            ));
        }
        if s.ours != s.thesis {
            assert!(
                !s.note.is_empty(),
                "{} differs from the thesis without a note",
                s.name
            );
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn mod_logs_every_order_change_consistently() {
    for s in builtin()
        .into_iter()
        .filter(|s| s.config.loops.iter().any(|l| l.mod_config.is_some()))
    {
        let o = simulate(&s.config).unwrap();
        for (i, l) in o.summary.loops.iter().enumerate() {
            let start = s.config.loops[i].controller.estimator.order;
            let mut order = start;
            for c in &l.order_changes {
                assert_eq!(c.from, order, "{}: changes must chain", s.name);
                assert_ne!(c.to, c.from);
                assert!(!c.reason.is_empty());
                order = c.to;
            }
            assert_eq!(
                l.final_order, order,
                "{}: final order is the last change's",
                s.name
            );
            assert_eq!(
                l.time_to_last_order_change,
                l.order_changes.last().map(|c| c.t)
            );
            // The trace's order column follows the log.
            let last = o.records.last().unwrap()[i].control.order;
            assert!(
                last == order
                    || l.order_changes
                        .last()
                        .is_some_and(|c| c.t >= o.records.last().unwrap()[i].t),
                "{}",
                s.name
            );
        }
    }
}

#[test]
fn correct_modelling_keeps_the_estimator_cost_tiny_and_under_modelling_does_not() {
    let j = |name: &str| simulate(&find(name).unwrap().config).unwrap().summary.loops[0].final_j;
    assert!(j("fig5.4") < 1e-15, "correct 2-mode: J = {:e}", j("fig5.4"));
    assert!(
        j("fig5.10") < 1e-15,
        "correct 1-mode: J = {:e}",
        j("fig5.10")
    );
    assert!(j("fig5.6") > 1e-3, "under-modelled: J = {:e}", j("fig5.6"));
    // Over-modelling raises J moderately (fig 5.8/5.9): between the two.
    let over = j("fig5.9");
    assert!(over > 1e-12 && over < 1e-3, "over-modelled: J = {over:e}");
}

#[test]
fn correct_model_closed_loop_poles_are_inside_the_unit_circle() {
    let o = simulate(&find("fig3.2").unwrap().config).unwrap();
    let poles = &o.summary.loops[0].poles;
    assert!(!poles.is_empty());
    assert!(poles.iter().all(|p| p.modulus < 1.0), "{poles:?}");
    // The aliased vibration pair of the plant is among them (thesis 5.3: p3/p5 = −0.6192 ± 0.7582j
    // for its 2-mode model; ours is the physics model's).
    assert!(poles.iter().any(|p| p.re < -0.3 && p.im.abs() > 0.3));
}

#[test]
fn measurement_noise_is_reproducible_by_seed() {
    let run = |seed: &str| {
        let mut c = find("fig3.2").unwrap().config;
        set(&mut c, "noise.std", "1e-4").unwrap();
        set(&mut c, "noise.seed", seed).unwrap();
        simulate(&c)
            .unwrap()
            .records
            .iter()
            .map(|r| r[0].y)
            .collect::<Vec<f64>>()
    };
    assert_eq!(run("7"), run("7"));
    assert_ne!(run("7"), run("8"));
}

#[test]
fn set_reaches_every_layer_and_names_bad_keys() {
    let mut c = find("fig4.4").unwrap().config;
    set(&mut c, "gpc2.lambda", "0.3").unwrap();
    set(&mut c, "estimator.order", "4").unwrap();
    set(&mut c, "plant.servo_valve", "true").unwrap();
    assert_eq!(c.loops[1].controller.gpc.lambda, 0.3);
    assert_eq!(c.loops[0].controller.gpc.lambda, 0.05);
    assert!(c.loops.iter().all(|l| l.controller.estimator.order == 4));
    let err = set(&mut c, "gpc.lamda", "1").unwrap_err().to_string();
    assert!(
        err.contains("gpc.lamda") && err.contains("gpc.lambda"),
        "{err}"
    );
    let err = set(&mut c, "plant.modes", "2").unwrap_err().to_string();
    assert!(
        err.contains("hydraulic-arm") && err.contains("plant.supply_pressure"),
        "{err}"
    );
    let err = set(&mut c, "gpc3.n2", "5").unwrap_err().to_string();
    assert!(err.contains("loop number"), "{err}");
    let err = set(&mut c, "gpc.n2", "many").unwrap_err().to_string();
    assert!(err.contains("gpc.n2"), "{err}");
    // Range errors surface when the run starts, naming the parameter.
    let mut c = find("fig3.2").unwrap().config;
    set(&mut c, "gpc.nu", "40").unwrap();
    assert!(simulate(&c).unwrap_err().to_string().contains("gpc.nu"));
    let mut c = find("fig3.2").unwrap().config;
    set(&mut c, "gpc.n1", "31").unwrap();
    assert!(simulate(&c).unwrap_err().to_string().contains("gpc.n2"));
}

#[test]
fn delayed_exchange_shifts_the_input_by_one_sample() {
    let mut c = find("fig3.2").unwrap().config;
    c.duration = 0.5;
    let immediate = simulate(&c).unwrap();
    set(&mut c, "sim.exchange", "delayed").unwrap();
    let delayed = simulate(&c).unwrap();
    // The first output moves one sample later.
    let first_move =
        |o: &gpcmod::sim::Outcome| o.records.iter().position(|r| r[0].y != 0.0).unwrap();
    assert_eq!(first_move(&delayed), first_move(&immediate) + 1);
}

#[test]
fn pls_selector_switches_to_the_bank_member_it_picks() {
    use gpcmod::estimate::order_criteria::Criterion;
    use gpcmod::sim::OrderSelector;
    let mut c = find("fig6.4-B").unwrap().config;
    c.loops[0].mod_config = None;
    c.loops[0].selector = Some(OrderSelector {
        criterion: Criterion::Pls,
        engine: Default::default(),
        n_min: 2,
        n_max: 10,
        every: 1,
    });
    let o = simulate(&c).unwrap();
    let l = &o.summary.loops[0];
    assert!(!o.summary.diverged);
    // Started under-modelled at 4 on a 6th-order plant: PLS moves up and ends at ≥ 6.
    assert!(l.final_order >= 6, "final order {}", l.final_order);
    assert!(!l.order_changes.is_empty() && l.order_changes[0].from == 4);
    assert_eq!(o.records.last().unwrap()[0].control.order, l.final_order);
    // Both MOD and a selector on one loop is rejected.
    let mut bad = find("fig6.4-B").unwrap().config;
    bad.loops[0].selector = Some(OrderSelector {
        criterion: Criterion::Bic,
        engine: Default::default(),
        n_min: 2,
        n_max: 10,
        every: 1,
    });
    assert!(simulate(&bad).unwrap_err().to_string().contains("selector"));
}

#[test]
fn aud_selector_raises_an_under_modelled_order_and_refuses_pls() {
    use gpcmod::estimate::order_criteria::Criterion;
    use gpcmod::sim::{OrderSelector, SelectorEngine};
    let mut c = find("fig6.4-B").unwrap().config;
    c.loops[0].mod_config = None;
    let sel = OrderSelector {
        criterion: Criterion::Bic,
        engine: SelectorEngine::Aud,
        n_min: 2,
        n_max: 12,
        every: 1,
    };
    c.loops[0].selector = Some(sel);
    let o = simulate(&c).unwrap();
    let l = &o.summary.loops[0];
    assert!(!o.summary.diverged);
    assert!(l.final_order >= 6, "final order {}", l.final_order);
    // No decision before 2·n_max + 1 samples.
    let first = &l.order_changes[0];
    assert!(first.t >= 25.0 * 0.01 - 1e-12, "{first:?}");
    assert!(first.reason.contains("AUD"));
    let mut bad = c.clone();
    bad.loops[0].selector = Some(OrderSelector {
        criterion: Criterion::Pls,
        ..sel
    });
    assert!(simulate(&bad).unwrap_err().to_string().contains("a-priori"));
}

#[test]
fn mod_acceptance_holds_exactly_for_the_documented_scenarios() {
    // docs/mod.md, status: the acceptance (no divergence, final
    // order in [plant, plant + 2], RMS bound) holds for these and no others.
    let expected = [
        "fig6.2-B",
        "fig6.2-C",
        "fig6.4-B",
        "fig6.4-C",
        "fig6.8-A",
        "fig6.8-B",
        "fig6.8-C",
        "fig6.10-B",
        "fig6.10-C",
        "fig6.12-A",
        "fig6.12-B",
        "fig6.12-C",
        "fig6.14-B",
        "fig6.14-C",
        "fig6.18-B",
        "fig6.18-C",
        "fig6.20",
        "link3-from-2",
        "mode-appears-at-5s",
        "servo-from-3",
    ];
    let mut passing = vec![];
    for s in builtin() {
        let o = simulate(&s.config).unwrap();
        if gpcmod::sim::scenario::mod_acceptance(&s.config, &o.summary) == Some(true) {
            passing.push(s.name);
        }
    }
    assert_eq!(passing, expected);
}

#[test]
fn the_least_squares_look_ahead_finds_the_weak_mode_the_cost_function_misses() {
    // docs/mod.md, "What the closed loop can see": the 2-mode link's second
    // mode pair lies 2.5e-3 from a zero pair; after the step transient an
    // order-4 model predicts as well as order 6, so J alone stops at 4.
    let run = |ratio: &str| {
        let mut s = gpcmod::sim::scenario::find("fig6.2-B").unwrap();
        set(&mut s.config, "mod.lookahead_ratio", ratio).unwrap();
        let o = simulate(&s.config).unwrap();
        assert!(!o.summary.diverged);
        o.summary.loops[0].clone()
    };
    let without = run("0");
    assert_eq!(without.final_order, 4);
    let with = run("1e-3");
    assert_eq!(with.final_order, 6);
    let last = with.order_changes.last().unwrap();
    assert_eq!((last.from, last.to), (4, 6));
    assert!(last.reason.contains("least squares"), "{}", last.reason);
    assert!(with.rms_error_last_2s < 1e-8, "{}", with.rms_error_last_2s);
}

#[test]
fn the_servovalve_arm_needs_a_forgetting_estimator_and_mod_recovers_its_order_with_it() {
    // docs/mod.md, "servo-from-3's tuning": chosen with MOD off at the
    // plant's order 5, where the thesis's λ = 1 limit-cycles.
    let run = |keys: &[(&str, &str)]| {
        let mut s = find("servo-from-3").unwrap();
        for (k, v) in keys {
            set(&mut s.config, k, v).unwrap();
        }
        let o = simulate(&s.config).unwrap();
        assert!(!o.summary.diverged);
        let orders: Vec<usize> = o.summary.loops.iter().map(|l| l.final_order).collect();
        let worst = o
            .summary
            .loops
            .iter()
            .map(|l| l.rms_error_last_2s)
            .fold(0.0, f64::max);
        (orders, worst)
    };
    let correct_order = [("mod.enabled", "false"), ("estimator.order", "5")];
    let (_, thesis_tuning) = run(&[
        correct_order[0],
        correct_order[1],
        ("estimator.forgetting", "1"),
    ]);
    assert!(thesis_tuning > 0.025, "{thesis_tuning}");
    let (_, forgetting) = run(&correct_order);
    assert!(forgetting < 1e-6, "{forgetting}");
    // MOD from order 3 reaches the plant's 5 on both links and tracks (to
    // 2e-6 rad: the scenario's windup bound of 10¹⁰ stops P short of the
    // 3e-8 rad that 10¹² reaches, and keeps a load step from blowing θ up).
    let (orders, rms) = run(&[]);
    assert_eq!(orders, [5, 5]);
    assert!(rms < 1e-5, "{rms}");
    // Under the thesis's arm tuning and decisions it does not: without
    // forgetting link 1 is still banging between its limits past 6 s and
    // goes one above the plant (3 → 4 → 5 → 6: runaway, saturated epoch,
    // runaway).
    let (orders, rms) = run(&[
        ("estimator.forgetting", "1"),
        ("mod.dum", "1"),
        ("mod.noise_estimate", "false"),
    ]);
    assert_eq!(orders, [6, 5]);
    assert!(rms > 0.025, "{rms}");
}

#[test]
fn at_sigma_1e_4_the_noise_estimate_accepts_about_as_many_scenarios_as_telling_mod_the_noise() {
    // docs/mod.md, "Under measurement noise": σ = 1e-4 on y (noise seed 1).
    let accepted = |sets: &[(&str, &str)]| {
        let mut n = 0;
        for mut s in builtin() {
            set(&mut s.config, "noise.std", "1e-4").unwrap();
            for (k, v) in sets {
                set(&mut s.config, k, v).unwrap();
            }
            let o = simulate(&s.config).unwrap();
            n += (gpcmod::sim::scenario::mod_acceptance(&s.config, &o.summary) == Some(true))
                as usize;
        }
        n
    };
    // The thesis's absolute thresholds, not told.
    assert_eq!(accepted(&[("mod.noise_estimate", "false")]), 5);
    // Told σ.
    assert_eq!(accepted(&[("mod.noise_std", "1e-4")]), 13);
    // Not told: the thresholds stand on the on-line estimate (one run
    // fewer on this seed; over seeds 1–5 docs/mod.md).
    assert_eq!(accepted(&[]), 12);
}

#[test]
fn over_modelled_starts_come_down_on_the_window_test() {
    // docs/mod.md, the window over-modelling test.
    /// (scenario, settings, the window the final order must reach, the
    /// final order with the thesis's decisions)
    type Case<'a> = (
        &'a str,
        &'a [(&'a str, &'a str)],
        std::ops::RangeInclusive<usize>,
        usize,
    );
    let cases: [Case; 3] = [
        ("fig6.2-B", &[("estimator.order", "10")], 6..=8, 9),
        ("fig6.12-A", &[("estimator.order", "10")], 4..=6, 6),
        // The window test takes the 3-mode link (state order 8) from 12
        // to 8; its near-cancelled pair (3.9e-5 apart) is the plant's own,
        // which the look-ahead window shows, so the pole–zero check keeps 8.
        (
            "fig6.2-B",
            &[
                ("plant.modes", "3"),
                ("estimator.order", "12"),
                ("sim.duration", "15"),
            ],
            8..=10,
            12,
        ),
    ];
    for (name, sets, window, thesis) in cases {
        let final_order = |extra: &[(&str, &str)]| {
            let mut c = gpcmod::sim::scenario::find(name).unwrap().config;
            for (k, v) in sets.iter().chain(extra) {
                set(&mut c, k, v).unwrap();
            }
            let o = simulate(&c).unwrap();
            assert!(!o.summary.diverged, "{name} {sets:?}");
            o.summary.final_order
        };
        let now = final_order(&[]);
        assert!(
            window.contains(&now),
            "{name} {sets:?}: ends at {now}, not in {window:?}"
        );
        assert_eq!(
            final_order(&[("mod.preset", "thesis")]),
            thesis,
            "{name} {sets:?}"
        );
    }
}

#[test]
fn under_noise_over_modelled_link_starts_come_down_to_the_orders_the_noise_leaves() {
    // docs/mod.md, the output-error window test: σ = 1e-3 × the setpoint,
    // seeds 1–5. Every start ends within its noise window [u → y order 4,
    // state order + 2] and within two of the u → y order: the 3-mode link
    // from 12 and the 2-mode link from 10 at 4 in every seed, the 1-mode
    // link from 10 at 6, 4, 4, 4, 6. Least-squares losses alone
    // (`mod.output_error=false`) leave them at 4, 10, 4, 5, 9; 6, 7, 4, 7,
    // 9; and 6, 10, 8, 4, 6.
    let cases: [(&str, &[(&str, &str)]); 3] = [
        (
            "fig6.2-B",
            &[
                ("plant.modes", "3"),
                ("estimator.order", "12"),
                ("sim.duration", "15"),
            ],
        ),
        ("fig6.2-B", &[("estimator.order", "10")]),
        ("fig6.12-A", &[("estimator.order", "10")]),
    ];
    for (name, sets) in cases {
        let ends: Vec<usize> = (1..=5)
            .map(|seed| {
                let seed = seed.to_string();
                let mut keys = vec![
                    ("noise.std", "1e-3"),
                    ("noise.relative", "true"),
                    ("noise.seed", seed.as_str()),
                ];
                keys.extend_from_slice(sets);
                let s = summary_of(name, &keys);
                assert!(!s.diverged, "{name} {sets:?} seed {seed}");
                s.final_order
            })
            .collect();
        assert!(
            ends.iter().all(|o| (4..=6).contains(o)),
            "{name} {sets:?}: ends at {ends:?}, not all in 4..=6"
        );
    }
}

/// Runs `name` with `keys` set; its summary.
fn summary_of(name: &str, keys: &[(&str, &str)]) -> gpcmod::sim::Summary {
    let mut s = find(name).unwrap();
    for (k, v) in keys {
        set(&mut s.config, k, v).unwrap();
    }
    simulate(&s.config).unwrap().summary
}

#[test]
fn under_noise_the_runaway_guard_sees_an_input_banging_between_its_limits() {
    // docs/robustness.md, "Noise and load": σ = 1e-3 × the setpoint, seed
    // 2. The order-2 model flips u between −0.5 and +0.5 while link 1
    // runs off; no 20 samples in a row hold one limit.
    let noisy = [
        ("noise.std", "1e-3"),
        ("noise.relative", "true"),
        ("noise.seed", "2"),
    ];
    let summary = summary_of("fig6.14-B", &noisy);
    let link1 = &summary.loops[0];
    assert_eq!(link1.final_order, 3, "{:?}", link1.order_changes);
    let first = &link1.order_changes[0];
    assert!(
        first.reason.starts_with("under (runaway)"),
        "{}",
        first.reason
    );
    assert!(first.t < 0.5, "{}", first.t);
}

#[test]
fn an_epoch_with_the_input_at_its_limits_past_t_c_raises_an_under_modelled_arm() {
    // docs/robustness.md, "Dead time": behind the master's extra sample the
    // servovalve arm's link 1 at order 3 (of 5) bangs between its limits
    // with no 20 samples in a row at one and no cost guard firing; past T_C
    // the saturated epoch takes it to 5 and it tracks. Without the rule it
    // stays at 3 until 8.1 s.
    let off = summary_of(
        "servo-from-3",
        &[
            ("sim.exchange", "delayed"),
            ("mod.saturated_epoch", "false"),
        ],
    );
    let rms_off = off.loops[0].rms_error_last_2s;
    assert!(rms_off > 1.0, "link 1 without the rule: RMS {rms_off}");
    let summary = summary_of("servo-from-3", &[("sim.exchange", "delayed")]);
    let link1 = &summary.loops[0];
    let first = &link1.order_changes[0];
    assert!(
        first.reason.starts_with("under (saturated epoch)"),
        "{}",
        first.reason
    );
    assert_eq!((first.from, first.to), (3, 5));
    for (i, l) in summary.loops.iter().enumerate() {
        let rms = l.rms_error_last_2s;
        assert!(
            rms < 0.025,
            "link {}: RMS error over the last 2 s {rms}",
            i + 1
        );
    }
}

#[test]
fn the_window_test_judges_a_window_the_lowest_order_cannot_explain() {
    // docs/robustness.md, "Noise and load": the 1-mode link started at 10
    // goes to 12 at 0.07 s on noise (σ = 1e-3, seed 1); the window
    // over-modelling test (a loss difference against the noise's χ² bound,
    // not a tenfold margin) brings it from 12 into [4, 6].
    let summary = summary_of(
        "fig6.12-A",
        &[
            ("noise.std", "1e-3"),
            ("noise.relative", "true"),
            ("noise.seed", "1"),
        ],
    );
    let l = &summary.loops[0];
    assert!((4..=6).contains(&l.final_order), "{:?}", l.order_changes);
    assert!(
        l.order_changes.iter().any(|c| c.from == 12
            && (c.reason.starts_with("over (least squares")
                || c.reason.starts_with("over (output error"))),
        "{:?}",
        l.order_changes
    );
}

#[test]
fn servo_from_3_survives_a_load_step_within_its_windup_bound() {
    // docs/gpc.md, windup guard: at tr P ≤ 1e12 the settled, forgetting
    // estimator is wound up when the 10 % load step arrives at 5 s.
    let load = [("disturbance.step", "0.1")];
    assert!(!summary_of("servo-from-3", &load).diverged);
    let wound_up = summary_of("servo-from-3", &[load[0], ("estimator.max_trace", "1e12")]);
    assert!(wound_up.diverged);
}

#[test]
fn a_mode_that_appears_after_convergence_is_found_at_every_amplitude() {
    // docs/mod.md, "a converged loop's rise is the plant's": the thesis's
    // zero-slope rule reads the new mode at 5.03 s as over-modelling (4 → 3),
    // and at amplitude 0.1 the order-3 loop diverges; re-opening the epoch
    // lets the window show 6.
    for amplitude in ["0.1", "1", "5"] {
        let s = summary_of("mode-appears-at-5s", &[("setpoint.amplitude", amplitude)]);
        assert!(!s.diverged, "amplitude {amplitude}");
        let changes = &s.loops[0].order_changes;
        assert_eq!((changes[0].from, changes[0].to), (4, 6), "{changes:?}");
    }
    let thesis = summary_of(
        "mode-appears-at-5s",
        &[("setpoint.amplitude", "0.1"), ("mod.preset", "thesis")],
    );
    let first = &thesis.loops[0].order_changes[0];
    assert_eq!((first.from, first.to), (4, 3));
    assert!(thesis.diverged);
}

/// The summary's excursion is the largest distance of the plant's output
/// outside the range its initial value and the setpoints so far span, over
/// the setpoint amplitude: recomputed here from the records.
#[test]
fn the_excursion_is_the_output_outside_the_setpoints_range() {
    let mut cold_arm = find("fig6.14-C").unwrap().config;
    set(&mut cold_arm, "estimator.init", "zero").unwrap();
    for (name, cfg) in [
        ("fig6.4-B", find("fig6.4-B").unwrap().config),
        ("fig6.14-C cold", cold_arm),
    ] {
        let o = simulate(&cfg).unwrap();
        for (i, l) in o.summary.loops.iter().enumerate() {
            let amplitude = cfg.loops[i].setpoint.amplitude().abs();
            let first = o.records[0][i].y_plant;
            let (mut lo, mut hi, mut worst) = (first, first, 0.0_f64);
            for row in &o.records {
                let r = row[i];
                lo = lo.min(r.w);
                hi = hi.max(r.w);
                worst = worst.max(lo - r.y_plant).max(r.y_plant - hi);
            }
            assert!(worst > 0.0, "{name}: the output leaves the range somewhere");
            approx::assert_relative_eq!(l.excursion, worst / amplitude, max_relative = 1e-12);
        }
    }
}

#[test]
fn an_early_increase_waits_for_the_samples_that_determine_the_new_order() {
    // docs/mod.md, "Executing a change": fig6.8-A under noise of 1e-3 × the
    // setpoint, seed 1, goes 4 → 10 on the J rule at 0.05 s, six samples in
    // and before MOD's first noise estimate. Refitted from those six
    // samples, order 10 fits the noise and the loop diverges at 0.36 s; the
    // estimator instead keeps order 4 until the window holds 40 samples.
    let mut s = find("fig6.8-A").unwrap();
    for (k, v) in [
        ("noise.std", "1e-3"),
        ("noise.relative", "true"),
        ("noise.seed", "1"),
    ] {
        set(&mut s.config, k, v).unwrap();
    }
    let out = simulate(&s.config).unwrap();
    assert!(!out.summary.diverged, "{:?}", out.summary.stop_reason);
    let first = &out.summary.loops[0].order_changes[0];
    assert_eq!((first.from, first.to), (4, 10));
    assert!(
        first
            .reason
            .contains("the estimator keeps order 4 until the last 40 samples"),
        "{}",
        first.reason
    );
    let h = s.config.plant.h();
    let reached = out
        .records
        .iter()
        .position(|r| r[0].control.order == 10)
        .expect("the estimator takes order 10");
    // The refit follows the 40th sample (t = 39·h): the next one is the
    // first controlled at order 10.
    approx::assert_relative_eq!(reached as f64 * h, 40.0 * h, epsilon = 1e-12);
    assert!(out.records[..reached]
        .iter()
        .all(|r| r[0].control.order == 4));
}

/// fig6.8-A's controller on its 2-mode link under uniform measurement
/// noise of 1e-2 from a fixed generator, stepped sample by sample.
struct NoisyLink {
    controller: gpcmod::order::controller::ModGpc,
    plant: gpcmod::plant::flexible_link::FlexibleLink,
    rng: u64,
    k: usize,
    h: f64,
    w: Vec<f64>,
}

impl NoisyLink {
    fn new() -> Self {
        use gpcmod::sim::config::PlantSpec;
        let s = find("fig6.8-A").unwrap().config;
        let PlantSpec::FlexibleLink { link, h, .. } = &s.plant else {
            panic!("fig6.8-A is a link scenario");
        };
        NoisyLink {
            controller: Self::controller(),
            plant: gpcmod::plant::flexible_link::FlexibleLink::new(link, *h).unwrap(),
            rng: 3,
            k: 0,
            h: *h,
            w: vec![1.0; s.loops[0].controller.max_n2()],
        }
    }

    /// The loop's controller as the simulator builds it (θ₀ from the plant).
    fn controller() -> gpcmod::order::controller::ModGpc {
        let s = find("fig6.8-A").unwrap().config;
        let l = &s.loops[0];
        let mut c = l.controller.clone();
        c.estimator.theta0 =
            gpcmod::sim::initial_theta(&s.plant, 0, c.estimator.order, l.init, l.input_scale)
                .unwrap();
        gpcmod::order::controller::ModGpc::new(c, l.mod_config).unwrap()
    }

    /// One sample; the applied u (its bits) and the order change, if any.
    fn step(&mut self) -> (u64, Option<gpcmod::order::machine::OrderChange>) {
        use gpcmod::plant::Plant;
        self.rng = self
            .rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let v = ((self.rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * 3f64.sqrt() * 1e-2;
        let mut y = [0.0; 2];
        self.plant.outputs(&mut y);
        let t = self.k as f64 * self.h;
        let step = self.controller.step(t, y[0] + v, 1.0, &self.w).unwrap();
        self.plant.step(&[step.control.u]).unwrap();
        self.k += 1;
        (step.control.u.to_bits(), step.change.map(|c| *c))
    }

    /// Steps until MOD makes a change the estimator waits for; its order.
    fn until_deferred(&mut self) -> usize {
        for _ in 0..20 {
            if let (_, Some(c)) = self.step() {
                if c.reason.contains("the estimator keeps order") {
                    assert_ne!(self.controller.controller().order(), c.to);
                    return c.to;
                }
            }
        }
        panic!("no deferred change in the first 20 samples");
    }
}

#[test]
fn a_deferred_order_round_trips_through_a_snapshot() {
    use gpcmod::snapshot::{Restore, Save, SnapshotReader, SnapshotWriter};
    let mut run = NoisyLink::new();
    let wanted = run.until_deferred();
    let mut bytes = SnapshotWriter::default();
    run.controller.save(&mut bytes);
    let bytes = bytes.into_bytes();
    let (plant, rng, k) = (run.plant.clone(), run.rng, run.k);
    let first: Vec<u64> = (0..100).map(|_| run.step().0).collect();
    assert_eq!(
        run.controller.controller().order(),
        wanted,
        "the deferred order is taken"
    );
    let mut again = NoisyLink::new();
    again
        .controller
        .restore(&mut SnapshotReader::new(&bytes))
        .unwrap();
    (again.plant, again.rng, again.k) = (plant, rng, k);
    let second: Vec<u64> = (0..100).map(|_| again.step().0).collect();
    let differ = first.iter().zip(&second).position(|(a, b)| a != b);
    assert_eq!(
        differ, None,
        "the restored loop's inputs differ from sample {differ:?}"
    );
    assert_eq!(again.controller.controller().order(), wanted);
}

#[test]
fn a_deferred_order_is_taken_when_a_retune_shortens_or_ends_the_refit_window() {
    // A window shorter than the rows the new order needs: the deferral
    // waits for the whole window and no longer.
    let short_window = |window: usize| {
        let mut run = NoisyLink::new();
        let wanted = run.until_deferred();
        let cfg = run.controller.controller().config().clone();
        let m = gpcmod::order::machine::ModConfig {
            refit_window: window,
            ..*run.controller.mod_order().unwrap().config()
        };
        run.controller.retune(cfg, Some(m)).unwrap();
        let mut waited = 0;
        while run.controller.controller().order() != wanted {
            assert!(
                waited < 200,
                "order {wanted} never taken at window {window}"
            );
            run.step();
            waited += 1;
        }
        run.k
    };
    // refitWindow 0 (the thesis's change): at the next sample.
    let k0 = short_window(0);
    let k10 = short_window(10);
    assert!(k10 <= 10 + 1, "taken after sample {k10}");
    assert!(k0 < k10, "{k0} {k10}");
}
