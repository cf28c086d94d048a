//! Closed-loop simulation: a plant, one adaptive GPC loop per controlled
//! output, setpoint profiles, optional measurement noise. No I/O: the run
//! returns its records and summary; shells write them.
//!
//! Per sample t = k·h: the plant's outputs y(t) (+ noise) go to each
//! controller, which returns u(t); u(t) is held over [t, t + h) (ZOH). With
//! [`Exchange::Delayed`] the plant instead receives the input computed one
//! sample earlier — the semantics of a co-simulation master that steps every
//! FMU and only then exchanges values.

use crate::adaptive::{AdaptiveGpcConfig, ControlStep};
use crate::error::{finite, positive, Error, Result};
use crate::mod_gpc::ModGpc;
use crate::mod_order::{ModConfig, ModOrder, OrderChange};
use crate::plant::flexible_link::{FlexibleLink, FlexibleLinkConfig};
use crate::plant::hydraulic_arm::{HydraulicArm, HydraulicArmConfig};
use crate::plant::hydraulic_linear::{HydraulicLinearParameters, Link};
use crate::plant::Plant;
use crate::poles::{closed_loop_poles, Pole};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;

/// A setpoint profile w(t).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Setpoint {
    /// offset ± amplitude, starting high, switching every half period.
    Square {
        /// Half peak-to-peak.
        amplitude: f64,
        /// Period \[s\].
        period: f64,
        /// Mean level.
        offset: f64,
    },
    /// offset until `start`, then offset + amplitude.
    Step {
        /// Step height.
        amplitude: f64,
        /// Step time \[s\].
        start: f64,
        /// Level before the step.
        offset: f64,
    },
}

impl Setpoint {
    /// w(t).
    pub fn at(&self, t: f64) -> f64 {
        match *self {
            Setpoint::Square {
                amplitude,
                period,
                offset,
            } => {
                let phase = (t / period + 1e-9).fract();
                offset + if phase < 0.5 { amplitude } else { -amplitude }
            }
            Setpoint::Step {
                amplitude,
                start,
                offset,
            } => offset + if t + 1e-9 >= start { amplitude } else { 0.0 },
        }
    }

    /// The largest |w| the profile reaches.
    pub fn peak(&self) -> f64 {
        match *self {
            Setpoint::Square {
                amplitude, offset, ..
            } => offset.abs() + amplitude.abs(),
            Setpoint::Step {
                amplitude, offset, ..
            } => offset.abs().max((offset + amplitude).abs()),
        }
    }

    /// Checks the profile.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        match *self {
            Setpoint::Square {
                amplitude,
                period,
                offset,
            } => {
                finite(&format!("{prefix}.amplitude"), amplitude)?;
                positive(&format!("{prefix}.period"), period)?;
                finite(&format!("{prefix}.offset"), offset)?;
            }
            Setpoint::Step {
                amplitude,
                start,
                offset,
            } => {
                finite(&format!("{prefix}.amplitude"), amplitude)?;
                finite(&format!("{prefix}.start"), start)?;
                finite(&format!("{prefix}.offset"), offset)?;
            }
        }
        Ok(())
    }
}

/// The plant of a closed loop.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum PlantSpec {
    /// Flexible link, one loop τ → y_tip.
    FlexibleLink {
        /// Link configuration.
        link: FlexibleLinkConfig,
        /// Sample period \[s\].
        h: f64,
        /// The plant's order changes during the run (a mode appears).
        #[serde(skip_serializing_if = "Option::is_none")]
        mode_change: Option<crate::plant::flexible_link::ModeChange>,
    },
    /// Two-link hydraulic arm, loops x_v1 → θ₁ and x_v2 → θ₂.
    HydraulicArm {
        /// Arm configuration (its `h` is the sample period).
        arm: HydraulicArmConfig,
    },
    /// An ARX model with a replayed disturbance: a logged machine's twin.
    ArxTwin {
        /// The twin.
        twin: crate::plant::arx_twin::ArxTwinConfig,
    },
}

impl PlantSpec {
    /// Sample period.
    pub fn h(&self) -> f64 {
        match self {
            PlantSpec::FlexibleLink { h, .. } => *h,
            PlantSpec::HydraulicArm { arm } => arm.h,
            PlantSpec::ArxTwin { twin } => twin.model.h,
        }
    }

    /// Number of control loops the plant takes.
    pub fn loops(&self) -> usize {
        match self {
            PlantSpec::FlexibleLink { .. } => 1,
            PlantSpec::HydraulicArm { .. } => 2,
            PlantSpec::ArxTwin { .. } => 1,
        }
    }

    /// The order of the ARX model each loop's input–output pair follows
    /// (after any mode change): the flexible link 2 + 2·modes; a hydraulic
    /// joint 3 (5 with servovalve dynamics) plus its transport delay in
    /// samples; the ARX twin its model's order. The order a correct MOD
    /// should end at.
    pub fn loop_orders(&self) -> Vec<usize> {
        match self {
            PlantSpec::FlexibleLink {
                link, mode_change, ..
            } => vec![2 + 2 * mode_change.map_or(link.modes, |c| c.modes)],
            PlantSpec::HydraulicArm { arm } => {
                let joint = if arm.servo_valve.is_some() { 5 } else { 3 };
                vec![joint + arm.delay_steps; 2]
            }
            PlantSpec::ArxTwin { twin } => vec![twin.model.order()],
        }
    }

    /// [`loop_orders`](Self::loop_orders) less the pole–zero pairs of each
    /// loop's sampled model closer than `tolerance` in the z plane
    /// ([`near_cancellations`](crate::poles::near_cancellations)): the order
    /// the input–output data can show. Computed for the flexible link (its
    /// exact ZOH model); the hydraulic arm and the ARX twin give their
    /// [`loop_orders`](Self::loop_orders).
    pub fn loop_io_orders(&self, tolerance: f64) -> Result<Vec<usize>> {
        match self {
            PlantSpec::FlexibleLink {
                link,
                h,
                mode_change,
            } => {
                let arx = FlexibleLinkConfig {
                    modes: mode_change.map_or(link.modes, |c| c.modes),
                    ..link.clone()
                }
                .model()?
                .arx(*h)?;
                let cancelled = crate::poles::near_cancellations(&arx.a, &arx.b, tolerance)?.len();
                Ok(vec![arx.order() - cancelled])
            }
            _ => Ok(self.loop_orders()),
        }
    }

    fn build(&self) -> Result<Box<dyn Plant>> {
        Ok(match self {
            PlantSpec::FlexibleLink {
                link,
                h,
                mode_change: None,
            } => Box::new(FlexibleLink::new(link, *h)?),
            PlantSpec::FlexibleLink {
                link,
                h,
                mode_change: Some(change),
            } => Box::new(crate::plant::flexible_link::ModeChangingLink::new(
                link, *h, *change,
            )?),
            PlantSpec::HydraulicArm { arm } => Box::new(HydraulicArm::new(arm.clone())?),
            PlantSpec::ArxTwin { twin } => {
                Box::new(crate::plant::arx_twin::ArxTwin::new(twin.clone())?)
            }
        })
    }
}

/// A scheduled on-line order change of one loop's estimator (thesis 3.3.4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OrderSwitch {
    /// Time \[s\].
    pub at: f64,
    /// New order.
    pub order: usize,
}

/// One control loop.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopSpec {
    /// The adaptive controller.
    pub controller: AdaptiveGpcConfig,
    /// Its setpoint.
    pub setpoint: Setpoint,
    /// Whether GPC sees the future setpoints w(t+j) (true) or holds w(t).
    pub preview: bool,
    /// Time-triggered order changes.
    pub order_switches: Vec<OrderSwitch>,
    /// Where the estimator's initial θ₀ comes from (unless
    /// `controller.estimator.theta0` is set).
    pub init: EstimatorInit,
    /// On-line model order determination; `None` (or disabled) keeps the order.
    pub mod_config: Option<ModConfig>,
    /// A criterion-based order selector over an RLS bank of orders
    /// `[n_min, n_max]` (thesis 2.5/6.2 comparison methods): each sample the
    /// controller uses the bank member minimising the criterion. Exclusive
    /// with `mod_config`.
    pub selector: Option<OrderSelector>,
    /// Plant input = controller output × `input_scale` (e.g. 0.01 when the
    /// controller works in the thesis's cm of spool and the plant in m: the
    /// thesis's λ is tied to its units). Default 1.
    pub input_scale: f64,
}

/// What computes the candidate orders' losses for an [`OrderSelector`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SelectorEngine {
    /// A bank of RLS estimators, one per order; the controller switches to
    /// the estimator (θ and P) of the order picked. Default.
    #[default]
    Bank,
    /// One Niu–Fisher augmented-UD recursion for all orders; the controller
    /// resizes its own estimator to the order picked (AUD's order-k model
    /// lags by n_max − k samples, so it only decides the order). No
    /// decision before 2·n_max + 1 samples (the largest order's
    /// least-squares problem is underdetermined before). PLS needs a-priori
    /// errors, which AUD has not: AIC, BIC or FPE only.
    Aud,
}

/// A criterion-based order selector (the methods MOD is compared with).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OrderSelector {
    /// PLS, AIC, BIC or FPE.
    pub criterion: crate::order_criteria::Criterion,
    /// RLS bank or AUD.
    pub engine: SelectorEngine,
    /// Smallest candidate order.
    pub n_min: usize,
    /// Largest candidate order.
    pub n_max: usize,
    /// Samples between two evaluations of the criterion (≥ 1).
    pub every: usize,
}

/// Initial parameter estimate θ₀ of a loop's estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EstimatorInit {
    /// θ₀ = 0 (GPC cannot move until b is estimated non-zero: needs excitation).
    #[default]
    Zero,
    /// The sampled model of the plant family at the estimator's order, as the
    /// thesis initialises its estimators (3.3.1, 4.3.3): for the flexible
    /// link the ARX of the link with order/2 − 1 modes (same source and
    /// damping), for the hydraulic arm the linearised joint model (eq. 4.21,
    /// physics, this loop's joint), both padded with zeros or truncated to
    /// the estimator's order, b multiplied by the loop's `input_scale`.
    PlantFamily,
}

/// θ₀ for loop `index` of `plant` under `init`, or `None` for zeros.
pub fn initial_theta(
    plant: &PlantSpec,
    index: usize,
    order: usize,
    init: EstimatorInit,
    input_scale: f64,
) -> Result<Option<Vec<f64>>> {
    if init == EstimatorInit::Zero {
        return Ok(None);
    }
    let arx = match plant {
        PlantSpec::FlexibleLink { link, h, .. } => {
            let modes = (order / 2)
                .saturating_sub(1)
                .min(crate::plant::flexible_link::MAX_MODES);
            FlexibleLinkConfig {
                modes,
                ..link.clone()
            }
            .model()?
            .arx(*h)?
        }
        PlantSpec::HydraulicArm { arm } => {
            let joint = if index == 0 { Link::One } else { Link::Two };
            HydraulicLinearParameters::physics(joint).arx(arm.h)?
        }
        PlantSpec::ArxTwin { twin } => twin.model.clone(),
    };
    let mut theta = vec![0.0; 2 * order];
    for i in 0..arx.order().min(order) {
        theta[i] = arx.a[i + 1];
        theta[order + i] = arx.b[i] * input_scale;
    }
    Ok(Some(theta))
}

/// Measurement noise added to every controlled output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Noise {
    /// Standard deviation (output units).
    pub std: f64,
    /// Seed of the ChaCha8 generator.
    pub seed: u64,
}

/// When the controller's input reaches the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Exchange {
    /// u(t) acts over [t, t + h). Default.
    #[default]
    Immediate,
    /// u(t) acts over [t + h, t + 2h): a co-simulation master's
    /// "step all, then exchange" order.
    Delayed,
}

/// A closed-loop run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClosedLoopConfig {
    /// The plant.
    pub plant: PlantSpec,
    /// One loop per plant input (1 for the link, 2 for the arm).
    pub loops: Vec<LoopSpec>,
    /// Duration \[s\].
    pub duration: f64,
    /// Optional measurement noise.
    pub noise: Option<Noise>,
    /// Diverged when |y| exceeds this many times the setpoint peak (or is not
    /// finite). Default in scenarios: 10.
    pub divergence_factor: f64,
    /// Input/output exchange order.
    pub exchange: Exchange,
}

impl ClosedLoopConfig {
    /// Checks the whole configuration.
    pub fn validate(&self) -> Result<()> {
        positive("duration", self.duration)?;
        positive("divergence_factor", self.divergence_factor)?;
        if self.loops.len() != self.plant.loops() {
            return Err(Error::invalid(
                "loops",
                self.loops.len(),
                format!("this plant needs {}", self.plant.loops()),
            ));
        }
        for (i, l) in self.loops.iter().enumerate() {
            l.controller.validate()?;
            if (l.controller.h - self.plant.h()).abs() > 1e-12 * self.plant.h() {
                return Err(Error::invalid(
                    "gpc.h",
                    l.controller.h,
                    format!("must equal the plant's sample period {}", self.plant.h()),
                ));
            }
            l.setpoint.validate(&format!("setpoint{}", i + 1))?;
            if l.selector.is_some() && l.mod_config.is_some() {
                return Err(Error::invalid(
                    "selector",
                    "mod + criterion",
                    "a loop has either MOD or a criterion selector",
                ));
            }
            if let Some(sel) = l.selector {
                if sel.engine == SelectorEngine::Aud
                    && sel.criterion == crate::order_criteria::Criterion::Pls
                {
                    return Err(Error::invalid(
                        "selector",
                        "aud + pls",
                        "AUD has no a-priori errors: use AIC, BIC or FPE with it",
                    ));
                }
                if sel.n_min == 0 || sel.n_min > sel.n_max || sel.every == 0 {
                    return Err(Error::invalid(
                        "selector",
                        format!("{}..{} every {}", sel.n_min, sel.n_max, sel.every),
                        "need 1 ≤ n_min ≤ n_max and every ≥ 1",
                    ));
                }
            }
            if let Some(m) = l.mod_config {
                m.validate()?;
                ModOrder::new(m, l.controller.h, l.controller.estimator.order)?;
            }
            positive("input_scale", l.input_scale)?;
        }
        if let Some(n) = self.noise {
            crate::error::non_negative("noise.std", n.std)?;
        }
        Ok(())
    }
}

/// One loop at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LoopRecord {
    /// Time \[s\].
    pub t: f64,
    /// Setpoint w(t).
    pub w: f64,
    /// Measured output y(t) (with noise).
    pub y: f64,
    /// Controller's step.
    #[serde(flatten)]
    pub control: ControlStep,
}

/// Per-loop summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopSummary {
    /// RMS of w − y over the last 2 s simulated.
    pub rms_error_last_2s: f64,
    /// max |w − y| over the run.
    pub max_abs_error: f64,
    /// Largest overshoot past a setpoint step, relative to the step (0 = none).
    pub overshoot: f64,
    /// Final model order.
    pub final_order: usize,
    /// Final estimator cost J.
    pub final_j: f64,
    /// Accumulated GPC cost.
    pub gpc_cost_total: f64,
    /// Nominal closed-loop poles of the final model with the final GPC law.
    pub poles: Vec<Pole>,
    /// Order changes made by MOD, in time order.
    pub order_changes: Vec<OrderChange>,
    /// Time of the last MOD order change \[s\], if any.
    pub time_to_last_order_change: Option<f64>,
    /// Wall time of the criterion selector per sample \[µs\] (0 without one).
    pub selector_us_per_step: f64,
}

/// What a run produced.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// |y| beyond `divergence_factor` × setpoint peak, or non-finite, at some sample.
    pub diverged: bool,
    /// Time of divergence.
    pub diverged_at: Option<f64>,
    /// Why the run stopped early: the bound that was crossed, or the
    /// numerical failure (e.g. the estimator's covariance overflowing).
    pub stop_reason: Option<String>,
    /// Samples simulated.
    pub steps: usize,
    /// Worst loop's RMS tracking error over the last 2 s.
    pub rms_error_last_2s: f64,
    /// Worst loop's max |w − y|.
    pub max_abs_error: f64,
    /// Loop 1's final order.
    pub final_order: usize,
    /// Per loop.
    pub loops: Vec<LoopSummary>,
}

/// Records of every loop at every sample, and the summary.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// `records[k][i]`: loop i at sample k.
    pub records: Vec<Vec<LoopRecord>>,
    /// Summary.
    pub summary: Summary,
}

/// Runs the closed loop.
pub fn simulate(cfg: &ClosedLoopConfig) -> Result<Outcome> {
    cfg.validate()?;
    let mut plant = cfg.plant.build()?;
    let h = cfg.plant.h();
    let mut changes: Vec<Vec<OrderChange>> = vec![vec![]; cfg.loops.len()];
    let mut banks: Vec<Option<SelectorState>> = Vec::with_capacity(cfg.loops.len());
    for (i, l) in cfg.loops.iter().enumerate() {
        banks.push(match l.selector {
            Some(sel) if sel.engine == SelectorEngine::Aud => {
                Some(SelectorState::Aud(crate::aud::Aud::new(
                    sel.n_max,
                    l.controller.estimator.forgetting,
                    l.controller.estimator.p0,
                )?))
            }
            Some(sel) => {
                // Every member starts from its own order's initial model, like the controller.
                let members = (sel.n_min..=sel.n_max)
                    .map(|order| {
                        let theta0 = initial_theta(&cfg.plant, i, order, l.init, l.input_scale)?;
                        crate::rls::Rls::new(crate::rls::RlsConfig {
                            order,
                            theta0,
                            ..l.controller.estimator.clone()
                        })
                    })
                    .collect::<Result<Vec<_>>>()?;
                Some(SelectorState::Bank(
                    crate::order_criteria::RlsBank::from_estimators(
                        sel.n_min,
                        l.controller.estimator.forgetting,
                        members,
                    )?,
                ))
            }
            None => None,
        });
    }
    let mut selector_time = vec![std::time::Duration::ZERO; cfg.loops.len()];
    let mut ctrls = Vec::with_capacity(cfg.loops.len());
    for (i, l) in cfg.loops.iter().enumerate() {
        let mut c = l.controller.clone();
        if c.estimator.theta0.is_none() {
            // θ₀ is in the controller's input units: y = b·(input_scale·u_ctrl).
            c.estimator.theta0 =
                initial_theta(&cfg.plant, i, c.estimator.order, l.init, l.input_scale)?;
        }
        ctrls.push(ModGpc::new(c, l.mod_config)?);
    }
    let n_out = plant.output_names().len();
    let n_in = plant.input_names().len();
    let mut y = vec![0.0; n_out];
    let mut u = vec![0.0; n_in];
    let mut u_next = vec![0.0; n_in];
    let steps = (cfg.duration / h).round() as usize;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(cfg.noise.map_or(0, |n| n.seed));
    let normal = Normal::new(0.0, cfg.noise.map_or(0.0, |n| n.std))
        .map_err(|e| Error::invalid("noise.std", e, "invalid"))?;
    let previews: Vec<usize> = cfg.loops.iter().map(|l| l.controller.max_n2()).collect();
    let mut w_future: Vec<Vec<f64>> = previews.iter().map(|&n| vec![0.0; n]).collect();
    let mut records = Vec::with_capacity(steps);
    let mut diverged_at = None;
    let mut stop_reason = None;
    let peak: Vec<f64> = cfg
        .loops
        .iter()
        .map(|l| l.setpoint.peak().max(1e-12))
        .collect();
    let mut next_switch = vec![0usize; cfg.loops.len()];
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
            let ym = y[i]
                + if cfg.noise.is_some() {
                    normal.sample(&mut rng)
                } else {
                    0.0
                };
            if !ym.is_finite() || ym.abs() > cfg.divergence_factor * peak[i] {
                diverged_at = Some(t);
                stop_reason = Some(format!(
                    "loop {}: |y| = {ym:e} beyond {} × setpoint peak {}",
                    i + 1,
                    cfg.divergence_factor,
                    peak[i]
                ));
                break 'run;
            }
            let sample = match c.step(t, ym, w, &w_future[i]) {
                Ok(s) => s,
                Err(e @ Error::Numerical { .. }) => {
                    diverged_at = Some(t);
                    stop_reason = Some(format!("loop {}: {e}", i + 1));
                    break 'run;
                }
                Err(e) => return Err(e),
            };
            let step = sample.control;
            if let Some(change) = sample.change {
                changes[i].push(change);
            }
            u_next[i] = step.u * l.input_scale;
            if let (Some(state), Some(sel)) = (banks[i].as_mut(), l.selector) {
                let t0 = std::time::Instant::now();
                let current = c.controller().order();
                match state {
                    SelectorState::Bank(bank) => {
                        bank.update(ym, step.u)?;
                        if k % sel.every == 0 {
                            let best = bank.best(sel.criterion);
                            if best != current {
                                let est = bank.estimator(best).cloned().expect("order in the bank");
                                changes[i].push(OrderChange {
                                    t,
                                    from: current,
                                    to: best,
                                    reason: format!("{:?} minimum (RLS bank)", sel.criterion),
                                });
                                c.controller_mut().replace_estimator(est);
                            }
                        }
                    }
                    SelectorState::Aud(aud) => {
                        aud.update(ym, step.u)?;
                        let warm = aud.samples() as usize > 2 * sel.n_max + 1;
                        if warm && k % sel.every == 0 {
                            let criteria =
                                aud_criteria(aud, sel, l.controller.estimator.forgetting)?;
                            let best = crate::order_criteria::best_of(&criteria, sel.criterion);
                            if best != current {
                                changes[i].push(OrderChange {
                                    t,
                                    from: current,
                                    to: best,
                                    reason: format!("{:?} minimum (AUD)", sel.criterion),
                                });
                                c.controller_mut().set_order(best)?;
                            }
                        }
                    }
                }
                selector_time[i] += t0.elapsed();
            }
            row.push(LoopRecord {
                t,
                w,
                y: ym,
                control: step,
            });
        }
        records.push(row);
        match cfg.exchange {
            Exchange::Immediate => u.copy_from_slice(&u_next),
            Exchange::Delayed => {}
        }
        if let Err(e) = plant.step(&u) {
            if matches!(e, Error::Numerical { .. }) {
                diverged_at = Some(t + h);
                stop_reason = Some(format!("plant: {e}"));
                break;
            }
            return Err(e);
        }
        if cfg.exchange == Exchange::Delayed {
            u.copy_from_slice(&u_next);
        }
    }
    let mut summary = summarise(cfg, &records, &ctrls, diverged_at);
    for ((l, ch), st) in summary.loops.iter_mut().zip(changes).zip(selector_time) {
        l.time_to_last_order_change = ch.last().map(|c| c.t);
        l.order_changes = ch;
        l.selector_us_per_step = if records.is_empty() {
            0.0
        } else {
            st.as_secs_f64() * 1e6 / records.len() as f64
        };
    }
    summary.stop_reason = stop_reason;
    Ok(Outcome { records, summary })
}

/// The candidate orders' state for a loop's selector.
enum SelectorState {
    Bank(crate::order_criteria::RlsBank),
    Aud(crate::aud::Aud),
}

/// AIC/BIC/FPE over AUD's losses, with the effective window of forgetting λ.
fn aud_criteria(
    aud: &crate::aud::Aud,
    sel: OrderSelector,
    lambda: f64,
) -> Result<Vec<crate::order_criteria::Criteria>> {
    let t = aud.samples() as f64;
    let n = if lambda < 1.0 {
        (1.0 - lambda.powf(t)) / (1.0 - lambda)
    } else {
        t
    };
    (sel.n_min..=sel.n_max)
        .map(|k| {
            Ok(crate::order_criteria::Criteria::new(
                k,
                f64::NAN,
                aud.loss(k)?,
                n,
            ))
        })
        .collect()
}

fn summarise(
    cfg: &ClosedLoopConfig,
    records: &[Vec<LoopRecord>],
    ctrls: &[ModGpc],
    diverged_at: Option<f64>,
) -> Summary {
    let h = cfg.plant.h();
    let last = ((2.0 / h).round() as usize).min(records.len());
    let loops: Vec<LoopSummary> = (0..cfg.loops.len())
        .map(|i| {
            let series: Vec<&LoopRecord> = records.iter().filter_map(|r| r.get(i)).collect();
            let tail = &series[series.len().saturating_sub(last)..];
            let rms = if tail.is_empty() {
                f64::NAN
            } else {
                (tail.iter().map(|r| (r.w - r.y).powi(2)).sum::<f64>() / tail.len() as f64).sqrt()
            };
            let max_abs_error = series.iter().map(|r| (r.w - r.y).abs()).fold(0.0, f64::max);
            let c = ctrls[i].controller();
            let est = c.estimator();
            let poles = closed_loop_poles(est.a(), est.b(), &c.config().gpc, est.a(), est.b())
                .unwrap_or_default();
            LoopSummary {
                rms_error_last_2s: if diverged_at.is_some() {
                    f64::INFINITY
                } else {
                    rms
                },
                max_abs_error,
                overshoot: overshoot(&series),
                final_order: c.order(),
                final_j: c.cost().j,
                gpc_cost_total: c.gpc_cost_total(),
                poles,
                order_changes: vec![],
                time_to_last_order_change: None,
                selector_us_per_step: 0.0,
            }
        })
        .collect();
    Summary {
        diverged: diverged_at.is_some(),
        diverged_at,
        stop_reason: None,
        steps: records.len(),
        rms_error_last_2s: loops
            .iter()
            .map(|l| l.rms_error_last_2s)
            .fold(0.0, f64::max),
        max_abs_error: loops.iter().map(|l| l.max_abs_error).fold(0.0, f64::max),
        final_order: loops.first().map_or(0, |l| l.final_order),
        loops,
    }
}

/// Largest excursion past the new level after each setpoint step, relative
/// to the step height.
fn overshoot(series: &[&LoopRecord]) -> f64 {
    let mut worst = 0.0f64;
    let mut from = series.first().map_or(0.0, |r| r.y);
    let mut target = series.first().map_or(0.0, |r| r.w);
    let mut peak_excess = 0.0f64;
    for r in series {
        if r.w != target {
            worst = worst.max(peak_excess);
            from = target;
            target = r.w;
            peak_excess = 0.0;
        }
        let step = target - from;
        if step.abs() > 1e-12 {
            peak_excess = peak_excess.max((r.y - target) / step);
        }
    }
    worst.max(peak_excess)
}
