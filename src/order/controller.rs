//! The controller a loop runs: adaptive GPC ([`AdaptiveGpc`]) with MOD
//! ([`ModOrder`]) deciding its model order on line (thesis 5.4, eq. 5.28).
//!
//! Each sample: the adaptive step (estimate, control, apply limits), then
//! MOD sees the a-priori prediction error; an accepted change resizes the
//! estimator and the controller's polynomials for the next sample (bumpless:
//! u and Δu are untouched) and restarts the trace's J. A change MOD makes
//! before its first noise estimate on too few samples to determine the new
//! order waits for them ([`ModConfig::defer_refit`]). The closed-loop
//! simulator and the `GpcMod` FMU both run this type, so their traces agree
//! bit for bit.
//!
//! ```
//! use gpcmod::control::adaptive::AdaptiveGpcConfig;
//! use gpcmod::order::controller::ModGpc;
//! use gpcmod::order::machine::ModConfig;
//! let mut c = ModGpc::new(AdaptiveGpcConfig::default(), Some(ModConfig { n_min: 1, ..ModConfig::default() })).unwrap();
//! let w = vec![1.0; c.controller().config().max_n2()];
//! let s = c.step(0.0, 0.0, 1.0, &w).unwrap();
//! assert_eq!(s.control.order, 2);
//! assert!(s.change.is_none());
//! ```

use crate::control::adaptive::{AdaptiveGpc, AdaptiveGpcConfig, ControlStep};
use crate::control::probing::Phase;
use crate::error::Result;
use crate::estimate::least_squares::{arx_loss, arx_loss_extended};
use crate::estimate::output_error::OutputErrorWindow;
use crate::order::machine::{LoopSample, ModConfig, ModOrder, Modelling, OrderChange};
use crate::snapshot::{Restore, Save, SnapshotReader, SnapshotWriter};

/// What one sample did.
#[derive(Debug, Clone, PartialEq)]
pub struct ModGpcStep {
    /// The adaptive controller's step (u, ŷ, J, J̇, order in use …).
    pub control: ControlStep,
    /// The order change MOD executed after this sample, if any (boxed,
    /// as the other changes: they are rare, and the step's result stays
    /// small to return).
    pub change: Option<Box<OrderChange>>,
    /// What MOD's guards indicated at this sample (`Undecided` without MOD).
    pub modelling: Modelling,
    /// The dead-time change the on-line delay estimate made after this
    /// sample, if any (`from`, `to` are delays in samples).
    pub delay_change: Option<Box<OrderChange>>,
    /// The change of B's extra coefficients (Clarke's extended B,
    /// [`RlsConfig::b_extra`]) after this sample, if any (`from`, `to` are
    /// counts of coefficients).
    ///
    /// [`RlsConfig::b_extra`]: crate::estimate::rls::RlsConfig::b_extra
    pub b_extra_change: Option<Box<OrderChange>>,
}

/// Adaptive GPC with optional MOD.
#[derive(Debug, Clone)]
pub struct ModGpc {
    controller: AdaptiveGpc,
    mod_order: Option<ModOrder>,
    /// The last samples (y, applied u), for re-estimating at an order change.
    recent: RecentData,
    /// The previous sample's |w − y| and whether its input sat at a limit,
    /// for MOD's runaway guard.
    previous_tracking: (f64, bool),
    /// The configured extra B coefficients (kept after MOD ends the
    /// extension): the windows' fits leave rows for them.
    configured_b_extra: usize,
    /// An order MOD changed to before it knew the noise level, on too few
    /// recent samples to refit it ([`defers_the_refit`],
    /// [`ModConfig::defer_refit`]): the estimator
    /// keeps its order and model until the window holds two samples per
    /// parameter of this order, then takes it refitted.
    deferred_order: Option<usize>,
}

/// Whether a change from order `from` to `to` on `rows` recent samples of
/// a refit window of `window` waits, before MOD's first noise estimate,
/// for the rows that determine the new order ([`refit_rows`]) before the
/// estimator takes it: an increase on fewer than those, a decrease on
/// fewer than one row per parameter (or the whole window). Noise-free data
/// fit any order exactly from fewer, noisy data do not, and before the
/// first noise estimate the two cannot be told apart: a fit of more
/// coefficients than the samples determine fits the noise (fig6.8-A under
/// noise of 1e-3 × the setpoint, seed 1: 4 → 10 refitted from six samples
/// diverges at 0.36 s). A decrease on at least one row per parameter is
/// refitted at once: the thesis's own early decreases (fig6.4-B's 4 → 2 at
/// 0.04 s) need the refit.
fn defers_the_refit(from: usize, to: usize, rows: usize, window: usize) -> bool {
    if to > from {
        rows < refit_rows(to, window)
    } else {
        rows < (2 * to).min(window)
    }
}

/// Rows of recent data that determine a refit of order `to` under noise:
/// two per parameter, or the whole refit window if it is shorter.
fn refit_rows(to: usize, window: usize) -> usize {
    (4 * to).min(window)
}

/// A ring buffer of the last samples (y(t), u(t)), newest first on read.
#[derive(Debug, Clone, Default)]
struct RecentData {
    ring: Vec<(f64, f64)>,
    head: usize,
    len: usize,
    y: Vec<f64>,
    u: Vec<f64>,
}

impl RecentData {
    fn with_capacity(n: usize) -> Self {
        RecentData {
            ring: vec![(0.0, 0.0); n],
            head: 0,
            len: 0,
            y: Vec::with_capacity(n),
            u: Vec::with_capacity(n),
        }
    }

    fn push(&mut self, y: f64, u: f64) {
        if self.ring.is_empty() {
            return;
        }
        // A compare, not a division: this runs every sample.
        self.head += 1;
        if self.head == self.ring.len() {
            self.head = 0;
        }
        self.ring[self.head] = (y, u);
        self.len = (self.len + 1).min(self.ring.len());
    }

    /// The capacity MOD's configuration asks for, with `b_extra` more
    /// B coefficients than the order (or the one an open dead-time check's
    /// extension adds, [`ModConfig::open_delay_extension`]) and a dead time
    /// of up to `delay`: its windows then hold their full rows behind the
    /// delay.
    fn capacity_for(m: &ModConfig, b_extra: usize, delay: usize) -> usize {
        if m.refit_window == 0 {
            0
        } else {
            let b_extra = b_extra.max(usize::from(m.open_delay_extension));
            m.refit_window + m.n_max + m.delay_max.max(delay) + b_extra
        }
    }

    /// A buffer of `capacity` holding the newest of `samples` (newest first).
    fn from_newest_first(capacity: usize, samples: &[(f64, f64)]) -> Self {
        let mut r = RecentData::with_capacity(capacity);
        for &(y, u) in samples[..samples.len().min(capacity)].iter().rev() {
            r.push(y, u);
        }
        r
    }

    /// Changes the capacity, keeping the newest samples.
    fn resize(&mut self, capacity: usize) {
        if capacity != self.ring.len() {
            let samples: Vec<_> = self.iter_newest_first().collect();
            *self = RecentData::from_newest_first(capacity, &samples);
        }
    }

    /// The samples (y, u), newest first.
    fn iter_newest_first(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        let n = self.ring.len();
        (0..self.len).map(move |k| self.ring[(self.head + n - k) % n])
    }

    /// y and u, newest first, in the preallocated scratch vectors.
    fn newest_first(&mut self) -> (&[f64], &[f64]) {
        let (mut y, mut u) = (std::mem::take(&mut self.y), std::mem::take(&mut self.u));
        y.clear();
        u.clear();
        for (yk, uk) in self.iter_newest_first() {
            y.push(yk);
            u.push(uk);
        }
        (self.y, self.u) = (y, u);
        (&self.y, &self.u)
    }
}

impl ModGpc {
    /// A controller at rest. `mod_config` = `None` or disabled keeps the order.
    pub fn new(cfg: AdaptiveGpcConfig, mod_config: Option<ModConfig>) -> Result<Self> {
        check_combinations(&cfg, mod_config.as_ref())?;
        let mod_order = mod_config
            .filter(|m| m.enabled)
            .map(|m| ModOrder::new(m, cfg.h, cfg.estimator.order))
            .transpose()?;
        let configured_b_extra = cfg.estimator.b_extra;
        let recent = match &mod_order {
            Some(m) => RecentData::with_capacity(RecentData::capacity_for(
                m.config(),
                configured_b_extra,
                largest_delay(&cfg),
            )),
            None => RecentData::default(),
        };
        Ok(ModGpc {
            controller: AdaptiveGpc::new(cfg)?,
            mod_order,
            recent,
            previous_tracking: (f64::INFINITY, false),
            configured_b_extra,
            deferred_order: None,
        })
    }

    /// The adaptive controller.
    pub fn controller(&self) -> &AdaptiveGpc {
        &self.controller
    }

    /// The adaptive controller, for scheduled order changes or an order
    /// selector's estimator swap.
    pub fn controller_mut(&mut self) -> &mut AdaptiveGpc {
        &mut self.controller
    }

    /// MOD, if it acts.
    pub fn mod_order(&self) -> Option<&ModOrder> {
        self.mod_order.as_ref()
    }

    /// The measurement-noise σ MOD's decisions stand on
    /// ([`ModOrder::noise_std`]: told, or estimated on line), 0 without
    /// MOD or before its first estimate.
    pub fn noise_level(&self) -> f64 {
        self.mod_order.as_ref().map_or(0.0, |m| m.noise_std())
    }

    /// Changes the tuning between samples (see [`AdaptiveGpc::retune`] and
    /// [`ModOrder::set_config`]); nothing changes if either is rejected.
    pub fn retune(&mut self, cfg: AdaptiveGpcConfig, mod_config: Option<ModConfig>) -> Result<()> {
        check_combinations(&cfg, mod_config.as_ref())?;
        if let (Some(m), Some(cfg)) = (self.mod_order.as_ref(), mod_config) {
            let mut probe = m.clone();
            probe.set_config(cfg)?;
        }
        let mut probe = self.controller.clone();
        probe.retune(cfg)?;
        self.controller = probe;
        if let (Some(m), Some(cfg)) = (self.mod_order.as_mut(), mod_config) {
            m.set_config(cfg)?;
            if cfg.refit_window == 0
                && self.controller.config().estimator.b_extra > self.configured_b_extra
            {
                // No look-ahead time comes without a window: the extension
                // taken for an open dead time ends here.
                self.controller.set_b_extra(self.configured_b_extra)?;
            }
            // An extended B in use keeps its row until it ends.
            self.recent.resize(RecentData::capacity_for(
                &cfg,
                self.extra_rows(),
                largest_delay(self.controller.config()),
            ));
        }
        Ok(())
    }

    /// One sample at absolute time `t` (for MOD's log) with measurement `y`,
    /// setpoint `w_now` and future setpoints `w_future` (see
    /// [`AdaptiveGpc::step`]).
    pub fn step(&mut self, t: f64, y: f64, w_now: f64, w_future: &[f64]) -> Result<ModGpcStep> {
        let probing = self.controller.probing().phase() == Phase::Probing;
        if let Some(m) = &self.mod_order {
            // Probing's hand-over under noise stands on MOD's noise level;
            // only a probing loop reads it (a loop in control hands back on
            // its gain alone).
            if probing {
                self.controller.set_noise_std(m.noise_std());
            }
        }
        let control = self.controller.step(y, w_now, w_future)?;
        if probing && control.phase == Phase::Control {
            if let Some(m) = self.mod_order.as_mut() {
                m.hand_over();
            }
        }
        let mut change = None;
        let mut delay_change = control.delay_move.map(|m| OrderChange {
            t,
            from: m.from,
            to: m.to,
            reason: format!("dead time (the prior's check): {m}"),
        });
        let mut b_extra_change = None;
        let mut modelling = Modelling::Undecided;
        let extra_rows = self.extra_rows();
        if let Some(m) = self.mod_order.as_mut() {
            let (y_est, u_est) = self.controller.estimator_sample();
            self.recent.push(y_est, u_est);
            let limits = self.controller.config();
            let at_limit = control.u >= limits.u_max || control.u <= limits.u_min;
            let deviation = (w_now - y).abs();
            let (previous_deviation, previously_at_limit) = self.previous_tracking;
            self.previous_tracking = (deviation, at_limit);
            let input = LoopSample {
                input_saturated: at_limit,
                running_away: at_limit && previously_at_limit && deviation > previous_deviation,
            };
            // The rows whose regressor is complete behind the dead time in use.
            let buffered = self
                .recent
                .len
                .saturating_sub(extra_rows + self.controller.delay());
            if let Some(rows) = m.noise_estimate_due(buffered) {
                estimate_noise(&self.controller, &mut self.recent, m, rows)?;
            }
            if m.noise_std() > 0.0 {
                m.set_estimated_a(self.controller.estimator().a());
            }
            m.observe_setpoint(w_now);
            change = m.step_with_input(t, control.error, input);
            if change.is_none() && m.structure_check_due() {
                change = check_structure(&self.controller, m, t)?;
            }
            if delay_change.is_some() {
                // The epoch's cost holds the wrong dead time's errors.
                m.restart_epoch();
            } else if change.is_none() {
                let spare = m.config().delay_max.max(self.controller.delay()) + extra_rows;
                if let Some(rows) = m.lookahead_window(self.recent.len.saturating_sub(spare)) {
                    let tests = m.lookahead_applies();
                    if tests || self.controller.config().estimator.b_extra > 0 {
                        let found =
                            look_ahead(&mut self.controller, &mut self.recent, m, t, rows, tests)?;
                        (change, b_extra_change, delay_change) = found;
                    }
                }
            }
            modelling = m.modelling();
            let window = m.config().refit_window;
            if let Some(c) = change.as_mut() {
                execute_change(
                    &mut self.controller,
                    &mut self.recent,
                    &mut self.deferred_order,
                    m,
                    c,
                )?;
            } else if let Some(to) = self.deferred_order {
                if window == 0 {
                    // A retune turned the refit off: the thesis's change.
                    self.deferred_order = None;
                    self.controller.set_order(to)?;
                } else if self.recent.len.min(window) >= refit_rows(to, window) {
                    self.deferred_order = None;
                    refit_over_recent(&mut self.controller, &mut self.recent, m, to)?;
                }
            }
        }
        let open = self.controller.end_delay_check_if_order_changed();
        if let Some(m) = self
            .mod_order
            .as_ref()
            .filter(|_| open && b_extra_change.is_none())
        {
            b_extra_change = extend_b_for_open_delay(&mut self.controller, m, t)?;
        }
        Ok(ModGpcStep {
            control,
            change: change.map(Box::new),
            modelling,
            delay_change: delay_change.map(Box::new),
            b_extra_change: b_extra_change.map(Box::new),
        })
    }

    /// Rows of the recent window the windows' fits leave for B's extra
    /// coefficients: the configured ones, or those the estimator carries now.
    fn extra_rows(&self) -> usize {
        self.configured_b_extra
            .max(self.controller.config().estimator.b_extra)
    }
}

/// MOD's on-line noise estimate ([`ModOrder::noise_estimate_due`]): the
/// order-n_max fit's loss over the newest `rows` recent samples at the
/// dead time and extra B coefficients in use. Cold: every
/// [`NOISE_ESTIMATE_WINDOWS`](crate::order::machine::NOISE_ESTIMATE_WINDOWS)
/// refit windows.
#[cold]
#[inline(never)]
fn estimate_noise(
    controller: &AdaptiveGpc,
    recent: &mut RecentData,
    mod_order: &mut ModOrder,
    rows: usize,
) -> Result<()> {
    let b_extra = controller.config().estimator.b_extra;
    let (ys, us) = recent.newest_first();
    let d = controller.delay();
    let n_max = mod_order.config().n_max;
    let v = arx_loss_extended(ys, &us[d..], n_max, b_extra, rows)?.loss;
    mod_order.set_noise_estimate(v, rows);
    Ok(())
}

/// MOD's over-parametrisation check on the estimate's near pole–zero
/// cancellations ([`ModOrder::structure_check_due`]). Cold: once per epoch.
#[cold]
#[inline(never)]
fn check_structure(
    controller: &AdaptiveGpc,
    mod_order: &mut ModOrder,
    t: f64,
) -> Result<Option<OrderChange>> {
    let est = controller.estimator();
    let mut a = Vec::with_capacity(est.order() + 1);
    a.push(1.0);
    a.extend_from_slice(est.a());
    let pairs = crate::control::poles::near_cancellations(
        &a,
        est.b(),
        mod_order.config().cancellation_tolerance,
    )?;
    let closest = pairs.first().map_or(f64::INFINITY, |p| p.distance);
    Ok(mod_order.structure(t, pairs.len(), closest))
}

/// The epoch's look-ahead over the newest `rows` recent samples
/// ([`ModOrder::lookahead_window`]): the start-up extended B ends, and with
/// `tests` ([`ModOrder::lookahead_applies`]) the dead time is searched and
/// MOD's window tests run. Returns the order change, the change of B's
/// extra coefficients and the dead-time change, each if any. Cold: once
/// per epoch.
#[cold]
#[inline(never)]
fn look_ahead(
    controller: &mut AdaptiveGpc,
    recent: &mut RecentData,
    mod_order: &mut ModOrder,
    t: f64,
    rows: usize,
    tests: bool,
) -> Result<(
    Option<OrderChange>,
    Option<OrderChange>,
    Option<OrderChange>,
)> {
    let (ys, us) = recent.newest_first();
    // The window fits from here on are nb = na's.
    let b_extra_change = end_extended_b(controller, mod_order, ys, us)?.map(|from| OrderChange {
        t,
        from,
        to: 0,
        reason: if tests {
            "MOD's first look-ahead: its fits and decisions are those of nb = na"
        } else {
            "the epoch's look-ahead time (the look-ahead itself idle at this order or \
             ratio): the model is nb = na's from here on"
        }
        .into(),
    });
    if !tests {
        return Ok((None, b_extra_change, None));
    }
    let delay_change = search_delay(controller, mod_order, t, ys, us, rows)?;
    let d = controller.delay();
    let n_max = mod_order.config().n_max;
    // Built at the first output-error fit the test asks for.
    let mut window: Option<OutputErrorWindow> = None;
    let change = mod_order.lookahead(
        t,
        rows,
        &mut |k| Ok(arx_loss(ys, &us[d..], k, rows)?.loss),
        &mut |k| {
            if window.is_none() {
                window = Some(OutputErrorWindow::new(ys, &us[d..], rows, n_max)?);
            }
            window.as_ref().map_or(Ok(f64::INFINITY), |w| w.loss(k))
        },
    )?;
    Ok((change, b_extra_change, delay_change))
}

/// Executes MOD's order change `c`: nothing if it returns to the order a
/// deferral kept; deferred ([`defers_the_refit`]) before MOD's first noise
/// estimate on too few rows (its reason says so); else refitted over the
/// window, or, with a noise level known and under 4 rows per parameter of
/// the new order, the thesis's change. Cold: once per change.
#[cold]
#[inline(never)]
fn execute_change(
    controller: &mut AdaptiveGpc,
    recent: &mut RecentData,
    deferred_order: &mut Option<usize>,
    mod_order: &ModOrder,
    c: &mut OrderChange,
) -> Result<()> {
    let m = mod_order;
    let window = m.config().refit_window;
    let rows = recent.len.min(window);
    let current = controller.order();
    *deferred_order = None;
    let defer = m.config().defer_refit && m.config().noise_estimate && m.noise_std() == 0.0;
    if c.to == current {
        // MOD returns to the order a deferral kept: nothing to change.
    } else if window > 0 && defer && defers_the_refit(current, c.to, rows, window) {
        *deferred_order = Some(c.to);
        c.reason.push_str(&format!(
            "; the estimator keeps order {current} until the last {} samples determine order {}",
            refit_rows(c.to, window),
            c.to
        ));
    } else {
        // With a noise level known, a fit from P₀ over fewer samples than
        // twice the new parameter count amplifies the noise: then keep what
        // the estimator has learnt instead (the thesis's change).
        let enough = m.noise_std() == 0.0 || rows >= 4 * c.to;
        if window > 0 && enough {
            refit_over_recent(controller, recent, m, c.to)?;
        } else {
            controller.set_order(c.to)?;
        }
    }
    // The trace's J restarts at each change; MOD keeps its own epoch cost.
    controller.reset_cost();
    Ok(())
}

/// Clarke's extended B for a dead time the prior's check left open at an
/// order change ([`AdaptiveGpc::end_delay_check_if_order_changed`],
/// [`ModConfig::open_delay_extension`]): after the change's refit, B̂
/// takes one coefficient more, b̂ = 0 with P₀, and keeps it until MOD's
/// first look-ahead ([`end_extended_b`]). Returns the change to log.
#[cold]
fn extend_b_for_open_delay(
    controller: &mut AdaptiveGpc,
    mod_order: &ModOrder,
    t: f64,
) -> Result<Option<OrderChange>> {
    // Without a refit window no look-ahead time comes to end it.
    let m = mod_order.config();
    if !m.open_delay_extension || m.refit_window == 0 || controller.config().estimator.b_extra > 0 {
        return Ok(None);
    }
    controller.set_b_extra(1)?;
    Ok(Some(OrderChange {
        t,
        from: 0,
        to: 1,
        reason: "the prior's dead-time check ended at MOD's order change with a longer \
                 dead time predicting better: B̂ carries one coefficient more until MOD's \
                 first look-ahead"
            .into(),
    }))
}

/// The executed order change: `order` re-estimated over MOD's refit
/// window of the recent samples, at the dead time in use. Cold: it runs
/// once per order change, out of line from the per-sample step.
#[cold]
fn refit_over_recent(
    controller: &mut AdaptiveGpc,
    recent: &mut RecentData,
    mod_order: &ModOrder,
    order: usize,
) -> Result<()> {
    let (ys, us) = recent.newest_first();
    let d = controller.delay();
    controller.set_order_refit(
        order,
        ys,
        &us[d.min(us.len())..],
        mod_order.config().refit_window,
        mod_order.refit_p0_factor(),
    )
}

/// The longest dead time the controller can come to use: its configured one
/// and the prior's dead-time check's [`SPAN`](crate::control::delay_check::SPAN) beyond it.
fn largest_delay(cfg: &AdaptiveGpcConfig) -> usize {
    cfg.delay + crate::control::delay_check::SPAN
}

/// A delay search's range must hold the configured delay, and MOD's
/// window fits at n_max must have rows to spare for the extra B
/// coefficients (the look-ahead judges 4·n_max rows, 2·n_max + `b_extra`
/// parameters).
fn check_combinations(cfg: &AdaptiveGpcConfig, m: Option<&ModConfig>) -> Result<()> {
    let b_extra = cfg.estimator.b_extra;
    if let Some(m) = m.filter(|m| m.enabled && b_extra > 0 && 2 * m.n_max <= b_extra) {
        return Err(crate::error::Error::invalid(
            "estimator.b_extra",
            b_extra,
            format!("must be < 2·mod.n_max = {}", 2 * m.n_max),
        ));
    }
    match m {
        Some(m) if m.delay_max > 0 && m.delay_max < cfg.delay => Err(crate::error::Error::invalid(
            "mod.delay_max",
            m.delay_max,
            format!("must be 0 (no search) or ≥ estimator.delay = {}", cfg.delay),
        )),
        _ => Ok(()),
    }
}

/// The start-up extended B ([`RlsConfig::b_extra`], configured or taken
/// when the prior's dead-time check is left open) ends at MOD's first
/// look-ahead, before its fits: nb returns to na, and the model is
/// re-estimated over the window at the current order and dead time (which
/// MOD's delay search, [`ModConfig::delay_max`], judges from then on).
///
/// [`RlsConfig::b_extra`]: crate::estimate::rls::RlsConfig::b_extra
fn end_extended_b(
    controller: &mut AdaptiveGpc,
    mod_order: &ModOrder,
    ys: &[f64],
    us: &[f64],
) -> Result<Option<usize>> {
    let from = controller.config().estimator.b_extra;
    if from == 0 {
        return Ok(None);
    }
    controller.set_b_extra(0)?;
    let m = mod_order.config();
    if m.refit_window > 0 {
        let (n, d) = (controller.order(), controller.delay());
        controller.set_order_refit(n, ys, &us[d..], m.refit_window, mod_order.refit_p0_factor())?;
    }
    Ok(Some(from))
}

/// The on-line delay estimate ([`ModConfig::delay_max`]): the current
/// order fitted over the last `rows` samples (`ys`, `us` newest first) for
/// each delay from the configured one to `delay_max`; the best becomes the
/// controller's when its loss is below `lookahead_ratio` × the current
/// delay's, and the model is re-estimated over the window with it.
fn search_delay(
    controller: &mut AdaptiveGpc,
    mod_order: &ModOrder,
    t: f64,
    ys: &[f64],
    us: &[f64],
    rows: usize,
) -> Result<Option<OrderChange>> {
    let m = mod_order.config();
    let lowest = controller.config().delay;
    if m.delay_max <= lowest || m.lookahead_ratio == 0.0 {
        return Ok(None);
    }
    let n = controller.order();
    let current = controller.delay();
    let loss = |d: usize| -> Result<f64> { Ok(arx_loss(ys, &us[d..], n, rows)?.loss) };
    let v_current = loss(current)?;
    let mut best = (current, v_current);
    for d in lowest..=m.delay_max {
        if d != current {
            let v = loss(d)?;
            if v < best.1 {
                best = (d, v);
            }
        }
    }
    if best.0 == current || !(best.1 < m.lookahead_ratio * v_current) {
        return Ok(None);
    }
    controller.set_delay(best.0)?;
    if m.refit_window > 0 {
        controller.set_order_refit(
            n,
            ys,
            &us[best.0..],
            m.refit_window,
            mod_order.refit_p0_factor(),
        )?;
    }
    Ok(Some(OrderChange {
        t,
        from: current,
        to: best.0,
        reason: format!(
            "dead time (least squares over the last {rows} samples at order {n}): V(d = {}) = {:.3e} < {:e}·V(d = {current}) = {v_current:.3e}",
            best.0, best.1, m.lookahead_ratio
        ),
    }))
}

impl Save for ModGpc {
    fn save(&self, w: &mut SnapshotWriter) {
        self.controller.save(w);
        w.bool(self.mod_order.is_some());
        if let Some(m) = &self.mod_order {
            m.save(w);
            let (y, u): (Vec<f64>, Vec<f64>) = self.recent.iter_newest_first().unzip();
            w.f64s(&y);
            w.f64s(&u);
            w.f64(self.previous_tracking.0);
            w.bool(self.previous_tracking.1);
            w.opt_usize(self.deferred_order);
        }
    }
}

impl Restore for ModGpc {
    fn restore(&mut self, r: &mut SnapshotReader<'_>) -> Result<()> {
        self.controller.restore(r)?;
        let b_extra = self.controller.config().estimator.b_extra;
        let configured = self.configured_b_extra;
        // B's extra coefficients are the configured ones until MOD ends
        // them, or the one an open dead-time check takes (whether that is
        // still switched on is a tuning, which may have changed since).
        let reachable = b_extra == configured
            || (self.mod_order.is_some() && (b_extra == 0 || (b_extra == 1 && configured == 0)));
        if !reachable {
            return Err(crate::error::Error::invalid(
                "snapshot.estimator.b_extra",
                b_extra,
                format!("is not one this controller can reach (configured: {configured})"),
            ));
        }
        let has_mod = r.bool()?;
        match (&mut self.mod_order, has_mod) {
            (Some(m), true) => {
                m.restore(r)?;
                let (y, u) = (r.f64s()?, r.f64s()?);
                if y.len() != u.len() || y.len() > self.recent.ring.len() {
                    return Err(crate::error::Error::invalid(
                        "snapshot.mod.recent_data",
                        y.len(),
                        format!(
                            "must be at most {} samples, y and u alike",
                            self.recent.ring.len()
                        ),
                    ));
                }
                let samples: Vec<_> = y.into_iter().zip(u).collect();
                let deviation = r.f64()?;
                let at_limit = r.bool()?;
                let deferred = r.opt_usize()?;
                let (n_min, n_max) = (m.config().n_min, m.config().n_max);
                if let Some(order) = deferred.filter(|o| !(n_min..=n_max).contains(o)) {
                    return Err(crate::error::Error::invalid(
                        "snapshot.mod.deferred_order",
                        order,
                        format!("must lie in [{n_min}, {n_max}]"),
                    ));
                }
                self.recent = RecentData::from_newest_first(self.recent.ring.len(), &samples);
                self.previous_tracking = (deviation, at_limit);
                self.deferred_order = deferred;
                Ok(())
            }
            (None, false) => Ok(()),
            _ => Err(crate::error::Error::invalid(
                "snapshot.mod",
                has_mod,
                "MOD on/off differs from this controller's configuration",
            )),
        }
    }
}
