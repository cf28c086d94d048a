//! What only a simulated run has — setpoints, the estimator's start, the
//! MOD presets ([`LOOP`]); duration, divergence bound, exchange order and
//! noise ([`RUN`]) — and [`set`], the command line's `--set KEY=VALUE`
//! over every table of the registry.

use super::controller::{Tuning, CONTROLLER};
use super::plant::{ArmSettings, SampledLink, FLEXIBLE_LINK, HYDRAULIC_ARM};
use super::{find, keys, Kind, Param, Range};
use crate::error::{Error, Result};
use crate::order::machine::ModConfig;
use crate::sim::{ClosedLoopConfig, EstimatorInit, Exchange, LoopSpec, Noise, PlantSpec, Setpoint};

/// A setpoint's parts: square?, amplitude, period, offset, start (a step
/// has period 10 s, a square wave starts at 0 s).
fn setpoint_parts(s: &Setpoint) -> (bool, f64, f64, f64, f64) {
    match *s {
        Setpoint::Square {
            amplitude,
            period,
            offset,
        } => (true, amplitude, period, offset, 0.0),
        Setpoint::Step {
            amplitude,
            start,
            offset,
        } => (false, amplitude, 10.0, offset, start),
    }
}

/// Rebuilds a loop's setpoint with one part changed by `change`.
fn set_setpoint(l: &mut LoopSpec, change: impl FnOnce(&mut (bool, f64, f64, f64, f64))) {
    let mut p = setpoint_parts(&l.setpoint);
    change(&mut p);
    let (square, amplitude, period, offset, start) = p;
    l.setpoint = if square {
        Setpoint::Square {
            amplitude,
            period,
            offset,
        }
    } else {
        Setpoint::Step {
            amplitude,
            start,
            offset,
        }
    };
}

/// The MOD preset a loop gets when a `mod.*` key first reaches it: the
/// hydraulic one at the arm's 5 ms period, else the flexible link's; off
/// until `mod.enabled` says otherwise.
fn default_mod(l: &LoopSpec) -> ModConfig {
    ModConfig {
        enabled: false,
        ..ModConfig::preset_for_period(l.controller.h)
    }
}

type Target = LoopSpec;

/// The MOD presets, in the order `mod.preset` numbers them.
const PRESETS: &[&str] = &["flexible-link", "hydraulic", "thesis"];

/// A loop's parameters that are not the controller's.
pub static LOOP: &[Param<LoopSpec>] = &[
    Param::<Target>::new(
        Kind::Choice(&["zero", "plant-family"]),
        |l| if l.init == EstimatorInit::PlantFamily { 2.0 } else { 1.0 },
        |l, v| l.init = if v == 2.0 { EstimatorInit::PlantFamily } else { EstimatorInit::Zero },
    )
    .key("estimator.init")
    .doc("Where the estimator's initial θ₀ comes from: zeros, or the plant family's sampled model at the estimator's order (as the thesis starts its estimators)"),
    flag!(preview).key("gpc.preview")
        .doc("Whether GPC sees the future setpoints w(t + j) (true) or holds w(t)"),
    real!(input_scale).key("gpc.input_scale").range(Range::POSITIVE)
        .doc("Plant input = controller output × input_scale (0.01 when the controller works in the thesis's cm of spool)"),
    Param::<Target>::new(
        Kind::Choice(&["square", "step"]),
        |l| if setpoint_parts(&l.setpoint).0 { 1.0 } else { 2.0 },
        |l, v| set_setpoint(l, |p| p.0 = v == 1.0),
    )
    .key("setpoint.kind")
    .doc("Square wave (offset ± amplitude, starting high) or step (offset until start, then offset + amplitude)"),
    Param::<Target>::new(Kind::Real, |l| setpoint_parts(&l.setpoint).1, |l, v| set_setpoint(l, |p| p.1 = v))
        .key("setpoint.amplitude")
        .doc("Half peak-to-peak of the square wave; height of the step"),
    Param::<Target>::new(Kind::Real, |l| setpoint_parts(&l.setpoint).2, |l, v| set_setpoint(l, |p| p.2 = v))
        .key("setpoint.period").unit("s").range(Range::POSITIVE)
        .doc("Period of the square wave (a step has none)"),
    Param::<Target>::new(Kind::Real, |l| setpoint_parts(&l.setpoint).3, |l, v| set_setpoint(l, |p| p.3 = v))
        .key("setpoint.offset")
        .doc("Mean level of the square wave; level before the step"),
    Param::<Target>::new(Kind::Real, |l| setpoint_parts(&l.setpoint).4, |l, v| set_setpoint(l, |p| p.4 = v))
        .key("setpoint.start").unit("s")
        .doc("Time of the step (a square wave starts at 0)"),
    Param::<Target>::new(Kind::Preset(PRESETS), |_| f64::NAN, |l, v| {
        let current = l.mod_config.unwrap_or_else(|| default_mod(l));
        l.mod_config = Some(if v == 3.0 {
            // The thesis's decisions on the loop's own tuning: the
            // statistics off, every threshold as it is.
            ModConfig { noise_estimate: false, ..current }
        } else {
            let preset = if v == 2.0 { ModConfig::hydraulic() } else { ModConfig::flexible_link() };
            ModConfig { enabled: current.enabled, ..preset }
        });
    })
    .key("mod.preset")
    .doc("Replaces every MOD parameter but mod.enabled by the preset's (thesis 6.1.1 flexible-link, 6.1.2 hydraulic); thesis keeps the loop's own MOD tuning and turns the statistics off (mod.noise_estimate=false): the chapter-6 decisions as printed"),
];

/// A run's parameters.
pub static RUN: &[Param<ClosedLoopConfig>] = &[
    Param::new(Kind::Real, |c: &ClosedLoopConfig| c.duration, |c, v| c.duration = v).key("sim.duration").unit("s").range(Range::POSITIVE)
        .doc("Simulated time: at least one sample period h, and at most 10^7 samples (sim::config::MAX_SAMPLES)"),
    Param::new(Kind::Real, |c: &ClosedLoopConfig| c.divergence_factor, |c, v| c.divergence_factor = v)
        .key("sim.divergence_factor").range(Range::POSITIVE)
        .doc("The run has diverged when |y| exceeds this many times the setpoint peak"),
    Param::new(
        Kind::Choice(&["immediate", "delayed"]),
        |c: &ClosedLoopConfig| if c.exchange == Exchange::Delayed { 2.0 } else { 1.0 },
        |c, v| c.exchange = if v == 2.0 { Exchange::Delayed } else { Exchange::Immediate },
    )
    .key("sim.exchange")
    .doc("immediate: u(t) acts over [t, t + h); delayed: over [t + h, t + 2h), as a master that steps every FMU and then exchanges values"),
    Param::new(Kind::Real, |c: &ClosedLoopConfig| c.noise.map_or(0.0, |n| n.std), |c, v| noise(c).std = v)
        .key("noise.std").range(Range::NON_NEGATIVE)
        .doc("Standard deviation σ of the measurement noise on every controlled output (output units; a fraction of each loop's setpoint amplitude with noise.relative)"),
    Param::new(Kind::Real, |c: &ClosedLoopConfig| c.noise.map_or(0.0, |n| n.pole), |c, v| noise(c).pole = v)
        .key("noise.pole").range(Range::new(0.0, crate::plant::sensor::MAX_POLE))
        .doc("AR(1) pole p of coloured noise n(t) = p·n(t−1) + e(t), scaled so that n keeps σ; 0: white"),
    Param::new(Kind::Flag, |c: &ClosedLoopConfig| c.noise.map_or(0.0, |n| n.relative as u8 as f64), |c, v| noise(c).relative = v != 0.0)
        .key("noise.relative")
        .doc("σ is a fraction of each loop's setpoint amplitude"),
    Param::new(Kind::Count, |c: &ClosedLoopConfig| c.noise.map_or(1, |n| n.seed) as f64, |c, v| noise(c).seed = v as u64)
        .key("noise.seed")
        .doc("Seed of the noise generator (ChaCha8)"),
    Param::new(Kind::Real, |c: &ClosedLoopConfig| c.disturbance.map_or(0.0, |d| d.step), |c, v| disturbance(c).step = v)
        .key("disturbance.step").range(Range::ANY)
        .doc("Load disturbance: a step added to every plant output, as a fraction of each loop's setpoint amplitude (0: none)"),
    Param::new(Kind::Real, |c: &ClosedLoopConfig| c.disturbance.map_or(0.5, |d| d.at), |c, v| disturbance(c).at = v)
        .key("disturbance.at").range(Range::FRACTION)
        .doc("When the load disturbance steps in, as a fraction of the run's duration"),
];

/// The run's load disturbance, added (no step, at mid-run) when a
/// `disturbance.*` key first reaches it.
fn disturbance(c: &mut ClosedLoopConfig) -> &mut crate::sim::config::Disturbance {
    c.disturbance
        .get_or_insert(crate::sim::config::Disturbance { step: 0.0, at: 0.5 })
}

/// The run's noise, added (σ = 0, seed 1) when a `noise.*` key first reaches it.
fn noise(c: &mut ClosedLoopConfig) -> &mut Noise {
    c.noise.get_or_insert(Noise::white(0.0, 1))
}

/// Parses `value` for `p` (named `key` in errors) and writes it to `target`.
fn apply<T>(p: &Param<T>, target: &mut T, key: &str, value: &str) -> Result<()> {
    let v = p.parse(key, value)?;
    (p.set)(target, v);
    Ok(())
}

/// Sets one parameter by key. `estimator.*`, `gpc.*`, `mod.*` and
/// `setpoint.*` apply to every loop; `estimator2.*`, `gpc1.*`, `mod2.*` …
/// to one loop (1-based). Values are in the crate's units (SI; the
/// hydraulic controller's u in cm, see `gpc.input_scale`) and are checked
/// against the parameter's range here; rules between parameters are
/// checked when the run starts, naming the parameter.
pub fn set(cfg: &mut ClosedLoopConfig, key: &str, value: &str) -> Result<()> {
    let (group, field) = key
        .split_once('.')
        .ok_or_else(|| Error::invalid(key, value, "expected group.field, e.g. gpc.lambda"))?;
    let digits = group.trim_start_matches(|c: char| c.is_ascii_alphabetic());
    let base = &group[..group.len() - digits.len()];
    let canonical = format!("{base}.{field}");
    let unknown = || {
        Error::invalid(
            key,
            value,
            format!("unknown parameter; known: {}", keys().join(", ")),
        )
    };
    let loops: Vec<usize> = if digits.is_empty() {
        (0..cfg.loops.len()).collect()
    } else {
        let i: usize = digits.parse().map_err(|_| {
            Error::invalid(
                key,
                value,
                "the loop number in the key is not a whole number",
            )
        })?;
        if i == 0 || i > cfg.loops.len() {
            return Err(Error::invalid(
                key,
                value,
                format!("loop number must be 1..={}", cfg.loops.len()),
            ));
        }
        vec![i - 1]
    };
    match base {
        "plant" => {
            set_plant(&mut cfg.plant, &canonical, key, value)?;
            if canonical == "plant.h" {
                // A closed loop's controllers sample at the plant's period.
                let h = cfg.plant.h();
                cfg.loops.iter_mut().for_each(|l| l.controller.h = h);
            }
            Ok(())
        }
        "sim" | "noise" | "disturbance" => {
            apply(find(RUN, &canonical).ok_or_else(unknown)?, cfg, key, value)
        }
        "estimator" | "gpc" | "setpoint" | "mod" | "probe" => {
            if let Some(p) = find(LOOP, &canonical) {
                for i in loops {
                    apply(p, &mut cfg.loops[i], key, value)?;
                }
                return Ok(());
            }
            let p = find(CONTROLLER, &canonical).ok_or_else(unknown)?;
            for i in loops {
                let l = &mut cfg.loops[i];
                let mut t = Tuning {
                    controller: l.controller.clone(),
                    mod_config: l.mod_config.unwrap_or_else(|| default_mod(l)),
                };
                apply(p, &mut t, key, value)?;
                l.controller = t.controller;
                // A loop without MOD gets it only from a `mod.*` key.
                if base == "mod" {
                    l.mod_config = Some(t.mod_config);
                }
            }
            Ok(())
        }
        _ => Err(unknown()),
    }
}

/// `plant.*` on the scenario's plant.
fn set_plant(plant: &mut PlantSpec, canonical: &str, key: &str, value: &str) -> Result<()> {
    match plant {
        PlantSpec::FlexibleLink { link, h, .. } => {
            let mut t = SampledLink {
                link: link.clone(),
                h: *h,
                ..SampledLink::default()
            };
            set_plant_key(
                FLEXIBLE_LINK,
                "flexible-link",
                &mut t,
                canonical,
                key,
                value,
            )?;
            (*link, *h) = (t.link, t.h);
        }
        PlantSpec::HydraulicArm { arm } => {
            let mut t = ArmSettings {
                arm: arm.clone(),
                ..ArmSettings::default()
            };
            set_plant_key(
                HYDRAULIC_ARM,
                "hydraulic-arm",
                &mut t,
                canonical,
                key,
                value,
            )?;
            *arm = t.arm;
        }
        PlantSpec::ArxTwin { .. } => {
            set_plant_key::<()>(&[], "arx-twin", &mut (), canonical, key, value)?;
        }
    }
    Ok(())
}

/// Sets `canonical` of a plant of kind `kind` whose parameters are `table`,
/// or says which keys that plant has.
fn set_plant_key<T>(
    table: &[Param<T>],
    kind: &str,
    target: &mut T,
    canonical: &str,
    key: &str,
    value: &str,
) -> Result<()> {
    let p = find(table, canonical).ok_or_else(|| {
        let keys: Vec<&str> = table.iter().filter_map(|p| p.key).collect();
        Error::invalid(
            key,
            value,
            format!(
                "not a parameter of this scenario's {kind} plant; it has: {}",
                keys.join(", ")
            ),
        )
    })?;
    apply(p, target, key, value)
}
