//! Augmented UD identification (Niu, Xiao & Fisher 1992): the parameters and
//! loss functions of every ARX order 1..n from one UD-factorised recursion of
//! dimension 2n + 1, at about the cost of one RLS step of that dimension.
//!
//! The augmented regressor, oldest first, is
//!
//! ```text
//! φ(t) = [−y(t−n), u(t−n), −y(t−n+1), u(t−n+1), …, −y(t−1), u(t−1), −y(t)]ᵀ
//! ```
//!
//! and C(t) = [Σ λ^{t−τ} φφᵀ + λᵗ I/p₀]⁻¹ = U D Uᵀ (U unit upper triangular)
//! is updated by Bierman's UD measurement update with "noise" λ, then D /= λ
//! (exponentially weighted least squares). Since S = C⁻¹ = U⁻ᵀD⁻¹U⁻¹, the
//! vector Uᵀφ holds the least-squares residuals of each element regressed on
//! all the elements before it. Column 2k+1 (the entry −y(t−n+k)) therefore
//! holds the order-k model: a_l = U[(y, lag l), 2k+1], b_l = U[(u, lag l), 2k+1],
//! and 1/D[2k+1] its loss (residual sum, prior included).
//!
//! **Time shift.** Column 2k+1 regresses y(t−n+k) on its own k past lags: at
//! time t the order-k estimate is the one an order-k RLS has at t − (n − k),
//! exactly (λ = 1, same p₀, zero initial history; tested to 1e-9). With
//! λ < 1 the two differ by the weight of the prior, λᵗ against λ^{t−(n−k)}, which
//! decays away.
//!
//! **Windup guard.** Each entry of D is capped at [`MAX_D`] = 1e12, the UD
//! counterpart of the RLS trace bound: with λ < 1 and poor excitation the
//! unexcited directions would otherwise grow as λ⁻ᵗ and overflow.

use crate::error::{positive, Error, Result};

/// Cap on the entries of D (the windup guard of the UD recursion).
pub const MAX_D: f64 = 1e12;

/// The AUD estimator for orders 1..=`n_max`.
#[derive(Debug, Clone)]
pub struct Aud {
    n: usize,
    m: usize,
    forgetting: f64,
    /// U, column-major m × m (unit upper triangular; only i < j is used):
    /// U(i, j) at `j * m + i`, so that each column — one order's model — is
    /// contiguous and the update loops vectorise.
    u: Vec<f64>,
    /// D.
    d: Vec<f64>,
    phi: Vec<f64>,
    f: Vec<f64>,
    v: Vec<f64>,
    k: Vec<f64>,
    samples: u64,
    /// p₀ (the prior's share of each loss is λᵗ/p₀).
    d_prior: f64,
}

impl Aud {
    /// Orders 1..=`n_max`, forgetting λ ∈ (0, 1], initial C = p₀ I.
    pub fn new(n_max: usize, forgetting: f64, p0: f64) -> Result<Self> {
        if n_max == 0 || n_max > crate::estimate::rls::MAX_ORDER {
            return Err(Error::invalid(
                "aud.n_max",
                n_max,
                format!("must be 1..={}", crate::estimate::rls::MAX_ORDER),
            ));
        }
        if !(forgetting > 0.0 && forgetting <= 1.0) {
            return Err(Error::invalid(
                "aud.forgetting",
                forgetting,
                "must be in (0, 1]",
            ));
        }
        positive("aud.p0", p0)?;
        let m = 2 * n_max + 1;
        let mut u = vec![0.0; m * m];
        for i in 0..m {
            u[i * m + i] = 1.0;
        }
        Ok(Aud {
            n: n_max,
            m,
            forgetting,
            u,
            d: vec![p0; m],
            phi: vec![0.0; m],
            f: vec![0.0; m],
            v: vec![0.0; m],
            k: vec![0.0; m],
            samples: 0,
            d_prior: p0,
        })
    }

    /// Largest order.
    pub fn max_order(&self) -> usize {
        self.n
    }

    /// Samples processed.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Takes y(t) and the input u(t) applied at t; the history of previous
    /// calls forms the regressor. Non-finite data are rejected with no change.
    pub fn update(&mut self, y: f64, u: f64) -> Result<()> {
        crate::error::finite_sample(y, u)?;
        let m = self.m;
        self.phi[m - 1] = -y;
        self.bierman();
        // Shift: drop the oldest pair, append (−y(t), u(t)) as the newest lag.
        self.phi.copy_within(2..m, 0);
        self.phi[m - 3] = -y;
        self.phi[m - 2] = u;
        self.samples += 1;
        if self.d.iter().any(|d| !d.is_finite() || *d <= 0.0) {
            return Err(Error::Numerical {
                context: "aud",
                reason: "D lost positivity or finiteness".into(),
            });
        }
        Ok(())
    }

    /// Shifts y(t) and u(t) into the regressor without an update: a
    /// sample known before the estimation starts (initial conditions).
    /// Non-finite data are rejected with no change.
    pub fn push(&mut self, y: f64, u: f64) -> Result<()> {
        crate::error::finite_sample(y, u)?;
        let m = self.m;
        self.phi.copy_within(2..m, 0);
        self.phi[m - 3] = -y;
        self.phi[m - 2] = u;
        Ok(())
    }

    /// Bierman's UD update of C with regressor φ and noise λ, then C /= λ.
    fn bierman(&mut self) {
        let m = self.m;
        let lambda = self.forgetting;
        // f = Uᵀφ, v = D f.
        for j in 0..m {
            let col = &self.u[j * m..j * m + j];
            let s = self.phi[j]
                + col
                    .iter()
                    .zip(&self.phi[..j])
                    .map(|(a, b)| a * b)
                    .sum::<f64>();
            self.f[j] = s;
            self.v[j] = self.d[j] * s;
        }
        let mut alpha = lambda;
        for j in 0..m {
            let prev = alpha;
            alpha += self.f[j] * self.v[j];
            // Windup guard: with λ < 1, unexcited directions would grow as
            // λ⁻ᵗ until they overflow; cap them (C stays positive definite).
            self.d[j] = (self.d[j] * prev / alpha / lambda).min(MAX_D);
            let p = -self.f[j] / prev;
            self.k[j] = self.v[j];
            let vj = self.v[j];
            let col = &mut self.u[j * m..j * m + j];
            for (uij, ki) in col.iter_mut().zip(&mut self.k[..j]) {
                let old = *uij;
                *uij = old + *ki * p;
                *ki += old * vj;
            }
        }
    }

    /// The order-k model [a₁…a_k, b₁…b_k] (see the module docs for its time shift).
    pub fn parameters(&self, k: usize) -> Result<Vec<f64>> {
        self.check(k)?;
        let m = self.m;
        let col = 2 * k; // 0-based position of −y(t−n+k)
        let mut theta = vec![0.0; 2 * k];
        // Element at position col − 2l is −y(·−l), col − 2l + 1 is u(·−l).
        for l in 1..=k {
            theta[l - 1] = self.u[col * m + (col - 2 * l)];
            theta[k + l - 1] = self.u[col * m + (col - 2 * l + 1)];
        }
        Ok(theta)
    }

    /// Loss of the order-k model: 1/D[2k+1] (weighted residual sum, prior included).
    pub fn loss(&self, k: usize) -> Result<f64> {
        self.check(k)?;
        Ok(1.0 / self.d[2 * k])
    }

    /// Order k's model and loss brought up to the last sample: AUD's
    /// order-k estimate, which lags by n − k samples (module docs), is
    /// carried through those samples by n − k RLS steps of dimension 2k,
    /// from its own θ_k and covariance P_k = U_k D_k U_kᵀ (the leading block
    /// of U D Uᵀ: the inverse of the leading block of the information).
    /// The loss then covers every sample, as a separate RLS of order k
    /// would have it, without the target element's prior share λᵗ/p₀.
    /// Returns ([a₁…a_k, b₁…b_k], loss); costs O((n − k) k²).
    pub fn caught_up(&self, k: usize) -> Result<(Vec<f64>, f64)> {
        self.check(k)?;
        let (m, c, lambda) = (self.m, 2 * k, self.forgetting);
        // θ and P in AUD's element order (oldest lag first, interleaved).
        let mut theta: Vec<f64> = (0..c).map(|i| self.u[c * m + i]).collect();
        let mut p = vec![0.0; c * c];
        for i in 0..c {
            for j in i..c {
                // (U D Uᵀ)_ij = Σ_l U_il D_l U_jl over l ≥ max(i, j) = j, l < c.
                let uil = |l: usize| if l == i { 1.0 } else { self.u[l * m + i] };
                let ujl = |l: usize| if l == j { 1.0 } else { self.u[l * m + j] };
                let v: f64 = (j..c).map(|l| uil(l) * self.d[l] * ujl(l)).sum();
                p[i * c + j] = v;
                p[j * c + i] = v;
            }
        }
        let mut loss = 1.0 / self.d[c];
        // The history: pair j of φ (positions 2j, 2j + 1) is (−y, u) at
        // time T − n + 1 + j; the order-k model has seen targets up to
        // T − n + k, so the catch-up targets are pairs k..n−1.
        let hist = &self.phi[..m - 1];
        let available = (self.samples as usize).min(self.n);
        let lagged = self.n - k;
        let mut px = vec![0.0; c];
        for step in 0..lagged {
            let target_pair = k + step;
            // Before the log is n samples long the missing pairs were zero
            // history, which an RLS started at the first sample sees too.
            if target_pair + available < self.n {
                continue;
            }
            let x = &hist[2 * step..2 * step + c];
            let y = -hist[2 * target_pair];
            let e = y - theta.iter().zip(x).map(|(a, b)| a * b).sum::<f64>();
            for (i, pi) in px.iter_mut().enumerate() {
                *pi = p[i * c..(i + 1) * c]
                    .iter()
                    .zip(x)
                    .map(|(a, b)| a * b)
                    .sum();
            }
            let sx: f64 = px.iter().zip(x).map(|(a, b)| a * b).sum();
            let denom = lambda + sx;
            for (t, pi) in theta.iter_mut().zip(&px) {
                *t += pi * e / denom;
            }
            for i in 0..c {
                for j in 0..c {
                    p[i * c + j] = (p[i * c + j] - px[i] * px[j] / denom) / lambda;
                }
            }
            loss = lambda * loss + lambda * e * e / denom;
        }
        loss -= lambda.powf(self.samples as f64) / self.d_prior;
        let mut out = vec![0.0; c];
        for l in 1..=k {
            out[l - 1] = theta[c - 2 * l];
            out[k + l - 1] = theta[c - 2 * l + 1];
        }
        if !loss.is_finite() || out.iter().any(|v| !v.is_finite()) {
            return Err(Error::Numerical {
                context: "aud catch-up",
                reason: format!("order {k}: non-finite model or loss"),
            });
        }
        Ok((out, loss))
    }

    fn check(&self, k: usize) -> Result<()> {
        if k == 0 || k > self.n {
            return Err(Error::invalid(
                "order",
                k,
                format!("must be 1..={}", self.n),
            ));
        }
        Ok(())
    }
}
