//! **Order studies on logged data** (thesis Appendix A, Fig. 5.1): the
//! open-loop view the thesis argues against, run on recorded machine logs.
//!
//! - [`order_study`]: every candidate order identified by RLS on the same
//!   aligned samples, streamed one sample at a time;
//! - [`datasets`]: simulated counterparts of the Caterpillar 215B boom
//!   trials, generated from the hydraulic arm with fixed seeds.
//!
//! The replay command (`gpcmod replay`, `src/bin/gpcmod/`) reads the logs
//! and writes the results; this module sees only samples.

pub mod datasets;
pub mod order_study;
