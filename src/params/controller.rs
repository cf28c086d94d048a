//! The controller's parameters: the adaptive GPC (estimator, GPC law,
//! limits, N2 schedule) and MOD. Table order is `GpcMod.fmu`'s value
//! reference order (after its inputs and outputs).

use super::{Kind, Param, Range};
use crate::control::adaptive::{AdaptiveGpcConfig, N2Schedule, N2Switch};
use crate::order::machine::{ModConfig, MAX_REFIT_WINDOW};

/// Everything one loop's controller is configured by: the adaptive GPC
/// and MOD. `Default`: [`AdaptiveGpcConfig::default`] and
/// [`ModConfig::default`] (the `flexible-link` preset).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Tuning {
    /// Estimator, GPC law, limits, N2 schedule.
    pub controller: AdaptiveGpcConfig,
    /// MOD.
    pub mod_config: ModConfig,
}

type Target = Tuning;

/// Largest initial order whose θ₀ `GpcMod.fmu` takes (`theta0[1..=2·MAX_ORDER0]`).
pub const FMU_MAX_ORDER0: usize = 16;
/// Largest order MOD may reach in `GpcMod.fmu`.
pub const FMU_MAX_ORDER: usize = 32;
/// Upper bound of MOD's sample counts that have no tighter one.
const COUNT_MAX: f64 = 1e6;
/// The model orders the library accepts.
const ORDERS: Range = Range::new(1.0, crate::estimate::rls::MAX_ORDER as f64);
/// GPC's output horizons.
const HORIZON: Range = Range::new(1.0, crate::control::gpc::MAX_HORIZON as f64);
/// GPC's control horizon.
const CONTROL_HORIZON: Range = Range::new(1.0, crate::control::gpc::MAX_CONTROL_HORIZON as f64);
/// The largest measurement, setpoint or noise level the controller takes:
/// J = Σ e² stays far from overflow for 10⁹ samples.
pub const MAX_SIGNAL: f64 = 1e15;

/// The N2 switch rule's number: 1 none, 2 after a time, 3 on the tracking error.
fn n2_switch(c: &AdaptiveGpcConfig) -> f64 {
    match c.n2_schedule.map(|s| s.switch) {
        None => 1.0,
        Some(N2Switch::AfterTime { .. }) => 2.0,
        Some(N2Switch::TrackingError { .. }) => 3.0,
    }
}

/// The switch rule's value (seconds or fraction); 1 without a schedule.
fn n2_switch_value(c: &AdaptiveGpcConfig) -> f64 {
    match c.n2_schedule.map(|s| s.switch) {
        None => 1.0,
        Some(N2Switch::AfterTime { seconds }) => seconds,
        Some(N2Switch::TrackingError { fraction }) => fraction,
    }
}

/// Sets the final N2, starting a schedule (0.5 s after each setpoint
/// change) if there is none; 0 removes the schedule.
fn set_n2_final(c: &mut AdaptiveGpcConfig, v: f64) {
    let n2_final = v as usize;
    let switch = c
        .n2_schedule
        .map_or(N2Switch::AfterTime { seconds: 0.5 }, |s| s.switch);
    c.n2_schedule = (n2_final != 0).then_some(N2Schedule { n2_final, switch });
}

/// Sets the switch rule by number, keeping N2_final and the rule's value.
fn set_n2_switch(c: &mut AdaptiveGpcConfig, v: f64) {
    let value = n2_switch_value(c);
    let n2_final = c.n2_schedule.map_or(c.gpc.n2, |s| s.n2_final);
    let switch = match v as i32 {
        2 => N2Switch::AfterTime { seconds: value },
        3 => N2Switch::TrackingError { fraction: value },
        _ => {
            c.n2_schedule = None;
            return;
        }
    };
    c.n2_schedule = Some(N2Schedule { n2_final, switch });
}

/// Sets the switch rule's value (no effect without a schedule).
fn set_n2_switch_value(c: &mut AdaptiveGpcConfig, v: f64) {
    if let Some(s) = &mut c.n2_schedule {
        match &mut s.switch {
            N2Switch::AfterTime { seconds } => *seconds = v,
            N2Switch::TrackingError { fraction } => *fraction = v,
        }
    }
}

/// Sets an after-time switch of `v` seconds, keeping (or starting at the
/// current N2) the final N2.
fn set_n2_switch_time(c: &mut AdaptiveGpcConfig, v: f64) {
    let n2_final = c.n2_schedule.map_or(c.gpc.n2, |s| s.n2_final);
    c.n2_schedule = Some(N2Schedule {
        n2_final,
        switch: N2Switch::AfterTime { seconds: v },
    });
}

/// Every parameter of the controller and MOD.
pub static CONTROLLER: &[Param<Tuning>] = &[
    real!(controller.h).fmu_fixed("h").unit("s").range(Range::new(1e-6, 10.0))
        .doc("Sample period"),
    count!(controller.gpc.n1).key("gpc.n1").fmu_tunable("N1").range(HORIZON)
        .doc("Minimum output horizon N1"),
    count!(controller.gpc.n2).key("gpc.n2").fmu_tunable("N2").range(HORIZON)
        .doc("Maximum output horizon N2 (initial N2 of a schedule)"),
    count!(controller.gpc.nu).key("gpc.nu").fmu_tunable("Nu").range(CONTROL_HORIZON)
        .doc("Control horizon Nu"),
    real!(controller.gpc.lambda).key("gpc.lambda").fmu_tunable("lambda").range(Range::NON_NEGATIVE)
        .doc("Control weighting lambda"),
    Param::<Target>::new(Kind::Count, |t| t.controller.n2_schedule.map_or(t.controller.gpc.n2, |s| s.n2_final) as f64, |t, v| set_n2_final(&mut t.controller, v))
        .key("gpc.n2_final").fmu_tunable("N2_final").range(Range::new(0.0, crate::control::gpc::MAX_HORIZON as f64)).fmu_range(HORIZON)
        .doc("N2 once the switch rule fires (on-line change of N2, thesis 4.3.3); on the command line 0 removes the schedule and another value starts one that switches 0.5 s after each setpoint change"),
    Param::<Target>::new(Kind::Choice(&["none", "after-time", "tracking-error"]), |t| n2_switch(&t.controller), |t, v| set_n2_switch(&mut t.controller, v))
        .key("gpc.n2_switch").fmu_tunable("N2_switch")
        .doc("When N2 switches to N2_final: 1 none, 2 afterTime (N2_switchValue seconds after each setpoint change), 3 trackingError (|w - y| < N2_switchValue x the last setpoint step)"),
    Param::<Target>::new(Kind::Real, |t| n2_switch_value(&t.controller), |t, v| set_n2_switch_value(&mut t.controller, v))
        .key("gpc.n2_switch_value").fmu_tunable("N2_switchValue").range(Range::NON_NEGATIVE)
        .doc("Seconds (afterTime) or fraction of the step in (0, 1) (trackingError)"),
    Param::<Target>::new(Kind::Real, |t| n2_switch_value(&t.controller), |t, v| set_n2_switch_time(&mut t.controller, v))
        .key("gpc.n2_switch_time").unit("s").range(Range::NON_NEGATIVE)
        .doc("Switch N2 to N2_final this many seconds after each setpoint change (starts a schedule at the current N2 if there is none)"),
    real!(controller.u_min).key("gpc.u_min").fmu_tunable("uMin").range(Range::new(-MAX_SIGNAL, MAX_SIGNAL).or_infinite())
        .doc("Lower input limit (-INF: none; finite within ±1e15)"),
    real!(controller.u_max).key("gpc.u_max").fmu_tunable("uMax").range(Range::new(-MAX_SIGNAL, MAX_SIGNAL).or_infinite())
        .doc("Upper input limit (INF: none; finite within ±1e15)"),
    real!(controller.du_max).key("gpc.du_max").fmu_tunable("duMax").range(Range::new(-MAX_SIGNAL, MAX_SIGNAL).or_infinite())
        .doc("Rate limit |du| per sample (INF: none; finite within 1e15)"),
    count!(controller.estimator.order).key("estimator.order").fmu_fixed("order0").range(ORDERS).fmu_range(Range::new(1.0, FMU_MAX_ORDER0 as f64))
        .doc("Initial model order N0 (na; nb = na + bExtra)"),
    count!(mod_config.n_min).key("mod.n_min").fmu_fixed("orderMin").range(ORDERS).fmu_range(Range::new(1.0, FMU_MAX_ORDER as f64))
        .doc("Smallest order MOD may choose"),
    count!(mod_config.n_max).key("mod.n_max").fmu_fixed("orderMax").range(ORDERS).fmu_range(Range::new(1.0, FMU_MAX_ORDER as f64))
        .doc("Largest order MOD may choose"),
    flag!(mod_config.enabled).key("mod.enabled").fmu_fixed("modEnabled")
        .doc("Whether MOD changes the order on line"),
    flag!(mod_config.under_after_t_c).key("mod.under_after_t_c").fmu_tunable("underAfterTC")
        .doc("Whether J >= J_RU with dJ > max(dJ_Zm, dJ_Znl) at t >= T_C indicates under-modelling"),
    flag!(mod_config.runaway_guard).key("mod.runaway_guard").fmu_tunable("runawayGuard")
        .doc("Whether kWait samples with u held at the same limit while |w - y| grows indicate under-modelling"),
    real!(controller.estimator.forgetting).key("estimator.forgetting").fmu_tunable("forgetting").range(Range::new(1e-6, 1.0))
        .doc("RLS forgetting factor"),
    real!(controller.estimator.p0).key("estimator.p0").fmu_fixed("P0").range(Range::POSITIVE)
        .doc("Initial covariance P0 = P0 I, also for coefficients added by an order change"),
    real!(controller.estimator.alpha).key("estimator.alpha").fmu_fixed("alpha").range(Range::POSITIVE)
        .doc("RLS gain alpha (eq. 5.8), in (0, deltaT]"),
    real!(controller.estimator.gamma).key("estimator.gamma").fmu_fixed("gamma").range(Range::POSITIVE)
        .doc("RLS normalisation gamma (eq. 5.8)"),
    real!(controller.estimator.delta_t).key("estimator.delta_t").fmu_fixed("deltaT").range(Range::POSITIVE)
        .doc("RLS deltaT (eqs 5.8/5.9)"),
    real!(controller.estimator.max_trace).key("estimator.max_trace").fmu_fixed("maxTrace").range(Range::POSITIVE)
        .doc("Upper bound on tr P (windup guard)"),
    real!(mod_config.t_c_min).key("mod.t_c_min").fmu_tunable("tCmin").unit("s").range(Range::POSITIVE)
        .doc("T_Cmin: earliest change time to zero slope [s]"),
    real!(mod_config.t_c_max).key("mod.t_c_max").fmu_tunable("tCmax").unit("s").range(Range::NON_NEGATIVE)
        .doc("T_Cmax: latest change time to zero slope [s]"),
    real!(mod_config.t_u).key("mod.t_u").fmu_tunable("tU").unit("s").range(Range::NON_NEGATIVE)
        .doc("T_U: end of the under-modelling window [s]"),
    real!(mod_config.j_rm).key("mod.j_rm").fmu_tunable("J_Rm").range(Range::NON_NEGATIVE)
        .doc("J_Rm: max J for correct modelling, t <= T_C"),
    real!(mod_config.jdot_rm).key("mod.jdot_rm").fmu_tunable("dJ_Rm").range(Range::NON_NEGATIVE)
        .doc("dJ_Rm: max dJ/dt for correct modelling, t <= T_C"),
    real!(mod_config.j_zm).key("mod.j_zm").fmu_tunable("J_Zm").range(Range::NON_NEGATIVE)
        .doc("J_Zm: max J for correct modelling, t >= T_C"),
    real!(mod_config.jdot_zm).key("mod.jdot_zm").fmu_tunable("dJ_Zm").range(Range::NON_NEGATIVE)
        .doc("dJ_Zm: max dJ/dt (zero slope) for correct modelling, t >= T_C"),
    real!(mod_config.j_znl).key("mod.j_znl").fmu_tunable("J_Znl").range(Range::NON_NEGATIVE)
        .doc("J_Znl: nonlinearity allowance on J_Zm"),
    real!(mod_config.jdot_znl).key("mod.jdot_znl").fmu_tunable("dJ_Znl").range(Range::NON_NEGATIVE)
        .doc("dJ_Znl: nonlinearity allowance on dJ_Zm"),
    real!(mod_config.j_ru).key("mod.j_ru").fmu_tunable("J_RU").range(Range::NON_NEGATIVE)
        .doc("J_RU: min J for under-modelling, t <= T_U"),
    real!(mod_config.jdot_ru).key("mod.jdot_ru").fmu_tunable("dJ_RU").range(Range::NON_NEGATIVE)
        .doc("dJ_RU: min dJ/dt for under-modelling, t <= T_U"),
    real!(mod_config.j_ro).key("mod.j_ro").fmu_tunable("J_RO").range(Range::NON_NEGATIVE)
        .doc("J_RO: min J for over-modelling, t <= T_C"),
    real!(mod_config.jdot_ro).key("mod.jdot_ro").fmu_tunable("dJ_RO").range(Range::NON_NEGATIVE)
        .doc("dJ_RO: min dJ/dt for over-modelling, t <= T_C"),
    real!(mod_config.j_zo).key("mod.j_zo").fmu_tunable("J_ZO").range(Range::NON_NEGATIVE)
        .doc("J_ZO: min J for over-modelling, t >= T_C"),
    real!(mod_config.jdot_zo).key("mod.jdot_zo").fmu_tunable("dJ_ZO").range(Range::NON_NEGATIVE)
        .doc("dJ_ZO: min dJ/dt for over-modelling, t >= T_C"),
    real!(mod_config.cancellation_tolerance).key("mod.cancellation_tolerance").fmu_tunable("cancellationTolerance").range(Range::NON_NEGATIVE)
        .doc("Pole-zero distance below which the converged model counts as over-parametrised (0: no check)"),
    real!(mod_config.noise_std).key("mod.noise_std").fmu_tunable("noiseStd").range(Range::new(0.0, MAX_SIGNAL))
        .doc("Standard deviation of the measurement noise on y; MOD's thresholds stand on the noise floor sigma^2 (1 + sum a_i^2) it leaves (0: noise-free)"),
    real!(mod_config.reference_amplitude).key("mod.reference_amplitude").fmu_tunable("referenceAmplitude").range(Range::NON_NEGATIVE)
        .doc("Setpoint amplitude the J and dJ thresholds are calibrated for: they are scaled by (max|w| / referenceAmplitude)^2 (0: the thesis's absolute thresholds)"),
    real!(mod_config.lookahead_ratio).key("mod.lookahead_ratio").fmu_tunable("lookaheadRatio").range(Range::FRACTION)
        .doc("Least-squares look-ahead: once per epoch, order orderMax fitting the last refitWindow samples below this fraction of the current order's loss is under-modelling; the order goes to the first that fits them, at most DUM up, and stays at least there (0: off)"),
    real!(mod_config.over_saturation_limit).key("mod.over_saturation_limit").fmu_tunable("overSaturationLimit").range(Range::FRACTION)
        .doc("Largest fraction of an epoch with u at uMin/uMax for which an over-modelling indication is believed; above it the change is an increase, and past T_C the epoch itself is under-modelling (saturatedEpoch) (1: both off)"),
    count!(mod_config.k_wait).key("mod.k_wait").fmu_tunable("kWait").range(Range::new(1.0, COUNT_MAX))
        .doc("K_wait: samples an indication must persist"),
    count!(mod_config.nudt).key("mod.nudt").fmu_tunable("NUDT").range(Range::new(0.0, COUNT_MAX))
        .doc("NUDT: samples to wait after an increase"),
    count!(mod_config.nodt).key("mod.nodt").fmu_tunable("NODT").range(Range::new(0.0, COUNT_MAX))
        .doc("NODT: samples to wait after a decrease"),
    count!(mod_config.dum).key("mod.dum").fmu_tunable("DUM").range(Range::new(1.0, crate::estimate::rls::MAX_ORDER as f64))
        .doc("DUM: order added at an under-modelling change"),
    count!(mod_config.dom).key("mod.dom").fmu_tunable("DOM").range(Range::new(1.0, crate::estimate::rls::MAX_ORDER as f64))
        .doc("DOM: order removed at an over-modelling change"),
    count!(mod_config.refit_window).key("mod.refit_window").fmu_tunable("refitWindow").range(Range::new(0.0, MAX_REFIT_WINDOW as f64))
        .doc("Samples of recent data the new model is re-estimated over at an order change (0: keep the shared coefficients)"),
    flag!(controller.probing.enabled)
        .key("probe.enabled")
        .fmu_fixed("probing")
        .doc("Whether a loop without a model (theta0 = 0) probes: holds u and adds a PRBS of amplitude probeAmplitude until the estimate is informative, then hands over to GPC"),
    real!(controller.probing.amplitude)
        .key("probe.amplitude")
        .fmu_tunable("probeAmplitude")
        .range(Range::new(0.0, MAX_SIGNAL))
        .doc("Amplitude of the probing PRBS in u's units (0: automatic, 5 % of (uMax - uMin)/2 with finite limits, else 1); 2 x amplitude must fit in [uMin, uMax]"),
    real!(controller.probing.informative_ratio)
        .key("probe.informative_ratio")
        .fmu_tunable("informativeRatio")
        .range(Range::new(0.0, 1.0).open().open_above())
        .doc("The estimate is informative when the a-priori prediction errors over the last 2 x (parameters) samples satisfy sum e^2 <= informativeRatio x sum (dy)^2"),
    real!(controller.probing.gain_floor)
        .key("probe.gain_floor")
        .fmu_tunable("gainFloor")
        .range(Range::new(0.0, 1.0).open_above())
        .doc("After a hand-over from probing, control hands back to probing when the estimated B(1) falls below gainFloor x its value at the hand-over, or changes sign with a model that no longer predicts the output's increments (a sign change whose model does becomes the loop's sign); 0: sign changes only"),
    count!(controller.probing.period)
        .key("probe.period")
        .fmu_tunable("probePeriod")
        .range(Range::new(1.0, COUNT_MAX))
        .doc("Samples each bit of the probing PRBS is held"),
    count!(controller.delay)
        .key("estimator.delay")
        .fmu_fixed("delay")
        .range(Range::new(0.0, crate::control::adaptive::MAX_DELAY as f64))
        .doc("Known dead time d [samples] between u and y: the estimator's regressor holds u(t-1-d), ... and GPC's model is q^-d B(q^-1)"),
    count!(mod_config.delay_max)
        .key("mod.delay_max")
        .fmu_tunable("delayMax")
        .range(Range::new(0.0, crate::control::adaptive::MAX_DELAY as f64))
        .doc("Largest dead time the on-line delay estimate may choose (once per epoch, least squares over the last refitWindow samples for every delay from delay to delayMax; 0: no search)"),
    flag!(mod_config.noise_estimate)
        .key("mod.noise_estimate")
        .fmu_tunable("noiseEstimate")
        .doc("When noiseStd is 0, estimate the measurement noise on line (the residual variance of order orderMax fitted to the last refitWindow samples, as soon as that fit leaves 16 residual degrees of freedom and then every 10 windows) and stand the J and dJ thresholds on it; false: the thesis's absolute thresholds"),
    real!(controller.gpc.t_pole)
        .key("gpc.t_pole")
        .fmu_tunable("Tpole")
        .range(Range::new(0.0, 1.0).open_above())
        .doc("Root t of GPC's observer polynomial T = (1 - t q^-1)^k (Clarke & Mohtadi 1989): the predictor works on y/T and du/T, so measurement noise and unmodelled dynamics reach du filtered by 1/T; the servo response is unchanged; 0: T = 1"),
    count!(controller.gpc.t_degree)
        .key("gpc.t_degree")
        .fmu_tunable("Tdegree")
        .range(Range::new(0.0, crate::control::gpc::MAX_T_DEGREE as f64))
        .doc("Degree k of the observer polynomial T = (1 - t q^-1)^k (0: T = 1)"),
    flag!(controller.prefilter)
        .key("estimator.prefilter")
        .fmu_tunable("Tprefilter")
        .doc("With T != 1, the estimator and MOD's window fits see y/T and u/T as well (the same A and B; the equation error of measurement noise is closer to white); false: T acts in GPC's predictor only"),
    real!(mod_config.false_alarm)
        .key("mod.false_alarm")
        .fmu_tunable("falseAlarm")
        .range(Range::new(0.0, 0.5).open().open_above())
        .doc("False-alarm rate of the window over-modelling test: a correctly modelled window's loss difference exceeds the noise's chi-square bound with this probability"),
    flag!(controller.delay_check)
        .key("estimator.delay_check")
        .fmu_fixed("delayCheck")
        .doc("A loop started from a prior (theta0 given) checks in its first samples which dead time from delay to delay + 4 the prior predicts them with, and takes the shortest that every shorter one predicts at least 1000 times worse, or, under noise, the one delayCheckLevel's test finds at the check's last sample (a step-all-then-exchange master's extra sample, a plant's transport delay)"),
    flag!(mod_config.saturated_epoch)
        .key("mod.saturated_epoch")
        .fmu_tunable("saturatedEpoch")
        .doc("Past T_C, an epoch (of at least NODT samples) with the input at uMin/uMax in more than overSaturationLimit of its samples and of the last NODT (judged every NODT samples) is under-modelling: +DUM at once, once until a block below the fraction re-arms it"),
    flag!(mod_config.output_error)
        .key("mod.output_error")
        .fmu_tunable("outputErrorTest")
        .doc("The window over-modelling test judges the orders on output-error losses (the model simulated from u over the window, its initial state fitted) when the reference order's fit is within the noise, and on least-squares losses otherwise; under measurement noise a least-squares loss keeps falling past the plant's order, an output-error loss does not; false: least-squares losses only"),
    count!(controller.estimator.b_extra)
        .key("estimator.b_extra")
        .fmu_fixed("bExtra")
        .range(Range::new(0.0, crate::estimate::rls::MAX_B_EXTRA as f64))
        .doc("Extra B coefficients e (Clarke's extended B): the estimator's B has nb = na + e coefficients, so that up to e samples of dead time the controller is not told show as leading b near zero; MOD returns nb to na at its first look-ahead (without MOD the extension stays); theta0 keeps its 2 x order0 values, the extra ones start at 0; must be < 2 x orderMax"),
    real!(controller.probing.max_scale)
        .key("probe.max_scale")
        .fmu_tunable("probeMaxScale")
        .range(Range::new(1.0, 1e6))
        .doc("Largest factor the probing amplitude may grow by, doubling once per window, while the estimate's errors lie within the measurement noise (MOD's estimate or noiseStd) and its gain B(1) is not yet 3 standard errors from zero; never beyond half the input range (1: it never grows)"),
    flag!(mod_config.defer_refit)
        .key("mod.defer_refit")
        .fmu_tunable("deferRefit")
        .doc("Before MOD's first noise estimate (noiseEstimate on, no noiseStd told), an order increase decided on fewer recent samples than two per parameter of the new order, or a decrease on fewer than one, leaves the estimator at its order until the window holds two per parameter (or refitWindow samples, if fewer), then refits it at the new order (refitWindow 0: the thesis's change at once); false: refitted at once from the samples there are"),
    real!(controller.delay_check_level)
        .key("estimator.delay_check_level")
        .fmu_fixed("delayCheckLevel")
        .range(Range::new(0.0, 0.5).open_above())
        .doc("Level alpha of the prior's dead-time check under measurement noise, which keeps the 1000-fold test from deciding: at the check's last sample (2 per parameter of the prior) the dead time gives way if its sum of squared prediction errors over those m samples is at least F_(1-alpha)(m, m) times the smallest sum of a longer candidate, to the shortest longer candidate whose sum is within that factor of the smallest and that factor below the current one; 0: the 1000-fold test alone"),
    flag!(mod_config.open_delay_extension)
        .key("mod.open_delay_extension")
        .fmu_tunable("openDelayExtension")
        .doc("When the estimator's order change ends the prior's dead-time check before its test, with the configured dead time unmoved and a longer one predicting better so far, the estimator's B carries one extra coefficient (Clarke's extended B) until MOD's first look-ahead time (whether or not the look-ahead has a test to run there); not taken with mod.refit_window = 0, or ended by a retune to it; false: the order change ends the check alone"),
];
