//! FMI 2.0 and 3.0 Co-Simulation: three FMUs (`GpcMod`, `FlexibleLink`,
//! `HydraulicArm`) served by this one library, which dispatches on the GUID
//! given to `fmi2Instantiate` or the token given to
//! `fmi3InstantiateCoSimulation`.
//!
//! - [`variables`]: the variable table each model declares — the runtime's
//!   checks and the `modelDescription.xml` of [`description`] (FMI 2) and
//!   [`description3`] (FMI 3) come from it;
//! - [`machine`]: the table of calls allowed per FMI state;
//! - [`instance`]: one instance's semantics, in safe Rust;
//! - [`models`]: one module per FMU;
//! - [`setup`]: the FMU parameters that reproduce a closed-loop scenario;
//! - [`ssp`]: that set-up as an SSP 1.0 system structure;
//! - [`master`]: a fixed-step master over the C ABI (tests, demo);
//! - [`ffi`]: the exported C functions and a loader for them (all `unsafe`).

pub mod description;
pub mod description3;
pub mod ffi;
pub mod instance;
pub mod machine;
pub mod master;
pub mod models;
pub mod setup;
pub mod ssp;
pub mod variables;
