//! `HydraulicArm.fmu`: the rigid two-link arm on nonlinear hydraulic motors
//! (thesis ch. 4), integrated by RK4 with sub-steps.

use super::{PlantRuntime, Runtime};
use crate::error::Result;
use crate::fmi::variables::{DefaultExperiment, ModelSpec, Values, VarType, Variability, Variable};
use crate::plant::hydraulic_arm::{HydraulicArm, HydraulicArmConfig, ServoValve, ValveModel};
use std::sync::OnceLock;

const OUTPUTS: [&str; 8] = [
    "theta1", "theta2", "p1_in", "p1_out", "p2_in", "p2_out", "omega1", "omega2",
];

/// The table.
pub fn spec() -> &'static ModelSpec {
    static SPEC: OnceLock<ModelSpec> = OnceLock::new();
    SPEC.get_or_init(|| {
        let d = HydraulicArmConfig::default();
        use Variability::*;
        let out = |name: &str, unit: &'static str, desc: &str| {
            Variable::output(name, VarType::Real, Continuous).unit(unit).describe(desc)
        };
        ModelSpec::new(
            "HydraulicArm",
            "Rigid two-link arm driven by two hydraulic motors with square-root (or linearised) valve flow, optional servovalve dynamics and transport delay (thesis ch. 4); SI units.",
            vec![
                Variable::real_input("xv1", 0.0).describe("Spool command of joint 1, times inputScale gives metres"),
                Variable::real_input("xv2", 0.0).describe("Spool command of joint 2, times inputScale gives metres"),
                out("theta1", "rad", "Joint 1 angle"),
                out("theta2", "rad", "Joint 2 angle"),
                out("p1_in", "Pa", "Motor 1 inlet line pressure"),
                out("p1_out", "Pa", "Motor 1 outlet line pressure"),
                out("p2_in", "Pa", "Motor 2 inlet line pressure"),
                out("p2_out", "Pa", "Motor 2 outlet line pressure"),
                out("omega1", "rad/s", "Joint 1 angular velocity"),
                out("omega2", "rad/s", "Joint 2 angular velocity"),
                Variable::real_parameter("h", Fixed, d.h).range(1e-6, 1.0).unit("s").describe("Sample period; every communication step must be a whole multiple of it"),
                Variable::integer_parameter("substeps", Fixed, d.substeps as i32).range(1.0, 10000.0).describe("RK4 sub-steps per sample"),
                Variable::real_parameter("supplyPressure", Fixed, d.supply_pressure).min(1.0).unit("Pa").describe("Supply pressure P_sup (thesis: 65-250 kgf/cm2)"),
                Variable::boolean_parameter("linearValve", Fixed, d.valve == ValveModel::Linear).describe("Linearised valve flow (eqs 4.11/4.12) instead of the square-root law"),
                Variable::boolean_parameter("servoValve", Fixed, d.servo_valve.is_some()).describe("Second-order servovalve spool dynamics, 20 Hz, damping 0.6 (adds order 2 per joint)"),
                Variable::integer_parameter("delaySteps", Fixed, d.delay_steps as i32).range(0.0, 1000.0).describe("Transport delay of the spool command in samples"),
                Variable::real_parameter("gravity", Fixed, d.gravity).min(0.0).unit("m/s2").describe("Gravitational acceleration; 0 turns gravity off"),
                Variable::boolean_parameter("reliefValves", Fixed, d.relief_valves).describe("Relief/anti-cavitation valves keep pressures in [P_res, P_sup]"),
                Variable::real_parameter("inputScale", Fixed, 1.0).range(1e-12, 1e12).unit("m").describe("Spool position per unit of input (0.01 when a controller works in cm)"),
            ],
            vec![],
            DefaultExperiment { start: 0.0, stop: 10.0, step: d.h },
            "Two loops: <code>GpcMod1.u → HydraulicArm.xv1</code>, <code>HydraulicArm.theta1 → GpcMod1.y</code>, and the same for joint 2, \
             at communication step <code>h</code> = 5 ms. Spool commands saturate at ±0.5 cm.",
        )
    })
}

fn config(values: &Values) -> Result<(HydraulicArmConfig, f64)> {
    let s = spec();
    let g = |n: &str| values.by_name(s, n);
    let cfg = HydraulicArmConfig {
        h: g("h"),
        substeps: g("substeps") as usize,
        supply_pressure: g("supplyPressure"),
        valve: if g("linearValve") != 0.0 {
            ValveModel::Linear
        } else {
            ValveModel::SquareRoot
        },
        servo_valve: (g("servoValve") != 0.0).then(ServoValve::default),
        delay_steps: g("delaySteps") as usize,
        gravity: g("gravity"),
        relief_valves: g("reliefValves") != 0.0,
        ..HydraulicArmConfig::default()
    };
    cfg.validate()?;
    Ok((cfg, g("inputScale")))
}

/// The FMU parameters that reproduce `cfg` with spool = `input_scale` ×
/// input, or `None` if `cfg` uses something the FMU does not expose.
pub fn parameters_for(
    cfg: &HydraulicArmConfig,
    input_scale: f64,
) -> Option<Vec<(&'static str, f64)>> {
    let b = |v: bool| v as i32 as f64;
    let p = vec![
        ("h", cfg.h),
        ("substeps", cfg.substeps as f64),
        ("supplyPressure", cfg.supply_pressure),
        ("linearValve", b(cfg.valve == ValveModel::Linear)),
        ("servoValve", b(cfg.servo_valve.is_some())),
        ("delaySteps", cfg.delay_steps as f64),
        ("gravity", cfg.gravity),
        ("reliefValves", b(cfg.relief_valves)),
        ("inputScale", input_scale),
    ];
    let mut v = spec().start_values();
    for (n, x) in &p {
        v.set(spec().vr(n), *x);
    }
    (config(&v).ok()? == (cfg.clone(), input_scale)).then_some(p)
}

/// Builds the arm at rest in gravity equilibrium.
pub fn build(values: &mut Values, _start_time: f64) -> Result<Box<dyn Runtime>> {
    let (cfg, scale) = config(values)?;
    let plant = HydraulicArm::new(cfg)?;
    Ok(Box::new(PlantRuntime::new(
        plant,
        "HydraulicArm",
        spec(),
        &["xv1", "xv2"],
        &OUTPUTS,
        scale,
        values,
    )))
}
