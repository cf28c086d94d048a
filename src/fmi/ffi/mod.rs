//! The C ABI, and the only `unsafe` code of the crate besides the test
//! allocator: [`export`] is the FMI 2.0 Co-Simulation API this library
//! exports (all 34 functions), [`export3`] the FMI 3.0 one (all 75) over
//! the same instances; [`import`] and [`import3`] load such a library as a
//! master does (for tests, benchmarks and the demo).

pub mod export;
pub mod export3;
pub mod import;
pub mod import3;

use std::ffi::{c_char, c_int, c_void};

/// `fmi2CallbackLogger` (variadic: the message is a printf format).
pub type CallbackLogger =
    unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char, ...);

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct CallbackFunctions {
    /// Logger.
    pub logger: Option<CallbackLogger>,
    /// calloc-like allocator (unused: `canNotUseMemoryManagementFunctions`).
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// free-like deallocator (unused).
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// Asynchronous step callback (unused).
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    /// Passed back to the logger.
    pub component_environment: *mut c_void,
}

/// fmi2Type: ModelExchange.
pub const FMI2_MODEL_EXCHANGE: c_int = 0;
/// fmi2Type: CoSimulation.
pub const FMI2_CO_SIMULATION: c_int = 1;
