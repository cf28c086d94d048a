//! Fixed-step explicit integration.

/// Classical fourth-order Runge–Kutta with caller-owned scratch space, so
/// that a plant's sample step allocates nothing.
#[derive(Debug, Clone)]
pub struct Rk4 {
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
}

impl Rk4 {
    /// Scratch space for a state of dimension `n`.
    pub fn new(n: usize) -> Self {
        Rk4 {
            k1: vec![0.0; n],
            k2: vec![0.0; n],
            k3: vec![0.0; n],
            k4: vec![0.0; n],
            tmp: vec![0.0; n],
        }
    }

    /// Advances `x` by `dt` for ẋ = f(x), `f(x, dx)` writing the derivative.
    ///
    /// ```
    /// let mut rk = gpcmod::plant::ode::Rk4::new(1);
    /// let mut x = [1.0];
    /// for _ in 0..100 { rk.step(&mut x, 0.01, |x, dx| dx[0] = -x[0]); }
    /// assert!((x[0] - (-1.0f64).exp()).abs() < 1e-10);
    /// ```
    pub fn step(&mut self, x: &mut [f64], dt: f64, mut f: impl FnMut(&[f64], &mut [f64])) {
        let n = x.len();
        debug_assert_eq!(n, self.k1.len());
        f(x, &mut self.k1);
        for i in 0..n {
            self.tmp[i] = x[i] + 0.5 * dt * self.k1[i];
        }
        f(&self.tmp, &mut self.k2);
        for i in 0..n {
            self.tmp[i] = x[i] + 0.5 * dt * self.k2[i];
        }
        f(&self.tmp, &mut self.k3);
        for i in 0..n {
            self.tmp[i] = x[i] + dt * self.k3[i];
        }
        f(&self.tmp, &mut self.k4);
        for i in 0..n {
            x[i] += dt / 6.0 * (self.k1[i] + 2.0 * self.k2[i] + 2.0 * self.k3[i] + self.k4[i]);
        }
    }
}
