//! The open-loop order study of thesis Appendix A and Fig. 5.1: every
//! candidate order identified by RLS on the same aligned samples (all
//! orders start at the same sample, so their costs are comparable), fed one
//! sample at a time so that a log of any length streams through.
//!
//! Per order it reports J (eq. 5.1: the accumulated a-priori prediction
//! error, i.e. PLS) at sample `at` and at the end, J(t) at up to
//! `history_points` instants, the final parameters, AIC, BIC/MDL and FPE (see
//! [`crate::order_criteria`]), and which order each criterion picks.
//!
//! With [`StudyMethod::Aud`] one Niu–Fisher recursion gives every order; J is
//! then the AUD loss (the a-posteriori residual sum, prior included), and its
//! order-k parameters lag by n_max − k samples ([`crate::aud`]).

use crate::aud::Aud;
use crate::error::{Error, Result};
use crate::order_criteria::{best_of, Criteria, Criterion, RlsBank};
use serde::Serialize;

/// Which estimator runs the study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StudyMethod {
    /// One RLS per order. Default.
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
    /// Forgetting factor λ.
    pub forgetting: f64,
    /// Initial covariance P₀ = p0·I.
    pub p0: f64,
    /// Estimator.
    pub method: StudyMethod,
    /// How many J(t) instants to keep per order (evenly spaced; memory stays bounded).
    pub history_points: usize,
}

impl Default for StudyConfig {
    fn default() -> Self {
        StudyConfig {
            n_min: 1,
            n_max: 12,
            delay: 0,
            at: 2000,
            forgetting: 1.0,
            p0: 1000.0,
            method: StudyMethod::Bank,
            history_points: 500,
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
}

/// The order each criterion picks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Picks {
    /// argmin J at `at`.
    pub j_at: usize,
    /// argmin PLS.
    pub pls: usize,
    /// argmin AIC.
    pub aic: usize,
    /// argmin BIC/MDL.
    pub bic: usize,
    /// argmin FPE.
    pub fpe: usize,
}

/// The result of a study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyResult {
    /// Samples processed.
    pub samples: usize,
    /// Per order, ascending.
    pub orders: Vec<OrderResult>,
    /// The picks.
    pub picks: Picks,
    /// J(min)/J(next best) at `at`: how clearly the best order stands out (≤ 1; small = clear).
    pub separation: f64,
    /// J(t) history: (sample count, J per order).
    pub history: Vec<(usize, Vec<f64>)>,
}

enum Engine {
    Bank(RlsBank),
    Aud(Aud),
}

/// A study in progress.
pub struct OpenLoopStudy {
    cfg: StudyConfig,
    engine: Engine,
    delay_line: Vec<f64>,
    samples: usize,
    j_at: Option<Vec<f64>>,
    history: Vec<(usize, Vec<f64>)>,
    every: usize,
    u_min: f64,
    u_max: f64,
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
        let engine = match cfg.method {
            StudyMethod::Bank => {
                Engine::Bank(RlsBank::new(cfg.n_min, cfg.n_max, cfg.forgetting, cfg.p0)?)
            }
            StudyMethod::Aud => Engine::Aud(Aud::new(cfg.n_max, cfg.forgetting, cfg.p0)?),
        };
        let every = expected_samples.map_or(10, |n| (n / cfg.history_points.max(1)).max(1));
        Ok(OpenLoopStudy {
            cfg,
            engine,
            delay_line: vec![0.0; cfg.delay],
            samples: 0,
            j_at: None,
            history: vec![],
            every,
            u_min: f64::INFINITY,
            u_max: f64::NEG_INFINITY,
        })
    }

    /// Samples so far.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Feeds y(t) and u(t).
    pub fn push(&mut self, y: f64, u: f64) -> Result<()> {
        self.u_min = self.u_min.min(u);
        self.u_max = self.u_max.max(u);
        let mut u = u;
        if !self.delay_line.is_empty() {
            self.delay_line.rotate_right(1);
            std::mem::swap(&mut u, &mut self.delay_line[0]);
        }
        match &mut self.engine {
            Engine::Bank(b) => b.update(y, u)?,
            Engine::Aud(a) => a.update(y, u)?,
        }
        self.samples += 1;
        if self.samples == self.cfg.at {
            self.j_at = Some(self.j_now());
        }
        if self.samples % self.every == 0 {
            let j = self.j_now();
            self.history.push((self.samples, j));
            if self.history.len() > 4 * self.cfg.history_points.max(1) {
                // Unknown length: thin the history to keep memory bounded.
                self.history = self.history.iter().step_by(2).cloned().collect();
                self.every *= 2;
            }
        }
        Ok(())
    }

    fn j_now(&self) -> Vec<f64> {
        match &self.engine {
            Engine::Bank(b) => b.criteria().iter().map(|c| c.pls).collect(),
            Engine::Aud(a) => (self.cfg.n_min..=self.cfg.n_max)
                .map(|k| a.loss(k).unwrap_or(f64::NAN))
                .collect(),
        }
    }

    fn criteria(&self) -> Vec<Criteria> {
        match &self.engine {
            Engine::Bank(b) => b.criteria(),
            Engine::Aud(a) => {
                // The effective sample count of the exponentially weighted window.
                let lambda = self.cfg.forgetting;
                let n = if lambda < 1.0 {
                    (1.0 - lambda.powi(self.samples as i32)) / (1.0 - lambda)
                } else {
                    self.samples as f64
                };
                (self.cfg.n_min..=self.cfg.n_max)
                    .map(|k| {
                        // AUD has no a-priori errors: PLS is not defined for it.
                        Criteria::new(k, f64::NAN, a.loss(k).unwrap_or(f64::NAN), n)
                    })
                    .collect()
            }
        }
    }

    /// Ends the study. Errors if there were fewer samples than `at` or than
    /// the largest order needs, or if the input never changed.
    pub fn finish(self) -> Result<StudyResult> {
        let needed = self.cfg.at.max(4 * self.cfg.n_max + 1);
        if self.samples < needed {
            return Err(Error::invalid("samples", self.samples, format!("too few: the study needs at least {needed} (--at {} and 4 × the largest order + 1)", self.cfg.at)));
        }
        if !(self.u_max > self.u_min) {
            return Err(Error::invalid(
                "u",
                self.u_min,
                "the input never changes: no excitation, the orders cannot be told apart",
            ));
        }
        let j_at = self.j_at.clone().unwrap_or_else(|| self.j_now());
        let j_final = self.j_now();
        let criteria = self.criteria();
        let orders: Vec<OrderResult> = criteria
            .iter()
            .enumerate()
            .map(|(i, c)| OrderResult {
                order: c.order,
                j_at: j_at[i],
                j_final: j_final[i],
                criteria: *c,
                parameters: match &self.engine {
                    Engine::Bank(b) => b
                        .estimator(c.order)
                        .map(|e| e.theta().to_vec())
                        .unwrap_or_default(),
                    Engine::Aud(a) => a.parameters(c.order).unwrap_or_default(),
                },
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
        let separation = if sorted.len() > 1 && sorted[1] > 0.0 {
            sorted[0] / sorted[1]
        } else {
            1.0
        };
        let picks = Picks {
            j_at: self.cfg.n_min + best,
            pls: if self.cfg.method == StudyMethod::Bank {
                best_of(&criteria, Criterion::Pls)
            } else {
                self.cfg.n_min + argmin(&j_final)
            },
            aic: best_of(&criteria, Criterion::Aic),
            bic: best_of(&criteria, Criterion::Bic),
            fpe: best_of(&criteria, Criterion::Fpe),
        };
        Ok(StudyResult {
            samples: self.samples,
            orders,
            picks,
            separation,
            history: self.history,
        })
    }
}
