//! **Order determination** (thesis 5.4, ch. 6): MOD, which changes the
//! model order while the loop runs.
//!
//! - [`machine`]: MOD's state machine N(t) = N(t−1) + ΔN(J, J̇, t, T_U, T_C,
//!   NDT) (eq. 5.28), its presets and its guards;
//! - [`controller`]: [`ModGpc`], the adaptive controller with MOD deciding
//!   its order — what a closed loop and `GpcMod.fmu` run.
//!
//! The comparison methods (PLS, AIC, BIC, FPE, AUD) live in
//! [`crate::estimate`]; the simulator runs them as in-loop selectors
//! ([`crate::sim::OrderSelector`]).

pub mod controller;
pub mod machine;

pub use controller::ModGpc;
pub use machine::{ModConfig, ModOrder, Modelling, OrderChange};
