//! The `gpcmod plant …` contract: JSON shapes, printed numbers, and clear
//! errors with a non-zero exit for bad input.

mod cli_common;

use cli_common::{gpcmod, succeeds};

fn json(args: &[&str]) -> serde_json::Value {
    serde_json::from_slice(&succeeds(args).stdout).expect("valid JSON")
}

fn fails_naming(args: &[&str], needle: &str) {
    let out = gpcmod(args);
    assert!(!out.status.success(), "{args:?} should fail");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(needle),
        "{args:?}: stderr does not name `{needle}`: {err}"
    );
}

#[test]
fn plant_modes_json_has_the_table_b1_fields() {
    let v = json(&["plant", "modes", "--count", "5", "--json"]);
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 5);
    for key in ["bl", "omega", "delta", "d", "i1", "i2", "i3"] {
        assert!(rows.iter().all(|r| r[key].is_number()), "{key}");
    }
    assert!((rows[0]["bl"].as_f64().unwrap() - 1.8751).abs() < 1e-4);
    // The printed table, blanks as null.
    let v = json(&[
        "plant", "modes", "--count", "3", "--source", "thesis", "--json",
    ]);
    assert!(v[2]["i2"].is_null());
    assert_eq!(v[2]["i1"].as_f64().unwrap(), 0.00138);
}

#[test]
fn plant_arx_flexible_link_reproduces_eq_3_20() {
    let v = json(&[
        "plant",
        "arx",
        "flexible-link",
        "--modes",
        "1",
        "--h",
        "0.01",
        "--source",
        "thesis",
        "--json",
    ]);
    assert_eq!(v["order"], 4);
    assert_eq!(v["h"].as_f64().unwrap(), 0.01);
    let a: Vec<f64> = v["a"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(a[0], 1.0);
    // A = 1 + a₁q⁻¹ + …: the printed y-coefficients with the opposite sign.
    for (a, printed) in a[1..].iter().zip([3.1423, -4.1531, 2.8781, -0.8673]) {
        assert!((a + printed).abs() <= 0.5e-4);
    }
    assert_eq!(v["b"].as_array().unwrap().len(), 4);
}

#[test]
fn plant_arx_hydraulic_linear_reproduces_eq_4_21() {
    let v = json(&[
        "plant",
        "arx",
        "hydraulic-linear",
        "--h",
        "0.005",
        "--source",
        "thesis",
        "--json",
    ]);
    assert_eq!(v["order"], 3);
    let a1 = v["a"][1].as_f64().unwrap();
    assert!((a1 + 2.9326).abs() <= 0.5e-4);
    let phys = json(&[
        "plant",
        "arx",
        "hydraulic-linear",
        "--h",
        "0.005",
        "--link",
        "1",
        "--json",
    ]);
    assert_eq!(phys["source"], "physics");
}

#[test]
fn plant_simulate_writes_a_trace() {
    let dir = std::env::temp_dir().join(format!("gpcmod-cli-sim-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    succeeds(&[
        "plant",
        "simulate",
        "flexible-link",
        "--input",
        "square",
        "--duration",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), "t,tau,y_tip,theta,q1,q2");
    assert_eq!(lines.count(), 100);
    succeeds(&[
        "plant",
        "simulate",
        "hydraulic-arm",
        "--input",
        "prbs",
        "--joint",
        "both",
        "--servo-valve",
        "--duration",
        "0.5",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    assert!(text.starts_with("t,xv1,xv2,theta1,theta2,p1_in,p1_out,p2_in,p2_out,omega1,omega2\n"));
    assert_eq!(text.lines().count(), 101);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_is_named_and_fails() {
    fails_naming(&["plant", "arx", "flexible-link", "--h", "-0.01"], "`h`");
    fails_naming(&["plant", "arx", "flexible-link", "--h", "NaN"], "`h`");
    fails_naming(
        &["plant", "arx", "flexible-link", "--modes", "6"],
        "`modes`",
    );
    fails_naming(
        &["plant", "arx", "flexible-link", "--source", "bogus"],
        "--source",
    );
    fails_naming(
        &["plant", "arx", "flexible-link", "--damping", "-1"],
        "`damping`",
    );
    fails_naming(
        &["plant", "arx", "hydraulic-linear", "--link", "3"],
        "--link",
    );
    fails_naming(&["plant", "modes", "--count", "6"], "--count");
    fails_naming(
        &[
            "robustness",
            "--from-plant-order",
            "--conditions",
            "baseline",
            "--scenarios",
            "fig6.2-B",
            "--set",
            "mod.n_max=3",
        ],
        "`from_plant_order`",
    );
    fails_naming(&["robustness", "--scenarios", "fig3.2"], "has no MOD loop");
    fails_naming(&["robustness", "--scenarios", "links"], "`scenarios`");
    fails_naming(&["robustness", "--seeds", "0"], "--seeds");
    fails_naming(&["robustness", "--seeds", "1001"], "--seeds");
    // A negative number reaches the option, not the parser's flag lookup.
    fails_naming(&["robustness", "--seeds", "-1"], "--seeds");
    fails_naming(
        &[
            "robustness",
            "--scenarios",
            "fig6.2-B",
            "--conditions",
            "arm-dead-time-1",
        ],
        "`arm-dead-time-1` applies to none of the chosen scenarios",
    );
}

#[test]
fn an_output_folder_that_is_a_file_is_named_as_such() {
    let dir = std::env::temp_dir().join(format!("gpcmod-out-file-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("afile");
    std::fs::write(&file, "mine").unwrap();
    let f = file.to_str().unwrap();
    for args in [
        &["simulate", "fig3.2", "--duration", "0.1", "--out", f][..],
        &["datasets", "generate", "--out", f],
    ] {
        fails_naming(args, "is not a folder");
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_scenario_named_twice_runs_once() {
    let v = json(&[
        "robustness",
        "--scenarios",
        "fig6.20,arm,fig6.20",
        "--conditions",
        "baseline,baseline",
        "--json",
    ]);
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 1);
    let names: Vec<&str> = rows[0]["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["scenario"].as_str().unwrap())
        .collect();
    assert_eq!(
        names.iter().filter(|n| **n == "fig6.20").count(),
        1,
        "{names:?}"
    );
    assert_eq!(rows[0]["scenarios"], 6, "the arm's six");
}

#[test]
fn a_library_named_without_a_folder_is_the_file_in_the_working_folder() {
    let lib = gpcmod::fmi::master::find_fresh_library().unwrap();
    let dir = std::env::temp_dir().join(format!("gpcmod-bare-lib-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(&lib, dir.join("mylib.so")).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gpcmod"))
        .current_dir(&dir)
        .args(["fmu", "build", "--out", "fmus", "--library", "mylib.so"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.join("fmus/GpcMod.fmu").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_failed_simulation_writes_nothing() {
    let dir = std::env::temp_dir().join(format!("gpcmod-cli-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    fails_naming(
        &[
            "plant",
            "simulate",
            "flexible-link",
            "--modes",
            "9",
            "--out",
            dir.to_str().unwrap(),
        ],
        "`modes`",
    );
    fails_naming(
        &[
            "plant",
            "simulate",
            "flexible-link",
            "--amplitude",
            "inf",
            "--out",
            dir.to_str().unwrap(),
        ],
        "`amplitude`",
    );
    fails_naming(
        &[
            "plant",
            "simulate",
            "hydraulic-arm",
            "--supply-pressure",
            "-5",
            "--out",
            dir.to_str().unwrap(),
        ],
        "supply_pressure",
    );
    fails_naming(
        &[
            "plant",
            "simulate",
            "flexible-link",
            "--duration",
            "0",
            "--out",
            dir.to_str().unwrap(),
        ],
        "--duration",
    );
    assert!(!dir.join("trace.csv").exists());
    if dir.exists() {
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            0,
            "no stray temporary files"
        );
    }
}

#[test]
fn an_output_file_whose_name_is_a_folder_is_refused_before_anything_is_renamed() {
    let dir = std::env::temp_dir().join(format!("gpcmod-cli-onto-folder-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    // summary.json is staged after trace.csv: a commit that renamed as it
    // went would leave a new trace beside no summary.
    std::fs::create_dir_all(dir.join("summary.json")).unwrap();
    fails_naming(
        &["simulate", "fig6.12-A", "--out", dir.to_str().unwrap()],
        "summary.json",
    );
    let mut left: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["summary.json"], "only the folder that was there");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn scenarios_lists_the_figures() {
    let out = succeeds(&["scenarios"]);
    let text = String::from_utf8_lossy(&out.stdout);
    for name in ["fig3.2", "fig3.7", "fig4.4", "fig5.22"] {
        assert!(
            text.lines().any(|l| l.starts_with(name)),
            "{name} missing:\n{text}"
        );
    }
}

#[test]
fn simulate_writes_trace_summary_and_plot() {
    let dir = std::env::temp_dir().join(format!("gpcmod-cli-closed-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    succeeds(&[
        "simulate",
        "fig4.4",
        "--duration",
        "1",
        "--set",
        "gpc2.lambda=0.1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let trace = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    assert!(trace.starts_with(
        "t,w_1,y_1,u_1,du_1,yhat_1,error_1,J_1,dJ_1,gpc_cost_1,gpc_cost_total_1,order_1,N2_1,phase_1,y_plant_1,w_2,"
    ));
    assert_eq!(trace.lines().count(), 201);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    for key in [
        "diverged",
        "rms_error_last_2s",
        "max_abs_error",
        "final_order",
        "steps",
        "loops",
        "stop_reason",
    ] {
        assert!(summary.get(key).is_some(), "summary lacks {key}");
    }
    assert_eq!(summary["steps"], 200);
    assert_eq!(summary["loops"].as_array().unwrap().len(), 2);
    assert_eq!(
        summary["config"]["loops"][1]["controller"]["gpc"]["lambda"],
        0.1
    );
    let svg = std::fs::read_to_string(dir.join("plot.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("model order"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn simulate_rejects_bad_input_and_writes_nothing() {
    let dir = std::env::temp_dir().join(format!("gpcmod-cli-closed-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().unwrap();
    fails_naming(&["simulate", "fig9.9", "--out", d], "fig3.2");
    for (set, needle) in [
        ("gpc.lamda=1", "gpc.lamda"),
        ("gpc.lambda", "key=value"),
        ("gpc.nu=50", "gpc.nu"),
        ("estimator.order=0", "estimator.order"),
        ("gpc.lambda=-1", "gpc.lambda"),
    ] {
        fails_naming(&["simulate", "fig3.2", "--set", set, "--out", d], needle);
    }
    fails_naming(
        &["simulate", "fig3.2", "--duration", "-1", "--out", d],
        "duration",
    );
    assert!(
        !dir.join("trace.csv").exists()
            && !dir.join("summary.json").exists()
            && !dir.join("plot.svg").exists()
    );
}

#[test]
fn compare_runs_every_method_and_reports_the_table() {
    let v = json(&[
        "compare",
        "fig6.4-B",
        "--methods",
        "mod,pls,bic",
        "--set",
        "sim.duration=3",
        "--json",
    ]);
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 3);
    for (row, m) in rows.iter().zip(["mod", "pls", "bic"]) {
        assert_eq!(row["method"], m);
        for key in [
            "final_order",
            "settle_time",
            "overshoot",
            "rms_error_last_2s",
            "diverged",
            "order_changes",
            "selector_us_per_step",
        ] {
            assert!(row.get(key).is_some(), "{m}: {key}");
        }
    }
    // The criterion selectors measure their own cost; MOD's is not timed.
    assert!(rows[0]["selector_us_per_step"].is_null());
    assert!(rows[1]["selector_us_per_step"].as_f64().unwrap() > 0.0);
    fails_naming(&["compare", "fig6.4-B", "--methods", "mod,magic"], "magic");
    // AUD is a selector too; with PLS (which it cannot compute) there is no method.
    let aud = json(&[
        "compare",
        "fig6.4-B",
        "--methods",
        "aud",
        "--set",
        "sim.duration=3",
        "--json",
    ]);
    assert_eq!(aud[0]["method"], "aud");
    assert!(aud[0]["selector_us_per_step"].as_f64().unwrap() > 0.0);
    fails_naming(&["compare", "fig6.4-B", "--methods", "aud-pls"], "aud-pls");
}

#[test]
fn fmu_build_writes_three_complete_fmus() {
    let lib = gpcmod::fmi::master::find_fresh_library().unwrap();
    let dir = std::env::temp_dir().join(format!("gpcmod-fmu-build-{}", std::process::id()));
    succeeds(&[
        "fmu",
        "build",
        "--out",
        dir.to_str().unwrap(),
        "--library",
        lib.to_str().unwrap(),
    ]);
    for id in ["GpcMod", "FlexibleLink", "HydraulicArm"] {
        let f = std::fs::File::open(dir.join(format!("{id}.fmu"))).unwrap();
        let mut z = zip::ZipArchive::new(f).unwrap();
        let mut names: Vec<String> = z.file_names().map(String::from).collect();
        names.sort();
        assert_eq!(
            names,
            [
                "binaries/linux64/".to_string() + id + ".so",
                "documentation/index.html".into(),
                "modelDescription.xml".into()
            ]
        );
        let mut xml = String::new();
        std::io::Read::read_to_string(&mut z.by_name("modelDescription.xml").unwrap(), &mut xml)
            .unwrap();
        let spec = (gpcmod::fmi::models::by_identifier(id).unwrap().spec)();
        assert!(xml.contains(&spec.guid) && xml.contains(&format!("modelIdentifier=\"{id}\"")));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fmu_build_without_a_library_fails_and_writes_nothing() {
    let dir = std::env::temp_dir().join(format!("gpcmod-fmu-nolib-{}", std::process::id()));
    fails_naming(
        &[
            "fmu",
            "build",
            "--out",
            dir.to_str().unwrap(),
            "--library",
            "/nonexistent/libgpcmod.so",
        ],
        "/nonexistent/libgpcmod.so",
    );
    assert!(!dir.join("GpcMod.fmu").exists());
}

#[test]
fn fmu_setup_names_instances_and_refuses_what_the_fmus_cannot_do() {
    let v = json(&["fmu", "setup", "fig6.18-A"]);
    let names: Vec<&str> = v["instances"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["controller1", "controller2", "plant"]);
    assert_eq!(v["connections"].as_array().unwrap().len(), 4);
    // The run's measurement noise goes to the plant FMU's sensor.
    let v = json(&["fmu", "setup", "fig6.4-B", "--set", "noise.std=0.01"]);
    let plant = &v["instances"].as_array().unwrap().last().unwrap()["parameters"];
    assert!(
        plant
            .as_array()
            .unwrap()
            .iter()
            .any(|p| p[0] == "noiseStd" && p[1] == 0.01),
        "{plant}"
    );
    fails_naming(
        &[
            "fmu",
            "setup",
            "fig6.4-B",
            "--set",
            "noise.std=0.01",
            "--set",
            "noise.seed=2147483648",
        ],
        "noise.seed",
    );
    fails_naming(
        &["fmu", "setup", "fig6.4-B", "--set", "gpc.preview=true"],
        "preview",
    );
}

#[test]
fn every_json_output_is_one_json_document_on_stdout() {
    for args in [
        &["compare", "fig6.12-A", "--methods", "mod,bic", "--json"][..],
        &["plant", "modes", "--count", "3", "--json"],
        &[
            "plant",
            "arx",
            "flexible-link",
            "--modes",
            "2",
            "--h",
            "0.01",
            "--json",
        ],
        &["plant", "arx", "hydraulic-linear", "--h", "0.005", "--json"],
        &[
            "robustness",
            "--conditions",
            "baseline",
            "--scenarios",
            "fig6.12-A",
            "--json",
        ],
        &["fmu", "setup", "fig6.12-A"],
    ] {
        let out = succeeds(args);
        serde_json::from_slice::<serde_json::Value>(&out.stdout)
            .unwrap_or_else(|e| panic!("{args:?}: stdout is not one JSON document: {e}"));
    }
}

#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    // `gpcmod params | head -0`: the reader is gone before the first write.
    let (reader, writer) = std::io::pipe().expect("pipe");
    drop(reader);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gpcmod"))
        .arg("params")
        .stdout(writer)
        .output()
        .expect("run gpcmod");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}: {err}", out.status);
    assert!(!err.contains("panicked"), "{err}");
}

/// `robustness --fmu-defaults` judges every loop on GpcMod.fmu's defaults,
/// and a `--set` applies on top of them, not beneath.
#[test]
fn the_matrix_on_the_fmus_defaults_takes_overrides_on_top() {
    let run = |extra: &[&str]| {
        let mut args = vec![
            "robustness",
            "--fmu-defaults",
            "--conditions",
            "baseline",
            "--scenarios",
            "fig6.14-B",
            "--json",
        ];
        args.extend_from_slice(extra);
        json(&args)
    };
    let defaults = run(&[]);
    assert_eq!(defaults[0]["condition"]["fmu_defaults"], true);
    assert_eq!(
        defaults[0]["runs"][0]["final_orders"]
            .as_array()
            .unwrap()
            .len(),
        2
    );
    let weighted = run(&["--set", "gpc.lambda=1000"]);
    assert_ne!(
        defaults[0]["runs"][0]["rms_last_2s"],
        weighted[0]["runs"][0]["rms_last_2s"]
    );
}

/// `compare` judges the plant's true output, as the matrix does: under
/// measurement noise its settle time is the last sample at which the
/// noise-free y is outside 5 % of the setpoint peak, not the noisy one.
#[test]
fn compare_settles_on_the_true_output_under_noise() {
    let v = json(&[
        "compare",
        "fig6.4-B",
        "--methods",
        "mod",
        "--set",
        "noise.std=0.02",
        "--json",
    ]);
    let settle = v[0]["settle_time"].as_f64().unwrap();
    let mut s = gpcmod::sim::scenario::find("fig6.4-B").unwrap().config;
    gpcmod::params::set(&mut s, "noise.std", "0.02").unwrap();
    let o = gpcmod::sim::simulate(&s).unwrap();
    let h = s.plant.h();
    let peak = s.loops[0].setpoint.peak();
    let last_out = |out: &dyn Fn(&gpcmod::sim::record::LoopRecord) -> f64| {
        let k = o
            .records
            .iter()
            .rposition(|r| (r[0].w - out(&r[0])).abs() > 0.05 * peak)
            .unwrap();
        (k + 1) as f64 * h
    };
    approx::assert_relative_eq!(settle, last_out(&|r| r.y_plant), max_relative = 1e-12);
    assert!(
        last_out(&|r| r.y) > settle + 0.1,
        "the noisy y settles later"
    );
}

#[test]
fn runs_are_bounded_and_refusals_come_before_any_output() {
    let dir = std::env::temp_dir().join(format!("gpcmod-bounds-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    // A run holds one sample at least and 10⁷ at most.
    fails_naming(
        &["simulate", "fig3.2", "--duration", "0.004", "--out", d],
        "one sample period",
    );
    fails_naming(
        &[
            "simulate",
            "fig6.4-B",
            "--set",
            "sim.duration=1e9",
            "--out",
            d,
        ],
        "sim.duration",
    );
    fails_naming(
        &[
            "plant",
            "simulate",
            "flexible-link",
            "--h",
            "1e-9",
            "--out",
            d,
        ],
        "--h",
    );
    fails_naming(
        &[
            "plant",
            "simulate",
            "flexible-link",
            "--duration",
            "1e9",
            "--out",
            d,
        ],
        "--duration",
    );
    // A whole number past 2⁵³ is refused as written, not rounded.
    fails_naming(
        &[
            "simulate",
            "fig6.4-B",
            "--set",
            "noise.seed=9007199254740993",
            "--out",
            d,
        ],
        "9007199254740993",
    );
    // Only the crate's own library is packaged or run.
    fails_naming(
        &["fmu", "build", "--out", d, "--library", "/etc/passwd"],
        "not the FMUs' library",
    );
    fails_naming(
        &["demo", "--out", d, "--library", "/etc/passwd"],
        "not the FMUs' library",
    );
    // A robustness --out that cannot be a folder is refused before the run.
    let file = std::env::temp_dir().join(format!("gpcmod-bounds-file-{}", std::process::id()));
    std::fs::write(&file, "").unwrap();
    let under = file.join("sub");
    fails_naming(
        &["robustness", "--out", under.to_str().unwrap()],
        "is not a folder",
    );
    assert!(!dir.exists(), "{d} was written");
}

#[test]
fn fmu_run_follows_a_native_run_that_stops() {
    // fig4.13's GPC fails in its fourth sample, natively and in the FMU;
    // fig5.7 behind Jacobi diverges, and the plant FMU would refuse the
    // torque that comes after.
    for args in [
        vec!["fmu", "run", "fig4.13"],
        vec!["fmu", "run", "fig5.7", "--algorithm", "jacobi"],
    ] {
        let out = succeeds(&args);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("the native run stops there"), "{text}");
        assert!(text.contains("0.000e0"), "{text}");
    }
    let dir = std::env::temp_dir().join(format!("gpcmod-fig3.7-{}", std::process::id()));
    succeeds(&["simulate", "fig3.7", "--out", dir.to_str().unwrap()]);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let reason = s["stop_reason"].as_str().unwrap();
    assert!(
        reason.contains("|y| = 1.1") && !reason.contains("= -"),
        "{reason}"
    );
}

/// The temporary file a running `simulate` streams its trace into, in
/// `out`, once it exists (at most a minute; the run must still go on).
#[cfg(unix)]
fn started_trace(child: &mut std::process::Child, out: &std::path::Path) -> std::path::PathBuf {
    use std::time::{Duration, Instant};
    let started = Instant::now();
    loop {
        let found = std::fs::read_dir(out).ok().and_then(|entries| {
            entries
                .filter_map(|e| e.ok())
                .find(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        });
        if let Some(entry) = found {
            return entry.path();
        }
        assert!(
            child.try_wait().expect("poll gpcmod").is_none(),
            "the run ended before its trace was started"
        );
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no trace started"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Sends the signal `name` (INT, TERM) to `child` with kill(1).
#[cfg(unix)]
fn send_signal(child: &std::process::Child, name: &str) {
    let sent = std::process::Command::new("kill")
        .args([format!("-{name}"), child.id().to_string()])
        .status()
        .expect("run kill");
    assert!(sent.success(), "kill -{name}");
}

/// A run started with SIGINT ignored (a shell's background job, `gpcmod …
/// &` in a script) keeps it ignored: the terminal's Ctrl-C does not stop
/// it, while SIGTERM still ends it cleanly.
#[cfg(unix)]
#[test]
fn an_inherited_ignored_interrupt_stays_ignored() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::{Command, Stdio};
    use std::time::Duration;
    let root = std::env::temp_dir().join(format!("gpcmod-cli-ignored-int-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let out = root.join("run");
    // `trap '' INT` ignores SIGINT, and an ignored signal stays ignored
    // across exec.
    let mut child = Command::new("sh")
        .arg("-c")
        .arg("trap '' INT; exec \"$0\" simulate fig6.4-B --duration 100000 --out \"$1\"")
        .arg(env!("CARGO_BIN_EXE_gpcmod"))
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run gpcmod");
    started_trace(&mut child, &out);
    send_signal(&child, "INT");
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        child.try_wait().expect("poll gpcmod").is_none(),
        "an ignored SIGINT stopped the run"
    );
    send_signal(&child, "TERM");
    let status = child.wait_with_output().expect("wait for gpcmod");
    assert_eq!(status.status.signal(), Some(15), "{}", status.status);
    assert!(!root.exists(), "the folders the run made stay");
}

/// An interrupt mid-run (Ctrl-C, or a master's SIGTERM) removes the partial
/// trace and the folders the run made, and the program ends by the signal
/// (a shell's status 128 + its number).
#[cfg(unix)]
#[test]
fn an_interrupt_leaves_no_partial_output() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::{Command, Stdio};
    for (signal, name) in [(2, "INT"), (15, "TERM")] {
        let root = std::env::temp_dir().join(format!(
            "gpcmod-cli-interrupt-{name}-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&root);
        let out = root.join("a").join("b");
        let mut child = Command::new(env!("CARGO_BIN_EXE_gpcmod"))
            .args(["simulate", "fig6.4-B", "--duration", "100000", "--out"])
            .arg(&out)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("run gpcmod");
        let partial = started_trace(&mut child, &out);
        send_signal(&child, name);
        let status = child.wait_with_output().expect("wait for gpcmod");
        assert_eq!(
            status.status.signal(),
            Some(signal),
            "SIG{name}: {}",
            status.status
        );
        assert!(
            String::from_utf8_lossy(&status.stderr).contains("partial output removed"),
            "SIG{name}: {}",
            String::from_utf8_lossy(&status.stderr)
        );
        assert!(
            !partial.exists(),
            "SIG{name}: {} left behind",
            partial.display()
        );
        assert!(!root.exists(), "SIG{name}: the folders the run made stay");
    }
}

/// `simulate` without `--out` writes its run to out/NAME below the working
/// folder, and says so; `plant simulate` to out/plant/PLANT.
#[test]
fn simulate_writes_to_out_name_by_default() {
    let here = std::env::temp_dir().join(format!("gpcmod-cli-default-out-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&here);
    std::fs::create_dir_all(&here).unwrap();
    // gpcmod with `args` in `here`, which must succeed; its stdout.
    let run_here = |args: &[&str]| -> String {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_gpcmod"))
            .args(args)
            .current_dir(&here)
            .output()
            .expect("run gpcmod");
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let said = run_here(&["simulate", "fig3.2", "--duration", "0.5"]);
    let run = here.join("out").join("fig3.2");
    for file in ["trace.csv", "summary.json", "plot.svg"] {
        assert!(run.join(file).is_file(), "{file} not in {}", run.display());
    }
    assert!(said.contains("-> out/fig3.2"), "{said}");
    run_here(&["plant", "simulate", "flexible-link", "--duration", "0.1"]);
    assert!(here.join("out/plant/flexible-link/trace.csv").is_file());
    std::fs::remove_dir_all(&here).unwrap();
}
