//! **Control** (thesis ch. 2.3, 4.3.3, 5.1–5.3): the adaptive GPC law and
//! the quantities MOD watches.
//!
//! - [`diophantine`]: the Diophantine recursion of GPC's predictor (eq. 2.8–2.10);
//! - [`gpc`]: the GPC law with its horizons and weighting (eqs 2.6–2.13);
//! - [`adaptive`]: estimator + GPC + input and rate limits + the N2
//!   schedule — one sample of the adaptive controller;
//! - [`cost`]: the estimator cost J and its slope J̇ (eqs 5.1, 5.29);
//! - [`delay_check`]: start-up from a model — which dead time the prior
//!   fits the first samples with;
//! - [`probing`]: start-up without a model — probing until the estimate is
//!   informative, the hand-over to GPC, the gain guard;
//! - [`poles`]: the closed-loop poles of the estimated model under the GPC
//!   law (5.3), and near pole–zero cancellations.

pub mod adaptive;
pub mod cost;
pub mod delay_check;
pub mod diophantine;
pub mod gpc;
pub mod poles;
pub mod probing;
