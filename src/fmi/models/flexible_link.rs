//! `FlexibleLink.fmu`: the flexible one-link arm (thesis ch. 3, App. B),
//! sampled exactly (ZOH) at its period `h`.

use super::{PlantRuntime, Runtime};
use crate::error::Result;
use crate::fmi::variables::{DefaultExperiment, ModelSpec, Values, VarType, Variability, Variable};
use crate::plant::flexible_link::{FlexibleLink, FlexibleLinkConfig, MAX_MODES};
use crate::plant::ParameterSource;
use std::sync::OnceLock;

/// The table.
pub fn spec() -> &'static ModelSpec {
    static SPEC: OnceLock<ModelSpec> = OnceLock::new();
    SPEC.get_or_init(|| {
        let d = FlexibleLinkConfig::default();
        use Variability::*;
        ModelSpec::new(
            "FlexibleLink",
            "Flexible one-link arm with 0-5 cantilever vibration modes (thesis ch. 3, App. B), torque in, tip position out; exact zero-order-hold sampling.",
            vec![
                Variable::real_input("tau", 0.0).unit("N.m").describe("Hub torque, held over each sample"),
                Variable::output("y_tip", VarType::Real, Continuous).describe("Tip position theta + sum of modal coordinates (rad-equivalent)"),
                Variable::output("theta", VarType::Real, Continuous).unit("rad").describe("Hub angle"),
                Variable::real_parameter("h", Fixed, 0.01).range(1e-6, 1.0).unit("s").describe("Sample period; every communication step must be a whole multiple of it"),
                Variable::integer_parameter("modes", Fixed, d.modes as i32).range(0.0, MAX_MODES as f64).describe("Number of vibration modes (plant order 2 + 2*modes)"),
                Variable::integer_parameter("source", Fixed, 1).range(1.0, 2.0).describe("Where the modal parameters come from: 1 physics (exact, SI), 2 thesis (Table B.1 as printed, misprints included)"),
                Variable::real_parameter("damping", Fixed, d.damping).min(0.0).unit("N.m.s/rad").describe("Viscous damping on the hub and on each mode"),
                Variable::real_parameter("hubInertia", Fixed, d.hub_inertia).min(0.0).unit("kg.m2").describe("Hub and motor inertia added to the beam's (physics source)"),
            ],
            vec![],
            DefaultExperiment { start: 0.0, stop: 10.0, step: 0.01 },
            "Connect a controller's output to <code>tau</code> and <code>y_tip</code> back to its measurement. \
             With <code>GpcMod</code>: <code>GpcMod.u → FlexibleLink.tau</code>, <code>FlexibleLink.y_tip → GpcMod.y</code>, \
             both at communication step <code>h</code> = 0.01 s. The outputs after <code>fmi2DoStep(t, H)</code> are those at t + H.",
        )
    })
}

fn config(values: &Values) -> Result<(FlexibleLinkConfig, f64)> {
    let s = spec();
    let cfg = FlexibleLinkConfig {
        modes: values.by_name(s, "modes") as usize,
        source: if values.by_name(s, "source") == 2.0 {
            ParameterSource::Thesis
        } else {
            ParameterSource::Physics
        },
        damping: values.by_name(s, "damping"),
        hub_inertia: values.by_name(s, "hubInertia"),
        ..FlexibleLinkConfig::default()
    };
    cfg.validate()?;
    Ok((cfg, values.by_name(s, "h")))
}

/// The FMU parameters that reproduce `cfg` sampled at `h`, or `None` if
/// `cfg` uses something the FMU does not expose (a custom beam).
pub fn parameters_for(cfg: &FlexibleLinkConfig, h: f64) -> Option<Vec<(&'static str, f64)>> {
    let p = vec![
        ("h", h),
        ("modes", cfg.modes as f64),
        (
            "source",
            if cfg.source == ParameterSource::Thesis {
                2.0
            } else {
                1.0
            },
        ),
        ("damping", cfg.damping),
        ("hubInertia", cfg.hub_inertia),
    ];
    let mut v = spec().start_values();
    for (n, x) in &p {
        v.set(spec().vr(n), *x);
    }
    (config(&v).ok()? == (cfg.clone(), h)).then_some(p)
}

/// Builds the plant at rest.
pub fn build(values: &mut Values, _start_time: f64) -> Result<Box<dyn Runtime>> {
    let (cfg, h) = config(values)?;
    let plant = FlexibleLink::new(&cfg, h)?;
    Ok(Box::new(PlantRuntime::new(
        plant,
        "FlexibleLink",
        spec(),
        &["tau"],
        &["y_tip", "theta"],
        1.0,
        values,
    )))
}
