//! Start-up without a model (probing, hand-over, gain guard), the known
//! dead time, and the robustness matrix's counts.

use approx::assert_relative_eq;
use gpcmod::control::adaptive::AdaptiveGpcConfig;
use gpcmod::control::probing::{Phase, Probing, ProbingConfig};
use gpcmod::estimate::rls::{Rls, RlsConfig};
use gpcmod::order::controller::ModGpc;
use gpcmod::order::machine::ModConfig;
use gpcmod::params::set;
use gpcmod::params::Tuning;
use gpcmod::sim::config::EstimatorInit;
use gpcmod::sim::robustness::{
    conditions, mod_scenarios, run_condition, run_one, use_fmu_defaults, MAX_SEEDS,
};
use gpcmod::sim::scenario::find;
use gpcmod::sim::simulate;
use gpcmod::snapshot::{Restore, Save, SnapshotReader, SnapshotWriter};

fn run(name: &str, sets: &[(&str, &str)]) -> gpcmod::sim::Outcome {
    let mut s = find(name).unwrap().config;
    for (k, v) in sets {
        set(&mut s, k, v).unwrap();
    }
    simulate(&s).unwrap()
}

/// A cold start of `name` (θ₀ = 0) with `sets`: its first loop's summary
/// and the time of its first hand-over; it must not diverge.
fn cold_start(name: &str, sets: &[(&str, &str)]) -> (gpcmod::sim::LoopSummary, f64) {
    let mut all = vec![("estimator.init", "zero")];
    all.extend_from_slice(sets);
    let o = run(name, &all);
    assert!(!o.summary.diverged, "{name} diverged");
    let l = o.summary.loops[0].clone();
    let hand_over = l.time_to_informative.expect("hands over");
    (l, hand_over)
}

#[test]
fn a_cold_started_link_probes_hands_over_and_tracks() {
    let o = run("fig6.2-B", &[("estimator.init", "zero")]);
    let l = &o.summary.loops[0];
    assert!(!o.summary.diverged);
    let informative = l.time_to_informative.expect("hands over");
    assert!(informative > 0.0 && informative < 2.0, "{informative}");
    let track = l.time_to_track.expect("tracks");
    assert!(track <= 3.0, "time to track {track}");
    assert!(l.rms_error_last_2s < 0.05);
    // Probing and the hand-over keep the tip within 10 % of the square
    // wave's range (docs/robustness.md, column "excursion").
    assert!(l.excursion < 0.1, "excursion {}", l.excursion);
    // Probing first, then control for the rest of the run.
    let phases: Vec<Phase> = o.records.iter().map(|r| r[0].control.phase).collect();
    let k = phases.iter().position(|p| *p == Phase::Control).unwrap();
    assert!(k > 0 && phases[..k].iter().all(|p| *p == Phase::Probing));
    assert!(phases[k..].iter().all(|p| *p == Phase::Control));
    // The probing input is the held level ± the automatic amplitude (1
    // without limits); noise-free it never grows.
    assert_eq!(l.probing_scale, 1.0);
    assert!(o.records[..k]
        .iter()
        .all(|r| (r[0].control.u.abs() - 1.0).abs() < 1e-12));
    // The hand-over is bumpless: GPC's first move starts from the last probing input.
    let first = &o.records[k][0].control;
    assert_eq!(first.u - first.du, o.records[k - 1][0].control.u);
}

#[test]
fn a_cold_start_judges_its_order_on_the_controlled_loop_not_on_the_probing_signal() {
    // At a setpoint of 5 MOD's look-ahead bound is 25 times the reference
    // one, while the probing signal's window is as large as at 1: judged
    // on it alone, the 2-mode link stays at order 4.
    let (l, hand_over) = cold_start("fig6.4-B", &[("setpoint.amplitude", "5")]);
    let raised: Vec<_> = l
        .order_changes
        .iter()
        .filter(|c| c.to > c.from && c.reason.starts_with("under (least squares"))
        .collect();
    assert!(
        raised.iter().any(|c| c.t > hand_over && c.to == 6),
        "{:?} (hand-over at {hand_over} s)",
        l.order_changes
    );
    assert_eq!(l.final_order, 6);
    assert!(l.rms_error_last_2s < 0.05 * 5.0);
}

#[test]
fn the_look_ahead_after_a_hand_over_is_made_in_the_wait_after_an_order_change() {
    // fig6.8-A waits NUDT = 2 s after an increase. Its cold start goes
    // 2 → 4 on the probing data at 0.59 s and hands over at 0.76 s, inside
    // that wait; the controlled transient has left the window by its end.
    let (l, hand_over) = cold_start("fig6.8-A", &[]);
    let before = l
        .order_changes
        .iter()
        .rev()
        .find(|c| c.t < hand_over)
        .expect("a change while probing");
    let after = l
        .order_changes
        .iter()
        .find(|c| c.t > hand_over)
        .expect("a change after the hand-over");
    assert!(after.t < before.t + 2.0, "{:?}", l.order_changes);
    assert_eq!((after.from, after.to), (4, 6), "{:?}", l.order_changes);
    assert_eq!(l.final_order, 6);
}

/// The FMU's defaults in a step-all-then-exchange master with a noisy
/// sensor: the 2-mode link from θ₀ = 0, behind the master's unseen extra
/// sample and under noise of 0.1 % of the step, hands over, tracks within
/// the link's 3 s and ends inside the noise window [u → y order 4, state
/// order 6 + 2], in each of seeds 1–3 (the matrix's row
/// cold-start+delayed+noise-1e-3).
#[test]
fn a_cold_start_behind_the_delayed_exchange_under_noise_tracks() {
    for seed in ["1", "2", "3"] {
        let (l, hand_over) = cold_start(
            "fig6.4-B",
            &[
                ("sim.exchange", "delayed"),
                ("noise.std", "1e-3"),
                ("noise.relative", "true"),
                ("noise.seed", seed),
                ("sim.duration", "10"),
            ],
        );
        assert!(hand_over < 2.0, "seed {seed}: hands over at {hand_over}");
        let track = l.time_to_track.expect("tracks");
        assert!(track <= 3.0, "seed {seed}: time to track {track}");
        assert!(
            l.rms_error_last_2s < 0.05,
            "seed {seed}: {}",
            l.rms_error_last_2s
        );
        assert!(
            (4..=8).contains(&l.final_order),
            "seed {seed}: {:?}",
            l.order_changes
        );
    }
}

/// Under noise of 1 % of the step the 2-mode link's probing response lies
/// below the noise: the ratio test never passes, the errors come within
/// the noise with an insignificant gain, the amplitude doubles up to its
/// cap, and the gain test then hands over (docs/robustness.md, "Cold
/// start under noise").
#[test]
fn a_cold_start_under_noise_grows_its_probing_and_hands_over() {
    let noisy = [
        ("estimator.init", "zero"),
        ("noise.std", "1e-2"),
        ("noise.relative", "true"),
        ("noise.seed", "1"),
        ("sim.duration", "10"),
    ];
    let o = run("fig6.2-B", &noisy);
    let l = &o.summary.loops[0];
    assert!(!o.summary.diverged, "{:?}", o.summary.stop_reason);
    let informative = l.time_to_informative.expect("hands over");
    assert!(informative < 2.0, "{informative}");
    assert_relative_eq!(l.probing_scale, 8.0);
    let track = l.time_to_track.expect("tracks");
    assert!(track < 3.0, "time to track {track}");
    assert!(l.rms_error_last_2s < 0.01, "{}", l.rms_error_last_2s);
    // The probing input starts at the automatic amplitude (1) and grows
    // by doublings, never beyond 8.
    let k = o
        .records
        .iter()
        .position(|r| r[0].control.phase == Phase::Control)
        .unwrap();
    let levels: Vec<f64> = o.records[..k]
        .iter()
        .map(|r| r[0].control.u.abs())
        .collect();
    assert_relative_eq!(levels[0], 1.0);
    assert!(levels
        .iter()
        .all(|u| [1.0, 2.0, 4.0, 8.0].iter().any(|a| (u - a).abs() < 1e-12)));
    assert!(levels.windows(2).all(|w| w[1] >= w[0]));
    // Without the growth the signal stays below the noise: no hand-over.
    let mut fixed = noisy.to_vec();
    fixed.push(("probe.max_scale", "1"));
    let o = run("fig6.2-B", &fixed);
    assert_eq!(o.summary.loops[0].time_to_informative, None);
    assert_relative_eq!(o.summary.loops[0].probing_scale, 1.0);
}

/// One sample of a probing state whose output rises by 1 a sample, with
/// the a-priori error `error` of the model `rls`.
fn rising(p: &mut Probing, y: &mut f64, rls: &Rls, error: f64) -> Phase {
    *y += 1.0;
    p.observe(*y, error, rls, 0.0)
}

#[test]
fn a_gain_sign_corrected_in_control_keeps_control_and_an_unexplained_one_hands_back() {
    // y(t) = y(t−1) + b·u(t−1): B̂(1) = b.
    let model = |b: f64| {
        Rls::new(RlsConfig {
            order: 1,
            theta0: Some(vec![-1.0, b]),
            ..RlsConfig::default()
        })
        .unwrap()
    };
    let (plus, minus) = (model(1.0), model(-1.0));
    let mut p = Probing::new(ProbingConfig::default(), false, 0.0);
    let mut y = 0.0;
    let mut probed = 0;
    while rising(&mut p, &mut y, &plus, 0.01) == Phase::Probing {
        probed += 1;
        assert!(probed < 100, "never handed over");
    }
    // Errors of 1 % of the increments pass the ratio test (ε = 0.01 on
    // squares): the turned sign is a correction, and becomes the loop's.
    assert_eq!(rising(&mut p, &mut y, &minus, 0.01), Phase::Control);
    assert_eq!(rising(&mut p, &mut y, &minus, 0.01), Phase::Control);
    // Errors as large as the increments: the model explains nothing, and
    // a sign change then hands back to probing.
    for _ in 0..20 {
        assert_eq!(rising(&mut p, &mut y, &minus, 1.0), Phase::Control);
    }
    assert_eq!(rising(&mut p, &mut y, &plus, 1.0), Phase::Probing);
}

#[test]
fn the_arms_cold_start_at_a_small_setpoint_corrects_its_gain_sign_in_control() {
    // The servo's two joints hand over on estimates whose gain sign the
    // controlled data then turn. A hand-back to probing at such a
    // correction holds the spool where the wrong sign drove it, and joint 2
    // runs away.
    let o = run(
        "servo-from-3",
        &[
            ("estimator.init", "zero"),
            ("setpoint.amplitude", "0.1"),
            ("sim.duration", "10"),
        ],
    );
    assert!(!o.summary.diverged, "{:?}", o.summary.stop_reason);
    for l in &o.summary.loops {
        assert!(
            l.rms_error_last_2s < 0.05 * 0.1,
            "RMS {}",
            l.rms_error_last_2s
        );
    }
}

#[test]
fn a_loop_with_a_prior_never_probes() {
    let o = run("fig3.2", &[]);
    assert!(o
        .records
        .iter()
        .all(|r| r[0].control.phase == Phase::Control));
    assert_eq!(o.summary.loops[0].time_to_informative, Some(0.0));
}

#[test]
fn without_probing_a_cold_loop_never_moves() {
    let o = run(
        "fig6.2-B",
        &[("estimator.init", "zero"), ("probe.enabled", "false")],
    );
    assert!(o.records.iter().all(|r| r[0].control.u == 0.0));
    assert!(o.summary.loops[0].time_to_track.is_none());
}

#[test]
fn probing_respects_the_input_and_rate_limits() {
    let o = run(
        "fig6.18-C",
        &[("estimator.init", "zero"), ("gpc.du_max", "0.02")],
    );
    for row in &o.records {
        for r in row {
            assert!(r.control.u.abs() <= 0.5 + 1e-12, "u = {}", r.control.u);
            assert!(r.control.du.abs() <= 0.02 + 1e-12, "du = {}", r.control.du);
        }
    }
}

#[test]
fn a_known_dead_time_keeps_the_arm_from_diverging() {
    let told = run(
        "fig4.4",
        &[("plant.delay_steps", "3"), ("estimator.delay", "3")],
    );
    assert!(!told.summary.diverged, "{:?}", told.summary.stop_reason);
    let untold = run(
        "fig4.4",
        &[
            ("plant.delay_steps", "3"),
            ("estimator.delay_check", "false"),
        ],
    );
    assert!(untold.summary.diverged);
    // The prior's check climbs to all 3 samples in the first samples, which
    // keeps the arm from diverging.
    let checked = run("fig4.4", &[("plant.delay_steps", "3")]);
    assert!(
        !checked.summary.diverged,
        "{:?}",
        checked.summary.stop_reason
    );
    for l in &checked.summary.loops {
        let moves: Vec<_> = l.delay_changes.iter().map(|d| (d.from, d.to)).collect();
        assert_eq!(moves, [(0, 1), (1, 2), (2, 3)], "{:?}", l.delay_changes);
        assert!(l.delay_changes.iter().all(|d| d.t < 0.02));
        assert_eq!(l.final_delay, 3);
    }
}

/// fig4.4's arm, both joints stepped from rest (+A at joint 1, −A at joint
/// 2), its estimators started from `theta0` (per joint; `None`: the plant
/// family's model) with P₀ = `p0`.
fn arm_steps_from_rest_with(a: f64, p0: &str, theta0: Option<&[Vec<f64>]>) -> gpcmod::sim::Outcome {
    let mut s = find("fig4.4").unwrap().config;
    if let Some(models) = theta0 {
        for (l, theta) in s.loops.iter_mut().zip(models) {
            l.controller.estimator.theta0 = Some(theta.clone());
        }
    }
    let (up, down) = (a.to_string(), (-a).to_string());
    for (k, v) in [
        ("setpoint1.kind", "step"),
        ("setpoint1.amplitude", &up),
        ("setpoint2.kind", "step"),
        ("setpoint2.amplitude", &down),
        ("estimator.p0", p0),
    ] {
        set(&mut s, k, v).unwrap();
    }
    simulate(&s).unwrap()
}

fn arm_steps_from_rest(a: f64, p0: &str) -> gpcmod::sim::Outcome {
    arm_steps_from_rest_with(a, p0, None)
}

/// The arm's start-up recipe of docs/fmu.md: the plant family's model
/// trusted (P₀ = 10⁻²) holds steps from rest of every size behind a
/// Gauss–Seidel master, where the thesis's P₀ = 10⁴ lets the first
/// samples overwrite the model and a step of 0.1 rad runs away.
#[test]
fn the_arm_from_a_trusted_prior_holds_steps_from_rest() {
    for a in [0.1, 0.5, 2.0] {
        let o = arm_steps_from_rest(a, "1e-2");
        assert!(!o.summary.diverged, "A = {a}: {:?}", o.summary.stop_reason);
        for (i, l) in o.summary.loops.iter().enumerate() {
            assert!(
                l.rms_error_last_2s < 0.05 * a,
                "A = {a}, joint {}: RMS {}",
                i + 1,
                l.rms_error_last_2s
            );
            assert!(
                l.max_abs_error <= 2.5 * a,
                "A = {a}, joint {}: swings {} rad",
                i + 1,
                l.max_abs_error
            );
        }
    }
    let untrusted = arm_steps_from_rest(0.1, "1e4");
    assert!(untrusted.summary.diverged);
}

/// docs/fmu.md: a model of the arm's own Gauss–Seidel log (fig6.18-B's
/// run, an order-3 RLS per joint, as `gpcmod replay` estimates it),
/// trusted, holds steps from rest without a joint ever further from its
/// setpoint than the step (`examples/arm_prior.rs` runs every size).
#[test]
fn the_arm_from_a_model_of_its_own_log_holds_steps_without_a_swing() {
    let log = run("fig6.18-B", &[]);
    let models: Vec<Vec<f64>> = (0..2)
        .map(|j| {
            let cfg = RlsConfig {
                order: 3,
                p0: 1000.0,
                ..RlsConfig::default()
            };
            let joint = log.records.iter().map(|row| (row[j].y, row[j].control.u));
            Rls::over_record(cfg, joint).unwrap().theta().to_vec()
        })
        .collect();
    for a in [0.1, 2.0] {
        let o = arm_steps_from_rest_with(a, "1e-2", Some(&models));
        assert!(!o.summary.diverged, "A = {a}");
        for l in &o.summary.loops {
            assert!(
                l.rms_error_last_2s < 0.05 * a,
                "A = {a}: {}",
                l.rms_error_last_2s
            );
            assert!(l.max_abs_error <= 1.05 * a, "A = {a}: {}", l.max_abs_error);
        }
    }
}

#[test]
fn bad_start_up_and_delay_parameters_are_refused_by_name() {
    let mut c = find("fig6.18-C").unwrap().config;
    for (key, value, needle) in [
        ("probe.amplitude", "-1", "probe.amplitude"),
        ("probe.informative_ratio", "0", "probe.informative_ratio"),
        ("probe.period", "0", "probe.period"),
        ("probe.max_scale", "0.5", "probe.max_scale"),
        ("estimator.delay", "33", "estimator.delay"),
    ] {
        let err = set(&mut c, key, value).unwrap_err().to_string();
        assert!(err.contains(needle), "{key}={value}: {err}");
    }
    // Beyond the input range (±0.5): refused when the run starts.
    let mut c = find("fig6.18-C").unwrap().config;
    set(&mut c, "probe.amplitude", "0.6").unwrap();
    let err = simulate(&c).unwrap_err().to_string();
    assert!(err.contains("probe.amplitude"), "{err}");
    let mut c = find("fig6.18-C").unwrap().config;
    set(&mut c, "estimator.delay", "3").unwrap();
    set(&mut c, "mod.delay_max", "2").unwrap();
    let err = simulate(&c).unwrap_err().to_string();
    assert!(err.contains("mod.delay_max"), "{err}");
}

/// The matrix's current counts (docs/robustness.md): baseline unchanged,
/// the cold start tracking everywhere and accepted in 18 of 20, the
/// delayed exchange accepted in 18 with none diverging.
#[test]
fn robustness_counts() {
    let scenarios = mod_scenarios(&[]).unwrap();
    assert_eq!(scenarios.len(), 20);
    let all = conditions();
    let get = |name: &str| {
        let c = all.iter().find(|c| c.name == name).unwrap();
        run_condition(&scenarios, c, 2).unwrap()
    };
    let baseline = get("baseline");
    assert_eq!((baseline.accepted[0], baseline.diverged[0]), (20, 0));
    let cold = get("cold-start");
    assert_eq!((cold.track[0], cold.diverged[0]), (20, 0));
    assert!(cold.accepted[0] >= 18, "{:?}", cold.accepted);
    let cold_delayed = get("cold-start+delayed");
    assert!(
        cold_delayed.accepted[0] >= 16,
        "{:?}",
        cold_delayed.accepted
    );
    // The master's extra sample, untold: the prior's dead-time check.
    let delayed = get("delayed-exchange");
    assert_eq!(delayed.diverged[0], 0, "{delayed:?}");
    assert!(delayed.accepted[0] >= 19, "{:?}", delayed.accepted);
    for name in ["arm-dead-time-1", "arm-dead-time-3"] {
        let r = get(name);
        assert_eq!(r.diverged[0], 0, "{name}: {r:?}");
    }
    // One sample of plant dead time: every loop tracks (the prior's check
    // finds it; servo-from-3's link 1 needs the saturated-epoch rule).
    let dead_time_1 = get("arm-dead-time-1");
    assert_eq!(dead_time_1.track[0], 6, "{dead_time_1:?}");
    // The result does not depend on the thread count.
    let c = all.iter().find(|c| c.name == "cold-start").unwrap();
    assert_eq!(run_condition(&scenarios, c, 1).unwrap(), cold);
}

/// With MOD turned off by a `--set`, the matrix judges the same loop (at
/// its start order) instead of accepting a run with nothing to judge, and
/// no more: the `--set` on every loop gives fig6.14-B's joint 2, which
/// runs without MOD, a MOD configuration too, but only joint 1, the
/// scenario's MOD loop, is judged. It keeps its start order 2, and behind
/// the arm's 3 samples of dead time misses the RMS bound.
#[test]
fn mod_turned_off_still_judges_the_mod_loops() {
    let mut scenarios = mod_scenarios(&["fig6.14-B".into()]).unwrap();
    set(&mut scenarios[0].config, "mod.enabled", "false").unwrap();
    assert_eq!(scenarios[0].config.mod_configured_loops(), vec![0, 1]);
    let all = conditions();
    let dead_time_3 = all.iter().find(|c| c.name == "arm-dead-time-3").unwrap();
    let r = run_condition(&scenarios, dead_time_3, 1).unwrap();
    let run = &r.runs[0];
    assert_eq!(run.final_orders, vec![2], "{run:?}");
    assert_eq!(run.rms_last_2s.len(), 1, "{run:?}");
    assert!(!run.tracks && !run.accepted, "{run:?}");
    assert_eq!(run.order_changes, 0, "{run:?}");
}

/// A `mod.*` key set to the value a scenario already has changes nothing
/// in the matrix: fig6.18-B's link 1, which runs without MOD, is not
/// judged because the `--set` gave it a MOD configuration.
#[test]
fn a_mod_key_set_to_its_value_leaves_the_judged_loops_alone() {
    let scenarios = mod_scenarios(&["fig6.18-B".into()]).unwrap();
    let mut set_too = scenarios.clone();
    set(&mut set_too[0].config, "mod.output_error", "true").unwrap();
    assert_eq!(set_too[0].config.mod_configured_loops(), vec![0, 1]);
    let all = conditions();
    let baseline = all.iter().find(|c| c.name == "baseline").unwrap();
    let plain = run_condition(&scenarios, baseline, 1).unwrap();
    let with_set = run_condition(&set_too, baseline, 1).unwrap();
    assert_eq!(plain.runs[0].final_orders.len(), 1);
    assert_eq!(plain, with_set);
}

/// Started at its plant's order, noise-free, no MOD loop changes its order:
/// every scenario but the one whose plant gains a mode mid-run, each
/// accepted, none with a false alarm.
#[test]
fn loops_started_at_the_plant_order_keep_it_without_noise() {
    let scenarios = mod_scenarios(&[]).unwrap();
    let baseline = conditions()
        .into_iter()
        .find(|c| c.name == "baseline")
        .unwrap();
    let r = run_condition(&scenarios, &baseline.at_plant_order(), 2).unwrap();
    assert_eq!(r.scenarios, 19);
    assert!(r
        .runs
        .iter()
        .all(|run| run.scenario != "mode-appears-at-5s"));
    for run in &r.runs {
        assert!(run.accepted, "{run:?}");
        assert_eq!(run.final_orders, run.plant_orders, "{run:?}");
        assert_eq!(run.order_changes, 0, "{run:?}");
    }
    assert_eq!(r.mean_changes_per_10s(), 0.0);
}

/// The order changes after the start-up leave out those in the first
/// second: fig6.2-B from its plant's order 6 at σ = 1e-3 (seed 1)
/// goes 6 → 8 on the J rule at 0.06 s and 8 → 4 on the window test at
/// 0.59 s, and keeps 4 for the rest of its 10 s.
#[test]
fn false_alarms_after_the_start_up_leave_out_its_changes() {
    let scenarios = mod_scenarios(&["fig6.2-B".into()]).unwrap();
    let noise = conditions()
        .into_iter()
        .find(|c| c.name == "noise-1e-3")
        .unwrap()
        .at_plant_order();
    let run = run_one(&scenarios[0], &noise, Some(1)).unwrap();
    assert_eq!(
        (run.order_changes, run.final_orders.clone()),
        (2, vec![4]),
        "{run:?}"
    );
    assert_relative_eq!(run.changes_per_10s, 2.0, max_relative = 1e-9);
    assert_eq!(run.changes_after_start_up_per_10s, 0.0, "{run:?}");
    // Noise-free fig6.4-C goes 4 → 2 → 8 in its first 0.6 s and 8 → 7 → 6
    // at 1.06 and 1.56 s: two changes in the 9 s after the start-up.
    let scenarios = mod_scenarios(&["fig6.4-C".into()]).unwrap();
    let baseline = conditions()
        .into_iter()
        .find(|c| c.name == "baseline")
        .unwrap();
    let run = run_one(&scenarios[0], &baseline, None).unwrap();
    assert_eq!(run.order_changes, 4, "{run:?}");
    assert_relative_eq!(
        run.changes_after_start_up_per_10s,
        20.0 / 9.0,
        max_relative = 1e-9
    );
}

/// docs/fmu.md's advice for a trusted model on the link: from the plant's
/// order with P₀ = 10⁻² and MOD off, the 1- and 2-mode links track under
/// white noise of 1 % of the step (seed 1), while MOD on the same model
/// (P₀ = 10⁻⁸, 0.1 % noise) leaves the 1-mode link's order 4 for 3 on
/// the rise-phase over rule at 0.08 s, and the loop diverges.
#[test]
fn a_trusted_model_on_the_link_tracks_under_noise_with_mod_off() {
    let at_plant_order = |name: &str| {
        conditions()
            .into_iter()
            .find(|c| c.name == name)
            .unwrap()
            .at_plant_order()
    };
    let noisy = at_plant_order("noise-1e-2");
    for name in ["fig6.4-B", "fig6.10-B"] {
        let mut scenarios = mod_scenarios(&[name.into()]).unwrap();
        set(&mut scenarios[0].config, "estimator.p0", "1e-2").unwrap();
        set(&mut scenarios[0].config, "mod.enabled", "false").unwrap();
        let run = run_one(&scenarios[0], &noisy, Some(1)).unwrap();
        assert!(run.accepted && !run.diverged, "{name}: {run:?}");
    }
    let mut scenarios = mod_scenarios(&["fig6.10-B".into()]).unwrap();
    set(&mut scenarios[0].config, "estimator.p0", "1e-8").unwrap();
    let run = run_one(&scenarios[0], &at_plant_order("noise-1e-3"), Some(1)).unwrap();
    assert!(run.diverged, "{run:?}");
}

/// On `GpcMod.fmu`'s defaults every loop runs the FMU's controller from
/// θ₀ = 0, keeping the scenario's sample period and input limits, and every
/// loop is judged: fig6.14-B's fixed-order joint runs MOD too.
#[test]
fn a_scenario_on_the_fmus_defaults_runs_its_tuning_and_judges_every_loop() {
    let mut scenarios = mod_scenarios(&["fig6.14-B".into()]).unwrap();
    let thesis = scenarios[0].config.clone();
    use_fmu_defaults(&mut scenarios[0].config);
    let defaults = Tuning::default();
    for (l, t) in scenarios[0].config.loops.iter().zip(&thesis.loops) {
        assert_eq!(l.init, EstimatorInit::Zero);
        assert_eq!(l.mod_config, Some(defaults.mod_config));
        assert_eq!(l.controller.gpc, defaults.controller.gpc);
        assert_eq!(l.controller.estimator, defaults.controller.estimator);
        assert_eq!(
            (l.controller.h, l.controller.u_min, l.controller.u_max),
            (t.controller.h, t.controller.u_min, t.controller.u_max)
        );
        assert_eq!(l.input_scale, t.input_scale);
    }
    let all = conditions();
    let baseline = all.iter().find(|c| c.name == "baseline").unwrap();
    let thesis_run = run_one(&scenarios[0], baseline, None).unwrap();
    assert_eq!(thesis_run.final_orders.len(), 1);
    let run = run_one(&scenarios[0], &baseline.clone().on_fmu_defaults(), None).unwrap();
    assert_eq!(run.final_orders.len(), 2);
    let o = simulate(&scenarios[0].config).unwrap();
    for (i, l) in o.summary.loops.iter().enumerate() {
        assert_eq!(run.rms_last_2s[i], l.rms_error_last_2s);
        assert_eq!(run.final_orders[i], l.final_order);
    }
}

/// The noise conditions run every scenario over five seeds, each seed its
/// own draws, judged with the noise window; the counts do not depend on
/// the thread count.
#[test]
fn noise_conditions_run_per_seed() {
    let scenarios = mod_scenarios(&["fig6.10-B".into(), "fig6.18-B".into()]).unwrap();
    let all = conditions();
    let c = all.iter().find(|c| c.name == "noise-3e-3").unwrap();
    let r = run_condition(&scenarios, c, 2).unwrap();
    assert_eq!(r.runs.len(), 10);
    assert_eq!(r.accepted.len(), 5);
    let rms: Vec<f64> = r.runs.iter().map(|run| run.rms_last_2s[0]).collect();
    assert!(
        rms.windows(2).all(|w| w[0] != w[1]),
        "each seed draws its own noise: {rms:?}"
    );
    for run in &r.runs {
        assert!(run.io_orders[0] <= run.plant_orders[0]);
    }
    assert_eq!(run_condition(&scenarios, c, 1).unwrap(), r);
}

/// `--seeds N` runs a noisy condition over seeds 1..=N (the first five are
/// the default's), leaves a noise-free one at its single run, and refuses
/// a count outside 1..=MAX_SEEDS naming `seeds`.
#[test]
fn a_seed_count_replaces_the_noisy_conditions_seeds() {
    let scenarios = mod_scenarios(&["fig6.10-B".into()]).unwrap();
    let all = conditions();
    let noisy = all.iter().find(|c| c.name == "noise-1e-3").unwrap();
    let seven = noisy.clone().with_seed_count(7).unwrap();
    assert_eq!(seven.seeds, (1..=7).collect::<Vec<u64>>());
    let r = run_condition(&scenarios, &seven, 2).unwrap();
    assert_eq!((r.runs.len(), r.accepted.len()), (7, 7));
    let five = run_condition(&scenarios, noisy, 2).unwrap();
    assert_eq!(r.runs[..5], five.runs[..]);
    let baseline = all.iter().find(|c| c.name == "baseline").unwrap();
    assert!(baseline
        .clone()
        .with_seed_count(7)
        .unwrap()
        .seeds
        .is_empty());
    for bad in [0, MAX_SEEDS + 1] {
        let e = noisy.clone().with_seed_count(bad).unwrap_err().to_string();
        assert!(e.contains("`seeds`"), "{e}");
    }
}

/// A cold-started loop with MOD on y(t) = 0.95 y(t−1) + 0.002 u(t−1) + v(t),
/// v uniform noise of standard deviation 0.01: the probing response lies
/// below the noise, so the amplitude grows.
fn quiet_plant_loop() -> ModGpc {
    let cfg = AdaptiveGpcConfig {
        estimator: RlsConfig {
            order: 1,
            ..Default::default()
        },
        ..Default::default()
    };
    let m = ModConfig {
        n_min: 1,
        n_max: 3,
        ..ModConfig::default()
    };
    ModGpc::new(cfg, Some(m)).unwrap()
}

/// Steps `c` for `steps` samples on the plant state (x, u(t−1), noise
/// generator); returns the inputs.
fn run_quiet(c: &mut ModGpc, plant: &mut (f64, f64, u64), steps: usize) -> Vec<f64> {
    let w = vec![1.0; c.controller().config().max_n2()];
    let mut out = vec![];
    for k in 0..steps {
        let (x, u1, seed) = *plant;
        let seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        // Uniform on [−√3, √3]·0.01: standard deviation 0.01.
        let v = ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * 3f64.sqrt() * 0.01;
        let u = c.step(k as f64 * 0.01, x + v, 1.0, &w).unwrap().control.u;
        *plant = (0.95 * x + 0.002 * u1, u, seed);
        out.push(u);
    }
    out
}

#[test]
fn a_grown_probing_amplitude_round_trips_through_a_snapshot() {
    let mut c = quiet_plant_loop();
    let mut plant = (0.0, 0.0, 7);
    // Saved while probing, once the amplitude has grown; the run after it
    // holds the hand-over.
    let grown = (0..300).any(|_| {
        run_quiet(&mut c, &mut plant, 1);
        let p = c.controller().probing();
        p.phase() == Phase::Probing && p.scale() > 1.0
    });
    assert!(grown);
    let mut w = SnapshotWriter::default();
    c.save(&mut w);
    let bytes = w.into_bytes();
    let at = plant;
    let first = run_quiet(&mut c, &mut plant, 300);
    assert_eq!(c.controller().probing().phase(), Phase::Control);
    let mut fresh = quiet_plant_loop();
    fresh.restore(&mut SnapshotReader::new(&bytes)).unwrap();
    let mut again = at;
    assert_eq!(first, run_quiet(&mut fresh, &mut again, 300));
}
