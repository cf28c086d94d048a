//! `HydraulicArm.fmu`: the rigid two-link arm on nonlinear hydraulic motors
//! (thesis ch. 4), integrated by RK4 with sub-steps.

use super::{parameters_reproducing, OutputAdditions, PlantIo, PlantRuntime, Runtime};
use crate::error::Result;
use crate::fmi::variables::{
    apply_params, DefaultExperiment, ModelSpec, Values, VarType, Variability, Variable,
};
use crate::params::plant::{ArmSettings, OutputDisturbance, HYDRAULIC_ARM};
use crate::plant::hydraulic_arm::{HydraulicArm, HydraulicArmConfig};
use std::sync::OnceLock;

const OUTPUTS: [&str; 8] = [
    "theta1", "theta2", "p1_in", "p1_out", "p2_in", "p2_out", "omega1", "omega2",
];

/// The largest spool command the FMU takes (before `inputScale`; the
/// spool saturates long before).
pub const MAX_SPOOL_COMMAND: f64 = 1e9;

/// The table.
pub fn spec() -> &'static ModelSpec {
    static SPEC: OnceLock<ModelSpec> = OnceLock::new();
    SPEC.get_or_init(|| {
        use Variability::*;
        let out = |name: &str, unit: &'static str, desc: &str| {
            Variable::output(name, VarType::Real, Continuous).unit(unit).describe(desc)
        };
        ModelSpec::new(
            "HydraulicArm",
            "Rigid two-link arm driven by two hydraulic motors with square-root (or linearised) valve flow, optional servovalve dynamics and transport delay (thesis ch. 4); SI units.",
            vec![
                Variable::real_input("xv1", 0.0).range(-MAX_SPOOL_COMMAND, MAX_SPOOL_COMMAND).describe("Spool command of joint 1, times inputScale gives metres (the spool saturates at 0.5 cm)"),
                Variable::real_input("xv2", 0.0).range(-MAX_SPOOL_COMMAND, MAX_SPOOL_COMMAND).describe("Spool command of joint 2, times inputScale gives metres (the spool saturates at 0.5 cm)"),
                out("theta1", "rad", "Joint 1 angle"),
                out("theta2", "rad", "Joint 2 angle"),
                out("p1_in", "Pa", "Motor 1 inlet line pressure"),
                out("p1_out", "Pa", "Motor 1 outlet line pressure"),
                out("p2_in", "Pa", "Motor 2 inlet line pressure"),
                out("p2_out", "Pa", "Motor 2 outlet line pressure"),
                out("omega1", "rad/s", "Joint 1 angular velocity"),
                out("omega2", "rad/s", "Joint 2 angular velocity"),
            ]
            .into_iter()
            .chain(HYDRAULIC_ARM.iter().map(|p| Variable::from_param(p, &ArmSettings::default())))
            .collect(),
            vec![],
            DefaultExperiment { start: 0.0, stop: 10.0, step: ArmSettings::default().arm.h },
            "Two loops: <code>GpcMod1.u → HydraulicArm.xv1</code>, <code>HydraulicArm.theta1 → GpcMod1.y</code>, and the same for joint 2, \
             at communication step <code>h</code> = 5 ms. Spool commands saturate at ±0.5 cm.",
        )
    })
}

fn config(values: &Values) -> Result<ArmSettings> {
    let mut t = ArmSettings::default();
    apply_params(HYDRAULIC_ARM, spec(), values, &mut t);
    t.arm.validate()?;
    Ok(t)
}

/// The FMU parameters that reproduce `cfg` with spool = `input_scale` ×
/// input and `disturbance` added to the angles, or `None` if `cfg`
/// uses something the FMU does not expose.
pub fn parameters_for(
    cfg: &HydraulicArmConfig,
    input_scale: f64,
    disturbance: OutputDisturbance,
) -> Option<Vec<(&'static str, f64)>> {
    let wanted = ArmSettings {
        arm: cfg.clone(),
        input_scale,
        disturbance,
    };
    parameters_reproducing(HYDRAULIC_ARM, spec(), &wanted, config)
}

/// Builds the arm at rest in gravity equilibrium.
pub fn build(values: &mut Values, start_time: f64) -> Result<Box<dyn Runtime>> {
    let t = config(values)?;
    let (work, h) = (t.arm.substeps as f64, t.arm.h);
    let plant = HydraulicArm::new(t.arm)?;
    let io = PlantIo {
        model: "HydraulicArm",
        inputs: &["xv1", "xv2"],
        outputs: &OUTPUTS,
        input_scale: t.input_scale,
        work_per_sample: work,
        additions: OutputAdditions::new(&t.disturbance, 2, start_time, h)?,
    };
    Ok(Box::new(PlantRuntime::new(plant, spec(), io, values)))
}
