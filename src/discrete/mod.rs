//! Continuous → discrete time: the matrix exponential, exact zero-order-hold
//! sampling (thesis eqs 3.15–3.18) and the input/output (ARX) form
//! A(q⁻¹) y = B(q⁻¹) u of eqs 3.19–3.24.

mod arx;
mod expm;
mod zoh;

pub use arx::{poly_from_roots, Arx};
pub use expm::{expm, norm1};
pub use zoh::{ContinuousStateSpace, DiscreteStateSpace};
