//! The exported FMI 3.0 functions: all 75 a Co-Simulation library is
//! looked up for (fmpy resolves every one when it loads an FMU). They are
//! one more ABI over the same [`Instance`] as [`super::export`]: the same
//! state table, variable checks, models and state blobs, with FMI 3's types
//! (C `bool`, `nValues` for arrays) converted here. The Model Exchange,
//! Scheduled Execution, event, clock and derivative functions return
//! fmi3Error (or NULL) with a message saying why.

use super::export::{
    clear_upper_vector_state, deserialize_state, free_state, get_state, serialize_state,
    serialized_size, set_debug_logging, set_state, slice, slice_mut, string_arg, with, Component,
    ComponentBox, FmuStatePtr,
};
use crate::fmi::instance::{Api, Instance, Logger, Status};
use crate::fmi::machine::Call;
use std::ffi::{c_char, c_int, c_void, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

type Fmi3Status = c_int;
/// `fmi3Boolean` is C `bool`; read as a byte, so that a master's value
/// other than 0 or 1 is `true`, not undefined behaviour.
type Fmi3Bool = u8;

/// `fmi3LogMessageCallback`.
pub type LogMessageCallback =
    unsafe extern "C" fn(*mut c_void, Fmi3Status, *const c_char, *const c_char);

/// The master's `logMessage` with its instance environment.
struct MasterLog {
    callback: Option<LogMessageCallback>,
    environment: *mut c_void,
}

// SAFETY: the environment pointer is only handed back to the master's own
// callback; FMI 3 makes the master responsible for it staying valid for the
// instance's lifetime, whichever thread calls the instance.
unsafe impl Send for MasterLog {}

impl MasterLog {
    fn log(&self, status: Status, category: &str, msg: &str) {
        let Some(callback) = self.callback else {
            return;
        };
        let clean = |s: &str| CString::new(s.replace('\0', " ")).unwrap_or_default();
        let (cat, text) = (clean(category), clean(msg));
        // SAFETY: both strings are NUL-terminated and outlive the call; the
        // callback and environment come from the master (FMI 3.0, 2.3.1).
        unsafe {
            callback(
                self.environment,
                status as c_int,
                cat.as_ptr(),
                text.as_ptr(),
            )
        }
    }
}

/// `fmi3GetVersion`.
#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

/// An instantiation this library does not offer: logged, NULL returned.
fn refuse_instantiation(
    callback: Option<LogMessageCallback>,
    environment: *mut c_void,
    function: &str,
    interface: &str,
) -> Component {
    let log = MasterLog {
        callback,
        environment,
    };
    let _ = catch_unwind(AssertUnwindSafe(|| {
        log.log(
            Status::Error,
            "logStatusError",
            &format!("{function}: these FMUs provide Co-Simulation only, not {interface}"),
        )
    }));
    std::ptr::null_mut()
}

/// `fmi3InstantiateModelExchange`: not provided (Co-Simulation only).
#[no_mangle]
pub extern "C" fn fmi3InstantiateModelExchange(
    _instance_name: *const c_char,
    _token: *const c_char,
    _resource_path: *const c_char,
    _visible: Fmi3Bool,
    _logging_on: Fmi3Bool,
    environment: *mut c_void,
    log_message: Option<LogMessageCallback>,
) -> Component {
    refuse_instantiation(
        log_message,
        environment,
        "fmi3InstantiateModelExchange",
        "Model Exchange",
    )
}

/// `fmi3InstantiateScheduledExecution`: not provided (Co-Simulation only).
#[no_mangle]
pub extern "C" fn fmi3InstantiateScheduledExecution(
    _instance_name: *const c_char,
    _token: *const c_char,
    _resource_path: *const c_char,
    _visible: Fmi3Bool,
    _logging_on: Fmi3Bool,
    environment: *mut c_void,
    log_message: Option<LogMessageCallback>,
    _clock_update: *const c_void,
    _lock_preemption: *const c_void,
    _unlock_preemption: *const c_void,
) -> Component {
    refuse_instantiation(
        log_message,
        environment,
        "fmi3InstantiateScheduledExecution",
        "Scheduled Execution",
    )
}

/// `fmi3InstantiateCoSimulation`: the model is chosen by instantiation
/// token. Event mode, early return and intermediate variables are not
/// offered (the description says so), so asking for them is refused.
#[no_mangle]
pub extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: *const c_char,
    token: *const c_char,
    resource_path: *const c_char,
    _visible: Fmi3Bool,
    logging_on: Fmi3Bool,
    event_mode_used: Fmi3Bool,
    _early_return_allowed: Fmi3Bool,
    _required_intermediate_variables: *const u32,
    n_required_intermediate_variables: usize,
    environment: *mut c_void,
    log_message: Option<LogMessageCallback>,
    _intermediate_update: *const c_void,
) -> Component {
    let result = catch_unwind(|| {
        let log = MasterLog {
            callback: log_message,
            environment,
        };
        let fail = |msg: &str| {
            log.log(
                Status::Error,
                "logStatusError",
                &format!("fmi3InstantiateCoSimulation: {msg}"),
            );
            std::ptr::null_mut()
        };
        let name = string_arg(instance_name).unwrap_or("").to_string();
        if name.is_empty() {
            return fail("instanceName is NULL or empty");
        }
        let Some(token) = string_arg(token) else {
            return fail("instantiationToken is NULL");
        };
        if event_mode_used != 0 {
            return fail(
                "eventModeUsed = true, but these FMUs have no event mode (hasEventMode = false)",
            );
        }
        if n_required_intermediate_variables != 0 {
            return fail("requiredIntermediateVariables given, but these FMUs provide no intermediate update");
        }
        let inner = MasterLog {
            callback: log_message,
            environment,
        };
        let logger: Logger = Box::new(move |s, c, m| inner.log(s, c, m));
        let resources = string_arg(resource_path).map(std::path::PathBuf::from);
        match Instance::instantiate(Api::Fmi3, &name, token, resources, logging_on != 0, logger) {
            Some(inst) => Box::into_raw(Box::new(ComponentBox {
                inst,
                fatal_logger: Box::new(move |s, c, m| log.log(s, c, m)),
            })) as Component,
            None => std::ptr::null_mut(),
        }
    });
    clear_upper_vector_state();
    result.unwrap_or(std::ptr::null_mut())
}

/// `fmi3FreeInstance`.
#[no_mangle]
pub extern "C" fn fmi3FreeInstance(c: Component) {
    super::export::fmi2FreeInstance(c)
}

/// `fmi3SetDebugLogging`.
#[no_mangle]
pub extern "C" fn fmi3SetDebugLogging(
    c: Component,
    logging_on: Fmi3Bool,
    n: usize,
    categories: *const *const c_char,
) -> Fmi3Status {
    set_debug_logging(c, "fmi3SetDebugLogging", logging_on != 0, n, categories)
}

/// `fmi3EnterInitializationMode`: sets the experiment's times (the
/// tolerance is not used: fixed-step models).
#[no_mangle]
pub extern "C" fn fmi3EnterInitializationMode(
    c: Component,
    _tolerance_defined: Fmi3Bool,
    _tolerance: f64,
    start: f64,
    stop_defined: Fmi3Bool,
    stop: f64,
) -> Fmi3Status {
    with(c, "fmi3EnterInitializationMode", |inst| {
        inst.enter_initialization_mode_at(start, (stop_defined != 0).then_some(stop))
    })
}

/// `fmi3ExitInitializationMode`: builds the model; Step Mode follows.
#[no_mangle]
pub extern "C" fn fmi3ExitInitializationMode(c: Component) -> Fmi3Status {
    with(c, "fmi3ExitInitializationMode", |inst| {
        inst.exit_initialization_mode()
    })
}

/// `fmi3Terminate`.
#[no_mangle]
pub extern "C" fn fmi3Terminate(c: Component) -> Fmi3Status {
    with(c, "fmi3Terminate", |inst| inst.terminate())
}

/// `fmi3Reset`.
#[no_mangle]
pub extern "C" fn fmi3Reset(c: Component) -> Fmi3Status {
    with(c, "fmi3Reset", |inst| inst.reset())
}

/// `fmi3DoStep`: never asks for event handling, never returns early;
/// `lastSuccessfulTime` is the time reached.
#[no_mangle]
pub extern "C" fn fmi3DoStep(
    c: Component,
    t: f64,
    h: f64,
    _no_set_prior: Fmi3Bool,
    event_handling_needed: *mut Fmi3Bool,
    terminate_simulation: *mut Fmi3Bool,
    early_return: *mut Fmi3Bool,
    last_successful_time: *mut f64,
) -> Fmi3Status {
    with(c, "fmi3DoStep", |inst| {
        let status = inst.do_step(t, h);
        for flag in [event_handling_needed, terminate_simulation, early_return] {
            if let Some(out) = slice_mut(flag, usize::from(!flag.is_null())) {
                out.fill(0);
            }
        }
        if let Some(out) = slice_mut(
            last_successful_time,
            usize::from(!last_successful_time.is_null()),
        ) {
            out.fill(inst.time());
        }
        status
    })
}

/// `fmi3GetFloat64`: scalars and the elements of arrays, `nValues` in all.
/// Float64 is the type a master moves every step (w, y, u), so it passes
/// the master's array through without the copy `get_converted` makes.
#[no_mangle]
pub extern "C" fn fmi3GetFloat64(
    c: Component,
    vr: *const u32,
    nvr: usize,
    values: *mut f64,
    n_values: usize,
) -> Fmi3Status {
    with(c, "fmi3GetFloat64", |inst| {
        let (Some(vrs), Some(out)) = (slice(vr, nvr), slice_mut(values, n_values)) else {
            return inst.error(format!(
                "fmi3GetFloat64: valueReferences or values is NULL with nvr = {nvr}, nValues = {n_values}"
            ));
        };
        inst.get_fmi3("Float64", vrs, out)
    })
}

/// `fmi3SetFloat64`.
#[no_mangle]
pub extern "C" fn fmi3SetFloat64(
    c: Component,
    vr: *const u32,
    nvr: usize,
    values: *const f64,
    n_values: usize,
) -> Fmi3Status {
    with(c, "fmi3SetFloat64", |inst| {
        let (Some(vrs), Some(vals)) = (slice(vr, nvr), slice(values, n_values)) else {
            return inst.error(format!(
                "fmi3SetFloat64: valueReferences or values is NULL with nvr = {nvr}, nValues = {n_values}"
            ));
        };
        inst.set_fmi3("Float64", vrs, vals)
    })
}

/// A getter of a type held as f64 in the table, converted by `conv`.
fn get_converted<T>(
    c: Component,
    function: &'static str,
    access: &'static str,
    (vr, nvr): (*const u32, usize),
    (values, n_values): (*mut T, usize),
    conv: fn(f64) -> T,
) -> Fmi3Status {
    with(c, function, |inst| {
        let (Some(vrs), Some(out)) = (slice(vr, nvr), slice_mut(values, n_values)) else {
            return inst.error(format!(
                "{function}: valueReferences or values is NULL with nvr = {nvr}, nValues = {n_values}"
            ));
        };
        let mut tmp = vec![0.0; n_values];
        let s = inst.get_fmi3(access, vrs, &mut tmp);
        if s == Status::Ok {
            for (o, v) in out.iter_mut().zip(tmp) {
                *o = conv(v);
            }
        }
        s
    })
}

/// A setter of a type held as f64 in the table, converted by `conv`.
fn set_converted<T: Copy>(
    c: Component,
    function: &'static str,
    access: &'static str,
    (vr, nvr): (*const u32, usize),
    (values, n_values): (*const T, usize),
    conv: fn(T) -> f64,
) -> Fmi3Status {
    with(c, function, |inst| {
        let (Some(vrs), Some(vals)) = (slice(vr, nvr), slice(values, n_values)) else {
            return inst.error(format!(
                "{function}: valueReferences or values is NULL with nvr = {nvr}, nValues = {n_values}"
            ));
        };
        let tmp: Vec<f64> = vals.iter().map(|v| conv(*v)).collect();
        inst.set_fmi3(access, vrs, &tmp)
    })
}

/// `fmi3GetInt32` (counts and choices).
#[no_mangle]
pub extern "C" fn fmi3GetInt32(
    c: Component,
    vr: *const u32,
    nvr: usize,
    values: *mut i32,
    n_values: usize,
) -> Fmi3Status {
    get_converted(
        c,
        "fmi3GetInt32",
        "Int32",
        (vr, nvr),
        (values, n_values),
        |v| v as i32,
    )
}

/// `fmi3SetInt32`.
#[no_mangle]
pub extern "C" fn fmi3SetInt32(
    c: Component,
    vr: *const u32,
    nvr: usize,
    values: *const i32,
    n_values: usize,
) -> Fmi3Status {
    set_converted(
        c,
        "fmi3SetInt32",
        "Int32",
        (vr, nvr),
        (values, n_values),
        f64::from,
    )
}

/// `fmi3GetInt64` (the enumerations).
#[no_mangle]
pub extern "C" fn fmi3GetInt64(
    c: Component,
    vr: *const u32,
    nvr: usize,
    values: *mut i64,
    n_values: usize,
) -> Fmi3Status {
    get_converted(
        c,
        "fmi3GetInt64",
        "Int64",
        (vr, nvr),
        (values, n_values),
        |v| v as i64,
    )
}

/// `fmi3SetInt64`: a value beyond ±2⁵³ is not an enumeration item and is
/// refused by the range check after the conversion.
#[no_mangle]
pub extern "C" fn fmi3SetInt64(
    c: Component,
    vr: *const u32,
    nvr: usize,
    values: *const i64,
    n_values: usize,
) -> Fmi3Status {
    set_converted(
        c,
        "fmi3SetInt64",
        "Int64",
        (vr, nvr),
        (values, n_values),
        |v| v as f64,
    )
}

/// `fmi3GetBoolean`.
#[no_mangle]
pub extern "C" fn fmi3GetBoolean(
    c: Component,
    vr: *const u32,
    nvr: usize,
    values: *mut Fmi3Bool,
    n_values: usize,
) -> Fmi3Status {
    get_converted(
        c,
        "fmi3GetBoolean",
        "Boolean",
        (vr, nvr),
        (values, n_values),
        |v| u8::from(v != 0.0),
    )
}

/// `fmi3SetBoolean`.
#[no_mangle]
pub extern "C" fn fmi3SetBoolean(
    c: Component,
    vr: *const u32,
    nvr: usize,
    values: *const Fmi3Bool,
    n_values: usize,
) -> Fmi3Status {
    set_converted(
        c,
        "fmi3SetBoolean",
        "Boolean",
        (vr, nvr),
        (values, n_values),
        |v| f64::from(u8::from(v != 0)),
    )
}

/// Get or set of a type these FMUs have no variable of.
fn absent(
    c: Component,
    function: &'static str,
    call: Call,
    ty: &str,
    vr: *const u32,
    nvr: usize,
) -> Fmi3Status {
    with(c, function, |inst| {
        let first = slice(vr, nvr).and_then(|v| v.first().copied());
        inst.absent_type_access(call, ty, nvr, first)
    })
}

macro_rules! absent_types {
    ($($get:ident, $set:ident, $ty:literal, $t:ty;)*) => {$(
        #[doc = concat!("`", stringify!($get), "`: these FMUs have no ", $ty, " variable.")]
        #[no_mangle]
        pub extern "C" fn $get(c: Component, vr: *const u32, nvr: usize, _values: *mut $t, _n_values: usize) -> Fmi3Status {
            absent(c, stringify!($get), Call::Get, $ty, vr, nvr)
        }
        #[doc = concat!("`", stringify!($set), "`: these FMUs have no ", $ty, " variable.")]
        #[no_mangle]
        pub extern "C" fn $set(c: Component, vr: *const u32, nvr: usize, _values: *const $t, _n_values: usize) -> Fmi3Status {
            absent(c, stringify!($set), Call::Set, $ty, vr, nvr)
        }
    )*};
}

absent_types! {
    fmi3GetFloat32, fmi3SetFloat32, "Float32", f32;
    fmi3GetInt8, fmi3SetInt8, "Int8", i8;
    fmi3GetUInt8, fmi3SetUInt8, "UInt8", u8;
    fmi3GetInt16, fmi3SetInt16, "Int16", i16;
    fmi3GetUInt16, fmi3SetUInt16, "UInt16", u16;
    fmi3GetUInt32, fmi3SetUInt32, "UInt32", u32;
    fmi3GetUInt64, fmi3SetUInt64, "UInt64", u64;
    fmi3GetString, fmi3SetString, "String", *const c_char;
}

/// `fmi3GetBinary`: these FMUs have no Binary variable.
#[no_mangle]
pub extern "C" fn fmi3GetBinary(
    c: Component,
    vr: *const u32,
    nvr: usize,
    _sizes: *mut usize,
    _values: *mut *const u8,
    _n_values: usize,
) -> Fmi3Status {
    absent(c, "fmi3GetBinary", Call::Get, "Binary", vr, nvr)
}

/// `fmi3SetBinary`: these FMUs have no Binary variable.
#[no_mangle]
pub extern "C" fn fmi3SetBinary(
    c: Component,
    vr: *const u32,
    nvr: usize,
    _sizes: *const usize,
    _values: *const *const u8,
    _n_values: usize,
) -> Fmi3Status {
    absent(c, "fmi3SetBinary", Call::Set, "Binary", vr, nvr)
}

/// `fmi3GetClock`: these FMUs have no clock.
#[no_mangle]
pub extern "C" fn fmi3GetClock(
    c: Component,
    vr: *const u32,
    nvr: usize,
    _values: *mut Fmi3Bool,
) -> Fmi3Status {
    absent(c, "fmi3GetClock", Call::Get, "Clock", vr, nvr)
}

/// `fmi3SetClock`: these FMUs have no clock.
#[no_mangle]
pub extern "C" fn fmi3SetClock(
    c: Component,
    vr: *const u32,
    nvr: usize,
    _values: *const Fmi3Bool,
) -> Fmi3Status {
    absent(c, "fmi3SetClock", Call::Set, "Clock", vr, nvr)
}

/// A function of an interface or capability these FMUs do not provide:
/// fmi3Error with `why`, the instance unchanged.
fn not_provided(c: Component, function: &'static str, why: &'static str) -> Fmi3Status {
    with(c, function, |inst| inst.error(format!("{function}: {why}")))
}

macro_rules! not_provided {
    ($($name:ident ( $($arg:ident : $t:ty),* ) => $why:literal;)*) => {$(
        #[doc = concat!("`", stringify!($name), "`: not provided (", $why, ").")]
        #[no_mangle]
        pub extern "C" fn $name(c: Component, $(_: $t),*) -> Fmi3Status {
            not_provided(c, stringify!($name), $why)
        }
    )*};
}

// Each reason is a literal so that the function's doc line states it too.
not_provided! {
    fmi3EnterEventMode() => "hasEventMode = false";
    fmi3EnterStepMode() => "Step Mode follows fmi3ExitInitializationMode directly: hasEventMode = false";
    fmi3EnterConfigurationMode() => "these FMUs have no structural parameters";
    fmi3ExitConfigurationMode() => "these FMUs have no structural parameters";
    fmi3EvaluateDiscreteStates() => "hasEventMode = false";
    fmi3UpdateDiscreteStates(a: *mut Fmi3Bool, b: *mut Fmi3Bool, d: *mut Fmi3Bool, e: *mut Fmi3Bool, f: *mut Fmi3Bool, g: *mut f64) => "hasEventMode = false";
    fmi3GetNumberOfVariableDependencies(a: u32, b: *mut usize) => "providesPerElementDependencies = false; the dependencies are in modelDescription.xml";
    fmi3GetVariableDependencies(a: u32, b: *mut usize, d: *mut u32, e: *mut usize, f: *mut c_int, g: usize) => "providesPerElementDependencies = false; the dependencies are in modelDescription.xml";
    fmi3GetDirectionalDerivative(a: *const u32, b: usize, d: *const u32, e: usize, f: *const f64, g: usize, h: *mut f64, i: usize) => "providesDirectionalDerivatives = false";
    fmi3GetAdjointDerivative(a: *const u32, b: usize, d: *const u32, e: usize, f: *const f64, g: usize, h: *mut f64, i: usize) => "providesAdjointDerivatives = false";
    fmi3GetOutputDerivatives(a: *const u32, b: usize, d: *const i32, e: *mut f64, f: usize) => "maxOutputDerivativeOrder = 0";
    fmi3GetIntervalDecimal(a: *const u32, b: usize, d: *mut f64, e: *mut c_int) => "these FMUs have no clocks";
    fmi3GetIntervalFraction(a: *const u32, b: usize, d: *mut u64, e: *mut u64, f: *mut c_int) => "these FMUs have no clocks";
    fmi3GetShiftDecimal(a: *const u32, b: usize, d: *mut f64) => "these FMUs have no clocks";
    fmi3GetShiftFraction(a: *const u32, b: usize, d: *mut u64, e: *mut u64) => "these FMUs have no clocks";
    fmi3SetIntervalDecimal(a: *const u32, b: usize, d: *const f64) => "these FMUs have no clocks";
    fmi3SetIntervalFraction(a: *const u32, b: usize, d: *const u64, e: *const u64) => "these FMUs have no clocks";
    fmi3SetShiftDecimal(a: *const u32, b: usize, d: *const f64) => "these FMUs have no clocks";
    fmi3SetShiftFraction(a: *const u32, b: usize, d: *const u64, e: *const u64) => "these FMUs have no clocks";
    fmi3ActivateModelPartition(a: u32, b: f64) => "a Scheduled Execution function; these FMUs provide Co-Simulation only";
    fmi3EnterContinuousTimeMode() => "a Model Exchange function; these FMUs provide Co-Simulation only";
    fmi3CompletedIntegratorStep(a: Fmi3Bool, b: *mut Fmi3Bool, d: *mut Fmi3Bool) => "a Model Exchange function; these FMUs provide Co-Simulation only";
    fmi3SetTime(a: f64) => "a Model Exchange function; these FMUs provide Co-Simulation only";
    fmi3SetContinuousStates(a: *const f64, b: usize) => "a Model Exchange function; these FMUs provide Co-Simulation only";
    fmi3GetContinuousStateDerivatives(a: *mut f64, b: usize) => "a Model Exchange function; these FMUs provide Co-Simulation only";
    fmi3GetEventIndicators(a: *mut f64, b: usize) => "a Model Exchange function; these FMUs provide Co-Simulation only";
    fmi3GetContinuousStates(a: *mut f64, b: usize) => "a Model Exchange function; these FMUs provide Co-Simulation only";
    fmi3GetNominalsOfContinuousStates(a: *mut f64, b: usize) => "a Model Exchange function; these FMUs provide Co-Simulation only";
    fmi3GetNumberOfEventIndicators(a: *mut usize) => "a Model Exchange function; these FMUs provide Co-Simulation only";
    fmi3GetNumberOfContinuousStates(a: *mut usize) => "a Model Exchange function; these FMUs provide Co-Simulation only";
}

/// `fmi3GetFMUState`.
#[no_mangle]
pub extern "C" fn fmi3GetFMUState(c: Component, state: *mut FmuStatePtr) -> Fmi3Status {
    get_state(c, "fmi3GetFMUState", state)
}

/// `fmi3SetFMUState`.
#[no_mangle]
pub extern "C" fn fmi3SetFMUState(c: Component, state: FmuStatePtr) -> Fmi3Status {
    set_state(c, "fmi3SetFMUState", state)
}

/// `fmi3FreeFMUState`.
#[no_mangle]
pub extern "C" fn fmi3FreeFMUState(c: Component, state: *mut FmuStatePtr) -> Fmi3Status {
    free_state(c, "fmi3FreeFMUState", state)
}

/// `fmi3SerializedFMUStateSize`.
#[no_mangle]
pub extern "C" fn fmi3SerializedFMUStateSize(
    c: Component,
    state: FmuStatePtr,
    size: *mut usize,
) -> Fmi3Status {
    serialized_size(c, "fmi3SerializedFMUStateSize", state, size)
}

/// `fmi3SerializeFMUState`.
#[no_mangle]
pub extern "C" fn fmi3SerializeFMUState(
    c: Component,
    state: FmuStatePtr,
    bytes: *mut u8,
    size: usize,
) -> Fmi3Status {
    serialize_state(c, "fmi3SerializeFMUState", state, bytes, size)
}

/// `fmi3DeserializeFMUState`.
#[no_mangle]
pub extern "C" fn fmi3DeserializeFMUState(
    c: Component,
    bytes: *const u8,
    size: usize,
    state: *mut FmuStatePtr,
) -> Fmi3Status {
    deserialize_state(c, "fmi3DeserializeFMUState", bytes, size, state)
}
