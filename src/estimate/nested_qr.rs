//! Every order of the RLS bank from one square-root recursion: QR-RLS on the
//! interleaved regressor, whose leading blocks are the lower orders.
//!
//! With the regressor ordered by lag,
//!
//! ```text
//! x(t) = [−y(t−1), u(t−1), −y(t−2), u(t−2), …, −y(t−n), u(t−n)]ᵀ,
//! ```
//!
//! the order-k regressor of eq. 5.4 is the first 2k entries of x (up to the
//! order of its entries, which least squares does not see). With the prior
//! P₀ = p₀ I the information matrix of order k, λᵗ I/p₀ + Σ λ^{t−τ} x_k x_kᵀ,
//! is the leading 2k × 2k block of the full one, so one upper-triangular
//! factor R (RᵀR = information) of the full regressor, with the right-hand
//! side z (Rᵀz = Σ λ^{t−τ} x y) as its last column, holds every order: order
//! k is the leading block, θ_k = R_k⁻¹ z_k.
//!
//! Each sample scales [R z] by √λ and rotates the row [xᵀ y] into it with
//! Givens rotations, column by column (QR-RLS; Haykin, *Adaptive Filter
//! Theory*, the QRD-RLS chapter). After the first 2k rotations the row's
//! last entry is the angle-normalised error of order k, ε_k = γ_k^{1/2} e_k,
//! where e_k is order k's a-priori error y − x_kᵀθ_k(t−1) and γ_k^{1/2} is
//! the product of the rotations' cosines, γ_k = λ / (λ + x_kᵀP_k x_k). So
//!
//! ```text
//! PLS_k(t) = λ PLS_k(t−1) + (ε_k / γ_k^{1/2})²     a-priori errors (eq. 5.1)
//! V_k(t)   = λ V_k(t−1)   + ε_k²                   = λV + λ e²/(λ + xᵀPx)
//! ```
//!
//! — the quantities of [`crate::estimate::order_criteria`] — for every order
//! at the cost of one RLS step of dimension 2n (about 3(2n)² flops and 2n
//! square roots), where a bank of separate estimators costs Σ_k 3(2k)². It
//! equals that bank (tested to 1e-8 relative) and, being a square-root form, cannot
//! lose positive definiteness, so it needs no covariance resets.
//!
//! **Windup.** With λ < 1 the information in a direction the data do not
//! excite decays as λ^{t/2} in R; the diagonal is floored at [`MIN_PIVOT`]
//! so that it stays finite and nonzero (it never inflates θ: a tiny pivot
//! only means that direction is unknown).

use crate::error::{positive, Error, Result};

/// The smallest diagonal entry of R (about √ of the smallest normal f64).
pub const MIN_PIVOT: f64 = 1e-150;

/// Orders 1..=n_max identified at once.
///
/// ```
/// use gpcmod::estimate::nested_qr::NestedRls;
/// // y(t) = 0.8 y(t−1) + 0.5 u(t−1): order 1 fits exactly, order 2 adds nothing.
/// let mut est = NestedRls::new(2, 1.0, 1e6).unwrap();
/// let (mut y, mut u) = (0.0, 0.0);
/// for t in 0..200 {
///     y = 0.8 * y + 0.5 * u;
///     u = if t % 7 < 3 { 1.0 } else { -1.0 };
///     est.update(y, u).unwrap();
/// }
/// let theta = est.parameters(1).unwrap();
/// assert!((theta[0] + 0.8).abs() < 1e-6 && (theta[1] - 0.5).abs() < 1e-6);
/// assert!(est.loss(2).unwrap() <= est.loss(1).unwrap());
/// ```
#[derive(Debug, Clone)]
pub struct NestedRls {
    n_max: usize,
    forgetting: f64,
    sqrt_lambda: f64,
    /// [R z], row-major d × (d + 1); row i is used from column i on.
    r: Vec<f64>,
    /// The interleaved regressor x(t).
    x: Vec<f64>,
    /// Scratch: the row being rotated in.
    row: Vec<f64>,
    pls: Vec<f64>,
    loss: Vec<f64>,
    n_eff: f64,
}

impl NestedRls {
    /// Orders 1..=`n_max` with forgetting λ ∈ (0, 1] and P₀ = p₀ I.
    pub fn new(n_max: usize, forgetting: f64, p0: f64) -> Result<Self> {
        if n_max == 0 || n_max > crate::estimate::rls::MAX_ORDER {
            return Err(Error::invalid(
                "orders",
                n_max,
                format!(
                    "the largest order must be 1..={}",
                    crate::estimate::rls::MAX_ORDER
                ),
            ));
        }
        if !(forgetting > 0.0 && forgetting <= 1.0) {
            return Err(Error::invalid(
                "forgetting",
                forgetting,
                "must be in (0, 1]",
            ));
        }
        positive("p0", p0)?;
        let d = 2 * n_max;
        let mut r = vec![0.0; d * (d + 1)];
        for i in 0..d {
            r[i * (d + 1) + i] = 1.0 / p0.sqrt();
        }
        Ok(NestedRls {
            n_max,
            forgetting,
            sqrt_lambda: forgetting.sqrt(),
            r,
            x: vec![0.0; d],
            row: vec![0.0; d + 1],
            pls: vec![0.0; n_max],
            loss: vec![0.0; n_max],
            n_eff: 0.0,
        })
    }

    /// The largest order.
    pub fn n_max(&self) -> usize {
        self.n_max
    }

    /// Feeds y(t) and the input u(t) applied at t: every order's update with
    /// the regressor held now, then the shift. A non-finite sample is
    /// rejected with no change.
    pub fn update(&mut self, y: f64, u: f64) -> Result<()> {
        crate::error::finite_sample(y, u)?;
        let d = 2 * self.n_max;
        let w = d + 1;
        let lambda = self.forgetting;
        let sl = self.sqrt_lambda;
        self.row[..d].copy_from_slice(&self.x);
        self.row[d] = y;
        let mut cos_product = 1.0;
        for i in 0..d {
            let (ri, xi) = (sl * self.r[i * w + i], self.row[i]);
            let rho = (ri * ri + xi * xi).sqrt().max(MIN_PIVOT);
            let (c, s) = (ri / rho, xi / rho);
            self.r[i * w + i] = rho;
            let (cs, ss) = (c * sl, s * sl);
            let rest = &mut self.r[i * w + i + 1..(i + 1) * w];
            for (rj, xj) in rest.iter_mut().zip(&mut self.row[i + 1..]) {
                let (a, b) = (*rj, *xj);
                *rj = cs * a + s * b;
                *xj = c * b - ss * a;
            }
            cos_product *= c;
            if i % 2 == 1 {
                let k = i / 2;
                let eps = self.row[d];
                let e = eps / cos_product;
                self.pls[k] = lambda * self.pls[k] + e * e;
                self.loss[k] = lambda * self.loss[k] + eps * eps;
            }
        }
        if !self.pls.iter().all(|v| v.is_finite()) {
            return Err(Error::Numerical {
                context: "nested RLS update",
                reason: "non-finite prediction error".into(),
            });
        }
        self.n_eff = lambda * self.n_eff + 1.0;
        self.x.rotate_right(2);
        self.x[0] = -y;
        self.x[1] = u;
        Ok(())
    }

    /// Shifts y(t) and u(t) into the regressor without an update: a
    /// sample known before the estimation starts (initial conditions). A
    /// non-finite sample is rejected with no change.
    pub fn push(&mut self, y: f64, u: f64) -> Result<()> {
        crate::error::finite_sample(y, u)?;
        self.x.rotate_right(2);
        self.x[0] = -y;
        self.x[1] = u;
        Ok(())
    }

    /// Order k's accumulated a-priori error PLS_k (J of eq. 5.1), k in 1..=n_max.
    pub fn pls(&self, k: usize) -> Option<f64> {
        k.checked_sub(1).and_then(|i| self.pls.get(i)).copied()
    }

    /// Order k's least-squares loss V_k.
    pub fn loss(&self, k: usize) -> Option<f64> {
        k.checked_sub(1).and_then(|i| self.loss.get(i)).copied()
    }

    /// The effective sample count N(t) = λN(t−1) + 1.
    pub fn n_eff(&self) -> f64 {
        self.n_eff
    }

    /// Order k's parameters now, [a₁ … a_k, b₁ … b_k] (as [`crate::estimate::rls::Rls::theta`]),
    /// by back substitution in the leading block.
    pub fn parameters(&self, k: usize) -> Option<Vec<f64>> {
        if k == 0 || k > self.n_max {
            return None;
        }
        let (d, w, m) = (2 * self.n_max, 2 * self.n_max + 1, 2 * k);
        let mut theta = vec![0.0; m];
        for i in (0..m).rev() {
            let row = &self.r[i * w..(i + 1) * w];
            let known: f64 = (i + 1..m).map(|j| row[j] * theta[j]).sum();
            theta[i] = (row[d] - known) / row[i];
        }
        let mut out = vec![0.0; m];
        for lag in 0..k {
            out[lag] = theta[2 * lag];
            out[k + lag] = theta[2 * lag + 1];
        }
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_an_exact_arx_model() {
        let mut est = NestedRls::new(3, 1.0, 1e6).unwrap();
        let (mut y1, mut y2, mut u1, mut u2) = (0.0, 0.0, 0.0, 0.0);
        for t in 0..400u32 {
            let u = if (t * 7919) % 13 < 6 { 1.0 } else { -1.0 };
            let y = 1.5 * y1 - 0.7 * y2 + 0.5 * u1 + 0.25 * u2;
            est.update(y, u).unwrap();
            (y2, y1, u2, u1) = (y1, y, u1, u);
        }
        let theta = est.parameters(2).unwrap();
        for (got, want) in theta.iter().zip([-1.5, 0.7, 0.5, 0.25]) {
            approx::assert_abs_diff_eq!(*got, want, epsilon = 1e-6);
        }
        // The loss holds the prior's share θᵀθ/p₀ ≈ 3e-6 and nothing else.
        assert!(est.loss(2).unwrap() < 1e-5);
        assert!(est.loss(1).unwrap() > 1.0);
    }

    #[test]
    fn refuses_bad_settings_and_samples() {
        assert!(NestedRls::new(0, 1.0, 1.0).is_err());
        assert!(NestedRls::new(2, 0.0, 1.0).is_err());
        assert!(NestedRls::new(2, 1.0, -1.0).is_err());
        let mut est = NestedRls::new(2, 1.0, 1.0).unwrap();
        assert!(est.update(f64::NAN, 0.0).is_err());
        assert_eq!(est.n_eff(), 0.0);
    }
}
