//! The FMI 3.0 `modelDescription.xml` of a [`ModelSpec`]: the same table as
//! the FMI 2 description, with FMI 3's types (Float64, Int32, Int64 for
//! enumerations, Boolean), the runs `theta0[1]`…`theta0[n]` as one array
//! `theta0` (`<Dimension start="n"/>`), and the independent variable `time`.

use super::description::{
    causality, enumeration_items, escape, initial, log_categories_and_experiment, start_text,
    unit_and_range, unit_definitions, variability,
};
use super::variables::{Causality, ModelSpec, VarType, FMI3_TIME_VR};
use std::fmt::Write;

/// The FMI 3.0 Co-Simulation model description of `spec` (with `spec.token3`).
///
/// `fixedInternalStepSize` is not declared: every model's sample period is
/// the parameter `h`, chosen by the user, not a constant of the build.
pub fn model_description(spec: &ModelSpec) -> String {
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="3.0" modelName="{id}" instantiationToken="{token}" description="{desc}" generationTool="gpcmod {ver}" variableNamingConvention="structured">"#,
        id = spec.identifier,
        token = spec.token3,
        desc = escape(spec.description),
        ver = env!("CARGO_PKG_VERSION"),
    );
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{}" needsExecutionTool="false" canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false" providesAdjointDerivatives="false" providesPerElementDependencies="false" canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="0" providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="false" canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="false"/>"#,
        spec.identifier
    );
    unit_definitions(&mut x, spec, true);
    if !spec.enums.is_empty() {
        x.push_str("  <TypeDefinitions>\n");
        for e in &spec.enums {
            let _ = writeln!(x, r#"    <EnumerationType name="{}">"#, e.name);
            enumeration_items(&mut x, e, "      ");
            x.push_str("    </EnumerationType>\n");
        }
        x.push_str("  </TypeDefinitions>\n");
    }
    log_categories_and_experiment(&mut x, spec);
    x.push_str("  <ModelVariables>\n");
    let _ = writeln!(
        x,
        r#"    <Float64 name="time" valueReference="{FMI3_TIME_VR}" causality="independent" variability="continuous" unit="s" description="Simulation time"/>"#
    );
    for (name, vr, n) in spec.fmi3_variables() {
        let v = &spec.variables[vr as usize];
        let tag = v.ty.access_fmi3();
        let tag = if let VarType::Enumeration(_) = v.ty {
            "Enumeration"
        } else {
            tag
        };
        let mut attrs = format!(r#" name="{}" valueReference="{vr}""#, escape(name));
        if let VarType::Enumeration(t) = v.ty {
            let _ = write!(attrs, r#" declaredType="{t}""#);
        }
        let _ = write!(
            attrs,
            r#" causality="{}" variability="{}""#,
            causality(v.causality),
            variability(v.variability)
        );
        attrs.push_str(initial(v.causality));
        let _ = write!(attrs, r#" description="{}""#, escape(&v.description));
        if v.causality != Causality::Output {
            let starts: Vec<String> = spec.variables[vr as usize..(vr + n) as usize]
                .iter()
                .map(start_text)
                .collect();
            let _ = write!(attrs, r#" start="{}""#, starts.join(" "));
        }
        unit_and_range(&mut attrs, v);
        if n > 1 {
            let _ = writeln!(
                x,
                "    <{tag}{attrs}>\n      <Dimension start=\"{n}\"/>\n    </{tag}>"
            );
        } else {
            let _ = writeln!(x, "    <{tag}{attrs}/>");
        }
    }
    x.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    let outputs: Vec<u32> = spec
        .fmi3_variables()
        .filter(|(_, vr, _)| spec.variables[*vr as usize].causality == Causality::Output)
        .map(|(_, vr, _)| vr)
        .collect();
    // No output reacts to an input within the same communication point:
    // outputs change only in fmi3DoStep.
    for vr in &outputs {
        let _ = writeln!(x, r#"    <Output valueReference="{vr}" dependencies=""/>"#);
    }
    for vr in &outputs {
        let _ = writeln!(x, r#"    <InitialUnknown valueReference="{vr}"/>"#);
    }
    x.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    x
}
