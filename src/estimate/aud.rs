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
        if !y.is_finite() {
            return Err(Error::NonFiniteInput {
                name: "y",
                value: y,
            });
        }
        if !u.is_finite() {
            return Err(Error::NonFiniteInput {
                name: "u",
                value: u,
            });
        }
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
