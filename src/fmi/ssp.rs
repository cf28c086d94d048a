//! An SSP 1.0 System Structure Description (`SystemStructure.ssd`) of a
//! [`CosimSetup`]: one component per FMU instance (`resources/<model>.fmu`),
//! a connector per wired input and output, a connection per wire, every
//! parameter value inline, and the default experiment with the fixed step
//! as the Open Simulation Platform annotation that libcosim reads its
//! algorithm from.
//!
//! The setpoint `w` is an input no SSD can drive with a signal; its value
//! at t = 0 is bound as an initial value, so the loop run on its own is a
//! step response, and a master that feeds `w` (as `tools/fmu_check.py`
//! does through libcosim's override manipulator) reproduces the scenario.

use super::description::xml_number;
use super::models::by_identifier;
use super::setup::CosimSetup;
use super::variables::VarType;
use std::fmt::Write;

const NAMESPACES: &str = concat!(
    r#"xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" "#,
    r#"xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" "#,
    r#"xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" "#,
    r#"xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations""#
);

/// The SSD text of `setup` for the system `name`, with the setpoint of
/// the i-th controller (the i-th instance with an input `w`) starting at
/// `w0[i]`. Fails if an instance names a model or variable this library
/// does not have.
pub fn system_structure(setup: &CosimSetup, name: &str, w0: &[f64]) -> Result<String, String> {
    let esc = super::description::escape;
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<ssd:SystemStructureDescription name="{}" version="1.0" generationTool="gpcmod {}" {NAMESPACES}>"#,
        esc(name),
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(x, r#"  <ssd:System name="loop">"#);
    x.push_str("    <ssd:Elements>\n");
    let mut setpoints = w0.iter();
    for inst in &setup.instances {
        let kind =
            by_identifier(inst.model).ok_or_else(|| format!("no FMU model {}", inst.model))?;
        let spec = (kind.spec)();
        let _ = writeln!(
            x,
            r#"      <ssd:Component name="{}" type="application/x-fmu-sharedlibrary" source="resources/{}.fmu">"#,
            esc(&inst.name),
            inst.model
        );
        x.push_str("        <ssd:Connectors>\n");
        let inputs = setup
            .connections
            .iter()
            .filter(|c| c.to == inst.name)
            .map(|c| (c.input, "input"));
        let outputs = setup
            .connections
            .iter()
            .filter(|c| c.from == inst.name)
            .map(|c| (c.output, "output"));
        for (connector, kind) in inputs.chain(outputs) {
            let _ = writeln!(
                x,
                r#"          <ssd:Connector name="{connector}" kind="{kind}"><ssc:Real/></ssd:Connector>"#
            );
        }
        x.push_str("        </ssd:Connectors>\n");
        let mut values: Vec<(String, f64)> = inst.parameters.clone();
        if spec.find("w").is_some() {
            let w = setpoints
                .next()
                .ok_or_else(|| format!("no setpoint given for {}", inst.name))?;
            values.push(("w".into(), *w));
        }
        x.push_str("        <ssd:ParameterBindings>\n          <ssd:ParameterBinding>\n            <ssd:ParameterValues>\n");
        let _ = writeln!(
            x,
            r#"              <ssv:ParameterSet version="1.0" name="{}">"#,
            esc(&inst.name)
        );
        x.push_str("                <ssv:Parameters>\n");
        for (pname, value) in &values {
            let vr = spec
                .find(pname)
                .ok_or_else(|| format!("{} has no variable {pname}", inst.model))?;
            let typed = match spec.variables[vr as usize].ty {
                VarType::Real => format!(r#"<ssv:Real value="{}"/>"#, xml_number(*value)),
                VarType::Integer | VarType::Enumeration(_) => {
                    format!(r#"<ssv:Integer value="{}"/>"#, *value as i64)
                }
                VarType::Boolean => format!(r#"<ssv:Boolean value="{}"/>"#, *value != 0.0),
            };
            let _ = writeln!(
                x,
                r#"                  <ssv:Parameter name="{}">{typed}</ssv:Parameter>"#,
                esc(pname)
            );
        }
        x.push_str("                </ssv:Parameters>\n              </ssv:ParameterSet>\n");
        x.push_str("            </ssd:ParameterValues>\n          </ssd:ParameterBinding>\n        </ssd:ParameterBindings>\n");
        x.push_str("      </ssd:Component>\n");
    }
    x.push_str("    </ssd:Elements>\n    <ssd:Connections>\n");
    for c in &setup.connections {
        let _ = writeln!(
            x,
            r#"      <ssd:Connection startElement="{}" startConnector="{}" endElement="{}" endConnector="{}"/>"#,
            esc(&c.from),
            c.output,
            esc(&c.to),
            c.input
        );
    }
    x.push_str("    </ssd:Connections>\n  </ssd:System>\n");
    let _ = writeln!(
        x,
        r#"  <ssd:DefaultExperiment startTime="0" stopTime="{}">"#,
        xml_number(setup.duration)
    );
    x.push_str(
        "    <ssd:Annotations>\n      <ssc:Annotation type=\"com.opensimulationplatform\">\n",
    );
    let _ = writeln!(
        x,
        r#"        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{}"/></osp:Algorithm>"#,
        xml_number(setup.step)
    );
    x.push_str("      </ssc:Annotation>\n    </ssd:Annotations>\n  </ssd:DefaultExperiment>\n");
    x.push_str("</ssd:SystemStructureDescription>\n");
    Ok(x)
}
