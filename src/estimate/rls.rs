//! Recursive least squares on the ARX regressor (thesis 5.3, eqs 5.2–5.9).
//!
//! Model (5.2/5.3): y(t) = φᵀ(t) θ with
//! φ = [−y(t−1) … −y(t−n), u(t−1) … u(t−n)] (5.4) and θ = [a₁ … a_n, b₁ … b_n]
//! (5.5); with [`RlsConfig::b_extra`] = e > 0 (Clarke's extended B) B̂ has
//! nb = n + e coefficients, φ ends at u(t−n−e) and θ at b_{n+e}. Update
//! (5.8/5.9), with exponential forgetting λ added:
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
//! directions the data do not excite instead of inflating them. P is
//! exactly symmetric by construction: only its upper triangle is stored
//! and updated (Pφ is formed from it with one pass of fused dot/axpy
//! kernels); [`Rls::covariance`] mirrors it.
//!
//! **Loss of positive definiteness.** Over long runs on collinear data
//! (slowly varying signals make past outputs nearly equal) P becomes so
//! ill-conditioned that rounding makes it indefinite: φᵀPφ < 0 or a
//! non-positive diagonal. The update then resets P to P₀ (θ kept) and says so
//! in [`RlsStep::covariance_reset`], instead of failing or diverging.
//!
//! **Resizing** ([`Rls::resize`], [`Rls::restructure`]): to order n′ (and
//! e′ extra B coefficients), the coefficients a_i with i ≤ min(n, n′) and
//! b_i with i ≤ min(nb, nb′) keep their values, new ones start at 0; the
//! block of P for the kept coefficients (with its cross terms) is kept, new
//! rows and columns are zero off the diagonal and P₀ on it.

use crate::error::{positive, Error, Result};
use serde::Serialize;

/// Estimator configuration. `Default`: order 2, classical RLS (α = γ = ΔT = 1),
/// no forgetting, P₀ = 10⁶ (a vague prior: the data decide within a few samples), tr P ≤ 1e12, θ₀ = 0.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RlsConfig {
    /// Model order n = na. Default 2.
    pub order: usize,
    /// Extra B coefficients beyond the order, e: nb = n + e (Clarke et al.
    /// 1987's extended B polynomial). A dead time of up to e samples that
    /// the controller is not told shows as leading b̂ᵢ near zero, and GPC
    /// designs on the B̂ estimated. Default 0 (nb = na). A loop with MOD
    /// ([`ModGpc`](crate::order::controller::ModGpc)) returns it to 0 at
    /// MOD's first look-ahead.
    pub b_extra: usize,
    /// Gain α of eq. 5.8, in (0, ΔT]. Default 1.
    pub alpha: f64,
    /// Normalisation γ > 0 of eq. 5.8. Default 1.
    pub gamma: f64,
    /// ΔT of eqs 5.8/5.9 (the thesis: "the sampling period"). Default 1.
    pub delta_t: f64,
    /// Forgetting factor λ in (0, 1]. Default 1.
    pub forgetting: f64,
    /// Initial covariance P₀ = p0 · I, also for coefficients added by a resize. Default 1e6.
    pub p0: f64,
    /// Upper bound on tr P (windup guard). Default 1e12.
    pub max_trace: f64,
    /// Initial parameters [a₁ … a_n, b₁ … b_n] (the `b_extra` coefficients
    /// after b_n start at zero; or all na + nb of them); `None` = zeros.
    /// Default `None`.
    pub theta0: Option<Vec<f64>>,
}

impl Default for RlsConfig {
    fn default() -> Self {
        RlsConfig {
            order: 2,
            b_extra: 0,
            alpha: 1.0,
            gamma: 1.0,
            delta_t: 1.0,
            forgetting: 1.0,
            p0: 1e6,
            max_trace: 1e12,
            theta0: None,
        }
    }
}

/// Largest model order accepted.
pub const MAX_ORDER: usize = 64;

/// The variance gain 1 + Σaᵢ² of the ARX equation error A(q⁻¹)v that white
/// output noise v leaves in a model with Â = 1 + a₁q⁻¹ + … (`a` = a₁…):
/// a correct model's a-priori error has variance σ²·(1 + Σaᵢ²) per sample.
pub fn output_noise_gain(a: &[f64]) -> f64 {
    1.0 + a.iter().map(|x| x * x).sum::<f64>()
}

/// Largest [`RlsConfig::b_extra`] accepted.
pub const MAX_B_EXTRA: usize = 4;

/// The order and the extra B coefficients must lie in 1..=[`MAX_ORDER`]
/// and 0..=[`MAX_B_EXTRA`].
fn check_structure(order: usize, b_extra: usize) -> Result<()> {
    if order == 0 || order > MAX_ORDER {
        return Err(Error::invalid(
            "estimator.order",
            order,
            format!("must be 1..={MAX_ORDER}"),
        ));
    }
    if b_extra > MAX_B_EXTRA {
        return Err(Error::invalid(
            "estimator.b_extra",
            b_extra,
            format!("must be 0..={MAX_B_EXTRA}"),
        ));
    }
    Ok(())
}

impl RlsConfig {
    /// Checks every parameter, naming the offending one.
    pub fn validate(&self) -> Result<()> {
        check_structure(self.order, self.b_extra)?;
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
        if self.max_trace < self.p0 * (2 * self.order + self.b_extra) as f64 {
            return Err(Error::invalid(
                "estimator.max_trace",
                self.max_trace,
                "must be ≥ tr P₀ = (2·order + b_extra)·p0",
            ));
        }
        if let Some(t) = &self.theta0 {
            check_theta0(t, self.order, self.b_extra)?;
        }
        Ok(())
    }
}

/// θ₀ must hold 2·`order` finite values ([a₁ … a_n, b₁ … b_n]; the
/// `b_extra` coefficients after b_n start at zero) or all 2·`order` +
/// `b_extra`.
fn check_theta0(theta0: &[f64], order: usize, b_extra: usize) -> Result<()> {
    if theta0.len() != 2 * order && theta0.len() != 2 * order + b_extra {
        return Err(Error::invalid(
            "estimator.theta0",
            theta0.len(),
            format!("needs 2·order = {} values", 2 * order),
        ));
    }
    if let Some(v) = theta0.iter().find(|v| !v.is_finite()) {
        return Err(Error::invalid("estimator.theta0", v, "must be finite"));
    }
    Ok(())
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
    /// na (nb = na + `cfg.b_extra`).
    n: usize,
    theta: Vec<f64>,
    /// P, row-major (na + nb) × (na + nb).
    p: Vec<f64>,
    phi: Vec<f64>,
    p_phi: Vec<f64>,
}

impl Rls {
    /// A new estimator; the regressor starts at zero (system at rest).
    pub fn new(cfg: RlsConfig) -> Result<Self> {
        cfg.validate()?;
        let n = cfg.order;
        let nb = n + cfg.b_extra;
        let d = n + nb;
        let mut theta = vec![0.0; d];
        if let Some(t) = &cfg.theta0 {
            theta[..t.len()].copy_from_slice(t);
        }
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

    /// Model order n = na.
    pub fn order(&self) -> usize {
        self.n
    }

    /// nb = n + [`RlsConfig::b_extra`].
    pub fn nb(&self) -> usize {
        self.n + self.cfg.b_extra
    }

    /// Number of parameters na + nb.
    pub fn parameters(&self) -> usize {
        self.n + self.nb()
    }

    /// Current θ = [a₁ … a_n, b₁ … b_nb].
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// Estimated A coefficients a₁ … a_n.
    pub fn a(&self) -> &[f64] {
        &self.theta[..self.n]
    }

    /// Estimated B coefficients b₁ … b_nb.
    pub fn b(&self) -> &[f64] {
        &self.theta[self.n..]
    }

    /// Covariance P (row-major, (na + nb) × (na + nb), symmetric).
    pub fn covariance(&self) -> Vec<f64> {
        let d = self.parameters();
        let mut full = self.p.clone();
        for i in 1..d {
            for j in 0..i {
                full[i * d + j] = self.p[j * d + i];
            }
        }
        full
    }

    /// P_ij from the stored upper triangle.
    fn p_at(&self, i: usize, j: usize) -> f64 {
        let d = self.parameters();
        let (r, c) = if i <= j { (i, j) } else { (j, i) };
        self.p[r * d + c]
    }

    /// tr P.
    pub fn trace(&self) -> f64 {
        let d = self.parameters();
        (0..d).map(|i| self.p[i * d + i]).sum()
    }

    /// sᵀPs for s selecting B̂'s coefficients: the variance of the gain
    /// B̂(1) = Σb̂ is σ_e²·sᵀPs for an equation error of variance σ_e².
    pub fn gain_variance_factor(&self) -> f64 {
        let d = self.parameters();
        let mut sum = 0.0;
        for i in self.n..d {
            sum += self.p[i * d + i];
            for j in i + 1..d {
                sum += 2.0 * self.p[i * d + j];
            }
        }
        sum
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

    /// An estimator run over a record of samples (y(t), u(t)) in time
    /// order, each taken by [`update`](Self::update): one order's model of
    /// a log.
    ///
    /// ```
    /// use gpcmod::estimate::rls::{Rls, RlsConfig};
    /// // y(t) = 0.5 y(t−1) + u(t−1), A = 1 − 0.5q⁻¹, B = q⁻¹, driven by ±1.
    /// let mut y = 0.0;
    /// let record: Vec<(f64, f64)> = (0..50)
    ///     .map(|t| {
    ///         let u = if (t * 7) % 3 == 0 { 1.0 } else { -1.0 };
    ///         let sample = (y, u);
    ///         y = 0.5 * y + u;
    ///         sample
    ///     })
    ///     .collect();
    /// let cfg = RlsConfig { order: 1, ..RlsConfig::default() };
    /// let rls = Rls::over_record(cfg, record)?;
    /// approx::assert_abs_diff_eq!(rls.a()[0], -0.5, epsilon = 1e-6);
    /// approx::assert_abs_diff_eq!(rls.b()[0], 1.0, epsilon = 1e-6);
    /// # Ok::<(), gpcmod::Error>(())
    /// ```
    pub fn over_record(
        cfg: RlsConfig,
        record: impl IntoIterator<Item = (f64, f64)>,
    ) -> Result<Self> {
        let mut rls = Self::new(cfg)?;
        for (y, u) in record {
            rls.update(y, u)?;
        }
        Ok(rls)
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
        let d = self.parameters();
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
        // The upper triangle, row by row (contiguous, vectorisable).
        for i in 0..d {
            let ki = k * self.p_phi[i];
            let row = &mut self.p[i * d + i..(i + 1) * d];
            for (pij, phj) in row.iter_mut().zip(&self.p_phi[i..]) {
                *pij = (*pij - ki * phj) * inv_lambda;
            }
            trace += self.p[i * d + i];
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

    /// Pφ into the scratch vector from the upper triangle; returns φᵀPφ.
    /// Row i contributes P_ii φ_i + Σ_{j>i} P_ij φ_j to (Pφ)_i (a dot
    /// product) and P_ij φ_i to every (Pφ)_j, j > i (an axpy), both over
    /// the same contiguous slice.
    fn p_times_phi(&mut self) -> f64 {
        let d = self.parameters();
        self.p_phi.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..d {
            let row = &self.p[i * d + i..(i + 1) * d];
            let phi_i = self.phi[i];
            let dot = dot_axpy(
                &row[1..],
                &self.phi[i + 1..],
                &mut self.p_phi[i + 1..],
                phi_i,
            );
            self.p_phi[i] += row[0] * phi_i + dot;
        }
        dot4(&self.phi, &self.p_phi)
    }

    /// Changes the tuning (α, γ, ΔT, forgetting, P₀, tr P bound) between
    /// samples; θ, P and the regressor are kept. The order, `b_extra` and
    /// θ₀ of `cfg` are ignored (the order changes through
    /// [`resize`](Self::resize)).
    pub fn retune(&mut self, cfg: RlsConfig) -> Result<()> {
        let cfg = RlsConfig {
            order: self.n,
            b_extra: self.cfg.b_extra,
            theta0: None,
            ..cfg
        };
        cfg.validate()?;
        self.cfg = cfg;
        Ok(())
    }

    /// Starts over from θ = `theta0` at the current order with P = P₀·I;
    /// the regressor is kept. Allocates nothing. A `theta0` of another
    /// length than 2·order (the extra B coefficients then start at zero)
    /// or na + nb, or not finite, is refused with nothing changed.
    pub fn restart(&mut self, theta0: &[f64]) -> Result<()> {
        check_theta0(theta0, self.n, self.cfg.b_extra)?;
        self.theta.fill(0.0);
        self.theta[..theta0.len()].copy_from_slice(theta0);
        self.reset_covariance();
        Ok(())
    }

    /// P ← P₀ (θ and the regressor are kept).
    pub fn reset_covariance(&mut self) {
        self.set_covariance(self.cfg.p0);
    }

    /// P ← p0·I.
    fn set_covariance(&mut self, p0: f64) {
        let d = self.parameters();
        self.p.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..d {
            self.p[i * d + i] = p0;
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
    /// and inputs `u_past` = [u(t), u(t−1), …] (newest first, na and nb),
    /// as [`push`](Self::push) would have left it.
    pub fn set_history(&mut self, y_past: &[f64], u_past: &[f64]) {
        let n = self.n;
        for i in 0..n {
            self.phi[i] = -y_past.get(i).copied().unwrap_or(0.0);
        }
        for i in 0..self.nb() {
            self.phi[n + i] = u_past.get(i).copied().unwrap_or(0.0);
        }
    }

    /// Changes the order to `order` (see the module docs for how θ and P
    /// carry over). The regressor keeps the shared history; new, older lags
    /// start at zero.
    pub fn resize(&mut self, order: usize) -> Result<()> {
        self.restructure(order, self.cfg.b_extra)
    }

    /// Changes the order to `order` and the extra B coefficients to
    /// `b_extra` (nb = `order` + `b_extra`), carrying θ, P and the regressor
    /// over as [`resize`](Self::resize) does.
    pub fn restructure(&mut self, order: usize, b_extra: usize) -> Result<()> {
        check_structure(order, b_extra)?;
        let (old, new) = (self.n, order);
        let (old_nb, new_nb) = (self.nb(), order + b_extra);
        let d_new = new + new_nb;
        // Index of coefficient (block, lag) in a θ with m A coefficients,
        // and the lags a block holds before and after.
        let idx = |m: usize, block: usize, lag: usize| block * m + lag;
        let lags = |block: usize| {
            if block == 0 {
                old.min(new)
            } else {
                old_nb.min(new_nb)
            }
        };
        let mut theta = vec![0.0; d_new];
        let mut phi = vec![0.0; d_new];
        let mut p = vec![0.0; d_new * d_new];
        for i in 0..d_new {
            p[i * d_new + i] = self.cfg.p0;
        }
        for block in 0..2 {
            for lag in 0..lags(block) {
                theta[idx(new, block, lag)] = self.theta[idx(old, block, lag)];
                phi[idx(new, block, lag)] = self.phi[idx(old, block, lag)];
                for block2 in 0..2 {
                    for lag2 in 0..lags(block2) {
                        p[idx(new, block, lag) * d_new + idx(new, block2, lag2)] =
                            self.p_at(idx(old, block, lag), idx(old, block2, lag2));
                    }
                }
            }
        }
        self.n = new;
        self.cfg.b_extra = b_extra;
        self.theta = theta;
        self.phi = phi;
        self.p = p;
        self.p_phi = vec![0.0; d_new];
        self.cfg.order = new;
        self.cfg.theta0 = None;
        Ok(())
    }

    /// Changes the order to `order` and re-estimates over the last `window`
    /// samples of the data: θ starts from the shared coefficients
    /// ([`resize`](Self::resize)), P from P₀, and the `window` newest
    /// samples are replayed through the update (5.8/5.9). `y` = [y(t),
    /// y(t−1), …] and `u` = [u(t), u(t−1), …] (newest first, the applied
    /// inputs) must hold `window + order` samples; fewer shorten the window.
    /// The regressor ends as [`set_history`](Self::set_history) would leave
    /// it, so the next prediction uses the true past. On an error the
    /// estimator is left as it was.
    pub fn refit(&mut self, order: usize, y: &[f64], u: &[f64], window: usize) -> Result<()> {
        self.refit_from(order, y, u, window, self.cfg.p0)
    }

    /// [`refit`](Self::refit) from P = `p0`·I instead of the configured P₀
    /// (e.g. P₀ scaled to the signals' level, so that the prior's weight
    /// relative to the window's data does not depend on the amplitude);
    /// the configured P₀ stays for later coefficients.
    pub fn refit_from(
        &mut self,
        order: usize,
        y: &[f64],
        u: &[f64],
        window: usize,
        p0: f64,
    ) -> Result<()> {
        crate::error::positive("estimator.p0", p0)?;
        let available = y.len().min(u.len());
        for (yk, uk) in y[..available].iter().zip(&u[..available]) {
            crate::error::finite_sample(*yk, *uk)?;
        }
        let mut next = self.clone();
        next.resize(order)?;
        next.set_covariance(p0);
        let w = window.min(available.saturating_sub(next.nb()));
        next.set_history(&y[w..], &u[w..]);
        for i in (0..w).rev() {
            next.observe(y[i])?;
            next.push(y[i], u[i]);
        }
        *self = next;
        Ok(())
    }
}

impl crate::snapshot::Save for Rls {
    fn save(&self, w: &mut crate::snapshot::SnapshotWriter) {
        w.usize(self.n);
        w.usize(self.cfg.b_extra);
        w.f64s(&self.theta);
        w.f64s(&self.p);
        w.f64s(&self.phi);
    }
}

impl crate::snapshot::Restore for Rls {
    fn restore(&mut self, r: &mut crate::snapshot::SnapshotReader<'_>) -> Result<()> {
        let n = r.usize()?;
        let b_extra = r.usize()?;
        if n != self.n || b_extra != self.cfg.b_extra {
            self.restructure(n, b_extra)?;
        }
        r.f64s_into("estimator.theta", &mut self.theta)?;
        r.f64s_into("estimator.covariance", &mut self.p)?;
        r.f64s_into("estimator.regressor", &mut self.phi)?;
        for (name, values) in [
            ("snapshot.estimator.theta", &self.theta),
            ("snapshot.estimator.covariance", &self.p),
            ("snapshot.estimator.regressor", &self.phi),
        ] {
            if let Some(v) = values.iter().find(|v| !v.is_finite()) {
                return Err(Error::invalid(name, v, "must be finite"));
            }
        }
        Ok(())
    }
}

/// Σ aᵢbᵢ with four independent partial sums (instruction-level parallelism;
/// a single running sum is one long dependency chain).
fn dot4(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a4, b4) = (a[..n].chunks_exact(4), b[..n].chunks_exact(4));
    let (ra, rb) = (a4.remainder(), b4.remainder());
    let mut acc = [0.0f64; 4];
    for (x, y) in a4.zip(b4) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Returns Σ rowⱼ xⱼ and adds `scale`·rowⱼ to outⱼ, in one pass.
fn dot_axpy(row: &[f64], x: &[f64], out: &mut [f64], scale: f64) -> f64 {
    let n = row.len();
    let (r4, x4, o4) = (
        row.chunks_exact(4),
        x[..n].chunks_exact(4),
        out[..n].chunks_exact_mut(4),
    );
    let (rr, xr) = (r4.remainder(), x4.remainder());
    let mut acc = [0.0f64; 4];
    for ((r, x), o) in r4.zip(x4).zip(o4) {
        for l in 0..4 {
            acc[l] += r[l] * x[l];
            o[l] += scale * r[l];
        }
    }
    let done = n - rr.len();
    let mut tail = 0.0;
    for (j, (r, x)) in rr.iter().zip(xr).enumerate() {
        tail += r * x;
        out[done + j] += scale * r;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}
