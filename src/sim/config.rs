//! What a closed-loop run is: the plant, one loop per controlled output
//! (controller, setpoint, estimator start, MOD or a criterion selector),
//! measurement noise and the exchange order of a co-simulation master.

use crate::control::adaptive::AdaptiveGpcConfig;
use crate::error::{finite, positive, Error, Result};
use crate::order::machine::{ModConfig, ModOrder};
use crate::plant::flexible_link::{FlexibleLink, FlexibleLinkConfig};
use crate::plant::hydraulic_arm::{HydraulicArm, HydraulicArmConfig};
use crate::plant::hydraulic_linear::{HydraulicLinearParameters, Link};
use crate::plant::Plant;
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

    /// The step height, or the square wave's half peak-to-peak.
    pub fn amplitude(&self) -> f64 {
        match *self {
            Setpoint::Square { amplitude, .. } | Setpoint::Step { amplitude, .. } => amplitude,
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
    /// ([`near_cancellations`](crate::control::poles::near_cancellations)): the order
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
                let cancelled =
                    crate::control::poles::near_cancellations(&arx.a, &arx.b, tolerance)?.len();
                Ok(vec![arx.order() - cancelled])
            }
            _ => Ok(self.loop_orders()),
        }
    }

    pub(crate) fn build(&self) -> Result<Box<dyn Plant>> {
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
    pub criterion: crate::estimate::order_criteria::Criterion,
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
    if order > crate::estimate::rls::MAX_ORDER {
        return Err(Error::invalid(
            "estimator.order",
            order,
            format!("must be ≤ {}", crate::estimate::rls::MAX_ORDER),
        ));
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

/// Measurement noise added to every controlled output: white, or coloured
/// as AR(1), n(t) = p·n(t−1) + e(t), with e white of standard deviation
/// σ√(1 − p²) so that n has standard deviation σ whatever the pole p.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Noise {
    /// Standard deviation σ (output units, or a fraction of each loop's
    /// setpoint amplitude with `relative`).
    pub std: f64,
    /// Seed of the ChaCha8 generator.
    pub seed: u64,
    /// AR(1) pole p in [0, 1); 0: white.
    pub pole: f64,
    /// σ is a fraction of each loop's setpoint amplitude.
    pub relative: bool,
}

impl Noise {
    /// White noise of standard deviation `std`, from generator seed `seed`.
    pub fn white(std: f64, seed: u64) -> Self {
        Noise {
            std,
            seed,
            pole: 0.0,
            relative: false,
        }
    }
}

/// A load disturbance: a step added to every plant output from a point of
/// the run on (it moves the true output, not only the measurement).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Disturbance {
    /// Step height as a fraction of each loop's setpoint amplitude.
    pub step: f64,
    /// When, as a fraction of the run's duration.
    pub at: f64,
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

/// The most samples a closed-loop run holds (`sim.duration` / h): its
/// records are kept in memory and its trace is written in full.
pub const MAX_SAMPLES: usize = 10_000_000;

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
    /// Optional load disturbance.
    pub disturbance: Option<Disturbance>,
    /// Diverged when |y| exceeds this many times the setpoint peak (or is not
    /// finite). Default in scenarios: 10.
    pub divergence_factor: f64,
    /// Input/output exchange order.
    pub exchange: Exchange,
}

impl ClosedLoopConfig {
    /// The load disturbance's step on each loop's output: the step times
    /// the loop's setpoint amplitude; zeros without one.
    pub fn load_per_loop(&self) -> Vec<f64> {
        self.loops
            .iter()
            .map(|l| {
                self.disturbance
                    .map_or(0.0, |d| d.step * l.setpoint.amplitude().abs())
            })
            .collect()
    }

    /// When the load disturbance steps in \[s\] (∞ without one).
    pub fn load_from(&self) -> f64 {
        self.disturbance
            .map_or(f64::INFINITY, |d| d.at * self.duration)
    }

    /// The measurement noise's standard deviation on each loop's output:
    /// σ, times the loop's setpoint amplitude with [`Noise::relative`];
    /// zeros without noise.
    pub fn noise_std_per_loop(&self) -> Vec<f64> {
        self.loops
            .iter()
            .map(|l| {
                self.noise.map_or(0.0, |n| {
                    n.std
                        * if n.relative {
                            l.setpoint.amplitude().abs()
                        } else {
                            1.0
                        }
                })
            })
            .collect()
    }

    /// The loops whose order MOD decides (MOD configured and enabled).
    pub fn mod_loops(&self) -> Vec<usize> {
        (0..self.loops.len())
            .filter(|&i| self.loops[i].mod_config.is_some_and(|m| m.enabled))
            .collect()
    }

    /// The loops configured with MOD, enabled or not: the loops a study of
    /// MOD judges, so that the same loops are judged with `mod.enabled` off.
    pub fn mod_configured_loops(&self) -> Vec<usize> {
        (0..self.loops.len())
            .filter(|&i| self.loops[i].mod_config.is_some())
            .collect()
    }

    /// Checks the whole configuration.
    pub fn validate(&self) -> Result<()> {
        positive("sim.duration", self.duration)?;
        let h = self.plant.h();
        let samples = self.duration / h;
        if !(samples >= 1.0) {
            return Err(Error::invalid(
                "sim.duration",
                self.duration,
                format!("must hold at least one sample period h = {h} s"),
            ));
        }
        if samples > MAX_SAMPLES as f64 {
            return Err(Error::invalid(
                "sim.duration",
                self.duration,
                format!(
                    "is {samples:.3e} samples of h = {h} s; a run holds at most {MAX_SAMPLES:e} (its trace alone would be gigabytes)"
                ),
            ));
        }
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
                    && sel.criterion == crate::estimate::order_criteria::Criterion::Pls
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
            if !(0.0..1.0).contains(&n.pole) {
                return Err(Error::invalid("noise.pole", n.pole, "must be in [0, 1)"));
            }
        }
        if let Some(d) = self.disturbance {
            finite("disturbance.step", d.step)?;
            if !(0.0..=1.0).contains(&d.at) {
                return Err(Error::invalid(
                    "disturbance.at",
                    d.at,
                    "must be in [0, 1] (a fraction of the run)",
                ));
            }
        }
        Ok(())
    }
}
