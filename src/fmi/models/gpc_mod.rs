//! `GpcMod.fmu`: the adaptive GPC controller with MOD (thesis 5.4, 6.1),
//! sampling at its own period `h`.
//!
//! **Sampling.** Sample k happens at t_k = startTime + k·h. `fmi2DoStep(t, H)`
//! executes every sample with t_k in [t, t + H), each with the inputs `w`, `y`
//! as set before the call (they are held over the communication step); the
//! outputs after the call are those of the last sample executed. With H = h
//! this is one sample per step. With H < h some steps execute no sample and
//! the outputs hold; with H > h several samples see the same held `y`, which
//! degrades the loop (the controller then runs open loop within the step).
//! The setpoint is not previewed: w(t + j) = w(t).

use super::Runtime;
use crate::control::adaptive::AdaptiveGpcConfig;
use crate::error::{Error, Result};
use crate::fmi::variables::{
    apply_params, params_of, DefaultExperiment, ModelSpec, Values, VarType, Variability, Variable,
};
use crate::order::controller::ModGpc;
use crate::order::machine::{ModConfig, Modelling};
use crate::params::controller::{Tuning, CONTROLLER, MAX_SIGNAL};
use crate::sim::LoopSpec;
use crate::snapshot::{Restore, Save, SnapshotReader, SnapshotWriter};
use std::sync::OnceLock;

pub use crate::params::controller::{FMU_MAX_ORDER as MAX_ORDER, FMU_MAX_ORDER0 as MAX_ORDER0};

/// The largest |θ₀| coefficient the FMU takes (a model's coefficients are
/// far smaller; Σb̂ and the first predictions stay finite).
pub const MAX_THETA0: f64 = 1e12;

/// The registry's FMU parameter after which `theta0[…]` is declared.
const LAST_BEFORE_THETA0: &str = "refitWindow";

/// The registry's FMU parameter after which the output `phase` is declared.
const LAST_BEFORE_PHASE: &str = "delayMax";

/// The registry's FMU parameter after which the outputs `delayInUse` and
/// `noiseLevel` are declared.
const LAST_BEFORE_DIAGNOSTICS: &str = "openDelayExtension";

/// The table; start values are the library's defaults
/// ([`AdaptiveGpcConfig::default`], [`ModConfig::default`]).
pub fn spec() -> &'static ModelSpec {
    static SPEC: OnceLock<ModelSpec> = OnceLock::new();
    SPEC.get_or_init(|| {
        use Variability::*;
        let defaults = Tuning::default();
        let disc = |name: &str, ty: VarType, desc: &str| Variable::output(name, ty, Discrete).describe(desc);
        let mut v = vec![
            Variable::real_input("w", 0.0).range(-MAX_SIGNAL, MAX_SIGNAL).describe("Setpoint w(t), sampled at each sample instant"),
            Variable::real_input("y", 0.0).range(-MAX_SIGNAL, MAX_SIGNAL).describe("Measured plant output y(t), sampled at each sample instant"),
            disc("u", VarType::Real, "Control input u(t), held until the next sample"),
            disc("order", VarType::Integer, "Model order of the estimator that computed u"),
            disc("yhat", VarType::Real, "A-priori one-step prediction of y"),
            disc("J", VarType::Real, "Estimator cost J = sum (y - yhat)^2 since the last order change (eq. 5.1)"),
            disc("dJ", VarType::Real, "Its slope dJ/dt (eq. 5.29)"),
            disc("modeling", VarType::Integer, "MOD's indication: 0 correct/undecided, 1 under-modelling, 2 over-modelling"),
            disc("orderChanges", VarType::Integer, "Number of order changes MOD executed"),
        ];
        // theta0 follows the parameters the first version of the FMU had,
        // and phase those of the next; parameters declared later come
        // after each, so that no value reference moves.
        let params: Vec<_> = CONTROLLER.iter().filter(|p| p.fmu.is_some()).collect();
        let before_theta0 = params.iter().position(|p| p.fmu.is_some_and(|f| f.name == LAST_BEFORE_THETA0)).map_or(params.len(), |i| i + 1);
        v.extend(params[..before_theta0].iter().map(|p| Variable::from_param(p, &defaults)));
        for i in 1..=2 * MAX_ORDER0 {
            let what = if i <= MAX_ORDER0 { format!("a{i} if order0 = {MAX_ORDER0}") } else { format!("b{} if order0 = {MAX_ORDER0}", i - MAX_ORDER0) };
            v.push(Variable::real_parameter(&format!("theta0[{i}]"), Fixed, 0.0).range(-MAX_THETA0, MAX_THETA0).describe(format!(
                "Initial estimate: theta0[1..order0] = a1..a_order0, theta0[order0+1..2 order0] = b1..b_order0 ({what})"
            )));
        }
        let before_phase = params.iter().position(|p| p.fmu.is_some_and(|f| f.name == LAST_BEFORE_PHASE)).map_or(params.len(), |i| i + 1).max(before_theta0);
        v.extend(params[before_theta0..before_phase].iter().map(|p| Variable::from_param(p, &defaults)));
        v.push(disc("phase", VarType::Integer, "Start-up phase: 0 probing (input held plus a PRBS, the estimate not yet informative), 1 control (GPC acts)"));
        let before_diagnostics = params.iter().position(|p| p.fmu.is_some_and(|f| f.name == LAST_BEFORE_DIAGNOSTICS)).map_or(params.len(), |i| i + 1).max(before_phase);
        v.extend(params[before_phase..before_diagnostics].iter().map(|p| Variable::from_param(p, &defaults)));
        v.push(disc("delayInUse", VarType::Integer, "Dead time in use [samples]: delay, or what the prior's dead-time check or the on-line estimate (delayMax) found"));
        v.push(disc("noiseLevel", VarType::Real, "Measurement-noise standard deviation MOD's decisions stand on: noiseStd if set, else its on-line estimate (0 before the first)"));
        v.extend(params[before_diagnostics..].iter().map(|p| Variable::from_param(p, &defaults)));
        ModelSpec::new(
            "GpcMod",
            "Adaptive Generalized Predictive Control (RLS-estimated CARIMA model) with on-line Model Order Determination (MOD): the model order follows the estimator's cost function J and its slope while the loop runs.",
            v,
            vec![],
            DefaultExperiment { start: 0.0, stop: 10.0, step: defaults.controller.h },
            "Sample period <code>h</code>; use communication step h. Connect <code>u</code> to the plant's input and the plant's \
             output to <code>y</code>; give the setpoint on <code>w</code>. A master that steps every FMU and then exchanges values \
             (Jacobi, e.g. libcosim) delays u by one communication step against one that steps the controller first and passes u on \
             (Gauss-Seidel). A step H that is not a multiple of h executes the samples t_k = startTime + k h in [t, t + H) with the \
             inputs held. Tunable parameters may be changed between steps.",
        )
    })
}

/// The controller and MOD configuration the parameter values describe.
pub fn config(values: &Values) -> Result<(AdaptiveGpcConfig, ModConfig)> {
    let s = spec();
    let mut t = Tuning::default();
    apply_params(CONTROLLER, s, values, &mut t);
    let Tuning {
        controller: mut cfg,
        mod_config: m,
    } = t;
    let order = cfg.estimator.order;
    let theta0: Vec<f64> = (1..=2 * order)
        .map(|i| values.by_name(s, &format!("theta0[{i}]")))
        .collect();
    cfg.estimator.theta0 = theta0.iter().any(|t| *t != 0.0).then_some(theta0);
    cfg.validate()?;
    m.validate()?;
    if order < m.n_min || order > m.n_max {
        return Err(Error::invalid(
            "order0",
            order,
            format!(
                "must lie in [orderMin, orderMax] = [{}, {}]",
                m.n_min, m.n_max
            ),
        ));
    }
    Ok((cfg, m))
}

/// The FMU parameters that make the controller run `l` exactly as the
/// closed-loop simulator does (its θ₀ from `theta0`), or why they cannot.
pub fn parameters_for(
    l: &LoopSpec,
    theta0: Option<&[f64]>,
) -> std::result::Result<Vec<(String, f64)>, String> {
    if l.preview {
        return Err("the FMU does not preview the setpoint (gpc.preview = true)".into());
    }
    if !l.order_switches.is_empty() || l.selector.is_some() {
        return Err("scheduled order switches and criterion selectors are not in the FMU".into());
    }
    let c = &l.controller;
    let m = l.mod_config.unwrap_or(ModConfig {
        enabled: false,
        n_min: 1,
        n_max: MAX_ORDER,
        ..ModConfig::default()
    });
    let tuning = Tuning {
        controller: c.clone(),
        mod_config: m,
    };
    let mut p: Vec<(String, f64)> = params_of(CONTROLLER, &tuning)
        .into_iter()
        .map(|(n, v)| (n.to_string(), v))
        .collect();
    let theta = theta0.or(c.estimator.theta0.as_deref());
    if let Some(t) = theta {
        if c.estimator.order > MAX_ORDER0 {
            return Err(format!(
                "θ₀ of order {} exceeds the FMU's {MAX_ORDER0}",
                c.estimator.order
            ));
        }
        for (i, v) in t.iter().enumerate() {
            p.push((format!("theta0[{}]", i + 1), *v));
        }
    }
    // Check the round trip: the FMU must build exactly this controller.
    let s = spec();
    let mut v = s.start_values();
    for (n, x) in &p {
        let vr = s.find(n).ok_or_else(|| format!("no FMU variable {n}"))?;
        s.variables[vr as usize]
            .check(*x, &s.enums)
            .map_err(|e| e.to_string())?;
        v.set(vr, *x);
    }
    let (cfg, mc) = config(&v).map_err(|e| e.to_string())?;
    let mut want = c.clone();
    want.estimator.theta0 = theta
        .map(|t| t.to_vec())
        .filter(|t| t.iter().any(|x| *x != 0.0));
    if cfg != want {
        return Err("the controller uses settings the FMU does not expose".into());
    }
    if l.mod_config.is_some_and(|lm| lm.enabled) && mc != m {
        return Err("MOD uses settings the FMU does not expose".into());
    }
    Ok(p)
}

#[derive(Debug, Clone)]
struct GpcModRuntime {
    controller: ModGpc,
    h: f64,
    start_time: f64,
    next_sample: u64,
    changes: u64,
    w_future: Vec<f64>,
    vr: Vrs,
}

#[derive(Debug, Clone, Copy)]
struct Vrs {
    w: u32,
    y: u32,
    u: u32,
    order: u32,
    yhat: u32,
    j: u32,
    dj: u32,
    modeling: u32,
    changes: u32,
    phase: u32,
    delay: u32,
    noise_level: u32,
}

/// `e` with the controller's `--set` keys it names (the parameter, and
/// any the reason mentions) replaced by their FMU variables: an FMU's user
/// sets `bExtra` and `orderMax`, not `estimator.b_extra` and `mod.n_max`.
fn in_fmu_names(e: Error) -> Error {
    let Error::InvalidParameter {
        name,
        value,
        mut reason,
    } = e
    else {
        return e;
    };
    let mut keys: Vec<(&str, &str)> = CONTROLLER
        .iter()
        .filter_map(|p| Some((p.key?, p.fmu?.name)))
        .collect();
    // The longest first: `estimator.delay` is a prefix of `estimator.delay_check`.
    keys.sort_by_key(|(k, _)| std::cmp::Reverse(k.len()));
    let name = keys
        .iter()
        .find(|(key, _)| *key == name)
        .map_or(name, |(_, fmu)| fmu.to_string());
    for (key, fmu) in keys {
        reason = reason.replace(key, fmu);
    }
    Error::InvalidParameter {
        name,
        value,
        reason,
    }
}

/// Builds the controller at rest (u = 0).
pub fn build(values: &mut Values, start_time: f64) -> Result<Box<dyn Runtime>> {
    build_runtime(values, start_time).map_err(in_fmu_names)
}

fn build_runtime(values: &mut Values, start_time: f64) -> Result<Box<dyn Runtime>> {
    let (cfg, m) = config(values)?;
    let s = spec();
    let vr = Vrs {
        w: s.vr("w"),
        y: s.vr("y"),
        u: s.vr("u"),
        order: s.vr("order"),
        yhat: s.vr("yhat"),
        j: s.vr("J"),
        dj: s.vr("dJ"),
        modeling: s.vr("modeling"),
        changes: s.vr("orderChanges"),
        phase: s.vr("phase"),
        delay: s.vr("delayInUse"),
        noise_level: s.vr("noiseLevel"),
    };
    let rt = GpcModRuntime {
        w_future: vec![0.0; cfg.max_n2()],
        h: cfg.h,
        controller: ModGpc::new(cfg, Some(m))?,
        start_time,
        next_sample: 0,
        changes: 0,
        vr,
    };
    values.set(vr.u, 0.0);
    values.set(vr.order, rt.controller.controller().order() as f64);
    for o in [vr.yhat, vr.j, vr.dj, vr.modeling, vr.changes] {
        values.set(o, 0.0);
    }
    values.set(
        vr.phase,
        rt.controller.controller().probing().phase().code() as f64,
    );
    rt.set_diagnostics(values);
    Ok(Box::new(rt))
}

impl GpcModRuntime {
    /// The outputs that show what the controller found: the dead time in
    /// use and MOD's noise level.
    fn set_diagnostics(&self, values: &mut Values) {
        values.set(self.vr.delay, self.controller.controller().delay() as f64);
        values.set(self.vr.noise_level, self.controller.noise_level());
    }

    /// The samples a step from `t` by `dt` runs, or why it cannot be taken.
    fn samples_due(&self, t: f64, dt: f64) -> Result<u64> {
        // Sample k lies at t_k = startTime + k·h, and the step [t, t + dt)
        // holds the samples below index k_end. They are counted in index
        // space, with a slack of the times' own rounding: at large t one
        // ulp of t is a sizeable part of h, and a comparison of times
        // would run two samples in one step and none in the next.
        let span = (t + dt - self.start_time) / self.h;
        let slack =
            1e-6 + 8.0 * f64::EPSILON * (t.abs() + dt.abs() + self.start_time.abs()) / self.h;
        if !(slack < 0.25 && span.is_finite()) {
            return Err(Error::invalid(
                "h",
                self.h,
                format!("is below the time resolution at t = {t}: the samples would not advance"),
            ));
        }
        let k_end = if (span - span.round()).abs() <= slack {
            span.round()
        } else {
            span.ceil()
        };
        let due = (k_end - self.next_sample as f64).max(0.0);
        let cfg = self.controller.controller().config();
        let (n2, nu) = (cfg.max_n2(), cfg.gpc.nu);
        // The estimator's update at the largest order MOD may reach, in GPC
        // rows: (2·n + b_extra)²/16, and a fixed 16 for the rest of a sample.
        let order = self
            .controller
            .mod_order()
            .map_or(0, |m| m.config().n_max)
            .max(cfg.estimator.order);
        let parameters = (2 * order + cfg.estimator.b_extra) as f64;
        let per_sample = n2 as f64 * (nu as f64 + 1.0) + 16.0 + parameters * parameters / 16.0;
        let max = crate::fmi::instance::MAX_CONTROLLER_WORK_PER_STEP;
        if !(due * per_sample <= max) {
            return Err(Error::invalid(
                "communicationStepSize",
                dt,
                format!(
                    "{due:e} samples of h = {} in one step, {per_sample} GPC row operations each (N2 = {n2}, Nu = {nu}, {parameters} estimated parameters); at most {max:e} per step: use a shorter step",
                    self.h,
                ),
            ));
        }
        Ok(due as u64)
    }
}

impl Runtime for GpcModRuntime {
    fn retune(&mut self, values: &Values) -> Result<()> {
        let (cfg, m) = config(values).map_err(in_fmu_names)?;
        self.controller.retune(cfg, Some(m)).map_err(in_fmu_names)?;
        self.w_future
            .resize(self.controller.controller().config().max_n2(), 0.0);
        Ok(())
    }

    fn check_step(&self, _values: &Values, t: f64, dt: f64) -> Result<()> {
        self.samples_due(t, dt).map(|_| ())
    }

    fn do_step(
        &mut self,
        values: &mut Values,
        t: f64,
        dt: f64,
        events: &mut Vec<String>,
    ) -> Result<()> {
        let due = self.samples_due(t, dt)?;
        for _ in 0..due {
            let tk = self.start_time + self.next_sample as f64 * self.h;
            let (w, y) = (values.get(self.vr.w), values.get(self.vr.y));
            self.w_future.iter_mut().for_each(|x| *x = w);
            let s = self.controller.step(tk, y, w, &self.w_future)?;
            self.next_sample += 1;
            if let Some(c) = &s.change {
                self.changes += 1;
                events.push(format!(
                    "t = {:.6} s: order {} → {} ({})",
                    c.t, c.from, c.to, c.reason
                ));
            }
            if let Some(c) = &s.delay_change {
                events.push(format!(
                    "t = {:.6} s: dead time {} → {} samples ({})",
                    c.t, c.from, c.to, c.reason
                ));
            }
            if let Some(c) = &s.b_extra_change {
                events.push(format!(
                    "t = {:.6} s: B's extra coefficients {} → {} ({})",
                    c.t, c.from, c.to, c.reason
                ));
            }
            let c = s.control;
            if let Some((name, v)) = [("u", c.u), ("yhat", c.yhat), ("J", c.j), ("dJ", c.j_dot)]
                .into_iter()
                .find(|(_, v)| !v.is_finite())
            {
                return Err(Error::Numerical {
                    context: "GpcMod step",
                    reason: format!("{name} became {v} at t = {tk}"),
                });
            }
            values.set(self.vr.u, c.u);
            values.set(self.vr.order, c.order as f64);
            values.set(self.vr.yhat, c.yhat);
            values.set(self.vr.j, c.j);
            values.set(self.vr.dj, c.j_dot);
            values.set(
                self.vr.modeling,
                match s.modelling {
                    Modelling::Under => 1.0,
                    Modelling::Over => 2.0,
                    _ => 0.0,
                },
            );
            values.set(self.vr.changes, self.changes as f64);
            values.set(self.vr.phase, c.phase.code() as f64);
            self.set_diagnostics(values);
        }
        Ok(())
    }

    fn save(&self, w: &mut SnapshotWriter) {
        self.controller.save(w);
        w.usize(self.next_sample as usize);
        w.usize(self.changes as usize);
    }

    fn restore(&mut self, r: &mut SnapshotReader<'_>) -> Result<()> {
        self.controller.restore(r)?;
        self.next_sample = r.usize()? as u64;
        self.changes = r.usize()? as u64;
        self.w_future
            .resize(self.controller.controller().config().max_n2(), 0.0);
        Ok(())
    }

    fn clone_box(&self) -> Box<dyn Runtime> {
        Box::new(self.clone())
    }
}
