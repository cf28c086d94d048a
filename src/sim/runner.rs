//! The loop runner: one pass over the samples of a closed-loop run.
//!
//! Per sample t = k·h: the plant's outputs y(t) (+ noise) go to each
//! controller, which returns u(t); u(t) is held over [t, t + h) (ZOH). With
//! [`Exchange::Delayed`] the plant instead receives the input computed one
//! sample earlier — the semantics of a co-simulation master that steps every
//! FMU and only then exchanges values.

use crate::error::{Error, Result};
use crate::order::controller::ModGpc;
use crate::plant::sensor::SensorNoise;
use crate::sim::config::{initial_theta, ClosedLoopConfig, Exchange};
use crate::sim::record::{LoopRecord, Outcome, RecordSink, Recorder};
use crate::sim::selector::InLoopSelector;

/// Why a run ended before its last sample.
struct Stop {
    at: f64,
    reason: String,
}

/// Runs the closed loop; the outcome holds every record.
pub fn simulate(cfg: &ClosedLoopConfig) -> Result<Outcome> {
    run(cfg, None)
}

/// Runs the closed loop, handing every sample's records to `sink` as they
/// are made instead of keeping them: memory stays flat however long the run
/// (the summary's statistics are kept as the run goes). The outcome's
/// `records` is empty; an error of the sink stops the run and is returned.
pub fn simulate_into<'s>(cfg: &ClosedLoopConfig, sink: &'s mut RecordSink<'s>) -> Result<Outcome> {
    run(cfg, Some(sink))
}

fn run<'s>(cfg: &ClosedLoopConfig, sink: Option<&'s mut RecordSink<'s>>) -> Result<Outcome> {
    cfg.validate()?;
    let mut plant = cfg.plant.build()?;
    let h = cfg.plant.h();
    let mut selectors = (0..cfg.loops.len())
        .map(|i| InLoopSelector::new(cfg, i))
        .collect::<Result<Vec<_>>>()?;
    let mut ctrls = controllers(cfg)?;
    let mut y = vec![0.0; plant.output_names().len()];
    let n_in = plant.input_names().len();
    let mut u = vec![0.0; n_in];
    let mut u_next = vec![0.0; n_in];
    let steps = (cfg.duration / h).round() as usize;
    let mut noise = cfg
        .noise
        .map(|n| SensorNoise::new(n.seed, n.pole, &cfg.noise_std_per_loop()))
        .transpose()?;
    let load = cfg.load_per_loop();
    let load_from = cfg.load_from();
    let mut w_future: Vec<Vec<f64>> = cfg
        .loops
        .iter()
        .map(|l| vec![0.0; l.controller.max_n2()])
        .collect();
    let peak: Vec<f64> = cfg
        .loops
        .iter()
        .map(|l| l.setpoint.peak().max(1e-12))
        .collect();
    let mut next_switch = vec![0usize; cfg.loops.len()];
    let mut recorder = Recorder::new(cfg, steps, sink);
    let mut stop = None;
    'run: for k in 0..steps {
        let t = k as f64 * h;
        plant.outputs(&mut y);
        let mut row = Vec::with_capacity(cfg.loops.len());
        for (i, (l, c)) in cfg.loops.iter().zip(ctrls.iter_mut()).enumerate() {
            while let Some(sw) = l.order_switches.get(next_switch[i]) {
                if t + 1e-9 * h < sw.at {
                    break;
                }
                c.controller_mut().set_order(sw.order)?;
                next_switch[i] += 1;
            }
            let w = l.setpoint.at(t);
            for (j, wf) in w_future[i].iter_mut().enumerate() {
                *wf = if l.preview {
                    l.setpoint.at(t + (j + 1) as f64 * h)
                } else {
                    w
                };
            }
            let y_plant = y[i]
                + if t + 1e-9 * h >= load_from {
                    load[i]
                } else {
                    0.0
                };
            let ym = y_plant + noise.as_mut().map_or(0.0, |n| n.sample(i));
            if !ym.is_finite() || ym.abs() > cfg.divergence_factor * peak[i] {
                stop = Some(Stop {
                    at: t,
                    reason: format!(
                        "loop {}: |y| = {:e} beyond {} × setpoint peak {}",
                        i + 1,
                        ym.abs(),
                        crate::error::compact(cfg.divergence_factor.to_string()),
                        crate::error::compact(peak[i].to_string())
                    ),
                });
                break 'run;
            }
            let sample = match c.step(t, ym, w, &w_future[i]) {
                Ok(s) => s,
                Err(e @ Error::Numerical { .. }) => {
                    stop = Some(Stop {
                        at: t,
                        reason: format!("loop {}: {e}", i + 1),
                    });
                    break 'run;
                }
                Err(e) => return Err(e),
            };
            let step = sample.control;
            if let Some(change) = sample.change {
                recorder.order_change(i, *change);
            }
            if let Some(change) = sample.delay_change {
                recorder.delay_change(i, *change);
            }
            if let Some(change) = sample.b_extra_change {
                recorder.b_extra_change(i, *change);
            }
            u_next[i] = step.u * l.input_scale;
            if let Some(selector) = selectors[i].as_mut() {
                let t0 = std::time::Instant::now();
                if let Some(change) = selector.update(k, t, ym, step.u, c)? {
                    recorder.order_change(i, change);
                }
                recorder.selector_time(i, t0.elapsed());
            }
            row.push(LoopRecord {
                t,
                w,
                y: ym,
                y_plant,
                control: step,
            });
        }
        recorder.push(row)?;
        if cfg.exchange == Exchange::Immediate {
            u.copy_from_slice(&u_next);
        }
        if let Err(e) = plant.step(&u) {
            if matches!(e, Error::Numerical { .. }) {
                stop = Some(Stop {
                    at: t + h,
                    reason: format!("plant: {e}"),
                });
                break;
            }
            return Err(e);
        }
        if cfg.exchange == Exchange::Delayed {
            u.copy_from_slice(&u_next);
        }
    }
    let (diverged_at, stop_reason) = stop.map_or((None, None), |s| (Some(s.at), Some(s.reason)));
    Ok(recorder.finish(cfg, &ctrls, diverged_at, stop_reason))
}

/// Each loop's controller, its θ₀ from the loop's [`EstimatorInit`]
/// unless the configuration gives one.
///
/// [`EstimatorInit`]: crate::sim::EstimatorInit
fn controllers(cfg: &ClosedLoopConfig) -> Result<Vec<ModGpc>> {
    cfg.loops
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let mut c = l.controller.clone();
            if c.estimator.theta0.is_none() {
                // θ₀ is in the controller's input units: y = b·(input_scale·u_ctrl).
                c.estimator.theta0 =
                    initial_theta(&cfg.plant, i, c.estimator.order, l.init, l.input_scale)?;
            }
            ModGpc::new(c, l.mod_config)
        })
        .collect()
}
