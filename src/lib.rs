//! # gpcmod
//!
//! Adaptive Generalized Predictive Control with on-line Model Order
//! Determination (MOD), after the thesis in `shared/seed/`.
//!
//! ## One sample of the loop, and where each block lives
//!
//! ```text
//!  plant ──y──▶ measurement ──y_m──▶ estimator ──Â,B̂──▶ GPC ──u──▶ limits ──u──▶ plant
//!  plant/       (+ noise, sim/)      estimate/rls        control/gpc   control/adaptive
//!                                      │ ŷ, e = y_m − ŷ
//!                                      ▼
//!                                   J, J̇ (control/cost) ──▶ MOD (order/machine)
//!                                                              │ ΔN
//!                                      ◀── order change ───────┘ (order/controller)
//! ```
//!
//! The core — everything below except [`fmi`] and the `gpcmod` binary —
//! does no I/O: it takes samples and configurations and returns values.
//!
//! - [`plant`]: the thesis's plants — the flexible link (ch. 3, App. B),
//!   the two-link hydraulic arm (ch. 4), an ARX twin — and their integrator;
//! - [`discrete`]: matrix exponential, ZOH sampling, ARX conversion;
//! - [`estimate`]: RLS (ch. 5.3), batch least squares, the order criteria
//!   MOD is compared with (PLS, AIC, BIC, FPE) and Niu–Fisher AUD;
//! - [`control`]: the Diophantine recursion, GPC (ch. 2.3), the adaptive
//!   controller with its limits and N2 schedule (4.3.3), the cost J, J̇
//!   (5.1, 5.29) and the closed-loop poles (5.3);
//! - [`order`]: MOD's state machine (5.4, ch. 6) and the controller that
//!   runs it;
//! - [`sim`]: the closed-loop simulator, in-loop selectors, records and
//!   summary, the thesis's scenarios, test signals;
//! - [`study`]: the open-loop order study of Appendix A on logged data, and
//!   the simulated 215B-style datasets;
//! - [`params`]: the registry of every tunable parameter — `--set` key, FMU
//!   name, unit, range, default, description — that the command line, the
//!   FMU variable table and `docs/parameters.md` read;
//! - [`snapshot`], [`stats`], [`units`], [`error`]: saved state,
//!   distribution quantiles, unit conversion, the crate's typed error.
//!
//! Shells around the core:
//!
//! - [`fmi`]: the FMI 2.0 Co-Simulation FMUs (`GpcMod`, `FlexibleLink`,
//!   `HydraulicArm`) from one library; its C ABI in `fmi/ffi/` is the only
//!   `unsafe` code;
//! - `src/bin/gpcmod/`: the command line (simulate, compare, replay, fmu,
//!   demo), which reads files and writes traces, summaries and plots.
//!
//! `docs/architecture.md` draws the same map with the rules that keep it.
//! Units are SI throughout unless a function says otherwise
//! (the `thesis` parameter sources reproduce the thesis's mixed units).
#![warn(missing_docs)]
// `!(x > 0.0)` is how NaN is rejected together with the bound; index loops
// over several equal-length buffers read better than zipped iterators here.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod control;
pub mod discrete;
pub mod error;
pub mod estimate;
pub mod fmi;
pub mod linalg;
pub mod order;
pub mod params;
pub mod plant;
pub mod sim;
pub mod snapshot;
pub mod stats;
pub mod study;
pub mod units;

pub use error::{Error, Result};
