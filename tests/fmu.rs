//! The FMUs driven through the C ABI, as a master drives them: the shared
//! library is loaded with libloading (`gpcmod::fmi::ffi::import`).

use gpcmod::fmi::ffi::import::{Slave, FUNCTION_NAMES};
use gpcmod::fmi::master::{self, Algorithm};
use gpcmod::fmi::models::{gpc_mod, KINDS};
use gpcmod::fmi::setup::cosim_setup;
use gpcmod::sim::scenario;
use gpcmod::sim::simulate;

mod fmu_common;

use fmu_common::*;

#[test]
fn all_34_functions_are_exported() {
    assert_eq!(FUNCTION_NAMES.len(), 34);
    assert_eq!(lib().version(), "2.0");
}

/// `config` through the FMUs under `algorithm` (its exchange set to
/// match), asserted equal to the native run sample for sample, as far as
/// that went; the FMUs' samples.
fn equals_native(
    name: &str,
    config: &mut gpcmod::sim::ClosedLoopConfig,
    algorithm: Algorithm,
) -> Vec<Vec<master::Sample>> {
    config.exchange = algorithm.exchange();
    let setup = cosim_setup(config).unwrap();
    let native = simulate(config).unwrap();
    // As far as the native run went: a run that diverges stops there.
    let samples = native.records.len();
    let fmu = master::run_for(lib(), &setup, config, algorithm, samples).unwrap();
    assert_eq!(fmu.len(), samples, "{name}");
    assert_eq!(
        master::max_deviation(&fmu, &native.records),
        0.0,
        "{name} {algorithm:?}"
    );
    fmu
}

#[test]
fn closed_loops_through_the_c_abi_equal_the_native_simulation() {
    for (name, algorithm) in [
        ("fig6.4-B", Algorithm::GaussSeidel),
        ("fig6.12-A", Algorithm::Jacobi),
        ("fig6.18-A", Algorithm::GaussSeidel),
    ] {
        equals_native(name, &mut scenario::find(name).unwrap().config, algorithm);
    }
}

#[test]
fn an_extended_b_runs_through_the_c_abi_as_natively() {
    // fig6.10-A keeps nb = na + 1 (MOD off); fig6.2-B's MOD ends the
    // extension at its first look-ahead.
    for name in ["fig6.10-A", "fig6.2-B"] {
        let mut s = scenario::find(name).unwrap();
        for (key, value) in [
            ("estimator.b_extra", "1"),
            ("estimator.delay_check", "false"),
        ] {
            gpcmod::params::set(&mut s.config, key, value).unwrap();
        }
        s.config.exchange = Algorithm::Jacobi.exchange();
        let setup = cosim_setup(&s.config).unwrap();
        let native = simulate(&s.config).unwrap();
        assert!(!native.summary.diverged, "{name}");
        let fmu = master::run(lib(), &setup, &s.config, Algorithm::Jacobi).unwrap();
        assert_eq!(master::max_deviation(&fmu, &native.records), 0.0, "{name}");
    }
}

#[test]
fn jacobi_and_gauss_seidel_differ_by_the_exchange_delay() {
    let s = scenario::find("fig6.12-A").unwrap();
    let setup = cosim_setup(&s.config).unwrap();
    let gs = master::run(lib(), &setup, &s.config, Algorithm::GaussSeidel).unwrap();
    let jac = master::run(lib(), &setup, &s.config, Algorithm::Jacobi).unwrap();
    let native_immediate = simulate(&s.config).unwrap();
    assert_eq!(master::max_deviation(&gs, &native_immediate.records), 0.0);
    assert!(master::max_deviation(&jac, &native_immediate.records) > 1e-3);
}

#[test]
fn calls_in_the_wrong_state_are_refused_with_a_message() {
    let mut s = lib()
        .instantiate("c", &guid("GpcMod"), None, false)
        .unwrap();
    assert_eq!(s.do_step(0.0, 0.01), ERROR);
    assert!(last_error(&s).contains("fmi2DoStep is not allowed in state Instantiated"));
    assert_eq!(s.exit_initialization_mode(), ERROR);
    let mut y = [0.0];
    assert_eq!(s.get_real(&[vr("GpcMod", "u")], &mut y), ERROR);
    assert_eq!(s.terminate(), ERROR);
    assert_eq!(s.enter_initialization_mode(), OK);
    assert_eq!(s.setup_experiment(0.0, None), ERROR);
    assert_eq!(s.exit_initialization_mode(), OK);
    assert_eq!(s.enter_initialization_mode(), ERROR);
    // A fixed parameter after initialisation; an output at any time.
    assert_eq!(s.set_real(&[vr("GpcMod", "h")], &[0.02]), ERROR);
    assert!(last_error(&s).contains("fixed parameter"));
    assert_eq!(s.set_real(&[vr("GpcMod", "u")], &[1.0]), ERROR);
    assert!(last_error(&s).contains("output"));
    assert_eq!(s.do_step(0.0, 0.01), OK);
    assert_eq!(s.terminate(), OK);
    assert_eq!(s.do_step(0.01, 0.01), ERROR);
    assert_eq!(s.set_real(&[vr("GpcMod", "y")], &[1.0]), ERROR);
    assert_eq!(s.get_real(&[vr("GpcMod", "u")], &mut y), OK);
}

#[test]
fn bad_values_and_references_are_refused_and_change_nothing() {
    let mut s = initialised("GpcMod", "c", &[], &[]);
    let (w, y) = (vr("GpcMod", "w"), vr("GpcMod", "y"));
    assert_eq!(s.set_real(&[w, y], &[1.0, f64::NAN]), ERROR);
    assert!(last_error(&s).contains("`y` = NaN"), "{}", last_error(&s));
    assert_eq!(s.set_real(&[y], &[f64::INFINITY]), ERROR);
    let mut out = [5.0];
    assert_eq!(s.set_real(&[w], &[0.0]), OK);
    assert_eq!(s.get_real(&[w], &mut out), OK);
    assert_eq!(out[0], 0.0, "the refused call left w alone");
    // Limits may be off (±INF); a horizon may not be zero.
    assert_eq!(
        s.set_real(&[vr("GpcMod", "uMin")], &[f64::NEG_INFINITY]),
        OK
    );
    assert_eq!(s.set_integer(&[vr("GpcMod", "N2")], &[0]), ERROR);
    assert!(last_error(&s).contains("N2"));
    // The table's ranges are the library's: refitWindow ≤ MAX_REFIT_WINDOW,
    // overSaturationLimit and lookaheadRatio fractions.
    let window = vr("GpcMod", "refitWindow");
    let max = gpcmod::order::machine::MAX_REFIT_WINDOW as i32;
    assert_eq!(s.set_integer(&[window], &[max + 1]), ERROR);
    assert!(last_error(&s).contains("refitWindow"), "{}", last_error(&s));
    assert_eq!(s.set_integer(&[window], &[max]), OK);
    assert_eq!(s.set_integer(&[window], &[100]), OK);
    let limit = vr("GpcMod", "overSaturationLimit");
    assert_eq!(s.set_real(&[limit], &[1.5]), ERROR);
    assert!(
        last_error(&s).contains("overSaturationLimit"),
        "{}",
        last_error(&s)
    );
    assert_eq!(s.set_real(&[limit], &[1.0]), OK);
    let ratio = vr("GpcMod", "lookaheadRatio");
    assert_eq!(s.set_real(&[ratio], &[-1e-3]), ERROR);
    assert!(
        last_error(&s).contains("lookaheadRatio"),
        "{}",
        last_error(&s)
    );
    assert_eq!(s.set_real(&[ratio], &[1e-3]), OK);
    let reference = vr("GpcMod", "referenceAmplitude");
    assert_eq!(s.set_real(&[reference], &[-1.0]), ERROR);
    assert!(
        last_error(&s).contains("referenceAmplitude"),
        "{}",
        last_error(&s)
    );
    assert_eq!(s.set_real(&[reference], &[1.0]), OK);
    // An unstable observer polynomial, a false-alarm rate outside (0, 0.5).
    let t_pole = vr("GpcMod", "Tpole");
    assert_eq!(s.set_real(&[t_pole], &[1.0]), ERROR);
    assert!(last_error(&s).contains("Tpole"), "{}", last_error(&s));
    assert_eq!(s.set_integer(&[vr("GpcMod", "Tdegree")], &[5]), ERROR);
    let alarm = vr("GpcMod", "falseAlarm");
    for bad in [0.0, 0.5] {
        assert_eq!(s.set_real(&[alarm], &[bad]), ERROR, "falseAlarm = {bad}");
        let message = last_error(&s);
        assert!(message.contains("falseAlarm"), "{message}");
    }
    let mut got = [0.0];
    assert_eq!(s.get_real(&[alarm], &mut got), OK);
    assert_eq!(got[0], 0.01, "the refused values left falseAlarm alone");
    // Wrong type, unknown reference.
    assert_eq!(s.get_real(&[vr("GpcMod", "order")], &mut out), ERROR);
    assert!(last_error(&s).contains("is Integer, not Real"));
    assert_eq!(s.get_real(&[100_000], &mut out), ERROR);
    // A tunable change that the controller rejects (Nu > N2 − N1 + 1) leaves it unchanged.
    assert_eq!(s.set_integer(&[vr("GpcMod", "Nu")], &[50]), ERROR);
    assert!(last_error(&s).contains("rejected"));
    assert_eq!(s.set_real(&[vr("GpcMod", "lambda")], &[0.5]), OK);
    assert_eq!(s.do_step(0.0, 0.01), OK);
    // Time must match; the step must be positive.
    assert_eq!(s.do_step(0.5, 0.01), ERROR);
    assert!(last_error(&s).contains("currentCommunicationPoint"));
    assert_eq!(s.do_step(0.01, -1.0), ERROR);
    assert_eq!(s.do_step(0.01, 0.01), OK);
}

#[test]
fn parameters_are_checked_against_each_other_at_initialisation() {
    let mut s = lib()
        .instantiate("c", &guid("GpcMod"), None, false)
        .unwrap();
    assert_eq!(s.enter_initialization_mode(), OK);
    assert_eq!(
        s.set_integer(&[vr("GpcMod", "order0"), vr("GpcMod", "orderMin")], &[2, 4]),
        OK
    );
    assert_eq!(s.exit_initialization_mode(), ERROR);
    assert!(last_error(&s).contains("order0"), "{}", last_error(&s));
    assert_eq!(s.set_integer(&[vr("GpcMod", "orderMin")], &[1]), OK);
    // MOD's window fits at orderMax = 2 have no rows for four extra B
    // coefficients; beyond 4 the parameter's own range refuses it.
    assert_eq!(
        s.set_integer(&[vr("GpcMod", "orderMax"), vr("GpcMod", "bExtra")], &[2, 4]),
        OK
    );
    assert_eq!(s.exit_initialization_mode(), ERROR);
    let e = last_error(&s);
    assert!(e.contains("bExtra"), "{e}");
    assert_eq!(s.set_integer(&[vr("GpcMod", "bExtra")], &[5]), ERROR);
    assert!(last_error(&s).contains("bExtra"), "{}", last_error(&s));
    assert_eq!(s.set_integer(&[vr("GpcMod", "bExtra")], &[1]), OK);
    // The dead-time check's level lies in [0, 0.5).
    let level = vr("GpcMod", "delayCheckLevel");
    for bad in [-0.01, 0.5, f64::NAN] {
        assert_eq!(
            s.set_real(&[level], &[bad]),
            ERROR,
            "delayCheckLevel = {bad}"
        );
        let message = last_error(&s);
        assert!(message.contains("delayCheckLevel"), "{message}");
    }
    let mut got = [0.0];
    assert_eq!(s.get_real(&[level], &mut got), OK);
    assert_eq!(
        got[0], 0.01,
        "the refused values left delayCheckLevel alone"
    );
    assert_eq!(s.set_real(&[level], &[0.0]), OK);
    assert_eq!(s.exit_initialization_mode(), OK);

    let mut p = lib()
        .instantiate("p", &guid("FlexibleLink"), None, false)
        .unwrap();
    assert_eq!(p.enter_initialization_mode(), OK);
    assert_eq!(p.set_integer(&[vr("FlexibleLink", "modes")], &[6]), ERROR);
    assert!(last_error(&p).contains("modes"));
    assert_eq!(p.exit_initialization_mode(), OK);
    // Plants advance in whole samples; a refused step changes nothing.
    assert_eq!(p.do_step(0.0, 0.015), ERROR);
    assert!(last_error(&p).contains("multiple of h"));
    assert_eq!(p.do_step(0.0, 0.02), OK);
}

#[test]
fn instantiation_refuses_unknown_models_and_model_exchange() {
    let e = lib()
        .instantiate("x", "{not-a-guid}", None, false)
        .err()
        .unwrap();
    assert!(e[0].2.contains("unknown GUID"), "{e:?}");
    let e = lib()
        .instantiate_as("x", &guid("GpcMod"), None, false, 0)
        .err()
        .unwrap();
    assert!(e[0].2.contains("fmi2CoSimulation"), "{e:?}");
}

#[test]
fn null_pointers_and_unsupported_calls_return_errors() {
    let f = lib().functions();
    let null = std::ptr::null_mut();
    // SAFETY: the functions must tolerate NULL components (what is tested).
    unsafe {
        assert_eq!((f.do_step)(null, 0.0, 0.01, 0), ERROR);
        assert_eq!((f.enter_initialization_mode)(null), ERROR);
        assert_eq!(
            (f.get_real)(null, std::ptr::null(), 0, std::ptr::null_mut()),
            ERROR
        );
        (f.free_instance)(null);
    }
    let mut s = initialised("GpcMod", "c", &[], &[]);
    let c = s.component();
    let vr_u = vr("GpcMod", "u");
    // SAFETY: a valid component with NULL arrays of non-zero length.
    unsafe {
        assert_eq!((f.get_real)(c, &vr_u, 1, std::ptr::null_mut()), ERROR);
        assert_eq!(
            (f.set_real)(c, std::ptr::null(), 1, std::ptr::null()),
            ERROR
        );
        assert_eq!((f.set_fmu_state)(c, std::ptr::null_mut()), ERROR);
        assert_eq!((f.cancel_step)(c), ERROR);
        assert_eq!(
            (f.get_directional_derivative)(
                c,
                std::ptr::null(),
                0,
                std::ptr::null(),
                0,
                std::ptr::null(),
                std::ptr::null_mut()
            ),
            ERROR
        );
        let mut status = 0;
        assert_eq!((f.get_status)(c, 0, &mut status), DISCARD);
        let mut t = -1.0;
        assert_eq!((f.get_real_status)(c, 2, &mut t), OK);
        assert_eq!(t, 0.0);
    }
    assert!(last_error(&s).contains("fmi2GetDirectionalDerivative"));
    // No String variables: an empty request is fine, any reference is not.
    // SAFETY: a valid component; `text` is a writable out-pointer.
    unsafe {
        let mut text: *const std::ffi::c_char = std::ptr::null();
        assert_eq!((f.get_string)(c, std::ptr::null(), 0, &mut text), OK);
        assert_eq!((f.get_string)(c, &vr_u, 1, &mut text), ERROR);
        assert_eq!((f.set_string)(c, &vr_u, 1, &text), ERROR);
    }
    assert!(last_error(&s).contains("fmi2SetString: no String variable"));
    assert_eq!(s.set_debug_logging(true, &["logNoSuchThing"]), ERROR);
    assert_eq!(s.set_debug_logging(true, &["logEvents"]), OK);
}

/// Runs a GpcMod + FlexibleLink loop for `steps` from `k0`, returning u and y_tip.
fn run_loop(c: &mut Slave<'_>, p: &mut Slave<'_>, k0: usize, steps: usize) -> Vec<(f64, f64)> {
    let h = 0.01;
    let (w, y, u) = (vr("GpcMod", "w"), vr("GpcMod", "y"), vr("GpcMod", "u"));
    let (tau, tip) = (vr("FlexibleLink", "tau"), vr("FlexibleLink", "y_tip"));
    let mut out = Vec::with_capacity(steps);
    let (mut yv, mut uv) = ([0.0], [0.0]);
    for k in k0..k0 + steps {
        let t = k as f64 * h;
        assert_eq!(p.get_real(&[tip], &mut yv), OK);
        assert_eq!(
            c.set_real(&[w, y], &[if t < 5.0 { 1.0 } else { -1.0 }, yv[0]]),
            OK
        );
        assert_eq!(c.do_step(t, h), OK);
        assert_eq!(c.get_real(&[u], &mut uv), OK);
        assert_eq!(p.set_real(&[tau], &uv), OK);
        assert_eq!(p.do_step(t, h), OK);
        out.push((uv[0], yv[0]));
    }
    out
}

fn link_pair<'a>() -> (Slave<'a>, Slave<'a>) {
    let s = scenario::find("fig6.4-B").unwrap();
    let setup = cosim_setup(&s.config).unwrap();
    let spec = gpc_mod::spec();
    let of_type = |ty: &str| -> Vec<(&str, f64)> {
        setup.instances[0]
            .parameters
            .iter()
            .filter(|(n, _)| spec.variables[spec.vr(n) as usize].ty.access() == ty)
            .map(|(n, v)| (n.as_str(), *v))
            .collect()
    };
    let reals = of_type("Real");
    let ints: Vec<(&str, i32)> = of_type("Integer")
        .into_iter()
        .map(|(n, v)| (n, v as i32))
        .collect();
    let c = initialised("GpcMod", "controller", &reals, &ints);
    let p = initialised("FlexibleLink", "plant", &[], &[]);
    (c, p)
}

#[test]
fn states_round_trip_bit_for_bit_through_get_set_and_serialization() {
    let (mut c, mut p) = link_pair();
    // Saved at 0.5 s: MOD's 2 → 4 change at 0.57 s then re-estimates from the
    // recent data that the state must carry.
    run_loop(&mut c, &mut p, 0, 50);
    let (sc, sp) = (c.get_state().unwrap(), p.get_state().unwrap());
    let (bc, bp) = (c.serialize(&sc).unwrap(), p.serialize(&sp).unwrap());
    let first = run_loop(&mut c, &mut p, 50, 400);
    // Roll back and resume.
    assert_eq!(c.set_state(&sc), OK);
    assert_eq!(p.set_state(&sp), OK);
    let again = run_loop(&mut c, &mut p, 50, 400);
    assert_eq!(first, again);
    // Into fresh instances, from bytes.
    let (mut c2, mut p2) = (
        lib()
            .instantiate("c2", &guid("GpcMod"), None, false)
            .unwrap(),
        lib()
            .instantiate("p2", &guid("FlexibleLink"), None, false)
            .unwrap(),
    );
    let (dc, dp) = (c2.deserialize(&bc).unwrap(), p2.deserialize(&bp).unwrap());
    assert_eq!(c2.set_state(&dc), OK);
    assert_eq!(p2.set_state(&dp), OK);
    let restored = run_loop(&mut c2, &mut p2, 50, 400);
    assert_eq!(first, restored);
    // A state of one model does not fit another; corrupted bytes are refused.
    assert_eq!(c2.deserialize(&bp).err(), Some(ERROR));
    assert_eq!(c2.deserialize(&bc[..bc.len() - 3]).err(), Some(ERROR));
    for (s, st) in [(&mut c, sc), (&mut p, sp), (&mut c2, dc), (&mut p2, dp)] {
        assert_eq!(s.free_state(st), OK);
    }
}

#[test]
fn reset_really_resets() {
    let (mut c, mut p) = link_pair();
    let first = run_loop(&mut c, &mut p, 0, 200);
    for s in [&mut c, &mut p] {
        assert_eq!(s.reset(), OK);
    }
    // After a reset the parameters are back at their start values.
    let mut order = [0];
    assert_eq!(c.enter_initialization_mode(), OK);
    assert_eq!(c.get_integer(&[vr("GpcMod", "order0")], &mut order), OK);
    assert_eq!(order[0], 2);
    drop((c, p));
    let (mut c, mut p) = link_pair();
    assert_eq!(run_loop(&mut c, &mut p, 0, 200), first);
}

#[test]
fn thirty_two_instances_on_four_threads_match_serial_runs() {
    let serial: Vec<Vec<(f64, f64)>> = (0..32)
        .map(|_| {
            let (mut c, mut p) = link_pair();
            run_loop(&mut c, &mut p, 0, 150)
        })
        .collect();
    let pairs: Vec<(Slave<'static>, Slave<'static>)> = (0..32).map(|_| link_pair()).collect();
    let mut chunks: Vec<Vec<(Slave<'static>, Slave<'static>)>> =
        vec![vec![], vec![], vec![], vec![]];
    for (i, pair) in pairs.into_iter().enumerate() {
        chunks[i % 4].push(pair);
    }
    let results: Vec<Vec<Vec<(f64, f64)>>> = std::thread::scope(|scope| {
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|mut chunk| {
                scope.spawn(move || {
                    // Interleave the instances of this thread step by step.
                    let mut traces = vec![vec![]; chunk.len()];
                    for block in 0..3 {
                        for (i, (c, p)) in chunk.iter_mut().enumerate() {
                            traces[i].extend(run_loop(c, p, block * 50, 50));
                        }
                    }
                    traces
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (t, traces) in results.iter().enumerate() {
        for (j, trace) in traces.iter().enumerate() {
            assert_eq!(trace, &serial[t + 4 * j], "thread {t}, instance {j}");
        }
    }
}

#[test]
fn every_model_description_matches_its_table_and_guid() {
    for k in &KINDS {
        let spec = (k.spec)();
        let xml = gpcmod::fmi::description::model_description(spec);
        assert!(xml.contains(&format!("guid=\"{}\"", spec.guid)));
        for (i, v) in spec.variables.iter().enumerate() {
            assert!(
                xml.contains(&format!("name=\"{}\" valueReference=\"{i}\"", v.name)),
                "{}",
                v.name
            );
        }
        let outputs = spec
            .variables
            .iter()
            .filter(|v| v.causality == gpcmod::fmi::variables::Causality::Output)
            .count();
        assert_eq!(xml.matches("<Unknown index=").count(), 2 * outputs);
        assert!(xml.contains("canBeInstantiatedOnlyOncePerProcess=\"false\""));
        assert!(xml.contains("canSerializeFMUstate=\"true\""));
    }
}

#[test]
fn order_changes_are_logged_as_events_only_when_asked() {
    let (mut c, mut p) = link_pair();
    run_loop(&mut c, &mut p, 0, 300);
    assert!(
        c.messages().iter().all(|m| m.1 != "logEvents"),
        "logging is off"
    );
    let (mut c, mut p) = link_pair();
    assert_eq!(c.set_debug_logging(true, &["logEvents"]), OK);
    run_loop(&mut c, &mut p, 0, 300);
    let events: Vec<String> = c
        .messages()
        .into_iter()
        .filter(|m| m.1 == "logEvents")
        .map(|m| m.2)
        .collect();
    assert!(events.iter().any(|e| e.contains("order 4 →")), "{events:?}");
    // fig6.4-B's prior check, interrupted by MOD's 4 → 2 with a longer dead
    // time favoured, hands over to an extended B until the first look-ahead.
    for change in [
        "B's extra coefficients 0 → 1",
        "B's extra coefficients 1 → 0",
    ] {
        assert!(
            events.iter().any(|e| e.contains(change)),
            "{change}: {events:?}"
        );
    }
}

#[test]
fn calls_are_traced_in_log_calls_only_when_that_category_is_on() {
    let (mut c, mut p) = link_pair();
    assert_eq!(c.set_debug_logging(true, &["logEvents"]), OK);
    run_loop(&mut c, &mut p, 0, 5);
    assert!(c.messages().iter().all(|m| m.1 != "logCalls"));
    assert_eq!(c.set_debug_logging(true, &["logCalls"]), OK);
    run_loop(&mut c, &mut p, 5, 2);
    let calls: Vec<String> = c
        .messages()
        .into_iter()
        .filter(|m| m.1 == "logCalls")
        .map(|m| m.2)
        .collect();
    assert_eq!(
        calls,
        [
            "fmi2SetReal",
            "fmi2DoStep",
            "fmi2GetReal",
            "fmi2SetReal",
            "fmi2DoStep",
            "fmi2GetReal"
        ]
    );
    assert_eq!(c.set_debug_logging(false, &[]), OK);
    // That call itself was still traced.
    assert_eq!(
        c.messages().last().map(|m| m.2.as_str()),
        Some("fmi2SetDebugLogging")
    );
    run_loop(&mut c, &mut p, 7, 2);
    assert!(c.messages().is_empty());
}

#[test]
fn the_runs_measurement_noise_goes_through_the_plant_fmus_sample_for_sample() {
    let noisy = [
        ("noise.std", "1e-3"),
        ("noise.relative", "true"),
        ("noise.seed", "4"),
        ("noise.pole", "0.9"),
    ];
    for (name, algorithm) in [
        ("fig6.4-B", Algorithm::GaussSeidel),
        ("fig6.12-A", Algorithm::Jacobi),
        ("fig6.18-A", Algorithm::GaussSeidel),
        ("fig6.18-A", Algorithm::Jacobi),
    ] {
        let mut s = scenario::find(name).unwrap();
        s.config.exchange = algorithm.exchange();
        let quiet = simulate(&s.config).unwrap();
        for (key, value) in noisy {
            gpcmod::params::set(&mut s.config, key, value).unwrap();
        }
        let fmu = equals_native(name, &mut s.config, algorithm);
        // The loop the FMUs ran is the noisy one, not the quiet one.
        assert!(
            master::max_deviation(&fmu, &quiet.records) > 1e-5,
            "{name} {algorithm:?}: no noise reached the controller"
        );
    }
}

#[test]
fn a_noisy_plants_state_round_trips_with_its_noise_stream() {
    let noise = [("noiseStd", 1e-3), ("noisePole", 0.5)];
    let (mut c, _) = link_pair();
    let mut p = initialised("FlexibleLink", "plant", &noise, &[("noiseSeed", 5)]);
    run_loop(&mut c, &mut p, 0, 50);
    let (sc, sp) = (c.get_state().unwrap(), p.get_state().unwrap());
    let bp = p.serialize(&sp).unwrap();
    let first = run_loop(&mut c, &mut p, 50, 300);
    assert_eq!(c.set_state(&sc), OK);
    assert_eq!(p.set_state(&sp), OK);
    assert_eq!(run_loop(&mut c, &mut p, 50, 300), first);
    // From bytes (which carry the parameters, the seed among them).
    assert_eq!(c.set_state(&sc), OK);
    let mut p2 = initialised("FlexibleLink", "p2", &noise, &[("noiseSeed", 5)]);
    let dp = p2.deserialize(&bp).unwrap();
    assert_eq!(p2.set_state(&dp), OK);
    assert_eq!(run_loop(&mut c, &mut p2, 50, 300), first);
    for (s, st) in [(&mut c, sc), (&mut p, sp), (&mut p2, dp)] {
        assert_eq!(s.free_state(st), OK);
    }
}

#[test]
fn bad_sensor_noise_is_refused_by_name() {
    let mut p = lib()
        .instantiate("p", &guid("HydraulicArm"), None, false)
        .unwrap();
    assert_eq!(p.setup_experiment(0.0, None), OK);
    assert_eq!(p.enter_initialization_mode(), OK);
    for (name, v) in [
        ("noisePole", 1.0),
        ("noiseStd1", -1e-3),
        ("noiseStd2", f64::NAN),
    ] {
        assert_eq!(
            p.set_real(&[vr("HydraulicArm", name)], &[v]),
            ERROR,
            "{name}"
        );
        assert!(last_error(&p).contains(name), "{name}: {}", last_error(&p));
    }
    assert_eq!(
        p.set_integer(&[vr("HydraulicArm", "noiseSeed")], &[-1]),
        ERROR
    );
    assert!(last_error(&p).contains("noiseSeed"), "{}", last_error(&p));
    assert_eq!(
        p.exit_initialization_mode(),
        OK,
        "the refused values changed nothing"
    );
}

#[test]
fn every_robustness_condition_runs_through_the_fmus_as_natively() {
    // The matrix's conditions (cold start, the master's extra sample, plant
    // dead time, amplitudes, white and coloured noise, the load step) on
    // one link and one arm scenario, each through the FMUs under the master
    // whose exchange the condition asks for.
    use gpcmod::sim::robustness::conditions;
    use gpcmod::sim::Exchange;
    let mut ran = Vec::new();
    for condition in conditions() {
        for name in ["fig6.12-A", "fig6.18-A"] {
            let scenario = scenario::find(name).unwrap();
            if !condition.applies_to(&scenario) {
                continue;
            }
            let seed = condition.seeds.first().copied();
            let mut config = condition.configure(&scenario, seed).unwrap();
            let algorithm = match config.exchange {
                Exchange::Immediate => Algorithm::GaussSeidel,
                Exchange::Delayed => Algorithm::Jacobi,
            };
            equals_native(
                &format!("{name} under {}", condition.name),
                &mut config,
                algorithm,
            );
            ran.push((condition.name, name));
        }
    }
    // Every condition ran on the arm, all but the arm's own on the link.
    assert!(ran.len() >= 2 * conditions().len() - 2, "{ran:?}");
    assert!(ran.contains(&("load-step", "fig6.18-A")), "{ran:?}");
}

/// `delayInUse` shows the dead time the prior's check found behind a
/// step-all-then-exchange master's extra sample, and `noiseLevel` MOD's
/// estimate of the plant FMU's sensor noise.
#[test]
fn the_diagnostic_outputs_show_the_dead_time_and_noise_the_controller_found() {
    let h = 0.01;
    let (w, y, u) = (vr("GpcMod", "w"), vr("GpcMod", "y"), vr("GpcMod", "u"));
    let (tau, tip) = (vr("FlexibleLink", "tau"), vr("FlexibleLink", "y_tip"));
    let (delay, level) = (vr("GpcMod", "delayInUse"), vr("GpcMod", "noiseLevel"));
    // Jacobi (both read the other's output of the last step, then step) or
    // Gauss-Seidel; the controller's dead time and noise level at the end.
    let run = |jacobi: bool, noise: f64| -> (i32, f64) {
        let (mut c, _) = link_pair();
        let mut p = initialised("FlexibleLink", "plant", &[("noiseStd", noise)], &[]);
        let (mut d, mut sigma) = ([-1], [-1.0]);
        assert_eq!(c.get_integer(&[delay], &mut d), OK);
        assert_eq!(c.get_real(&[level], &mut sigma), OK);
        assert_eq!((d[0], sigma[0]), (0, 0.0), "before the first sample");
        let (mut yv, mut uv) = ([0.0], [0.0]);
        for k in 0..200 {
            let t = k as f64 * h;
            assert_eq!(p.get_real(&[tip], &mut yv), OK);
            assert_eq!(c.set_real(&[w, y], &[1.0, yv[0]]), OK);
            if jacobi {
                assert_eq!(p.set_real(&[tau], &uv), OK);
            }
            assert_eq!(c.do_step(t, h), OK);
            assert_eq!(c.get_real(&[u], &mut uv), OK);
            if !jacobi {
                assert_eq!(p.set_real(&[tau], &uv), OK);
            }
            assert_eq!(p.do_step(t, h), OK);
        }
        assert_eq!(c.get_integer(&[delay], &mut d), OK);
        assert_eq!(c.get_real(&[level], &mut sigma), OK);
        (d[0], sigma[0])
    };
    assert_eq!(run(false, 0.0).0, 0);
    assert_eq!(run(true, 0.0).0, 1, "the master's extra sample");
    let (_, sigma) = run(false, 1e-3);
    assert!(
        (0.5e-3..3e-3).contains(&sigma),
        "MOD's noise level {sigma} for a sensor noise of 1e-3"
    );
}
