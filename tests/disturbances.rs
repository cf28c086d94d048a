//! The simulator's measurement noise (white, AR(1), relative to the
//! setpoint) and load disturbance, and the tracking statistics taken on the
//! plant's true output.

use approx::assert_relative_eq;
use gpcmod::params::set;
use gpcmod::sim::scenario::find;
use gpcmod::sim::{simulate, Outcome};

fn run(name: &str, sets: &[(&str, &str)]) -> Outcome {
    let mut c = find(name).unwrap().config;
    for (k, v) in sets {
        set(&mut c, k, v).unwrap();
    }
    simulate(&c).unwrap()
}

/// Sample standard deviation and lag-1 autocorrelation.
fn spread_and_lag1(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
    let cov = v
        .windows(2)
        .map(|w| (w[0] - mean) * (w[1] - mean))
        .sum::<f64>()
        / (n - 1.0);
    (var.sqrt(), cov / var)
}

#[test]
fn noise_has_the_stated_spread_and_colour_and_scales_with_the_setpoint() {
    // The arm's setpoint is 0.5 rad: relative σ = 2e-3 is 1e-3 rad.
    for (pole, want_lag1) in [("0", 0.0), ("0.9", 0.9)] {
        let o = run(
            "fig6.18-B",
            &[
                ("noise.std", "2e-3"),
                ("noise.relative", "true"),
                ("noise.pole", pole),
                ("sim.duration", "20"),
            ],
        );
        let noise: Vec<f64> = o.records.iter().map(|r| r[0].y - r[0].y_plant).collect();
        let (std, lag1) = spread_and_lag1(&noise);
        assert_relative_eq!(std, 1e-3, max_relative = 0.1);
        assert!((lag1 - want_lag1).abs() < 0.05, "pole {pole}: lag-1 {lag1}");
    }
}

#[test]
fn white_noise_draws_are_unchanged_by_the_colour_and_scale_options() {
    // σ given absolutely and as white noise: the draws of the plain
    // `noise.std` configuration, bit for bit.
    let plain = run("fig6.12-A", &[("noise.std", "1e-3"), ("noise.seed", "3")]);
    let spelled = run(
        "fig6.12-A",
        &[
            ("noise.std", "1e-3"),
            ("noise.seed", "3"),
            ("noise.pole", "0"),
            ("noise.relative", "true"), // the link's setpoint amplitude is 1
        ],
    );
    assert_eq!(plain.records, spelled.records);
}

#[test]
fn tracking_statistics_are_taken_on_the_true_output() {
    let o = run("fig6.10-B", &[("noise.std", "3e-3")]);
    assert!(!o.summary.diverged);
    let tail = &o.records[o.records.len() - 200..];
    let rms = |f: &dyn Fn(&gpcmod::sim::LoopRecord) -> f64| {
        (tail.iter().map(|r| f(&r[0]).powi(2)).sum::<f64>() / tail.len() as f64).sqrt()
    };
    let true_rms = rms(&|r| r.w - r.y_plant);
    let measured_rms = rms(&|r| r.w - r.y);
    assert_relative_eq!(
        o.summary.loops[0].rms_error_last_2s,
        true_rms,
        max_relative = 1e-9
    );
    // The measurement carries the noise on top (σ = 3e-3).
    assert!(
        measured_rms > true_rms && measured_rms > 2.4e-3,
        "{measured_rms} vs {true_rms}"
    );
}

#[test]
fn a_load_step_moves_the_output_from_its_instant_on() {
    let calm = run("fig6.12-A", &[]);
    let loaded = run(
        "fig6.12-A",
        &[("disturbance.step", "0.1"), ("disturbance.at", "0.5")],
    );
    let duration = find("fig6.12-A").unwrap().config.duration;
    let k = calm
        .records
        .iter()
        .position(|r| r[0].t + 1e-9 >= 0.5 * duration)
        .unwrap();
    assert_eq!(calm.records[..k], loaded.records[..k]);
    // At the step the true output jumps by 10 % of the setpoint amplitude (1).
    assert_relative_eq!(
        loaded.records[k][0].y_plant - calm.records[k][0].y_plant,
        0.1,
        max_relative = 1e-9
    );
    assert_eq!(loaded.records[k][0].y, loaded.records[k][0].y_plant);
}

#[test]
fn bad_noise_and_disturbance_settings_are_refused_by_name() {
    let mut c = find("fig6.12-A").unwrap().config;
    for (key, value) in [
        ("noise.pole", "1"),
        ("noise.pole", "-0.1"),
        ("noise.std", "-1"),
        ("disturbance.at", "1.5"),
        ("disturbance.step", "nan"),
    ] {
        let e = set(&mut c, key, value).unwrap_err().to_string();
        assert!(e.contains(key), "{key}: {e}");
    } // The statistics' and the observer's parameters: refused as set, or
      // when the run starts (the open bounds the registry's ranges cannot say).
    for (key, value) in [
        ("gpc.t_pole", "1"),
        ("gpc.t_pole", "-0.2"),
        ("gpc.t_degree", "5"),
        ("mod.false_alarm", "0"),
        ("mod.false_alarm", "0.5"),
        ("mod.false_alarm", "nan"),
        ("estimator.delay_check_level", "0.5"),
        ("estimator.delay_check_level", "-0.01"),
        ("estimator.delay_check_level", "nan"),
        ("mod.noise_std", "-1e-3"),
        ("mod.noise_std", "inf"),
    ] {
        let mut c = find("fig6.12-A").unwrap().config;
        let e = match set(&mut c, key, value) {
            Err(e) => e.to_string(),
            Ok(()) => simulate(&c).unwrap_err().to_string(),
        };
        assert!(e.contains(key), "{key}={value}: {e}");
    }
}

/// The summary's `final_noise_level` is the σ MOD stood on: its on-line
/// estimate of the sensor's noise (σ̂ from order n_max's residual, which
/// keeps part of the equation error's colour: within a factor of 2 here),
/// and 0 where MOD estimates none (the thesis's thresholds).
#[test]
fn the_summary_reports_the_noise_level_mod_stood_on() {
    let noisy = [("noise.std", "1e-3"), ("sim.duration", "3")];
    let l = &run("fig6.4-B", &noisy).summary.loops[0];
    assert!(
        (0.5e-3..2e-3).contains(&l.final_noise_level),
        "{}",
        l.final_noise_level
    );
    let thesis = [noisy[0], noisy[1], ("mod.preset", "thesis")];
    assert_eq!(
        run("fig6.4-B", &thesis).summary.loops[0].final_noise_level,
        0.0
    );
    let told = [noisy[0], noisy[1], ("mod.noise_std", "1.5e-3")];
    assert_eq!(
        run("fig6.4-B", &told).summary.loops[0].final_noise_level,
        1.5e-3
    );
}
