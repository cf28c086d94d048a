//! `modelDescription.xml` and `documentation/index.html`, generated from a
//! [`ModelSpec`] — the same table the runtime checks every call against.

use super::instance::Api;
use super::variables::{
    Causality, EnumType, ModelSpec, VarType, Variability, Variable, LOG_CATEGORIES, UNITS,
};
use std::fmt::Write;

/// A number as `xs:double` text that parses back to the same value.
pub fn xml_number(v: f64) -> String {
    if v.is_infinite() {
        return if v > 0.0 { "INF".into() } else { "-INF".into() };
    }
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        format!("{v:e}")
    }
}

pub(super) fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

pub(super) fn causality(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
    }
}

pub(super) fn variability(v: Variability) -> &'static str {
    match v {
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    }
}

/// The FMI 2.0 model description of `spec` (with `spec.guid`).
pub fn model_description(spec: &ModelSpec) -> String {
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{id}" guid="{guid}" description="{desc}" generationTool="gpcmod {ver}" variableNamingConvention="structured" numberOfEventIndicators="0">"#,
        id = spec.identifier,
        guid = spec.guid,
        desc = escape(spec.description),
        ver = env!("CARGO_PKG_VERSION"),
    );
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{}" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>"#,
        spec.identifier
    );
    unit_definitions(&mut x, spec, false);
    if !spec.enums.is_empty() {
        x.push_str("  <TypeDefinitions>\n");
        for e in &spec.enums {
            let _ = writeln!(x, r#"    <SimpleType name="{}">"#, e.name);
            x.push_str("      <Enumeration>\n");
            enumeration_items(&mut x, e, "        ");
            x.push_str("      </Enumeration>\n    </SimpleType>\n");
        }
        x.push_str("  </TypeDefinitions>\n");
    }
    log_categories_and_experiment(&mut x, spec);
    x.push_str("  <ModelVariables>\n");
    for (vr, v) in spec.variables.iter().enumerate() {
        let initial = initial(v.causality);
        let _ = writeln!(x, r#"    <!-- index {} -->"#, vr + 1);
        let _ = writeln!(
            x,
            r#"    <ScalarVariable name="{}" valueReference="{vr}" causality="{}" variability="{}"{initial} description="{}">"#,
            escape(&v.name),
            causality(v.causality),
            variability(v.variability),
            escape(&v.description)
        );
        let mut attrs = String::new();
        if let VarType::Enumeration(t) = v.ty {
            let _ = write!(attrs, r#" declaredType="{t}""#);
        }
        if v.causality != Causality::Output {
            let _ = write!(attrs, r#" start="{}""#, start_text(v));
        }
        unit_and_range(&mut attrs, v);
        let tag = match v.ty {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::Enumeration(_) => "Enumeration",
        };
        let _ = writeln!(x, "      <{tag}{attrs}/>\n    </ScalarVariable>");
    }
    x.push_str("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n");
    let outputs: Vec<usize> = spec
        .variables
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i + 1)
        .collect();
    // No output reacts to an input within the same communication point:
    // outputs change only in fmi2DoStep.
    for i in &outputs {
        let _ = writeln!(x, r#"      <Unknown index="{i}" dependencies=""/>"#);
    }
    x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
    for i in &outputs {
        let _ = writeln!(x, r#"      <Unknown index="{i}"/>"#);
    }
    x.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    x
}

/// ` initial="…"` of a variable of causality `c` (none for inputs).
pub(super) fn initial(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => r#" initial="exact""#,
        Causality::Output => r#" initial="calculated""#,
        Causality::Input => "",
    }
}

/// A variable's start value as XML text (Booleans as true/false).
pub(super) fn start_text(v: &Variable) -> String {
    match v.ty {
        VarType::Boolean => (if v.start != 0.0 { "true" } else { "false" }).into(),
        _ => xml_number(v.start),
    }
}

/// Appends the ` unit`, ` min` and ` max` attributes a variable has
/// (Booleans and limits that may be ±INF have none). FMI's min and max are inclusive, so an open
/// bound (P0 > 0, informativeRatio < 1) is declared as a value just inside
/// it, which a master sweeping to the declared bounds may set.
pub(super) fn unit_and_range(attrs: &mut String, v: &Variable) {
    if let Some(u) = v.unit {
        let _ = write!(attrs, r#" unit="{u}""#);
    }
    // A limit that may be ±INF (off) has no inclusive FMI range that holds
    // both that and its finite bounds: the variable table's doc gives them.
    if v.ty != VarType::Boolean && !v.allow_infinite {
        if let Some(m) = v.min {
            // Above an open 0 the smallest normal f64, which tools parse
            // without subnormal trouble.
            let m = match (v.min_open, m == 0.0) {
                (true, true) => f64::MIN_POSITIVE,
                (true, false) => m.next_up(),
                (false, _) => m,
            };
            let _ = write!(attrs, r#" min="{}""#, xml_number(m));
        }
        if let Some(m) = v.max {
            let m = if v.max_open { m.next_down() } else { m };
            let _ = write!(attrs, r#" max="{}""#, xml_number(m));
        }
    }
}

/// The `<Item>` lines of an enumeration type, values 1, 2, …, indented by
/// `indent`.
pub(super) fn enumeration_items(x: &mut String, e: &EnumType, indent: &str) {
    for (i, (name, desc)) in e.items.iter().enumerate() {
        let _ = writeln!(
            x,
            r#"{indent}<Item name="{name}" value="{}" description="{}"/>"#,
            i + 1,
            escape(desc)
        );
    }
}

/// `UnitDefinitions` of the units `spec`'s variables use (and seconds,
/// the unit of FMI 3's `time`, if `with_time`).
pub(super) fn unit_definitions(x: &mut String, spec: &ModelSpec, with_time: bool) {
    let used: Vec<_> = UNITS
        .iter()
        .filter(|u| {
            (with_time && u.name == "s") || spec.variables.iter().any(|v| v.unit == Some(u.name))
        })
        .collect();
    if !used.is_empty() {
        x.push_str("  <UnitDefinitions>\n");
        for u in used {
            let names = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];
            let attrs: String = names
                .iter()
                .zip(u.exponents)
                .filter(|(_, e)| *e != 0)
                .map(|(n, e)| format!(r#" {n}="{e}""#))
                .collect();
            let _ = writeln!(
                x,
                r#"    <Unit name="{}"><BaseUnit{attrs}/></Unit>"#,
                u.name
            );
        }
        x.push_str("  </UnitDefinitions>\n");
    }
}

/// `LogCategories` and `DefaultExperiment`, the same in FMI 2 and 3.
pub(super) fn log_categories_and_experiment(x: &mut String, spec: &ModelSpec) {
    let de = spec.default_experiment;
    x.push_str("  <LogCategories>\n");
    for (name, desc) in LOG_CATEGORIES {
        let _ = writeln!(
            x,
            r#"    <Category name="{name}" description="{}"/>"#,
            escape(desc)
        );
    }
    x.push_str("  </LogCategories>\n");
    let _ = writeln!(
        x,
        r#"  <DefaultExperiment startTime="{}" stopTime="{}" stepSize="{}"/>"#,
        xml_number(de.start),
        xml_number(de.stop),
        xml_number(de.step)
    );
}

/// A GUID derived from the model description text (two FNV-1a 64 hashes):
/// any change of the variable table changes it.
pub fn guid_of(text: &str) -> String {
    let fnv = |seed: u64| {
        text.bytes()
            .fold(seed, |h, b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3))
    };
    let (a, b) = (fnv(0xcbf2_9ce4_8422_2325), fnv(0x8422_2325_cbf2_9ce4));
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

/// `documentation/index.html`: what the FMU does, its variables, an example
/// loop (the variables as FMI 2 numbers them; FMI 3 has `theta0` as one
/// array and the independent variable `time`).
pub fn documentation(spec: &ModelSpec, api: Api) -> String {
    let version = match api {
        Api::Fmi2 => format!("FMI 2.0 Co-Simulation, GUID <code>{}</code>", spec.guid),
        Api::Fmi3 => format!(
            "FMI 3.0 Co-Simulation, instantiationToken <code>{}</code>; <code>theta0</code> is one Float64 array, enumerations are Int64, <code>time</code> has value reference {}",
            spec.token3,
            super::variables::FMI3_TIME_VR
        ),
    };
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{id}</title>\
         <style>body{{font-family:sans-serif;max-width:60em;margin:2em auto}}\
         td,th{{border-bottom:1px solid #ddd;padding:2px 8px;text-align:left}}</style></head><body>\n\
         <h1>{id}</h1>\n<p>{desc}</p>\n<p>{version}, generated by gpcmod {ver}.</p>\n\
         <h2>Using it</h2>\n<p>{usage}</p>\n<h2>Variables</h2>\n<table><tr><th>name</th><th>causality</th>\
         <th>variability</th><th>type</th><th>start</th><th>range</th><th>unit</th><th>description</th></tr>\n",
        id = spec.identifier,
        desc = escape(spec.description),
        ver = env!("CARGO_PKG_VERSION"),
        usage = spec.usage,
    );
    for v in &spec.variables {
        let ty = match v.ty {
            VarType::Enumeration(t) => {
                let items = spec
                    .enums
                    .iter()
                    .find(|e| e.name == t)
                    .map(|e| {
                        e.items
                            .iter()
                            .enumerate()
                            .map(|(i, (n, _))| format!("{}={n}", i + 1))
                            .collect::<Vec<_>>()
                            .join(", ")
                    })
                    .unwrap_or_default();
                format!("Integer ({items})")
            }
            other => other.access().to_string(),
        };
        let start = if v.causality == Causality::Output {
            String::from("calculated")
        } else {
            xml_number(v.start)
        };
        let range = match (v.min, v.max) {
            (None, None) => String::new(),
            (a, b) => format!(
                "[{}, {}]",
                a.map_or("-INF".into(), xml_number),
                b.map_or("INF".into(), xml_number)
            ),
        };
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{ty}</td><td>{start}</td><td>{range}</td><td>{}</td><td>{}</td></tr>",
            escape(&v.name),
            causality(v.causality),
            variability(v.variability),
            v.unit.unwrap_or(""),
            escape(&v.description)
        );
    }
    h.push_str("</table>\n");
    h.push_str(match api {
        Api::Fmi2 => EXAMPLE_LOOP,
        Api::Fmi3 => EXAMPLE_LOOP_FMI3,
    });
    h.push_str("</body></html>\n");
    h
}

/// The example loop every FMU's documentation shows: GpcMod around the
/// flexible link with fmpy, controller then plant (Gauss–Seidel).
const EXAMPLE_LOOP: &str = r#"<h2>Example loop (fmpy, controller then plant)</h2>
<pre>
from fmpy import read_model_description, extract
from fmpy.fmi2 import FMU2Slave

def slave(path, name, **params):
    md = read_model_description(path)
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode()
    for k, v in params.items():
        (s.setInteger if isinstance(v, int) else s.setReal)([vr[k]], [v])
    s.exitInitializationMode()
    return s, vr

ctrl, c = slave("GpcMod.fmu", "controller", order0=4, orderMin=2, orderMax=12,
                N2=30, **{"lambda": 1e-3}, P0=1e6, maxTrace=1e12)
link, p = slave("FlexibleLink.fmu", "plant", modes=2)
h = 0.01
for k in range(1000):
    t = k * h
    ctrl.setReal([c["w"], c["y"]], [1.0, link.getReal([p["y_tip"]])[0]])
    ctrl.doStep(t, h)
    link.setReal([p["tau"]], ctrl.getReal([c["u"]]))
    link.doStep(t, h)
print(ctrl.getInteger([c["order"]]))   # the order MOD ended at
</pre>
<p><code>gpcmod fmu setup NAME</code> prints the parameters that make such a loop
reproduce the built-in scenario NAME exactly (the initial model
<code>theta0[i]</code> included).</p>
"#;

/// The same loop through fmpy's FMI 3 API (the FMI 3 FMUs' documentation).
const EXAMPLE_LOOP_FMI3: &str = r#"<h2>Example loop (fmpy FMI 3, controller then plant)</h2>
<pre>
from fmpy import read_model_description, extract
from fmpy.fmi3 import FMU3Slave

def slave(path, name, floats={}, ints={}):
    md = read_model_description(path)
    s = FMU3Slave(guid=md.guid, unzipDirectory=extract(path),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s.instantiate(); s.enterInitializationMode(startTime=0.0)
    for k, v in floats.items():
        s.setFloat64([vr[k]], v if isinstance(v, list) else [v])
    for k, v in ints.items():
        s.setInt32([vr[k]], [v])
    s.exitInitializationMode()
    return s, vr

ctrl, c = slave("GpcMod.fmu", "controller",
                floats={"lambda": 1e-3, "P0": 1e6, "maxTrace": 1e12, "theta0": [0.0] * 32},
                ints={"order0": 4, "orderMin": 2, "orderMax": 12, "N2": 30})
link, p = slave("FlexibleLink.fmu", "plant", ints={"modes": 2})
h = 0.01
for k in range(1000):
    t = k * h
    ctrl.setFloat64([c["w"], c["y"]], [1.0, link.getFloat64([p["y_tip"]])[0]])
    ctrl.doStep(t, h)
    link.setFloat64([p["tau"]], ctrl.getFloat64([c["u"]]))
    link.doStep(t, h)
print(ctrl.getInt32([c["order"]]))   # the order MOD ended at
</pre>
<p><code>theta0</code> is one array of 32 values: <code>setFloat64([vr], values)</code>
with nValues = 32. <code>gpcmod fmu setup NAME</code> prints a scenario's
parameters with the FMI 2 names <code>theta0[i]</code>, i.e. the array's elements.</p>
"#;
