//! The estimator cost function J = Σ (y − ŷ)² (thesis eqs 3.25, 5.1, 5.16)
//! and its slope J̇ ≈ (J(t) − J(t−1)) / ΔT (eq. 5.29).

use serde::Serialize;

/// Accumulated estimator cost and its slope.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct EstimatorCost {
    /// J(t) = Σ_{k ≤ t} err(k)².
    pub j: f64,
    /// J̇(t) = (J(t) − J(t−1)) / ΔT = err(t)² / ΔT.
    pub j_dot: f64,
    /// Samples accumulated.
    pub samples: u64,
}

impl EstimatorCost {
    /// Adds the prediction error of one sample; `dt` is ΔT \[s\].
    ///
    /// ```
    /// let mut c = gpcmod::control::cost::EstimatorCost::default();
    /// c.push(0.1, 0.01);
    /// c.push(0.2, 0.01);
    /// assert!((c.j - 0.05).abs() < 1e-15 && (c.j_dot - 4.0).abs() < 1e-12);
    /// ```
    pub fn push(&mut self, err: f64, dt: f64) {
        let before = self.j;
        self.j += err * err;
        self.j_dot = (self.j - before) / dt;
        self.samples = self.samples.saturating_add(1);
    }

    /// Restarts the accumulation (MOD restarts t_order at each order change).
    pub fn reset(&mut self) {
        *self = EstimatorCost::default();
    }
}

impl crate::snapshot::Save for EstimatorCost {
    fn save(&self, w: &mut crate::snapshot::SnapshotWriter) {
        w.f64(self.j);
        w.f64(self.j_dot);
        w.usize(self.samples as usize);
    }
}

impl crate::snapshot::Restore for EstimatorCost {
    fn restore(&mut self, r: &mut crate::snapshot::SnapshotReader<'_>) -> crate::error::Result<()> {
        self.j = r.f64()?;
        self.j_dot = r.f64()?;
        self.samples = r.usize()? as u64;
        Ok(())
    }
}
