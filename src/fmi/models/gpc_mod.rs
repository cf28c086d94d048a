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
use crate::adaptive::{AdaptiveGpcConfig, N2Schedule, N2Switch};
use crate::closed_loop::LoopSpec;
use crate::error::{Error, Result};
use crate::fmi::variables::{DefaultExperiment, ModelSpec, Values, VarType, Variability, Variable};
use crate::gpc::GpcConfig;
use crate::mod_gpc::ModGpc;
use crate::mod_order::{ModConfig, Modelling, MAX_REFIT_WINDOW};
use crate::rls::RlsConfig;
use crate::snapshot::{Restore, Save, SnapshotReader, SnapshotWriter};
use std::sync::OnceLock;

/// Largest initial order whose θ₀ can be given (`theta0[1..=2·MAX_ORDER0]`).
pub const MAX_ORDER0: usize = 16;
/// Largest order MOD may reach in the FMU.
pub const MAX_ORDER: usize = 32;

/// MOD parameters: (FMU name, description, (min, max) with max = ∞ for
/// none, getter/setter on ModConfig).
type ModField = (
    &'static str,
    &'static str,
    (f64, f64),
    fn(&mut ModConfig) -> &mut f64,
);
/// The range of a MOD parameter that only has to be non-negative.
const NON_NEGATIVE: (f64, f64) = (0.0, f64::INFINITY);
const MOD_REAL: &[ModField] = &[
    (
        "tCmin",
        "T_Cmin: earliest change time to zero slope [s]",
        NON_NEGATIVE,
        |m| &mut m.t_c_min,
    ),
    (
        "tCmax",
        "T_Cmax: latest change time to zero slope [s]",
        NON_NEGATIVE,
        |m| &mut m.t_c_max,
    ),
    ("tU", "T_U: end of the under-modelling window [s]", NON_NEGATIVE, |m| {
        &mut m.t_u
    }),
    ("J_Rm", "J_Rm: max J for correct modelling, t <= T_C", NON_NEGATIVE, |m| {
        &mut m.j_rm
    }),
    (
        "dJ_Rm",
        "dJ_Rm: max dJ/dt for correct modelling, t <= T_C",
        NON_NEGATIVE,
        |m| &mut m.jdot_rm,
    ),
    ("J_Zm", "J_Zm: max J for correct modelling, t >= T_C", NON_NEGATIVE, |m| {
        &mut m.j_zm
    }),
    (
        "dJ_Zm",
        "dJ_Zm: max dJ/dt (zero slope) for correct modelling, t >= T_C",
        NON_NEGATIVE,
        |m| &mut m.jdot_zm,
    ),
    ("J_Znl", "J_Znl: nonlinearity allowance on J_Zm", NON_NEGATIVE, |m| {
        &mut m.j_znl
    }),
    ("dJ_Znl", "dJ_Znl: nonlinearity allowance on dJ_Zm", NON_NEGATIVE, |m| {
        &mut m.jdot_znl
    }),
    ("J_RU", "J_RU: min J for under-modelling, t <= T_U", NON_NEGATIVE, |m| {
        &mut m.j_ru
    }),
    (
        "dJ_RU",
        "dJ_RU: min dJ/dt for under-modelling, t <= T_U",
        NON_NEGATIVE,
        |m| &mut m.jdot_ru,
    ),
    ("J_RO", "J_RO: min J for over-modelling, t <= T_C", NON_NEGATIVE, |m| {
        &mut m.j_ro
    }),
    (
        "dJ_RO",
        "dJ_RO: min dJ/dt for over-modelling, t <= T_C",
        NON_NEGATIVE,
        |m| &mut m.jdot_ro,
    ),
    ("J_ZO", "J_ZO: min J for over-modelling, t >= T_C", NON_NEGATIVE, |m| {
        &mut m.j_zo
    }),
    (
        "dJ_ZO",
        "dJ_ZO: min dJ/dt for over-modelling, t >= T_C",
        NON_NEGATIVE,
        |m| &mut m.jdot_zo,
    ),
    (
        "cancellationTolerance",
        "pole-zero distance below which the converged model counts as over-parametrised (0: no check)",
        NON_NEGATIVE,
        |m| &mut m.cancellation_tolerance,
    ),
    (
        "noiseStd",
        "standard deviation of the measurement noise on y; MOD's thresholds stand on the noise floor sigma^2 (1 + sum a_i^2) it leaves (0: noise-free)",
        NON_NEGATIVE,
        |m| &mut m.noise_std,
    ),
    (
        "referenceAmplitude",
        "setpoint amplitude the J and dJ thresholds are calibrated for: they are scaled by (max|w| / referenceAmplitude)^2 (0: the thesis's absolute thresholds)",
        NON_NEGATIVE,
        |m| &mut m.reference_amplitude,
    ),
    (
        "lookaheadRatio",
        "Least-squares look-ahead: once per epoch, order orderMax fitting the last refitWindow samples below this fraction of the current order's loss is under-modelling; the order goes to the first that fits them, at most DUM up, and stays at least there (0: off)",
        (0.0, 1.0),
        |m| &mut m.lookahead_ratio,
    ),
    (
        "overSaturationLimit",
        "Largest fraction of an epoch with u at uMin/uMax for which an over-modelling indication is believed; above it the change is an increase (1: off)",
        (0.0, 1.0),
        |m| &mut m.over_saturation_limit,
    ),
];
/// MOD counts: (FMU name, description, (min, max), getter/setter on ModConfig).
type ModCount = (
    &'static str,
    &'static str,
    (f64, f64),
    fn(&mut ModConfig) -> &mut usize,
);
/// Upper bound of the MOD counts that have no tighter one.
const COUNT_MAX: f64 = 1e6;
const MOD_INT: &[ModCount] = &[
    (
        "kWait",
        "K_wait: samples an indication must persist",
        (1.0, COUNT_MAX),
        |m| &mut m.k_wait,
    ),
    (
        "NUDT",
        "NUDT: samples to wait after an increase",
        (0.0, COUNT_MAX),
        |m| &mut m.nudt,
    ),
    ("NODT", "NODT: samples to wait after a decrease", (0.0, COUNT_MAX), |m| {
        &mut m.nodt
    }),
    (
        "DUM",
        "DUM: order added at an under-modelling change",
        (1.0, COUNT_MAX),
        |m| &mut m.dum,
    ),
    (
        "DOM",
        "DOM: order removed at an over-modelling change",
        (1.0, COUNT_MAX),
        |m| &mut m.dom,
    ),
    (
        "refitWindow",
        "samples of recent data the new model is re-estimated over at an order change (0: keep the shared coefficients)",
        (0.0, MAX_REFIT_WINDOW as f64),
        |m| &mut m.refit_window,
    ),
];

/// The table; start values are the library's defaults
/// ([`AdaptiveGpcConfig::default`], [`ModConfig::default`]).
pub fn spec() -> &'static ModelSpec {
    static SPEC: OnceLock<ModelSpec> = OnceLock::new();
    SPEC.get_or_init(|| {
        use Variability::*;
        let c = AdaptiveGpcConfig::default();
        let mut m = ModConfig::default();
        let e = &c.estimator;
        let disc = |name: &str, ty: VarType, desc: &str| Variable::output(name, ty, Discrete).describe(desc);
        let mut v = vec![
            Variable::real_input("w", 0.0).describe("Setpoint w(t), sampled at each sample instant"),
            Variable::real_input("y", 0.0).describe("Measured plant output y(t), sampled at each sample instant"),
            disc("u", VarType::Real, "Control input u(t), held until the next sample"),
            disc("order", VarType::Integer, "Model order of the estimator that computed u"),
            disc("yhat", VarType::Real, "A-priori one-step prediction of y"),
            disc("J", VarType::Real, "Estimator cost J = sum (y - yhat)^2 since the last order change (eq. 5.1)"),
            disc("dJ", VarType::Real, "Its slope dJ/dt (eq. 5.29)"),
            disc("modeling", VarType::Integer, "MOD's indication: 0 correct/undecided, 1 under-modelling, 2 over-modelling"),
            disc("orderChanges", VarType::Integer, "Number of order changes MOD executed"),
            Variable::real_parameter("h", Fixed, c.h).range(1e-6, 10.0).unit("s").describe("Sample period"),
            Variable::integer_parameter("N1", Tunable, c.gpc.n1 as i32).range(1.0, 10000.0).describe("Minimum output horizon"),
            Variable::integer_parameter("N2", Tunable, c.gpc.n2 as i32).range(1.0, 10000.0).describe("Maximum output horizon (initial N2 of a schedule)"),
            Variable::integer_parameter("Nu", Tunable, c.gpc.nu as i32).range(1.0, 10000.0).describe("Control horizon"),
            Variable::real_parameter("lambda", Tunable, c.gpc.lambda).min(0.0).describe("Control weighting"),
            Variable::integer_parameter("N2_final", Tunable, c.gpc.n2 as i32).range(1.0, 10000.0).describe("N2 once the switch rule fires (on-line change of N2, thesis 4.3.3)"),
            Variable::integer_parameter("N2_switch", Tunable, 1).range(1.0, 3.0).describe("When N2 switches to N2_final: 1 none, 2 afterTime (N2_switchValue seconds after each setpoint change), 3 trackingError (|w - y| < N2_switchValue x the last setpoint step)"),
            Variable::real_parameter("N2_switchValue", Tunable, 1.0).min(0.0).describe("Seconds (afterTime) or fraction of the step in (0, 1) (trackingError)"),
            Variable::real_parameter("uMin", Tunable, c.u_min).infinite_ok().describe("Lower input limit (-INF: none)"),
            Variable::real_parameter("uMax", Tunable, c.u_max).infinite_ok().describe("Upper input limit (INF: none)"),
            Variable::real_parameter("duMax", Tunable, c.du_max).infinite_ok().describe("Rate limit |du| per sample (INF: none)"),
            Variable::integer_parameter("order0", Fixed, e.order as i32).range(1.0, MAX_ORDER0 as f64).describe("Initial model order N0 (na = nb)"),
            Variable::integer_parameter("orderMin", Fixed, m.n_min as i32).range(1.0, MAX_ORDER as f64).describe("Smallest order MOD may choose"),
            Variable::integer_parameter("orderMax", Fixed, m.n_max as i32).range(1.0, MAX_ORDER as f64).describe("Largest order MOD may choose"),
            Variable::boolean_parameter("modEnabled", Fixed, m.enabled).describe("Whether MOD changes the order on line"),
            Variable::boolean_parameter("underAfterTC", Tunable, m.under_after_t_c).describe("Whether J >= J_RU with dJ > max(dJ_Zm, dJ_Znl) at t >= T_C indicates under-modelling"),
            Variable::boolean_parameter("runawayGuard", Tunable, m.runaway_guard).describe("Whether kWait samples with u held at the same limit while |w - y| grows indicate under-modelling"),
            Variable::real_parameter("forgetting", Tunable, e.forgetting).range(1e-6, 1.0).describe("RLS forgetting factor"),
            Variable::real_parameter("P0", Fixed, e.p0).min(0.0).describe("Initial covariance P0 = P0 I, also for coefficients added by an order change"),
            Variable::real_parameter("alpha", Fixed, e.alpha).min(0.0).describe("RLS gain alpha (eq. 5.8), in (0, deltaT]"),
            Variable::real_parameter("gamma", Fixed, e.gamma).min(0.0).describe("RLS normalisation gamma (eq. 5.8)"),
            Variable::real_parameter("deltaT", Fixed, e.delta_t).min(0.0).describe("RLS deltaT (eqs 5.8/5.9)"),
            Variable::real_parameter("maxTrace", Fixed, e.max_trace).min(0.0).describe("Upper bound on tr P (windup guard)"),
        ];
        for (name, desc, (min, max), field) in MOD_REAL {
            let var = Variable::real_parameter(name, Tunable, *field(&mut m)).describe(*desc);
            v.push(if max.is_finite() { var.range(*min, *max) } else { var.min(*min) });
        }
        for (name, desc, (min, max), field) in MOD_INT {
            v.push(Variable::integer_parameter(name, Tunable, *field(&mut m) as i32).range(*min, *max).describe(*desc));
        }
        for i in 1..=2 * MAX_ORDER0 {
            let what = if i <= MAX_ORDER0 { format!("a{i} if order0 = {MAX_ORDER0}") } else { format!("b{} if order0 = {MAX_ORDER0}", i - MAX_ORDER0) };
            v.push(Variable::real_parameter(&format!("theta0[{i}]"), Fixed, 0.0).describe(format!(
                "Initial estimate: theta0[1..order0] = a1..a_order0, theta0[order0+1..2 order0] = b1..b_order0 ({what})"
            )));
        }
        ModelSpec::new(
            "GpcMod",
            "Adaptive Generalized Predictive Control (RLS-estimated CARIMA model) with on-line Model Order Determination (MOD): the model order follows the estimator's cost function J and its slope while the loop runs.",
            v,
            vec![],
            DefaultExperiment { start: 0.0, stop: 10.0, step: c.h },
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
    let g = |n: &str| values.by_name(s, n);
    let gi = |n: &str| g(n) as usize;
    let order = gi("order0");
    let mut theta0 = vec![0.0; 2 * order];
    for (i, t) in theta0.iter_mut().enumerate() {
        *t = g(&format!("theta0[{}]", i + 1));
    }
    let n2_schedule = match g("N2_switch") as i32 {
        2 => Some(N2Schedule {
            n2_final: gi("N2_final"),
            switch: N2Switch::AfterTime {
                seconds: g("N2_switchValue"),
            },
        }),
        3 => Some(N2Schedule {
            n2_final: gi("N2_final"),
            switch: N2Switch::TrackingError {
                fraction: g("N2_switchValue"),
            },
        }),
        _ => None,
    };
    let cfg = AdaptiveGpcConfig {
        h: g("h"),
        estimator: RlsConfig {
            order,
            alpha: g("alpha"),
            gamma: g("gamma"),
            delta_t: g("deltaT"),
            forgetting: g("forgetting"),
            p0: g("P0"),
            max_trace: g("maxTrace"),
            theta0: theta0.iter().any(|t| *t != 0.0).then_some(theta0),
        },
        gpc: GpcConfig {
            n1: gi("N1"),
            n2: gi("N2"),
            nu: gi("Nu"),
            lambda: g("lambda"),
        },
        n2_schedule,
        u_min: g("uMin"),
        u_max: g("uMax"),
        du_max: g("duMax"),
    };
    cfg.validate()?;
    let mut m = ModConfig {
        enabled: g("modEnabled") != 0.0,
        under_after_t_c: g("underAfterTC") != 0.0,
        runaway_guard: g("runawayGuard") != 0.0,
        n_min: gi("orderMin"),
        n_max: gi("orderMax"),
        ..ModConfig::default()
    };
    for (name, _, _, field) in MOD_REAL {
        *field(&mut m) = g(name);
    }
    for (name, _, _, field) in MOD_INT {
        *field(&mut m) = gi(name);
    }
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
    let mut m = l.mod_config.unwrap_or(ModConfig {
        enabled: false,
        n_min: 1,
        n_max: MAX_ORDER,
        ..ModConfig::default()
    });
    let mut p: Vec<(String, f64)> = vec![
        ("h".into(), c.h),
        ("N1".into(), c.gpc.n1 as f64),
        ("N2".into(), c.gpc.n2 as f64),
        ("Nu".into(), c.gpc.nu as f64),
        ("lambda".into(), c.gpc.lambda),
        ("uMin".into(), c.u_min),
        ("uMax".into(), c.u_max),
        ("duMax".into(), c.du_max),
        ("order0".into(), c.estimator.order as f64),
        ("orderMin".into(), m.n_min as f64),
        ("orderMax".into(), m.n_max as f64),
        ("modEnabled".into(), m.enabled as i32 as f64),
        ("underAfterTC".into(), m.under_after_t_c as i32 as f64),
        ("runawayGuard".into(), m.runaway_guard as i32 as f64),
        ("forgetting".into(), c.estimator.forgetting),
        ("P0".into(), c.estimator.p0),
        ("alpha".into(), c.estimator.alpha),
        ("gamma".into(), c.estimator.gamma),
        ("deltaT".into(), c.estimator.delta_t),
        ("maxTrace".into(), c.estimator.max_trace),
    ];
    if let Some(s) = c.n2_schedule {
        p.push(("N2_final".into(), s.n2_final as f64));
        match s.switch {
            N2Switch::AfterTime { seconds } => {
                p.push(("N2_switch".into(), 2.0));
                p.push(("N2_switchValue".into(), seconds));
            }
            N2Switch::TrackingError { fraction } => {
                p.push(("N2_switch".into(), 3.0));
                p.push(("N2_switchValue".into(), fraction));
            }
        }
    }
    for (name, _, _, field) in MOD_REAL {
        p.push((name.to_string(), *field(&mut m)));
    }
    for (name, _, _, field) in MOD_INT {
        p.push((name.to_string(), *field(&mut m) as f64));
    }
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
}

/// Builds the controller at rest (u = 0).
pub fn build(values: &mut Values, start_time: f64) -> Result<Box<dyn Runtime>> {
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
    Ok(Box::new(rt))
}

impl Runtime for GpcModRuntime {
    fn retune(&mut self, values: &Values) -> Result<()> {
        let (cfg, m) = config(values)?;
        self.controller.retune(cfg, Some(m))?;
        self.w_future
            .resize(self.controller.controller().config().max_n2(), 0.0);
        Ok(())
    }

    fn do_step(
        &mut self,
        values: &mut Values,
        t: f64,
        dt: f64,
        events: &mut Vec<String>,
    ) -> Result<()> {
        let end = t + dt - 1e-9 * self.h;
        loop {
            let tk = self.start_time + self.next_sample as f64 * self.h;
            if tk >= end {
                break;
            }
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
            let c = s.control;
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
