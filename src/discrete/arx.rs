//! Input/output polynomial models.

use faer::c64;
use serde::Serialize;

/// A(q⁻¹) y(t) = B(q⁻¹) u(t), with A = 1 + a₁q⁻¹ + … + a_n q⁻ⁿ and
/// B = b₁q⁻¹ + … + b_n q⁻ⁿ (thesis eq. 3.24; the thesis prints the
/// y-coefficients on the right-hand side, i.e. with the opposite sign).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Arx {
    /// Sample period \[s\].
    pub h: f64,
    /// `[1, a₁, …, a_n]`.
    pub a: Vec<f64>,
    /// `[b₁, …, b_n]` (coefficient of q⁻¹ first).
    pub b: Vec<f64>,
}

impl Arx {
    /// Model order n = deg A.
    pub fn order(&self) -> usize {
        // An empty A (no leading 1) is order 0, which the twin refuses.
        self.a.len().saturating_sub(1)
    }

    /// Steady-state gain B(1)/A(1); infinite for an integrating model.
    pub fn dc_gain(&self) -> f64 {
        self.b.iter().sum::<f64>() / self.a.iter().sum::<f64>()
    }

    /// One step of the difference equation given past outputs
    /// `y_past = [y(t−1), …, y(t−n)]` and inputs `u_past = [u(t−1), …, u(t−n)]`.
    pub fn predict(&self, y_past: &[f64], u_past: &[f64]) -> f64 {
        let ay: f64 = self.a[1..].iter().zip(y_past).map(|(a, y)| a * y).sum();
        let bu: f64 = self.b.iter().zip(u_past).map(|(b, u)| b * u).sum();
        bu - ay
    }
}

/// Real coefficients `[1, c₁, …, c_n]` of Π (1 − λᵢ q⁻¹) for roots that
/// come in conjugate pairs; the imaginary parts of the product, which
/// cancel in exact arithmetic, are dropped.
pub fn poly_from_roots(roots: &[c64]) -> Vec<f64> {
    let mut p = vec![c64::new(0.0, 0.0); roots.len() + 1];
    p[0] = c64::new(1.0, 0.0);
    for (k, r) in roots.iter().enumerate() {
        for i in (1..=k + 1).rev() {
            p[i] = p[i] - *r * p[i - 1];
        }
    }
    p.iter().map(|c| c.re).collect()
}
