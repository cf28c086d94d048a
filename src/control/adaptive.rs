//! The adaptive controller: RLS estimator + GPC law, with input and rate
//! limits and the on-line N2 schedule of thesis 4.3.3. No I/O, no allocation
//! per step.
//!
//! Each sample t: (1) the estimator takes y(t) (eqs 5.6–5.9) and the cost
//! function J, J̇ is updated (5.1, 5.29); (2) GPC computes Δu(t) from the new
//! model (2.12); (3) u(t) = clip(u(t−1) + clip(Δu, ±du_max), u_min, u_max);
//! (4) the *applied* u(t) and Δu(t) go into the estimator's regressor and the
//! controller's Δu history, so that limits never wind the loop up.
//!
//! **N2 schedule** (thesis 4.3.3: a low N2 for a fast transient, then a
//! larger one against overshoot): at every setpoint change N2 returns to
//! `gpc.n2`; it switches to `n2_final` when the rule fires — a time since the
//! change, or the tracking error falling below a fraction of the step.

use crate::control::cost::EstimatorCost;
use crate::control::delay_check::{DelayMove, PriorDelayCheck, SPAN};
use crate::control::gpc::{Gpc, GpcConfig, Observer};
use crate::control::probing::{Phase, Probing, ProbingConfig};
use crate::error::{positive, Error, Result};
use crate::estimate::rls::{Rls, RlsConfig, MAX_B_EXTRA, MAX_ORDER};
use serde::Serialize;

/// When the N2 schedule switches from `gpc.n2` to `n2_final`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "rule", rename_all = "kebab-case")]
pub enum N2Switch {
    /// This many seconds after the last setpoint change.
    AfterTime {
        /// Seconds.
        seconds: f64,
    },
    /// When |w − y| falls below `fraction` of the last setpoint step.
    TrackingError {
        /// Fraction in (0, 1).
        fraction: f64,
    },
}

/// On-line change of the output horizon N2 (thesis 4.3.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct N2Schedule {
    /// The larger N2 used once the transient is over.
    pub n2_final: usize,
    /// When to switch.
    pub switch: N2Switch,
}

/// Configuration of the adaptive controller. `Default`: h = 0.01 s, default
/// estimator and GPC, no limits, no N2 schedule.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AdaptiveGpcConfig {
    /// Sample period h \[s\] (also ΔT of J̇, eq. 5.29). Default 0.01.
    pub h: f64,
    /// Estimator.
    pub estimator: RlsConfig,
    /// GPC law; `gpc.n2` is the initial N2 of a schedule.
    pub gpc: GpcConfig,
    /// Optional N2 schedule. Default none.
    pub n2_schedule: Option<N2Schedule>,
    /// Lower input limit. Default −∞.
    pub u_min: f64,
    /// Upper input limit. Default +∞.
    pub u_max: f64,
    /// Rate limit |Δu| ≤ du_max per sample. Default +∞.
    pub du_max: f64,
    /// Start-up without a model ([`crate::control::probing`]). Default on,
    /// automatic amplitude.
    pub probing: ProbingConfig,
    /// Dead time d \[samples\] between u and y (Clarke et al. 1987): the
    /// estimator's regressor holds u(t−1−d) … and GPC's model is
    /// B(q⁻¹) = q^{−d}·B̂(q⁻¹). Default 0.
    pub delay: usize,
    /// With GPC's observer T ≠ 1 ([`GpcConfig::t_pole`]), the estimator
    /// (and MOD's window fits) see y/T and u/T too (Clarke & Mohtadi 1989):
    /// A y/T = B u/T holds for the same A, B, and the filtered equation
    /// error A n/T of measurement noise n is closer to white, so the
    /// estimates are less biased towards modelling the noise. The
    /// prediction error stays that of y: y − ŷ = y_f − ŷ_f. Default true.
    pub prefilter: bool,
    /// A loop started from a prior (θ₀ given) checks in its first samples
    /// which dead time from `delay` to `delay` + [`SPAN`] the prior fits the
    /// data with, and takes it ([`crate::control::delay_check`]). Default
    /// true.
    pub delay_check: bool,
    /// Level α of that check's variance-ratio test at its end, in [0, 0.5)
    /// (0: its thousandfold test alone). Default
    /// [`LEVEL`](crate::control::delay_check::LEVEL), 1 %.
    pub delay_check_level: f64,
}

/// Largest dead time accepted \[samples\].
pub const MAX_DELAY: usize = 32;

impl Default for AdaptiveGpcConfig {
    fn default() -> Self {
        AdaptiveGpcConfig {
            h: 0.01,
            estimator: RlsConfig::default(),
            gpc: GpcConfig::default(),
            n2_schedule: None,
            u_min: f64::NEG_INFINITY,
            u_max: f64::INFINITY,
            du_max: f64::INFINITY,
            probing: ProbingConfig::default(),
            delay: 0,
            prefilter: true,
            delay_check: true,
            delay_check_level: crate::control::delay_check::LEVEL,
        }
    }
}

impl AdaptiveGpcConfig {
    /// Checks every parameter, naming the offending one.
    pub fn validate(&self) -> Result<()> {
        positive("h", self.h)?;
        self.estimator.validate()?;
        self.gpc.validate()?;
        if self.u_min.is_nan() || self.u_max.is_nan() || !(self.u_min < self.u_max) {
            return Err(Error::invalid(
                "gpc.u_min",
                self.u_min,
                format!("must be < gpc.u_max = {}", self.u_max),
            ));
        }
        if !(self.du_max > 0.0) {
            return Err(Error::invalid("gpc.du_max", self.du_max, "must be > 0"));
        }
        self.probing.validate(self.u_min, self.u_max)?;
        if !(self.delay_check_level >= 0.0 && self.delay_check_level < 0.5) {
            return Err(Error::invalid(
                "estimator.delay_check_level",
                self.delay_check_level,
                "must be in [0, 0.5)",
            ));
        }
        if self.delay > MAX_DELAY {
            return Err(Error::invalid(
                "estimator.delay",
                self.delay,
                format!("must be ≤ {MAX_DELAY} samples"),
            ));
        }
        if let Some(s) = self.n2_schedule {
            GpcConfig {
                n2: s.n2_final,
                ..self.gpc
            }
            .validate()
            .map_err(|_| {
                Error::invalid(
                    "gpc.n2_final",
                    s.n2_final,
                    format!("must be ≥ gpc.n1 and give gpc.nu = {} room", self.gpc.nu),
                )
            })?;
            match s.switch {
                N2Switch::AfterTime { seconds } => {
                    crate::error::non_negative("gpc.n2_switch_value", seconds)?;
                }
                N2Switch::TrackingError { fraction } => {
                    if !(fraction > 0.0 && fraction < 1.0) {
                        return Err(Error::invalid(
                            "gpc.n2_switch_value",
                            fraction,
                            "must be in (0, 1)",
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// Largest N2 the controller may use (setpoint preview length).
    pub fn max_n2(&self) -> usize {
        self.n2_schedule
            .map_or(self.gpc.n2, |s| s.n2_final.max(self.gpc.n2))
    }
}

/// What the controller did at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ControlStep {
    /// Applied input u(t).
    pub u: f64,
    /// Applied increment Δu(t) = u(t) − u(t−1).
    pub du: f64,
    /// Estimator's a-priori prediction ŷ(t).
    pub yhat: f64,
    /// Prediction error y(t) − ŷ(t).
    pub error: f64,
    /// Estimator cost J(t) (eq. 5.1).
    pub j: f64,
    /// Its slope J̇(t) (eq. 5.29).
    pub j_dot: f64,
    /// GPC cost (eq. 2.7) of this sample's optimal plan.
    pub gpc_cost: f64,
    /// Σ of `gpc_cost` so far (thesis 3.3.5: "GPC cost function" accumulated).
    pub gpc_cost_total: f64,
    /// Probing or control ([`crate::control::probing`]).
    pub phase: Phase,
    /// Model order in use.
    pub order: usize,
    /// N2 in use.
    pub n2: usize,
    /// The dead time the prior's check moved to at this sample, if it did.
    #[serde(skip)]
    pub delay_move: Option<DelayMove>,
}

/// Past samples kept for resizing: enough for the largest order and delay.
const HISTORY: usize = MAX_ORDER + MAX_B_EXTRA + MAX_DELAY + 1;

/// `out` ← [0 … 0 (`delay`), b]: q^-d B as GPC's B (no allocation within
/// `out`'s capacity).
fn delayed_b(out: &mut Vec<f64>, delay: usize, b: &[f64]) {
    out.clear();
    out.resize(delay, 0.0);
    out.extend_from_slice(b);
}

/// RLS + GPC.
#[derive(Debug, Clone)]
pub struct AdaptiveGpc {
    cfg: AdaptiveGpcConfig,
    rls: Rls,
    gpc: Gpc,
    /// y(t), y(t−1), … (newest first).
    y_hist: Vec<f64>,
    /// u(t−1), u(t−2), … (newest first).
    u_hist: Vec<f64>,
    /// Δu(t−1), Δu(t−2), …
    du_hist: Vec<f64>,
    /// y/T: y_f(t), y_f(t−1), … (GPC's observer polynomial; kept while T ≠ 1).
    yf_hist: Vec<f64>,
    /// Δu/T: Δu_f(t−1), Δu_f(t−2), …
    duf_hist: Vec<f64>,
    /// u/T: u_f(t−1), u_f(t−2), … (the estimator's input with the prefilter).
    uf_hist: Vec<f64>,
    u_prev: f64,
    cost: EstimatorCost,
    gpc_cost_total: f64,
    w_prev: Option<f64>,
    step_size: f64,
    since_change: f64,
    n2_now: usize,
    probing: Probing,
    /// The input level probing holds (the PRBS is added to it).
    u_hold: f64,
    /// The dead time in use.
    delay: usize,
    /// GPC's B = [0 … 0 (delay), b̂₁ … b̂_n] (preallocated).
    b_delayed: Vec<f64>,
    /// The prior's dead-time check, for a loop started from a prior.
    delay_check: Option<PriorDelayCheck>,
    /// The measurement noise's standard deviation, if known (0: unknown).
    noise_std: f64,
}

impl AdaptiveGpc {
    /// A controller at rest (u = 0, histories zero).
    pub fn new(cfg: AdaptiveGpcConfig) -> Result<Self> {
        cfg.validate()?;
        let n = cfg.estimator.order;
        let rls = Rls::new(cfg.estimator.clone())?;
        let mut gpc = Gpc::new(cfg.gpc, n, n + cfg.estimator.b_extra)?;
        gpc.set_config(GpcConfig {
            n2: cfg.max_n2(),
            ..cfg.gpc
        })?;
        gpc.set_config(cfg.gpc)?;
        gpc.reserve_for(MAX_ORDER, MAX_ORDER + MAX_B_EXTRA + MAX_DELAY);
        let prior = cfg
            .estimator
            .theta0
            .as_ref()
            .filter(|t| t.iter().any(|v| *v != 0.0));
        let prior_gain = prior.map_or(0.0, |t| t[n..].iter().sum());
        let delay_check = prior
            .filter(|_| cfg.delay_check && cfg.delay < MAX_DELAY)
            .map(|t| {
                PriorDelayCheck::new(t, cfg.delay, (cfg.delay + SPAN).min(MAX_DELAY))
                    .with_level(cfg.delay_check_level)
            });
        Ok(AdaptiveGpc {
            delay_check,
            noise_std: 0.0,
            probing: Probing::new(cfg.probing, prior.is_some(), prior_gain),
            u_hold: 0.0,
            delay: cfg.delay,
            b_delayed: Vec::with_capacity(MAX_ORDER + MAX_DELAY),
            n2_now: cfg.gpc.n2,
            rls,
            gpc,
            y_hist: vec![0.0; HISTORY],
            u_hist: vec![0.0; HISTORY],
            du_hist: vec![0.0; HISTORY],
            yf_hist: vec![0.0; HISTORY],
            duf_hist: vec![0.0; HISTORY],
            uf_hist: vec![0.0; HISTORY],
            u_prev: 0.0,
            cost: EstimatorCost::default(),
            gpc_cost_total: 0.0,
            w_prev: None,
            step_size: 0.0,
            since_change: 0.0,
            cfg,
        })
    }

    /// The configuration (its estimator order follows [`set_order`](Self::set_order)).
    pub fn config(&self) -> &AdaptiveGpcConfig {
        &self.cfg
    }

    /// The estimator.
    pub fn estimator(&self) -> &Rls {
        &self.rls
    }

    /// Current model order.
    pub fn order(&self) -> usize {
        self.rls.order()
    }

    /// Estimator cost so far.
    pub fn cost(&self) -> EstimatorCost {
        self.cost
    }

    /// Accumulated GPC cost Σ J_gpc.
    pub fn gpc_cost_total(&self) -> f64 {
        self.gpc_cost_total
    }

    /// Last applied input.
    pub fn last_input(&self) -> f64 {
        self.u_prev
    }

    /// The start-up state: the phase, the time to the first informative
    /// estimate.
    pub fn probing(&self) -> &Probing {
        &self.probing
    }

    /// Changes the model order on line (the estimator keeps the shared
    /// coefficients, see [`Rls::resize`]); the regressor is rebuilt from the
    /// controller's own history, so the next prediction uses the true past.
    /// u and Δu are untouched: the change is bumpless in the input.
    pub fn set_order(&mut self, order: usize) -> Result<()> {
        self.rls.resize(order)?;
        // y_hist[0] is y(t) of the last step, already pushed into φ.
        self.cfg.estimator.order = order;
        self.rebuild_regressor();
        Ok(())
    }

    /// The estimator's regressor from the controller's own history, at the
    /// current order and delay (the next prediction uses the true past); a
    /// new model's informativeness test starts over.
    fn rebuild_regressor(&mut self) {
        let (n, nb, d) = (self.order(), self.rls.nb(), self.delay);
        let (y, u) = if self.estimator_filtered() {
            (&self.yf_hist, &self.uf_hist)
        } else {
            (&self.y_hist, &self.u_hist)
        };
        self.rls.set_history(&y[..n], &u[d..d + nb]);
        self.probing.restart_window();
    }

    /// Whether the estimator sees y/T and u/T ([`AdaptiveGpcConfig::prefilter`]).
    pub fn estimator_filtered(&self) -> bool {
        self.cfg.prefilter && !self.gpc.observer().is_identity()
    }

    /// The newest sample the estimator was given, (y(t), u(t)), or (y/T,
    /// u/T) with the prefilter: what a least-squares fit over the recent
    /// window must use to fit the estimator's model.
    pub fn estimator_sample(&self) -> (f64, f64) {
        if self.estimator_filtered() {
            (self.yf_hist[0], self.uf_hist[0])
        } else {
            (self.y_hist[0], self.u_hist[0])
        }
    }

    /// The dead time in use \[samples\].
    pub fn delay(&self) -> usize {
        self.delay
    }

    /// The B GPC designs on, q^-d B̂: `delay` zeros, then b̂₁ … b̂_n.
    pub fn model_b(&self) -> Vec<f64> {
        let mut b = Vec::with_capacity(self.delay + self.rls.order());
        delayed_b(&mut b, self.delay, self.rls.b());
        b
    }

    /// The prior's check found dead time `delay`: the estimator restarts
    /// from the prior with it (its first samples were fitted with the wrong
    /// inputs); u and Δu are untouched.
    /// The check runs only at the prior's order (it stops at an order
    /// change), so the restart reuses the estimator's buffers: the step
    /// allocates nothing, however often the check climbs.
    fn restart_from_prior(&mut self, delay: usize) -> Result<()> {
        let Some(check) = self.delay_check.as_ref() else {
            return Ok(());
        };
        self.rls.restart(check.prior())?;
        self.delay = delay;
        self.rebuild_regressor();
        Ok(())
    }

    /// Ends the prior's dead-time check once the estimator's order is no
    /// longer the prior's (the check compares the prior's predictions).
    /// Returns whether it ended here leaving a longer dead time open: one
    /// predicted better so far ([`PriorDelayCheck::favours_longer`]).
    pub fn end_delay_check_if_order_changed(&mut self) -> bool {
        match self.delay_check.as_mut() {
            Some(check) if check.is_active() && self.rls.order() != check.order() => {
                let leans_longer = check.favours_longer(self.delay);
                check.stop();
                leans_longer
            }
            _ => false,
        }
    }

    /// Changes the dead time on line: the regressor is rebuilt from the
    /// controller's own history with the new delay; θ and P are kept (see
    /// [`set_order_refit`](Self::set_order_refit) to re-estimate). u and Δu
    /// are untouched: the change is bumpless in the input.
    pub fn set_delay(&mut self, delay: usize) -> Result<()> {
        if delay > MAX_DELAY {
            return Err(Error::invalid(
                "estimator.delay",
                delay,
                format!("must be ≤ {MAX_DELAY}"),
            ));
        }
        self.delay = delay;
        self.rebuild_regressor();
        Ok(())
    }

    /// Changes the number of extra B coefficients
    /// ([`RlsConfig::b_extra`]) on line: θ and P carry over as at an order
    /// change ([`Rls::restructure`]), the regressor is rebuilt from the
    /// controller's own history. u and Δu are untouched.
    pub fn set_b_extra(&mut self, b_extra: usize) -> Result<()> {
        self.rls.restructure(self.order(), b_extra)?;
        self.cfg.estimator.b_extra = b_extra;
        self.rebuild_regressor();
        Ok(())
    }

    /// Changes the model order and re-estimates the new model over the last
    /// samples (`y`, `u` newest first, see [`Rls::refit`]), from P₀ times
    /// `p0_factor` (1: the configured P₀). u and Δu are untouched: the
    /// change is bumpless in the input.
    pub fn set_order_refit(
        &mut self,
        order: usize,
        y: &[f64],
        u: &[f64],
        window: usize,
        p0_factor: f64,
    ) -> Result<()> {
        self.rls
            .refit_from(order, y, u, window, self.cfg.estimator.p0 * p0_factor)?;
        self.cfg.estimator.order = order;
        self.probing.restart_window();
        Ok(())
    }

    /// Replaces the estimator by `rls` (e.g. the member of an RLS bank that an
    /// order selector picked; it has seen the same data). u and Δu are
    /// untouched.
    pub fn replace_estimator(&mut self, rls: Rls) {
        self.cfg.estimator.order = rls.order();
        self.rls = rls;
        self.probing.restart_window();
    }

    /// Changes the tuning between samples: GPC horizons and λ, the N2
    /// schedule, the input limits and the estimator's tuning. The sample
    /// period and the current model order are kept (`cfg.h` must equal
    /// the current one; `cfg.estimator.order` is ignored). A schedule in
    /// its final phase stays there with the new `n2_final`.
    pub fn retune(&mut self, cfg: AdaptiveGpcConfig) -> Result<()> {
        let mut cfg = cfg;
        cfg.estimator.order = self.order();
        cfg.estimator.b_extra = self.rls.config().b_extra;
        cfg.estimator.theta0 = None;
        cfg.validate()?;
        if cfg.h != self.cfg.h {
            return Err(Error::invalid(
                "h",
                cfg.h,
                format!("the sample period is fixed at {}", self.cfg.h),
            ));
        }
        let in_final_phase = self.cfg.n2_schedule.is_some() && self.n2_now != self.cfg.gpc.n2;
        let n2 = match cfg.n2_schedule {
            Some(s) if in_final_phase => s.n2_final,
            _ => cfg.gpc.n2,
        };
        let observer_was = *self.gpc.observer();
        self.gpc.set_config(GpcConfig { n2, ..cfg.gpc })?;
        if *self.gpc.observer() != observer_was {
            self.refilter();
        }
        self.rls.retune(cfg.estimator.clone())?;
        self.probing.set_config(cfg.probing);
        self.n2_now = n2;
        self.cfg = cfg;
        Ok(())
    }

    /// Recomputes y/T and Δu/T over the kept history for a new T, from rest
    /// before its oldest sample.
    fn refilter(&mut self) {
        let t = *self.gpc.observer();
        self.yf_hist.fill(0.0);
        self.duf_hist.fill(0.0);
        self.uf_hist.fill(0.0);
        for i in (0..HISTORY).rev() {
            let y = t.filter(self.y_hist[i], &self.yf_hist[i + 1..]);
            self.yf_hist[i] = y;
            let du = t.filter(self.du_hist[i], &self.duf_hist[i + 1..]);
            self.duf_hist[i] = du;
            let u = t.filter(self.u_hist[i], &self.uf_hist[i + 1..]);
            self.uf_hist[i] = u;
        }
        self.rebuild_regressor();
    }

    /// Tells the controller the measurement noise's standard deviation σ
    /// (0: noise-free or unknown), for probing's informativeness test under
    /// noise ([`crate::control::probing`]).
    pub fn set_noise_std(&mut self, sigma: f64) {
        self.noise_std = if sigma.is_finite() && sigma > 0.0 {
            sigma
        } else {
            0.0
        };
    }

    /// Restarts the accumulated cost functions (e.g. at an order change).
    pub fn reset_cost(&mut self) {
        self.cost.reset();
    }

    /// One sample: measurement `y` = y(t), current setpoint `w_now` = w(t),
    /// future setpoints `w_future` = [w(t+1), …] (at least
    /// [`AdaptiveGpcConfig::max_n2`] values).
    pub fn step(&mut self, y: f64, w_now: f64, w_future: &[f64]) -> Result<ControlStep> {
        if !w_now.is_finite() {
            return Err(Error::NonFiniteInput {
                name: "w",
                value: w_now,
            });
        }
        if let Some(v) = w_future.iter().find(|v| !v.is_finite()) {
            return Err(Error::NonFiniteInput {
                name: "w",
                value: *v,
            });
        }
        // Refused before it enters the observer's history, which it would
        // spoil for every later sample.
        if !y.is_finite() {
            return Err(Error::NonFiniteInput {
                name: "y",
                value: y,
            });
        }
        let observer: Observer = *self.gpc.observer();
        let filtered = !observer.is_identity();
        let prefiltered = filtered && self.cfg.prefilter;
        if filtered {
            let yf = observer.filter(y, &self.yf_hist);
            self.yf_hist.rotate_right(1);
            self.yf_hist[0] = yf;
        }
        let y_est = if prefiltered { self.yf_hist[0] } else { y };
        let mut delay_move = None;
        self.end_delay_check_if_order_changed();
        if let Some(check) = self.delay_check.as_mut() {
            delay_move = check.observe(y, &self.y_hist, &self.u_hist, self.delay);
            if let Some(m) = delay_move {
                self.restart_from_prior(m.to)?;
            }
        }
        let est = self.rls.observe(y_est)?;
        self.cost.push(est.error, self.cfg.h);
        self.y_hist.rotate_right(1);
        self.y_hist[0] = y;
        self.update_n2(y, w_now)?;
        let n = self.rls.order();
        let nb = self.rls.nb();
        let was = self.probing.phase();
        let phase = self
            .probing
            .observe(y, est.error, &self.rls, self.noise_std);
        // The increment asked for: GPC's in control; in probing the step to
        // the held level plus the PRBS. Both are limited alike.
        let (du_wanted, gpc_cost) = if phase == Phase::Control {
            let d = self.delay;
            let b: &[f64] = if d == 0 {
                self.rls.b()
            } else {
                delayed_b(&mut self.b_delayed, d, self.rls.b());
                &self.b_delayed
            };
            let (y_past, du_past) = if filtered {
                let k = observer.degree();
                (
                    &self.yf_hist[..(n + 1).max(k)],
                    &self.duf_hist[..(nb + d).max(k)],
                )
            } else {
                (&self.y_hist[..n + 1], &self.du_hist[..nb + d])
            };
            let plan = self
                .gpc
                .compute(self.rls.a(), b, y_past, du_past, w_future)?;
            (plan.du, plan.cost)
        } else {
            if was == Phase::Control {
                self.u_hold = self.u_prev;
            }
            let a = self
                .cfg
                .probing
                .amplitude_for(self.cfg.u_min, self.cfg.u_max);
            let half_range = 0.5 * (self.cfg.u_max - self.cfg.u_min);
            (
                self.u_hold + self.probing.signal(a, half_range) - self.u_prev,
                0.0,
            )
        };
        let du = du_wanted.clamp(-self.cfg.du_max, self.cfg.du_max);
        let u = (self.u_prev + du).clamp(self.cfg.u_min, self.cfg.u_max);
        let du = u - self.u_prev;
        self.u_hist.rotate_right(1);
        self.u_hist[0] = u;
        if filtered {
            let uf = observer.filter(u, &self.uf_hist);
            self.uf_hist.rotate_right(1);
            self.uf_hist[0] = uf;
        }
        // The input whose effect the next sample's y shows first: u(t − d).
        if prefiltered {
            self.rls.push(y_est, self.uf_hist[self.delay]);
        } else {
            self.rls.push(y, self.u_hist[self.delay]);
        }
        self.du_hist.rotate_right(1);
        self.du_hist[0] = du;
        if filtered {
            let duf = observer.filter(du, &self.duf_hist);
            self.duf_hist.rotate_right(1);
            self.duf_hist[0] = duf;
        }
        self.u_prev = u;
        self.gpc_cost_total += gpc_cost;
        Ok(ControlStep {
            u,
            du,
            // ŷ of y itself: y − ŷ = y_f − ŷ_f.
            yhat: if prefiltered { y - est.error } else { est.yhat },
            error: est.error,
            j: self.cost.j,
            j_dot: self.cost.j_dot,
            gpc_cost,
            gpc_cost_total: self.gpc_cost_total,
            order: n,
            n2: self.n2_now,
            phase,
            delay_move,
        })
    }

    fn update_n2(&mut self, y: f64, w: f64) -> Result<()> {
        let Some(s) = self.cfg.n2_schedule else {
            return Ok(());
        };
        // The first sample counts as a setpoint change from the current output.
        let changed = self.w_prev.is_none_or(|wp| wp != w);
        if changed {
            self.step_size = (w - self.w_prev.unwrap_or(y)).abs();
            self.since_change = 0.0;
        } else {
            self.since_change += self.cfg.h;
        }
        self.w_prev = Some(w);
        let target = if changed {
            self.cfg.gpc.n2
        } else {
            let fire = match s.switch {
                N2Switch::AfterTime { seconds } => self.since_change >= seconds,
                N2Switch::TrackingError { fraction } => (w - y).abs() <= fraction * self.step_size,
            };
            if fire {
                s.n2_final
            } else {
                self.n2_now
            }
        };
        if target != self.n2_now {
            self.n2_now = target;
            self.gpc.set_config(GpcConfig {
                n2: target,
                ..self.cfg.gpc
            })?;
        }
        Ok(())
    }
}

impl crate::snapshot::Save for AdaptiveGpc {
    fn save(&self, w: &mut crate::snapshot::SnapshotWriter) {
        self.rls.save(w);
        w.f64s(&self.y_hist);
        w.f64s(&self.u_hist);
        w.f64s(&self.du_hist);
        w.f64s(&self.yf_hist);
        w.f64s(&self.duf_hist);
        w.f64s(&self.uf_hist);
        w.f64(self.u_prev);
        self.cost.save(w);
        w.f64(self.gpc_cost_total);
        w.opt_f64(self.w_prev);
        w.f64(self.step_size);
        w.f64(self.since_change);
        w.usize(self.n2_now);
        self.probing.save(w);
        w.f64(self.u_hold);
        w.usize(self.delay);
        w.bool(self.delay_check.is_some());
        if let Some(check) = &self.delay_check {
            check.save(w);
        }
    }
}

impl crate::snapshot::Restore for AdaptiveGpc {
    fn restore(&mut self, r: &mut crate::snapshot::SnapshotReader<'_>) -> Result<()> {
        self.rls.restore(r)?;
        self.cfg.estimator.order = self.rls.order();
        self.cfg.estimator.b_extra = self.rls.config().b_extra;
        r.f64s_into("controller.y_history", &mut self.y_hist)?;
        r.f64s_into("controller.u_history", &mut self.u_hist)?;
        r.f64s_into("controller.du_history", &mut self.du_hist)?;
        r.f64s_into("controller.y_filtered_history", &mut self.yf_hist)?;
        r.f64s_into("controller.du_filtered_history", &mut self.duf_hist)?;
        r.f64s_into("controller.u_filtered_history", &mut self.uf_hist)?;
        self.u_prev = r.f64()?;
        self.cost.restore(r)?;
        self.gpc_cost_total = r.f64()?;
        self.w_prev = r.opt_f64()?;
        self.step_size = r.f64()?;
        self.since_change = r.f64()?;
        let n2 = r.usize()?;
        self.gpc.set_config(GpcConfig { n2, ..self.cfg.gpc })?;
        self.n2_now = n2;
        self.probing.restore(r)?;
        self.u_hold = r.f64()?;
        if !self.u_hold.is_finite() {
            return Err(Error::invalid(
                "snapshot.controller.u_hold",
                self.u_hold,
                "must be finite",
            ));
        }
        let delay = r.usize()?;
        if delay > MAX_DELAY {
            return Err(Error::invalid(
                "snapshot.controller.delay",
                delay,
                format!("must be ≤ {MAX_DELAY}"),
            ));
        }
        self.delay = delay;
        let has_check = r.bool()?;
        match (&mut self.delay_check, has_check) {
            (Some(check), true) => check.restore(r)?,
            (None, false) => {}
            _ => {
                return Err(Error::invalid(
                    "snapshot.controller.delay_check",
                    has_check,
                    "the prior's dead-time check differs from this controller's configuration",
                ))
            }
        }
        Ok(())
    }
}
