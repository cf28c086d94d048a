//! The plants' parameters: the `plant.*` keys of a scenario and the
//! parameters of `FlexibleLink.fmu` and `HydraulicArm.fmu`. Table order is
//! each FMU's value reference order (after its inputs and outputs).

use super::{Kind, Param, Range};
use crate::plant::flexible_link::{FlexibleLinkConfig, MAX_MODES};
use crate::plant::hydraulic_arm::{HydraulicArmConfig, ServoValve, ValveModel};
use crate::plant::sensor::MAX_POLE;
use crate::plant::ParameterSource;

/// The measurement noise a plant FMU adds to its controlled outputs
/// ([`crate::plant::sensor::SensorNoise`]). `Default`: none.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OutputNoise {
    /// σ on the first controlled output (`y_tip`, `theta1`).
    pub std1: f64,
    /// σ on the second (`theta2`; the link has one).
    pub std2: f64,
    /// AR(1) pole; 0: white.
    pub pole: f64,
    /// Generator seed.
    pub seed: usize,
}

/// A load step a plant FMU adds to its controlled outputs from `time` on
/// (the simulator's `disturbance.*`: it moves the true output). `Default`:
/// none.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OutputLoad {
    /// Step on the first controlled output.
    pub step1: f64,
    /// Step on the second (the link has one).
    pub step2: f64,
    /// When it steps in \[s\].
    pub time: f64,
}

/// What a plant FMU adds to its controlled outputs: a load step and a
/// sensor's noise.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OutputDisturbance {
    /// The sensor's noise.
    pub noise: OutputNoise,
    /// The load step.
    pub load: OutputLoad,
}

/// The largest noise level or load step a plant FMU takes (in its
/// output's unit): the disturbed output stays far inside f64's range.
pub const MAX_OUTPUT_DISTURBANCE: f64 = 1e12;

/// The largest `noiseSeed` (an FMI Integer).
pub const MAX_NOISE_SEED: usize = i32::MAX as usize;

/// The flexible link and the period it is sampled at. `Default`: the
/// default link at h = 0.01 s, noise-free.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledLink {
    /// The link.
    pub link: FlexibleLinkConfig,
    /// Sample period \[s\].
    pub h: f64,
    /// What the FMU adds to `y_tip` (the simulator's is the run's).
    pub disturbance: OutputDisturbance,
}

impl Default for SampledLink {
    fn default() -> Self {
        SampledLink {
            link: FlexibleLinkConfig::default(),
            h: 0.01,
            disturbance: OutputDisturbance::default(),
        }
    }
}

/// The hydraulic arm and the spool position per unit of its FMU's input.
/// `Default`: the default arm, input in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmSettings {
    /// The arm (its `h` is the sample period).
    pub arm: HydraulicArmConfig,
    /// Spool position \[m\] per unit of input.
    pub input_scale: f64,
    /// What the FMU adds to `theta1`, `theta2` (the simulator's is the
    /// run's).
    pub disturbance: OutputDisturbance,
}

impl Default for ArmSettings {
    fn default() -> Self {
        ArmSettings {
            arm: HydraulicArmConfig::default(),
            input_scale: 1.0,
            disturbance: OutputDisturbance::default(),
        }
    }
}

type Target = SampledLink;

/// The flexible link's parameters.
pub static FLEXIBLE_LINK: &[Param<SampledLink>] = &[
    real!(h).key("plant.h").fmu_fixed("h").unit("s").range(Range::new(1e-6, 1.0))
        .doc("Sample period; every communication step must be a whole multiple of it"),
    count!(link.modes).key("plant.modes").fmu_fixed("modes").range(Range::new(0.0, MAX_MODES as f64))
        .doc("Number of vibration modes (plant order 2 + 2*modes)"),
    Param::<Target>::new(
        Kind::Choice(&["physics", "thesis"]),
        |t| if t.link.source == ParameterSource::Thesis { 2.0 } else { 1.0 },
        |t, v| t.link.source = if v == 2.0 { ParameterSource::Thesis } else { ParameterSource::Physics },
    )
    .key("plant.source").fmu_fixed("source")
    .doc("Where the modal parameters come from: 1 physics (exact, SI), 2 thesis (Table B.1 as printed, misprints included)"),
    real!(link.damping).key("plant.damping").fmu_fixed("damping").unit("N.m.s/rad").range(Range::NON_NEGATIVE)
        .doc("Viscous damping on the hub and on each mode"),
    real!(link.hub_inertia).key("plant.hub_inertia").fmu_fixed("hubInertia").unit("kg.m2").range(Range::NON_NEGATIVE)
        .doc("Hub and motor inertia added to the beam's (physics source)"),
    real!(disturbance.noise.std1).fmu_fixed("noiseStd").range(Range::new(0.0, MAX_OUTPUT_DISTURBANCE))
        .doc("Standard deviation of the measurement noise added to y_tip (a sensor's; 0: none). The simulator's noise.std, noise.pole, noise.seed give the same noise sample for sample"),
    real!(disturbance.noise.pole).fmu_fixed("noisePole").range(Range::new(0.0, MAX_POLE))
        .doc("AR(1) pole p of the noise n(k) = p*n(k-1) + e(k), scaled so that n keeps noiseStd; 0: white"),
    count!(disturbance.noise.seed).fmu_fixed("noiseSeed").range(Range::new(0.0, MAX_NOISE_SEED as f64))
        .doc("Seed of the noise generator (ChaCha8)"),
    real!(disturbance.load.step1).fmu_fixed("loadStep").range(Range::new(-MAX_OUTPUT_DISTURBANCE, MAX_OUTPUT_DISTURBANCE))
        .doc("Load disturbance: a step added to y_tip from loadTime on (it moves the output, not only its measurement; 0: none). The simulator's disturbance.step, disturbance.at give the same step"),
    real!(disturbance.load.time).fmu_fixed("loadTime").unit("s").range(Range::NON_NEGATIVE)
        .doc("When the load step comes in (the output at the first sample at or after it carries it)"),
];

/// The hydraulic arm's parameters.
pub static HYDRAULIC_ARM: &[Param<ArmSettings>] = &[
    real!(ArmSettings; arm.h)
        .fmu_fixed("h")
        .unit("s")
        .range(Range::new(1e-6, 1.0))
        .doc("Sample period; every communication step must be a whole multiple of it"),
    count!(ArmSettings; arm.substeps)
        .key("plant.substeps")
        .fmu_fixed("substeps")
        .range(Range::new(1.0, 10000.0))
        .doc("RK4 sub-steps per sample"),
    real!(ArmSettings; arm.supply_pressure)
        .key("plant.supply_pressure")
        .fmu_fixed("supplyPressure")
        .unit("Pa")
        .range(Range::new(1.0, f64::INFINITY))
        .doc("Supply pressure P_sup (thesis: 65-250 kgf/cm2)"),
    Param::<ArmSettings>::new(
        Kind::Flag,
        |t| (t.arm.valve == ValveModel::Linear) as i32 as f64,
        |t, v| {
            t.arm.valve = if v != 0.0 {
                ValveModel::Linear
            } else {
                ValveModel::SquareRoot
            }
        },
    )
    .key("plant.linear_valve")
    .fmu_fixed("linearValve")
    .doc("Linearised valve flow (eqs 4.11/4.12) instead of the square-root law"),
    Param::<ArmSettings>::new(
        Kind::Flag,
        |t| t.arm.servo_valve.is_some() as i32 as f64,
        |t, v| t.arm.servo_valve = (v != 0.0).then(ServoValve::default),
    )
    .key("plant.servo_valve")
    .fmu_fixed("servoValve")
    .doc("Second-order servovalve spool dynamics, 20 Hz, damping 0.6 (adds order 2 per joint)"),
    count!(ArmSettings; arm.delay_steps)
        .key("plant.delay_steps")
        .fmu_fixed("delaySteps")
        .range(Range::new(0.0, 1000.0))
        .doc("Transport delay of the spool command in samples"),
    real!(ArmSettings; arm.gravity)
        .key("plant.gravity")
        .fmu_fixed("gravity")
        .unit("m/s2")
        .range(Range::NON_NEGATIVE)
        .doc("Gravitational acceleration; 0 turns gravity off"),
    flag!(ArmSettings; arm.relief_valves)
        .key("plant.relief_valves")
        .fmu_fixed("reliefValves")
        .doc("Relief/anti-cavitation valves keep pressures in [P_res, P_sup]"),
    real!(ArmSettings; input_scale)
        .fmu_fixed("inputScale")
        .unit("m")
        .range(Range::new(1e-12, 1e12))
        .doc("Spool position per unit of input (0.01 when a controller works in cm)"),
    real!(ArmSettings; arm.motor_damping)
        .key("plant.motor_damping")
        .fmu_fixed("motorDamping")
        .unit("N.m.s/rad")
        .range(Range::NON_NEGATIVE)
        .doc("Viscous damping b_m of each hydraulic motor (eq. 4.15; the thesis gives no value): with b_m = 0 a joint at rest, its spool closed, is an undamped oil column"),
    real!(ArmSettings; disturbance.noise.std1)
        .fmu_fixed("noiseStd1")
        .unit("rad")
        .range(Range::new(0.0, MAX_OUTPUT_DISTURBANCE))
        .doc("Standard deviation of the measurement noise added to theta1 (a sensor's; 0: none). The simulator's noise.std, noise.pole, noise.seed give the same noise sample for sample"),
    real!(ArmSettings; disturbance.noise.std2)
        .fmu_fixed("noiseStd2")
        .unit("rad")
        .range(Range::new(0.0, MAX_OUTPUT_DISTURBANCE))
        .doc("Standard deviation of the measurement noise added to theta2 (0: none)"),
    real!(ArmSettings; disturbance.noise.pole)
        .fmu_fixed("noisePole")
        .range(Range::new(0.0, MAX_POLE))
        .doc("AR(1) pole p of the noise on both angles, n(k) = p*n(k-1) + e(k), scaled so that n keeps its standard deviation; 0: white"),
    count!(ArmSettings; disturbance.noise.seed)
        .fmu_fixed("noiseSeed")
        .range(Range::new(0.0, MAX_NOISE_SEED as f64))
        .doc("Seed of the noise generator (ChaCha8), drawn theta1 then theta2 at each sample"),
    real!(ArmSettings; disturbance.load.step1)
        .fmu_fixed("loadStep1")
        .unit("rad")
        .range(Range::new(-MAX_OUTPUT_DISTURBANCE, MAX_OUTPUT_DISTURBANCE))
        .doc("Load disturbance: a step added to theta1 from loadTime on (0: none). The simulator's disturbance.step, disturbance.at give the same step"),
    real!(ArmSettings; disturbance.load.step2)
        .fmu_fixed("loadStep2")
        .unit("rad")
        .range(Range::new(-MAX_OUTPUT_DISTURBANCE, MAX_OUTPUT_DISTURBANCE))
        .doc("Load disturbance: a step added to theta2 from loadTime on (0: none)"),
    real!(ArmSettings; disturbance.load.time)
        .fmu_fixed("loadTime")
        .unit("s")
        .range(Range::NON_NEGATIVE)
        .doc("When the load steps come in (the outputs at the first sample at or after it carry them)"),
];
