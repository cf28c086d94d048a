//! Distribution quantiles for the statistical decisions: MOD's χ² bounds
//! (docs/mod.md) and the prior's dead-time check's variance-ratio test
//! ([`crate::control::delay_check`]).

/// The (1 − α) quantile of χ²(d), by the Wilson–Hilferty cube (within 1 %
/// for d ≥ 2 and α ≥ 1e-4).
///
/// ```
/// use gpcmod::stats::chi2_upper_quantile;
/// // Tables: χ²₀.₉₉(10) = 23.209, χ²₀.₉₅(4) = 9.488.
/// assert!((chi2_upper_quantile(10, 0.01) / 23.209 - 1.0).abs() < 0.01);
/// assert!((chi2_upper_quantile(4, 0.05) / 9.488 - 1.0).abs() < 0.01);
/// ```
pub fn chi2_upper_quantile(d: usize, alpha: f64) -> f64 {
    let z = normal_quantile(1.0 - alpha);
    let d = d.max(1) as f64;
    let h = 2.0 / (9.0 * d);
    d * (1.0 - h + z * h.sqrt()).powi(3)
}

/// The standard normal quantile Φ⁻¹(p), p ∈ (0, 1), by Acklam's rational
/// approximation (relative error below 1.2e-9).
///
/// ```
/// use gpcmod::stats::normal_quantile;
/// assert!((normal_quantile(0.99) - 2.326_347_874_040_841).abs() < 1e-8);
/// assert!((normal_quantile(0.5)).abs() < 1e-12);
/// assert!((normal_quantile(0.025) + 1.959_963_984_540_054).abs() < 1e-8);
/// ```
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    const P_LOW: f64 = 0.02425;
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < P_LOW {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - P_LOW {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// The (1 − α) quantile of Fisher's F(d₁, d₂), by Paulson's cube-root
/// normal approximation (within 3 % for d₁, d₂ ≥ 4 and α ≥ 1e-3): with
/// x = F^{1/3}, (1 − 2/(9d₂))x − (1 − 2/(9d₁)) over
/// √(2/(9d₁) + 2x²/(9d₂)) is taken as standard normal and solved for x.
///
/// ```
/// use gpcmod::stats::f_upper_quantile;
/// // Tables: F₀.₉₉(8, 8) = 6.03, F₀.₉₉(12, 12) = 4.16, F₀.₉₅(10, 20) = 2.35.
/// assert!((f_upper_quantile(8, 8, 0.01) / 6.03 - 1.0).abs() < 0.03);
/// assert!((f_upper_quantile(12, 12, 0.01) / 4.16 - 1.0).abs() < 0.03);
/// assert!((f_upper_quantile(10, 20, 0.05) / 2.35 - 1.0).abs() < 0.03);
/// ```
pub fn f_upper_quantile(d1: usize, d2: usize, alpha: f64) -> f64 {
    let z = normal_quantile(1.0 - alpha);
    let c1 = 2.0 / (9.0 * d1.max(1) as f64);
    let c2 = 2.0 / (9.0 * d2.max(1) as f64);
    let (a, b) = (1.0 - c2, 1.0 - c1);
    let quadratic = a * a - z * z * c2;
    let discriminant = (a * b).powi(2) - quadratic * (b * b - z * z * c1);
    if !(quadratic > 0.0) || !(discriminant >= 0.0) {
        // Too few degrees of freedom for the approximation: no finite bound.
        return f64::INFINITY;
    }
    ((a * b + discriminant.sqrt()) / quadratic).powi(3)
}
