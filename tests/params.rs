//! The parameter registry: one declaration per parameter, and everything
//! that names a parameter reading it — the generated docs table, the FMU
//! variable tables (value references, types, starts, ranges unchanged for
//! every variable the FMUs have declared), `--set` with its range checks.

use gpcmod::fmi::description::model_description;
use gpcmod::fmi::models::KINDS;
use gpcmod::params::controller::CONTROLLER;
use gpcmod::params::plant::{FLEXIBLE_LINK, HYDRAULIC_ARM};
use gpcmod::params::run::{LOOP, RUN};
use gpcmod::params::{self, Kind, Param};
use gpcmod::sim::scenario::find;
use std::collections::HashSet;

#[test]
fn docs_parameter_table_is_current() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/parameters.md");
    let committed = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        committed == params::markdown(),
        "docs/parameters.md is out of date: run `cargo run --release -- params > docs/parameters.md`"
    );
}

/// (name, valueReference, causality, variability, type element with its
/// start/min/max) of every ScalarVariable of a modelDescription.xml; the
/// description and unit attributes are left out.
fn variables(xml: &str) -> Vec<String> {
    let attr = |tag: &str, name: &str| -> String {
        let key = format!(" {name}=\"");
        tag.find(&key)
            .map(|i| {
                let rest = &tag[i + key.len()..];
                rest[..rest.find('"').unwrap()].to_string()
            })
            .unwrap_or_default()
    };
    xml.split("<ScalarVariable ")
        .skip(1)
        .map(|block| {
            let head = &block[..block.find('>').unwrap()];
            let body = &block[block.find('<').unwrap() + 1..];
            let ty = &body[..body.find([' ', '/']).unwrap()];
            let elem = &body[..body.find('>').unwrap()];
            format!(
                "{} vr={} {} {} {ty} start={} min={} max={}",
                attr(head, "name"),
                attr(head, "valueReference"),
                attr(head, "causality"),
                attr(head, "variability"),
                attr(elem, "start"),
                attr(elem, "min"),
                attr(elem, "max"),
            )
        })
        .collect()
}

#[test]
fn every_declared_fmu_variable_keeps_its_reference_type_start_and_range() {
    for kind in &KINDS {
        let spec = (kind.spec)();
        let fixture = format!(
            "{}/tests/fixtures/model_description/{}.xml",
            env!("CARGO_MANIFEST_DIR"),
            spec.identifier
        );
        let before = variables(&std::fs::read_to_string(fixture).unwrap());
        let now = variables(&model_description(spec));
        assert!(before.len() > 5, "{}: fixture parsed", spec.identifier);
        assert!(
            now.len() >= before.len(),
            "{}: variables removed",
            spec.identifier
        );
        for (b, n) in before.iter().zip(&now) {
            assert_eq!(b, n, "{}", spec.identifier);
        }
    }
}

/// Within each FMU, every variable (parameters, inputs, outputs, array
/// elements) has a name of its own: a master finds variables by name.
#[test]
fn every_fmu_variable_name_is_unique() {
    for kind in &KINDS {
        let spec = (kind.spec)();
        let mut seen = HashSet::new();
        for v in &spec.variables {
            assert!(
                seen.insert(v.name.as_str()),
                "{}: `{}` declared twice",
                spec.identifier,
                v.name
            );
        }
    }
}

fn keys_of<T>(t: &[Param<T>]) -> Vec<&'static str> {
    t.iter().filter_map(|p| p.key).collect()
}

#[test]
fn keys_and_fmu_names_are_unique() {
    let keys = params::keys();
    let unique: HashSet<_> = keys.iter().collect();
    assert_eq!(unique.len(), keys.len(), "a --set key declared twice");
    fn fmu_names<T>(t: &[Param<T>]) -> usize {
        let names: Vec<_> = t.iter().filter_map(|p| p.fmu.map(|f| f.name)).collect();
        let unique: HashSet<_> = names.iter().collect();
        assert_eq!(unique.len(), names.len(), "an FMU name declared twice");
        names.len()
    }
    assert!(fmu_names(CONTROLLER) > 40);
    assert_eq!(fmu_names(FLEXIBLE_LINK), 10);
    assert_eq!(fmu_names(HYDRAULIC_ARM), 17);
    for p in CONTROLLER {
        assert!(p.key.is_some() || p.fmu.is_some(), "{p:?} is unreachable");
        assert!(!p.doc.is_empty(), "{} has no description", p.name());
    }
}

/// Every default lies in its parameter's range (so the FMUs' start values
/// and the scenarios' values are settable).
fn defaults_in_range<T>(table: &[Param<T>], target: &T) {
    for p in table {
        if matches!(p.kind, Kind::Preset(_)) {
            continue;
        }
        let v = (p.get)(target);
        p.check(p.name(), v)
            .unwrap_or_else(|e| panic!("default of {}: {e}", p.name()));
        if let Some(f) = p.fmu {
            if let Some(r) = f.range {
                r.check(v)
                    .unwrap_or_else(|e| panic!("FMU start of {}: {e}", f.name));
            }
        }
    }
}

#[test]
fn defaults_lie_in_their_ranges() {
    defaults_in_range(CONTROLLER, &params::Tuning::default());
    defaults_in_range(FLEXIBLE_LINK, &params::plant::SampledLink::default());
    defaults_in_range(HYDRAULIC_ARM, &params::plant::ArmSettings::default());
    let link = find("fig6.4-B").unwrap().config;
    defaults_in_range(LOOP, &link.loops[0]);
    defaults_in_range(RUN, &link);
}

/// Setting each key of `table` on `scenario` to the value it reads back
/// changes nothing, and a value just below its lower bound is refused
/// naming the key.
fn settable<T>(
    table: &[Param<T>],
    scenario: &str,
    read: impl Fn(&gpcmod::sim::ClosedLoopConfig) -> T,
) {
    let base = find(scenario).unwrap().config;
    for p in table {
        let Some(key) = p.key else { continue };
        if matches!(p.kind, Kind::Preset(_)) {
            continue;
        }
        let mut c = base.clone();
        let v = (p.get)(&read(&c));
        params::set(&mut c, key, &p.format(v)).unwrap_or_else(|e| panic!("{key}: {e}"));
        assert_eq!(
            (p.get)(&read(&c)).to_bits(),
            v.to_bits(),
            "{key} round trip"
        );
        if p.range.min.is_finite() && p.kind == Kind::Real {
            let below = p.range.min - 1.0;
            let err = params::set(&mut base.clone(), key, &below.to_string()).unwrap_err();
            assert!(err.to_string().contains(key), "{key}: {err}");
        }
    }
}

#[test]
fn every_key_sets_what_it_reads() {
    use gpcmod::sim::PlantSpec;
    settable(CONTROLLER, "fig6.4-B", |c| params::Tuning {
        controller: c.loops[0].controller.clone(),
        mod_config: c.loops[0].mod_config.unwrap(),
    });
    settable(LOOP, "fig6.4-B", |c| c.loops[0].clone());
    settable(RUN, "fig6.4-B", |c| c.clone());
    settable(FLEXIBLE_LINK, "fig6.4-B", |c| match &c.plant {
        PlantSpec::FlexibleLink { link, h, .. } => params::plant::SampledLink {
            link: link.clone(),
            h: *h,
            ..Default::default()
        },
        _ => unreachable!(),
    });
    settable(HYDRAULIC_ARM, "fig4.4", |c| match &c.plant {
        PlantSpec::HydraulicArm { arm } => params::plant::ArmSettings {
            arm: arm.clone(),
            ..Default::default()
        },
        _ => unreachable!(),
    });
    assert!(keys_of(LOOP).contains(&"mod.preset"));
}

#[test]
fn set_refuses_what_no_parameter_accepts() {
    let mut c = find("fig6.4-B").unwrap().config;
    for (key, value, needle) in [
        ("mod.k_wait", "0", "must be ≥ 1"),
        ("mod.lookahead_ratio", "2", "must be ≤ 1"),
        ("estimator.forgetting", "nan", "must be finite"),
        ("mod.nudt", "1.5", "must be a whole number"),
        ("estimator.delay", "-1", "must be ≥ 0"),
        ("estimator.delay", "three", "expected a whole number"),
        ("gpc.lambda", "small", "expected a number"),
        ("sim.exchange", "sideways", "expected immediate or delayed"),
        (
            "gpc.n2_switch",
            "sometimes",
            "expected none, after-time or tracking-error",
        ),
        ("mod.enabled", "maybe", "expected true or false"),
        ("gpc3.lambda", "1", "loop number must be 1..=1"),
        (
            "plant.supply_pressure",
            "1",
            "not a parameter of this scenario's flexible-link plant",
        ),
        ("nothing.here", "1", "unknown parameter"),
    ] {
        let err = params::set(&mut c, key, value).unwrap_err().to_string();
        assert!(
            err.contains(key) && err.contains(needle),
            "{key}={value}: {err}"
        );
    }
}

#[test]
fn a_mod_key_gives_a_loop_without_mod_a_disabled_preset_and_other_keys_do_not() {
    let mut c = find("fig3.2").unwrap().config;
    params::set(&mut c, "estimator.order", "4").unwrap();
    assert!(c.loops[0].mod_config.is_none());
    params::set(&mut c, "mod.k_wait", "7").unwrap();
    let m = c.loops[0].mod_config.unwrap();
    assert!(!m.enabled && m.k_wait == 7);
    let mut arm = find("fig4.4").unwrap().config;
    params::set(&mut arm, "mod2.dum", "3").unwrap();
    assert!(arm.loops[0].mod_config.is_none());
    let m = arm.loops[1].mod_config.unwrap();
    assert_eq!(
        (m.dum, m.n_max),
        (3, gpcmod::order::ModConfig::hydraulic().n_max)
    );
}

#[test]
fn the_plant_period_sets_the_controllers_period_too() {
    let mut c = find("fig6.4-B").unwrap().config;
    params::set(&mut c, "plant.h", "0.002").unwrap();
    c.validate().unwrap();
    assert_eq!(c.loops[0].controller.h, 0.002);
}
