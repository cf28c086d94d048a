//! A minimal FMI 2.0 Co-Simulation importer: loads a shared library with
//! `libloading`, resolves all 34 functions (as fmpy does) and wraps an
//! instance in [`Slave`]. Used by the tests, the benchmarks and `gpcmod demo`
//! to drive the FMUs exactly as a master does.

use super::{CallbackFunctions, CallbackLogger, FMI2_CO_SIMULATION};
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::Path;
use std::sync::Mutex;

type C = *mut c_void;

macro_rules! functions {
    ($($field:ident : $sym:literal : fn($($arg:ty),*) $(-> $ret:ty)?;)*) => {
        /// The resolved FMI functions.
        #[allow(missing_docs)]
        pub struct Functions {
            $(pub $field: unsafe extern "C" fn($($arg),*) $(-> $ret)?,)*
        }

        /// The names of the functions resolved.
        pub const FUNCTION_NAMES: &[&str] = &[$($sym),*];

        fn resolve(lib: &libloading::Library) -> Result<Functions, String> {
            Ok(Functions {
                $($field: {
                    // SAFETY: the symbol is declared with the signature of the
                    // FMI header (fmi2FunctionTypes.h, fmi3FunctionTypes.h).
                    let s: libloading::Symbol<unsafe extern "C" fn($($arg),*) $(-> $ret)?> =
                        unsafe { lib.get(concat!($sym, "\0").as_bytes()) }
                            .map_err(|e| format!("undefined symbol {}: {e}", $sym))?;
                    *s
                },)*
            })
        }
    };
}

pub(super) use functions;

/// Whether the upper halves of the vector registers SSE code writes
/// (YMM0–15 and the ZMM bits above them) are in use after the last call
/// into an FMU, as XGETBV(1) reports them (XINUSE bits 2 and 6): state an
/// exported function leaves in use makes the SSE code of the next FMU the
/// master steps several times slower (`clear_upper_vector_state` in
/// [`super::export`]). `None` where the CPU cannot tell: no AVX, or no
/// XGETBV with ECX = 1.
pub fn upper_vector_state_in_use() -> Option<bool> {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::__cpuid_count;
        // AVX detected means the OS enabled XSAVE (OSXSAVE), which XGETBV
        // needs; CPUID.(EAX = 0Dh, ECX = 1):EAX bit 2 says XGETBV takes
        // ECX = 1.
        if !std::arch::is_x86_feature_detected!("avx") {
            return None;
        }
        // SAFETY: CPUID exists on every x86_64 CPU and only reads
        // registers; the block is for toolchains before 1.87, where
        // `__cpuid_count` is an unsafe fn (the crate's rust-version is 1.86).
        #[allow(unused_unsafe)]
        let leaf = unsafe { __cpuid_count(0xD, 1) };
        if leaf.eax & (1 << 2) == 0 {
            return None;
        }
        // SAFETY: XSAVE is enabled by the OS and XGETBV with ECX = 1 is
        // supported (both checked just above); it only reads a register.
        let in_use = unsafe { xinuse() };
        Some(in_use & ((1 << 2) | (1 << 6)) != 0)
    }
    #[cfg(not(target_arch = "x86_64"))]
    None
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "xsave")]
unsafe fn xinuse() -> u64 {
    std::arch::x86_64::_xgetbv(1)
}

functions! {
    get_types_platform: "fmi2GetTypesPlatform": fn() -> *const c_char;
    get_version: "fmi2GetVersion": fn() -> *const c_char;
    set_debug_logging: "fmi2SetDebugLogging": fn(C, c_int, usize, *const *const c_char) -> c_int;
    instantiate: "fmi2Instantiate": fn(*const c_char, c_int, *const c_char, *const c_char, *const CallbackFunctions, c_int, c_int) -> C;
    free_instance: "fmi2FreeInstance": fn(C);
    setup_experiment: "fmi2SetupExperiment": fn(C, c_int, f64, f64, c_int, f64) -> c_int;
    enter_initialization_mode: "fmi2EnterInitializationMode": fn(C) -> c_int;
    exit_initialization_mode: "fmi2ExitInitializationMode": fn(C) -> c_int;
    terminate: "fmi2Terminate": fn(C) -> c_int;
    reset: "fmi2Reset": fn(C) -> c_int;
    get_real: "fmi2GetReal": fn(C, *const u32, usize, *mut f64) -> c_int;
    get_integer: "fmi2GetInteger": fn(C, *const u32, usize, *mut c_int) -> c_int;
    get_boolean: "fmi2GetBoolean": fn(C, *const u32, usize, *mut c_int) -> c_int;
    get_string: "fmi2GetString": fn(C, *const u32, usize, *mut *const c_char) -> c_int;
    set_real: "fmi2SetReal": fn(C, *const u32, usize, *const f64) -> c_int;
    set_integer: "fmi2SetInteger": fn(C, *const u32, usize, *const c_int) -> c_int;
    set_boolean: "fmi2SetBoolean": fn(C, *const u32, usize, *const c_int) -> c_int;
    set_string: "fmi2SetString": fn(C, *const u32, usize, *const *const c_char) -> c_int;
    get_fmu_state: "fmi2GetFMUstate": fn(C, *mut C) -> c_int;
    set_fmu_state: "fmi2SetFMUstate": fn(C, C) -> c_int;
    free_fmu_state: "fmi2FreeFMUstate": fn(C, *mut C) -> c_int;
    serialized_fmu_state_size: "fmi2SerializedFMUstateSize": fn(C, C, *mut usize) -> c_int;
    serialize_fmu_state: "fmi2SerializeFMUstate": fn(C, C, *mut c_char, usize) -> c_int;
    deserialize_fmu_state: "fmi2DeSerializeFMUstate": fn(C, *const c_char, usize, *mut C) -> c_int;
    get_directional_derivative: "fmi2GetDirectionalDerivative": fn(C, *const u32, usize, *const u32, usize, *const f64, *mut f64) -> c_int;
    set_real_input_derivatives: "fmi2SetRealInputDerivatives": fn(C, *const u32, usize, *const c_int, *const f64) -> c_int;
    get_real_output_derivatives: "fmi2GetRealOutputDerivatives": fn(C, *const u32, usize, *const c_int, *mut f64) -> c_int;
    do_step: "fmi2DoStep": fn(C, f64, f64, c_int) -> c_int;
    cancel_step: "fmi2CancelStep": fn(C) -> c_int;
    get_status: "fmi2GetStatus": fn(C, c_int, *mut c_int) -> c_int;
    get_real_status: "fmi2GetRealStatus": fn(C, c_int, *mut f64) -> c_int;
    get_integer_status: "fmi2GetIntegerStatus": fn(C, c_int, *mut c_int) -> c_int;
    get_boolean_status: "fmi2GetBooleanStatus": fn(C, c_int, *mut c_int) -> c_int;
    get_string_status: "fmi2GetStringStatus": fn(C, c_int, *mut *const c_char) -> c_int;
}

/// A loaded FMU binary.
pub struct Library {
    f: Functions,
    _lib: libloading::Library,
}

/// Messages the logger received: (status, category, text).
#[derive(Debug, Default)]
pub struct LogSink(Mutex<Vec<(i32, String, String)>>);

impl LogSink {
    /// Records one message.
    pub fn push(&self, status: i32, category: String, message: String) {
        if let Ok(mut v) = self.0.lock() {
            v.push((status, category, message));
        }
    }

    /// Takes the messages received so far.
    pub fn take(&self) -> Vec<(i32, String, String)> {
        std::mem::take(&mut *self.0.lock().unwrap_or_else(|e| e.into_inner()))
    }
}

pub(super) fn text(p: *const c_char) -> String {
    if p.is_null() {
        return String::new();
    }
    // SAFETY: the FMU passes NUL-terminated strings valid during the call.
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}

/// Our logger reads only the fixed arguments; the FMU passes the finished
/// message as the format with '%' doubled, which is undone here.
unsafe extern "C" fn collect(
    env: *mut c_void,
    _name: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    if env.is_null() {
        return;
    }
    // SAFETY: `env` is the LogSink of the Slave that owns the instance.
    let sink = unsafe { &*(env as *const LogSink) };
    let msg = text(message).replace("%%", "%");
    if let Ok(mut v) = sink.0.lock() {
        v.push((status, text(category), msg));
    }
}

extern "C" {
    fn calloc(n: usize, size: usize) -> *mut c_void;
    fn free(p: *mut c_void);
}

unsafe extern "C" fn alloc_memory(n: usize, size: usize) -> *mut c_void {
    // SAFETY: libc calloc.
    unsafe { calloc(n, size) }
}

unsafe extern "C" fn free_memory(p: *mut c_void) {
    // SAFETY: libc free of a pointer from calloc.
    unsafe { free(p) }
}

impl Library {
    /// Loads `path` and resolves every FMI 2.0 CS function.
    pub fn load(path: &Path) -> Result<Library, String> {
        // SAFETY: loading runs the library's initialisers; these are our own FMU binaries.
        let lib = unsafe { libloading::Library::new(path) }
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let f = resolve(&lib)?;
        Ok(Library { f, _lib: lib })
    }

    /// The raw functions (for tests of misuse with NULL pointers).
    pub fn functions(&self) -> &Functions {
        &self.f
    }

    /// `fmi2GetVersion`.
    pub fn version(&self) -> String {
        // SAFETY: takes no arguments, returns a static string.
        text(unsafe { (self.f.get_version)() })
    }

    /// `fmi2Instantiate` (Co-Simulation) of the model with `guid`.
    pub fn instantiate(
        &self,
        name: &str,
        guid: &str,
        resource_uri: Option<&str>,
        logging_on: bool,
    ) -> Result<Slave<'_>, Vec<(i32, String, String)>> {
        self.instantiate_as(name, guid, resource_uri, logging_on, FMI2_CO_SIMULATION)
    }

    /// `fmi2Instantiate` with an explicit `fmuType` (to test refusals).
    pub fn instantiate_as(
        &self,
        name: &str,
        guid: &str,
        resource_uri: Option<&str>,
        logging_on: bool,
        fmu_type: c_int,
    ) -> Result<Slave<'_>, Vec<(i32, String, String)>> {
        let sink = Box::new(LogSink::default());
        // SAFETY: our logger has the fixed parameters of fmi2CallbackLogger
        // and reads no variadic arguments; on the C ABIs we target, fixed
        // arguments are passed alike to variadic and non-variadic functions.
        let logger: CallbackLogger = unsafe {
            std::mem::transmute::<
                unsafe extern "C" fn(
                    *mut c_void,
                    *const c_char,
                    c_int,
                    *const c_char,
                    *const c_char,
                ),
                CallbackLogger,
            >(collect)
        };
        let callbacks = Box::new(CallbackFunctions {
            logger: Some(logger),
            allocate_memory: Some(alloc_memory),
            free_memory: Some(free_memory),
            step_finished: None,
            component_environment: &*sink as *const LogSink as *mut c_void,
        });
        let cname = CString::new(name).unwrap_or_default();
        let cguid = CString::new(guid).unwrap_or_default();
        let curi = resource_uri.map(|u| CString::new(u).unwrap_or_default());
        // SAFETY: all pointers are valid for the call; `callbacks` and `sink`
        // live in the Slave as long as the instance.
        let c = unsafe {
            (self.f.instantiate)(
                cname.as_ptr(),
                fmu_type,
                cguid.as_ptr(),
                curi.as_ref().map_or(std::ptr::null(), |u| u.as_ptr()),
                &*callbacks,
                0,
                logging_on as c_int,
            )
        };
        if c.is_null() {
            return Err(sink.take());
        }
        Ok(Slave {
            lib: self,
            c,
            sink,
            _callbacks: callbacks,
        })
    }
}

/// One FMU instance.
pub struct Slave<'a> {
    lib: &'a Library,
    c: C,
    sink: Box<LogSink>,
    _callbacks: Box<CallbackFunctions>,
}

// SAFETY: the instances are independent (no global mutable state,
// canBeInstantiatedOnlyOncePerProcess = false); a Slave is used by one
// thread at a time through &mut.
unsafe impl Send for Slave<'_> {}

/// A saved `fmi2FMUstate`, freed with [`Slave::free_state`].
#[derive(Debug)]
pub struct State(C);

// SAFETY: the state is plain data owned by the FMU; it is only used with
// its own Slave.
unsafe impl Send for State {}

impl Slave<'_> {
    /// The raw component (for tests of misuse).
    pub fn component(&self) -> *mut c_void {
        self.c
    }
    /// Messages logged so far.
    pub fn messages(&self) -> Vec<(i32, String, String)> {
        self.sink.take()
    }
    /// `fmi2SetDebugLogging`.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> i32 {
        let c: Vec<CString> = categories
            .iter()
            .map(|s| CString::new(*s).unwrap_or_default())
            .collect();
        let p: Vec<*const c_char> = c.iter().map(|s| s.as_ptr()).collect();
        // SAFETY: valid component and array of p.len() strings.
        unsafe { (self.lib.f.set_debug_logging)(self.c, on as c_int, p.len(), p.as_ptr()) }
    }
    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> i32 {
        // SAFETY: valid component.
        unsafe {
            (self.lib.f.setup_experiment)(
                self.c,
                0,
                0.0,
                start,
                stop.is_some() as c_int,
                stop.unwrap_or(0.0),
            )
        }
    }
    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> i32 {
        // SAFETY: valid component.
        unsafe { (self.lib.f.enter_initialization_mode)(self.c) }
    }
    /// `fmi2ExitInitializationMode`.
    pub fn exit_initialization_mode(&mut self) -> i32 {
        // SAFETY: valid component.
        unsafe { (self.lib.f.exit_initialization_mode)(self.c) }
    }
    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> i32 {
        // SAFETY: valid component.
        unsafe { (self.lib.f.terminate)(self.c) }
    }
    /// `fmi2Reset`.
    pub fn reset(&mut self) -> i32 {
        // SAFETY: valid component.
        unsafe { (self.lib.f.reset)(self.c) }
    }
    /// `fmi2SetReal`.
    pub fn set_real(&mut self, vr: &[u32], v: &[f64]) -> i32 {
        assert_eq!(vr.len(), v.len());
        // SAFETY: arrays of equal length.
        unsafe { (self.lib.f.set_real)(self.c, vr.as_ptr(), vr.len(), v.as_ptr()) }
    }
    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vr: &[u32], v: &mut [f64]) -> i32 {
        assert_eq!(vr.len(), v.len());
        // SAFETY: arrays of equal length.
        unsafe { (self.lib.f.get_real)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr()) }
    }
    /// `fmi2SetInteger`.
    pub fn set_integer(&mut self, vr: &[u32], v: &[i32]) -> i32 {
        assert_eq!(vr.len(), v.len());
        // SAFETY: arrays of equal length.
        unsafe { (self.lib.f.set_integer)(self.c, vr.as_ptr(), vr.len(), v.as_ptr()) }
    }
    /// `fmi2GetInteger`.
    pub fn get_integer(&mut self, vr: &[u32], v: &mut [i32]) -> i32 {
        assert_eq!(vr.len(), v.len());
        // SAFETY: arrays of equal length.
        unsafe { (self.lib.f.get_integer)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr()) }
    }
    /// `fmi2SetBoolean`.
    pub fn set_boolean(&mut self, vr: &[u32], v: &[bool]) -> i32 {
        let v: Vec<c_int> = v.iter().map(|b| *b as c_int).collect();
        // SAFETY: arrays of equal length.
        unsafe { (self.lib.f.set_boolean)(self.c, vr.as_ptr(), vr.len().min(v.len()), v.as_ptr()) }
    }
    /// `fmi2DoStep`.
    pub fn do_step(&mut self, t: f64, h: f64) -> i32 {
        // SAFETY: valid component.
        unsafe { (self.lib.f.do_step)(self.c, t, h, 1) }
    }
    /// `fmi2GetFMUstate` (a new state).
    pub fn get_state(&mut self) -> Result<State, i32> {
        let mut p: C = std::ptr::null_mut();
        // SAFETY: valid component, out-pointer to a NULL state.
        let s = unsafe { (self.lib.f.get_fmu_state)(self.c, &mut p) };
        if s == 0 {
            Ok(State(p))
        } else {
            Err(s)
        }
    }
    /// `fmi2SetFMUstate`.
    pub fn set_state(&mut self, state: &State) -> i32 {
        // SAFETY: a state this instance's library made.
        unsafe { (self.lib.f.set_fmu_state)(self.c, state.0) }
    }
    /// `fmi2FreeFMUstate`.
    pub fn free_state(&mut self, mut state: State) -> i32 {
        // SAFETY: a state this instance's library made, freed once.
        unsafe { (self.lib.f.free_fmu_state)(self.c, &mut state.0) }
    }
    /// `fmi2SerializedFMUstateSize` + `fmi2SerializeFMUstate`.
    pub fn serialize(&mut self, state: &State) -> Result<Vec<u8>, i32> {
        let mut n = 0usize;
        // SAFETY: valid component and state, out-pointer to n.
        let s = unsafe { (self.lib.f.serialized_fmu_state_size)(self.c, state.0, &mut n) };
        if s != 0 {
            return Err(s);
        }
        let mut buf = vec![0u8; n];
        // SAFETY: buffer of n bytes.
        let s = unsafe {
            (self.lib.f.serialize_fmu_state)(self.c, state.0, buf.as_mut_ptr() as *mut c_char, n)
        };
        if s == 0 {
            Ok(buf)
        } else {
            Err(s)
        }
    }
    /// `fmi2DeSerializeFMUstate` (a new state).
    pub fn deserialize(&mut self, bytes: &[u8]) -> Result<State, i32> {
        let mut p: C = std::ptr::null_mut();
        // SAFETY: buffer of bytes.len() bytes, out-pointer to a NULL state.
        let s = unsafe {
            (self.lib.f.deserialize_fmu_state)(
                self.c,
                bytes.as_ptr() as *const c_char,
                bytes.len(),
                &mut p,
            )
        };
        if s == 0 {
            Ok(State(p))
        } else {
            Err(s)
        }
    }
}

impl Drop for Slave<'_> {
    fn drop(&mut self) {
        // SAFETY: the component is freed exactly once, here.
        unsafe { (self.lib.f.free_instance)(self.c) }
    }
}
