//! Shared by the benches: the controller tuning the step benchmarks use.

use gpcmod::control::adaptive::AdaptiveGpcConfig;
use gpcmod::control::gpc::GpcConfig;
use gpcmod::estimate::rls::RlsConfig;

/// Flexible-link controller at `order`, N2 = `n2`, Nu = `nu`, λ = 1e-3,
/// P₀ = 1e3, |u| ≤ 50.
pub fn controller_config(order: usize, n2: usize, nu: usize) -> AdaptiveGpcConfig {
    AdaptiveGpcConfig {
        h: 0.01,
        estimator: RlsConfig {
            order,
            p0: 1e3,
            max_trace: 1e12,
            ..Default::default()
        },
        gpc: GpcConfig {
            n1: 1,
            n2,
            nu,
            lambda: 1e-3,
            ..GpcConfig::default()
        },
        u_min: -50.0,
        u_max: 50.0,
        // The loop runs at rest (θ₀ = 0): measured is GPC's step, not the
        // start-up probing a cold loop would do (examples/step_cost counts
        // probing's per-sample test).
        probing: gpcmod::control::probing::ProbingConfig {
            enabled: false,
            ..Default::default()
        },
        ..Default::default()
    }
}
