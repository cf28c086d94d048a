//! The exported FMI 2.0 functions. Each converts its pointers, runs the safe
//! [`Instance`] method inside `catch_unwind`, and maps the outcome to an
//! `fmi2Status`. A panic (a bug) is reported through the master's logger
//! as fmi2Error and leaves the instance in the error state (fmi2Reset or
//! fmi2SetFMUstate bring it back); no function returns fmi2Fatal, which
//! would declare every instance corrupt.

use super::{CallbackFunctions, FMI2_CO_SIMULATION};
use crate::fmi::instance::{decode_file_uri, Api, Instance, Logger, Snapshot, Status};
use crate::fmi::machine::Call;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

type Fmi2Status = c_int;
pub(super) type Component = *mut c_void;
pub(super) type FmuStatePtr = *mut c_void;

pub(super) const ERROR: Fmi2Status = Status::Error as c_int;

/// The master's logger with its environment and our instance name.
struct MasterLogger {
    callbacks: CallbackFunctions,
    name: CString,
}

// SAFETY: the environment pointer is only handed back to the master's own
// callback; FMI makes the master responsible for it staying valid for the
// instance's lifetime, whichever thread calls the instance.
unsafe impl Send for MasterLogger {}

impl MasterLogger {
    fn log(&self, status: Status, category: &str, msg: &str) {
        let Some(logger) = self.callbacks.logger else {
            return;
        };
        // The message is a printf format for the master: escape '%'.
        let clean =
            |s: &str| CString::new(s.replace('\0', " ").replace('%', "%%")).unwrap_or_default();
        let (cat, text) = (clean(category), clean(msg));
        // SAFETY: all strings are NUL-terminated and outlive the call; the
        // callback and environment come from the master (FMI 2.0, 2.1.5).
        unsafe {
            logger(
                self.callbacks.component_environment,
                self.name.as_ptr(),
                status as c_int,
                cat.as_ptr(),
                text.as_ptr(),
            )
        }
    }
}

/// What `fmi2Component` and `fmi3Instance` point to.
pub(super) struct ComponentBox {
    pub(super) inst: Instance,
    /// Reports a caught panic (the instance's own logger may be what panicked).
    pub(super) fatal_logger: Logger,
}

pub(super) const STATE_TAG: u64 = 0x6770_636d_6f64_5354;

/// What `fmi2FMUstate` and `fmi3FMUState` point to.
pub(super) struct StateBox {
    tag: u64,
    snapshot: Snapshot,
}

/// A string argument, or `None` for NULL or invalid UTF-8.
pub(super) fn string_arg<'a>(p: *const c_char) -> Option<&'a str> {
    if p.is_null() {
        return None;
    }
    // SAFETY: FMI strings are NUL-terminated and valid during the call.
    unsafe { CStr::from_ptr(p) }.to_str().ok()
}

/// Returns the CPU's wide vector registers to their clean state before
/// control goes back to the master: the linear algebra may run AVX code
/// (faer dispatches on the CPU), and an upper YMM state left dirty makes
/// the SSE code of whatever FMU the master steps next in this thread
/// several times slower on x86-64 (a false dependency on every SSE
/// instruction). One `vzeroupper`, ~1 ns.
#[inline]
pub(super) fn clear_upper_vector_state() {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU supports AVX (detected just above), which is all
        // vzeroupper needs; it only zeroes the upper halves of YMM0–15,
        // which hold no value across this call boundary (the SysV ABI has
        // no callee-saved vector registers).
        unsafe { zero_upper() }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn zero_upper() {
    std::arch::x86_64::_mm256_zeroupper();
}

/// Runs `f` on the instance behind `c`, catching panics; traces the call
/// (category `logCalls`).
pub(super) fn with(
    c: Component,
    function: &'static str,
    f: impl FnOnce(&mut Instance) -> Status,
) -> Fmi2Status {
    if c.is_null() {
        return ERROR;
    }
    // SAFETY: a non-null fmi2Component is one fmi2Instantiate returned and
    // fmi2FreeInstance has not freed (FMI 2.0, 2.1.5); FMI forbids
    // concurrent calls on one instance, so this &mut is unique.
    let comp = unsafe { &mut *(c as *mut ComponentBox) };
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        comp.inst.trace(|| function.to_string());
        f(&mut comp.inst)
    }));
    clear_upper_vector_state();
    match outcome {
        Ok(s) => s as c_int,
        Err(p) => {
            // fmi2Fatal would declare every instance corrupt; a panic here
            // concerns this one, whose model state is then unknown: it goes
            // to the error state, from which fmi2Reset rebuilds it from
            // scratch and fmi2SetFMUstate restores a saved state.
            comp.inst.fail();
            let (reset, set_state) = (
                comp.inst.api().function("Reset"),
                comp.inst.api().function("SetFMUstate"),
            );
            let why = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            (comp.fatal_logger)(
                Status::Error,
                "logStatusError",
                &format!(
                    "{function}: internal error (bug): {why}; the instance is in the error state ({reset} or {set_state})"
                ),
            );
            ERROR
        }
    }
}

/// A slice from (pointer, length); `None` if NULL with a non-zero length.
pub(super) fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        return Some(&[]);
    }
    if p.is_null() {
        return None;
    }
    // SAFETY: the master passes arrays of n elements (FMI 2.0, 2.1.7).
    Some(unsafe { std::slice::from_raw_parts(p, n) })
}

pub(super) fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        return Some(&mut []);
    }
    if p.is_null() {
        return None;
    }
    // SAFETY: the master passes writable arrays of n elements.
    Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// `fmi2GetTypesPlatform`.
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`: Co-Simulation only; the model is chosen by GUID.
#[no_mangle]
// The FMI 2.0 C signature: the master owns the pointer; it is checked for NULL before use.
#[allow(clippy::not_unsafe_ptr_arg_deref)]
pub extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: c_int,
    logging_on: c_int,
) -> Component {
    if functions.is_null() {
        return std::ptr::null_mut();
    }
    let result = catch_unwind(|| {
        // SAFETY: checked non-null; the master's struct is valid during the call
        // and we copy it.
        let callbacks = unsafe { *functions };
        let name = string_arg(instance_name).unwrap_or("").to_string();
        let logger = MasterLogger {
            callbacks,
            name: CString::new(name.replace('\0', " ")).unwrap_or_default(),
        };
        if name.is_empty() {
            logger.log(
                Status::Error,
                "logStatusError",
                "fmi2Instantiate: instanceName is NULL or empty",
            );
            return std::ptr::null_mut();
        }
        if fmu_type != FMI2_CO_SIMULATION {
            logger.log(
                Status::Error,
                "logStatusError",
                "fmi2Instantiate: only fmi2CoSimulation is supported",
            );
            return std::ptr::null_mut();
        }
        let Some(guid) = string_arg(guid) else {
            logger.log(
                Status::Error,
                "logStatusError",
                "fmi2Instantiate: fmuGUID is NULL",
            );
            return std::ptr::null_mut();
        };
        let inner = MasterLogger {
            callbacks,
            name: logger.name.clone(),
        };
        let log: Logger = Box::new(move |s, c, m| inner.log(s, c, m));
        match Instance::instantiate(
            Api::Fmi2,
            &name,
            guid,
            string_arg(resource_location).and_then(decode_file_uri),
            logging_on != 0,
            log,
        ) {
            Some(inst) => Box::into_raw(Box::new(ComponentBox {
                inst,
                fatal_logger: Box::new(move |s, c, m| logger.log(s, c, m)),
            })) as Component,
            None => std::ptr::null_mut(),
        }
    });
    clear_upper_vector_state();
    result.unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance`.
#[no_mangle]
pub extern "C" fn fmi2FreeInstance(c: Component) {
    if c.is_null() {
        return;
    }
    // SAFETY: `c` came from fmi2Instantiate and is freed exactly once (FMI 2.0).
    let b = unsafe { Box::from_raw(c as *mut ComponentBox) };
    let _ = catch_unwind(AssertUnwindSafe(move || drop(b)));
    clear_upper_vector_state();
}

/// `fmi2SetDebugLogging`/`fmi3SetDebugLogging`.
pub(super) fn set_debug_logging(
    c: Component,
    function: &'static str,
    on: bool,
    n: usize,
    categories: *const *const c_char,
) -> c_int {
    with(c, function, |inst| {
        let Some(ptrs) = slice(categories, n) else {
            return inst.error(format!("{function}: categories is NULL"));
        };
        let mut cats = Vec::with_capacity(n);
        for p in ptrs {
            match string_arg(*p) {
                Some(s) => cats.push(s),
                None => return inst.error(format!("{function}: a category is NULL")),
            }
        }
        inst.set_debug_logging(on, &cats)
    })
}

/// `fmi2SetDebugLogging`.
#[no_mangle]
pub extern "C" fn fmi2SetDebugLogging(
    c: Component,
    logging_on: c_int,
    n: usize,
    categories: *const *const c_char,
) -> Fmi2Status {
    set_debug_logging(c, "fmi2SetDebugLogging", logging_on != 0, n, categories)
}

/// `fmi2SetupExperiment`.
#[no_mangle]
pub extern "C" fn fmi2SetupExperiment(
    c: Component,
    _tolerance_defined: c_int,
    _tolerance: f64,
    start: f64,
    stop_defined: c_int,
    stop: f64,
) -> Fmi2Status {
    with(c, "fmi2SetupExperiment", |inst| {
        inst.setup_experiment(start, (stop_defined != 0).then_some(stop))
    })
}

/// `fmi2EnterInitializationMode`.
#[no_mangle]
pub extern "C" fn fmi2EnterInitializationMode(c: Component) -> Fmi2Status {
    with(c, "fmi2EnterInitializationMode", |inst| {
        inst.enter_initialization_mode()
    })
}

/// `fmi2ExitInitializationMode`.
#[no_mangle]
pub extern "C" fn fmi2ExitInitializationMode(c: Component) -> Fmi2Status {
    with(c, "fmi2ExitInitializationMode", |inst| {
        inst.exit_initialization_mode()
    })
}

/// `fmi2Terminate`.
#[no_mangle]
pub extern "C" fn fmi2Terminate(c: Component) -> Fmi2Status {
    with(c, "fmi2Terminate", |inst| inst.terminate())
}

/// `fmi2Reset`.
#[no_mangle]
pub extern "C" fn fmi2Reset(c: Component) -> Fmi2Status {
    with(c, "fmi2Reset", |inst| inst.reset())
}

fn get_values<T: Copy>(
    c: Component,
    function: &'static str,
    access: &str,
    vr: *const u32,
    n: usize,
    out: *mut T,
    conv: fn(f64) -> T,
) -> Fmi2Status {
    with(c, function, |inst| {
        let (Some(vrs), Some(out)) = (slice(vr, n), slice_mut(out, n)) else {
            return inst.error(format!(
                "fmi2Get{access}: vr or value is NULL with nvr = {n}"
            ));
        };
        let mut tmp = vec![0.0; n];
        let s = inst.get(access, vrs, &mut tmp);
        if s == Status::Ok {
            for (o, v) in out.iter_mut().zip(tmp) {
                *o = conv(v);
            }
        }
        s
    })
}

fn set_values<T: Copy>(
    c: Component,
    function: &'static str,
    access: &str,
    vr: *const u32,
    n: usize,
    vals: *const T,
    conv: fn(T) -> f64,
) -> Fmi2Status {
    with(c, function, |inst| {
        let (Some(vrs), Some(vals)) = (slice(vr, n), slice(vals, n)) else {
            return inst.error(format!(
                "fmi2Set{access}: vr or value is NULL with nvr = {n}"
            ));
        };
        let tmp: Vec<f64> = vals.iter().map(|v| conv(*v)).collect();
        inst.set(access, vrs, &tmp)
    })
}

/// `fmi2GetReal`.
#[no_mangle]
pub extern "C" fn fmi2GetReal(
    c: Component,
    vr: *const u32,
    n: usize,
    value: *mut f64,
) -> Fmi2Status {
    with(c, "fmi2GetReal", |inst| {
        let (Some(vrs), Some(out)) = (slice(vr, n), slice_mut(value, n)) else {
            return inst.error(format!("fmi2GetReal: vr or value is NULL with nvr = {n}"));
        };
        inst.get("Real", vrs, out)
    })
}

/// `fmi2GetInteger`.
#[no_mangle]
pub extern "C" fn fmi2GetInteger(
    c: Component,
    vr: *const u32,
    n: usize,
    value: *mut c_int,
) -> Fmi2Status {
    get_values(c, "fmi2GetInteger", "Integer", vr, n, value, |v| v as c_int)
}

/// `fmi2GetBoolean`.
#[no_mangle]
pub extern "C" fn fmi2GetBoolean(
    c: Component,
    vr: *const u32,
    n: usize,
    value: *mut c_int,
) -> Fmi2Status {
    get_values(c, "fmi2GetBoolean", "Boolean", vr, n, value, |v| {
        (v != 0.0) as c_int
    })
}

/// `fmi2GetString`: these FMUs have no String variables.
#[no_mangle]
pub extern "C" fn fmi2GetString(
    c: Component,
    vr: *const u32,
    n: usize,
    _value: *mut *const c_char,
) -> Fmi2Status {
    with(c, "fmi2GetString", |inst| {
        let first = slice(vr, n).and_then(|v| v.first().copied());
        inst.absent_type_access(Call::Get, "String", n, first)
    })
}

/// `fmi2SetReal`.
#[no_mangle]
pub extern "C" fn fmi2SetReal(
    c: Component,
    vr: *const u32,
    n: usize,
    value: *const f64,
) -> Fmi2Status {
    with(c, "fmi2SetReal", |inst| {
        let (Some(vrs), Some(vals)) = (slice(vr, n), slice(value, n)) else {
            return inst.error(format!("fmi2SetReal: vr or value is NULL with nvr = {n}"));
        };
        inst.set("Real", vrs, vals)
    })
}

/// `fmi2SetInteger`.
#[no_mangle]
pub extern "C" fn fmi2SetInteger(
    c: Component,
    vr: *const u32,
    n: usize,
    value: *const c_int,
) -> Fmi2Status {
    set_values(c, "fmi2SetInteger", "Integer", vr, n, value, |v| v as f64)
}

/// `fmi2SetBoolean`.
#[no_mangle]
pub extern "C" fn fmi2SetBoolean(
    c: Component,
    vr: *const u32,
    n: usize,
    value: *const c_int,
) -> Fmi2Status {
    set_values(c, "fmi2SetBoolean", "Boolean", vr, n, value, |v| {
        (v != 0) as i32 as f64
    })
}

/// `fmi2SetString`: these FMUs have no String variables.
#[no_mangle]
pub extern "C" fn fmi2SetString(
    c: Component,
    vr: *const u32,
    n: usize,
    _value: *const *const c_char,
) -> Fmi2Status {
    with(c, "fmi2SetString", |inst| {
        let first = slice(vr, n).and_then(|v| v.first().copied());
        inst.absent_type_access(Call::Set, "String", n, first)
    })
}

/// The snapshot behind an `fmi2FMUstate`, if it is one of ours.
pub(super) fn state_ref<'a>(p: FmuStatePtr) -> Option<&'a mut StateBox> {
    if p.is_null() {
        return None;
    }
    // SAFETY: a non-null fmi2FMUstate is one this library allocated
    // (fmi2GetFMUstate/fmi2DeSerializeFMUstate) and has not freed; the tag
    // check catches some misuse, not all.
    let b = unsafe { &mut *(p as *mut StateBox) };
    (b.tag == STATE_TAG).then_some(b)
}

pub(super) fn store_state(out: *mut FmuStatePtr, snapshot: Snapshot) {
    // SAFETY: `out` is non-null (checked by callers) and points to the
    // master's fmi2FMUstate variable.
    let slot = unsafe { &mut *out };
    if let Some(existing) = state_ref(*slot) {
        existing.snapshot = snapshot;
    } else {
        *slot = Box::into_raw(Box::new(StateBox {
            tag: STATE_TAG,
            snapshot,
        })) as FmuStatePtr;
    }
}

/// `fmi2GetFMUstate`/`fmi3GetFMUState`: a new state, or overwrites
/// `*state` if it is one.
pub(super) fn get_state(c: Component, function: &'static str, state: *mut FmuStatePtr) -> c_int {
    with(c, function, |inst| {
        if state.is_null() {
            return inst.error(format!("{function}: FMUstate is NULL"));
        }
        match inst.get_fmu_state() {
            Ok(s) => {
                store_state(state, s);
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

/// `fmi2SetFMUstate`/`fmi3SetFMUState`.
pub(super) fn set_state(c: Component, function: &'static str, state: FmuStatePtr) -> c_int {
    with(c, function, |inst| match state_ref(state) {
        Some(b) => inst.set_fmu_state(&b.snapshot),
        None => inst.error(format!(
            "{function}: not an FMU state of this library (NULL or freed)"
        )),
    })
}

/// `fmi2FreeFMUstate`/`fmi3FreeFMUState`: frees `*state` and sets it to NULL.
pub(super) fn free_state(c: Component, function: &'static str, state: *mut FmuStatePtr) -> c_int {
    with(c, function, |inst| {
        if state.is_null() {
            return inst.error(format!("{function}: FMUstate is NULL"));
        }
        // SAFETY: non-null pointer to the master's FMU state variable.
        let slot = unsafe { &mut *state };
        if slot.is_null() {
            return Status::Ok;
        }
        if state_ref(*slot).is_none() {
            return inst.error(format!("{function}: not an FMU state of this library"));
        }
        // SAFETY: checked to be one of our boxes; freed once, then cleared.
        drop(unsafe { Box::from_raw(*slot as *mut StateBox) });
        *slot = std::ptr::null_mut();
        Status::Ok
    })
}

/// `fmi2SerializedFMUstateSize`/`fmi3SerializedFMUStateSize`.
pub(super) fn serialized_size(
    c: Component,
    function: &'static str,
    state: FmuStatePtr,
    size: *mut usize,
) -> c_int {
    with(c, function, |inst| {
        let Some(b) = state_ref(state) else {
            return inst.error(format!("{function}: not an FMU state of this library"));
        };
        let Some(out) = slice_mut(size, 1) else {
            return inst.error(format!("{function}: size is NULL"));
        };
        out[0] = inst.serialize(&b.snapshot).len();
        Status::Ok
    })
}

/// `fmi2SerializeFMUstate`/`fmi3SerializeFMUState`.
pub(super) fn serialize_state(
    c: Component,
    function: &'static str,
    state: FmuStatePtr,
    bytes: *mut u8,
    size: usize,
) -> c_int {
    with(c, function, |inst| {
        let Some(b) = state_ref(state) else {
            return inst.error(format!("{function}: not an FMU state of this library"));
        };
        let data = inst.serialize(&b.snapshot);
        if size < data.len() {
            return inst.error(format!(
                "{function}: size = {size} but the state needs {} bytes",
                data.len()
            ));
        }
        let Some(out) = slice_mut(bytes, data.len()) else {
            return inst.error(format!("{function}: serializedState is NULL"));
        };
        out.copy_from_slice(&data);
        Status::Ok
    })
}

/// `fmi2DeSerializeFMUstate`/`fmi3DeserializeFMUState`.
pub(super) fn deserialize_state(
    c: Component,
    function: &'static str,
    bytes: *const u8,
    size: usize,
    state: *mut FmuStatePtr,
) -> c_int {
    with(c, function, |inst| {
        let Some(data) = slice(bytes, size) else {
            return inst.error(format!("{function}: serializedState is NULL"));
        };
        if state.is_null() {
            return inst.error(format!("{function}: FMUstate is NULL"));
        }
        match inst.deserialize(data) {
            Ok(s) => {
                store_state(state, s);
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

/// `fmi2GetFMUstate`: a new state, or overwrites `*state` if it is one.
#[no_mangle]
pub extern "C" fn fmi2GetFMUstate(c: Component, state: *mut FmuStatePtr) -> Fmi2Status {
    get_state(c, "fmi2GetFMUstate", state)
}

/// `fmi2SetFMUstate`.
#[no_mangle]
pub extern "C" fn fmi2SetFMUstate(c: Component, state: FmuStatePtr) -> Fmi2Status {
    set_state(c, "fmi2SetFMUstate", state)
}

/// `fmi2FreeFMUstate`: frees `*state` and sets it to NULL.
#[no_mangle]
pub extern "C" fn fmi2FreeFMUstate(c: Component, state: *mut FmuStatePtr) -> Fmi2Status {
    free_state(c, "fmi2FreeFMUstate", state)
}

/// `fmi2SerializedFMUstateSize`.
#[no_mangle]
pub extern "C" fn fmi2SerializedFMUstateSize(
    c: Component,
    state: FmuStatePtr,
    size: *mut usize,
) -> Fmi2Status {
    serialized_size(c, "fmi2SerializedFMUstateSize", state, size)
}

/// `fmi2SerializeFMUstate`.
#[no_mangle]
pub extern "C" fn fmi2SerializeFMUstate(
    c: Component,
    state: FmuStatePtr,
    bytes: *mut c_char,
    size: usize,
) -> Fmi2Status {
    serialize_state(c, "fmi2SerializeFMUstate", state, bytes as *mut u8, size)
}

/// `fmi2DeSerializeFMUstate`.
#[no_mangle]
pub extern "C" fn fmi2DeSerializeFMUstate(
    c: Component,
    bytes: *const c_char,
    size: usize,
    state: *mut FmuStatePtr,
) -> Fmi2Status {
    deserialize_state(
        c,
        "fmi2DeSerializeFMUstate",
        bytes as *const u8,
        size,
        state,
    )
}

/// `fmi2GetDirectionalDerivative`: not provided.
#[no_mangle]
pub extern "C" fn fmi2GetDirectionalDerivative(
    c: Component,
    _u: *const u32,
    _nu: usize,
    _z: *const u32,
    _nz: usize,
    _dv: *const f64,
    _dz: *mut f64,
) -> Fmi2Status {
    with(c, "fmi2GetDirectionalDerivative", |inst| {
        inst.unsupported(
            Call::DirectionalDerivative,
            "GetDirectionalDerivative",
            "not provided (providesDirectionalDerivative = false)",
        )
    })
}

/// `fmi2SetRealInputDerivatives`: not supported.
#[no_mangle]
pub extern "C" fn fmi2SetRealInputDerivatives(
    c: Component,
    _vr: *const u32,
    _n: usize,
    _order: *const c_int,
    _value: *const f64,
) -> Fmi2Status {
    with(c, "fmi2SetRealInputDerivatives", |inst| {
        inst.unsupported(
            Call::SetInputDerivatives,
            "SetRealInputDerivatives",
            "inputs are not interpolated (canInterpolateInputs = false)",
        )
    })
}

/// `fmi2GetRealOutputDerivatives`: not supported.
#[no_mangle]
pub extern "C" fn fmi2GetRealOutputDerivatives(
    c: Component,
    _vr: *const u32,
    _n: usize,
    _order: *const c_int,
    _value: *mut f64,
) -> Fmi2Status {
    with(c, "fmi2GetRealOutputDerivatives", |inst| {
        inst.unsupported(
            Call::GetOutputDerivatives,
            "GetRealOutputDerivatives",
            "no output derivatives (maxOutputDerivativeOrder = 0)",
        )
    })
}

/// `fmi2DoStep`.
#[no_mangle]
pub extern "C" fn fmi2DoStep(c: Component, t: f64, h: f64, _no_set_prior: c_int) -> Fmi2Status {
    with(c, "fmi2DoStep", |inst| inst.do_step(t, h))
}

/// `fmi2CancelStep`: steps are synchronous, there is nothing to cancel.
#[no_mangle]
pub extern "C" fn fmi2CancelStep(c: Component) -> Fmi2Status {
    with(c, "fmi2CancelStep", |inst| {
        inst.unsupported(
            Call::CancelStep,
            "CancelStep",
            "steps are synchronous (canRunAsynchronuously = false)",
        )
    })
}

/// `fmi2GetStatus`: no asynchronous step, so nothing to report.
#[no_mangle]
pub extern "C" fn fmi2GetStatus(c: Component, _kind: c_int, _value: *mut c_int) -> Fmi2Status {
    with(c, "fmi2GetStatus", |inst| {
        inst.discard("GetStatus", "no asynchronous step is pending")
    })
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime` (2) is answered.
#[no_mangle]
pub extern "C" fn fmi2GetRealStatus(c: Component, kind: c_int, value: *mut f64) -> Fmi2Status {
    with(c, "fmi2GetRealStatus", |inst| {
        if kind != 2 {
            return inst.discard("GetRealStatus", "only fmi2LastSuccessfulTime is available");
        }
        let Some(out) = slice_mut(value, 1) else {
            return inst.error("fmi2GetRealStatus: value is NULL");
        };
        match inst.last_successful_time() {
            Ok(t) => {
                out[0] = t;
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

/// `fmi2GetIntegerStatus`: nothing to report.
#[no_mangle]
pub extern "C" fn fmi2GetIntegerStatus(
    c: Component,
    _kind: c_int,
    _value: *mut c_int,
) -> Fmi2Status {
    with(c, "fmi2GetIntegerStatus", |inst| {
        inst.discard("GetIntegerStatus", "no integer status is defined")
    })
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` (3) is answered (never).
#[no_mangle]
pub extern "C" fn fmi2GetBooleanStatus(c: Component, kind: c_int, value: *mut c_int) -> Fmi2Status {
    with(c, "fmi2GetBooleanStatus", |inst| {
        if kind != 3 {
            return inst.discard("GetBooleanStatus", "only fmi2Terminated is available");
        }
        let Some(out) = slice_mut(value, 1) else {
            return inst.error("fmi2GetBooleanStatus: value is NULL");
        };
        match inst.last_successful_time() {
            Ok(_) => {
                out[0] = 0;
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

/// `fmi2GetStringStatus`: nothing to report.
#[no_mangle]
pub extern "C" fn fmi2GetStringStatus(
    c: Component,
    _kind: c_int,
    _value: *mut *const c_char,
) -> Fmi2Status {
    with(c, "fmi2GetStringStatus", |inst| {
        inst.discard("GetStringStatus", "no asynchronous step is pending")
    })
}
