//! The rigid two-link arm on two hydraulic motors of thesis chapter 4,
//! nonlinear, in SI units (m, kg, s, N, Pa, m³; spool in m).
//!
//! Per joint i the state is [P_in, P_out, θ, θ̇] (eq. 4.1), plus
//! [x_v, ẋ_v] when the servovalve dynamics are on:
//!
//! ```text
//! valve (4.7–4.10), x_v ≥ 0:  q_in = K_v x_v √(P_sup − P_in),  q_out = K_v x_v √(P_out − P_res)
//!                   x_v < 0:  q_in = K_v x_v √(P_in − P_res),  q_out = K_v x_v √(P_sup − P_out)
//! linearised (4.11/4.12):     q_in = K_x x_v − K_p (P_in − P₀), q_out = K_x x_v + K_p (P_out − P₀)
//! hoses (4.13/4.14):          Ṗ_in = (β/V)(q_in − D_m θ̇),      Ṗ_out = (β/V)(D_m θ̇ − q_out)
//! motor + links (4.15, 4.5, 4.6):
//!     (M(θ) + j_m I) θ̈ = D_m (P_in − P_out) − b_m θ̇ − c(θ, θ̇) − g(θ)
//! servovalve:                 ẍ_v = ω_v² (x_cmd − x_v) − 2 ζ_v ω_v ẋ_v
//! ```
//!
//! Choices where the thesis is silent (all documented in `docs/plants.md`):
//! - √ is signed (flow reverses with the pressure drop) and linearised below
//!   a small transition pressure drop, so the right-hand side stays Lipschitz
//!   and RK4 stable near a closed port.
//! - P₀ = (P_sup + P_res)/2 is the operating point of the linearised valve
//!   (the thesis writes 4.11/4.12 about zero).
//! - Optional ideal relief/anti-cavitation valves project the line pressures
//!   onto [P_res, P_sup] after every sub-step (the thesis mentions check and
//!   relief valves "for machine safety").
//! - θ = 0 hangs down (potential energy 4.4); gravity torque vanishes there.
//! - Motor inertia j_m and damping b_m are not given in 4.3.1: default 0.

use super::{check_inputs, Plant};
use crate::error::{non_negative, positive, Error, Result};
use crate::plant::ode::Rk4;
use crate::units::{CM, CM3, KGF_PER_CM2, STANDARD_GRAVITY};
use serde::Serialize;

/// Which valve flow law the plant uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ValveModel {
    /// Square-root orifice law, eqs 4.7–4.10. Default.
    #[default]
    SquareRoot,
    /// Linearised flow, eqs 4.11/4.12.
    Linear,
}

/// Second-order servovalve spool dynamics (adds order 2 per joint, thesis 5.2.2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ServoValve {
    /// Natural frequency \[Hz\]. Thesis: 20.
    pub frequency_hz: f64,
    /// Damping ratio. Thesis: 0.6.
    pub damping_ratio: f64,
}

impl Default for ServoValve {
    fn default() -> Self {
        ServoValve {
            frequency_hz: 20.0,
            damping_ratio: 0.6,
        }
    }
}

/// Configuration of the two-link hydraulic arm; defaults are thesis 4.3.1
/// converted to SI.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HydraulicArmConfig {
    /// Link lengths l₁, l₂ \[m\]. Default 0.5, 0.5.
    pub link_length: [f64; 2],
    /// Link (point) masses m₁, m₂ \[kg\]. Default 1, 1.
    pub link_mass: [f64; 2],
    /// Gravity \[m/s²\]; 0 turns it off. Default 9.80665.
    pub gravity: f64,
    /// Orifice coefficient K_v \[m²/(s·√Pa)\]. Default 243 cm³/(s·cm·√(kgf/cm²)).
    pub valve_coefficient: f64,
    /// Motor displacement D_m \[m³/rad\]. Default 8.2 cm³.
    pub motor_displacement: f64,
    /// Hydraulic stiffness β/V \[Pa/m³\]. Default 3 kgf/cm⁵.
    pub beta_over_v: f64,
    /// Supply pressure P_sup \[Pa\]; the thesis uses 65–250 kgf/cm². Default 65 kgf/cm².
    pub supply_pressure: f64,
    /// Return pressure P_res \[Pa\]. Default 0.
    pub return_pressure: f64,
    /// Linearised flow gain K_x \[m²/s\]. Default 1387 (cm³/s)/cm.
    pub kx: f64,
    /// Linearised flow–pressure coefficient K_p \[m³/(s·Pa)\]. Default 4.65 (cm³/s)/(kgf/cm²).
    pub kp: f64,
    /// Spool travel limit \[m\]: |x_v| ≤ this. Default 0.5 cm.
    pub spool_limit: f64,
    /// Motor inertia j_m \[kg·m²\]. Default 0 (not given in the thesis).
    pub motor_inertia: f64,
    /// Motor viscous damping b_m \[N·m·s/rad\]. Default 0 (not given in the thesis).
    pub motor_damping: f64,
    /// Valve flow law. Default square root.
    pub valve: ValveModel,
    /// Servovalve dynamics; `None` (default) makes the spool follow the command.
    pub servo_valve: Option<ServoValve>,
    /// Transport delay of the spool command in whole samples. Default 0.
    pub delay_steps: usize,
    /// Pressure drop below which the √ law is replaced by its secant \[Pa\]. Default 0.1 bar.
    pub transition_pressure: f64,
    /// Ideal relief/anti-cavitation valves keep line pressures in [P_res, P_sup]. Default true.
    pub relief_valves: bool,
    /// Sample period \[s\]. Default 0.005 (thesis 4.3.2).
    pub h: f64,
    /// RK4 sub-steps per sample. Default 10.
    pub substeps: usize,
    /// Initial joint angles \[rad\]; the line pressures start balancing gravity. Default 0, 0.
    pub initial_angles: [f64; 2],
}

impl Default for HydraulicArmConfig {
    fn default() -> Self {
        HydraulicArmConfig {
            link_length: [0.5, 0.5],
            link_mass: [1.0, 1.0],
            gravity: STANDARD_GRAVITY,
            valve_coefficient: 243.0 * CM3 / (CM * KGF_PER_CM2.sqrt()),
            motor_displacement: 8.2 * CM3,
            beta_over_v: 3.0 * KGF_PER_CM2 / CM3,
            supply_pressure: 65.0 * KGF_PER_CM2,
            return_pressure: 0.0,
            kx: 1387.0 * CM3 / CM,
            kp: 4.65 * CM3 / KGF_PER_CM2,
            spool_limit: 0.5 * CM,
            motor_inertia: 0.0,
            motor_damping: 0.0,
            valve: ValveModel::SquareRoot,
            servo_valve: None,
            delay_steps: 0,
            transition_pressure: 1.0e4,
            relief_valves: true,
            h: 0.005,
            substeps: 10,
            initial_angles: [0.0, 0.0],
        }
    }
}

impl HydraulicArmConfig {
    /// Checks ranges and finiteness of every parameter.
    pub fn validate(&self) -> Result<()> {
        for i in 0..2 {
            positive(&format!("link_length[{i}]"), self.link_length[i])?;
            positive(&format!("link_mass[{i}]"), self.link_mass[i])?;
            crate::error::finite(&format!("initial_angles[{i}]"), self.initial_angles[i])?;
        }
        non_negative("gravity", self.gravity)?;
        positive("valve_coefficient", self.valve_coefficient)?;
        positive("motor_displacement", self.motor_displacement)?;
        positive("beta_over_v", self.beta_over_v)?;
        non_negative("return_pressure", self.return_pressure)?;
        positive("supply_pressure", self.supply_pressure)?;
        if self.supply_pressure <= self.return_pressure {
            return Err(Error::invalid(
                "supply_pressure",
                self.supply_pressure,
                "must exceed return_pressure",
            ));
        }
        positive("kx", self.kx)?;
        non_negative("kp", self.kp)?;
        positive("spool_limit", self.spool_limit)?;
        non_negative("motor_inertia", self.motor_inertia)?;
        non_negative("motor_damping", self.motor_damping)?;
        positive("transition_pressure", self.transition_pressure)?;
        positive("h", self.h)?;
        if self.substeps == 0 || self.substeps > 10_000 {
            return Err(Error::invalid(
                "substeps",
                self.substeps,
                "must be 1..=10000",
            ));
        }
        if self.delay_steps > 10_000 {
            return Err(Error::invalid(
                "delay_steps",
                self.delay_steps,
                "must be 0..=10000",
            ));
        }
        if let Some(s) = self.servo_valve {
            positive("servo_valve.frequency_hz", s.frequency_hz)?;
            positive("servo_valve.damping_ratio", s.damping_ratio)?;
        }
        Ok(())
    }

    /// Number of continuous states: 8, or 12 with the servovalve.
    pub fn state_dim(&self) -> usize {
        if self.servo_valve.is_some() {
            12
        } else {
            8
        }
    }

    /// Gravity torques g(θ) at joints 1 and 2 (from eq. 4.4).
    pub fn gravity_torque(&self, theta: [f64; 2]) -> [f64; 2] {
        let [m1, m2] = self.link_mass;
        let [l1, l2] = self.link_length;
        let s12 = (theta[0] + theta[1]).sin();
        let g2 = m2 * self.gravity * l2 * s12;
        [(m1 + m2) * self.gravity * l1 * theta[0].sin() + g2, g2]
    }
}

// State indices of joint i.
const P_IN: usize = 0;
const P_OUT: usize = 1;
const THETA: usize = 2;
const OMEGA: usize = 3;

/// The arm as a sampled plant. Inputs: spool commands x_v1, x_v2 \[m\]
/// (saturated at ±`spool_limit`). Outputs: θ₁, θ₂ \[rad\], P1_in, P1_out,
/// P2_in, P2_out \[Pa\], θ̇₁, θ̇₂ \[rad/s\].
#[derive(Debug, Clone)]
pub struct HydraulicArm {
    cfg: HydraulicArmConfig,
    x: Vec<f64>,
    x0: Vec<f64>,
    rk: Rk4,
    /// Ring buffer of past spool commands (delay line), `delay_steps` × 2.
    delay: Vec<[f64; 2]>,
    delay_head: usize,
    sqrt_transition: f64,
}

impl HydraulicArm {
    /// A plant at rest at `cfg.initial_angles`, pressures holding gravity.
    pub fn new(cfg: HydraulicArmConfig) -> Result<Self> {
        cfg.validate()?;
        let n = cfg.state_dim();
        let mut x = vec![0.0; n];
        let p0 = 0.5 * (cfg.supply_pressure + cfg.return_pressure);
        let g = cfg.gravity_torque(cfg.initial_angles);
        for i in 0..2 {
            let dp = g[i] / cfg.motor_displacement;
            x[4 * i + P_IN] = p0 + 0.5 * dp;
            x[4 * i + P_OUT] = p0 - 0.5 * dp;
            x[4 * i + THETA] = cfg.initial_angles[i];
        }
        let sqrt_transition = cfg.transition_pressure.sqrt();
        Ok(HydraulicArm {
            rk: Rk4::new(n),
            x0: x.clone(),
            x,
            delay: vec![[0.0; 2]; cfg.delay_steps],
            delay_head: 0,
            sqrt_transition,
            cfg,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &HydraulicArmConfig {
        &self.cfg
    }

    /// Full continuous state.
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// Joint angles θ₁, θ₂.
    pub fn angles(&self) -> [f64; 2] {
        [self.x[THETA], self.x[4 + THETA]]
    }

    /// Line pressures [P1_in, P1_out, P2_in, P2_out].
    pub fn pressures(&self) -> [f64; 4] {
        [
            self.x[P_IN],
            self.x[P_OUT],
            self.x[4 + P_IN],
            self.x[4 + P_OUT],
        ]
    }

    /// Total energy \[J\]: kinetic ½ θ̇ᵀ(M(θ) + j_m I)θ̇, gravity potential
    /// −(m₁+m₂) g l₁ cos θ₁ − m₂ g l₂ cos(θ₁+θ₂) (eq. 4.4), and the energy
    /// stored in the oil, Σ (P − P₀)² / (2 β/V) over the four lines. With the
    /// valves closed, no damping and no relief action it is conserved.
    pub fn energy(&self) -> f64 {
        let c = &self.cfg;
        let [m1, m2] = c.link_mass;
        let [l1, l2] = c.link_length;
        let (t1, w1, t2, w2) = (
            self.x[THETA],
            self.x[OMEGA],
            self.x[4 + THETA],
            self.x[4 + OMEGA],
        );
        let k = m2 * l1 * l2;
        let m11 = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2.0 * k * t2.cos() + c.motor_inertia;
        let m12 = m2 * l2 * l2 + k * t2.cos();
        let m22 = m2 * l2 * l2 + c.motor_inertia;
        let kinetic = 0.5 * (m11 * w1 * w1 + 2.0 * m12 * w1 * w2 + m22 * w2 * w2);
        let potential =
            -(m1 + m2) * c.gravity * l1 * t1.cos() - m2 * c.gravity * l2 * (t1 + t2).cos();
        let p0 = 0.5 * (c.supply_pressure + c.return_pressure);
        let oil: f64 = self
            .pressures()
            .iter()
            .map(|p| (p - p0).powi(2))
            .sum::<f64>()
            / (2.0 * c.beta_over_v);
        kinetic + potential + oil
    }

    /// Spool positions actually in effect (after delay, servo and saturation).
    pub fn spool_positions(&self, command: [f64; 2]) -> [f64; 2] {
        let lim = self.cfg.spool_limit;
        match self.cfg.servo_valve {
            Some(_) => [self.x[8].clamp(-lim, lim), self.x[10].clamp(-lim, lim)],
            None => [command[0].clamp(-lim, lim), command[1].clamp(-lim, lim)],
        }
    }
}

/// K_v x_v √Δp, signed, with the secant below the transition drop.
#[inline]
fn orifice(kv_xv: f64, dp: f64, p_tr: f64, sqrt_tr: f64) -> f64 {
    if dp.abs() >= p_tr {
        kv_xv * dp.signum() * dp.abs().sqrt()
    } else {
        kv_xv * dp / sqrt_tr
    }
}

/// ẋ of the whole arm for held spool commands.
fn derivative(cfg: &HydraulicArmConfig, sqrt_tr: f64, cmd: [f64; 2], x: &[f64], dx: &mut [f64]) {
    let lim = cfg.spool_limit;
    let p0 = 0.5 * (cfg.supply_pressure + cfg.return_pressure);
    let mut spool = [cmd[0].clamp(-lim, lim), cmd[1].clamp(-lim, lim)];
    if let Some(sv) = cfg.servo_valve {
        let w = 2.0 * std::f64::consts::PI * sv.frequency_hz;
        for i in 0..2 {
            let (xv, vv) = (x[8 + 2 * i], x[9 + 2 * i]);
            spool[i] = xv.clamp(-lim, lim);
            dx[8 + 2 * i] = vv;
            dx[9 + 2 * i] =
                w * w * (cmd[i].clamp(-lim, lim) - xv) - 2.0 * sv.damping_ratio * w * vv;
        }
    }
    let mut drive = [0.0; 2];
    for i in 0..2 {
        let s = &x[4 * i..4 * i + 4];
        let xv = spool[i];
        let (q_in, q_out) = match cfg.valve {
            ValveModel::SquareRoot => {
                let kx = cfg.valve_coefficient * xv;
                let (pt, sp, pr) = (
                    cfg.transition_pressure,
                    cfg.supply_pressure,
                    cfg.return_pressure,
                );
                if xv >= 0.0 {
                    (
                        orifice(kx, sp - s[P_IN], pt, sqrt_tr),
                        orifice(kx, s[P_OUT] - pr, pt, sqrt_tr),
                    )
                } else {
                    (
                        orifice(kx, s[P_IN] - pr, pt, sqrt_tr),
                        orifice(kx, sp - s[P_OUT], pt, sqrt_tr),
                    )
                }
            }
            ValveModel::Linear => (
                cfg.kx * xv - cfg.kp * (s[P_IN] - p0),
                cfg.kx * xv + cfg.kp * (s[P_OUT] - p0),
            ),
        };
        let motor_flow = cfg.motor_displacement * s[OMEGA];
        dx[4 * i + P_IN] = cfg.beta_over_v * (q_in - motor_flow);
        dx[4 * i + P_OUT] = cfg.beta_over_v * (motor_flow - q_out);
        dx[4 * i + THETA] = s[OMEGA];
        drive[i] = cfg.motor_displacement * (s[P_IN] - s[P_OUT]) - cfg.motor_damping * s[OMEGA];
    }
    // Rigid two-link dynamics, eqs 4.5/4.6.
    let [m1, m2] = cfg.link_mass;
    let [l1, l2] = cfg.link_length;
    let (t1, w1, t2, w2) = (x[THETA], x[OMEGA], x[4 + THETA], x[4 + OMEGA]);
    let (s2, c2) = t2.sin_cos();
    let (s1, c1) = t1.sin_cos();
    let s12 = s1 * c2 + c1 * s2;
    let k = m2 * l1 * l2;
    let m11 = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2.0 * k * c2 + cfg.motor_inertia;
    let m12 = m2 * l2 * l2 + k * c2;
    let m22 = m2 * l2 * l2 + cfg.motor_inertia;
    let g2 = m2 * cfg.gravity * l2 * s12;
    let g1 = (m1 + m2) * cfg.gravity * l1 * s1 + g2;
    let r1 = drive[0] + 2.0 * k * s2 * w1 * w2 + k * s2 * w2 * w2 - g1;
    let r2 = drive[1] - k * s2 * w1 * w1 - g2;
    let det = m11 * m22 - m12 * m12;
    dx[OMEGA] = (m22 * r1 - m12 * r2) / det;
    dx[4 + OMEGA] = (m11 * r2 - m12 * r1) / det;
}

impl Plant for HydraulicArm {
    fn sample_period(&self) -> f64 {
        self.cfg.h
    }

    fn input_names(&self) -> Vec<String> {
        vec!["xv1".into(), "xv2".into()]
    }

    fn output_names(&self) -> Vec<String> {
        [
            "theta1", "theta2", "p1_in", "p1_out", "p2_in", "p2_out", "omega1", "omega2",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    }

    fn step(&mut self, u: &[f64]) -> Result<()> {
        check_inputs(u, &["xv1", "xv2"])?;
        let mut cmd = [u[0], u[1]];
        if !self.delay.is_empty() {
            std::mem::swap(&mut cmd, &mut self.delay[self.delay_head]);
            self.delay_head = (self.delay_head + 1) % self.delay.len();
        }
        let dt = self.cfg.h / self.cfg.substeps as f64;
        let (cfg, sqrt_tr) = (&self.cfg, self.sqrt_transition);
        let lim = cfg.spool_limit;
        for _ in 0..cfg.substeps {
            self.rk.step(&mut self.x, dt, |x, dx| {
                derivative(cfg, sqrt_tr, cmd, x, dx)
            });
            if cfg.relief_valves {
                for i in 0..2 {
                    for p in [P_IN, P_OUT] {
                        let v = &mut self.x[4 * i + p];
                        *v = v.clamp(cfg.return_pressure, cfg.supply_pressure);
                    }
                }
            }
            if cfg.servo_valve.is_some() {
                for i in 0..2 {
                    let (xv, vv) = (self.x[8 + 2 * i], self.x[9 + 2 * i]);
                    if xv.abs() > lim {
                        self.x[8 + 2 * i] = xv.clamp(-lim, lim);
                        if vv * xv > 0.0 {
                            self.x[9 + 2 * i] = 0.0;
                        }
                    }
                }
            }
        }
        if self.x.iter().any(|v| !v.is_finite()) {
            return Err(Error::Numerical {
                context: "hydraulic arm",
                reason: "state became non-finite".into(),
            });
        }
        Ok(())
    }

    fn outputs(&self, y: &mut [f64]) {
        let vals = [
            self.x[THETA],
            self.x[4 + THETA],
            self.x[P_IN],
            self.x[P_OUT],
            self.x[4 + P_IN],
            self.x[4 + P_OUT],
            self.x[OMEGA],
            self.x[4 + OMEGA],
        ];
        for (slot, v) in y.iter_mut().zip(vals) {
            *slot = v;
        }
    }

    fn reset(&mut self) {
        self.x.copy_from_slice(&self.x0);
        self.delay.iter_mut().for_each(|d| *d = [0.0; 2]);
        self.delay_head = 0;
    }
}

impl crate::snapshot::Save for HydraulicArm {
    fn save(&self, w: &mut crate::snapshot::SnapshotWriter) {
        w.f64s(&self.x);
        let flat: Vec<f64> = self.delay.iter().flatten().copied().collect();
        w.f64s(&flat);
        w.usize(self.delay_head);
    }
}

impl crate::snapshot::Restore for HydraulicArm {
    fn restore(&mut self, r: &mut crate::snapshot::SnapshotReader<'_>) -> Result<()> {
        r.f64s_into("arm.state", &mut self.x)?;
        let mut flat = vec![0.0; 2 * self.delay.len()];
        r.f64s_into("arm.delay_line", &mut flat)?;
        for (d, v) in self.delay.iter_mut().zip(flat.chunks_exact(2)) {
            *d = [v[0], v[1]];
        }
        let head = r.usize()?;
        if head >= self.delay.len().max(1) {
            return Err(Error::invalid(
                "arm.delay_head",
                head,
                "beyond the delay line",
            ));
        }
        self.delay_head = head;
        Ok(())
    }
}
