//! The open-loop order study of thesis Appendix A and Fig. 5.1: every
//! candidate order identified by RLS on the same aligned samples (all
//! orders start at the same sample, so their costs are comparable), fed one
//! sample at a time so that a log of any length streams through.
//!
//! Per order it reports J (eq. 5.1: the accumulated a-priori prediction
//! error, i.e. PLS) at sample `at` and at the end, J(t) at up to
//! `history_points` instants, the final parameters, AIC, BIC/MDL and FPE (see
//! [`crate::estimate::order_criteria`]), and which order each criterion picks.
//!
//! With [`StudyMethod::Aud`] one Niu–Fisher recursion gives every order; J is
//! then the least-squares loss (the a-posteriori residual sum; AUD has no
//! a-priori errors). AUD's order-k estimate lags by n_max − k samples
//! ([`crate::estimate::aud`]); the study brings every order up to the last
//! sample ([`Aud::caught_up`]), so all orders' losses cover the same samples
//! and equal the bank's.

use crate::error::{Error, Result};
use crate::estimate::aud::Aud;
use crate::estimate::nested_qr::NestedRls;
use crate::estimate::order_criteria::{best_defined, Criteria, Criterion};
use serde::Serialize;

/// The longest `delay` a study takes, in samples: its delay line is held in
/// memory.
pub const MAX_DELAY: usize = 100_000;

/// The largest `at` and `history_points` of a study: each sizes a buffer.
pub const MAX_SAMPLES_HELD: usize = 100_000_000;

/// Which estimator runs the study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StudyMethod {
    /// RLS of every order, as a bank of one estimator per order would run
    /// them, computed by one square-root recursion ([`NestedRls`]). Default.
    #[default]
    Bank,
    /// One augmented-UD recursion for all orders.
    Aud,
}

/// Study parameters. `Default`: orders 1..=12, no delay, J at sample 2000,
/// no forgetting, P₀ = 1000, RLS bank, 500 history points.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StudyConfig {
    /// Smallest order.
    pub n_min: usize,
    /// Largest order.
    pub n_max: usize,
    /// Extra input delay d in samples: the regressor uses u(t−1−d)….
    pub delay: usize,
    /// Sample count at which J is reported (the thesis: 2000).
    pub at: usize,
    /// Whether a log shorter than `at` reports J at its end instead of
    /// failing (the default `at` is min(2000, samples)); an `at` the user
    /// gives must lie within the log.
    pub at_or_end: bool,
    /// Forgetting factor λ.
    pub forgetting: f64,
    /// Initial covariance P₀ = p0·I.
    pub p0: f64,
    /// Estimator.
    pub method: StudyMethod,
    /// How many J(t) instants to keep per order (evenly spaced; memory stays bounded).
    pub history_points: usize,
    /// Also identify an ARX twin of this order (for the closed-loop contrast).
    pub twin_order: Option<usize>,
}

impl Default for StudyConfig {
    fn default() -> Self {
        StudyConfig {
            n_min: 1,
            n_max: 12,
            delay: 0,
            at: 2000,
            at_or_end: false,
            forgetting: 1.0,
            p0: 1000.0,
            method: StudyMethod::Bank,
            history_points: 500,
            twin_order: None,
        }
    }
}

/// One order's results.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OrderResult {
    /// Order k.
    pub order: usize,
    /// J after `at` samples.
    pub j_at: f64,
    /// J at the end of the log.
    pub j_final: f64,
    /// AIC, BIC, FPE, PLS at the end.
    #[serde(flatten)]
    pub criteria: Criteria,
    /// Final [a₁…a_k, b₁…b_k].
    pub parameters: Vec<f64>,
    /// B̂(1) = b̂₁ + … + b̂_k of those parameters (NaN without them): the
    /// gain whose sign a controller started from this model takes as the
    /// loop's (the gain guard, `control::probing`). On closed-loop data it
    /// can come out with the wrong sign; check it against the machine's.
    pub gain: f64,
}

/// The order each criterion picks; `None` where the criterion is defined
/// for no order (PLS under AUD, which has no a-priori errors; FPE when the
/// effective sample count is not above every order's parameter count).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Picks {
    /// argmin J at `at`.
    pub j_at: usize,
    /// argmin PLS.
    pub pls: Option<usize>,
    /// argmin AIC.
    pub aic: Option<usize>,
    /// argmin BIC/MDL.
    pub bic: Option<usize>,
    /// argmin FPE.
    pub fpe: Option<usize>,
}

/// The result of a study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyResult {
    /// The sample J is reported at (the configured `at`, or the log's end
    /// when it is shorter and `at_or_end` allows).
    pub at: usize,
    /// Samples processed.
    pub samples: usize,
    /// Per order, ascending.
    pub orders: Vec<OrderResult>,
    /// The picks.
    pub picks: Picks,
    /// J(min)/J(next best) at `at`: how clearly the best order stands out
    /// (≤ 1; small = clear); `None` with a single candidate order.
    pub separation: Option<f64>,
    /// J(t) history: (sample count, J per order).
    pub history: Vec<(usize, Vec<f64>)>,
}

enum Engine {
    Bank(NestedRls),
    Aud(Aud),
}

/// A study in progress.
pub struct OpenLoopStudy {
    cfg: StudyConfig,
    engine: Engine,
    /// The `delay` line: u(t − 1) … u(t − delay), a ring whose oldest
    /// entry is at `delay_head`.
    delay_line: Vec<f64>,
    delay_head: usize,
    samples: usize,
    j_at: Option<Vec<f64>>,
    history: Vec<(usize, Vec<f64>)>,
    every: usize,
    /// The range of the inputs.
    u_min: f64,
    u_max: f64,
    /// The range of the delayed inputs that entered the regressor of an
    /// update (the delay line's initial zeros left out).
    regressor_u_min: f64,
    regressor_u_max: f64,
    /// The newest delayed input from the log: it enters the regressor at
    /// the next update.
    regressor_u_next: Option<f64>,
    /// Inputs fed to the delay line so far (initial conditions included).
    fed: usize,
    /// The range of the outputs.
    y_min: f64,
    y_max: f64,
    twin: Option<TwinId>,
}

/// Identification of the ARX twin alongside the study.
struct TwinId {
    rls: crate::estimate::rls::Rls,
    /// The last `at` a-priori errors (ring).
    residuals: Vec<f64>,
    head: usize,
    /// Welford sums for y and u.
    n: f64,
    y_mean: f64,
    y_m2: f64,
    u_mean: f64,
    u_m2: f64,
}

impl OpenLoopStudy {
    /// A study; `expected_samples` (if known) spaces the J(t) history.
    pub fn new(cfg: StudyConfig, expected_samples: Option<usize>) -> Result<Self> {
        if cfg.n_min == 0 || cfg.n_min > cfg.n_max {
            return Err(Error::invalid(
                "orders",
                format!("{}..{}", cfg.n_min, cfg.n_max),
                "need 1 ≤ first ≤ last",
            ));
        }
        if cfg.at == 0 {
            return Err(Error::invalid("at", cfg.at, "must be ≥ 1"));
        }
        // Both size buffers: the twin's residuals (`at`) and the history.
        for (name, v) in [("at", cfg.at), ("history_points", cfg.history_points)] {
            if v > MAX_SAMPLES_HELD {
                return Err(Error::invalid(
                    name,
                    v,
                    format!("must be ≤ {MAX_SAMPLES_HELD}"),
                ));
            }
        }
        if cfg.delay > MAX_DELAY {
            return Err(Error::invalid(
                "delay",
                cfg.delay,
                format!("must be ≤ {MAX_DELAY} samples"),
            ));
        }
        let engine = match cfg.method {
            StudyMethod::Bank => Engine::Bank(NestedRls::new(cfg.n_max, cfg.forgetting, cfg.p0)?),
            StudyMethod::Aud => Engine::Aud(Aud::new(cfg.n_max, cfg.forgetting, cfg.p0)?),
        };
        let every = expected_samples.map_or(10, |n| (n / cfg.history_points.max(1)).max(1));
        let twin = match cfg.twin_order {
            Some(order) => Some(TwinId {
                rls: crate::estimate::rls::Rls::new(crate::estimate::rls::RlsConfig {
                    order,
                    p0: cfg.p0,
                    max_trace: f64::MAX,
                    ..Default::default()
                })?,
                residuals: Vec::with_capacity(cfg.at),
                head: 0,
                n: 0.0,
                y_mean: 0.0,
                y_m2: 0.0,
                u_mean: 0.0,
                u_m2: 0.0,
            }),
            None => None,
        };
        Ok(OpenLoopStudy {
            twin,
            cfg,
            engine,
            delay_line: vec![0.0; cfg.delay],
            delay_head: 0,
            samples: 0,
            j_at: None,
            history: vec![],
            every,
            u_min: f64::INFINITY,
            u_max: f64::NEG_INFINITY,
            regressor_u_min: f64::INFINITY,
            regressor_u_max: f64::NEG_INFINITY,
            regressor_u_next: None,
            fed: 0,
            y_min: f64::INFINITY,
            y_max: f64::NEG_INFINITY,
        })
    }

    /// Samples so far.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Feeds y(t) and u(t) as initial conditions: into every estimator's
    /// regressor (and the `delay` line), not into J, the sample count or
    /// the excitation check. For a study that starts inside a log, with
    /// the rows before it.
    pub fn push_history(&mut self, y: f64, u: f64) -> Result<()> {
        crate::error::finite_sample(y, u)?;
        let u = self.delayed(u);
        self.note_regressor_input(u);
        match &mut self.engine {
            Engine::Bank(b) => b.push(y, u)?,
            Engine::Aud(a) => a.push(y, u)?,
        }
        if let Some(t) = self.twin.as_mut() {
            t.rls.push(y, u);
        }
        Ok(())
    }

    /// The delayed input `u` just released: the one released before it has
    /// entered a regressor (the excitation check's range).
    fn note_regressor_input(&mut self, u: f64) {
        if let Some(previous) = self.regressor_u_next.take() {
            self.regressor_u_min = self.regressor_u_min.min(previous);
            self.regressor_u_max = self.regressor_u_max.max(previous);
        }
        if self.fed > self.cfg.delay {
            self.regressor_u_next = Some(u);
        }
    }

    /// u(t) into the `delay` line, and the input it releases: u(t − delay).
    fn delayed(&mut self, u: f64) -> f64 {
        self.fed += 1;
        match self.delay_line.get_mut(self.delay_head) {
            Some(oldest) => {
                let out = std::mem::replace(oldest, u);
                self.delay_head = (self.delay_head + 1) % self.delay_line.len();
                out
            }
            None => u,
        }
    }

    /// Feeds y(t) and u(t).
    pub fn push(&mut self, y: f64, u: f64) -> Result<()> {
        self.u_min = self.u_min.min(u);
        self.u_max = self.u_max.max(u);
        let u = self.delayed(u);
        self.note_regressor_input(u);
        self.y_min = self.y_min.min(y);
        self.y_max = self.y_max.max(y);
        if let Some(t) = self.twin.as_mut() {
            let e = t.rls.update(y, u)?.error;
            if t.residuals.len() < self.cfg.at {
                t.residuals.push(e);
            } else {
                t.residuals[t.head] = e;
                t.head = (t.head + 1) % self.cfg.at;
            }
            t.n += 1.0;
            let dy = y - t.y_mean;
            t.y_mean += dy / t.n;
            t.y_m2 += dy * (y - t.y_mean);
            let du = u - t.u_mean;
            t.u_mean += du / t.n;
            t.u_m2 += du * (u - t.u_mean);
        }
        match &mut self.engine {
            Engine::Bank(b) => b.update(y, u)?,
            Engine::Aud(a) => a.update(y, u)?,
        }
        self.record();
        Ok(())
    }

    /// One sample's bookkeeping: J at `at` and the thinned J(t) history.
    fn record(&mut self) {
        self.samples += 1;
        if self.samples == self.cfg.at {
            self.j_at = Some(self.j_now());
        }
        if self.samples % self.every == 0 {
            let jv = self.j_trend();
            self.history.push((self.samples, jv));
            if self.history.len() > 4 * self.cfg.history_points.max(1) {
                // Unknown length: thin the history to keep memory bounded.
                self.history = self.history.iter().step_by(2).cloned().collect();
                self.every *= 2;
            }
        }
    }

    /// The ARX twin identified so far (with `twin_order` set): its model at
    /// sample period `h`, the last `at` a-priori residuals in time order, and
    /// the log's output mean and spreads.
    pub fn arx_twin(&self, h: f64) -> Option<ContrastTwin> {
        let t = self.twin.as_ref()?;
        let mut a = vec![1.0];
        a.extend_from_slice(t.rls.a());
        let mut residuals = t.residuals[t.head..].to_vec();
        residuals.extend_from_slice(&t.residuals[..t.head]);
        Some(ContrastTwin::Arx {
            model: crate::discrete::Arx {
                h,
                a,
                b: t.rls.b().to_vec(),
            },
            residuals,
            y_mean: t.y_mean,
            y_std: (t.y_m2 / t.n.max(1.0)).sqrt(),
            u_std: (t.u_m2 / t.n.max(1.0)).sqrt(),
        })
    }

    /// J of every order for the J(t) history: AUD's running losses as they
    /// stand (each order lagging by n_max − k samples, which a plot of
    /// thousands of samples does not show), at no cost per point.
    fn j_trend(&self) -> Vec<f64> {
        match &self.engine {
            Engine::Aud(a) => (self.cfg.n_min..=self.cfg.n_max)
                .map(|k| a.loss(k).unwrap_or(f64::NAN))
                .collect(),
            Engine::Bank(_) => self.j_now(),
        }
    }

    /// J of every order now, every order on the same samples.
    fn j_now(&self) -> Vec<f64> {
        match &self.engine {
            Engine::Bank(b) => (self.cfg.n_min..=self.cfg.n_max)
                .map(|k| b.pls(k).unwrap_or(f64::NAN))
                .collect(),
            Engine::Aud(_) => self.orders_now().into_iter().map(|(j, _, _)| j).collect(),
        }
    }

    /// Per order, now: J, the criteria and the parameters (AUD's brought up
    /// to the last sample, once per order).
    fn orders_now(&self) -> Vec<(f64, Criteria, Vec<f64>)> {
        let orders = self.cfg.n_min..=self.cfg.n_max;
        match &self.engine {
            Engine::Bank(b) => orders
                .map(|k| {
                    let pls = b.pls(k).unwrap_or(f64::NAN);
                    let loss = b.loss(k).unwrap_or(f64::NAN);
                    let c = Criteria::new(k, pls, loss, b.n_eff());
                    (pls, c, b.parameters(k).unwrap_or_default())
                })
                .collect(),
            Engine::Aud(a) => {
                // The effective sample count of the exponentially weighted window.
                let lambda = self.cfg.forgetting;
                let n = if lambda < 1.0 {
                    (1.0 - lambda.powi(self.samples as i32)) / (1.0 - lambda)
                } else {
                    self.samples as f64
                };
                orders
                    .map(|k| {
                        let (theta, loss) = a.caught_up(k).unwrap_or((vec![], f64::NAN));
                        // AUD has no a-priori errors: PLS is not defined for it.
                        (loss, Criteria::new(k, f64::NAN, loss, n), theta)
                    })
                    .collect()
            }
        }
    }

    /// Ends the study. Errors if there were fewer samples than `at` or than
    /// the largest order needs, or if the input never changed.
    pub fn finish(self) -> Result<StudyResult> {
        let for_orders = 4 * self.cfg.n_max + 1;
        let needed = if self.cfg.at_or_end {
            for_orders
        } else {
            self.cfg.at.max(for_orders)
        };
        if self.samples < needed {
            let why = if self.cfg.at_or_end {
                format!("4 × the largest order {} + 1", self.cfg.n_max)
            } else {
                format!(
                    "J is reported at sample {}, and 4 × the largest order {} + 1",
                    self.cfg.at, self.cfg.n_max
                )
            };
            return Err(Error::invalid(
                "samples",
                self.samples,
                format!("too few: the study needs at least {needed} ({why})"),
            ));
        }
        if !(self.u_max > self.u_min) {
            return Err(Error::invalid(
                "u",
                self.u_min,
                "the input never changes: no excitation, the orders cannot be told apart",
            ));
        }
        if !(self.regressor_u_max > self.regressor_u_min) {
            return Err(Error::invalid(
                "delay",
                self.cfg.delay,
                format!(
                    "the delayed input u(t − 1 − {}) that enters the regressor never changes over the {} samples: the delay outlasts the input's motion",
                    self.cfg.delay, self.samples
                ),
            ));
        }
        if !(self.y_max > self.y_min) {
            return Err(Error::invalid(
                "y",
                self.y_min,
                "the output never changes: there is nothing to identify",
            ));
        }
        let now = self.orders_now();
        let j_final: Vec<f64> = now.iter().map(|o| o.0).collect();
        let j_at = self.j_at.clone().unwrap_or_else(|| j_final.clone());
        let criteria: Vec<Criteria> = now.iter().map(|o| o.1).collect();
        let orders: Vec<OrderResult> = now
            .into_iter()
            .enumerate()
            .map(|(i, (_, c, parameters))| OrderResult {
                order: c.order,
                j_at: j_at[i],
                j_final: j_final[i],
                criteria: c,
                gain: parameters
                    .get(c.order..)
                    .map_or(f64::NAN, |b| b.iter().sum()),
                parameters,
            })
            .collect();
        let argmin = |v: &[f64]| {
            v.iter()
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(b.1))
                .map_or(0, |(i, _)| i)
        };
        let best = argmin(&j_at);
        let mut sorted = j_at.clone();
        sorted.sort_by(f64::total_cmp);
        let separation = match sorted.get(1) {
            Some(&next) if next > 0.0 => Some(sorted[0] / next),
            // Every order predicts the log exactly: nothing tells them apart.
            Some(_) => Some(1.0),
            None => None,
        };
        let defined = |c: Criterion| best_defined(&criteria, c);
        let picks = Picks {
            j_at: self.cfg.n_min + best,
            pls: defined(Criterion::Pls),
            aic: defined(Criterion::Aic),
            bic: defined(Criterion::Bic),
            fpe: defined(Criterion::Fpe),
        };
        Ok(StudyResult {
            at: self.cfg.at.min(self.samples),
            samples: self.samples,
            orders,
            picks,
            separation,
            history: self.history,
        })
    }
}

/// The plant a closed-loop contrast runs against (thesis Fig. 5.2 vs 5.1).
#[derive(Debug, Clone)]
pub enum ContrastTwin {
    /// The hydraulic boom the generated 215B-style trials come from: scenario
    /// `fig4.4` (the thesis's hydraulic tuning), loop 1 at each candidate order,
    /// a ±0.3 rad square wave of period 5 s, the stick held at 0.05 rad.
    HydraulicBoom,
    /// An ARX model identified from the log, well above the candidate orders,
    /// with the log's residuals replayed as an output disturbance.
    Arx {
        /// The twin.
        model: crate::discrete::Arx,
        /// Its residuals on the log (the last `at` a-priori errors).
        residuals: Vec<f64>,
        /// Mean and standard deviation of y and u on the log.
        y_mean: f64,
        /// σ_y.
        y_std: f64,
        /// σ_u.
        u_std: f64,
    },
}

/// One order in the closed loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ContrastOrder {
    /// Order.
    pub order: usize,
    /// Estimator cost J after `at` samples of closed loop (∞ if it diverged).
    pub j_at: f64,
    /// Whether the loop diverged.
    pub diverged: bool,
}

/// The closed-loop side of the contrast.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContrastResult {
    /// Which twin.
    pub twin: &'static str,
    /// The ARX twin's order (`None` for the hydraulic boom).
    pub twin_order: Option<usize>,
    /// Per order.
    pub orders: Vec<ContrastOrder>,
    /// The order with the lowest closed-loop J; `None` if every order
    /// diverged.
    pub pick: Option<usize>,
    /// J(best)/J(next best) in closed loop (0 when only the best order did
    /// not diverge); `None` with a single candidate order or when every
    /// order diverged.
    pub separation: Option<f64>,
}

/// Runs the adaptive GPC (MOD off, fixed order) for each order `n_min..=n_max`
/// for `at` samples against `twin`, starting each estimator from the
/// open-loop study's final parameters of that order (ARX twin) or from the
/// plant family (hydraulic boom), and reports J at `at`.
pub fn closed_loop_contrast(
    twin: &ContrastTwin,
    n_min: usize,
    n_max: usize,
    at: usize,
    open_loop: &StudyResult,
) -> Result<ContrastResult> {
    use crate::sim::{
        simulate, ClosedLoopConfig, EstimatorInit, Exchange, LoopSpec, PlantSpec, Setpoint,
    };
    let mut orders = vec![];
    for k in n_min..=n_max {
        let cfg = match twin {
            ContrastTwin::HydraulicBoom => {
                let mut s = crate::sim::scenario::find("fig4.4")?;
                crate::params::set(&mut s.config, "estimator1.order", &k.to_string())?;
                crate::params::set(&mut s.config, "setpoint1.amplitude", "0.3")?;
                crate::params::set(&mut s.config, "setpoint1.period", "5")?;
                crate::params::set(&mut s.config, "setpoint2.kind", "step")?;
                crate::params::set(&mut s.config, "setpoint2.amplitude", "0.05")?;
                s.config.duration = at as f64 * s.config.plant.h();
                s.config
            }
            ContrastTwin::Arx {
                model,
                residuals,
                y_mean,
                y_std,
                u_std,
            } => {
                let theta = open_loop
                    .orders
                    .iter()
                    .find(|o| o.order == k)
                    .map(|o| o.parameters.clone());
                let lambda = 0.1 * (y_std / u_std.max(1e-300)).powi(2);
                ClosedLoopConfig {
                    plant: PlantSpec::ArxTwin {
                        twin: crate::plant::arx_twin::ArxTwinConfig {
                            model: model.clone(),
                            disturbance: residuals.clone(),
                        },
                    },
                    loops: vec![LoopSpec {
                        controller: crate::control::adaptive::AdaptiveGpcConfig {
                            h: model.h,
                            estimator: crate::estimate::rls::RlsConfig {
                                order: k,
                                p0: 1.0,
                                max_trace: 1e12,
                                theta0: theta,
                                ..Default::default()
                            },
                            gpc: crate::control::gpc::GpcConfig {
                                n1: 1,
                                n2: 15,
                                nu: 1,
                                lambda,
                                ..Default::default()
                            },
                            ..Default::default()
                        },
                        setpoint: Setpoint::Square {
                            amplitude: *y_std,
                            period: 200.0 * model.h,
                            offset: *y_mean,
                        },
                        preview: false,
                        order_switches: vec![],
                        init: EstimatorInit::Zero,
                        mod_config: None,
                        selector: None,
                        input_scale: 1.0,
                    }],
                    duration: at as f64 * model.h,
                    noise: None,
                    disturbance: None,
                    divergence_factor: 100.0,
                    exchange: Exchange::Immediate,
                }
            }
        };
        let o = simulate(&cfg)?;
        let diverged = o.summary.diverged;
        let j = o.records.last().map_or(f64::INFINITY, |r| r[0].control.j);
        orders.push(ContrastOrder {
            order: k,
            j_at: if diverged { f64::INFINITY } else { j },
            diverged,
        });
    }
    let mut js: Vec<f64> = orders.iter().map(|o| o.j_at).collect();
    let pick = orders
        .iter()
        .filter(|o| o.j_at.is_finite())
        .min_by(|a, b| a.j_at.total_cmp(&b.j_at))
        .map(|o| o.order);
    js.sort_by(f64::total_cmp);
    let separation = match (js.first(), js.get(1)) {
        (Some(best), Some(next)) if best.is_finite() => Some(if !next.is_finite() {
            0.0
        } else if *next > 0.0 {
            best / next
        } else {
            1.0
        }),
        _ => None,
    };
    Ok(ContrastResult {
        twin: match twin {
            ContrastTwin::HydraulicBoom => "hydraulic-boom",
            ContrastTwin::Arx { .. } => "arx-twin",
        },
        twin_order: match twin {
            ContrastTwin::HydraulicBoom => None,
            ContrastTwin::Arx { model, .. } => Some(model.a.len().saturating_sub(1)),
        },
        orders,
        pick,
        separation,
    })
}
