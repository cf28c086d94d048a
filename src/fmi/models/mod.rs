//! One folder per FMU: its variable table and its runtime. All three run
//! in the same library and share the FMI layer of [`crate::fmi::instance`].

pub mod flexible_link;
pub mod gpc_mod;
pub mod hydraulic_arm;

use super::variables::{ModelSpec, Values};
use crate::error::Result;
use crate::snapshot::{SnapshotReader, SnapshotWriter};

/// What a model does between the FMI calls, once built from its parameters.
pub trait Runtime: Send + std::fmt::Debug {
    /// Applies tunable parameters changed while stepping; on error nothing changed.
    fn retune(&mut self, values: &Values) -> Result<()>;
    /// Advances from `t` by `dt`, reading inputs from and writing outputs to
    /// `values`; messages for the `logEvents` category go to `events`.
    fn do_step(
        &mut self,
        values: &mut Values,
        t: f64,
        dt: f64,
        events: &mut Vec<String>,
    ) -> Result<()>;
    /// Writes the dynamic state.
    fn save(&self, w: &mut SnapshotWriter);
    /// Reads the dynamic state into a runtime built from the same parameters.
    fn restore(&mut self, r: &mut SnapshotReader<'_>) -> Result<()>;
    /// A copy (for fmi2GetFMUstate).
    fn clone_box(&self) -> Box<dyn Runtime>;
}

/// An FMU model: its table and how to build its runtime.
pub struct ModelKind {
    /// The variable table (built once per process, immutable).
    pub spec: fn() -> &'static ModelSpec,
    /// Builds the runtime from the parameter values, writes the initial
    /// outputs into `values`.
    pub build: fn(&mut Values, start_time: f64) -> Result<Box<dyn Runtime>>,
}

/// The three models.
pub static KINDS: [ModelKind; 3] = [
    ModelKind {
        spec: gpc_mod::spec,
        build: gpc_mod::build,
    },
    ModelKind {
        spec: flexible_link::spec,
        build: flexible_link::build,
    },
    ModelKind {
        spec: hydraulic_arm::spec,
        build: hydraulic_arm::build,
    },
];

/// The model whose GUID is `guid`.
pub fn by_guid(guid: &str) -> Option<&'static ModelKind> {
    KINDS.iter().find(|k| (k.spec)().guid == guid)
}

/// The model named `identifier`.
pub fn by_identifier(identifier: &str) -> Option<&'static ModelKind> {
    KINDS.iter().find(|k| (k.spec)().identifier == identifier)
}

/// `n` whole samples of period `h` in a communication step `dt`, or an
/// error naming the model (plants advance in whole samples).
pub(crate) fn whole_samples(model: &str, h: f64, dt: f64) -> Result<usize> {
    let n = (dt / h).round();
    if n < 1.0 || (n * h - dt).abs() > 1e-9 * h {
        return Err(crate::error::Error::invalid(
            "communicationStepSize",
            dt,
            format!("{model} advances in whole samples: must be a positive multiple of h = {h}"),
        ));
    }
    Ok(n as usize)
}
