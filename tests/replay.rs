//! `gpcmod replay`: the open-loop order study on logs, and every bad-log case
//! failing with file, line and column named and nothing written.

use std::path::{Path, PathBuf};
mod cli_common;

use cli_common::{gpcmod, succeeds};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gpcmod-replay-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 3rd-order ARX under a PRBS-like input with small noise, as CSV text.
fn arx_log(rows: usize, sep: &str, eol: &str) -> String {
    let (a, b) = ([-1.5, 0.7, -0.1], [1.0, 0.5, 0.2]);
    let (mut ys, mut us) = ([0.0f64; 3], [0.0f64; 3]);
    let mut state: u64 = 12345;
    let mut s = format!("t{sep}u{sep}y{eol}");
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        state
    };
    for k in 0..rows {
        // Input and noise from separate draws: one draw for both would make
        // u(t) carry y(t)'s noise, which a structure with nk = 0 finds.
        let u = if (next() >> 60) & 1 == 1 { 1.0 } else { -1.0 };
        let noise = ((next() >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.02;
        let y: f64 = (0..3).map(|i| -a[i] * ys[i] + b[i] * us[i]).sum::<f64>() + noise;
        s += &format!("{}{sep}{u}{sep}{y}{eol}", k as f64 * 0.01);
        ys = [y, ys[0], ys[1]];
        us = [u, us[0], us[1]];
    }
    s
}

/// `log` (a header and comma-separated rows) with the header `header` and
/// data row k (from 0) written as `row(k, its fields)`.
fn rewrite_rows(log: &str, header: &str, row: impl Fn(usize, &[&str]) -> String) -> String {
    let mut out = format!("{header}\n");
    for (k, line) in log.lines().skip(1).enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        out += &row(k, &fields);
        out.push('\n');
    }
    out
}

/// (na, nb, nk) of the structure study's parsimonious pick in `study`.
fn parsimonious(study: &serde_json::Value) -> (u64, u64, u64) {
    let s = &study["structure"];
    let pick = &s["structures"][s["picks"]["parsimonious"].as_u64().unwrap() as usize];
    let n = |k: &str| pick[k].as_u64().unwrap();
    (n("na"), n("nb"), n("nk"))
}

fn json(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("study.json")).unwrap()).unwrap()
}

/// `gpcmod replay LOG ARGS… --out OUT --quiet`, its output.
fn replay(log: &Path, out: &Path, args: &[&str]) -> std::process::Output {
    let mut all = vec!["replay", log.to_str().unwrap()];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", out.to_str().unwrap(), "--quiet"]);
    gpcmod(&all)
}

/// [`replay`] that must succeed; its study.json.
fn replay_ok(log: &Path, out: &Path, args: &[&str]) -> serde_json::Value {
    let r = replay(log, out, args);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    json(out)
}

/// A pick at the grid's largest na, nb or nk may be the grid's, not the
/// data's: the verdict and study.json say so, and say nothing when the
/// grid contains the order.
#[test]
fn a_pick_on_the_grids_edge_is_flagged_and_one_inside_is_not() {
    let d = tmp("edge");
    let log = d.join("log.csv");
    std::fs::write(&log, arx_log(2500, ",", "\n")).unwrap();
    let study = |orders: &str, name: &str| {
        let out = d.join(name);
        succeeds(&[
            "replay",
            log.to_str().unwrap(),
            "--orders",
            orders,
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        json(&out)
    };
    let cut = study("1..2", "cut");
    assert_eq!(parsimonious(&cut), (2, 2, 1));
    assert_eq!(
        cut["structure"]["pick_on_edge"],
        serde_json::json!(["na", "nb"])
    );
    let verdict = cut["verdict"].as_str().unwrap();
    assert!(
        verdict.contains(
            "on the grid's edge (na = 2 and nb = 2 are the largest tried): a wider --orders"
        ),
        "{verdict}"
    );
    assert!(verdict.contains("2, the largest order tried"), "{verdict}");
    let wide = study("1..6", "wide");
    assert_eq!(parsimonious(&wide), (3, 3, 1));
    assert_eq!(wide["structure"]["pick_on_edge"], serde_json::json!([]));
    let verdict = wide["verdict"].as_str().unwrap();
    assert!(
        !verdict.contains("grid's edge") && !verdict.contains("largest order tried"),
        "{verdict}"
    );
}

#[test]
fn study_of_a_known_order_log_writes_all_outputs_and_bic_finds_the_order() {
    let d = tmp("good");
    let log = d.join("log.csv");
    std::fs::write(&log, arx_log(2500, ",", "\n")).unwrap();
    let out = d.join("out");
    succeeds(&[
        "replay",
        log.to_str().unwrap(),
        "--orders",
        "1..8",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    for f in [
        "study.csv",
        "study.json",
        "structures.csv",
        "cost_vs_order.svg",
        "cost_vs_time.svg",
        "residuals.svg",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let j = json(&out);
    assert_eq!(j["picks"]["bic"], 3);
    // B̂(1) of the third-order fit: the log's b₁ + b₂ + b₃ = 1.7.
    let gain = j["orders"][2]["gain"].as_f64().unwrap();
    assert!((gain - 1.7).abs() < 0.02, "B̂(1) = {gain}");
    // With the mean removed the structure study fits a constant for what
    // the sample means leave (edge terms ~ lag·|y|/N ≈ 0.01 here, against
    // noise of 0.006 and a DC gain of 17) and still finds (3, 3, 1).
    let mean = d.join("mean");
    succeeds(&[
        "replay",
        log.to_str().unwrap(),
        "--orders",
        "1..8",
        "--detrend",
        "mean",
        "--out",
        mean.to_str().unwrap(),
        "--quiet",
    ]);
    let jm = json(&mean);
    assert_eq!(parsimonious(&jm), (3, 3, 1));
    assert_eq!(jm["detrend"]["method"], "mean");
    assert!(jm["verdict"]
        .as_str()
        .unwrap()
        .contains("na = 3, nb = 3, delay nk = 1"));
    assert_eq!(j["samples"], 2500);
    assert_eq!(j["data"], "open-loop");
    assert!((j["ts"].as_f64().unwrap() - 0.01).abs() < 1e-12);
    assert_eq!(
        std::fs::read_to_string(out.join("study.csv"))
            .unwrap()
            .lines()
            .count(),
        9
    );
    // AUD gives the same BIC pick.
    let out2 = d.join("aud");
    succeeds(&[
        "replay",
        log.to_str().unwrap(),
        "--orders",
        "1..8",
        "--method",
        "aud",
        "--out",
        out2.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(json(&out2)["picks"]["bic"], 3);
}

/// Without `--out` a log's study goes to out/replay/NAME below the working
/// folder (NAME the log's file name without extension), several logs' to
/// out/replay, and stderr says where.
#[test]
fn without_out_the_study_goes_to_out_replay_name() {
    let d = tmp("default-out");
    for name in ["press.csv", "boom.csv"] {
        std::fs::write(d.join(name), arx_log(600, ",", "\n")).unwrap();
    }
    let run = |logs: &[&str]| {
        let r = std::process::Command::new(env!("CARGO_BIN_EXE_gpcmod"))
            .arg("replay")
            .args(logs)
            .args(["--orders", "1..3"])
            .current_dir(&d)
            .output()
            .expect("run gpcmod");
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        String::from_utf8_lossy(&r.stderr).into_owned()
    };
    let said = run(&["press.csv"]);
    assert!(d.join("out/replay/press/study.json").is_file());
    assert!(said.contains("study in out/replay/press"), "{said}");
    let said = run(&["press.csv", "boom.csv"]);
    for f in ["summary.md", "press/study.json", "boom/study.json"] {
        assert!(d.join("out/replay").join(f).is_file(), "{f}");
    }
    assert!(said.contains("summary in out/replay"), "{said}");
}

/// A folder whose logs lie in sub-folders is refused with a hint, and read
/// whole with `--recursive`; the run's own output folder, inside that tree,
/// is not read as logs on the next run.
#[test]
fn recursive_reads_the_logs_of_sub_folders_but_not_the_output() {
    let d = tmp("recursive");
    for sub in ["bench/motor", "field"] {
        std::fs::create_dir_all(d.join(sub)).unwrap();
        std::fs::write(d.join(sub).join("log.csv"), arx_log(600, ",", "\n")).unwrap();
    }
    std::fs::create_dir_all(d.join(".cache")).unwrap();
    std::fs::write(d.join(".cache/old.csv"), "not,a\nlog,here\n").unwrap();
    let out = d.join("out");
    let run = || {
        gpcmod(&[
            "replay",
            d.to_str().unwrap(),
            "--orders",
            "1..3",
            "--recursive",
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
    };
    let plain = gpcmod(&[
        "replay",
        d.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!plain.status.success());
    let said = String::from_utf8_lossy(&plain.stderr);
    assert!(
        said.contains(
            "a folder without *.csv logs (2 in its sub-folders: name them, or add --recursive)"
        ),
        "{said}"
    );
    for _ in 0..2 {
        let r = run();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(
            summary["logs"].as_array().map(Vec::len),
            Some(2),
            "{summary}"
        );
        assert_eq!(
            summary["failed"].as_array().map(Vec::len),
            Some(0),
            "{summary}"
        );
    }
    for f in ["log/study.json", "log-2/study.json"] {
        assert!(out.join(f).is_file(), "{f}");
    }
}

#[test]
fn crlf_bom_quotes_and_semicolons_are_read() {
    let d = tmp("dialect");
    let log = d.join("log.csv");
    let text = arx_log(2100, ";", "\r\n").replacen("t;u;y", "\u{feff}\"t\";\"u\";\"y\"", 1);
    std::fs::write(&log, text).unwrap();
    let out = d.join("out");
    succeeds(&[
        "replay",
        log.to_str().unwrap(),
        "--delimiter",
        ";",
        "--orders",
        "1..6",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(json(&out)["picks"]["bic"], 3);
}

#[test]
fn several_channels_give_one_study_each() {
    let d = tmp("channels");
    let text = rewrite_rows(&arx_log(2100, ",", "\n"), "t,u1,y1,u2,y2", |_, f| {
        format!("{},{},{},{},{}", f[0], f[1], f[2], f[1], f[2])
    });
    let log = d.join("log.csv");
    std::fs::write(&log, text).unwrap();
    let out = d.join("out");
    succeeds(&[
        "replay",
        log.to_str().unwrap(),
        "--u",
        "u1,u2",
        "--y",
        "y1,y2",
        "--orders",
        "1..5",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(out.join("u1__y1/study.json").exists() && out.join("u2__y2/study.json").exists());
}

fn fails(name: &str, log_text: &str, extra: &[&str], needles: &[&str]) {
    let d = tmp(name);
    let log = d.join("bad.csv");
    std::fs::write(&log, log_text).unwrap();
    let out = d.join("out");
    let mut args = vec![
        "replay",
        log.to_str().unwrap(),
        "--orders",
        "1..4",
        "--at",
        "100",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let r = gpcmod(&args);
    assert!(!r.status.success(), "{name}: should fail");
    let err = String::from_utf8_lossy(&r.stderr);
    for n in needles {
        assert!(err.contains(n), "{name}: `{n}` not in: {err}");
    }
    assert!(
        !out.exists() || std::fs::read_dir(&out).unwrap().count() == 0,
        "{name}: wrote output"
    );
}

#[test]
fn every_bad_log_fails_naming_where() {
    let good = arx_log(300, ",", "\n");
    let lines: Vec<String> = good.lines().map(String::from).collect();
    let with = |i: usize, l: &str, lines: &[String]| {
        let mut v = lines.to_vec();
        v[i] = l.to_string();
        v.join("\n") + "\n"
    };
    fails(
        "missing",
        &good.replacen("t,u,y", "t,v,y", 1),
        &[],
        &["bad.csv:1", "no column `u`"],
    );
    fails(
        "duplicate",
        &good.replacen("t,u,y", "t,u,u", 1),
        &[],
        &["bad.csv:1", "duplicate column `u`"],
    );
    fails(
        "nonnumeric",
        &with(10, "0.09,abc,0.5", &lines),
        &[],
        &["bad.csv:11:2", "`abc` is not a number"],
    );
    fails(
        "empty",
        &with(10, "0.09,,0.5", &lines),
        &[],
        &["bad.csv:11:2", "empty"],
    );
    fails(
        "nan",
        &with(10, "0.09,1,NaN", &lines),
        &[],
        &["bad.csv:11:3", "not finite"],
    );
    fails(
        "ragged",
        &with(10, "0.09,1", &lines),
        &[],
        &["bad.csv:11", "ragged"],
    );
    fails(
        "backwards",
        &with(10, "0.05,1,0.5", &lines),
        &[],
        &["bad.csv:11", "does not increase"],
    );
    fails(
        "gap",
        &with(10, "0.5,1,0.5", &lines),
        &[],
        &["bad.csv:11", "gap"],
    );
    fails(
        "short",
        &lines[..50].join("\n"),
        &[],
        &["--at 100", "49 samples"],
    );
    let constant: String = std::iter::once("t,u,y".to_string())
        .chain((0..300).map(|k| format!("{},1,{}", k as f64 * 0.01, k)))
        .collect::<Vec<_>>()
        .join("\n");
    fails("flat", &constant, &[], &["no excitation"]);
    fails("orders", &good, &["--orders", "5..2"], &["--orders"]);
    fails(
        "header only",
        "t,u,y\n",
        &[],
        &["bad.csv", "no data rows after the header"],
    );
    // A European spreadsheet's export: `;` between fields, `,` in numbers.
    let european = good
        .lines()
        .map(|l| l.replace(',', ";").replace('.', ","))
        .collect::<Vec<_>>()
        .join("\n");
    fails(
        "other delimiter",
        &european,
        &[],
        &["bad.csv:1", "no column `t`", "pass --delimiter ';'"],
    );
    fails(
        "decimal comma",
        &european,
        &["--delimiter", ";"],
        &["bad.csv:2:", "is not a number (a decimal comma"],
    );
    fails(
        "tabs",
        &good.replace(',', "\t"),
        &[],
        &["bad.csv:1", "delimited by tabs"],
    );
}

#[test]
fn the_public_logs_run_when_present() {
    let shared = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/datasets");
    let motor = shared.join("hydraulic_motor/motor_rotation.csv");
    if !motor.exists() {
        eprintln!("skipped: {} not present", motor.display());
        return;
    }
    let d = tmp("public");
    succeeds(&[
        "replay",
        motor.to_str().unwrap(),
        "--orders",
        "1..12",
        "--out",
        d.join("motor").to_str().unwrap(),
        "--quiet",
    ]);
    let j = json(&d.join("motor"));
    assert_eq!(j["samples"], 15246);
    assert!((j["ts"].as_f64().unwrap() - 0.02).abs() < 1e-9);
    let arm = shared.join("robot_arm_daisy/robot_arm.csv");
    succeeds(&[
        "replay",
        arm.to_str().unwrap(),
        "--ts",
        "1",
        "--at",
        "1000",
        "--orders",
        "1..12",
        "--out",
        d.join("arm").to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(json(&d.join("arm"))["samples"], 1024);
    // In closed loop against its ARX twin every order of the arm diverges:
    // no pick, no separation, and the verdict says so.
    let cl = replay_ok(
        &arm,
        &d.join("arm-cl"),
        &[
            "--ts",
            "1",
            "--at",
            "1000",
            "--orders",
            "1..4",
            "--closed-loop",
            "arx-twin",
        ],
    );
    let c = &cl["closed_loop"];
    assert!(c["pick"].is_null() && c["separation"].is_null(), "{c}");
    assert!(cl["verdict"]
        .as_str()
        .unwrap()
        .contains("every order diverged"));
}

#[test]
fn committed_datasets_regenerate_bit_for_bit() {
    let d = tmp("datasets");
    succeeds(&["datasets", "generate", "--out", d.to_str().unwrap()]);
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets");
    for f in [
        "S1f.csv",
        "S2f.csv",
        "S3f.csv",
        "S4f.csv",
        "R1f.csv",
        "R2f.csv",
        "closed_loop_boom.csv",
    ] {
        let a = std::fs::read(d.join(f)).unwrap();
        let b = std::fs::read(repo.join(f)).unwrap_or_else(|_| panic!("datasets/{f} missing"));
        assert!(a == b, "datasets/{f} differs from a fresh generation");
        assert_eq!(String::from_utf8(a).unwrap().lines().count(), 2001);
    }
}

#[test]
fn closed_loop_logs_are_studied_as_such() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/closed_loop_boom.csv");
    let d = tmp("closed");
    succeeds(&[
        "replay",
        repo.to_str().unwrap(),
        "--w",
        "w",
        "--orders",
        "1..6",
        "--out",
        d.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(json(&d)["data"], "closed-loop");
}

/// A first-order plant y(t+1) = 0.9 y(t) + 0.5 u(t) + e under the feedback
/// u(t) = 2 (w(t) − y(t)) + a small dither, as CSV with t, u, y, w.
fn feedback_log(rows: usize) -> String {
    let mut state: u64 = 777;
    let mut uniform = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut s = String::from("t,u,y,w\n");
    let mut y = 0.0;
    for k in 0..rows {
        let w = if (k / 100) % 2 == 0 { 1.0 } else { -1.0 };
        let u = 2.0 * (w - y) + 0.005 * uniform();
        s += &format!("{},{u},{y},{w}\n", k as f64 * 0.01);
        y = 0.9 * y + 0.5 * u + 0.05 * uniform();
    }
    s
}

/// On closed-loop data u(t) is computed from y(t), so a structure with a
/// direct term (nk = 0) can fit the controller instead of the plant:
/// without `--w` the feedback log's best one-step structure and its delay
/// estimate have nk = 0; with `--w` nk = 0 is left out of the picks and
/// the delay estimate, which find the plant's nk = 1.
#[test]
fn closed_loop_data_leave_direct_feedthrough_out_of_the_picks() {
    let d = tmp("feedthrough");
    let log = d.join("loop.csv");
    std::fs::write(&log, feedback_log(3000)).unwrap();
    let study = |extra: &[&str], name: &str| {
        let out = d.join(name);
        let mut args = vec!["--orders", "1..3", "--delays", "0..2"];
        args.extend_from_slice(extra);
        replay_ok(&log, &out, &args)
    };
    let best_one_step = |v: &serde_json::Value| {
        let s = &v["structure"];
        s["structures"][s["picks"]["validation_one_step"].as_u64().unwrap() as usize]["nk"]
            .as_u64()
            .unwrap()
    };
    let open = study(&[], "open");
    assert_eq!(best_one_step(&open), 0, "{}", open["verdict"]);
    assert_eq!(open["structure"]["delay_estimate"], 0);
    assert_eq!(open["structure"]["feedthrough_left_out"], false);
    let closed = study(&["--w", "w"], "closed");
    assert_eq!(best_one_step(&closed), 1, "{}", closed["verdict"]);
    assert_eq!(parsimonious(&closed), (1, 1, 1), "{}", closed["verdict"]);
    assert_eq!(closed["structure"]["delay_estimate"], 1);
    assert_eq!(closed["structure"]["feedthrough_left_out"], true);
    assert!(closed["verdict"]
        .as_str()
        .unwrap()
        .contains("nk = 0 left out"));
    // nk = 0 estimated and reported all the same.
    let structures = closed["structure"]["structures"].as_array().unwrap();
    assert!(structures.iter().any(|s| s["nk"] == 0));
    // A closed-loop grid of nk = 0 alone is refused by name.
    let r = replay(&log, &d.join("zero"), &["--w", "w", "--delays", "0..0"]);
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("delays") && err.contains("nk ≥ 1"), "{err}");
}

#[test]
fn closed_loop_contrast_runs_against_the_boom_and_an_arx_twin() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/S2f.csv");
    let d = tmp("contrast");
    succeeds(&[
        "replay",
        repo.to_str().unwrap(),
        "--orders",
        "2..5",
        "--closed-loop",
        "hydraulic-boom",
        "--out",
        d.join("boom").to_str().unwrap(),
        "--quiet",
    ]);
    let j = json(&d.join("boom"));
    let c = &j["closed_loop"];
    assert_eq!(c["twin"], "hydraulic-boom");
    assert_eq!(c["orders"].as_array().unwrap().len(), 4);
    // A diverged order reports J = null (∞) and diverged = true; the pick is finite.
    for o in c["orders"].as_array().unwrap() {
        assert_eq!(o["j_at"].is_null(), o["diverged"].as_bool().unwrap());
    }
    assert!(c["pick"].as_u64().unwrap() >= 2);
    let csv = std::fs::read_to_string(d.join("boom/study.csv")).unwrap();
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .contains("J_cl_at,J_ol_rel,J_cl_rel"));
    // ARX twin of a known 3rd-order log: the correct order survives in closed loop.
    let log = d.join("arx.csv");
    std::fs::write(&log, arx_log(2500, ",", "\n")).unwrap();
    succeeds(&[
        "replay",
        log.to_str().unwrap(),
        "--orders",
        "1..5",
        "--closed-loop",
        "arx-twin",
        "--out",
        d.join("twin").to_str().unwrap(),
        "--quiet",
    ]);
    let c = &json(&d.join("twin"))["closed_loop"];
    assert_eq!(c["twin"], "arx-twin");
    let o3 = &c["orders"][2];
    assert_eq!(o3["order"], 3);
    assert_eq!(o3["diverged"], false);
}

#[test]
fn a_log_shorter_than_2000_samples_reports_at_its_end_unless_at_is_given() {
    let d = tmp("short");
    let log = d.join("log.csv");
    std::fs::write(&log, arx_log(800, ",", "\n")).unwrap();
    let out = d.join("out");
    // Without --quiet the human summary goes to stderr: stdout is one JSON document.
    let r = succeeds(&[
        "replay",
        log.to_str().unwrap(),
        "--orders",
        "1..6",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    let v: serde_json::Value =
        serde_json::from_slice(&r.stdout).expect("stdout is one JSON document");
    assert_eq!(v["samples"], 800);
    assert_eq!(v["at"], 800);
    assert_eq!(v["at_rule"], "default: min(2000, samples)");
    assert_eq!(json(&out)["at"], 800);
    assert!(String::from_utf8_lossy(&r.stderr).contains("na = "));
    // A given --at beyond the log is an error, and nothing is written.
    let out2 = d.join("out2");
    let r = gpcmod(&[
        "replay",
        log.to_str().unwrap(),
        "--orders",
        "1..6",
        "--at",
        "2000",
        "--out",
        out2.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("--at 2000"));
    assert!(!out2.exists());
}

/// `--from`/`--to` study the rows inside the window, with the rows just
/// before it as the RLS study's initial conditions: a log whose first
/// stretch is unusable (a bad value, a gap) is studied from after it, and
/// the study of a window that starts mid-motion has no start-up transient
/// that a file cut at the same row has.
#[test]
fn a_time_window_studies_its_rows_with_the_rows_before_it_as_initial_conditions() {
    let d = tmp("window");
    let good = arx_log(3000, ",", "\n");
    let mut lines: Vec<String> = good.lines().map(String::from).collect();
    // Row k is lines[k + 1]: a bad value at k = 50, a gap over k = 100..110.
    lines[51] = "0.5,abc,1".into();
    lines.drain(101..111);
    let log = d.join("log.csv");
    std::fs::write(&log, lines.join("\n") + "\n").unwrap();
    let study = |extra: &[&str], name: &str| {
        let out = d.join(name);
        let mut args = vec!["--orders", "1..6"];
        args.extend_from_slice(extra);
        (replay(&log, &out, &args), out)
    };
    let (whole, _) = study(&[], "whole");
    assert!(!whole.status.success());
    assert!(String::from_utf8_lossy(&whole.stderr).contains("log.csv:52:2"));

    let v = replay_ok(
        &log,
        &d.join("window"),
        &["--orders", "1..6", "--from", "5", "--to", "25"],
    );
    let w = &v["window"];
    // t = 5.00 is row k = 500, on line k + 2 − 10 (the gap's ten rows).
    assert_eq!(w["first_line"], 492);
    assert_eq!(w["last_line"], 2492);
    assert_eq!(w["history_rows"], 6);
    assert_eq!(v["samples"], 2001);
    assert_eq!(parsimonious(&v), (3, 3, 1));
    assert_eq!(v["picks"]["bic"], 3);

    // The same rows as a file of their own: the RLS study starts from a
    // zero regressor in the middle of the motion.
    let cut: Vec<String> = std::iter::once(lines[0].clone())
        .chain(lines[492 - 1..2492].iter().cloned())
        .collect();
    let cut_log = d.join("cut.csv");
    std::fs::write(&cut_log, cut.join("\n") + "\n").unwrap();
    let out_cut = d.join("cut");
    assert!(replay(&cut_log, &out_cut, &["--orders", "1..6"])
        .status
        .success());
    let c = json(&out_cut);
    assert_eq!(c["samples"], 2001);
    let j3 = |s: &serde_json::Value| s["orders"][2]["j_at"].as_f64().unwrap();
    assert!(
        j3(&v) < j3(&c),
        "window J₃ {} should be below the cut file's {}",
        j3(&v),
        j3(&c)
    );

    // A window whose initial conditions hold the bad value is refused,
    // naming it.
    let (r, out) = study(&["--from", "0.53"], "history-bad");
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("log.csv:52:2") && err.contains("initial conditions"),
        "{err}"
    );
    assert!(!out.exists());
    // Initial conditions across the gap are refused too (the row after
    // it, k = 110, is on line 102); six rows after it they are whole.
    let (r, _) = study(&["--from", "1.12"], "history-gap");
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("log.csv:102") && err.contains("gap"), "{err}");
    let v = replay_ok(
        &log,
        &d.join("after-gap"),
        &["--orders", "1..6", "--from", "1.16"],
    );
    assert_eq!(v["window"]["history_rows"], 6);
}

/// `--decimate K` studies every K-th sample of the low-passed log at
/// K·Ts, counts --at and the samples after decimation, takes the window's
/// initial conditions from decimated rows, and refuses K = 0 by name.
#[test]
fn decimation_studies_every_kth_sample_at_k_times_ts() {
    let d = tmp("decimate");
    let log = d.join("log.csv");
    std::fs::write(&log, arx_log(3000, ",", "\n")).unwrap();
    let v = replay_ok(
        &log,
        &d.join("k3"),
        &["--orders", "1..4", "--decimate", "3"],
    );
    assert_eq!(v["decimate"], 3);
    approx::assert_relative_eq!(v["ts"].as_f64().unwrap(), 0.03, max_relative = 1e-9);
    assert_eq!(v["samples"], 1000);
    assert_eq!(v["at"], 1000);
    let window = [
        "--orders",
        "1..4",
        "--decimate",
        "3",
        "--from",
        "5",
        "--to",
        "25",
    ];
    let v = replay_ok(&log, &d.join("window"), &window);
    // Rows k = 500..=2500 of the log, every third from the first.
    assert_eq!(v["samples"], 667);
    assert_eq!(v["window"]["history_rows"], 4);
    assert_eq!(v["window"]["first_line"], 502);
    fails(
        "decimate-0",
        &arx_log(300, ",", "\n"),
        &["--decimate", "0"],
        &["invalid --decimate 0"],
    );
}

/// Bad windows are refused by name, with nothing written.
#[test]
fn bad_windows_are_refused_by_name() {
    let good = arx_log(300, ",", "\n");
    fails(
        "inverted",
        &good,
        &["--from", "2", "--to", "1"],
        &["--from 2 --to 1", "must end after it starts"],
    );
    fails(
        "past-end",
        &good,
        &["--from", "100"],
        &["no row inside --from 100", "runs from 0 to 2.99"],
    );
    fails(
        "before-start",
        &good,
        &["--from", "-5", "--to", "-1"],
        &["no row inside --from -5 --to -1", "starts at 0"],
    );
    fails("nan", &good, &["--to", "nan"], &["invalid --to NaN"]);
    // Far edges are written as numbers, not as 309 digits.
    fails(
        "far",
        &good,
        &["--from", "1e308"],
        &["no row inside --from 1e308 --to …"],
    );
    let lines: Vec<String> = good.lines().map(String::from).collect();
    let gap: Vec<String> = lines[..150].iter().chain(&lines[160..]).cloned().collect();
    fails(
        "gap-inside",
        &(gap.join("\n") + "\n"),
        &["--from", "1", "--to", "2"],
        &["bad.csv:151", "gap"],
    );
}

/// `arx_log` with an operating point: u + 5, y + 100.
fn offset_log(rows: usize) -> String {
    rewrite_rows(&arx_log(rows, ",", "\n"), "t,u,y", |_, f| {
        let v: Vec<f64> = f.iter().map(|x| x.parse().unwrap()).collect();
        format!("{},{},{}", v[0], v[1] + 5.0, v[2] + 100.0)
    })
}

#[test]
fn offsets_are_removed_and_reported_and_the_structure_survives_them() {
    let d = tmp("offsets");
    let log = d.join("log.csv");
    std::fs::write(&log, offset_log(2500)).unwrap();
    let out = d.join("out");
    succeeds(&[
        "replay",
        log.to_str().unwrap(),
        "--orders",
        "1..6",
        "--delays",
        "0..3",
        "--detrend",
        "mean",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let j = json(&out);
    let removed = j["detrend"]["removed"].as_array().unwrap();
    let offset = |name: &str| {
        removed.iter().find(|r| r[0] == name).unwrap()[1]["offset"]
            .as_f64()
            .unwrap()
    };
    assert!((offset("u") - 5.0).abs() < 0.1, "{removed:?}");
    assert!((offset("y") - 100.0).abs() < 2.0, "{removed:?}");
    assert_eq!(parsimonious(&j), (3, 3, 1));
    let s = &j["structure"];
    assert_eq!(s["delay_estimate"], 1);
    assert_eq!(j["validation"]["source"], "last 30 % of the log");
    // Without detrending (the default) the offset is fitted by the poles.
    let raw = d.join("raw");
    succeeds(&[
        "replay",
        log.to_str().unwrap(),
        "--orders",
        "1..6",
        "--out",
        raw.to_str().unwrap(),
        "--quiet",
    ]);
    let (na, nb, _) = parsimonious(&json(&raw));
    assert_ne!((na, nb), (3, 3), "the raw offset should mislead");
}

#[test]
fn many_logs_run_in_parallel_and_one_bad_log_fails_alone() {
    let d = tmp("many");
    let logs = d.join("logs");
    std::fs::create_dir_all(&logs).unwrap();
    std::fs::write(logs.join("a.csv"), arx_log(1500, ",", "\n")).unwrap();
    std::fs::write(logs.join("b.csv"), offset_log(1200)).unwrap();
    std::fs::write(
        logs.join("c.csv"),
        arx_log(1500, ",", "\n").replacen("t,u,y", "t,v,y", 1),
    )
    .unwrap();
    let run = |threads: &str, out: &Path| {
        gpcmod(&[
            "replay",
            logs.to_str().unwrap(),
            "--orders",
            "1..5",
            "--threads",
            threads,
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--json",
        ])
    };
    let (o1, o2) = (d.join("t1"), d.join("t2"));
    let (r1, r2) = (run("1", &o1), run("2", &o2));
    for r in [&r1, &r2] {
        assert!(!r.status.success(), "a bad log makes the run fail");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(
            err.contains("c.csv:1") && err.contains("no column `u`"),
            "{err}"
        );
        assert!(err.contains("1 of 3 logs failed"), "{err}");
    }
    for o in [&o1, &o2] {
        assert!(o.join("a/study.json").exists() && o.join("b/study.json").exists());
        assert!(!o.join("c").exists(), "the bad log gets no folder");
        for f in ["summary.csv", "summary.json", "summary.md"] {
            assert!(o.join(f).exists(), "{f}");
        }
    }
    let v: serde_json::Value =
        serde_json::from_slice(&r1.stdout).expect("stdout is one JSON document");
    assert_eq!(v["logs"].as_array().unwrap().len(), 2);
    assert!(v["failed"][0]["log"].as_str().unwrap().ends_with("c.csv"));
    // The result does not depend on the thread count.
    assert_eq!(
        std::fs::read_to_string(o1.join("summary.csv")).unwrap(),
        std::fs::read_to_string(o2.join("summary.csv")).unwrap()
    );
    let md = std::fs::read_to_string(o1.join("summary.md")).unwrap();
    assert!(
        md.contains("| log | samples |") && md.contains("c.csv failed"),
        "{md}"
    );
    // A log that fails where an earlier run studied it keeps that folder,
    // and the report says whose it is.
    std::fs::write(logs.join("b.csv"), "t,u,y\n0,1,nan\n").unwrap();
    let r = run("1", &o1);
    assert!(!r.status.success());
    assert!(
        o1.join("b/study.json").exists(),
        "the earlier study is left as it was"
    );
    let md = std::fs::read_to_string(o1.join("summary.md")).unwrap();
    assert!(
        md.contains("b.csv failed") && md.contains("earlier run's study"),
        "{md}"
    );
}

#[test]
fn bad_structure_and_validation_arguments_are_refused_by_name() {
    let good = arx_log(300, ",", "\n");
    fails(
        "inverted-na",
        &good,
        &["--na", "3..1"],
        &["--na", "inverted"],
    );
    fails(
        "nb-zero",
        &good,
        &["--nb", "0..2"],
        &["--nb", "at 1 or above"],
    );
    fails(
        "long-delays",
        &good,
        &["--delays", "0..200"],
        &["bad.csv", "too short for the grid"],
    );
    fails(
        "fraction",
        &good,
        &["--validate", "0.95"],
        &["--validate", "(0, 0.9]"],
    );
    fails("fraction0", &good, &["--validate", "0"], &["--validate"]);
    let d = tmp("validation-file");
    let other = d.join("other.csv");
    std::fs::write(&other, good.replacen("t,u,y", "t,u,z", 1)).unwrap();
    fails(
        "other-columns",
        &good,
        &["--validation", other.to_str().unwrap()],
        &["other.csv:1", "no column `y`"],
    );
    let slow = rewrite_rows(&good, "t,u,y", |k, f| {
        format!("{},{},{}", k as f64 * 0.02, f[1], f[2])
    });
    let other_ts = d.join("slow.csv");
    std::fs::write(&other_ts, slow).unwrap();
    fails(
        "other-ts",
        &good,
        &["--validation", other_ts.to_str().unwrap()],
        &["slow.csv", "Ts = 0.02"],
    );
    let one_row = d.join("one.csv");
    std::fs::write(
        &one_row,
        good.lines().take(2).collect::<Vec<_>>().join("\n"),
    )
    .unwrap();
    fails(
        "one-row-validation",
        &good,
        &["--validation", one_row.to_str().unwrap()],
        &["one.csv", "1 data row", "sampling time"],
    );
    // A negative number reaches the option's own check.
    fails("negative-p0", &good, &["--p0", "-1"], &["p0", "> 0"]);
}

#[test]
fn line_numbers_count_every_line_end_and_lengths_and_ranges_are_bounded() {
    let good = arx_log(300, ",", "\n");
    let lines: Vec<&str> = good.lines().collect();
    let mut bad = lines.clone();
    bad[10] = "0.09,abc,0.5";
    for (name, eol) in [("lf", "\n"), ("crlf", "\r\n"), ("cr", "\r")] {
        fails(
            &format!("eol-{name}"),
            &(bad.join(eol) + eol),
            &[],
            &["bad.csv:11:2", "`abc` is not a number"],
        );
    }
    let d = tmp("eol-window");
    for (name, eol) in [("crlf", "\r\n"), ("cr", "\r")] {
        let log = d.join(format!("{name}.csv"));
        std::fs::write(&log, lines.join(eol) + eol).unwrap();
        let w = &replay_ok(&log, &d.join(name), &["--orders", "1..4"])["window"];
        assert_eq!(
            (w["first_line"].as_u64(), w["last_line"].as_u64()),
            (Some(2), Some(301)),
            "{name}"
        );
    }
    for (flag, value, needle) in [
        ("--delay", "18446744073709551615", "--delay"),
        ("--delays", "0..18446744073709551615", "--delays"),
        ("--na", "1..18446744073709551615", "--na"),
        ("--orders", "1..65", "--orders"),
        ("--twin-order", "0", "--twin-order"),
        ("--time-tolerance", "NaN", "--time-tolerance"),
        ("--time-tolerance=-1", "", "--time-tolerance"),
    ] {
        let extra: Vec<&str> = [flag, value]
            .into_iter()
            .filter(|s| !s.is_empty())
            .collect();
        fails(&format!("bound{flag}{value}"), &good, &extra, &[needle]);
    }
    // A delay past the input's motion leaves the regressor without input.
    fails(
        "delay-outlasts",
        &good,
        &["--delay", "400", "--delays", "1..1"],
        &["--delay 400", "never changes"],
    );
    // The input moves from row 200 on (of 300): at a delay of 98 its first
    // move reaches the last update's regressor, at 99 it reaches none.
    let late = rewrite_rows(&good, "t,u,y", |k, f| match k {
        0..=199 => format!("{},0,{}", f[0], f[2]),
        _ => f.join(","),
    });
    fails(
        "delay-just-outlasts",
        &late,
        &["--delay", "99", "--delays", "1..1"],
        &["--delay 99", "never changes"],
    );
    let d = tmp("delay-reaches");
    let log = d.join("late.csv");
    std::fs::write(&log, &late).unwrap();
    let args = [
        "--orders", "1..4", "--at", "100", "--delay", "98", "--delays", "1..1",
    ];
    replay_ok(&log, &d.join("out"), &args);
    let flat_y: String = std::iter::once("t,u,y".to_string())
        .chain((0..300).map(|k| format!("{},{},3.5", k as f64 * 0.01, k % 3)))
        .collect::<Vec<_>>()
        .join("\n");
    fails(
        "flat-output",
        &flat_y,
        &[],
        &["column `y` (--y)", "output never changes"],
    );
}

#[test]
fn channels_are_one_folder_each_and_undefined_criteria_pick_nothing() {
    let d = tmp("channels");
    let text = rewrite_rows(
        &arx_log(600, ",", "\n"),
        "t,../../up,y [m/s²],u,y",
        |_, f| format!("{},{},{}", f.join(","), f[1], f[2]),
    );
    let log = d.join("log.csv");
    std::fs::write(&log, text).unwrap();
    let out = d.join("a").join("out");
    let r = replay(
        &log,
        &out,
        &["--u", "../../up,u", "--y", "y [m/s²],y", "--orders", "1..4"],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let mut dirs: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    dirs.sort();
    assert_eq!(dirs, ["______up__y__m_s²_", "u__y"]);
    assert_eq!(
        std::fs::read_dir(&d).unwrap().count(),
        2,
        "log.csv and a/ only"
    );
    let twice = replay(&log, &d.join("twice"), &["--u", "u,u", "--y", "y,y"]);
    assert!(!twice.status.success());
    assert!(String::from_utf8_lossy(&twice.stderr).contains("given twice"));
    assert!(!d.join("twice").exists());
    let same = replay(&log, &d.join("same"), &["--u", "y", "--y", "y"]);
    assert!(String::from_utf8_lossy(&same.stderr).contains("both input and output"));
    // AUD has no a-priori errors: no PLS, and study.csv leaves it empty.
    let plain = d.join("plain.csv");
    std::fs::write(&plain, arx_log(600, ",", "\n")).unwrap();
    let aud = replay_ok(
        &plain,
        &d.join("aud"),
        &["--orders", "1..4", "--method", "aud"],
    );
    assert!(aud["picks"]["pls"].is_null(), "{}", aud["picks"]);
    assert_eq!(aud["picks"]["bic"], 3);
    let csv = std::fs::read_to_string(d.join("aud/study.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert!(!header.contains(&"J_cl_at"), "{header:?}");
    let pls = header.iter().position(|h| *h == "pls").unwrap();
    assert!(csv
        .lines()
        .skip(1)
        .all(|l| l.split(',').nth(pls) == Some("")));
    // One candidate order has no separation.
    let one = replay_ok(&plain, &d.join("one"), &["--orders", "3..3"]);
    assert!(one["separation"].is_null());
    assert!(one["verdict"]
        .as_str()
        .unwrap()
        .contains("one candidate order"));
}

#[test]
fn a_failed_channel_or_log_leaves_no_folder_and_names_its_own_column_or_file() {
    let d = tmp("no-folder");
    // A second pair whose output never changes fails the log: the first
    // pair's folder goes too.
    let text = rewrite_rows(&arx_log(600, ",", "\n"), "t,u,y,pos", |_, f| {
        format!("{},1", f.join(","))
    });
    let log = d.join("log.csv");
    std::fs::write(&log, &text).unwrap();
    let out = d.join("out");
    let r = replay(
        &log,
        &out,
        &["--u", "u,u", "--y", "y,pos", "--orders", "1..4"],
    );
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("column `pos` (--y)"));
    assert!(
        !out.exists(),
        "{:?}",
        std::fs::read_dir(&out).map(|r| r.count())
    );
    // A validation log's fault is named as the validation log's.
    let flat = d.join("flat.csv");
    std::fs::write(&flat, text.replacen("t,u,y,pos", "t,u,z,y", 1)).unwrap();
    let v = replay(
        &log,
        &d.join("v"),
        &["--orders", "1..4", "--validation", flat.to_str().unwrap()],
    );
    let e = String::from_utf8_lossy(&v.stderr);
    assert!(e.contains("flat.csv") && e.contains("never changes"), "{e}");
    // Many logs: one named like a summary file gets a folder of its own
    // name, and a FIFO among them fails alone instead of blocking the run.
    let many = d.join("many");
    std::fs::create_dir_all(&many).unwrap();
    std::fs::write(many.join("summary.csv.csv"), arx_log(600, ",", "\n")).unwrap();
    std::fs::write(many.join("b.csv"), arx_log(600, ",", "\n")).unwrap();
    let fifo = many.join("z.csv");
    assert!(std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let out = d.join("many-out");
    let r = replay(&many, &out, &["--orders", "1..4"]);
    assert!(!r.status.success());
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        e.contains("z.csv") && e.contains("not a regular file"),
        "{e}"
    );
    for f in ["summary.csv", "summary.json", "summary.md"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    assert!(out.join("summary.csv-2/study.json").is_file());
    assert!(out.join("b/study.json").is_file());
    assert!(!out.join("z").exists());
}

#[test]
fn a_trend_beyond_f64s_range_is_refused_by_column() {
    // A step between ±1.7e308: its least-squares line starts at 2.5e308.
    let good = arx_log(300, ",", "\n");
    let text = rewrite_rows(&good, "t,u,y", |k, f| {
        let y: f64 = if k < 150 { 1.7e308 } else { -1.7e308 };
        format!("{},{},{y:e}", f[0], f[1])
    });
    fails(
        "huge-trend",
        &text,
        &["--detrend", "linear"],
        &["bad.csv", "column `y`", "exceed f64's range"],
    );
    // The same log as the validation data of a good one.
    let d = tmp("huge-trend-validation");
    let huge = d.join("huge.csv");
    std::fs::write(&huge, &text).unwrap();
    fails(
        "huge-trend-as-validation",
        &good,
        &[
            "--detrend",
            "linear",
            "--validation",
            huge.to_str().unwrap(),
        ],
        &["huge.csv", "column `y`", "exceed f64's range"],
    );
}

#[test]
fn the_arx_twins_default_order_stays_within_the_estimators_limit() {
    // Orders up to 60: the twin's default, 8 above, would be 68 > 64.
    let d = tmp("twin-cap");
    let log = d.join("long.csv");
    std::fs::write(&log, arx_log(4000, ",", "\n")).unwrap();
    let v = replay_ok(
        &log,
        &d.join("out"),
        &[
            "--orders",
            "57..60",
            "--closed-loop",
            "arx-twin",
            "--at",
            "3000",
        ],
    );
    assert_eq!(
        v["closed_loop"]["twin_order"], 64,
        "{}",
        v["closed_loop"]["twin_order"]
    );
}

#[test]
fn a_write_that_fails_part_way_names_its_file_and_leaves_nothing() {
    // A file size limit of 8 KiB: the first large output file fails.
    let d = tmp("write-limit");
    let log = d.join("log.csv");
    std::fs::write(&log, arx_log(600, ",", "\n")).unwrap();
    let out = d.join("out");
    let r = std::process::Command::new("bash")
        .arg("-c")
        .arg(format!(
            "ulimit -f 16; trap '' XFSZ; exec '{}' replay '{}' --orders 1..4 --out '{}' --quiet",
            env!("CARGO_BIN_EXE_gpcmod"),
            log.display(),
            out.display()
        ))
        .output()
        .unwrap();
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains(&out.display().to_string()) && err.contains("File too large"),
        "{err}"
    );
    assert!(!out.exists(), "nothing is left of the partial output");
}

#[test]
fn columns_far_from_unit_scale_are_named_when_the_estimators_fail_on_them() {
    let good = arx_log(300, ",", "\n");
    for (name, scale) in [("huge", 1e200), ("tiny", 1e-300)] {
        let scaled = rewrite_rows(&good, "t,u,y", |_, f| {
            let v: Vec<f64> = f.iter().map(|x| x.parse().unwrap()).collect();
            format!("{},{:e},{:e}", v[0], v[1] * scale, v[2] * scale)
        });
        fails(
            name,
            &scaled,
            &[],
            &["(u → y)", "far from unit scale", "rescale"],
        );
    }
}
