//! Batch least squares of an ARX model over a window of recorded samples:
//! the loss V_n = min_θ Σ (y(t) − φ(t)ᵀθ)² (eq. 5.3 with the model of
//! eq. 5.5, na = nb = n, or nb = n + e with an extended B:
//! [`arx_loss_extended`]) that an order-n model leaves on those data.
//!
//! MOD's look-ahead ([`ModConfig::lookahead_ratio`](crate::order::machine::ModConfig::lookahead_ratio))
//! compares V_n with V_{n_max} on the samples the loop has just produced.
//! RLS cannot stand in for this: started from P₀ its estimate minimises
//! Σe² + |θ − θ₀|²/P₀, and with P₀ = 1e6 that regularisation alone is
//! ~1e-6 |θ|², far above the 1e-8 by which an order-4 model of the 2-mode
//! link misses its step transient (`docs/mod.md`).
//!
//! The columns of the regressor matrix are scaled to unit norm (y in rad
//! and a spool position in m differ by decades) and the loss is read from
//! one Householder QR of the regressor matrix with y appended: a window
//! whose data do not determine every parameter (a quiet loop, an
//! over-parametrised model) still gives its least loss.
//!
//! ```
//! use gpcmod::estimate::least_squares::arx_loss;
//! // y(t) = 0.5 y(t−1) + u(t−1), newest first.
//! let u: Vec<f64> = (0..40).map(|k| ((k * 7 % 5) as f64) - 2.0).collect();
//! let mut y = vec![0.0; 40];
//! for k in (0..39).rev() {
//!     y[k] = 0.5 * y[k + 1] + u[k + 1];
//! }
//! let first = arx_loss(&y, &u, 1, 30).unwrap();
//! assert!(first.loss < 1e-20);
//! let zeroth_in_y = arx_loss(&y, &vec![0.0; 40], 1, 30).unwrap();
//! assert!(zeroth_in_y.loss > 1.0);
//! ```

use crate::error::{Error, Result};
use faer::Mat;

/// A regressor column whose distance from the span of the columns before
/// it is below this (the columns scaled to unit norm) counts as dependent.
pub const DEPENDENT: f64 = 1e-10;

/// The least-squares fit of one order over one window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArxFit {
    /// Model order n.
    pub order: usize,
    /// Samples (rows) fitted.
    pub samples: usize,
    /// Least loss V_n = Σ residual².
    pub loss: f64,
}

/// Least loss of an order-`order` ARX model over the newest `window`
/// samples of `y`, `u` (newest first: `y[0]` = y(t), `u[0]` = the input
/// applied at t). Each row k predicts `y[k]` from `y[k+1..=k+n]` and
/// `u[k+1..=k+n]`; the window is shortened to the rows whose regressor is
/// complete. No more rows than parameters, or a non-finite sample, is an
/// error.
pub fn arx_loss(y: &[f64], u: &[f64], order: usize, window: usize) -> Result<ArxFit> {
    arx_loss_extended(y, u, order, 0, window)
}

/// [`arx_loss`] with `b_extra` more B coefficients than A's `order` (nb =
/// na + `b_extra`, Clarke's extended B: [`RlsConfig::b_extra`](crate::estimate::rls::RlsConfig::b_extra)).
pub fn arx_loss_extended(
    y: &[f64],
    u: &[f64],
    order: usize,
    b_extra: usize,
    window: usize,
) -> Result<ArxFit> {
    if order > crate::estimate::rls::MAX_ORDER || b_extra > crate::estimate::rls::MAX_B_EXTRA {
        return Err(Error::invalid(
            "least_squares.order",
            format!("{order} + {b_extra}"),
            format!(
                "the order must be ≤ {} and the extra B terms ≤ {}",
                crate::estimate::rls::MAX_ORDER,
                crate::estimate::rls::MAX_B_EXTRA
            ),
        ));
    }
    let available = y.len().min(u.len());
    let rows = window.min(available.saturating_sub(order + b_extra));
    let cols = 2 * order + b_extra;
    if order == 0 || rows <= cols {
        return Err(Error::invalid(
            "least_squares.window",
            rows,
            format!("an order-{order} fit needs more than {cols} complete rows"),
        ));
    }
    if let Some(k) = (0..rows + order + b_extra).find(|&k| !(y[k].is_finite() && u[k].is_finite()))
    {
        return Err(Error::NonFiniteInput {
            name: "least_squares sample",
            value: if y[k].is_finite() { u[k] } else { y[k] },
        });
    }
    let entry = |r: usize, c: usize| {
        if c < order {
            -y[r + 1 + c]
        } else {
            u[r + 1 + c - order]
        }
    };
    let loss = ScaledQr::new(rows, cols, entry, |r| y[r]).loss();
    if !loss.is_finite() {
        return Err(Error::Numerical {
            context: "least_squares",
            reason: "the QR factorisation of the regressor matrix is not finite".into(),
        });
    }
    Ok(ArxFit {
        order,
        samples: rows,
        loss,
    })
}

/// The QR factorisation of a regressor matrix Φ with its target y appended,
/// [Φ | y] = QR, Φ's columns scaled to unit norm (y in rad and a spool
/// position in m differ by decades). Shared by the window losses and the
/// coefficient fits that start the output-error search.
pub(crate) struct ScaledQr {
    r: Mat<f64>,
    norms: Vec<f64>,
}

impl ScaledQr {
    /// Factorises the `rows` × `cols` matrix `entry(r, c)` with the target
    /// column `target(r)` appended. A column that is zero throughout (an
    /// input that never moved) carries nothing: it stays zero, a dependent
    /// column.
    pub(crate) fn new(
        rows: usize,
        cols: usize,
        entry: impl Fn(usize, usize) -> f64,
        target: impl Fn(usize) -> f64,
    ) -> Self {
        let norms: Vec<f64> = (0..cols)
            .map(|c| (0..rows).map(|r| entry(r, c).powi(2)).sum::<f64>().sqrt())
            .collect();
        let augmented = Mat::<f64>::from_fn(rows, cols + 1, |r, c| {
            if c == cols {
                target(r)
            } else if norms[c] > 0.0 {
                entry(r, c) / norms[c]
            } else {
                0.0
            }
        });
        let r = augmented.qr().thin_R().to_owned();
        ScaledQr { r, norms }
    }

    /// The least loss min_θ |y − Φθ|². The last diagonal entry of R is the
    /// norm of y's component outside the span of the columns before it, so
    /// R[c, c]² is the loss when Φ has full column rank. A column that
    /// depends on earlier ones (to [`DEPENDENT`], relative: the columns
    /// have unit norm) leaves a diagonal entry at rounding level and a
    /// reflector built from rounding; the share of y it took, R[j, c]², is
    /// residual, not explained, and goes back into the loss.
    pub(crate) fn loss(&self) -> f64 {
        let cols = self.norms.len();
        let r = &self.r;
        r[(cols, cols)].powi(2)
            + (0..cols)
                .filter(|&j| r[(j, j)].abs() <= DEPENDENT)
                .map(|j| r[(j, cols)].powi(2))
                .sum::<f64>()
    }

    /// The least-squares coefficients θ in Φ's own units, by back
    /// substitution; a dependent or all-zero column's coefficient is zero.
    pub(crate) fn coefficients(&self, theta: &mut [f64]) {
        let cols = self.norms.len();
        let rm = &self.r;
        for i in (0..cols).rev() {
            let d = rm[(i, i)];
            if d.abs() <= DEPENDENT || self.norms[i] == 0.0 {
                theta[i] = 0.0;
                continue;
            }
            let mut s = rm[(i, cols)];
            for j in i + 1..cols {
                s -= rm[(i, j)] * theta[j];
            }
            theta[i] = s / d;
        }
        for (t, &norm) in theta.iter_mut().zip(&self.norms) {
            if norm > 0.0 {
                *t /= norm;
            }
        }
    }
}
