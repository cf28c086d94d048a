//! The FMUs under adversarial use, through the C ABI: the defects a random
//! call-sequence test found, each pinned (every one of these failed before
//! the fix), and the state blob's integrity.

mod fmu_common;

use fmu_common::*;
use gpcmod::fmi::ffi::import::Slave;
use std::time::{Duration, Instant};

/// A call must return within this long (the hangs were unbounded).
const BOUND: Duration = Duration::from_secs(2);

fn timed<T>(what: &str, f: impl FnOnce() -> T) -> T {
    let t0 = Instant::now();
    let out = f();
    assert!(t0.elapsed() < BOUND, "{what} took {:?}", t0.elapsed());
    out
}

/// Held by every test of this file: the tests run one at a time.
fn exclusive() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

fn real(s: &mut Slave<'_>, model: &str, name: &str) -> f64 {
    let mut v = [0.0];
    assert_eq!(s.get_real(&[vr(model, name)], &mut v), OK);
    v[0]
}

#[test]
fn finding_1_a_huge_torque_gives_an_error_not_nan_behind_ok() {
    let _alone = exclusive();
    let mut p = initialised("FlexibleLink", "p", &[], &[]);
    // Beyond the declared input range: refused at once.
    assert_eq!(p.set_real(&[vr("FlexibleLink", "tau")], &[1e308]), ERROR);
    assert!(last_error(&p).contains("tau"), "{}", last_error(&p));
    // The largest torque allowed, for as long as the master likes: every
    // step that returns fmi2OK leaves finite outputs.
    assert_eq!(p.set_real(&[vr("FlexibleLink", "tau")], &[1e9]), OK);
    for k in 0..2000 {
        let status = p.do_step(k as f64 * 0.1, 0.1);
        if status != OK {
            assert!(
                last_error(&p).contains("output became"),
                "{}",
                last_error(&p)
            );
            break;
        }
        for out in ["y_tip", "theta"] {
            assert!(
                real(&mut p, "FlexibleLink", out).is_finite(),
                "{out} after step {k}"
            );
        }
    }
}

#[test]
fn finding_2_an_infinite_cost_is_refused_not_returned() {
    let _alone = exclusive();
    let mut c = initialised("GpcMod", "c", &[("h", 0.01)], &[]);
    let (w, y) = (vr("GpcMod", "w"), vr("GpcMod", "y"));
    assert_eq!(c.set_real(&[w, y], &[1e154, 1e154]), ERROR);
    assert_eq!(c.set_real(&[w, y], &[1e15, -1e15]), OK);
    for k in 0..100 {
        if c.do_step(k as f64 * 0.01, 0.01) != OK {
            break;
        }
        for out in ["u", "J", "dJ", "yhat"] {
            assert!(real(&mut c, "GpcMod", out).is_finite(), "{out} at step {k}");
        }
    }
}

#[test]
fn finding_3_what_a_setter_accepts_round_trips() {
    let _alone = exclusive();
    let mut c = initialised("GpcMod", "c", &[("h", 0.01)], &[]);
    assert_eq!(c.set_real(&[vr("GpcMod", "noiseStd")], &[1e160]), ERROR);
    // The largest accepted value, stepped, serialized and restored.
    assert_eq!(c.set_real(&[vr("GpcMod", "noiseStd")], &[1e15]), OK);
    assert_eq!(
        c.set_real(&[vr("GpcMod", "referenceAmplitude")], &[1e-300]),
        OK
    );
    assert_eq!(
        c.set_real(&[vr("GpcMod", "w"), vr("GpcMod", "y")], &[1e15, 0.5]),
        OK
    );
    for k in 0..5 {
        assert_eq!(c.do_step(k as f64 * 0.01, 0.01), OK, "{}", last_error(&c));
    }
    let state = c.get_state().unwrap();
    let bytes = c.serialize(&state).unwrap();
    let restored = c.deserialize(&bytes);
    assert!(restored.is_ok(), "{}", last_error(&c));
}

#[test]
fn finding_4_a_step_past_stop_time_is_refused_and_nothing_hangs() {
    let _alone = exclusive();
    let mut c = initialised_at("GpcMod", "c", (-1e308, Some(-1e15)), &[], &[]);
    assert_eq!(
        timed("GpcMod step past stopTime", || c.do_step(-1e308, 1e308)),
        ERROR
    );
    assert!(last_error(&c).contains("stopTime"), "{}", last_error(&c));
    // Without a stop time: more samples than a step may run are refused up front.
    let mut c = initialised_at("GpcMod", "c", (-1e308, None), &[], &[]);
    assert_eq!(
        timed("GpcMod huge step", || c.do_step(-1e308, 1e308)),
        ERROR
    );
    let mut p = initialised_at(
        "HydraulicArm",
        "p",
        (-1e308, None),
        &[("h", 0.767824783473282)],
        &[],
    );
    assert_eq!(
        timed("HydraulicArm huge step", || p.do_step(-1e308, 1e308)),
        ERROR
    );
    // At a time whose resolution is coarser than h the sample count still
    // bounds the work: the step returns, its outputs finite.
    let mut c = initialised_at("GpcMod", "c", (1e12, None), &[("h", 1e-6)], &[]);
    if timed("GpcMod unresolved h", || c.do_step(1e12, 1e-3)) == OK {
        assert!(real(&mut c, "GpcMod", "u").is_finite());
    }
    // A step too small to move t at all is refused.
    let mut c = initialised_at("GpcMod", "c", (1e12, None), &[], &[]);
    assert_eq!(
        timed("GpcMod step below the resolution", || c
            .do_step(1e12, 1e-30)),
        ERROR
    );
    assert!(last_error(&c).contains("resolution"), "{}", last_error(&c));
}

#[test]
fn finding_6_the_horizons_bound_a_steps_work() {
    let _alone = exclusive();
    let mut c = initialised("GpcMod", "c", &[("h", 0.01)], &[]);
    let (n2, nu) = (vr("GpcMod", "N2"), vr("GpcMod", "Nu"));
    assert_eq!(c.set_integer(&[n2, nu], &[10_000, 1000]), ERROR);
    assert_eq!(c.set_integer(&[n2, nu], &[1000, 50]), OK);
    timed("the largest horizons", || {
        for k in 0..10 {
            assert_eq!(c.do_step(k as f64 * 0.01, 0.01), OK);
        }
    });
    // A communication step of many samples at the largest horizons: refused up front.
    assert_eq!(timed("a long step", || c.do_step(0.1, 100.0)), ERROR);
    assert!(
        last_error(&c).contains("use a shorter step"),
        "{}",
        last_error(&c)
    );
    // The arm at its smallest h and most sub-steps: 5000 samples × 10⁴
    // sub-steps in a 5 ms step would take seconds; refused up front.
    let mut p = initialised_at(
        "HydraulicArm",
        "p",
        (0.0, None),
        &[("h", 1e-6)],
        &[("substeps", 10_000)],
    );
    assert_eq!(
        timed("the arm's finest step", || p.do_step(0.0, 0.005)),
        ERROR
    );
    assert_eq!(
        timed("the arm's finest step, one sample", || p.do_step(0.0, 1e-6)),
        OK
    );
}

/// A stepped GpcMod loop's state blob.
fn gpcmod_blob() -> (Slave<'static>, Vec<u8>) {
    let mut c = initialised("GpcMod", "c", &[("h", 0.01)], &[]);
    assert_eq!(
        c.set_real(&[vr("GpcMod", "w"), vr("GpcMod", "y")], &[1.0, 0.1]),
        OK
    );
    for k in 0..30 {
        assert_eq!(c.do_step(k as f64 * 0.01, 0.01), OK);
    }
    let s = c.get_state().unwrap();
    let bytes = c.serialize(&s).unwrap();
    (c, bytes)
}

#[test]
fn findings_7_to_10_an_altered_blob_is_refused_and_the_instance_stays_usable() {
    let _alone = exclusive();
    let (mut c, bytes) = gpcmod_blob();
    let mut fresh = lib()
        .instantiate("fresh", &guid("GpcMod"), None, false)
        .unwrap();
    assert!(fresh.deserialize(&bytes).is_ok(), "{}", last_error(&fresh));
    // Every byte flipped in turn, every 8-byte word set to 10⁶ and to an
    // altered state code: all refused, quickly, no panic, no abort.
    let mut refused = 0;
    for i in 0..bytes.len() {
        let mut b = bytes.clone();
        b[i] ^= 0x5a;
        assert_eq!(
            timed("deserialize", || fresh.deserialize(&b)).err(),
            Some(ERROR),
            "byte {i}"
        );
        refused += 1;
    }
    for i in (0..bytes.len().saturating_sub(8)).step_by(8) {
        let mut b = bytes.clone();
        b[i..i + 8].copy_from_slice(&1_000_000u64.to_le_bytes());
        assert_eq!(
            timed("deserialize", || fresh.deserialize(&b)).err(),
            Some(ERROR),
            "word {i}"
        );
    }
    // Truncated, extended, another model's.
    assert_eq!(
        fresh.deserialize(&bytes[..bytes.len() - 1]).err(),
        Some(ERROR)
    );
    let mut longer = bytes.clone();
    longer.push(0);
    assert_eq!(fresh.deserialize(&longer).err(), Some(ERROR));
    let mut p = initialised("FlexibleLink", "p", &[], &[]);
    let ps = p.get_state().unwrap();
    let pbytes = p.serialize(&ps).unwrap();
    assert_eq!(fresh.deserialize(&pbytes).err(), Some(ERROR));
    assert!(refused > 100);
    // The instance that refused them all still works.
    let good = fresh.deserialize(&bytes).unwrap();
    assert_eq!(fresh.set_state(&good), OK);
    assert_eq!(fresh.do_step(0.3, 0.01), OK, "{}", last_error(&fresh));
    assert_eq!(c.do_step(0.3, 0.01), OK);
}

/// Builds a blob whose payload is altered but whose checksum is made to
/// fit, as a blob from another build or a careless tool would be: the
/// values are still checked by the setters' rules.
fn resealed(bytes: &[u8], edit: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
    let mut payload = bytes[..bytes.len() - 8].to_vec();
    edit(&mut payload);
    let sum = payload.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x100_0000_01b3)
    });
    payload.extend_from_slice(&sum.to_le_bytes());
    payload
}

/// The byte offset of value reference `vr` in a blob's values section.
fn value_offset(bytes: &[u8], vr: u32) -> usize {
    let magic = gpcmod::fmi::instance::STATE_MAGIC;
    let guid_len =
        u64::from_le_bytes(bytes[8 + magic.len()..16 + magic.len()].try_into().unwrap()) as usize;
    // magic (len + bytes), GUID (len + bytes), state code, time, start, stop (flag + f64), value count.
    let values = 8 + magic.len() + 8 + guid_len + 8 + 8 + 8 + 1 + 8 + 8;
    values + 8 * vr as usize
}

#[test]
fn findings_8_and_9_restored_values_obey_the_setters_rules() {
    let _alone = exclusive();
    let (_c, bytes) = gpcmod_blob();
    let mut fresh = lib()
        .instantiate("fresh", &guid("GpcMod"), None, false)
        .unwrap();
    for (name, value) in [
        ("order0", 17.0),
        ("h", 2.2e-308),
        ("h", f64::INFINITY),
        ("N2", 1e6),
        ("lambda", f64::NAN),
        ("w", f64::INFINITY),
    ] {
        let at = value_offset(&bytes, vr("GpcMod", name));
        let b = resealed(&bytes, |p| {
            p[at..at + 8].copy_from_slice(&value.to_bits().to_le_bytes())
        });
        assert_eq!(
            timed(name, || fresh.deserialize(&b)).err(),
            Some(ERROR),
            "{name} = {value}"
        );
        assert!(
            last_error(&fresh).contains(name),
            "{name}: {}",
            last_error(&fresh)
        );
    }
    // A state code that claims an initialised instance without a model.
    let magic = gpcmod::fmi::instance::STATE_MAGIC;
    let guid_len =
        u64::from_le_bytes(bytes[8 + magic.len()..16 + magic.len()].try_into().unwrap()) as usize;
    let state_at = 8 + magic.len() + 8 + guid_len;
    let mut c = lib()
        .instantiate("c", &guid("GpcMod"), None, false)
        .unwrap();
    let s = c.get_state().unwrap();
    let instantiated = c.serialize(&s).unwrap();
    let b = resealed(&instantiated, |p| {
        p[state_at..state_at + 8].copy_from_slice(&2u64.to_le_bytes())
    });
    assert_eq!(fresh.deserialize(&b).err(), Some(ERROR));
}

#[test]
fn finding_5_every_exported_call_returns_the_vector_registers_clean() {
    // Before the fix, the arm's step right after GpcMod's took 14 × as long
    // as alone: GpcMod's linear algebra left the upper YMM state in use,
    // and every SSE instruction of the next FMU's code depended on it. The
    // benchmark `fmi2DoStep_gpcmod_then_hydraulic_arm` gives the time
    // (docs/performance.md); this reads the state itself after each call of
    // an instance's life.
    use gpcmod::fmi::ffi::import::upper_vector_state_in_use;
    let _alone = exclusive();
    if upper_vector_state_in_use().is_none() {
        eprintln!("skipped: this CPU does not report the vector state (XGETBV(1))");
        return;
    }
    let clean = |call: &str| {
        assert_eq!(upper_vector_state_in_use(), Some(false), "after {call}");
    };
    let mut ctrl = lib()
        .instantiate("ctrl", &guid("GpcMod"), None, false)
        .unwrap();
    clean("fmi2Instantiate");
    assert_eq!(ctrl.setup_experiment(0.0, None), OK);
    clean("fmi2SetupExperiment");
    assert_eq!(ctrl.enter_initialization_mode(), OK);
    clean("fmi2EnterInitializationMode");
    let limits = [
        vr("GpcMod", "h"),
        vr("GpcMod", "uMin"),
        vr("GpcMod", "uMax"),
    ];
    assert_eq!(ctrl.set_real(&limits, &[0.005, -0.5, 0.5]), OK);
    clean("fmi2SetReal (parameters)");
    assert_eq!(ctrl.exit_initialization_mode(), OK);
    clean("fmi2ExitInitializationMode");
    let (w, y, u) = (vr("GpcMod", "w"), vr("GpcMod", "y"), vr("GpcMod", "u"));
    let mut t = 0.0;
    for k in 0..400 {
        assert_eq!(ctrl.set_real(&[w, y], &[0.5, 0.001 * k as f64]), OK);
        clean(&format!("fmi2SetReal, step {k}"));
        assert_eq!(ctrl.do_step(t, 0.005), OK);
        clean(&format!("fmi2DoStep, step {k}"));
        let mut v = [0.0];
        assert_eq!(ctrl.get_real(&[u], &mut v), OK);
        clean(&format!("fmi2GetReal, step {k}"));
        t += 0.005;
    }
    let state = ctrl.get_state().unwrap();
    clean("fmi2GetFMUstate");
    let bytes = ctrl.serialize(&state).unwrap();
    clean("fmi2SerializeFMUstate");
    let copy = ctrl.deserialize(&bytes).unwrap();
    clean("fmi2DeSerializeFMUstate");
    assert_eq!(ctrl.set_state(&copy), OK);
    clean("fmi2SetFMUstate");
    assert_eq!(ctrl.do_step(t, 0.005), OK);
    clean("fmi2DoStep after fmi2SetFMUstate");
    assert_eq!(ctrl.free_state(copy), OK);
    assert_eq!(ctrl.free_state(state), OK);
    clean("fmi2FreeFMUstate");
    assert_eq!(ctrl.terminate(), OK);
    clean("fmi2Terminate");
    drop(ctrl);
    clean("fmi2FreeInstance");
}

/// The closed loop of a default `GpcMod` around a 1-mode `FlexibleLink`
/// on a unit step, both at sample period `h`, the master's times `start +
/// k·h` as a master computes them: the link's tip after each of `steps`.
fn link_loop(start: f64, h: f64, ints: &[(&str, i32)], steps: usize) -> Vec<f64> {
    let mut c = initialised_at("GpcMod", "c", (start, None), &[("h", h)], ints);
    let mut p = initialised_at(
        "FlexibleLink",
        "p",
        (start, None),
        &[("h", h)],
        &[("modes", 1)],
    );
    let (w, y, u) = (vr("GpcMod", "w"), vr("GpcMod", "y"), vr("GpcMod", "u"));
    let (tau, tip) = (vr("FlexibleLink", "tau"), vr("FlexibleLink", "y_tip"));
    (0..steps)
        .map(|k| {
            let t = start + k as f64 * h;
            let mut v = [0.0];
            assert_eq!(p.get_real(&[tip], &mut v), OK);
            assert_eq!(c.set_real(&[w, y], &[1.0, v[0]]), OK);
            assert_eq!(c.do_step(t, h), OK, "step {k}: {}", last_error(&c));
            assert_eq!(c.get_real(&[u], &mut v), OK);
            assert_eq!(p.set_real(&[tau], &v), OK);
            assert_eq!(p.do_step(t, h), OK, "step {k}: {}", last_error(&p));
            assert_eq!(p.get_real(&[tip], &mut v), OK);
            v[0]
        })
        .collect()
}

#[test]
fn finding_11_every_step_of_h_runs_one_sample_at_any_start_time() {
    let _alone = exclusive();
    // Where one ulp of t is a sizeable part of h, the master's rounded
    // t0 + k·h ends a step within rounding of its sample time: one sample
    // per step all the same, never two on one y and then none.
    for (start, h) in [(3e5, 0.01), (200.0, 1e-5), (20.0, 1e-6)] {
        let from_zero = link_loop(0.0, h, &[], 300);
        let late = link_loop(start, h, &[], 300);
        for (k, (a, b)) in from_zero.iter().zip(&late).enumerate() {
            assert!(
                approx::relative_eq!(*a, *b, epsilon = 1e-12, max_relative = 1e-6),
                "startTime {start}, h = {h}: tip {b} after step {k}, {a} from t = 0"
            );
        }
    }
}

#[test]
fn finding_12_a_long_dead_time_keeps_mods_windows_whole() {
    let _alone = exclusive();
    // MOD's noise estimate and look-ahead fit the recent data behind the
    // dead time; at 16 samples and more their rows ran short mid-run.
    for delay in [16, 32] {
        let tip = link_loop(0.0, 0.01, &[("delay", delay)], 200);
        assert!(tip.iter().all(|y| y.is_finite()), "delay {delay}");
    }
}

#[test]
fn finding_13_a_refused_retune_names_the_fmu_variables() {
    let _alone = exclusive();
    let mut c = initialised("GpcMod", "c", &[("h", 0.01)], &[]);
    assert_eq!(c.do_step(0.0, 0.01), OK);
    let (u_min, u_max) = (vr("GpcMod", "uMin"), vr("GpcMod", "uMax"));
    assert_eq!(c.set_real(&[u_min, u_max], &[1.0, -1.0]), ERROR);
    let e = last_error(&c);
    assert!(e.contains("`uMin`") && e.contains("uMax"), "{e}");
    assert_eq!(c.set_integer(&[vr("GpcMod", "Nu")], &[40]), ERROR);
    assert!(last_error(&c).contains("`Nu`"), "{}", last_error(&c));
    assert_eq!(c.set_real(&[vr("GpcMod", "tCmin")], &[1e3]), ERROR);
    let e = last_error(&c);
    assert!(e.contains("tCmax") && e.contains("tCmin"), "{e}");
    assert_eq!(c.do_step(0.01, 0.01), OK);
}

/// `(name, value reference, min, max)` of every Real parameter that
/// `model`'s description declares a bound for.
fn declared_real_bounds(model: &str) -> Vec<(String, u32, Option<f64>, Option<f64>)> {
    let spec = (gpcmod::fmi::models::by_identifier(model).unwrap().spec)();
    let xml = gpcmod::fmi::description::model_description(spec);
    let attr = |s: &str, a: &str| {
        let key = format!(" {a}=\"");
        s.find(&key).map(|i| {
            let rest = &s[i + key.len()..];
            rest[..rest.find('"').unwrap()].to_string()
        })
    };
    xml.split("<ScalarVariable ")
        .skip(1)
        .filter_map(|block| {
            let head = &format!(" {}", &block[..block.find('>').unwrap()]);
            let real = block.split("<Real").nth(1)?;
            let real = &real[..real.find('>').unwrap()];
            if attr(head, "causality").as_deref() != Some("parameter") {
                return None;
            }
            let bound = |a| attr(real, a).map(|v| v.parse::<f64>().unwrap());
            let (min, max) = (bound("min"), bound("max"));
            (min.is_some() || max.is_some()).then(|| {
                let vr = attr(head, "valueReference").unwrap().parse().unwrap();
                (attr(head, "name").unwrap(), vr, min, max)
            })
        })
        .collect()
}

#[test]
fn finding_14_every_declared_bound_is_a_value_the_fmu_takes() {
    let _alone = exclusive();
    // FMI's min and max are inclusive: a master may set each one.
    for model in ["GpcMod", "FlexibleLink", "HydraulicArm"] {
        let bounds = declared_real_bounds(model);
        assert!(!bounds.is_empty(), "{model}: bounds parsed");
        for (name, vr, min, max) in bounds {
            for v in [min, max].into_iter().flatten() {
                let mut s = lib()
                    .instantiate("b", &guid(model), Some("file:///tmp/"), false)
                    .unwrap();
                assert_eq!(s.setup_experiment(0.0, None), OK);
                assert_eq!(s.enter_initialization_mode(), OK);
                assert_eq!(
                    s.set_real(&[vr], &[v]),
                    OK,
                    "{model}.{name} = {v:e}: {}",
                    last_error(&s)
                );
            }
        }
    }
    // A finite input limit past ±1e15 is refused (its automatic probing
    // amplitude would overflow the estimator); ±INF is no limit.
    let mut c = initialised("GpcMod", "c", &[("h", 0.01)], &[]);
    let (u_min, u_max) = (vr("GpcMod", "uMin"), vr("GpcMod", "uMax"));
    assert_eq!(c.set_real(&[u_min], &[-1e160]), ERROR);
    assert!(last_error(&c).contains("uMin"), "{}", last_error(&c));
    assert_eq!(c.set_real(&[u_min, u_max], &[-1e15, 1e15]), OK);
    assert_eq!(
        c.set_real(&[u_min, u_max], &[f64::NEG_INFINITY, f64::INFINITY]),
        OK
    );
    // At the smallest horizons a sample's estimator work counts: the
    // largest step GpcMod takes at N2 = Nu = 1 is below 2·10⁶ samples.
    let mut c = initialised(
        "GpcMod",
        "c",
        &[("h", 1e-3)],
        &[("N2", 1), ("Nu", 1), ("N2_final", 1)],
    );
    assert_eq!(c.do_step(0.0, 2e6 * 1e-3), ERROR);
    assert!(
        last_error(&c).contains("GPC row operations each"),
        "{}",
        last_error(&c)
    );
}
