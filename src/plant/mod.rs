//! The two "real plants" of the thesis and the discrete-time models the
//! estimator and GPC see.
//!
//! - [`flexible_link`]: single flexible link, 0–5 cantilever modes (ch. 3, App. B).
//! - [`hydraulic_arm`]: rigid two-link arm on hydraulic motors (ch. 4), nonlinear.
//! - [`hydraulic_linear`]: the linearised single-joint model of eqs 4.17–4.21.
//! - [`arx_twin`]: an ARX model with a replayed disturbance, a logged machine's twin.
//! - [`cantilever`]: the beam's mode shapes and modal integrals (App. B).
//! - [`ode`]: the fixed-step Runge–Kutta integrator the hydraulic arm runs on.
//! - [`sensor`]: measurement noise on the controlled outputs.
//!
//! Every plant implements [`Plant`]: inputs held over one sample, outputs at
//! the sample instants.

pub mod arx_twin;
pub mod cantilever;
pub mod flexible_link;
pub mod hydraulic_arm;
pub mod hydraulic_linear;
pub mod ode;
pub mod sensor;

use crate::error::{Error, Result};
use serde::Serialize;

/// Where a plant's parameters come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ParameterSource {
    /// Exact values computed from the physics in one consistent unit system
    /// (SI). The default for users.
    #[default]
    Physics,
    /// The thesis's printed, rounded values, misprints included, to
    /// reproduce its printed models.
    Thesis,
}

impl std::str::FromStr for ParameterSource {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "physics" => Ok(ParameterSource::Physics),
            "thesis" => Ok(ParameterSource::Thesis),
            other => Err(Error::invalid(
                "source",
                other,
                "expected `physics` or `thesis`",
            )),
        }
    }
}

impl std::fmt::Display for ParameterSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ParameterSource::Physics => "physics",
            ParameterSource::Thesis => "thesis",
        })
    }
}

/// A sampled plant: inputs are held constant over one sample period (ZOH).
pub trait Plant {
    /// Sample period h \[s\].
    fn sample_period(&self) -> f64;
    /// Names of the inputs, in the order `step` takes them.
    fn input_names(&self) -> Vec<String>;
    /// Names of the outputs, in the order `outputs` writes them.
    fn output_names(&self) -> Vec<String>;
    /// Advances one sample with the inputs `u` held. Non-finite inputs are
    /// rejected and leave the state unchanged.
    fn step(&mut self, u: &[f64]) -> Result<()>;
    /// Writes the current outputs (at the current sample instant) into `y`.
    ///
    /// # Panics
    ///
    /// If `y` is shorter than [`output_names`](Self::output_names).
    fn outputs(&self, y: &mut [f64]);
    /// Returns to the initial state.
    fn reset(&mut self);
}

/// Rejects non-finite entries of `u` and a wrong input count.
pub(crate) fn check_inputs(u: &[f64], names: &[&'static str]) -> Result<()> {
    if u.len() != names.len() {
        return Err(Error::invalid(
            "inputs",
            u.len(),
            format!("expected {} inputs ({})", names.len(), names.join(", ")),
        ));
    }
    for (v, n) in u.iter().zip(names) {
        if !v.is_finite() {
            return Err(Error::NonFiniteInput { name: n, value: *v });
        }
    }
    Ok(())
}

/// Runs `plant` open loop for `steps` samples. At each sample k the row
/// `[t, u(k)…, y(k)…]` is passed to `on_row` (y(k) measured at t = k·h,
/// before u(k) is applied over [t, t + h)); then the plant is stepped.
///
/// ```
/// use gpcmod::plant::{flexible_link::{FlexibleLink, FlexibleLinkConfig}, open_loop};
/// let mut link = FlexibleLink::new(&FlexibleLinkConfig::default(), 0.01).unwrap();
/// let mut last = vec![];
/// open_loop(&mut link, 10, |_, u| u[0] = 1.0, |row| last = row.to_vec()).unwrap();
/// assert_eq!(last.len(), 1 + 1 + 4); // t, tau, y_tip, theta, q1, q2
/// ```
pub fn open_loop(
    plant: &mut dyn Plant,
    steps: usize,
    mut input: impl FnMut(usize, &mut [f64]),
    mut on_row: impl FnMut(&[f64]),
) -> Result<()> {
    let nu = plant.input_names().len();
    let ny = plant.output_names().len();
    let mut row = vec![0.0; 1 + nu + ny];
    let mut u = vec![0.0; nu];
    for k in 0..steps {
        input(k, &mut u);
        row[0] = k as f64 * plant.sample_period();
        row[1..1 + nu].copy_from_slice(&u);
        plant.outputs(&mut row[1 + nu..]);
        on_row(&row);
        plant.step(&u)?;
    }
    Ok(())
}
