//! The prior's dead-time check (`control::delay_check`) on data an exact
//! prior generates with a known dead time, and in the closed loop behind a
//! step-all-then-exchange master.

use gpcmod::control::delay_check::{
    DelayMove, DelayTest, PriorDelayCheck, LEVEL, SPAN, WINDOW_PER_PARAMETER,
};
use gpcmod::control::poles::closed_loop_poles;
use gpcmod::params::set;
use gpcmod::sim::scenario::find;
use gpcmod::sim::simulate;
use gpcmod::sim::{initial_theta, EstimatorInit};

/// x(t) = 1.5 x(t−1) − 0.7 x(t−2) + 0.2 u(t−1−d) + 0.1 u(t−2−d), measured
/// as y = x + noise: the check's verdict at every sample (the dead time in
/// use follows each one), newest-first histories of the measurements as the
/// controller keeps them.
fn verdicts(
    true_delay: usize,
    configured: usize,
    noise: impl Fn(usize) -> f64,
) -> Vec<Option<usize>> {
    moves(true_delay, configured, LEVEL, noise)
        .into_iter()
        .map(|m| m.map(|m| m.to))
        .collect()
}

/// As [`verdicts`], with the evidence, the variance-ratio test at `level`.
fn moves(
    true_delay: usize,
    configured: usize,
    level: f64,
    noise: impl Fn(usize) -> f64,
) -> Vec<Option<DelayMove>> {
    let prior = [-1.5, 0.7, 0.2, 0.1];
    let mut check = PriorDelayCheck::new(&prior, configured, configured + SPAN).with_level(level);
    let (mut x_hist, mut y_hist, mut u_hist) = ([0.0; 2], vec![0.0; 12], vec![0.0; 12]);
    let mut current = configured;
    let mut out = vec![];
    for t in 0..12 {
        let x = 1.5 * x_hist[0] - 0.7 * x_hist[1]
            + 0.2 * u_hist[true_delay]
            + 0.1 * u_hist[true_delay + 1];
        x_hist = [x, x_hist[0]];
        let y = x + noise(t);
        let verdict = check.observe(y, &y_hist, &u_hist, current);
        current = verdict.map_or(current, |m| m.to);
        out.push(verdict);
        y_hist.rotate_right(1);
        y_hist[0] = y;
        u_hist.rotate_right(1);
        u_hist[0] = if t % 3 == 0 { 1.0 } else { -0.5 };
    }
    out
}

#[test]
fn an_exact_prior_one_sample_late_is_found_at_once() {
    let v = verdicts(1, 0, |_| 0.0);
    let first = v.iter().position(|d| d.is_some()).expect("found");
    assert_eq!(v[first], Some(1));
    assert!(first <= 3, "found at sample {first}");
    assert!(
        v[first + 1..].iter().all(|d| d.is_none()),
        "the longer candidates never look better: {v:?}"
    );
}

#[test]
fn a_longer_dead_time_is_climbed_to_a_sample_at_a_time_and_never_passed() {
    for true_delay in 2..=SPAN {
        let v = verdicts(true_delay, 0, |_| 0.0);
        let moves: Vec<usize> = v.iter().flatten().copied().collect();
        assert_eq!(moves.last(), Some(&true_delay), "{v:?}");
        assert!(moves.windows(2).all(|w| w[0] < w[1]), "{v:?}");
        let last = v.iter().rposition(|d| d.is_some()).unwrap();
        assert!(last <= true_delay + 2, "found at sample {last}: {v:?}");
    }
}

#[test]
fn a_prior_that_fits_at_its_delay_keeps_it_under_noise() {
    let noise = |t: usize| 1e-3 * (((t * 7919) % 17) as f64 / 8.0 - 1.0);
    for configured in [0, 1] {
        assert!(verdicts(configured, configured, |_| 0.0)
            .iter()
            .all(|d| d.is_none()));
        assert!(verdicts(configured, configured, noise)
            .iter()
            .all(|d| d.is_none()));
    }
}

/// Zero-mean pseudo-random noise of standard deviation `std` (uniform),
/// draw `seed`.
fn noise_of(std: f64, seed: u64) -> impl Fn(usize) -> f64 {
    move |t: usize| {
        let mut x = (t as u64 + 1)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(seed.wrapping_mul(0xD1B5_4A32_D192_ED03));
        x ^= x >> 31;
        x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        x ^= x >> 29;
        std * 12f64.sqrt() * ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
    }
}

#[test]
fn under_noise_a_late_prior_is_found_by_the_variance_ratio_at_the_end() {
    // The first response, 0.2, is a few noise standard deviations: no
    // candidate predicts a thousand times better, but over the window the
    // late prior's errors are far above the right one's.
    let window = WINDOW_PER_PARAMETER * 2 * 2;
    let m = moves(1, 0, LEVEL, noise_of(0.02, 1));
    let found: Vec<(usize, DelayMove)> = m
        .iter()
        .enumerate()
        .filter_map(|(t, m)| m.map(|m| (t, m)))
        .collect();
    assert_eq!(found.len(), 1, "{m:?}");
    let (t, found) = found[0];
    assert_eq!((found.from, found.to), (0, 1));
    assert_eq!(t + 1, window, "decided at the check's last sample");
    let DelayTest::VarianceRatio {
        ratio,
        level,
        bound,
        samples,
    } = found.test
    else {
        panic!("not the variance-ratio test: {found:?}");
    };
    assert_eq!((samples, level), (window, LEVEL));
    assert!(ratio >= bound && bound > 1.0, "{ratio} against {bound}");
    assert!(found.to_string().contains("times better than d = 0"));
    // At level 0 the thousandfold test decides alone, and does not; at the
    // largest level accepted the test still decides (its bound, F's median
    // at level ½, is about 1).
    assert!(moves(1, 0, 0.0, noise_of(0.02, 1))
        .iter()
        .all(|m| m.is_none()));
    let loosest = moves(1, 0, 0.5f64.next_down(), noise_of(0.02, 1));
    assert!(loosest.iter().flatten().any(|m| m.to == 1), "{loosest:?}");
}

#[test]
fn under_noise_a_prior_at_its_delay_keeps_it_at_about_the_tests_level() {
    // A right prior moves only on a false alarm of the test at its end.
    // The minimum over four longer candidates and the coloured equation
    // error A(q⁻¹)v move the rate from the nominal 1 %; it must stay of
    // that order (0 to 3 of 400 draws here), and far below what a late
    // prior gives (399 of 400 found).
    let draws: u64 = 400;
    for std in [0.02, 0.1, 1.0] {
        for configured in [0, 1] {
            let alarms = (0..draws)
                .filter(|&seed| {
                    moves(configured, configured, LEVEL, noise_of(std, seed))
                        .iter()
                        .any(|d| d.is_some())
                })
                .count();
            assert!(
                alarms as u64 <= draws / 50,
                "σ {std}, d = {configured}: {alarms} of {draws} moved"
            );
        }
    }
    let found = (0..draws)
        .filter(|&seed| {
            moves(1, 0, LEVEL, noise_of(0.02, seed))
                .iter()
                .flatten()
                .any(|m| m.to == 1)
        })
        .count();
    assert!(
        found as u64 >= draws * 9 / 10,
        "a late prior found in {found} of {draws}"
    );
}

#[test]
fn the_arm_finds_two_samples_of_transport_delay_and_tracks() {
    // Candidates stopping at `delay` + 1 would take one of the two samples,
    // and the MOD loop then misses its bound (RMS 0.068 rad over the last
    // 2 s).
    let mut c = find("fig6.18-C").unwrap().config;
    set(&mut c, "plant.delay_steps", "2").unwrap();
    let out = simulate(&c).unwrap();
    assert!(!out.summary.diverged);
    for (i, l) in out.summary.loops.iter().enumerate() {
        assert_eq!(l.final_delay, 2, "loop {}", i + 1);
        assert!(l.delay_changes.iter().all(|d| d.t <= 0.015));
        let rms = l.rms_error_last_2s;
        assert!(
            rms < 0.025,
            "loop {}: RMS error over the last 2 s {rms}",
            i + 1
        );
    }
}

#[test]
fn the_two_mode_link_survives_the_masters_extra_sample_untold() {
    // fig6.4-B diverges within 0.2 s behind a step-all-then-exchange master
    // without the check (`estimator.delay_check=false`).
    let mut c = find("fig6.4-B").unwrap().config;
    set(&mut c, "sim.exchange", "delayed").unwrap();
    let checked = simulate(&c).unwrap();
    let reason = &checked.summary.loops[0].delay_changes[0].reason;
    assert!(reason.contains("1000 times worse"), "{reason}");
    assert!(!checked.summary.diverged);
    let rms = checked.summary.loops[0].rms_error_last_2s;
    assert!(rms < 1e-3, "RMS error over the last 2 s {rms:e}");
    let changes = &checked.summary.loops[0].delay_changes;
    assert_eq!(changes.len(), 1);
    assert_eq!((changes[0].from, changes[0].to), (0, 1));
    assert!(changes[0].t <= 0.02);
    set(&mut c, "estimator.delay_check", "false").unwrap();
    assert!(simulate(&c).unwrap().summary.diverged);
    // Immediate exchange: the prior fits at d = 0 and keeps it.
    let plain = simulate(&find("fig6.4-B").unwrap().config).unwrap();
    assert!(plain.summary.loops[0].delay_changes.is_empty());
}

#[test]
fn the_two_mode_link_behind_the_master_under_noise_finds_its_sample_at_the_checks_end() {
    // Noise of 1e-3 hides the first response from the thousandfold test;
    // at level 0 (that test alone) these runs keep d = 0 and diverge.
    for seed in ["1", "2", "5"] {
        let noisy = behind_the_master_under_noise(seed);
        let run = survives("fig6.2-B", &noisy, seed);
        let l = &run.summary.loops[0];
        assert_eq!(l.final_delay, 1, "seed {seed}");
        assert_eq!(
            l.delay_changes.len(),
            1,
            "seed {seed}: {:?}",
            l.delay_changes
        );
        let change = &l.delay_changes[0];
        assert_eq!((change.from, change.to), (0, 1));
        assert!(
            change.reason.contains("the F(8, 8) quantile at level 0.01"),
            "{}",
            change.reason
        );
        let rms = l.rms_error_last_2s;
        assert!(
            rms < 2e-3,
            "seed {seed}: RMS error over the last 2 s {rms:e}"
        );
        let off = diverges_with("fig6.2-B", &noisy, ("estimator.delay_check_level", "0"));
        assert!(off.loops[0].delay_changes.is_empty());
    }
}

#[test]
fn a_dead_time_outside_the_candidates_is_left_alone() {
    // Candidates 0 and 1; another rule has set the dead time to 3.
    let prior = [-0.9, 0.5];
    let mut check = PriorDelayCheck::new(&prior, 0, 1);
    // y = 0 fits d = 1 exactly and d = 0 not: with the current dead time
    // read as candidate 0 the check would move it to 1.
    let (y_past, mut u_past) = ([0.0; 8], [0.0; 8]);
    u_past[0] = 1.0;
    for _ in 0..4 {
        assert!(check.observe(0.0, &y_past, &u_past, 3).is_none());
    }
    // The same data with the dead time at candidate 0 do move it.
    let mut check = PriorDelayCheck::new(&prior, 0, 1);
    let found: Vec<_> = (0..4)
        .map(|_| check.observe(0.0, &y_past, &u_past, 0).map(|m| m.to))
        .collect();
    assert!(found.contains(&Some(1)), "{found:?}");
}

#[test]
fn the_summarys_poles_are_those_of_the_loop_with_its_dead_time() {
    // Behind the master's extra sample the 2-mode link converges to its
    // exact model one sample late; the poles the summary reports must be
    // those of GPC on q⁻¹B̂/Â acting on the plant as the loop sees it.
    let mut c = find("fig6.4-B").unwrap().config;
    set(&mut c, "sim.exchange", "delayed").unwrap();
    let run = simulate(&c).unwrap();
    let l = &run.summary.loops[0];
    assert_eq!((l.final_order, l.final_delay), (6, 1));
    let theta = initial_theta(&c.plant, 0, 6, EstimatorInit::PlantFamily, 1.0)
        .unwrap()
        .unwrap();
    let late = |b: &[f64]| [&[0.0][..], b].concat();
    let gpc = &c.loops[0].controller.gpc;
    let true_loop = closed_loop_poles(
        &l.final_a,
        &late(&l.final_b),
        gpc,
        &theta[..6],
        &late(&theta[6..]),
    )
    .unwrap();
    // The closed loop leaves part of θ unidentified: the poles that the
    // data determine are the slow ones, the 2 modes' pairs.
    let slow = |p: &[gpcmod::control::poles::Pole]| p[..4].to_vec();
    let close = |p: &[gpcmod::control::poles::Pole], q: &[gpcmod::control::poles::Pole]| {
        p.iter()
            .zip(q)
            .map(|(p, q)| (p.re - q.re).abs().max((p.im.abs() - q.im.abs()).abs()))
            .fold(0.0, f64::max)
    };
    let reported = close(&slow(&l.poles), &slow(&true_loop));
    assert!(reported < 1e-4, "{:?} against {:?}", l.poles, true_loop);
    // Without the dead time the same model gives another loop.
    let undelayed = closed_loop_poles(&l.final_a, &l.final_b, gpc, &l.final_a, &l.final_b).unwrap();
    let moved = close(&slow(&undelayed), &slow(&true_loop));
    assert!(moved > 1e-3, "largest move of a slow pole {moved:e}");
}

/// A step-all-then-exchange master's extra sample under white noise of
/// 1e-3 × the setpoint, noise seed `seed`.
fn behind_the_master_under_noise(seed: &str) -> Vec<(&'static str, &str)> {
    vec![
        ("sim.exchange", "delayed"),
        ("noise.std", "1e-3"),
        ("noise.relative", "true"),
        ("noise.seed", seed),
    ]
}

/// Runs `name` with `sets`, asserting that it does not diverge.
fn survives(name: &str, sets: &[(&str, &str)], seed: &str) -> gpcmod::sim::Outcome {
    let run = simulate(&configured(name, sets)).unwrap();
    assert!(
        !run.summary.diverged,
        "{name}, seed {seed}: {:?}",
        run.summary.stop_reason
    );
    run
}

/// Runs `name` with `sets` and then `change`, asserting that it diverges.
fn diverges_with(name: &str, sets: &[(&str, &str)], change: (&str, &str)) -> gpcmod::sim::Summary {
    let mut c = configured(name, sets);
    set(&mut c, change.0, change.1).unwrap();
    let run = simulate(&c).unwrap();
    assert!(run.summary.diverged, "{name} {sets:?} with {change:?}");
    run.summary
}

/// `set` every key of `sets` on a copy of scenario `name`'s configuration.
fn configured(name: &str, sets: &[(&str, &str)]) -> gpcmod::sim::config::ClosedLoopConfig {
    let mut c = find(name).unwrap().config;
    for (key, value) in sets {
        set(&mut c, key, value).unwrap();
    }
    c
}

#[test]
fn an_extended_b_carries_the_two_mode_link_through_the_masters_sample_under_noise() {
    // Under white noise of 1e-3 × the setpoint, without the prior's check,
    // fig6.2-B (seed 2) with nb = na diverges at 0.15 s.
    let noisy = [
        ("sim.exchange", "delayed"),
        ("noise.std", "1e-3"),
        ("noise.relative", "true"),
        ("noise.seed", "2"),
        ("estimator.delay_check", "false"),
    ];
    let plain = simulate(&configured("fig6.2-B", &noisy)).unwrap();
    assert!(plain.summary.diverged);
    let mut c = configured("fig6.2-B", &noisy);
    set(&mut c, "estimator.b_extra", "1").unwrap();
    let out = simulate(&c).unwrap();
    assert!(!out.summary.diverged);
    let l = &out.summary.loops[0];
    assert!(
        l.rms_error_last_2s < 5e-3,
        "RMS error over the last 2 s {:e}",
        l.rms_error_last_2s
    );
    // MOD's first look-ahead ended the extension: nb = na again.
    assert_eq!(l.final_b.len(), l.final_order);
}

#[test]
fn without_mod_the_extended_b_stays_and_absorbs_the_masters_sample() {
    // fig6.10-A (order 2, MOD off) behind the delayed exchange, the
    // prior's check off: nb = na diverges at 0.24 s.
    let sets = [
        ("sim.exchange", "delayed"),
        ("estimator.delay_check", "false"),
    ];
    assert!(
        simulate(&configured("fig6.10-A", &sets))
            .unwrap()
            .summary
            .diverged
    );
    let mut c = configured("fig6.10-A", &sets);
    set(&mut c, "estimator.b_extra", "1").unwrap();
    let out = simulate(&c).unwrap();
    assert!(!out.summary.diverged);
    let l = &out.summary.loops[0];
    assert!(l.rms_error_last_2s < 1e-6, "{:e}", l.rms_error_last_2s);
    assert_eq!((l.final_order, l.final_b.len()), (2, 3));
}

#[test]
fn an_extended_b_beyond_its_range_or_mods_window_is_refused_by_name() {
    let mut c = find("fig6.2-B").unwrap().config;
    let err = set(&mut c, "estimator.b_extra", "5")
        .unwrap_err()
        .to_string();
    assert!(err.contains("estimator.b_extra"), "{err}");
    // MOD's look-ahead fits 2·n_max + b_extra parameters to 4·n_max rows.
    let c = configured(
        "fig6.2-B",
        &[
            ("mod.n_min", "1"),
            ("mod.n_max", "2"),
            ("estimator.b_extra", "4"),
        ],
    );
    let err = simulate(&c).unwrap_err().to_string();
    assert!(err.contains("estimator.b_extra"), "{err}");
}

#[test]
fn a_check_mod_interrupts_leaves_an_open_dead_time_to_an_extended_b() {
    // fig6.4-B behind the master under noise: MOD's 4 → 2 in the third
    // sample, executed once the samples determine order 2, ends the check
    // before its test, with d = 1 predicting better so far. Seeds 4 and 5
    // diverge at order 2 without the extension.
    for seed in ["4", "5"] {
        let noisy = behind_the_master_under_noise(seed);
        let run = survives("fig6.4-B", &noisy, seed);
        let l = &run.summary.loops[0];
        assert!(
            l.rms_error_last_2s < 0.05,
            "seed {seed}: RMS error over the last 2 s {:e}",
            l.rms_error_last_2s
        );
        let steps: Vec<_> = l.b_extra_changes.iter().map(|c| (c.from, c.to)).collect();
        assert_eq!(
            steps,
            [(0, 1), (1, 0)],
            "seed {seed}: {:?}",
            l.b_extra_changes
        );
        let (taken, ended) = (&l.b_extra_changes[0], &l.b_extra_changes[1]);
        let first_change = l.order_changes[0].t;
        assert!(
            taken.t >= first_change && taken.t <= first_change + 0.1,
            "seed {seed}: taken at {} s, MOD's change at {first_change} s",
            taken.t
        );
        assert!(taken.reason.contains("dead-time check"), "{}", taken.reason);
        assert!(ended.reason.contains("look-ahead"), "{}", ended.reason);
        assert!(ended.t > 0.5, "seed {seed}: ended at {} s", ended.t);
        assert_eq!(l.final_b.len(), l.final_order);
        let off = diverges_with("fig6.4-B", &noisy, ("mod.open_delay_extension", "false"));
        assert!(off.loops[0].b_extra_changes.is_empty());
    }
}

#[test]
fn a_check_whose_data_favour_the_dead_time_in_use_takes_no_extension() {
    // fig6.12-A noise-free: MOD's 10 → 6 at 0.03 s ends the check with the
    // prior's own dead time predicting best.
    let config = configured("fig6.12-A", &[]);
    let run = simulate(&config).unwrap();
    let l = &run.summary.loops[0];
    assert_eq!((l.order_changes[0].from, l.order_changes[0].to), (10, 6));
    // The check on the order-10 prior runs 2 samples per parameter: the
    // change ends it, not its own end.
    let check_ends = (WINDOW_PER_PARAMETER * 20) as f64;
    assert!(
        l.order_changes[0].t < check_ends * config.plant.h(),
        "{} s",
        l.order_changes[0].t
    );
    assert!(l.b_extra_changes.is_empty(), "{:?}", l.b_extra_changes);
}

#[test]
fn the_extension_ends_at_the_first_look_ahead_whatever_mods_windows() {
    // fig6.4-B noise-free takes the extension at MOD's 4 → 2 (0.04 s). A
    // refit window of 48 with a delay search up to 5 samples leaves the
    // look-ahead no row to spare: the recent data keep one for the
    // extension's coefficient, or the look-ahead never comes.
    let sets = [("mod.refit_window", "48"), ("mod.delay_max", "5")];
    let run = simulate(&configured("fig6.4-B", &sets)).unwrap();
    let l = &run.summary.loops[0];
    let steps: Vec<_> = l.b_extra_changes.iter().map(|c| (c.from, c.to)).collect();
    assert_eq!(steps, [(0, 1), (1, 0)], "{:?}", l.b_extra_changes);
    assert_eq!(l.final_b.len(), l.final_order);
    assert!(l.rms_error_last_2s < 0.05, "{:e}", l.rms_error_last_2s);
}

#[test]
fn the_extension_ends_at_the_look_ahead_time_when_the_look_ahead_is_off() {
    // fig6.4-B takes the extension at MOD's 4 → 2 (0.04 s). With the
    // look-ahead's ratio at 0 no look-ahead runs, and the extension ends at
    // the epoch's look-ahead time all the same.
    let run = simulate(&configured("fig6.4-B", &[("mod.lookahead_ratio", "0")])).unwrap();
    let l = &run.summary.loops[0];
    let steps: Vec<_> = l.b_extra_changes.iter().map(|c| (c.from, c.to)).collect();
    assert_eq!(steps, [(0, 1), (1, 0)], "{:?}", l.b_extra_changes);
    assert_eq!(l.final_b.len(), l.final_order);
}

#[test]
fn without_a_refit_window_no_extension_is_taken() {
    // No window, no look-ahead time to end it: the order change ends the
    // check alone.
    let run = simulate(&configured("fig6.4-B", &[("mod.refit_window", "0")])).unwrap();
    let l = &run.summary.loops[0];
    assert!(l.b_extra_changes.is_empty(), "{:?}", l.b_extra_changes);
    assert_eq!(l.final_b.len(), l.final_order);
}

#[test]
fn a_retune_that_ends_the_refit_window_ends_the_extension() {
    // fig6.4-B's loop stepped by hand, noise-free, until the extension
    // starts; a window of 0 leaves no look-ahead time to end it at.
    use gpcmod::plant::Plant;
    let s = find("fig6.4-B").unwrap().config;
    let gpcmod::sim::config::PlantSpec::FlexibleLink { link, h, .. } = &s.plant else {
        panic!("fig6.4-B is a link scenario");
    };
    let l = &s.loops[0];
    let mut cfg = l.controller.clone();
    cfg.estimator.theta0 =
        initial_theta(&s.plant, 0, cfg.estimator.order, l.init, l.input_scale).unwrap();
    let mut controller = gpcmod::order::controller::ModGpc::new(cfg, l.mod_config).unwrap();
    let mut plant = gpcmod::plant::flexible_link::FlexibleLink::new(link, *h).unwrap();
    let w = vec![1.0; l.controller.max_n2()];
    let mut started = false;
    for k in 0..100 {
        let mut y = [0.0; 2];
        plant.outputs(&mut y);
        let step = controller.step(k as f64 * h, y[0], 1.0, &w).unwrap();
        plant.step(&[step.control.u]).unwrap();
        if step.b_extra_change.is_some_and(|c| c.to == 1) {
            started = true;
            break;
        }
    }
    assert!(started, "no extension in the first 100 samples");
    assert_eq!(controller.controller().config().estimator.b_extra, 1);
    let m = gpcmod::order::machine::ModConfig {
        refit_window: 0,
        ..*controller.mod_order().unwrap().config()
    };
    let cfg = controller.controller().config().clone();
    controller.retune(cfg, Some(m)).unwrap();
    assert_eq!(controller.controller().config().estimator.b_extra, 0);
    assert_eq!(
        controller.controller().estimator().b().len(),
        controller.controller().order()
    );
}
