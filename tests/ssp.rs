//! The SSP system structure: the shipped example is current, and every
//! instance, parameter and connection of a scenario's co-simulation is in
//! the SSD (libcosim's run of it is checked in tools/fmu_check.py).

use gpcmod::fmi::setup::cosim_setup;
use gpcmod::fmi::ssp::system_structure;
use gpcmod::sim::scenario;

fn ssd_of(name: &str) -> String {
    let s = scenario::find(name).unwrap();
    let setup = cosim_setup(&s.config).unwrap();
    let w0: Vec<f64> = s.config.loops.iter().map(|l| l.setpoint.at(0.0)).collect();
    system_structure(&setup, name, &w0).unwrap()
}

#[test]
fn the_shipped_example_is_current() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/fmu/examples/fig6.12-A/SystemStructure.ssd"
    );
    let shipped = std::fs::read_to_string(path).unwrap();
    assert!(
        shipped == ssd_of("fig6.12-A"),
        "{path} is stale: regenerate it with `cargo run --release -- fmu setup fig6.12-A --ssp target/x.ssp && unzip -p target/x.ssp SystemStructure.ssd > {path}`"
    );
}

#[test]
fn every_parameter_and_connection_of_the_two_loop_arm_is_in_the_ssd() {
    let s = scenario::find("fig6.18-A").unwrap();
    let setup = cosim_setup(&s.config).unwrap();
    let ssd = ssd_of("fig6.18-A");
    for inst in &setup.instances {
        assert!(ssd.contains(&format!(r#"<ssd:Component name="{}""#, inst.name)));
        for (name, _) in &inst.parameters {
            assert!(
                ssd.contains(&format!(r#"<ssv:Parameter name="{name}">"#)),
                "{name}"
            );
        }
    }
    for c in &setup.connections {
        assert!(ssd.contains(&format!(
            r#"startElement="{}" startConnector="{}" endElement="{}" endConnector="{}""#,
            c.from, c.output, c.to, c.input
        )));
    }
    // One setpoint per controller, at its value at t = 0.
    assert_eq!(ssd.matches(r#"<ssv:Parameter name="w">"#).count(), 2);
    assert!(
        ssd.contains(r#"<osp:FixedStepAlgorithm baseStepSize="5e-3"/>"#),
        "{ssd}"
    );
}

#[test]
fn a_setup_with_an_unknown_variable_is_refused() {
    let s = scenario::find("fig6.12-A").unwrap();
    let mut setup = cosim_setup(&s.config).unwrap();
    setup.instances[0]
        .parameters
        .push(("noSuchParameter".into(), 1.0));
    let e = system_structure(&setup, "x", &[1.0]).unwrap_err();
    assert!(e.contains("noSuchParameter"), "{e}");
}
