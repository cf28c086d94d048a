//! **Simulation** (thesis ch. 3–6): the closed loop the thesis's figures
//! come from, and the named scenarios that reproduce them.
//!
//! - [`config`]: what a run is — the plant, one loop per controlled output
//!   (controller, setpoint, estimator start, MOD or a criterion selector),
//!   noise, the exchange order;
//! - [`runner`]: [`simulate`], one pass over the samples;
//! - `selector`: the criterion selectors (PLS, AIC, BIC, FPE over an RLS
//!   bank or AUD) run inside the loop;
//! - [`record`]: the per-sample records and the run's summary;
//! - [`robustness`]: the robustness matrix — every MOD scenario under a cold
//!   start, delayed exchange, dead time, other amplitudes;
//! - [`scenario`]: the built-in scenarios, one per thesis figure, and
//!   MOD's acceptance rule;
//! - [`signal`]: the test signals of open-loop runs.
//!
//! No I/O: a run returns its records and summary; the shells write them.

pub mod config;
pub mod record;
pub mod robustness;
pub mod runner;
pub mod scenario;
mod selector;
pub mod signal;

pub use config::*;
pub use record::{LoopRecord, LoopSummary, Outcome, RecordSink, Summary};
pub use runner::{simulate, simulate_into};
