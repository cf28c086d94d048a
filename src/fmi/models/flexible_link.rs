//! `FlexibleLink.fmu`: the flexible one-link arm (thesis ch. 3, App. B),
//! sampled exactly (ZOH) at its period `h`.

use super::{parameters_reproducing, OutputAdditions, PlantIo, PlantRuntime, Runtime};
use crate::error::Result;
use crate::fmi::variables::{
    apply_params, DefaultExperiment, ModelSpec, Values, VarType, Variability, Variable,
};
use crate::params::plant::{OutputDisturbance, SampledLink, FLEXIBLE_LINK};
use crate::plant::flexible_link::{FlexibleLink, FlexibleLinkConfig};
use std::sync::OnceLock;

/// The largest hub torque the FMU takes \[N·m\] (the thesis's motor gives
/// a few; the link's state stays finite for days of simulated time).
pub const MAX_TORQUE: f64 = 1e9;

/// The table.
pub fn spec() -> &'static ModelSpec {
    static SPEC: OnceLock<ModelSpec> = OnceLock::new();
    SPEC.get_or_init(|| {
        use Variability::*;
        ModelSpec::new(
            "FlexibleLink",
            "Flexible one-link arm with 0-5 cantilever vibration modes (thesis ch. 3, App. B), torque in, tip position out; exact zero-order-hold sampling.",
            vec![
                Variable::real_input("tau", 0.0).range(-MAX_TORQUE, MAX_TORQUE).unit("N.m").describe("Hub torque, held over each sample"),
                Variable::output("y_tip", VarType::Real, Continuous).describe("Tip position theta + sum of modal coordinates (rad-equivalent)"),
                Variable::output("theta", VarType::Real, Continuous).unit("rad").describe("Hub angle"),
            ]
            .into_iter()
            .chain(FLEXIBLE_LINK.iter().map(|p| Variable::from_param(p, &SampledLink::default())))
            .collect(),
            vec![],
            DefaultExperiment { start: 0.0, stop: 10.0, step: 0.01 },
            "Connect a controller's output to <code>tau</code> and <code>y_tip</code> back to its measurement. \
             With <code>GpcMod</code>: <code>GpcMod.u → FlexibleLink.tau</code>, <code>FlexibleLink.y_tip → GpcMod.y</code>, \
             both at communication step <code>h</code> = 0.01 s. The outputs after <code>fmi2DoStep(t, H)</code> are those at t + H.",
        )
    })
}

fn config(values: &Values) -> Result<SampledLink> {
    let mut t = SampledLink::default();
    apply_params(FLEXIBLE_LINK, spec(), values, &mut t);
    t.link.validate()?;
    Ok(t)
}

/// The FMU parameters that reproduce `cfg` sampled at `h` with measurement
/// `disturbance` added to `y_tip`, or `None` if `cfg` uses something the FMU does
/// not expose (a custom beam).
pub fn parameters_for(
    cfg: &FlexibleLinkConfig,
    h: f64,
    disturbance: OutputDisturbance,
) -> Option<Vec<(&'static str, f64)>> {
    let wanted = SampledLink {
        link: cfg.clone(),
        h,
        disturbance,
    };
    parameters_reproducing(FLEXIBLE_LINK, spec(), &wanted, config)
}

/// Builds the plant at rest.
pub fn build(values: &mut Values, start_time: f64) -> Result<Box<dyn Runtime>> {
    let t = config(values)?;
    let plant = FlexibleLink::new(&t.link, t.h)?;
    let io = PlantIo {
        model: "FlexibleLink",
        inputs: &["tau"],
        outputs: &["y_tip", "theta"],
        input_scale: 1.0,
        work_per_sample: 1.0,
        additions: OutputAdditions::new(&t.disturbance, 1, start_time, t.h)?,
    };
    Ok(Box::new(PlantRuntime::new(plant, spec(), io, values)))
}
