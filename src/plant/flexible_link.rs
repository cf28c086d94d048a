//! The single flexible link of thesis chapter 3: a rigid hub rotation θ plus
//! `n` cantilever modes qᵢ (eqs 3.1–3.8), in the state-space form of
//! eqs 3.9–3.14, sampled exactly (eq. 3.15) and turned into the ARX models of
//! eqs 3.19–3.23.
//!
//! Equations of motion (3.7, 3.8), with damping c on θ̇ and on every q̇ᵢ:
//!
//! ```text
//! I_T θ̈ + Σ I₁ᵢ q̈ᵢ = τ − c θ̇
//! I₁ᵢ θ̈ + I₂ᵢ q̈ᵢ   = −I₃ᵢ qᵢ − c q̇ᵢ
//! y_tip = θ·L + Σ φᵢ(L) qᵢ = θ + Σ qᵢ          (L = 1, φᵢ(L) = 1)
//! ```
//!
//! **Physics users need to know:** with the thesis's hub inertia of zero
//! (I_T = mL³/3), the mass matrix is nearly singular: I_T − Σ I₁ᵢ²/I₂ᵢ, the
//! inertia left to the hub once the modes are accounted for, is 0.0082 kg·m²
//! with one mode and 0.0012 with two. The hub-coupled ("pinned") mode
//! frequencies are therefore far above the cantilever ω of Table B.1 —
//! already ≈537 rad/s with one mode — and above the Nyquist frequency
//! π/h = 314 rad/s at h = 0.01 s: they alias into the sampled models. See
//! [`FlexibleLinkModel::coupled_frequencies`] and `docs/plants.md`.

use super::cantilever::{self, Beam, THESIS_TABLE_B1, THESIS_TOTAL_INERTIA};
use super::{check_inputs, ParameterSource, Plant};
use crate::discrete::{Arx, ContinuousStateSpace, DiscreteStateSpace};
use crate::error::{non_negative, positive, Error, Result};
use faer::linalg::solvers::Solve;
use faer::Mat;
use serde::Serialize;

/// Largest number of vibration modes supported (Table B.1 has five).
pub const MAX_MODES: usize = 5;

/// Configuration of the flexible link. `Default` is the thesis's arm with
/// two modes and physics parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlexibleLinkConfig {
    /// Number of vibration modes, 0..=5 (0 is the rigid body). Default 2.
    pub modes: usize,
    /// Parameter source. Default [`ParameterSource::Physics`].
    pub source: ParameterSource,
    /// Viscous damping c on θ̇ and on each q̇ᵢ \[N·m·s/rad\]. Default 0.05.
    pub damping: f64,
    /// Hub + motor inertia I_H added to the beam's mL³/3 \[kg·m²\]
    /// (physics source only; the thesis's I_T = 0.2817 implies 0). Default 0.
    pub hub_inertia: f64,
    /// The beam (physics source only). Default: the thesis's arm.
    pub beam: Beam,
}

impl Default for FlexibleLinkConfig {
    fn default() -> Self {
        FlexibleLinkConfig {
            modes: 2,
            source: ParameterSource::Physics,
            damping: 0.05,
            hub_inertia: 0.0,
            beam: Beam::default(),
        }
    }
}

/// The inertia integrals the equations of motion use.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModalParameters {
    /// Total inertia about the hub I_T = I_B + I_H \[kg·m²\].
    pub total_inertia: f64,
    /// I₁ᵢ per mode.
    pub i1: Vec<f64>,
    /// I₂ᵢ per mode.
    pub i2: Vec<f64>,
    /// I₃ᵢ per mode.
    pub i3: Vec<f64>,
}

impl ModalParameters {
    /// I_T − Σ I₁ᵢ²/I₂ᵢ: the Schur complement of the mass matrix, i.e. the
    /// inertia the hub rotation keeps once the modes move with it. It must be
    /// positive for a physical (positive definite) mass matrix.
    pub fn residual_hub_inertia(&self) -> f64 {
        self.total_inertia
            - self
                .i1
                .iter()
                .zip(&self.i2)
                .map(|(a, b)| a * a / b)
                .sum::<f64>()
    }
}

impl FlexibleLinkConfig {
    /// Checks ranges: modes ≤ 5, damping ≥ 0, hub inertia ≥ 0.
    pub fn validate(&self) -> Result<()> {
        if self.modes > MAX_MODES {
            return Err(Error::invalid(
                "modes",
                self.modes,
                format!("must be 0..={MAX_MODES}"),
            ));
        }
        non_negative("damping", self.damping)?;
        non_negative("hub_inertia", self.hub_inertia)?;
        self.beam.validate()
    }

    /// The inertia integrals for the configured source.
    ///
    /// `thesis`: Table B.1 as printed. Its blank cells for mode 3 are filled
    /// with I₂ = 0.2113 (the value of every other row, = mL/4) and
    /// I₃ = ω₃² I₂ with the printed ω₃ = 1606; the misprinted I₁₃ = 0.00138 is
    /// kept.
    pub fn modal_parameters(&self) -> Result<ModalParameters> {
        self.validate()?;
        let n = self.modes;
        match self.source {
            ParameterSource::Physics => {
                let modes = cantilever::modes(&self.beam, n)?;
                Ok(ModalParameters {
                    total_inertia: self.beam.rigid_inertia() + self.hub_inertia,
                    i1: modes.iter().map(|m| m.i1).collect(),
                    i2: modes.iter().map(|m| m.i2).collect(),
                    i3: modes.iter().map(|m| m.i3).collect(),
                })
            }
            ParameterSource::Thesis => {
                let rows = &THESIS_TABLE_B1[..n];
                let i2_fill = 0.2113;
                Ok(ModalParameters {
                    total_inertia: THESIS_TOTAL_INERTIA,
                    i1: rows.iter().map(|r| r.i1).collect(),
                    i2: rows.iter().map(|r| r.i2.unwrap_or(i2_fill)).collect(),
                    i3: rows
                        .iter()
                        .map(|r| r.i3.unwrap_or(r.omega * r.omega * i2_fill))
                        .collect(),
                })
            }
        }
    }

    /// The continuous-time model of eqs 3.9–3.14.
    pub fn model(&self) -> Result<FlexibleLinkModel> {
        FlexibleLinkModel::new(self.modal_parameters()?, self.damping)
    }
}

/// The continuous-time flexible link: M ẍ = −K x − D ẋ + b τ.
#[derive(Debug, Clone)]
pub struct FlexibleLinkModel {
    /// The inertia integrals used.
    pub parameters: ModalParameters,
    /// State space with states [θ, q₁..q_n, θ̇, q̇₁..q̇_n] (eq. 3.9), input τ,
    /// outputs [y_tip, θ].
    pub state_space: ContinuousStateSpace,
}

/// Mass matrices with a larger 2-norm condition number are rejected.
const MAX_MASS_CONDITION: f64 = 1e12;

impl FlexibleLinkModel {
    /// Builds A = [[0, I], [−M⁻¹K, −M⁻¹D]], B = [0; M⁻¹b], C (eqs 3.13/3.14).
    pub fn new(parameters: ModalParameters, damping: f64) -> Result<Self> {
        let n = parameters.i1.len();
        let dof = n + 1;
        let residual = parameters.residual_hub_inertia();
        if !(residual > 0.0) {
            return Err(Error::Numerical {
                context: "flexible link mass matrix",
                reason: format!("not positive definite: I_T − Σ I1²/I2 = {residual:e} ≤ 0"),
            });
        }
        let mass = Mat::from_fn(dof, dof, |i, j| match (i, j) {
            (0, 0) => parameters.total_inertia,
            (0, j) => parameters.i1[j - 1],
            (i, 0) => parameters.i1[i - 1],
            (i, j) if i == j => parameters.i2[i - 1],
            _ => 0.0,
        });
        let sv = mass.singular_values().map_err(|e| Error::Numerical {
            context: "flexible link mass matrix",
            reason: format!("SVD failed: {e:?}"),
        })?;
        let cond = sv.iter().cloned().fold(0.0, f64::max)
            / sv.iter().cloned().fold(f64::INFINITY, f64::min);
        if !(cond < MAX_MASS_CONDITION) {
            return Err(Error::Numerical {
                context: "flexible link mass matrix",
                reason: format!("condition number {cond:e} exceeds {MAX_MASS_CONDITION:e}"),
            });
        }
        // Right-hand sides [K | D | b] solved at once.
        let rhs = Mat::from_fn(dof, 2 * dof + 1, |i, j| {
            if j < dof {
                if i == j && i > 0 {
                    parameters.i3[i - 1]
                } else {
                    0.0
                }
            } else if j < 2 * dof {
                if i == j - dof {
                    damping
                } else {
                    0.0
                }
            } else if i == 0 {
                1.0
            } else {
                0.0
            }
        });
        let sol = mass.partial_piv_lu().solve(&rhs);
        let ns = 2 * dof;
        let a = Mat::from_fn(ns, ns, |i, j| {
            if i < dof {
                if j == i + dof {
                    1.0
                } else {
                    0.0
                }
            } else {
                -sol[(i - dof, j)]
            }
        });
        let b = Mat::from_fn(ns, 1, |i, _| {
            if i < dof {
                0.0
            } else {
                sol[(i - dof, 2 * dof)]
            }
        });
        let c = Mat::from_fn(2, ns, |r, j| match r {
            0 => {
                if j < dof {
                    1.0
                } else {
                    0.0
                }
            }
            _ => {
                if j == 0 {
                    1.0
                } else {
                    0.0
                }
            }
        });
        if a.col_iter()
            .chain(b.col_iter())
            .any(|col| col.iter().any(|v| !v.is_finite()))
        {
            return Err(Error::Numerical {
                context: "flexible link state space",
                reason: "non-finite entries".into(),
            });
        }
        Ok(FlexibleLinkModel {
            parameters,
            state_space: ContinuousStateSpace { a, b, c },
        })
    }

    /// Number of vibration modes.
    pub fn modes(&self) -> usize {
        self.parameters.i1.len()
    }

    /// Model order 2(n+1) (Table 3.1).
    pub fn order(&self) -> usize {
        self.state_space.order()
    }

    /// Undamped natural frequencies \[rad/s\] of the hub-coupled vibration
    /// modes (moduli of the complex eigenvalues of A, one per pair),
    /// ascending. Compare with the Nyquist frequency π/h.
    pub fn coupled_frequencies(&self) -> Result<Vec<f64>> {
        let eig = self
            .state_space
            .a
            .eigenvalues()
            .map_err(|e| Error::Numerical {
                context: "flexible link eigenvalues",
                reason: format!("{e:?}"),
            })?;
        let mut w: Vec<f64> = eig
            .iter()
            .filter(|z| z.im > 0.0)
            .map(|z| z.norm())
            .collect();
        w.sort_by(f64::total_cmp);
        Ok(w)
    }

    /// Exact ZOH model at period `h`.
    pub fn discretize(&self, h: f64) -> Result<DiscreteStateSpace> {
        self.state_space.discretize(h)
    }

    /// The ARX model τ → y_tip at period `h` (eqs 3.19–3.23).
    pub fn arx(&self, h: f64) -> Result<Arx> {
        self.discretize(h)?.to_arx(0, 0)
    }
}

/// The flexible link as a sampled plant: input τ \[N·m\]; outputs
/// y_tip \[m\], θ \[rad\], q₁..q_n \[m\].
///
/// ```
/// use gpcmod::plant::{flexible_link::{FlexibleLink, FlexibleLinkConfig}, Plant};
/// let mut link = FlexibleLink::new(&FlexibleLinkConfig::default(), 0.01).unwrap();
/// for _ in 0..100 { link.step(&[0.01]).unwrap(); }
/// let mut y = vec![0.0; link.output_names().len()];
/// link.outputs(&mut y);
/// assert!(y[0] > 0.0); // a positive torque turns the tip positive
/// ```
#[derive(Debug, Clone)]
pub struct FlexibleLink {
    model: FlexibleLinkModel,
    h: f64,
    n: usize,
    /// Φ, row-major.
    phi: Vec<f64>,
    gamma: Vec<f64>,
    x: Vec<f64>,
    next: Vec<f64>,
}

impl FlexibleLink {
    /// A plant sampled at `h` seconds, at rest.
    pub fn new(config: &FlexibleLinkConfig, h: f64) -> Result<Self> {
        positive("h", h)?;
        let model = config.model()?;
        let d = model.discretize(h)?;
        let n = d.order();
        let phi = (0..n * n).map(|k| d.phi[(k / n, k % n)]).collect();
        let gamma = (0..n).map(|i| d.gamma[(i, 0)]).collect();
        Ok(FlexibleLink {
            model,
            h,
            n,
            phi,
            gamma,
            x: vec![0.0; n],
            next: vec![0.0; n],
        })
    }

    /// The continuous model behind the plant.
    pub fn model(&self) -> &FlexibleLinkModel {
        &self.model
    }

    /// The state [θ, q..., θ̇, q̇...].
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// Tip position y_tip = θ + Σ qᵢ.
    pub fn tip(&self) -> f64 {
        self.x[..self.n / 2].iter().sum()
    }
}

impl Plant for FlexibleLink {
    fn sample_period(&self) -> f64 {
        self.h
    }

    fn input_names(&self) -> Vec<String> {
        vec!["tau".into()]
    }

    fn output_names(&self) -> Vec<String> {
        let mut v = vec!["y_tip".to_string(), "theta".to_string()];
        v.extend((1..=self.n / 2 - 1).map(|i| format!("q{i}")));
        v
    }

    fn step(&mut self, u: &[f64]) -> Result<()> {
        check_inputs(u, &["tau"])?;
        let tau = u[0];
        let n = self.n;
        for i in 0..n {
            let row = &self.phi[i * n..(i + 1) * n];
            let mut s = self.gamma[i] * tau;
            for (p, x) in row.iter().zip(&self.x) {
                s += p * x;
            }
            self.next[i] = s;
        }
        std::mem::swap(&mut self.x, &mut self.next);
        Ok(())
    }

    fn outputs(&self, y: &mut [f64]) {
        let dof = self.n / 2;
        y[0] = self.tip();
        y[1] = self.x[0];
        for i in 1..dof {
            if let Some(slot) = y.get_mut(i + 1) {
                *slot = self.x[i];
            }
        }
    }

    fn reset(&mut self) {
        self.x.iter_mut().for_each(|v| *v = 0.0);
    }
}

impl crate::snapshot::Save for FlexibleLink {
    fn save(&self, w: &mut crate::snapshot::SnapshotWriter) {
        w.f64s(&self.x);
    }
}

impl crate::snapshot::Restore for FlexibleLink {
    fn restore(&mut self, r: &mut crate::snapshot::SnapshotReader<'_>) -> Result<()> {
        r.f64s_into("link.state", &mut self.x)
    }
}

/// A change of the link's number of modes during a run (e.g. a flexible
/// element released): at time `at` the plant gains modes up to `modes`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModeChange {
    /// Time of the change \[s\].
    pub at: f64,
    /// Number of modes from then on (more than before).
    pub modes: usize,
}

/// A flexible link whose number of modes grows at a given time. The hub
/// and the existing modes keep their state; the new modes start at rest
/// (q = q̇ = 0). Outputs are those of the initial link (y_tip, θ, its q's);
/// y_tip includes the new modes.
#[derive(Debug, Clone)]
pub struct ModeChangingLink {
    link: FlexibleLink,
    after: Option<FlexibleLink>,
    initial: (FlexibleLink, FlexibleLink),
    switch_step: usize,
    k: usize,
    names: Vec<String>,
}

impl ModeChangingLink {
    /// The link of `config`, gaining modes per `change`, sampled at `h`.
    pub fn new(config: &FlexibleLinkConfig, h: f64, change: ModeChange) -> Result<Self> {
        config.validate()?;
        if change.modes <= config.modes || change.modes > MAX_MODES {
            return Err(Error::invalid(
                "plant.mode_change.modes",
                change.modes,
                format!(
                    "must be more than the initial {} and at most {MAX_MODES}",
                    config.modes
                ),
            ));
        }
        positive("plant.mode_change.at", change.at)?;
        let link = FlexibleLink::new(config, h)?;
        let after = FlexibleLink::new(
            &FlexibleLinkConfig {
                modes: change.modes,
                ..config.clone()
            },
            h,
        )?;
        Ok(ModeChangingLink {
            names: link.output_names(),
            initial: (link.clone(), after.clone()),
            link,
            after: Some(after),
            switch_step: (change.at / h).round() as usize,
            k: 0,
        })
    }
}

impl Plant for ModeChangingLink {
    fn sample_period(&self) -> f64 {
        self.link.h
    }
    fn input_names(&self) -> Vec<String> {
        self.link.input_names()
    }
    fn output_names(&self) -> Vec<String> {
        self.names.clone()
    }
    fn step(&mut self, u: &[f64]) -> Result<()> {
        if self.k == self.switch_step {
            if let Some(mut after) = self.after.take() {
                // [θ, q₁…q_m, θ̇, q̇₁…q̇_m] into [θ, q₁…q_M, θ̇, q̇₁…q̇_M].
                let (m, big) = (self.link.n / 2, after.n / 2);
                after.x.iter_mut().for_each(|v| *v = 0.0);
                after.x[..m].copy_from_slice(&self.link.x[..m]);
                after.x[big..big + m].copy_from_slice(&self.link.x[m..]);
                self.link = after;
            }
        }
        self.k += 1;
        self.link.step(u)
    }
    fn outputs(&self, y: &mut [f64]) {
        self.link.outputs(y)
    }
    fn reset(&mut self) {
        self.link = self.initial.0.clone();
        self.after = Some(self.initial.1.clone());
        self.k = 0;
    }
}
