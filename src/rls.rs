//! Recursive least squares on the ARX regressor (thesis 5.3, eqs 5.2–5.9).
//!
//! Model (5.2/5.3): y(t) = φᵀ(t) θ with
//! φ = [−y(t−1) … −y(t−n), u(t−1) … u(t−n)] (5.4) and θ = [a₁ … a_n, b₁ … b_n]
//! (5.5). Update (5.8/5.9), with exponential forgetting λ added:
//!
//! ```text
//! ŷ   = φᵀ θ(t−1)                                  (5.6)
//! err = y − ŷ                                      (5.7)
//! θ(t) = θ(t−1) + α P φ err / (γ + ΔT φᵀPφ)         (5.8)
//! P(t) = [P − α P φ φᵀ P / (γ + ΔT φᵀPφ)] / λ       (5.9, λ = 1 in the thesis)
//! ```
//!
//! With α = γ = ΔT = 1 this is classical RLS. P stays positive
//! semi-definite for every φ if and only if α ≤ ΔT (the factor
//! α φᵀPφ / (γ + ΔT φᵀPφ) must not exceed 1), which [`RlsConfig::validate`]
//! enforces.
//!
//! **Windup guard (bounded trace).** With λ < 1 and no excitation P grows
//! like λ⁻ᵗ and the next excitation blows θ up (peers reach 1e224 and NaN on
//! all-zero data). After every update, if tr P exceeds `max_trace`, P is
//! scaled down to trace `max_trace`; forgetting thus stops acting in the
//! directions the data do not excite instead of inflating them. P is kept
//! exactly symmetric (only the upper triangle is computed).
//!
//! **Loss of positive definiteness.** Over long runs on collinear data
//! (slowly varying signals make past outputs nearly equal) P becomes so
//! ill-conditioned that rounding makes it indefinite: φᵀPφ < 0 or a
//! non-positive diagonal. The update then resets P to P₀ (θ kept) and says so
//! in [`RlsStep::covariance_reset`], instead of failing or diverging.
//!
//! **Resizing** ([`Rls::resize`]): to order n′, the coefficients a_i, b_i with
//! i ≤ min(n, n′) keep their values, new ones start at 0; the block of P for
//! the kept coefficients (with its cross terms) is kept, new rows and columns
//! are zero off the diagonal and P₀ on it.

use crate::error::{positive, Error, Result};
use serde::Serialize;

/// Estimator configuration. `Default`: order 2, classical RLS (α = γ = ΔT = 1),
/// no forgetting, P₀ = 1000, tr P ≤ 1e8, θ₀ = 0.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RlsConfig {
    /// Model order n (na = nb = n). Default 2.
    pub order: usize,
    /// Gain α of eq. 5.8, in (0, ΔT]. Default 1.
    pub alpha: f64,
    /// Normalisation γ > 0 of eq. 5.8. Default 1.
    pub gamma: f64,
    /// ΔT of eqs 5.8/5.9 (the thesis: "the sampling period"). Default 1.
    pub delta_t: f64,
    /// Forgetting factor λ in (0, 1]. Default 1.
    pub forgetting: f64,
    /// Initial covariance P₀ = p0 · I, also for coefficients added by a resize. Default 1000.
    pub p0: f64,
    /// Upper bound on tr P (windup guard). Default 1e8.
    pub max_trace: f64,
    /// Initial parameters [a₁ … a_n, b₁ … b_n]; `None` = zeros. Default `None`.
    pub theta0: Option<Vec<f64>>,
}

impl Default for RlsConfig {
    fn default() -> Self {
        RlsConfig {
            order: 2,
            alpha: 1.0,
            gamma: 1.0,
            delta_t: 1.0,
            forgetting: 1.0,
            p0: 1000.0,
            max_trace: 1e8,
            theta0: None,
        }
    }
}

/// Largest model order accepted.
pub const MAX_ORDER: usize = 64;

impl RlsConfig {
    /// Checks every parameter, naming the offending one.
    pub fn validate(&self) -> Result<()> {
        if self.order == 0 || self.order > MAX_ORDER {
            return Err(Error::invalid(
                "estimator.order",
                self.order,
                format!("must be 1..={MAX_ORDER}"),
            ));
        }
        positive("estimator.alpha", self.alpha)?;
        positive("estimator.gamma", self.gamma)?;
        positive("estimator.delta_t", self.delta_t)?;
        if self.alpha > self.delta_t {
            return Err(Error::invalid(
                "estimator.alpha",
                self.alpha,
                format!(
                    "must be ≤ estimator.delta_t = {} to keep P positive semi-definite",
                    self.delta_t
                ),
            ));
        }
        if !(self.forgetting > 0.0 && self.forgetting <= 1.0) {
            return Err(Error::invalid(
                "estimator.forgetting",
                self.forgetting,
                "must be in (0, 1]",
            ));
        }
        positive("estimator.p0", self.p0)?;
        positive("estimator.max_trace", self.max_trace)?;
        if self.max_trace < self.p0 * 2.0 * self.order as f64 {
            return Err(Error::invalid(
                "estimator.max_trace",
                self.max_trace,
                "must be ≥ tr P₀ = 2·order·p0",
            ));
        }
        if let Some(t) = &self.theta0 {
            if t.len() != 2 * self.order {
                return Err(Error::invalid(
                    "estimator.theta0",
                    t.len(),
                    format!("needs 2·order = {} values", 2 * self.order),
                ));
            }
            if let Some(v) = t.iter().find(|v| !v.is_finite()) {
                return Err(Error::invalid("estimator.theta0", v, "must be finite"));
            }
        }
        Ok(())
    }
}

/// What one update produced.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RlsStep {
    /// A-priori prediction ŷ(t) = φᵀθ(t−1) (eq. 5.6).
    pub yhat: f64,
    /// Prediction error y − ŷ (eq. 5.7).
    pub error: f64,
    /// Whether the windup guard rescaled P in this step.
    pub trace_limited: bool,
    /// Whether P had lost positive definiteness to rounding and was reset to P₀.
    pub covariance_reset: bool,
    /// φᵀP(t−1)φ of this update (for exact loss recursions).
    pub phi_p_phi: f64,
}

/// The RLS estimator with its regressor history.
#[derive(Debug, Clone)]
pub struct Rls {
    cfg: RlsConfig,
    n: usize,
    theta: Vec<f64>,
    /// P, row-major 2n × 2n.
    p: Vec<f64>,
    phi: Vec<f64>,
    p_phi: Vec<f64>,
}

impl Rls {
    /// A new estimator; the regressor starts at zero (system at rest).
    pub fn new(cfg: RlsConfig) -> Result<Self> {
        cfg.validate()?;
        let n = cfg.order;
        let d = 2 * n;
        let theta = cfg.theta0.clone().unwrap_or_else(|| vec![0.0; d]);
        let mut p = vec![0.0; d * d];
        for i in 0..d {
            p[i * d + i] = cfg.p0;
        }
        Ok(Rls {
            n,
            theta,
            p,
            phi: vec![0.0; d],
            p_phi: vec![0.0; d],
            cfg,
        })
    }

    /// Model order n.
    pub fn order(&self) -> usize {
        self.n
    }

    /// Current θ = [a₁ … a_n, b₁ … b_n].
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// Estimated A coefficients a₁ … a_n.
    pub fn a(&self) -> &[f64] {
        &self.theta[..self.n]
    }

    /// Estimated B coefficients b₁ … b_n.
    pub fn b(&self) -> &[f64] {
        &self.theta[self.n..]
    }

    /// Covariance P (row-major, 2n × 2n).
    pub fn covariance(&self) -> &[f64] {
        &self.p
    }

    /// tr P.
    pub fn trace(&self) -> f64 {
        let d = 2 * self.n;
        (0..d).map(|i| self.p[i * d + i]).sum()
    }

    /// The configuration.
    pub fn config(&self) -> &RlsConfig {
        &self.cfg
    }

    /// Regressor φ(t+1) as it will be used by the next update: past outputs
    /// and inputs, newest first (y entries stored negated, as in eq. 5.4).
    pub fn regressor(&self) -> &[f64] {
        &self.phi
    }

    /// One-step prediction φᵀθ with the current regressor and parameters.
    pub fn predict(&self) -> f64 {
        self.phi.iter().zip(&self.theta).map(|(a, b)| a * b).sum()
    }

    /// Open-loop use: [`observe`](Self::observe) y(t), then
    /// [`push`](Self::push) y(t) and the input u(t) applied at t.
    pub fn update(&mut self, y: f64, u: f64) -> Result<RlsStep> {
        if !u.is_finite() {
            return Err(Error::NonFiniteInput {
                name: "u",
                value: u,
            });
        }
        let step = self.observe(y)?;
        self.push(y, u);
        Ok(step)
    }

    /// Parameter and covariance update (5.8/5.9) with the measurement y(t) and
    /// the regressor φ(t) = [−y(t−1)…, u(t−1)…] held now. The regressor is not
    /// shifted: a controller computes u(t) from the new θ, then calls
    /// [`push`](Self::push). A non-finite `y` is rejected with no change.
    pub fn observe(&mut self, y: f64) -> Result<RlsStep> {
        if !y.is_finite() {
            return Err(Error::NonFiniteInput {
                name: "y",
                value: y,
            });
        }
        let d = 2 * self.n;
        let yhat = self.predict();
        let error = y - yhat;
        let mut s = self.p_times_phi();
        // P is positive semi-definite in exact arithmetic; φᵀPφ < 0 means
        // rounding has destroyed that (P ill-conditioned by collinear data).
        // Reset P to P₀ (θ kept) rather than let the update diverge.
        let reset = s < 0.0 || !s.is_finite();
        if reset {
            self.reset_covariance();
            s = self.p_times_phi();
        }
        let denom = self.cfg.gamma + self.cfg.delta_t * s;
        if !(denom > 0.0) || !denom.is_finite() {
            return Err(Error::Numerical {
                context: "rls update",
                reason: format!("denominator γ + ΔT φᵀPφ = {denom:e}"),
            });
        }
        let k = self.cfg.alpha / denom;
        let mut new_theta_ok = true;
        for i in 0..d {
            let t = self.theta[i] + k * self.p_phi[i] * error;
            new_theta_ok &= t.is_finite();
            self.theta[i] = t;
        }
        let inv_lambda = 1.0 / self.cfg.forgetting;
        let mut trace = 0.0;
        // Upper triangle row by row (contiguous, vectorisable), then mirrored,
        // so that P stays exactly symmetric.
        for i in 0..d {
            let ki = k * self.p_phi[i];
            let row = &mut self.p[i * d + i..(i + 1) * d];
            for (pij, phj) in row.iter_mut().zip(&self.p_phi[i..]) {
                *pij = (*pij - ki * phj) * inv_lambda;
            }
            trace += self.p[i * d + i];
        }
        for i in 1..d {
            for j in 0..i {
                self.p[i * d + j] = self.p[j * d + i];
            }
        }
        let trace_limited = trace > self.cfg.max_trace;
        if trace_limited {
            let scale = self.cfg.max_trace / trace;
            self.p.iter_mut().for_each(|v| *v *= scale);
        }
        let mut reset = reset;
        if (0..d).any(|i| !(self.p[i * d + i] > 0.0)) {
            self.reset_covariance();
            reset = true;
        }
        if !new_theta_ok || !trace.is_finite() {
            return Err(Error::Numerical {
                context: "rls update",
                reason: "non-finite parameters or covariance".into(),
            });
        }
        Ok(RlsStep {
            yhat,
            error,
            trace_limited,
            covariance_reset: reset,
            phi_p_phi: s,
        })
    }

    /// Pφ into the scratch vector; returns φᵀPφ.
    fn p_times_phi(&mut self) -> f64 {
        let d = 2 * self.n;
        let mut s = 0.0;
        for i in 0..d {
            let row = &self.p[i * d..(i + 1) * d];
            let v: f64 = row.iter().zip(&self.phi).map(|(a, b)| a * b).sum();
            self.p_phi[i] = v;
            s += self.phi[i] * v;
        }
        s
    }

    /// Changes the tuning (α, γ, ΔT, forgetting, P₀, tr P bound) between
    /// samples; θ, P and the regressor are kept. The order and θ₀ of `cfg`
    /// are ignored (the order changes through [`resize`](Self::resize)).
    pub fn retune(&mut self, cfg: RlsConfig) -> Result<()> {
        let cfg = RlsConfig {
            order: self.n,
            theta0: None,
            ..cfg
        };
        cfg.validate()?;
        self.cfg = cfg;
        Ok(())
    }

    /// P ← P₀ (θ and the regressor are kept).
    pub fn reset_covariance(&mut self) {
        let d = 2 * self.n;
        self.p.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..d {
            self.p[i * d + i] = self.cfg.p0;
        }
    }

    /// Shifts y(t) and the applied input u(t) into the regressor.
    pub fn push(&mut self, y: f64, u: f64) {
        let n = self.n;
        self.phi[..n].rotate_right(1);
        self.phi[0] = -y;
        self.phi[n..].rotate_right(1);
        self.phi[n] = u;
    }

    /// Overwrites the regressor with past outputs `y_past` = [y(t), y(t−1), …]
    /// and inputs `u_past` = [u(t), u(t−1), …] (newest first, `order` each),
    /// as [`push`](Self::push) would have left it.
    pub fn set_history(&mut self, y_past: &[f64], u_past: &[f64]) {
        let n = self.n;
        for i in 0..n {
            self.phi[i] = -y_past.get(i).copied().unwrap_or(0.0);
            self.phi[n + i] = u_past.get(i).copied().unwrap_or(0.0);
        }
    }

    /// Changes the order to `order` (see the module docs for how θ and P
    /// carry over). The regressor keeps the shared history; new, older lags
    /// start at zero.
    pub fn resize(&mut self, order: usize) -> Result<()> {
        if order == 0 || order > MAX_ORDER {
            return Err(Error::invalid(
                "estimator.order",
                order,
                format!("must be 1..={MAX_ORDER}"),
            ));
        }
        let (old, new) = (self.n, order);
        let keep = old.min(new);
        let (d_old, d_new) = (2 * old, 2 * new);
        // Index of coefficient (block, lag) in a θ of order m.
        let idx = |m: usize, block: usize, lag: usize| block * m + lag;
        let mut theta = vec![0.0; d_new];
        let mut phi = vec![0.0; d_new];
        let mut p = vec![0.0; d_new * d_new];
        for i in 0..d_new {
            p[i * d_new + i] = self.cfg.p0;
        }
        for block in 0..2 {
            for lag in 0..keep {
                theta[idx(new, block, lag)] = self.theta[idx(old, block, lag)];
                phi[idx(new, block, lag)] = self.phi[idx(old, block, lag)];
                for block2 in 0..2 {
                    for lag2 in 0..keep {
                        p[idx(new, block, lag) * d_new + idx(new, block2, lag2)] =
                            self.p[idx(old, block, lag) * d_old + idx(old, block2, lag2)];
                    }
                }
            }
        }
        self.n = new;
        self.theta = theta;
        self.phi = phi;
        self.p = p;
        self.p_phi = vec![0.0; d_new];
        self.cfg.order = new;
        self.cfg.theta0 = None;
        Ok(())
    }
}

impl crate::snapshot::Save for Rls {
    fn save(&self, w: &mut crate::snapshot::SnapshotWriter) {
        w.usize(self.n);
        w.f64s(&self.theta);
        w.f64s(&self.p);
        w.f64s(&self.phi);
    }
}

impl crate::snapshot::Restore for Rls {
    fn restore(&mut self, r: &mut crate::snapshot::SnapshotReader<'_>) -> Result<()> {
        let n = r.usize()?;
        if n != self.n {
            self.resize(n)?;
        }
        r.f64s_into("estimator.theta", &mut self.theta)?;
        r.f64s_into("estimator.covariance", &mut self.p)?;
        r.f64s_into("estimator.regressor", &mut self.phi)?;
        Ok(())
    }
}
