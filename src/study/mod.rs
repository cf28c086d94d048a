//! **Order studies on logged data** (thesis Appendix A, Fig. 5.1): the
//! open-loop view the thesis argues against, run on recorded machine logs.
//!
//! - [`order_study`]: every candidate order identified by RLS on the same
//!   aligned samples, streamed one sample at a time;
//! - [`structure`]: ARX structure selection over (na, nb, nk) with
//!   validation data, a delay estimate and residual tests;
//! - [`detrend`]: the offsets removed before either study;
//! - [`decimate`]: the anti-aliased down-sampling of an oversampled log;
//! - [`datasets`]: simulated counterparts of the Caterpillar 215B boom
//!   trials, generated from the hydraulic arm with fixed seeds.
//!
//! The replay command (`gpcmod replay`, `src/bin/gpcmod/`) reads the logs
//! and writes the results; this module sees only samples.

pub mod datasets;
pub mod decimate;
pub mod detrend;
pub mod order_study;
pub mod structure;
