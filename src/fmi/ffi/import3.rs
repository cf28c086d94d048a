//! A minimal FMI 3.0 Co-Simulation importer for the tests and benchmarks:
//! checks that a library exports all 75 `fmi3*` functions (as fmpy does
//! when it loads an FMU), resolves those a Co-Simulation master calls and
//! wraps an instance in [`Slave3`].

use super::import::{functions, text, LogSink};
use std::ffi::{c_char, c_int, c_void, CString};
use std::path::Path;

type C = *mut c_void;

/// Every function an FMI 3.0 library exports (fmi3Functions.h).
pub const ALL_FUNCTION_NAMES: [&str; 75] = [
    "fmi3GetVersion",
    "fmi3SetDebugLogging",
    "fmi3InstantiateModelExchange",
    "fmi3InstantiateCoSimulation",
    "fmi3InstantiateScheduledExecution",
    "fmi3FreeInstance",
    "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode",
    "fmi3EnterEventMode",
    "fmi3Terminate",
    "fmi3Reset",
    "fmi3DoStep",
    "fmi3GetFloat32",
    "fmi3GetFloat64",
    "fmi3GetInt8",
    "fmi3GetUInt8",
    "fmi3GetInt16",
    "fmi3GetUInt16",
    "fmi3GetInt32",
    "fmi3GetUInt32",
    "fmi3GetInt64",
    "fmi3GetUInt64",
    "fmi3GetBoolean",
    "fmi3GetString",
    "fmi3GetBinary",
    "fmi3GetClock",
    "fmi3SetFloat32",
    "fmi3SetFloat64",
    "fmi3SetInt8",
    "fmi3SetUInt8",
    "fmi3SetInt16",
    "fmi3SetUInt16",
    "fmi3SetInt32",
    "fmi3SetUInt32",
    "fmi3SetInt64",
    "fmi3SetUInt64",
    "fmi3SetBoolean",
    "fmi3SetString",
    "fmi3SetBinary",
    "fmi3SetClock",
    "fmi3GetNumberOfVariableDependencies",
    "fmi3GetVariableDependencies",
    "fmi3GetFMUState",
    "fmi3SetFMUState",
    "fmi3FreeFMUState",
    "fmi3SerializedFMUStateSize",
    "fmi3SerializeFMUState",
    "fmi3DeserializeFMUState",
    "fmi3GetDirectionalDerivative",
    "fmi3GetAdjointDerivative",
    "fmi3EnterConfigurationMode",
    "fmi3ExitConfigurationMode",
    "fmi3GetIntervalDecimal",
    "fmi3GetIntervalFraction",
    "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction",
    "fmi3SetIntervalDecimal",
    "fmi3SetIntervalFraction",
    "fmi3SetShiftDecimal",
    "fmi3SetShiftFraction",
    "fmi3EvaluateDiscreteStates",
    "fmi3UpdateDiscreteStates",
    "fmi3EnterContinuousTimeMode",
    "fmi3CompletedIntegratorStep",
    "fmi3SetTime",
    "fmi3SetContinuousStates",
    "fmi3GetContinuousStateDerivatives",
    "fmi3GetEventIndicators",
    "fmi3GetContinuousStates",
    "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfEventIndicators",
    "fmi3GetNumberOfContinuousStates",
    "fmi3EnterStepMode",
    "fmi3GetOutputDerivatives",
    "fmi3ActivateModelPartition",
];

type Log = unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char);

functions! {
    instantiate: "fmi3InstantiateCoSimulation": fn(*const c_char, *const c_char, *const c_char, u8, u8, u8, u8, *const u32, usize, *mut c_void, Option<Log>, *const c_void) -> C;
    free_instance: "fmi3FreeInstance": fn(C);
    enter_initialization_mode: "fmi3EnterInitializationMode": fn(C, u8, f64, f64, u8, f64) -> c_int;
    exit_initialization_mode: "fmi3ExitInitializationMode": fn(C) -> c_int;
    enter_event_mode: "fmi3EnterEventMode": fn(C) -> c_int;
    terminate: "fmi3Terminate": fn(C) -> c_int;
    reset: "fmi3Reset": fn(C) -> c_int;
    get_float64: "fmi3GetFloat64": fn(C, *const u32, usize, *mut f64, usize) -> c_int;
    set_float64: "fmi3SetFloat64": fn(C, *const u32, usize, *const f64, usize) -> c_int;
    get_int32: "fmi3GetInt32": fn(C, *const u32, usize, *mut i32, usize) -> c_int;
    set_int32: "fmi3SetInt32": fn(C, *const u32, usize, *const i32, usize) -> c_int;
    set_boolean: "fmi3SetBoolean": fn(C, *const u32, usize, *const u8, usize) -> c_int;
    get_uint8: "fmi3GetUInt8": fn(C, *const u32, usize, *mut u8, usize) -> c_int;
    do_step: "fmi3DoStep": fn(C, f64, f64, u8, *mut u8, *mut u8, *mut u8, *mut f64) -> c_int;
    get_fmu_state: "fmi3GetFMUState": fn(C, *mut C) -> c_int;
    set_fmu_state: "fmi3SetFMUState": fn(C, C) -> c_int;
    free_fmu_state: "fmi3FreeFMUState": fn(C, *mut C) -> c_int;
    serialized_fmu_state_size: "fmi3SerializedFMUStateSize": fn(C, C, *mut usize) -> c_int;
    serialize_fmu_state: "fmi3SerializeFMUState": fn(C, C, *mut u8, usize) -> c_int;
    deserialize_fmu_state: "fmi3DeserializeFMUState": fn(C, *const u8, usize, *mut C) -> c_int;
}

/// A loaded FMI 3 binary.
pub struct Library3 {
    f: Functions,
    _lib: libloading::Library,
}

unsafe extern "C" fn collect(
    env: *mut c_void,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    if env.is_null() {
        return;
    }
    // SAFETY: `env` is the LogSink of the Slave3 that owns the instance.
    let sink = unsafe { &*(env as *const LogSink) };
    sink.push(status, text(category), text(message));
}

impl Library3 {
    /// Loads `path`, checks that all 75 FMI 3 functions are exported and
    /// resolves those [`Slave3`] calls.
    pub fn load(path: &Path) -> Result<Library3, String> {
        // SAFETY: loading runs the library's initialisers; these are our own FMU binaries.
        let lib = unsafe { libloading::Library::new(path) }
            .map_err(|e| format!("{}: {e}", path.display()))?;
        for name in ALL_FUNCTION_NAMES {
            // SAFETY: only the symbol's presence is checked; nothing is called.
            unsafe { lib.get::<*const c_void>(format!("{name}\0").as_bytes()) }
                .map_err(|e| format!("undefined symbol {name}: {e}"))?;
        }
        let f = resolve(&lib)?;
        Ok(Library3 { f, _lib: lib })
    }

    /// `fmi3InstantiateCoSimulation` of the model with `token`.
    pub fn instantiate(
        &self,
        name: &str,
        token: &str,
        logging_on: bool,
    ) -> Result<Slave3<'_>, Vec<(i32, String, String)>> {
        let sink = Box::new(LogSink::default());
        let cname = CString::new(name).unwrap_or_default();
        let ctoken = CString::new(token).unwrap_or_default();
        // SAFETY: all pointers are valid for the call; `sink` lives in the
        // Slave3 as long as the instance.
        let c = unsafe {
            (self.f.instantiate)(
                cname.as_ptr(),
                ctoken.as_ptr(),
                std::ptr::null(),
                0,
                logging_on as u8,
                0,
                0,
                std::ptr::null(),
                0,
                &*sink as *const LogSink as *mut c_void,
                Some(collect),
                std::ptr::null(),
            )
        };
        if c.is_null() {
            return Err(sink.take());
        }
        Ok(Slave3 { lib: self, c, sink })
    }
}

/// One FMI 3 instance.
pub struct Slave3<'a> {
    lib: &'a Library3,
    c: C,
    sink: Box<LogSink>,
}

// SAFETY: as for the FMI 2 Slave: independent instances, used through &mut.
unsafe impl Send for Slave3<'_> {}

/// A saved `fmi3FMUState`.
#[derive(Debug)]
pub struct State3(C);

impl Slave3<'_> {
    /// Messages logged so far.
    pub fn messages(&self) -> Vec<(i32, String, String)> {
        self.sink.take()
    }
    /// `fmi3EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self, start: f64, stop: Option<f64>) -> i32 {
        // SAFETY: valid instance.
        unsafe {
            (self.lib.f.enter_initialization_mode)(
                self.c,
                0,
                0.0,
                start,
                stop.is_some() as u8,
                stop.unwrap_or(0.0),
            )
        }
    }
    /// `fmi3ExitInitializationMode`.
    pub fn exit_initialization_mode(&mut self) -> i32 {
        // SAFETY: valid instance.
        unsafe { (self.lib.f.exit_initialization_mode)(self.c) }
    }
    /// `fmi3EnterEventMode`.
    pub fn enter_event_mode(&mut self) -> i32 {
        // SAFETY: valid instance.
        unsafe { (self.lib.f.enter_event_mode)(self.c) }
    }
    /// `fmi3Terminate`.
    pub fn terminate(&mut self) -> i32 {
        // SAFETY: valid instance.
        unsafe { (self.lib.f.terminate)(self.c) }
    }
    /// `fmi3Reset`.
    pub fn reset(&mut self) -> i32 {
        // SAFETY: valid instance.
        unsafe { (self.lib.f.reset)(self.c) }
    }
    /// `fmi3SetFloat64` with nValues = `v.len()`.
    pub fn set_float64(&mut self, vr: &[u32], v: &[f64]) -> i32 {
        // SAFETY: arrays of the lengths passed.
        unsafe { (self.lib.f.set_float64)(self.c, vr.as_ptr(), vr.len(), v.as_ptr(), v.len()) }
    }
    /// `fmi3GetFloat64` with nValues = `v.len()`.
    pub fn get_float64(&mut self, vr: &[u32], v: &mut [f64]) -> i32 {
        // SAFETY: arrays of the lengths passed.
        unsafe { (self.lib.f.get_float64)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr(), v.len()) }
    }
    /// `fmi3SetInt32`.
    pub fn set_int32(&mut self, vr: &[u32], v: &[i32]) -> i32 {
        // SAFETY: arrays of the lengths passed.
        unsafe { (self.lib.f.set_int32)(self.c, vr.as_ptr(), vr.len(), v.as_ptr(), v.len()) }
    }
    /// `fmi3GetInt32`.
    pub fn get_int32(&mut self, vr: &[u32], v: &mut [i32]) -> i32 {
        // SAFETY: arrays of the lengths passed.
        unsafe { (self.lib.f.get_int32)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr(), v.len()) }
    }
    /// `fmi3SetBoolean`.
    pub fn set_boolean(&mut self, vr: &[u32], v: &[bool]) -> i32 {
        let v: Vec<u8> = v.iter().map(|b| *b as u8).collect();
        // SAFETY: arrays of the lengths passed.
        unsafe { (self.lib.f.set_boolean)(self.c, vr.as_ptr(), vr.len(), v.as_ptr(), v.len()) }
    }
    /// `fmi3GetUInt8` (a type these FMUs have no variable of).
    pub fn get_uint8(&mut self, vr: &[u32], v: &mut [u8]) -> i32 {
        // SAFETY: arrays of the lengths passed.
        unsafe { (self.lib.f.get_uint8)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr(), v.len()) }
    }
    /// `fmi3DoStep`: (status, lastSuccessfulTime).
    pub fn do_step(&mut self, t: f64, h: f64) -> (i32, f64) {
        let (mut event, mut terminate, mut early, mut last) = (1u8, 1u8, 1u8, f64::NAN);
        // SAFETY: valid instance and out-pointers.
        let s = unsafe {
            (self.lib.f.do_step)(
                self.c,
                t,
                h,
                1,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            )
        };
        (s, last)
    }
    /// `fmi3GetFMUState` (a new state).
    pub fn get_state(&mut self) -> Result<State3, i32> {
        let mut p: C = std::ptr::null_mut();
        // SAFETY: valid instance, out-pointer to a NULL state.
        match unsafe { (self.lib.f.get_fmu_state)(self.c, &mut p) } {
            0 => Ok(State3(p)),
            s => Err(s),
        }
    }
    /// `fmi3SetFMUState`.
    pub fn set_state(&mut self, state: &State3) -> i32 {
        // SAFETY: a state this library made.
        unsafe { (self.lib.f.set_fmu_state)(self.c, state.0) }
    }
    /// `fmi3FreeFMUState`.
    pub fn free_state(&mut self, mut state: State3) -> i32 {
        // SAFETY: a state this library made, freed once.
        unsafe { (self.lib.f.free_fmu_state)(self.c, &mut state.0) }
    }
    /// `fmi3SerializedFMUStateSize` + `fmi3SerializeFMUState`.
    pub fn serialize(&mut self, state: &State3) -> Result<Vec<u8>, i32> {
        let mut n = 0usize;
        // SAFETY: valid instance and state, out-pointer to n.
        let s = unsafe { (self.lib.f.serialized_fmu_state_size)(self.c, state.0, &mut n) };
        if s != 0 {
            return Err(s);
        }
        let mut buf = vec![0u8; n];
        // SAFETY: buffer of n bytes.
        match unsafe { (self.lib.f.serialize_fmu_state)(self.c, state.0, buf.as_mut_ptr(), n) } {
            0 => Ok(buf),
            s => Err(s),
        }
    }
    /// `fmi3DeserializeFMUState` (a new state).
    pub fn deserialize(&mut self, bytes: &[u8]) -> Result<State3, i32> {
        let mut p: C = std::ptr::null_mut();
        // SAFETY: buffer of bytes.len() bytes, out-pointer to a NULL state.
        match unsafe {
            (self.lib.f.deserialize_fmu_state)(self.c, bytes.as_ptr(), bytes.len(), &mut p)
        } {
            0 => Ok(State3(p)),
            s => Err(s),
        }
    }
}

impl Drop for Slave3<'_> {
    fn drop(&mut self) {
        // SAFETY: the instance is freed exactly once, here.
        unsafe { (self.lib.f.free_instance)(self.c) }
    }
}
