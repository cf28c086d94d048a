//! # gpcmod
//!
//! Adaptive Generalized Predictive Control with on-line Model Order
//! Determination (MOD), after the thesis in `shared/seed/`.
//!
//! This crate's core knows nothing of files, FFI or the command line:
//!
//! - [`plant`]: the thesis's plants — the flexible link (ch. 3, App. B) and
//!   the two-link hydraulic arm (ch. 4) — and their exact sampled models;
//! - [`discrete`]: matrix exponential, ZOH sampling, ARX conversion;
//! - [`ode`], [`signal`], [`units`]: integration, test signals, unit conversion.
//!
//! Units are SI throughout unless a function says otherwise
//! (the `thesis` parameter sources reproduce the thesis's mixed units).
#![warn(missing_docs)]
// `!(x > 0.0)` is how NaN is rejected together with the bound; index loops
// over several equal-length buffers read better than zipped iterators here.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod adaptive;
pub mod aud;
pub mod closed_loop;
pub mod cost;
pub mod datasets;
pub mod diophantine;
pub mod discrete;
pub mod error;
pub mod fmi;
pub mod gpc;
pub mod least_squares;
pub mod mod_gpc;
pub mod mod_order;
pub mod ode;
pub mod order_criteria;
pub mod order_study;
pub mod plant;
pub mod poles;
pub mod rls;
pub mod scenario;
pub mod signal;
pub mod snapshot;
pub mod units;

pub use error::{Error, Result};
