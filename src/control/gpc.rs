//! Generalized Predictive Control (Clarke et al. 1987; thesis 2.3.2,
//! eqs 2.6–2.13) on the CARIMA model A y(t) = B u(t−1) + ξ/Δ, C = 1.
//!
//! Predictions ŷ = G Δu + f (2.11) for j = N1..N2 come from the Diophantine
//! recursion of [`crate::control::diophantine`]; the control increments minimise
//!
//! ```text
//! J_gpc = Σ_{j=N1}^{N2} (ŷ(t+j) − w(t+j))² + λ Σ_{k=1}^{Nu} Δu(t+k−1)²      (2.7)
//! Δu = (GᵀG + λI)⁻¹ Gᵀ (w − f)                                               (2.12)
//! u(t) = u(t−1) + first element of Δu                                        (2.13)
//! ```
//!
//! G (N2−N1+1 × Nu) holds the step-response coefficients g_{j−1−k}. The
//! Nu × Nu system is solved by an in-place Cholesky factorisation on
//! preallocated buffers, so [`Gpc::compute`] never allocates.
//!
//! **Observer polynomial T** (Clarke & Mohtadi 1989; Yoon & Clarke 1995).
//! With the noise model A y = B u(t−1) + T ξ/Δ, T = (1 − t q⁻¹)^k, the
//! predictor works on the filtered signals y_f = y/T and Δu_f = Δu/T, on
//! which the noise is white: AΔ y_f(t) = B Δu_f(t−1) + ξ(t). The free
//! response is the filtered model run forward from the filtered past with
//! every future Δu = 0 (so Δu_f(t+m) = Δu_f's own decay under 1/T), mapped
//! back by y = T y_f:
//!
//! ```text
//! f(t+j) = Σ_{i=0}^{k} t_i ŷ_f(t+j−i),   ŷ_f(s) = y_f(s) for s ≤ t
//! ```
//!
//! The forced response G is T's no more (T/T cancels), so T leaves the
//! servo response to a setpoint change unchanged and shapes only how the
//! loop answers to what the model does not predict: measurement noise and
//! unmodelled dynamics, filtered by 1/T before they reach Δu. With T = 1 the
//! free response is that of eqs 2.9–2.11.

use crate::control::diophantine::{a_tilde, recurse};
use crate::error::{Error, Result};
use serde::Serialize;

/// GPC design parameters. `Default`: N1 = 1, N2 = 30, Nu = 1, λ = 0.1,
/// T = 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GpcConfig {
    /// Minimum output horizon N1 ≥ 1. Default 1.
    pub n1: usize,
    /// Maximum output horizon N2 ≥ N1. Default 30.
    pub n2: usize,
    /// Control horizon 1 ≤ Nu ≤ N2 − N1 + 1. Default 1.
    pub nu: usize,
    /// Control weighting λ ≥ 0. Default 0.1.
    pub lambda: f64,
    /// Root t ∈ [0, 1) of the observer polynomial T = (1 − t q⁻¹)^k. Default
    /// 0 (T = 1).
    pub t_pole: f64,
    /// Degree k ≤ [`MAX_T_DEGREE`] of T. Default 1 (T = 1 while `t_pole` = 0).
    pub t_degree: usize,
}

impl Default for GpcConfig {
    fn default() -> Self {
        GpcConfig {
            n1: 1,
            n2: 30,
            nu: 1,
            lambda: 0.1,
            t_pole: 0.0,
            t_degree: 1,
        }
    }
}

/// Largest degree of the observer polynomial T.
pub const MAX_T_DEGREE: usize = 4;

/// The coefficients of T = (1 − t q⁻¹)^k, `[1, t₁, …, t_k]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observer {
    coef: [f64; MAX_T_DEGREE + 1],
    degree: usize,
}

impl Observer {
    /// T of a configuration; T = 1 (degree 0) when `t_pole` or `t_degree` is 0.
    pub fn of(cfg: &GpcConfig) -> Self {
        let mut coef = [0.0; MAX_T_DEGREE + 1];
        coef[0] = 1.0;
        let degree = if cfg.t_pole == 0.0 {
            0
        } else {
            cfg.t_degree.min(MAX_T_DEGREE)
        };
        for _ in 0..degree {
            for i in (1..=MAX_T_DEGREE).rev() {
                coef[i] -= cfg.t_pole * coef[i - 1];
            }
        }
        Observer { coef, degree }
    }

    /// T = 1: no filtering.
    pub fn is_identity(&self) -> bool {
        self.degree == 0
    }

    /// deg T.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// `[1, t₁, …, t_k]`.
    pub fn coefficients(&self) -> &[f64] {
        &self.coef[..=self.degree]
    }

    /// x_f(t) = x(t) − Σ_{i≥1} t_i x_f(t−i): the newest sample of x/T, from
    /// x(t) and the filtered past `past` = [x_f(t−1), x_f(t−2), …] (≥ k values).
    ///
    /// ```
    /// use gpcmod::control::gpc::{GpcConfig, Observer};
    /// // T = 1 − 0.5q⁻¹: a unit step filtered by 1/T climbs 1, 1.5, 1.75.
    /// let t = Observer::of(&GpcConfig { t_pole: 0.5, ..GpcConfig::default() });
    /// let mut past = [0.0; 3];
    /// for _ in 0..3 {
    ///     let x = t.filter(1.0, &past);
    ///     past.rotate_right(1);
    ///     past[0] = x;
    /// }
    /// assert_eq!(past, [1.75, 1.5, 1.0]);
    /// ```
    pub fn filter(&self, x: f64, past: &[f64]) -> f64 {
        x - self.coef[1..=self.degree]
            .iter()
            .zip(past)
            .map(|(t, p)| t * p)
            .sum::<f64>()
    }
}

/// Largest output horizon accepted: with [`MAX_CONTROL_HORIZON`] it bounds
/// one GPC evaluation to about 1.3 ms (N2 = 1000, Nu = 50; the thesis's
/// longest is N2 = 200).
pub const MAX_HORIZON: usize = 1_000;
/// Largest control horizon accepted (the thesis's longest is Nu = 10).
pub const MAX_CONTROL_HORIZON: usize = 50;

impl GpcConfig {
    /// Checks N1 ≥ 1, N2 ≥ N1, 1 ≤ Nu ≤ N2 − N1 + 1, λ ≥ 0 finite.
    pub fn validate(&self) -> Result<()> {
        if self.n1 == 0 {
            return Err(Error::invalid("gpc.n1", self.n1, "must be ≥ 1"));
        }
        if self.n2 < self.n1 || self.n2 > MAX_HORIZON {
            return Err(Error::invalid(
                "gpc.n2",
                self.n2,
                format!("must be in gpc.n1 = {} ..= {MAX_HORIZON}", self.n1),
            ));
        }
        if self.nu == 0 || self.nu > (self.n2 - self.n1 + 1).min(MAX_CONTROL_HORIZON) {
            return Err(Error::invalid(
                "gpc.nu",
                self.nu,
                format!(
                    "must be 1..=min(N2 − N1 + 1, {MAX_CONTROL_HORIZON}) = {}",
                    (self.n2 - self.n1 + 1).min(MAX_CONTROL_HORIZON)
                ),
            ));
        }
        if !(self.lambda >= 0.0 && self.lambda.is_finite()) {
            return Err(Error::invalid(
                "gpc.lambda",
                self.lambda,
                "must be finite and ≥ 0",
            ));
        }
        if !(0.0..1.0).contains(&self.t_pole) {
            return Err(Error::invalid(
                "gpc.t_pole",
                self.t_pole,
                "must be in [0, 1): T = (1 − t q⁻¹)^k must be stable (its root inside the unit circle) and not oscillate",
            ));
        }
        if self.t_degree > MAX_T_DEGREE {
            return Err(Error::invalid(
                "gpc.t_degree",
                self.t_degree,
                format!("must be ≤ {MAX_T_DEGREE}"),
            ));
        }
        Ok(())
    }
}

/// One GPC evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GpcStep {
    /// Optimal, unconstrained increment Δu(t).
    pub du: f64,
    /// J_gpc (2.7) at the optimal plan.
    pub cost: f64,
}

/// The GPC law with its scratch buffers.
#[derive(Debug, Clone)]
pub struct Gpc {
    cfg: GpcConfig,
    at: Vec<f64>,
    f: Vec<f64>,
    h: Vec<f64>,
    g: Vec<f64>,
    free: Vec<f64>,
    m: Vec<f64>,
    r: Vec<f64>,
    observer: Observer,
    /// The filtered output's past and prediction (T ≠ 1), oldest first.
    y_run: Vec<f64>,
    /// The filtered increments' past and future (T ≠ 1), oldest first.
    du_run: Vec<f64>,
}

impl Gpc {
    /// A controller for models of order up to (na, nb) and horizons up to `cfg.n2`.
    pub fn new(cfg: GpcConfig, na: usize, nb: usize) -> Result<Self> {
        cfg.validate()?;
        // The largest model an adaptive loop hands over: B extended and delayed.
        let most = crate::estimate::rls::MAX_ORDER
            + crate::estimate::rls::MAX_B_EXTRA
            + crate::control::adaptive::MAX_DELAY;
        for (name, degree) in [("gpc.na", na), ("gpc.nb", nb)] {
            if degree > most {
                return Err(Error::invalid(name, degree, format!("must be ≤ {most}")));
            }
        }
        let mut gpc = Gpc {
            cfg,
            at: vec![],
            f: vec![],
            h: vec![],
            g: vec![],
            free: vec![],
            m: vec![],
            r: vec![],
            observer: Observer::of(&cfg),
            y_run: vec![],
            du_run: vec![],
        };
        gpc.reserve(na, nb, cfg.n2);
        Ok(gpc)
    }

    fn reserve(&mut self, na: usize, nb: usize, n2: usize) {
        self.at.resize(na + 2, 0.0);
        self.f.resize(na + 1, 0.0);
        self.h.resize(nb.saturating_sub(1), 0.0);
        self.g.resize(n2, 0.0);
        self.free.resize(n2, 0.0);
        self.m.resize(self.cfg.nu * self.cfg.nu, 0.0);
        self.r.resize(self.cfg.nu, 0.0);
        self.y_run.resize((na + 1).max(MAX_T_DEGREE) + n2, 0.0);
        self.du_run.resize(nb.max(MAX_T_DEGREE) + n2, 0.0);
    }

    /// Sets aside room for models of up to `na` and `nb` coefficients at
    /// the current horizon, so that a later order or dead-time change
    /// (a longer B̂ = [0 … 0, b̂]) allocates nothing in [`compute`](Self::compute).
    pub fn reserve_for(&mut self, na: usize, nb: usize) {
        let n2 = self.g.len().max(self.cfg.n2);
        let room = |v: &mut Vec<f64>, len: usize| v.reserve(len.saturating_sub(v.len()));
        room(&mut self.at, na + 2);
        room(&mut self.f, na + 1);
        room(&mut self.h, nb.saturating_sub(1));
        room(&mut self.y_run, (na + 1).max(MAX_T_DEGREE) + n2);
        room(&mut self.du_run, nb.max(MAX_T_DEGREE) + n2);
    }

    /// The configuration.
    pub fn config(&self) -> &GpcConfig {
        &self.cfg
    }

    /// The observer polynomial T in use.
    pub fn observer(&self) -> &Observer {
        &self.observer
    }

    /// Changes the design parameters (e.g. the N2 schedule of thesis 4.3.3).
    pub fn set_config(&mut self, cfg: GpcConfig) -> Result<()> {
        cfg.validate()?;
        self.cfg = cfg;
        self.observer = Observer::of(&cfg);
        let (na, nb) = (self.f.len() - 1, self.h.len() + 1);
        self.reserve(na, nb, cfg.n2.max(self.g.len()));
        Ok(())
    }

    /// Computes Δu(t) for the model a = [a₁…a_na], b = [b₁…b_nb]
    /// (y(t) = −Σaᵢy(t−i) + Σbᵢu(t−i)), past outputs `y_past` = [y(t), y(t−1), …]
    /// (≥ na + 1 values), past increments `du_past` = [Δu(t−1), Δu(t−2), …]
    /// (≥ nb − 1 values) and future setpoints `w` = [w(t+1), …] (≥ N2 values).
    ///
    /// With an observer T ≠ 1 ([`GpcConfig::t_pole`]), `y_past` and
    /// `du_past` are the filtered y/T and Δu/T ([`Observer::filter`]), with
    /// at least deg T values each.
    pub fn compute(
        &mut self,
        a: &[f64],
        b: &[f64],
        y_past: &[f64],
        du_past: &[f64],
        w: &[f64],
    ) -> Result<GpcStep> {
        let (na, nb) = (a.len(), b.len());
        let cfg = self.cfg;
        let k = self.observer.degree();
        if nb == 0
            || y_past.len() < (na + 1).max(k)
            || du_past.len() + 1 < nb
            || du_past.len() < k
            || w.len() < cfg.n2
        {
            return Err(Error::Numerical {
                context: "gpc",
                reason: "history or setpoint preview too short".into(),
            });
        }
        if self.at.len() != na + 2 || self.h.len() != nb - 1 || self.g.len() < cfg.n2 {
            self.reserve(na, nb, cfg.n2);
        }
        a_tilde(a, &mut self.at);
        let filtered = !self.observer.is_identity();
        let (g, free) = (&mut self.g, &mut self.free);
        recurse(
            &self.at,
            b,
            cfg.n2,
            &mut self.f,
            &mut self.h,
            |j, gj, fj, hj| {
                g[j - 1] = gj;
                if !filtered {
                    let fy: f64 = fj.iter().zip(y_past).map(|(c, y)| c * y).sum();
                    let fu: f64 = hj.iter().zip(du_past).map(|(c, d)| c * d).sum();
                    free[j - 1] = fy + fu;
                }
            },
        );
        if filtered {
            self.filtered_free_response(b, y_past, du_past);
        }
        // Normal equations over rows j = N1..N2: G[j][k] = g[j−1−k].
        let nu = cfg.nu;
        for p in 0..nu {
            let mut rp = 0.0;
            for j in cfg.n1..=cfg.n2 {
                if j > p {
                    rp += self.g[j - 1 - p] * (w[j - 1] - self.free[j - 1]);
                }
            }
            self.r[p] = rp;
            for q in p..nu {
                let mut s = 0.0;
                for j in cfg.n1.max(q + 1)..=cfg.n2 {
                    s += self.g[j - 1 - p] * self.g[j - 1 - q];
                }
                if p == q {
                    s += cfg.lambda;
                }
                self.m[p * nu + q] = s;
                self.m[q * nu + p] = s;
            }
        }
        let x0 = cholesky_solve_first(&mut self.m, &mut self.r, nu)?;
        // J_gpc at the optimum: r now holds the full solution vector.
        let mut cost = 0.0;
        for j in cfg.n1..=cfg.n2 {
            let mut yj = self.free[j - 1];
            for k in 0..nu.min(j) {
                yj += self.g[j - 1 - k] * self.r[k];
            }
            cost += (yj - w[j - 1]).powi(2);
        }
        cost += cfg.lambda * self.r.iter().map(|x| x * x).sum::<f64>();
        if !x0.is_finite() || !cost.is_finite() {
            let reason = if x0.is_finite() {
                format!("the predicted cost overflows at the control increment {x0:e}")
            } else {
                format!("non-finite control increment {x0}")
            };
            return Err(Error::Numerical {
                context: "gpc",
                reason,
            });
        }
        Ok(GpcStep { du: x0, cost })
    }

    /// The free response with T ≠ 1 (module docs): the filtered model
    /// AΔ y_f = B Δu_f run N2 samples forward with every future Δu = 0, then
    /// f(t+j) = T ŷ_f(t+j).
    fn filtered_free_response(&mut self, b: &[f64], y_past: &[f64], du_past: &[f64]) {
        let t = self.observer.coefficients();
        let k = t.len() - 1;
        let n2 = self.cfg.n2;
        let py = (self.at.len() - 1).max(k);
        let pu = b.len().saturating_sub(1).max(k);
        let (ys, us) = (&mut self.y_run, &mut self.du_run);
        for i in 0..py {
            ys[py - 1 - i] = y_past[i];
        }
        for i in 0..pu {
            us[pu - 1 - i] = du_past[i];
        }
        for m in 0..n2 {
            // Δu(t+m) = 0: Δu_f(t+m) = −Σ t_i Δu_f(t+m−i).
            us[pu + m] = -(1..=k).map(|i| t[i] * us[pu + m - i]).sum::<f64>();
        }
        for j in 1..=n2 {
            let now = py - 1 + j;
            let mut yj = 0.0;
            for (i, at) in self.at.iter().enumerate().skip(1) {
                yj -= at * ys[now - i];
            }
            for (i, bi) in b.iter().enumerate() {
                yj += bi * us[pu + j - 1 - i];
            }
            ys[now] = yj;
            self.free[j - 1] = (0..=k).map(|i| t[i] * ys[now - i]).sum();
        }
    }

    /// Step-response coefficients g₀…g_{N2−1} of the last [`compute`](Self::compute).
    pub fn step_response(&self) -> &[f64] {
        &self.g[..self.cfg.n2]
    }

    /// Free response f(t+1)…f(t+N2) of the last [`compute`](Self::compute).
    pub fn free_response(&self) -> &[f64] {
        &self.free[..self.cfg.n2]
    }
}

/// Solves M x = r in place (M symmetric positive definite, n × n row-major),
/// leaving x in `r`; returns x₀. Rejects an ill-conditioned M by its pivots.
fn cholesky_solve_first(m: &mut [f64], r: &mut [f64], n: usize) -> Result<f64> {
    const MIN_PIVOT_RATIO: f64 = 1e-14;
    let largest = (0..n).fold(0.0f64, |acc, i| acc.max(m[i * n + i].abs()));
    crate::linalg::cholesky_solve(m, r, n, MIN_PIVOT_RATIO).map_err(|d| Error::Numerical {
        context: "gpc",
        reason: format!(
            "GᵀG + λI is singular or ill-conditioned: pivot {d:e} against a largest diagonal of {largest:e} (at most {MIN_PIVOT_RATIO:e} of it); the model's step response is degenerate (no input gain, or an estimate that has run away) — a larger λ regularises the law"
        ),
    })?;
    Ok(r[0])
}
