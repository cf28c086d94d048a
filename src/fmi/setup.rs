//! How a closed-loop scenario maps onto the FMUs: which instances, with which
//! parameters, connected how. Masters (the Rust one in [`crate::fmi::master`],
//! the Python ones in `tools/`) build the co-simulation from this, so that
//! it reproduces [`crate::sim::simulate`] exactly.

use crate::params::plant::{OutputDisturbance, OutputLoad, OutputNoise, MAX_NOISE_SEED};
use crate::sim::{initial_theta, ClosedLoopConfig, PlantSpec};
use serde::Serialize;

/// One FMU instance and the parameter values to set before initialisation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InstanceSetup {
    /// Instance name.
    pub name: String,
    /// Model identifier (`GpcMod`, `FlexibleLink`, `HydraulicArm`).
    pub model: &'static str,
    /// (variable, value), Booleans and Integers as numbers.
    pub parameters: Vec<(String, f64)>,
}

/// A connection `from.output → to.input`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Connection {
    /// Source instance.
    pub from: String,
    /// Its output.
    pub output: &'static str,
    /// Target instance.
    pub to: String,
    /// Its input.
    pub input: &'static str,
}

/// The co-simulation of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CosimSetup {
    /// Instances; controllers first (one per loop), the plant last.
    pub instances: Vec<InstanceSetup>,
    /// Connections between them.
    pub connections: Vec<Connection>,
    /// Communication step = sample period \[s\].
    pub step: f64,
    /// Duration \[s\].
    pub duration: f64,
}

/// The co-simulation that runs `cfg`, or why the FMUs cannot express it.
pub fn cosim_setup(cfg: &ClosedLoopConfig) -> Result<CosimSetup, String> {
    cfg.validate().map_err(|e| e.to_string())?;
    // The run's load step and measurement noise become the plant FMU's.
    let disturbance = plant_disturbance(cfg)?;
    let h = cfg.plant.h();
    let (plant_model, plant_params, wires): (&'static str, _, Vec<(&'static str, &'static str)>) =
        match &cfg.plant {
            PlantSpec::FlexibleLink {
                mode_change: Some(_),
                ..
            } => return Err(
                "the FlexibleLink FMU has a fixed number of modes (no mode change during the run)"
                    .into(),
            ),
            PlantSpec::FlexibleLink { link, h, .. } => (
                "FlexibleLink",
                super::models::flexible_link::parameters_for(link, *h, disturbance).ok_or(
                    "the link uses parameters the FlexibleLink FMU does not expose (beam)",
                )?,
                vec![("tau", "y_tip")],
            ),
            PlantSpec::HydraulicArm { arm } => {
                let scale = cfg.loops[0].input_scale;
                if cfg.loops.iter().any(|l| l.input_scale != scale) {
                    return Err("the HydraulicArm FMU has one inputScale for both joints".into());
                }
                (
                    "HydraulicArm",
                    super::models::hydraulic_arm::parameters_for(arm, scale, disturbance)
                        .ok_or("the arm uses parameters the HydraulicArm FMU does not expose")?,
                    vec![("xv1", "theta1"), ("xv2", "theta2")],
                )
            }
            PlantSpec::ArxTwin { .. } => return Err("the ARX twin plant has no FMU".into()),
        };
    if cfg.plant.loops() == 1 && cfg.loops[0].input_scale != 1.0 {
        return Err("the FlexibleLink FMU has no input scale".into());
    }
    let mut instances = Vec::new();
    let mut connections = Vec::new();
    for (i, l) in cfg.loops.iter().enumerate() {
        let name = if cfg.loops.len() == 1 {
            "controller".to_string()
        } else {
            format!("controller{}", i + 1)
        };
        let theta0 = match &l.controller.estimator.theta0 {
            Some(t) => Some(t.clone()),
            None => initial_theta(
                &cfg.plant,
                i,
                l.controller.estimator.order,
                l.init,
                l.input_scale,
            )
            .map_err(|e| e.to_string())?,
        };
        let parameters = super::models::gpc_mod::parameters_for(l, theta0.as_deref())?;
        let (input, output) = wires[i];
        connections.push(Connection {
            from: name.clone(),
            output: "u",
            to: "plant".into(),
            input,
        });
        connections.push(Connection {
            from: "plant".into(),
            output,
            to: name.clone(),
            input: "y",
        });
        instances.push(InstanceSetup {
            name,
            model: "GpcMod",
            parameters,
        });
    }
    instances.push(InstanceSetup {
        name: "plant".into(),
        model: plant_model,
        parameters: plant_params
            .into_iter()
            .map(|(n, v)| (n.to_string(), v))
            .collect(),
    });
    // Only what differs from the FMUs' start values, so that the set-up is
    // short and (in JSON) free of the infinite "no limit" defaults.
    for inst in &mut instances {
        let spec = (super::models::by_identifier(inst.model)
            .expect("known model")
            .spec)();
        inst.parameters
            .retain(|(n, v)| spec.variables[spec.vr(n) as usize].start != *v);
        if let Some((n, v)) = inst.parameters.iter().find(|(_, v)| !v.is_finite()) {
            return Err(format!(
                "{}.{n} = {v}: not representable in the set-up",
                inst.name
            ));
        }
    }
    Ok(CosimSetup {
        instances,
        connections,
        step: h,
        duration: cfg.duration,
    })
}

/// The run's load step and measurement noise as a plant FMU's parameters:
/// per controlled output, the loop's amplitude applied.
fn plant_disturbance(cfg: &ClosedLoopConfig) -> Result<OutputDisturbance, String> {
    let second = |v: &[f64]| v.get(1).copied().unwrap_or(0.0);
    let noise = match cfg.noise {
        None => OutputNoise::default(),
        Some(n) => {
            let std = cfg.noise_std_per_loop();
            OutputNoise {
                std1: std[0],
                std2: second(&std),
                pole: n.pole,
                seed: usize::try_from(n.seed)
                    .ok()
                    .filter(|s| *s <= MAX_NOISE_SEED)
                    .ok_or(format!(
                        "noise.seed = {}: the plant FMUs' noiseSeed is an Integer up to {MAX_NOISE_SEED}",
                        n.seed
                    ))?,
            }
        }
    };
    let load = match cfg.disturbance {
        None => OutputLoad::default(),
        Some(_) => {
            let step = cfg.load_per_loop();
            OutputLoad {
                step1: step[0],
                step2: second(&step),
                time: cfg.load_from(),
            }
        }
    };
    Ok(OutputDisturbance { noise, load })
}
