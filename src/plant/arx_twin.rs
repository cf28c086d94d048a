//! A plant given by an ARX model plus a replayed disturbance sequence: the
//! "twin" of a logged machine for closed-loop studies of real logs.
//!
//! y(t) = −Σ aᵢ y(t−i) + Σ bᵢ u(t−i) + e(t), with e(t) the model's residuals
//! on the log (cycled if the run is longer than the log).

use super::{check_inputs, Plant};
use crate::discrete::Arx;
use crate::error::{Error, Result};
use serde::Serialize;

/// Configuration of an ARX twin.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArxTwinConfig {
    /// The model (its `h` is the sample period).
    pub model: Arx,
    /// Disturbance e(t) added to the output, replayed in order and cycled.
    #[serde(skip)]
    pub disturbance: Vec<f64>,
}

/// The ARX twin as a sampled plant: input `u`, output `y`.
#[derive(Debug, Clone)]
pub struct ArxTwin {
    cfg: ArxTwinConfig,
    y_past: Vec<f64>,
    u_past: Vec<f64>,
    y: f64,
    k: usize,
}

impl ArxTwin {
    /// A twin at rest.
    pub fn new(cfg: ArxTwinConfig) -> Result<Self> {
        let n = cfg.model.order();
        if cfg.model.b.len() != n || n == 0 {
            return Err(Error::invalid(
                "twin.order",
                n,
                "A and B need the same order ≥ 1",
            ));
        }
        if cfg
            .model
            .a
            .iter()
            .chain(&cfg.model.b)
            .chain(&cfg.disturbance)
            .any(|v| !v.is_finite())
        {
            return Err(Error::invalid(
                "twin",
                "non-finite",
                "model and disturbance must be finite",
            ));
        }
        let d0 = cfg.disturbance.first().copied().unwrap_or(0.0);
        Ok(ArxTwin {
            y_past: vec![0.0; n],
            u_past: vec![0.0; n],
            y: d0,
            k: 0,
            cfg,
        })
    }
}

impl Plant for ArxTwin {
    fn sample_period(&self) -> f64 {
        self.cfg.model.h
    }

    fn input_names(&self) -> Vec<String> {
        vec!["u".into()]
    }

    fn output_names(&self) -> Vec<String> {
        vec!["y".into()]
    }

    fn step(&mut self, u: &[f64]) -> Result<()> {
        check_inputs(u, &["u"])?;
        self.y_past.rotate_right(1);
        self.y_past[0] = self.y;
        self.u_past.rotate_right(1);
        self.u_past[0] = u[0];
        self.k += 1;
        let e = if self.cfg.disturbance.is_empty() {
            0.0
        } else {
            self.cfg.disturbance[self.k % self.cfg.disturbance.len()]
        };
        self.y = self.cfg.model.predict(&self.y_past, &self.u_past) + e;
        if !self.y.is_finite() {
            return Err(Error::Numerical {
                context: "arx twin",
                reason: "output became non-finite".into(),
            });
        }
        Ok(())
    }

    fn outputs(&self, y: &mut [f64]) {
        y[0] = self.y;
    }

    fn reset(&mut self) {
        self.y_past.iter_mut().for_each(|v| *v = 0.0);
        self.u_past.iter_mut().for_each(|v| *v = 0.0);
        self.k = 0;
        self.y = self.cfg.disturbance.first().copied().unwrap_or(0.0);
    }
}
