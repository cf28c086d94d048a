//! Exact zero-order-hold sampling of a linear state-space model.

use super::{expm, Arx};
use crate::error::{positive, Error, Result};
use faer::Mat;

/// A continuous-time linear model ẋ = A x + B u, y = C x (thesis eq. 3.13).
#[derive(Debug, Clone)]
pub struct ContinuousStateSpace {
    /// State matrix A (n × n).
    pub a: Mat<f64>,
    /// Input matrix B (n × m).
    pub b: Mat<f64>,
    /// Output matrix C (p × n).
    pub c: Mat<f64>,
}

/// A sampled model x(k+1) = Φ x(k) + Γ u(k), y(k) = C x(k) (thesis eq. 3.15).
#[derive(Debug, Clone)]
pub struct DiscreteStateSpace {
    /// Transition matrix Φ = exp(A h).
    pub phi: Mat<f64>,
    /// Input matrix Γ = ∫₀ʰ exp(A s) ds · B.
    pub gamma: Mat<f64>,
    /// Output matrix C.
    pub c: Mat<f64>,
    /// Sample period h \[s\].
    pub h: f64,
}

impl ContinuousStateSpace {
    /// Number of states.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// ẋ = A x + B u, written into `dx`.
    ///
    /// # Panics
    ///
    /// If `dx` or `x` is longer than the state, or `u` than B's columns.
    pub fn derivative(&self, x: &[f64], u: &[f64], dx: &mut [f64]) {
        for (i, d) in dx.iter_mut().enumerate() {
            let mut s = 0.0;
            for (j, xj) in x.iter().enumerate() {
                s += self.a[(i, j)] * xj;
            }
            for (j, uj) in u.iter().enumerate() {
                s += self.b[(i, j)] * uj;
            }
            *d = s;
        }
    }

    /// Exact ZOH discretisation at period `h` (eq. 3.16), computed as one
    /// matrix exponential of the augmented matrix `[[A, B], [0, 0]]·h`, whose
    /// top blocks are Φ and Γ (Van Loan's identity).
    ///
    /// ```
    /// use faer::Mat;
    /// use gpcmod::discrete::ContinuousStateSpace;
    /// // A double integrator: Φ = [[1, h], [0, 1]], Γ = [h²/2, h].
    /// let sys = ContinuousStateSpace {
    ///     a: Mat::from_fn(2, 2, |i, j| if i == 0 && j == 1 { 1.0 } else { 0.0 }),
    ///     b: Mat::from_fn(2, 1, |i, _| if i == 1 { 1.0 } else { 0.0 }),
    ///     c: Mat::from_fn(1, 2, |_, j| if j == 0 { 1.0 } else { 0.0 }),
    /// };
    /// let d = sys.discretize(0.1).unwrap();
    /// assert!((d.phi[(0, 1)] - 0.1).abs() < 1e-15);
    /// assert!((d.gamma[(0, 0)] - 0.005).abs() < 1e-15);
    /// ```
    pub fn discretize(&self, h: f64) -> Result<DiscreteStateSpace> {
        positive("h", h)?;
        let (n, m) = (self.a.nrows(), self.b.ncols());
        if self.a.ncols() != n || self.b.nrows() != n || self.c.ncols() != n {
            return Err(Error::Numerical {
                context: "discretize",
                reason: "inconsistent A, B, C dimensions".into(),
            });
        }
        let aug = Mat::from_fn(n + m, n + m, |i, j| match (i < n, j < n) {
            (true, true) => self.a[(i, j)] * h,
            (true, false) => self.b[(i, j - n)] * h,
            _ => 0.0,
        });
        let e = expm(&aug)?;
        Ok(DiscreteStateSpace {
            phi: Mat::from_fn(n, n, |i, j| e[(i, j)]),
            gamma: Mat::from_fn(n, m, |i, j| e[(i, n + j)]),
            c: self.c.clone(),
            h,
        })
    }
}

impl DiscreteStateSpace {
    /// Number of states.
    pub fn order(&self) -> usize {
        self.phi.nrows()
    }

    /// The first `count` Markov parameters h_j = C Φ^{j−1} Γ, j = 1..count,
    /// from input `input` to output `output` (the pulse response).
    ///
    /// # Panics
    ///
    /// If `input` or `output` is not an input or output of the model
    /// ([`to_arx`](Self::to_arx) refuses them with an error).
    pub fn markov(&self, input: usize, output: usize, count: usize) -> Vec<f64> {
        let n = self.order();
        let mut v: Vec<f64> = (0..n).map(|i| self.gamma[(i, input)]).collect();
        let mut next = vec![0.0; n];
        let mut out = Vec::with_capacity(count);
        for _ in 0..count {
            out.push((0..n).map(|i| self.c[(output, i)] * v[i]).sum());
            for (i, nx) in next.iter_mut().enumerate() {
                *nx = (0..n).map(|j| self.phi[(i, j)] * v[j]).sum();
            }
            std::mem::swap(&mut v, &mut next);
        }
        out
    }

    /// The input/output model A(q⁻¹) y = B(q⁻¹) u of one input/output pair
    /// (eqs 3.19–3.24): A is the characteristic polynomial of Φ and
    /// B = A·H truncated, with H the pulse response, so
    /// b_j = Σ_{i<j} a_i h_{j−i}.
    pub fn to_arx(&self, input: usize, output: usize) -> Result<Arx> {
        let n = self.order();
        if self.phi.ncols() != n || self.gamma.nrows() != n || self.c.ncols() != n {
            return Err(Error::invalid(
                "model",
                format!(
                    "Φ {}×{}, Γ {}×{}, C {}×{}",
                    self.phi.nrows(),
                    self.phi.ncols(),
                    self.gamma.nrows(),
                    self.gamma.ncols(),
                    self.c.nrows(),
                    self.c.ncols()
                ),
                "Φ must be n×n, Γ n×inputs and C outputs×n",
            ));
        }
        if input >= self.gamma.ncols() {
            return Err(Error::invalid(
                "input",
                input,
                format!(
                    "must be below the model's input count, {}",
                    self.gamma.ncols()
                ),
            ));
        }
        if output >= self.c.nrows() {
            return Err(Error::invalid(
                "output",
                output,
                format!("must be below the model's output count, {}", self.c.nrows()),
            ));
        }
        let eig = self.phi.eigenvalues().map_err(|e| Error::Numerical {
            context: "to_arx",
            reason: format!("eigenvalues of Φ did not converge: {e:?}"),
        })?;
        let a = super::poly_from_roots(&eig);
        let h = self.markov(input, output, n);
        let b: Vec<f64> = (1..=n)
            .map(|j| (0..j).map(|i| a[i] * h[j - 1 - i]).sum())
            .collect();
        if a.iter().chain(&b).any(|v| !v.is_finite()) {
            return Err(Error::Numerical {
                context: "to_arx",
                reason: "non-finite polynomial coefficient".into(),
            });
        }
        Ok(Arx { h: self.h, a, b })
    }
}
