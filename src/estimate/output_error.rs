//! Output-error fit of one order over a window of recorded samples: the
//! loss
//!
//! ```text
//! V_n^OE = min Σ (y(t) − ŷ(t))²,   A(q⁻¹) ŷ(t) = B(q⁻¹) u(t)
//! ```
//!
//! over the model's 2n coefficients and its n simulated outputs just before
//! the window (the initial state), na = nb = n as in eq. 5.5. With white
//! measurement noise, y = B/A u + e, this is the prediction-error loss of
//! the true noise model (H = 1): the plant's order explains the window to
//! the noise level, Nσ², whatever the feedback does with the noise, and a
//! higher order gains only what fitting the noise gives it (about 3σ² per
//! order). The ARX loss of the same data ([`crate::estimate::least_squares`])
//! leaves the equation error Â·e, coloured, which each order above the
//! plant's whitens a little further, so its losses keep falling past the
//! plant's order (docs/mod.md, window test).
//!
//! The minimum is found by Levenberg–Marquardt, with the Jacobian from the
//! model's sensitivity recursions, from two starts: the ARX fit of the same
//! order, and the `high_order` ARX fit's dominant modes (its poles ranked
//! by their share of the impulse response's energy, |r|²/(1 − |p|²),
//! conjugate pairs together: modal truncation). The loss is not convex in
//! A: under noise the ARX start of the plant's own order is biased and
//! often ends in a local minimum several times the noise level, which the
//! modal start avoids. The lower of the two minima is returned; a local
//! minimum only ever makes an order look worse than it is.
//!
//! ```
//! use gpcmod::estimate::output_error::oe_loss;
//! // y(t) = 0.9 y(t−1) + 0.5 u(t−1), newest first.
//! let n = 80;
//! let u: Vec<f64> = (0..n).map(|k| if (k / 5) % 2 == 0 { 1.0 } else { -1.0 }).collect();
//! let mut y = vec![0.0; n];
//! for k in (0..n - 1).rev() {
//!     y[k] = 0.9 * y[k + 1] + 0.5 * u[k + 1];
//! }
//! assert!(oe_loss(&y, &u, 1, 60, 3).unwrap() < 1e-16);
//! ```

use crate::error::{Error, Result};
use crate::estimate::least_squares::ScaledQr;
use faer::c64;

/// Levenberg–Marquardt iterations from each start, at most.
pub const MAX_ITERATIONS: usize = 20;

/// A step that lowers the loss by less than this fraction of it ends the fit.
pub const RELATIVE_TOLERANCE: f64 = 1e-4;

/// One window of recorded samples, ready for output-error fits of any
/// order: the samples oldest first and the dominant modes of its
/// `high_order` ARX fit, computed once for every order fitted.
#[derive(Debug, Clone)]
pub struct OutputErrorWindow {
    yo: Vec<f64>,
    uo: Vec<f64>,
    rows: usize,
    /// Modes of the high-order ARX fit, most energetic first (each a real
    /// pole or a conjugate pair); empty without a modal start.
    modes: Vec<Vec<c64>>,
}

impl OutputErrorWindow {
    /// The newest `window` samples of `y`, `u` (newest first, as
    /// [`arx_loss`](crate::estimate::least_squares::arx_loss): `u[k]` is
    /// the input applied at the sample of `y[k]`), with room for fits up
    /// to order `high_order`, whose ARX fit gives the modal starts (it
    /// needs two rows per parameter; otherwise only the ARX starts run). A
    /// non-finite sample is an error.
    pub fn new(y: &[f64], u: &[f64], window: usize, high_order: usize) -> Result<Self> {
        if high_order > crate::estimate::rls::MAX_ORDER {
            return Err(Error::invalid(
                "output_error.order",
                high_order,
                format!("must be ≤ {}", crate::estimate::rls::MAX_ORDER),
            ));
        }
        let available = y.len().min(u.len());
        let rows = window.min(available.saturating_sub(high_order.max(1)));
        if rows == 0 {
            return Err(Error::invalid(
                "output_error.window",
                rows,
                format!("{available} samples leave no row behind an order-{high_order} regressor"),
            ));
        }
        let len = rows + high_order.max(1);
        let yo: Vec<f64> = (0..len).map(|i| y[len - 1 - i]).collect();
        let uo: Vec<f64> = (0..len).map(|i| u[len - 1 - i]).collect();
        if let Some(v) = yo.iter().chain(&uo).find(|v| !v.is_finite()) {
            return Err(Error::NonFiniteInput {
                name: "output_error sample",
                value: *v,
            });
        }
        let modes = if high_order > 0 && rows >= 4 * high_order {
            dominant_modes(&yo, &uo, high_order).unwrap_or_default()
        } else {
            Vec::new()
        };
        Ok(Self {
            yo,
            uo,
            rows,
            modes,
        })
    }

    /// Rows every fit is judged over.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The least output-error loss V_n^OE of order `order` (at most the
    /// window's `high_order`) over the window's rows. No more rows than
    /// three times the order (its coefficients and initial state) is an
    /// error; a model whose simulation overflows from every start gives ∞
    /// (it explains nothing of the window).
    pub fn loss(&self, order: usize) -> Result<f64> {
        let n = order;
        let skip = self.yo.len() - self.rows;
        if n == 0 || n > skip || self.rows <= 3 * n {
            return Err(Error::invalid(
                "output_error.order",
                n,
                format!(
                    "must be 1..={skip} with more than 3 rows per order ({} rows)",
                    self.rows
                ),
            ));
        }
        // The fit's own slice: its n initial samples, then the rows.
        let yo = &self.yo[skip - n..];
        let uo = &self.uo[skip - n..];
        let mut fit = Simulation::new(n, self.rows);
        let mut start = vec![0.0; 3 * n];
        arx_fit(yo, uo, n, n, &mut start[..2 * n]);
        start[2 * n..].copy_from_slice(&yo[..n]);
        let mut best = fit.minimise(yo, uo, start.clone());
        if let Some(a) = self.modal_start(n) {
            start[..n].copy_from_slice(&a);
            best = best.min(fit.minimise(yo, uo, start));
        }
        if !best.is_finite() {
            return Err(Error::Numerical {
                context: "output_error loss",
                reason: format!("the order-{n} loss is {best} (samples near the f64 limit?)"),
            });
        }
        Ok(best)
    }

    /// a₁…a_n of the n most energetic modes (a conjugate pair taken whole),
    /// if n of them can be taken.
    fn modal_start(&self, n: usize) -> Option<Vec<f64>> {
        let mut chosen: Vec<c64> = Vec::with_capacity(n);
        for m in &self.modes {
            if chosen.len() + m.len() <= n {
                chosen.extend_from_slice(m);
            }
            if chosen.len() == n {
                break;
            }
        }
        if chosen.len() != n {
            return None;
        }
        // Π (1 − p q⁻¹), real up to rounding.
        let mut poly = vec![c64::new(1.0, 0.0)];
        for p in chosen {
            let mut next = vec![c64::new(0.0, 0.0); poly.len() + 1];
            for (i, &c) in poly.iter().enumerate() {
                next[i] += c;
                next[i + 1] -= c * p;
            }
            poly = next;
        }
        let a: Vec<f64> = poly[1..].iter().map(|c| c.re).collect();
        a.iter().all(|v| v.is_finite()).then_some(a)
    }
}

/// [`OutputErrorWindow::loss`] of one order over a fresh window.
pub fn oe_loss(
    y: &[f64],
    u: &[f64],
    order: usize,
    window: usize,
    high_order: usize,
) -> Result<f64> {
    OutputErrorWindow::new(y, u, window, high_order.max(order))?.loss(order)
}

/// The ARX least-squares coefficients [a₁…a_n, b₁…b_n] of the rows from
/// `first` on (the columns scaled to unit norm; a dependent column's
/// coefficient is zero).
fn arx_fit(yo: &[f64], uo: &[f64], n: usize, first: usize, theta: &mut [f64]) {
    let entry = |r: usize, c: usize| {
        let t = first + r;
        if c < n {
            -yo[t - 1 - c]
        } else {
            uo[t - 1 - (c - n)]
        }
    };
    ScaledQr::new(yo.len() - first, 2 * n, entry, |r| yo[first + r]).coefficients(theta);
}

/// The modes of the order-`high` ARX fit of the rows from `high` on, most
/// energetic first: its poles ranked by |r|²/(1 − |p|²) (r the residue of
/// B̂/Â at p; the energy of the mode's impulse response, unbounded on the
/// unit circle), a conjugate pair counted together. `None` when the
/// roots cannot be found.
fn dominant_modes(yo: &[f64], uo: &[f64], high: usize) -> Option<Vec<Vec<c64>>> {
    let mut theta = vec![0.0; 2 * high];
    arx_fit(yo, uo, high, high, &mut theta);
    let mut a = Vec::with_capacity(high + 1);
    a.push(1.0);
    a.extend_from_slice(&theta[..high]);
    let b = &theta[high..];
    let poles = crate::control::poles::roots(&a).ok()?;
    if poles.len() != high {
        return None;
    }
    // B̂(z) z^{m−1} = b₁z^{m−1} + … + b_m over Π(z − p): residue at p_j.
    let weight = |j: usize| -> f64 {
        let p = poles[j];
        let mut num = c64::new(0.0, 0.0);
        for &bi in b {
            num = num * p + c64::new(bi, 0.0);
        }
        let mut den = c64::new(1.0, 0.0);
        for (l, &q) in poles.iter().enumerate() {
            if l != j {
                den *= p - q;
            }
        }
        let r = if den.norm() > 0.0 { num / den } else { num };
        r.norm_sqr() / (1.0 - p.norm_sqr()).max(1e-12)
    };
    let mut modes: Vec<(f64, Vec<c64>)> = Vec::with_capacity(high);
    let mut taken = vec![false; high];
    for j in 0..high {
        if taken[j] {
            continue;
        }
        taken[j] = true;
        let p = poles[j];
        if p.im.abs() <= 1e-9 * p.norm().max(1.0) {
            modes.push((weight(j), vec![c64::new(p.re, 0.0)]));
            continue;
        }
        let partner = (0..high).filter(|&l| !taken[l]).min_by(|&x, &y| {
            (poles[x] - p.conj())
                .norm()
                .total_cmp(&(poles[y] - p.conj()).norm())
        })?;
        taken[partner] = true;
        modes.push((weight(j) + weight(partner), vec![p, p.conj()]));
    }
    modes.sort_by(|x, y| y.0.total_cmp(&x.0));
    Some(modes.into_iter().map(|(_, m)| m).collect())
}

/// The simulated output, residuals and sensitivities of one fit.
struct Simulation {
    n: usize,
    rows: usize,
    /// ŷ over the n samples before the window and the window.
    yhat: Vec<f64>,
    residual: Vec<f64>,
    /// ∂ŷ/∂p, parameter-major: 3n rows of n + rows.
    sens: Vec<f64>,
}

impl Simulation {
    fn new(n: usize, rows: usize) -> Self {
        let len = n + rows;
        Self {
            n,
            rows,
            yhat: vec![0.0; len],
            residual: vec![0.0; rows],
            sens: vec![0.0; 3 * n * len],
        }
    }

    /// Levenberg–Marquardt from `p` = [a, b, ŷ before the window]; the
    /// least loss reached (∞ if no step from `p` gives a finite one).
    fn minimise(&mut self, yo: &[f64], uo: &[f64], mut p: Vec<f64>) -> f64 {
        let mut loss = self.residuals(yo, uo, &p);
        if !loss.is_finite() {
            return f64::INFINITY;
        }
        let mut trial = vec![0.0; p.len()];
        let mut mu = 1e-3;
        for _ in 0..MAX_ITERATIONS {
            self.jacobian(uo, &p);
            let (jtj, jtr) = self.normal_equations();
            let mut improved = false;
            for _ in 0..20 {
                let Some(step) = damped_step(&jtj, &jtr, mu) else {
                    mu *= 10.0;
                    continue;
                };
                for ((t, &pi), si) in trial.iter_mut().zip(&p).zip(&step) {
                    *t = pi + si;
                }
                let l = self.residuals(yo, uo, &trial);
                if l < loss {
                    improved = (loss - l) > RELATIVE_TOLERANCE * loss;
                    p.copy_from_slice(&trial);
                    loss = l;
                    mu = (mu * 0.3).max(1e-12);
                    break;
                }
                mu *= 10.0;
            }
            // The sensitivities are taken at p's residuals.
            self.residuals(yo, uo, &p);
            if !improved {
                break;
            }
        }
        loss
    }

    /// Simulates p = [a, b, ŷ before the window]; Σ residual² (∞ if the
    /// simulation overflows).
    fn residuals(&mut self, yo: &[f64], uo: &[f64], p: &[f64]) -> f64 {
        let n = self.n;
        let (a, b, start) = (&p[..n], &p[n..2 * n], &p[2 * n..]);
        self.yhat[..n].copy_from_slice(start);
        let mut loss = 0.0;
        for t in n..n + self.rows {
            let mut v = 0.0;
            for i in 0..n {
                v += b[i] * uo[t - 1 - i] - a[i] * self.yhat[t - 1 - i];
            }
            self.yhat[t] = v;
            let r = yo[t] - v;
            self.residual[t - n] = r;
            loss += r * r;
        }
        if loss.is_finite() {
            loss
        } else {
            f64::INFINITY
        }
    }

    /// ∂ŷ/∂p at p by the sensitivity recursions of Â ŷ = B̂ u:
    /// Â ∂ŷ/∂a_j = −q⁻ʲ ŷ, Â ∂ŷ/∂b_j = q⁻ʲ u, and each initial output's
    /// free response.
    fn jacobian(&mut self, uo: &[f64], p: &[f64]) {
        let n = self.n;
        let len = n + self.rows;
        let a = &p[..n];
        for k in 0..3 * n {
            let s = &mut self.sens[k * len..(k + 1) * len];
            s[..n].iter_mut().for_each(|v| *v = 0.0);
            if k >= 2 * n {
                s[k - 2 * n] = 1.0;
            }
            for t in n..len {
                let mut v = 0.0;
                for i in 0..n {
                    v -= a[i] * s[t - 1 - i];
                }
                if k < n {
                    v -= self.yhat[t - 1 - k];
                } else if k < 2 * n {
                    v += uo[t - 1 - (k - n)];
                }
                s[t] = v;
            }
        }
    }

    /// JᵀJ and Jᵀr over the window, J = ∂ŷ/∂p and r = y − ŷ.
    fn normal_equations(&self) -> (Vec<f64>, Vec<f64>) {
        let n = self.n;
        let m = 3 * n;
        let len = n + self.rows;
        let column = |i: usize| &self.sens[i * len + n..(i + 1) * len];
        let mut jtj = vec![0.0; m * m];
        let mut jtr = vec![0.0; m];
        for i in 0..m {
            let si = column(i);
            jtr[i] = si.iter().zip(&self.residual).map(|(s, r)| s * r).sum();
            for j in i..m {
                let v: f64 = si.iter().zip(column(j)).map(|(x, y)| x * y).sum();
                jtj[i * m + j] = v;
                jtj[j * m + i] = v;
            }
        }
        (jtj, jtr)
    }
}

/// The Levenberg–Marquardt step δ of (JᵀJ + μ diag(JᵀJ)) δ = Jᵀr, by
/// Cholesky; `None` if the damped matrix is not positive definite.
fn damped_step(jtj: &[f64], jtr: &[f64], mu: f64) -> Option<Vec<f64>> {
    let m = jtr.len();
    let mut l = jtj.to_vec();
    for i in 0..m {
        l[i * m + i] = jtj[i * m + i] * (1.0 + mu) + f64::MIN_POSITIVE;
    }
    let mut x = jtr.to_vec();
    crate::linalg::cholesky_solve(&mut l, &mut x, m, 0.0).ok()?;
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::chi2_upper_quantile;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// y = B/A u + e for the 1-mode link's sampled model, newest first.
    fn link_data(sigma: f64) -> (Vec<f64>, Vec<f64>) {
        let a = [
            -3.111308226324055,
            4.092194222507647,
            -2.8491218627555277,
            0.8682358665719356,
        ];
        let b = [
            0.00014471378166060255,
            0.000023862080468831125,
            -0.00003361924579024832,
            0.00013342404118117044,
        ];
        let len = 160;
        let mut x = vec![0.0; len];
        let mut u = vec![0.0; len];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12345);
        let unit = Normal::new(0.0, 1.0).unwrap();
        let mut noise = || unit.sample(&mut rng);
        for t in 0..len {
            // A feedback of the measured output keeps the link near 1.
            let mut v = 0.0;
            for i in 0..4 {
                if t > i {
                    v += b[i] * u[t - 1 - i] - a[i] * x[t - 1 - i];
                }
            }
            x[t] = v;
            u[t] = 60.0 * (1.0 - x[t]) + 20.0 * noise();
        }
        let y: Vec<f64> = x.iter().map(|v| v + sigma * noise()).collect();
        (y.into_iter().rev().collect(), u.into_iter().rev().collect())
    }

    #[test]
    fn the_plants_order_fits_noise_free_data_exactly() {
        let (y, u) = link_data(0.0);
        let v = oe_loss(&y, &u, 4, 100, 8).unwrap();
        assert!(v < 1e-18, "{v:e}");
    }

    #[test]
    fn under_noise_the_plants_order_fits_to_the_noise_level() {
        let sigma = 1e-3;
        let (y, u) = link_data(sigma);
        let rows = 100.0;
        let v4 = oe_loss(&y, &u, 4, 100, 8).unwrap();
        let v2 = oe_loss(&y, &u, 2, 100, 8).unwrap();
        let v8 = oe_loss(&y, &u, 8, 100, 8).unwrap();
        // Order 4 leaves the noise (N σ², within its spread); order 8
        // gains only the noise it fits, within the window test's bound for
        // its 12 extra parameters; order 2 misses the mode by far more than
        // the bound for the 6 it lacks.
        let noise = rows * sigma * sigma;
        let bound = |extra: usize| sigma * sigma * chi2_upper_quantile(extra, 0.01);
        assert!(v4 < 1.5 * noise, "V4 = {v4:e}, Nσ² = {noise:e}");
        assert!(v4 - v8 < bound(12), "V4 − V8 = {:e}", v4 - v8);
        assert!(v2 - v4 > 10.0 * bound(6), "V2 − V4 = {:e}", v2 - v4);
    }

    #[test]
    fn too_short_a_window_is_refused() {
        let (y, u) = link_data(0.0);
        assert!(oe_loss(&y, &u, 4, 12, 8).is_err());
        let mut bad = y.clone();
        bad[3] = f64::NAN;
        assert!(oe_loss(&bad, &u, 2, 50, 4).is_err());
    }
}
