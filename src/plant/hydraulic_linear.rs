//! The linearised single-joint model of thesis eqs 4.17–4.21: linear valve
//! flow (4.11/4.12), hose compliance (4.13/4.14) and a pure inertia (4.15
//! without damping or gravity), with states x = [P_L, θ, θ̇], P_L = P_in − P_out:
//!
//! ```text
//! Ṗ_L = −(β/V) K_p P_L − 2 (β/V) D_m θ̇ + 2 (β/V) K_x x_v        (4.18, 4.19)
//! J θ̈ = D_m P_L
//! θ(s)/x_v(s) = 2(β/V) D_m K_x / (s (J s² + J (β/V) K_p s + 2 (β/V) D_m²))   (4.20)
//! ```
//!
//! Gravity and coupling are left out, as the thesis does: they are the
//! disturbance e(t) of eq. 4.21.
//!
//! Two parameter sets:
//! - [`HydraulicLinearParameters::physics`]: SI units, J the link's real
//!   inertia (default the single link m·l² = 0.25 kg·m²).
//! - [`HydraulicLinearParameters::thesis`]: the thesis's mixed units (cm,
//!   kgf, kgf/cm²) with J = m·l² = 2500 kg·cm² used as if it were in
//!   kgf·cm·s² (the 1/g of the unit conversion missing). It reproduces the
//!   printed a₁..a₃ to their digits and b₁..b₃ within 0.93 %; the b's alone
//!   fit best at J ≈ 2522 (0.05 %), but that J moves a₂ to 2.865250, past
//!   the rounding of the printed 2.8652 (see `docs/thesis-errata.md`).

use super::hydraulic_arm::HydraulicArmConfig;
use crate::discrete::{Arx, ContinuousStateSpace};
use crate::error::{positive, Error, Result};
use faer::Mat;
use serde::Serialize;

/// The inertia of the thesis's eq. 4.21 in its mixed units: m·l² = 1 kg ×
/// (50 cm)², used without the 1/g that kgf·cm·s² would need.
pub const THESIS_INERTIA: f64 = 2500.0;

/// The inertia at which the printed b₁..b₃ of eq. 4.21 fit best (within
/// 0.05 %); it misses the printed a₂ by a rounding unit.
pub const THESIS_B_FIT_INERTIA: f64 = 2522.0;

/// Which joint's inertia the physics model uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub enum Link {
    /// Joint 1 at θ₂ = 0: (m₁+m₂) l₁² + m₂ l₂² + 2 m₂ l₁ l₂ = 1.25 kg·m².
    One,
    /// Joint 2, equivalently one link alone: m₂ l₂² = 0.25 kg·m². Default.
    #[default]
    Two,
}

/// Parameters of eqs 4.18–4.20 in one consistent unit system.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HydraulicLinearParameters {
    /// Link inertia J.
    pub inertia: f64,
    /// Hydraulic stiffness β/V.
    pub beta_over_v: f64,
    /// Flow–pressure coefficient K_p.
    pub kp: f64,
    /// Flow gain K_x.
    pub kx: f64,
    /// Motor displacement D_m.
    pub dm: f64,
    /// Name of the unit system, for reports.
    pub units: &'static str,
}

impl HydraulicLinearParameters {
    /// SI parameters of the thesis's arm (section 4.3.1) for `link`.
    pub fn physics(link: Link) -> Self {
        let arm = HydraulicArmConfig::default();
        let [m1, m2] = arm.link_mass;
        let [l1, l2] = arm.link_length;
        let inertia = match link {
            Link::One => (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2.0 * m2 * l1 * l2,
            Link::Two => m2 * l2 * l2,
        };
        HydraulicLinearParameters {
            inertia,
            beta_over_v: arm.beta_over_v,
            kp: arm.kp,
            kx: arm.kx,
            dm: arm.motor_displacement,
            units: "SI (m, kg, s, Pa; x_v in m)",
        }
    }

    /// The thesis's mixed units: cm, kgf/cm², with J = [`THESIS_INERTIA`].
    pub fn thesis() -> Self {
        HydraulicLinearParameters {
            inertia: THESIS_INERTIA,
            beta_over_v: 3.0,
            kp: 4.65,
            kx: 1387.0,
            dm: 8.2,
            units: "thesis mixed units (cm, kgf/cm², J in kg·cm² without 1/g; x_v in cm)",
        }
    }

    /// Checks every parameter is finite and positive.
    pub fn validate(&self) -> Result<()> {
        positive("inertia", self.inertia)?;
        positive("beta_over_v", self.beta_over_v)?;
        positive("kp", self.kp)?;
        positive("kx", self.kx)?;
        positive("dm", self.dm)?;
        Ok(())
    }

    /// The state space of eqs 4.17–4.19, output θ.
    pub fn state_space(&self) -> Result<ContinuousStateSpace> {
        self.validate()?;
        let bv = self.beta_over_v;
        let rows = [
            [-bv * self.kp, 0.0, -2.0 * bv * self.dm],
            [0.0, 0.0, 1.0],
            [self.dm / self.inertia, 0.0, 0.0],
        ];
        Ok(ContinuousStateSpace {
            a: Mat::from_fn(3, 3, |i, j| rows[i][j]),
            b: Mat::from_fn(3, 1, |i, _| if i == 0 { 2.0 * bv * self.kx } else { 0.0 }),
            c: Mat::from_fn(1, 3, |_, j| if j == 1 { 1.0 } else { 0.0 }),
        })
    }

    /// Continuous poles: 0 and the roots of J s² + J(β/V)K_p s + 2(β/V)D_m² (eq. 4.20).
    pub fn poles(&self) -> Result<[faer::c64; 3]> {
        self.validate()?;
        let (a, b, c) = (
            1.0,
            self.beta_over_v * self.kp,
            2.0 * self.beta_over_v * self.dm * self.dm / self.inertia,
        );
        let disc = b * b - 4.0 * a * c;
        let (p1, p2) = if disc >= 0.0 {
            // Numerically stable real roots.
            let q = -0.5 * (b + disc.sqrt());
            (faer::c64::new(q / a, 0.0), faer::c64::new(c / q, 0.0))
        } else {
            let re = -b / 2.0;
            let im = (-disc).sqrt() / 2.0;
            (faer::c64::new(re, im), faer::c64::new(re, -im))
        };
        Ok([faer::c64::new(0.0, 0.0), p1, p2])
    }

    /// The ARX model x_v → θ at period `h` (eq. 4.21).
    pub fn arx(&self, h: f64) -> Result<Arx> {
        let arx = self.state_space()?.discretize(h)?.to_arx(0, 0)?;
        if arx.order() != 3 {
            return Err(Error::Numerical {
                context: "hydraulic linear ARX",
                reason: format!("order {} ≠ 3", arx.order()),
            });
        }
        Ok(arx)
    }
}
