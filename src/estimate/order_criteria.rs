//! Order-selection criteria over a bank of RLS estimators, one per candidate
//! order, all fed the same samples from the same start (thesis 2.5, 6.2):
//! PLS (Rissanen; Hemerly's on-line use), AIC, BIC/MDL and FPE.
//!
//! Every estimator is exponentially weighted least squares with forgetting λ
//! (λ = 1: growing window): RLS with α = ΔT = 1, γ = λ. With N the effective
//! sample count N(t) = λN(t−1) + 1, d = 2k parameters for order k:
//!
//! ```text
//! PLS_k = Σ λ^{t−τ} (y(τ) − φ_kᵀ(τ) θ_k(τ−1))²        a-priori prediction errors
//! V_k   = Σ λ^{t−τ} (y(τ) − φ_kᵀ(τ) θ_k(t))²          the LS loss, by the exact recursion
//!         V(t) = λ V(t−1) + λ ε² / (λ + φᵀPφ)
//! σ²_k  = V_k / N
//! AIC_k = N ln σ²_k + 2d,   BIC_k = N ln σ²_k + d ln N,   FPE_k = σ²_k (N + d) / (N − d)
//! ```
//!
//! PLS is the estimator cost J of eq. 5.1 for that order.

use crate::error::{Error, Result};
use crate::estimate::rls::{Rls, RlsConfig};
use serde::Serialize;

/// The criteria of one order at one time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Criteria {
    /// Model order k.
    pub order: usize,
    /// Accumulated a-priori prediction error.
    pub pls: f64,
    /// LS loss V_k.
    pub loss: f64,
    /// σ² = V/N.
    pub sigma2: f64,
    /// Akaike.
    pub aic: f64,
    /// Schwarz/Rissanen (MDL).
    pub bic: f64,
    /// Final prediction error (∞ while N ≤ d).
    pub fpe: f64,
}

impl Criteria {
    /// The criteria of order `order` from its PLS, its LS loss and the
    /// effective sample count `n` (definitions in the module docs).
    pub fn new(order: usize, pls: f64, loss: f64, n: f64) -> Self {
        let d = 2.0 * order as f64;
        let sigma2 = if n > 0.0 { loss / n } else { f64::NAN };
        let ln = sigma2.max(f64::MIN_POSITIVE).ln();
        Criteria {
            order,
            pls,
            loss,
            sigma2,
            aic: n * ln + 2.0 * d,
            bic: n * ln + d * n.max(1.0).ln(),
            fpe: if n > d {
                sigma2 * (n + d) / (n - d)
            } else {
                f64::INFINITY
            },
        }
    }
}

/// Which criterion to minimise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Criterion {
    /// Predictive least squares.
    Pls,
    /// Akaike information criterion.
    Aic,
    /// Bayesian information criterion / minimum description length.
    Bic,
    /// Final prediction error.
    Fpe,
}

impl Criterion {
    fn of(self, c: &Criteria) -> f64 {
        match self {
            Criterion::Pls => c.pls,
            Criterion::Aic => c.aic,
            Criterion::Bic => c.bic,
            Criterion::Fpe => c.fpe,
        }
    }
}

/// A bank of RLS estimators of orders n_min..=n_max.
#[derive(Debug, Clone)]
pub struct RlsBank {
    n_min: usize,
    forgetting: f64,
    estimators: Vec<Rls>,
    pls: Vec<f64>,
    loss: Vec<f64>,
    n_eff: f64,
}

impl RlsBank {
    /// Orders `n_min..=n_max` with forgetting λ and P₀ = p0·I.
    pub fn new(n_min: usize, n_max: usize, forgetting: f64, p0: f64) -> Result<Self> {
        if n_min == 0 || n_min > n_max {
            return Err(Error::invalid(
                "orders",
                format!("{n_min}..{n_max}"),
                "need 1 ≤ n_min ≤ n_max",
            ));
        }
        let estimators = (n_min..=n_max)
            .map(|order| {
                Rls::new(RlsConfig {
                    order,
                    gamma: forgetting,
                    forgetting,
                    p0,
                    max_trace: f64::MAX,
                    ..RlsConfig::default()
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Self::from_estimators(n_min, forgetting, estimators)
    }

    /// A bank of the given estimators, of consecutive orders from `n_min`
    /// (e.g. each started from its own initial model).
    pub fn from_estimators(n_min: usize, forgetting: f64, estimators: Vec<Rls>) -> Result<Self> {
        if estimators.is_empty()
            || estimators
                .iter()
                .enumerate()
                .any(|(i, e)| e.order() != n_min + i)
        {
            return Err(Error::invalid(
                "orders",
                n_min,
                "the estimators must have consecutive orders from n_min",
            ));
        }
        let count = estimators.len();
        Ok(RlsBank {
            n_min,
            forgetting,
            estimators,
            pls: vec![0.0; count],
            loss: vec![0.0; count],
            n_eff: 0.0,
        })
    }

    /// Candidate orders.
    pub fn orders(&self) -> std::ops::RangeInclusive<usize> {
        self.n_min..=self.n_min + self.estimators.len() - 1
    }

    /// The estimator of order `k`.
    pub fn estimator(&self, k: usize) -> Option<&Rls> {
        k.checked_sub(self.n_min)
            .and_then(|i| self.estimators.get(i))
    }

    /// Feeds y(t) and the input u(t) applied at t to every order.
    pub fn update(&mut self, y: f64, u: f64) -> Result<()> {
        let lambda = self.forgetting;
        for (i, est) in self.estimators.iter_mut().enumerate() {
            let s = est.update(y, u)?;
            self.pls[i] = lambda * self.pls[i] + s.error * s.error;
            self.loss[i] =
                lambda * self.loss[i] + lambda * s.error * s.error / (lambda + s.phi_p_phi);
        }
        self.n_eff = lambda * self.n_eff + 1.0;
        Ok(())
    }

    /// The criteria of every order, now.
    pub fn criteria(&self) -> Vec<Criteria> {
        let n = self.n_eff;
        self.orders()
            .zip(self.pls.iter().zip(&self.loss))
            .map(|(order, (&pls, &loss))| Criteria::new(order, pls, loss, n))
            .collect()
    }

    /// The order minimising `criterion` (the smallest on ties).
    pub fn best(&self, criterion: Criterion) -> usize {
        best_of(&self.criteria(), criterion)
    }
}

/// The order minimising `criterion` in `criteria` (the smallest on ties).
pub fn best_of(criteria: &[Criteria], criterion: Criterion) -> usize {
    criteria
        .iter()
        .min_by(|a, b| criterion.of(a).total_cmp(&criterion.of(b)))
        .map_or(0, |c| c.order)
}

/// The order minimising `criterion` among the orders where it is finite (the
/// smallest on ties); `None` where it is finite for none.
///
/// ```
/// use gpcmod::estimate::order_criteria::{best_defined, Criteria, Criterion};
/// // Two parameters per order on four effective samples: FPE is finite at
/// // order 1 only, and PLS at none.
/// let c: Vec<Criteria> = (1..=3).map(|k| Criteria::new(k, f64::NAN, 1.0, 4.0)).collect();
/// assert_eq!(best_defined(&c, Criterion::Fpe), Some(1));
/// assert_eq!(best_defined(&c, Criterion::Pls), None);
/// ```
pub fn best_defined(criteria: &[Criteria], criterion: Criterion) -> Option<usize> {
    criteria
        .iter()
        .filter(|c| criterion.of(c).is_finite())
        .min_by(|a, b| criterion.of(a).total_cmp(&criterion.of(b)))
        .map(|c| c.order)
}
