//! One FMU instance: the FMI 2.0 Co-Simulation semantics in safe Rust.
//! Every public method checks the call against [`machine::allowed`](super::machine::allowed) and the
//! variable table, and reports problems through the instance's logger; the
//! C functions of [`crate::fmi::ffi`] only convert pointers and call these.
//!
//! A call rejected with [`Status::Error`] because of its arguments or the
//! state has no effect. A failure inside the model (numerical breakdown)
//! moves the instance to [`FmuState::Error`], from which only getters,
//! `fmi2Reset` and `fmi2FreeInstance` help.

use super::machine::{allowed, Call, FmuState};
use super::models::{self, ModelKind, Runtime};
use super::variables::{Causality, ModelSpec, Values, Variability, FMI3_TIME_VR, LOG_CATEGORIES};
use crate::snapshot::{SnapshotReader, SnapshotWriter};

/// `fmi2Status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum Status {
    /// fmi2OK.
    Ok = 0,
    /// fmi2Warning.
    Warning = 1,
    /// fmi2Discard.
    Discard = 2,
    /// fmi2Error.
    Error = 3,
    /// fmi2Fatal.
    Fatal = 4,
    /// fmi2Pending.
    Pending = 5,
}

/// The C API an instance was created through. It decides the function
/// names in messages, the type each variable is read and written as, and
/// the identifier its model is found by (FMI 2 GUID, FMI 3
/// instantiation token); everything else is the same instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Api {
    /// FMI 2.0 Co-Simulation.
    Fmi2,
    /// FMI 3.0 Co-Simulation.
    Fmi3,
}

impl Api {
    /// The C function of this API named `base` without its prefix
    /// ("DoStep" → "fmi2DoStep" / "fmi3DoStep"; FMI 3 spells FMUState and
    /// Deserialize).
    pub fn function(self, base: &str) -> String {
        match self {
            Api::Fmi2 => format!("fmi2{base}"),
            Api::Fmi3 => format!(
                "fmi3{}",
                base.replace("FMUstate", "FMUState")
                    .replace("DeSerialize", "Deserialize")
            ),
        }
    }
}

/// Receives (status, category, message).
pub type Logger = Box<dyn FnMut(Status, &str, &str) + Send>;

/// A saved instance (`fmi2FMUstate`).
#[derive(Debug, Clone)]
pub struct Snapshot {
    guid: String,
    state: FmuState,
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    values: Values,
    runtime: Option<Box<dyn Runtime>>,
}

/// The serialized state's format: this magic and version, the GUID, the
/// instance's state code, times and values, the model's dynamic state as a
/// length-prefixed section, then an FNV-1a checksum of everything before
/// it. The version changes whenever a model's state layout does.
pub const STATE_MAGIC: &[u8] = b"gpcmod-fmu-state-v6";

/// FNV-1a, 64 bits: detects any altered, truncated or extended blob (a
/// flipped bit changes it; it is not a defence against forgery).
fn checksum(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x100_0000_01b3)
    })
}

/// The most work one `fmi2DoStep` may do, whatever the master asks, in
/// plant sub-steps (a flexible-link sample is one, a hydraulic-arm sample
/// `substeps`): the largest allowed step takes 0.21 s for the link (h = 1 µs,
/// a 10 s step) and 1.1 s for the arm (h = 1 µs, 1000 sub-steps, a 10 ms
/// step) on the project's machine. A longer communication step is refused
/// up front.
pub const MAX_PLANT_WORK_PER_STEP: f64 = 1e7;
/// The same bound for `GpcMod`, in GPC row operations: samples × (N2 ×
/// (Nu + 1) + 16 + (2·n_max + b_extra)²/16), the last two terms a sample's
/// estimator and bookkeeping; the largest allowed step at the largest
/// horizons (N2 = 1000, Nu = 50: 1950 samples) takes 2.5 s.
pub const MAX_CONTROLLER_WORK_PER_STEP: f64 = 1e8;

/// An instance.
pub struct Instance {
    api: Api,
    kind: &'static ModelKind,
    name: String,
    state: FmuState,
    values: Values,
    runtime: Option<Box<dyn Runtime>>,
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    /// Which log categories are switched on (all follow `loggingOn` of
    /// fmi2Instantiate, then fmi2SetDebugLogging).
    categories: [bool; LOG_CATEGORIES.len()],
    logger: Logger,
    resource_dir: Option<std::path::PathBuf>,
}

impl std::fmt::Debug for Instance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Instance")
            .field("model", &self.spec().identifier)
            .field("name", &self.name)
            .field("state", &self.state)
            .field("time", &self.time)
            .finish()
    }
}

/// Decodes a `file:` URI (`file:///a%20b/`, `file:/a/`, `file://localhost/a`)
/// to a path; other schemes give `None`.
pub fn decode_file_uri(uri: &str) -> Option<std::path::PathBuf> {
    let rest = uri.strip_prefix("file:")?;
    let path = if let Some(r) = rest.strip_prefix("//") {
        // authority: empty or localhost
        let slash = r.find('/')?;
        let (host, p) = r.split_at(slash);
        if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
            return None;
        }
        p
    } else {
        rest
    };
    let bytes = path.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    Some(std::path::PathBuf::from(String::from_utf8(out).ok()?))
}

impl Instance {
    /// `fmi2Instantiate` for Co-Simulation: the model is chosen by `guid`.
    /// Errors are reported through `logger` too.
    pub fn instantiate(
        api: Api,
        name: &str,
        token: &str,
        resource_dir: Option<std::path::PathBuf>,
        logging_on: bool,
        mut logger: Logger,
    ) -> Option<Instance> {
        let Some(kind) = models::by_token(api, token) else {
            let known: Vec<String> = models::KINDS
                .iter()
                .map(|k| format!("{} {}", (k.spec)().identifier, (k.spec)().token(api)))
                .collect();
            let (function, what) = match api {
                Api::Fmi2 => ("fmi2Instantiate", "GUID"),
                Api::Fmi3 => ("fmi3InstantiateCoSimulation", "instantiationToken"),
            };
            logger(
                Status::Error,
                "logStatusError",
                &format!(
                    "{function}: unknown {what} {token}; this library provides {}",
                    known.join(", ")
                ),
            );
            return None;
        };
        let spec = (kind.spec)();
        let mut inst = Instance {
            api,
            kind,
            name: name.to_string(),
            state: FmuState::Instantiated,
            values: spec.start_values(),
            runtime: None,
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            categories: [logging_on; LOG_CATEGORIES.len()],
            logger,
            resource_dir,
        };
        inst.event(format!(
            "instantiated {} ({})",
            spec.identifier,
            spec.token(api)
        ));
        Some(inst)
    }

    /// The variable table.
    pub fn spec(&self) -> &'static ModelSpec {
        (self.kind.spec)()
    }

    /// The model's identifier in this instance's API (GUID or token).
    pub fn token(&self) -> &'static str {
        self.spec().token(self.api)
    }

    /// The C API this instance serves.
    pub fn api(&self) -> Api {
        self.api
    }

    /// Current state.
    pub fn state(&self) -> FmuState {
        self.state
    }

    /// Current time.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The decoded resource directory, if the master gave a `file:` URI.
    pub fn resource_dir(&self) -> Option<&std::path::Path> {
        self.resource_dir.as_deref()
    }

    fn log(&mut self, status: Status, category: &str, msg: &str) {
        let always = matches!(status, Status::Error | Status::Fatal);
        let enabled = LOG_CATEGORIES
            .iter()
            .position(|(c, _)| *c == category)
            .is_some_and(|i| self.categories[i]);
        if always || enabled {
            (self.logger)(status, category, msg);
        }
    }

    /// Reports an error and returns [`Status::Error`].
    pub fn error(&mut self, msg: impl AsRef<str>) -> Status {
        let msg = format!("{}: {}", self.name, msg.as_ref());
        self.log(Status::Error, "logStatusError", &msg);
        Status::Error
    }

    fn event(&mut self, msg: String) {
        self.log(Status::Ok, "logEvents", &msg);
    }

    /// Traces an API call (category `logCalls`).
    pub fn trace(&mut self, msg: impl FnOnce() -> String) {
        if self.categories[LOG_CATEGORIES.len() - 1] {
            let m = msg();
            self.log(Status::Ok, "logCalls", &m);
        }
    }

    /// Checks `call` against the state table; `base` names the C function
    /// without its prefix (see [`Api::function`]).
    fn check(&mut self, call: Call, base: &str) -> Result<(), Status> {
        if allowed(call, self.state) {
            Ok(())
        } else {
            Err(self.refuse(base))
        }
    }

    /// Reports that the C function `base` is not allowed in this state.
    fn refuse(&mut self, base: &str) -> Status {
        let function = self.api.function(base);
        self.error(format!(
            "{function} is not allowed in state {:?}",
            self.state
        ))
    }

    /// The C function `base` of this instance's API, for messages.
    fn function(&self, base: &str) -> String {
        self.api.function(base)
    }

    /// `fmi2SetDebugLogging`: switches the listed categories to `on`, or all
    /// of them if none is listed; unknown categories are rejected. Error
    /// messages are delivered regardless.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Status {
        let mut idx = Vec::with_capacity(categories.len());
        for c in categories {
            match LOG_CATEGORIES.iter().position(|(n, _)| n == c) {
                Some(i) => idx.push(i),
                None => {
                    let known: Vec<&str> = LOG_CATEGORIES.iter().map(|c| c.0).collect();
                    let function = self.function("SetDebugLogging");
                    return self.error(format!(
                        "{function}: unknown category \"{c}\" (declared: {})",
                        known.join(", ")
                    ));
                }
            }
        }
        if categories.is_empty() {
            self.categories = [on; LOG_CATEGORIES.len()];
        } else {
            for i in idx {
                self.categories[i] = on;
            }
        }
        Status::Ok
    }

    /// `fmi2SetupExperiment` (the tolerance is not used: fixed-step models).
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Status {
        if let Err(s) = self.check(Call::SetupExperiment, "SetupExperiment") {
            return s;
        }
        self.set_experiment("SetupExperiment", start, stop)
    }

    fn set_experiment(&mut self, base: &str, start: f64, stop: Option<f64>) -> Status {
        if !start.is_finite() || stop.is_some_and(|s| !s.is_finite() || s < start) {
            let function = self.function(base);
            return self.error(format!(
                "{function}: startTime = {start}, stopTime = {stop:?}: need finite times with stopTime ≥ startTime"
            ));
        }
        self.start_time = start;
        self.time = start;
        self.stop_time = stop;
        Status::Ok
    }

    /// `fmi3EnterInitializationMode`: FMI 3 sets the experiment's times
    /// here (FMI 2 in `fmi2SetupExperiment`); the tolerance is not used.
    pub fn enter_initialization_mode_at(&mut self, start: f64, stop: Option<f64>) -> Status {
        if let Err(s) = self.check(Call::EnterInitializationMode, "EnterInitializationMode") {
            return s;
        }
        match self.set_experiment("EnterInitializationMode", start, stop) {
            Status::Ok => {
                self.state = FmuState::InitializationMode;
                Status::Ok
            }
            s => s,
        }
    }

    /// A call whose only effect is a state change.
    fn transition(&mut self, call: Call, base: &str, to: FmuState) -> Status {
        match self.check(call, base) {
            Ok(()) => {
                self.state = to;
                Status::Ok
            }
            Err(s) => s,
        }
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> Status {
        self.transition(
            Call::EnterInitializationMode,
            "EnterInitializationMode",
            FmuState::InitializationMode,
        )
    }

    fn build(&mut self) -> Result<(), Status> {
        let mut values = self.values.clone();
        let built = (self.kind.build)(&mut values, self.start_time).and_then(|rt| {
            let spec = self.spec();
            match spec
                .variables
                .iter()
                .zip(&values.0)
                .find(|(v, x)| v.causality == Causality::Output && !x.is_finite())
            {
                Some((v, x)) => Err(crate::Error::Numerical {
                    context: "initialisation",
                    reason: format!("the initial {} is {x}", v.name),
                }),
                None => Ok(rt),
            }
        });
        match built {
            Ok(rt) => {
                self.values = values;
                self.runtime = Some(rt);
                Ok(())
            }
            Err(e) => Err(self.error(format!("the parameters do not describe a valid model: {e}"))),
        }
    }

    /// `fmi2ExitInitializationMode`: builds the model from its parameters.
    pub fn exit_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.check(Call::ExitInitializationMode, "ExitInitializationMode") {
            return s;
        }
        if let Err(s) = self.build() {
            return s;
        }
        self.time = self.start_time;
        self.state = FmuState::StepComplete;
        self.event(format!("initialized at t = {}", self.time));
        Status::Ok
    }

    /// Moves to the error state (after an internal failure the shell
    /// caught): only getters, fmi2Reset, fmi2SetFMUstate and
    /// fmi2FreeInstance are allowed.
    pub fn fail(&mut self) {
        self.state = FmuState::Error;
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Status {
        self.transition(Call::Terminate, "Terminate", FmuState::Terminated)
    }

    /// `fmi2Reset`: back to the state after fmi2Instantiate (start values,
    /// no model, t = 0); the logging settings are kept.
    pub fn reset(&mut self) -> Status {
        self.values = self.spec().start_values();
        self.runtime = None;
        self.time = 0.0;
        self.start_time = 0.0;
        self.stop_time = None;
        self.state = FmuState::Instantiated;
        self.event("reset".into());
        Status::Ok
    }

    /// The C getter or setter (`call` is [`Call::Get`] or [`Call::Set`])
    /// of the FMI type `access`, for messages.
    fn accessor(&self, call: Call, access: &str) -> String {
        let verb = if call == Call::Get { "Get" } else { "Set" };
        self.function(&format!("{verb}{access}"))
    }

    /// The FMI type a variable of type `ty` is read and written as in this
    /// instance's API.
    pub fn access_of(&self, ty: super::variables::VarType) -> &'static str {
        match self.api {
            Api::Fmi2 => ty.access(),
            Api::Fmi3 => ty.access_fmi3(),
        }
    }

    fn variable_for(
        &mut self,
        vr: u32,
        access: &str,
        call: Call,
    ) -> Result<&'static super::variables::Variable, Status> {
        let spec = self.spec();
        let Some(v) = spec.variables.get(vr as usize) else {
            let function = self.accessor(call, access);
            return Err(self.error(format!(
                "{function}: no variable with value reference {vr} ({} has 0..={})",
                spec.identifier,
                spec.variables.len() - 1
            )));
        };
        let declared = self.access_of(v.ty);
        if declared != access {
            let function = self.accessor(call, access);
            return Err(self.error(format!(
                "{function}: variable \"{}\" (vr {vr}) is {declared}, not {access}",
                v.name,
            )));
        }
        Ok(v)
    }

    /// `fmi2Get{Real,Integer,Boolean}`, `fmi3Get{Float64,Int32,Int64,Boolean}`:
    /// `access` names the FMI type ([`access_of`](Self::access_of)); values
    /// are returned as f64.
    pub fn get(&mut self, access: &str, vrs: &[u32], out: &mut [f64]) -> Status {
        if !allowed(Call::Get, self.state) {
            return self.refuse(&format!("Get{access}"));
        }
        if self.state == FmuState::InitializationMode && self.runtime.is_none() {
            // Outputs in initialization mode follow from the parameters set so far.
            if let Err(s) = self.build() {
                return s;
            }
        }
        for (i, vr) in vrs.iter().enumerate() {
            if let Err(s) = self.variable_for(*vr, access, Call::Get) {
                return s;
            }
            out[i] = self.values.get(*vr);
        }
        Status::Ok
    }

    /// `fmi2Set{Real,Integer,Boolean}` with the per-variable rules: outputs
    /// never; fixed parameters before initialisation ends; tunable parameters
    /// and inputs also while stepping. Every value is checked against the
    /// table (finite, range, integral, enumeration item); tunable changes
    /// while stepping are applied to the model at once. All or nothing.
    pub fn set(&mut self, access: &str, vrs: &[u32], vals: &[f64]) -> Status {
        if !allowed(Call::Set, self.state) {
            return self.refuse(&format!("Set{access}"));
        }
        let stepping = self.state == FmuState::StepComplete;
        let mut structural = false;
        let mut tunable = false;
        for (vr, x) in vrs.iter().zip(vals) {
            let v = match self.variable_for(*vr, access, Call::Set) {
                Ok(v) => v,
                Err(s) => return s,
            };
            match (v.causality, v.variability) {
                (Causality::Output, _) => {
                    let function = self.accessor(Call::Set, access);
                    return self.error(format!(
                        "{function}: \"{}\" is an output and cannot be set",
                        v.name
                    ));
                }
                (Causality::Parameter, Variability::Fixed) if stepping => {
                    let (function, exit, reset) = (
                        self.accessor(Call::Set, access),
                        self.function("ExitInitializationMode"),
                        self.function("Reset"),
                    );
                    return self.error(format!(
                        "{function}: \"{}\" is a fixed parameter: set it before {exit} (or after {reset})",
                        v.name
                    ));
                }
                (Causality::Parameter, Variability::Fixed) => structural = true,
                (Causality::Parameter, _) => tunable = true,
                _ => {}
            }
            let spec = self.spec();
            if let Err(e) = v.check(*x, &spec.enums) {
                let function = self.accessor(Call::Set, access);
                return self.error(format!("{function}: {e}"));
            }
        }
        if stepping && tunable {
            let mut values = self.values.clone();
            for (vr, x) in vrs.iter().zip(vals) {
                values.set(*vr, *x);
            }
            let Some(rt) = self.runtime.as_mut() else {
                let function = self.accessor(Call::Set, access);
                return self.error(format!("{function}: the instance has no model"));
            };
            let mut probe = rt.clone_box();
            if let Err(e) = probe.retune(&values) {
                let function = self.accessor(Call::Set, access);
                return self.error(format!(
                    "{function}: rejected, the model was left unchanged: {e}"
                ));
            }
            self.runtime = Some(probe);
        }
        for (vr, x) in vrs.iter().zip(vals) {
            self.values.set(*vr, *x);
        }
        if self.state == FmuState::InitializationMode && (structural || tunable) {
            // Rebuilt at the next output read or at fmi2ExitInitializationMode.
            self.runtime = None;
        }
        Status::Ok
    }

    /// The value references `vrs` of an FMI 3 call that transfers
    /// `n_values` values, as references of the table: `None` if every one
    /// is a scalar of the table (then they are already), else each array
    /// expanded to its elements and `time` kept as [`FMI3_TIME_VR`]. An
    /// unknown reference or a count other than the elements' is an error.
    fn fmi3_elements(
        &mut self,
        call: Call,
        access: &str,
        vrs: &[u32],
        n_values: usize,
    ) -> Result<Option<Vec<u32>>, Status> {
        let lengths = &self.spec().fmi3_lengths;
        if n_values == vrs.len() && vrs.iter().all(|vr| lengths.get(*vr as usize) == Some(&1)) {
            return Ok(None);
        }
        let mut elements = Vec::with_capacity(n_values);
        for &vr in vrs {
            match lengths.get(vr as usize) {
                _ if vr == FMI3_TIME_VR => elements.push(vr),
                Some(&n) if n > 0 => elements.extend(vr..vr + n),
                _ => {
                    let function = self.accessor(call, access);
                    return Err(self.error(format!(
                        "{function}: no variable with value reference {vr} (an array is referenced by its first element's)"
                    )));
                }
            }
        }
        if elements.len() != n_values {
            let function = self.accessor(call, access);
            return Err(self.error(format!(
                "{function}: nValues = {n_values} but the {} value references hold {} values",
                vrs.len(),
                elements.len()
            )));
        }
        Ok(Some(elements))
    }

    /// `fmi3Get{Float64,Int32,Int64,Boolean}`: `vrs` are FMI 3 value
    /// references (an array's is that of its first element; `time` is
    /// [`FMI3_TIME_VR`]), `out` holds `nValues` values.
    pub fn get_fmi3(&mut self, access: &str, vrs: &[u32], out: &mut [f64]) -> Status {
        let elements = match self.fmi3_elements(Call::Get, access, vrs, out.len()) {
            Ok(None) => return self.get(access, vrs, out),
            Ok(Some(e)) => e,
            Err(s) => return s,
        };
        if !allowed(Call::Get, self.state) {
            return self.refuse(&format!("Get{access}"));
        }
        for (k, vr) in elements.iter().enumerate() {
            if *vr == FMI3_TIME_VR && access == "Float64" {
                out[k] = self.time;
                continue;
            }
            let s = self.get(access, std::slice::from_ref(vr), &mut out[k..k + 1]);
            if s != Status::Ok {
                return s;
            }
        }
        Status::Ok
    }

    /// `fmi3Set{Float64,Int32,Int64,Boolean}`, as [`get_fmi3`](Self::get_fmi3)
    /// for the references and as [`set`](Self::set) for the rules: all or
    /// nothing.
    pub fn set_fmi3(&mut self, access: &str, vrs: &[u32], vals: &[f64]) -> Status {
        match self.fmi3_elements(Call::Set, access, vrs, vals.len()) {
            Ok(None) => self.set(access, vrs, vals),
            Ok(Some(e)) if e.contains(&FMI3_TIME_VR) => {
                let function = self.accessor(Call::Set, access);
                self.error(format!(
                    "{function}: time (vr {FMI3_TIME_VR}) is the independent variable and cannot be set"
                ))
            }
            Ok(Some(e)) => self.set(access, &e, vals),
            Err(s) => s,
        }
    }

    /// Getting or setting `n` variables of FMI type `ty` starting at vr
    /// `first`, a type of which these FMUs have no variable (String;
    /// in FMI 3 also Float32, the other integer widths, Binary, Clock):
    /// allowed as for the other types, but any reference is an error.
    pub fn absent_type_access(
        &mut self,
        call: Call,
        ty: &str,
        n: usize,
        first: Option<u32>,
    ) -> Status {
        if !allowed(call, self.state) {
            let verb = if call == Call::Get { "Get" } else { "Set" };
            return self.refuse(&format!("{verb}{ty}"));
        }
        if n == 0 {
            return Status::Ok;
        }
        let function = self.accessor(call, ty);
        self.error(format!(
            "{function}: no {ty} variable (vr {first:?}); this FMU has none"
        ))
    }

    /// `fmi2DoStep`/`fmi3DoStep` from `t` by `dt`.
    pub fn do_step(&mut self, t: f64, dt: f64) -> Status {
        if let Err(s) = self.check(Call::DoStep, "DoStep") {
            return s;
        }
        let tol = 1e-9 * (1.0 + self.time.abs());
        if !t.is_finite() || (t - self.time).abs() > tol {
            let f = self.function("DoStep");
            return self.error(format!(
                "{f}: currentCommunicationPoint = {t} but the FMU is at t = {}",
                self.time
            ));
        }
        if !(dt > 0.0 && dt.is_finite()) {
            let f = self.function("DoStep");
            return self.error(format!(
                "{f}: communicationStepSize = {dt} must be finite and > 0"
            ));
        }
        let end = t + dt;
        if !end.is_finite() || end <= t {
            let f = self.function("DoStep");
            return self.error(format!(
                "{f}: t + h = {t} + {dt} is not a later finite time (the step is below the time resolution at t)"
            ));
        }
        if let Some(stop) = self.stop_time {
            // Rounding of the two times only: at t = -1e308 a tolerance of
            // 1e-9·|t| (or of the step) would let any step pass.
            if end > stop + 1e-12 * end.abs().max(stop.abs()) {
                let f = self.function("DoStep");
                return self.error(format!("{f}: t + h = {} is past stopTime = {stop}", t + dt));
            }
        }
        let mut events = Vec::new();
        let Some(rt) = self.runtime.as_mut() else {
            let f = self.function("DoStep");
            return self.error(format!("{f}: the instance has no model (not initialised)"));
        };
        if let Err(e) = rt.check_step(&self.values, t, dt) {
            // Refused before anything changed: the instance stays as it was.
            let f = self.function("DoStep");
            return self.error(format!("{f}: {e}"));
        }
        let result = rt.do_step(&mut self.values, t, dt, &mut events);
        for e in events {
            self.event(e);
        }
        match result {
            Ok(()) => {
                self.time = t + dt;
                Status::Ok
            }
            Err(e) => {
                self.state = FmuState::Error;
                let f = self.function("DoStep");
                self.error(format!("{f} at t = {t}: {e}; the instance must be reset"))
            }
        }
    }

    /// `fmi2GetFMUstate`.
    pub fn get_fmu_state(&mut self) -> Result<Snapshot, Status> {
        self.check(Call::StateSnapshot, "GetFMUstate")?;
        Ok(Snapshot {
            guid: self.token().to_string(),
            state: self.state,
            time: self.time,
            start_time: self.start_time,
            stop_time: self.stop_time,
            values: self.values.clone(),
            runtime: self.runtime.as_ref().map(|r| r.clone_box()),
        })
    }

    /// `fmi2SetFMUstate`.
    pub fn set_fmu_state(&mut self, s: &Snapshot) -> Status {
        if let Err(st) = self.check(Call::StateSnapshot, "SetFMUstate") {
            return st;
        }
        if s.guid != self.token() {
            let f = self.function("SetFMUstate");
            return self.error(format!(
                "{f}: the state belongs to another model or FMI version ({})",
                s.guid
            ));
        }
        let s = s.clone();
        self.state = s.state;
        self.time = s.time;
        self.start_time = s.start_time;
        self.stop_time = s.stop_time;
        self.values = s.values;
        self.runtime = s.runtime;
        Status::Ok
    }

    /// `fmi2SerializeFMUstate`'s bytes.
    pub fn serialize(&self, s: &Snapshot) -> Vec<u8> {
        let mut w = SnapshotWriter::default();
        w.bytes(STATE_MAGIC);
        w.bytes(s.guid.as_bytes());
        w.usize(s.state.code());
        w.f64(s.time);
        w.f64(s.start_time);
        w.opt_f64(s.stop_time);
        w.f64s(&s.values.0);
        w.bool(s.runtime.is_some());
        if let Some(rt) = &s.runtime {
            // The model's dynamic state as its own length-prefixed section.
            let mut section = SnapshotWriter::default();
            rt.save(&mut section);
            w.bytes(&section.into_bytes());
        }
        let mut bytes = w.into_bytes();
        let sum = checksum(&bytes);
        bytes.extend_from_slice(&sum.to_le_bytes());
        bytes
    }

    /// `fmi2DeSerializeFMUstate`: rebuilds the model from the stored
    /// parameters and restores its dynamic state.
    pub fn deserialize(&mut self, bytes: &[u8]) -> Result<Snapshot, Status> {
        self.check(Call::StateSnapshot, "DeSerializeFMUstate")?;
        let spec = self.spec();
        let parsed = (|| -> crate::Result<Snapshot> {
            let bad = |what: &str| {
                crate::Error::invalid("serialized FMU state", what, "not a state of this FMU")
            };
            let Some((payload, sum)) = bytes.split_last_chunk::<8>() else {
                return Err(bad("too short"));
            };
            if checksum(payload) != u64::from_le_bytes(*sum) {
                return Err(bad("checksum (altered, truncated or extended)"));
            }
            let mut r = SnapshotReader::new(payload);
            if r.bytes()? != STATE_MAGIC {
                return Err(bad("magic or format version"));
            }
            if r.bytes()? != self.token().as_bytes() {
                return Err(bad("the model's GUID or instantiation token differs"));
            }
            let state = FmuState::from_code(r.usize()?).ok_or_else(|| bad("state code"))?;
            let (time, start_time, stop_time) = (r.f64()?, r.f64()?, r.opt_f64()?);
            let values = Values(r.f64s()?);
            if values.0.len() != spec.variables.len() {
                return Err(bad("variable count"));
            }
            // Whatever the setters would refuse is refused here too.
            for (v, x) in spec.variables.iter().zip(&values.0) {
                if v.causality == Causality::Output {
                    if !x.is_finite() {
                        return Err(crate::Error::invalid(
                            v.name.clone(),
                            x,
                            "an output must be finite",
                        ));
                    }
                } else {
                    v.check(*x, &spec.enums)?;
                }
            }
            if !(time.is_finite() && start_time.is_finite() && time >= start_time)
                || stop_time.is_some_and(|s| !(s.is_finite() && s >= start_time))
            {
                return Err(bad("times"));
            }
            let has_model = r.bool()?;
            let needs_model = matches!(
                state,
                FmuState::StepComplete | FmuState::StepFailed | FmuState::Terminated
            );
            let without_model = matches!(state, FmuState::Instantiated);
            if (needs_model && !has_model) || (without_model && has_model) {
                return Err(bad("state code and model disagree"));
            }
            let runtime = if has_model {
                let mut section = SnapshotReader::new(r.bytes()?);
                let mut v = values.clone();
                let mut rt = (self.kind.build)(&mut v, start_time)?;
                rt.restore(&mut section)?;
                section.finish()?;
                Some(rt)
            } else {
                None
            };
            r.finish()?;
            Ok(Snapshot {
                guid: self.token().to_string(),
                state,
                time,
                start_time,
                stop_time,
                values,
                runtime,
            })
        })();
        parsed.map_err(|e| {
            let f = self.function("DeSerializeFMUstate");
            self.error(format!("{f}: {e}"))
        })
    }

    /// `fmi2GetRealStatus(fmi2LastSuccessfulTime)`.
    pub fn last_successful_time(&mut self) -> Result<f64, Status> {
        self.check(Call::GetStatus, "GetRealStatus")?;
        Ok(self.time)
    }

    /// A call these FMUs do not support (returns fmi2Error/fmi3Error with a
    /// reason); `base` is the C function's name without its prefix.
    pub fn unsupported(&mut self, call: Call, base: &str, why: &str) -> Status {
        if let Err(s) = self.check(call, base) {
            return s;
        }
        let function = self.function(base);
        self.error(format!("{function}: {why}"))
    }

    /// A status query these FMUs cannot answer (fmi2Discard, as FMI says).
    pub fn discard(&mut self, base: &str, why: &str) -> Status {
        if let Err(s) = self.check(Call::GetStatus, base) {
            return s;
        }
        let function = self.function(base);
        let msg = format!("{}: {function}: {why}", self.name);
        self.log(Status::Discard, "logStatusDiscard", &msg);
        Status::Discard
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uris_decode() {
        assert_eq!(
            decode_file_uri("file:///tmp/a%20b/res"),
            Some("/tmp/a b/res".into())
        );
        assert_eq!(decode_file_uri("file:/tmp/x"), Some("/tmp/x".into()));
        assert_eq!(
            decode_file_uri("file://localhost/tmp/%C3%A9"),
            Some("/tmp/é".into())
        );
        assert_eq!(decode_file_uri("file://server/share"), None);
        assert_eq!(decode_file_uri("http://x/y"), None);
        assert_eq!(decode_file_uri("file:///bad%2"), None);
    }
}
