//! The FMI 3.0 ABI over the C interface: every function exported, the same
//! loop as FMI 2 bit for bit, `theta0` as an array, and misuse (wrong
//! state, wrong nValues, NaN, unknown references, missing capabilities)
//! refused with fmi3Error and a message, the instance left usable.

mod fmu_common;

use fmu_common::{guid, initialised, vr, ERROR, OK};
use gpcmod::fmi::ffi::import3::{Library3, Slave3};
use gpcmod::fmi::master;
use gpcmod::fmi::models;
use gpcmod::fmi::variables::FMI3_TIME_VR;
use std::sync::OnceLock;

fn lib3() -> &'static Library3 {
    static LIB: OnceLock<Library3> = OnceLock::new();
    LIB.get_or_init(|| {
        let path = master::find_fresh_library().unwrap_or_else(|e| panic!("{e}"));
        Library3::load(&path).expect("all 75 FMI 3 functions are exported")
    })
}

fn token(model: &str) -> String {
    (models::by_identifier(model).unwrap().spec)()
        .token3
        .clone()
}

fn instance(model: &str) -> Slave3<'static> {
    lib3().instantiate("i", &token(model), false).unwrap()
}

/// `$call` returns fmi3Error and logs an error naming `$what`.
macro_rules! refused {
    ($s:ident, $call:expr, $what:expr) => {{
        let status = $call;
        refused_with(&$s, status, $what)
    }};
}

/// The last message logged, which must be an error naming `what`.
fn refused_with(s: &Slave3<'_>, status: i32, what: &str) {
    assert_eq!(status, ERROR);
    let msgs = s.messages();
    let (level, _, text) = msgs.last().expect("a message is logged");
    assert_eq!(*level, ERROR);
    assert!(text.contains(what), "{text:?} should name {what:?}");
}

const THETA0_LEN: usize = 32;

#[test]
fn the_loop_through_fmi3_equals_the_loop_through_fmi2_bit_for_bit() {
    let (h, steps) = (0.01, 400);
    let mut c2 = initialised("GpcMod", "c2", &[("h", h)], &[("order0", 4)]);
    let mut p2 = initialised("FlexibleLink", "p2", &[], &[("modes", 1)]);
    let mut c3 = instance("GpcMod");
    let mut p3 = instance("FlexibleLink");
    assert_eq!(c3.enter_initialization_mode(0.0, None), OK);
    assert_eq!(c3.set_float64(&[vr("GpcMod", "h")], &[h]), OK);
    assert_eq!(c3.set_int32(&[vr("GpcMod", "order0")], &[4]), OK);
    assert_eq!(c3.exit_initialization_mode(), OK, "{:?}", c3.messages());
    assert_eq!(p3.enter_initialization_mode(0.0, None), OK);
    assert_eq!(p3.set_int32(&[vr("FlexibleLink", "modes")], &[1]), OK);
    assert_eq!(p3.exit_initialization_mode(), OK);
    let (w, y, u) = (vr("GpcMod", "w"), vr("GpcMod", "y"), vr("GpcMod", "u"));
    let (tau, tip) = (vr("FlexibleLink", "tau"), vr("FlexibleLink", "y_tip"));
    let (mut a, mut b) = ([0.0], [0.0]);
    for k in 0..steps {
        let t = k as f64 * h;
        let setpoint = if k < steps / 2 { 1.0 } else { -1.0 };
        assert_eq!(p2.get_real(&[tip], &mut a), OK);
        assert_eq!(p3.get_float64(&[tip], &mut b), OK);
        assert_eq!(a[0].to_bits(), b[0].to_bits(), "y at step {k}");
        assert_eq!(c2.set_real(&[w, y], &[setpoint, a[0]]), OK);
        assert_eq!(c3.set_float64(&[w, y], &[setpoint, b[0]]), OK);
        assert_eq!(c2.do_step(t, h), OK);
        assert_eq!(c3.do_step(t, h), (OK, t + h));
        assert_eq!(c2.get_real(&[u], &mut a), OK);
        assert_eq!(c3.get_float64(&[u], &mut b), OK);
        assert_eq!(a[0].to_bits(), b[0].to_bits(), "u at step {k}");
        assert_eq!(p2.set_real(&[tau], &a), OK);
        assert_eq!(p3.set_float64(&[tau], &b), OK);
        assert_eq!(p2.do_step(t, h), OK);
        assert_eq!(p3.do_step(t, h).0, OK);
    }
    let mut time = [0.0];
    assert_eq!(c3.get_float64(&[FMI3_TIME_VR], &mut time), OK);
    assert_eq!(time[0], steps as f64 * h);
}

#[test]
fn theta0_is_one_array_of_32_values() {
    let theta0 = vr("GpcMod", "theta0[1]");
    let mut s = instance("GpcMod");
    assert_eq!(s.enter_initialization_mode(0.0, None), OK);
    let values: Vec<f64> = (1..=THETA0_LEN).map(|i| i as f64 * 0.01).collect();
    assert_eq!(s.set_float64(&[theta0], &values), OK);
    let mut back = vec![0.0; THETA0_LEN + 1];
    let h = vr("GpcMod", "h");
    // An array and a scalar in one call: nValues counts the elements.
    assert_eq!(s.get_float64(&[theta0, h], &mut back), OK);
    assert_eq!(&back[..THETA0_LEN], &values[..]);
    assert_eq!(back[THETA0_LEN], 0.01);

    // nValues other than the elements' count, or an element's own
    // reference: refused, the array unchanged.
    refused!(s, s_set(&mut s, theta0, &values[..31]), "nValues = 31");
    let mut extra = values.clone();
    extra.push(0.0);
    refused!(s, s_set(&mut s, theta0, &extra), "nValues = 33");
    refused!(
        s,
        s_set(&mut s, theta0 + 1, &[1.0]),
        "no variable with value reference"
    );
    let mut again = vec![0.0; THETA0_LEN];
    assert_eq!(s.get_float64(&[theta0], &mut again), OK);
    assert_eq!(again, values);
    // A NaN in the array: all or nothing.
    let mut bad = values.clone();
    bad[7] = f64::NAN;
    refused!(s, s_set(&mut s, theta0, &bad), "theta0[8]");
    assert_eq!(s.get_float64(&[theta0], &mut again), OK);
    assert_eq!(again, values);
}

fn s_set(s: &mut Slave3<'_>, vr: u32, values: &[f64]) -> i32 {
    s.set_float64(&[vr], values)
}

#[test]
fn misuse_is_refused_and_leaves_the_instance_usable() {
    let mut s = instance("FlexibleLink");
    // Wrong state.
    refused!(
        s,
        s.do_step(0.0, 0.01).0,
        "fmi3DoStep is not allowed in state Instantiated"
    );
    refused!(
        s,
        s.exit_initialization_mode(),
        "fmi3ExitInitializationMode"
    );
    assert_eq!(s.enter_initialization_mode(0.0, Some(1.0)), OK);
    refused!(s, s.terminate(), "fmi3Terminate is not allowed");
    // Unknown references, types it has no variable of, time.
    let mut out = [0.0];
    refused!(s, s.get_float64(&[9999], &mut out), "9999");
    refused!(
        s,
        s.set_float64(&[FMI3_TIME_VR], &[1.0]),
        "independent variable"
    );
    let mut bytes = [0u8];
    refused!(s, s.get_uint8(&[0], &mut bytes), "no UInt8 variable");
    assert_eq!(s.get_uint8(&[], &mut []), OK);
    refused!(
        s,
        s.set_float64(&[vr("FlexibleLink", "modes")], &[1.0]),
        "is Int32, not Float64"
    );
    assert_eq!(s.exit_initialization_mode(), OK);
    // NaN on an input while stepping, a fixed parameter, event mode.
    let tau = vr("FlexibleLink", "tau");
    refused!(s, s.set_float64(&[tau], &[f64::NAN]), "tau");
    refused!(
        s,
        s.set_int32(&[vr("FlexibleLink", "modes")], &[2]),
        "fixed parameter"
    );
    refused!(s, s.enter_event_mode(), "hasEventMode = false");
    refused!(s, s.do_step(0.0, 2.0).0, "past stopTime");
    // Still usable: a step, and its state saved, serialized and restored.
    assert_eq!(s.set_float64(&[tau], &[0.5]), OK);
    assert_eq!(s.do_step(0.0, 0.01), (OK, 0.01));
    let state = s.get_state().unwrap();
    let blob = s.serialize(&state).unwrap();
    let tip = vr("FlexibleLink", "y_tip");
    let mut before = [0.0];
    assert_eq!(s.do_step(0.01, 0.01).0, OK);
    assert_eq!(s.get_float64(&[tip], &mut before), OK);
    let restored = s.deserialize(&blob).unwrap();
    assert_eq!(s.set_state(&restored), OK);
    let mut after = [0.0];
    assert_eq!(s.do_step(0.01, 0.01).0, OK);
    assert_eq!(s.get_float64(&[tip], &mut after), OK);
    assert_eq!(before[0].to_bits(), after[0].to_bits());
    assert_eq!(s.free_state(state), OK);
    assert_eq!(s.free_state(restored), OK);
    // A state of the FMI 2 ABI is another model's as far as FMI 3 goes.
    let mut fmi2 = initialised("FlexibleLink", "f2", &[], &[]);
    let state2 = fmi2.get_state().unwrap();
    let blob2 = fmi2.serialize(&state2).unwrap();
    refused!(
        s,
        s.deserialize(&blob2).unwrap_err(),
        "fmi3DeserializeFMUState"
    );
    assert_eq!(s.reset(), OK);
    assert_eq!(s.enter_initialization_mode(0.0, None), OK);
    assert_eq!(s.exit_initialization_mode(), OK);
}

#[test]
fn instantiation_needs_the_fmi3_token_and_no_event_mode() {
    let Err(msgs) = lib3().instantiate("i", &guid("GpcMod"), false) else {
        panic!("the FMI 2 GUID is not an FMI 3 token");
    };
    assert!(
        msgs.iter()
            .any(|(_, _, m)| m.contains("unknown instantiationToken")),
        "{msgs:?}"
    );
    assert!(lib3().instantiate("", &token("GpcMod"), false).is_err());
    assert!(lib3()
        .instantiate("ok", &token("HydraulicArm"), true)
        .is_ok());
}
