//! **Estimation** (thesis ch. 5.3, 2.5, 6.2): what the loop learns about the
//! plant from its samples.
//!
//! - [`rls`]: recursive least squares on the ARX regressor with forgetting,
//!   the windup guard and on-line resizing (eqs 5.2–5.9) — the estimator
//!   every adaptive loop runs;
//! - [`least_squares`]: batch least squares of an ARX model over a window
//!   (the loss V_n of eq. 5.3), used by MOD's look-ahead;
//! - [`order_criteria`]: PLS, AIC, BIC/MDL and FPE over a bank of RLS
//!   estimators, the methods MOD is compared with;
//! - [`nested_qr`]: every order of that bank from one square-root (QR-RLS)
//!   recursion, which the open-loop order study runs;
//! - [`aud`]: Niu–Fisher augmented-UD identification, every order's loss
//!   from one recursion.
//!
//! No I/O: these take samples and return estimates and losses.

pub mod aud;
pub mod least_squares;
pub mod nested_qr;
pub mod order_criteria;
pub mod output_error;
pub mod rls;
