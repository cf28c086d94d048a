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

/// The (1 − α) quantile of Fisher's F(d₁, d₂): the f with
/// P(F > f) = α. With y = d₂/(d₁f + d₂), P(F > f) = I_y(d₂/2, d₁/2), the
/// regularized incomplete beta function (Abramowitz & Stegun 26.6.2),
/// which rises with y; the bisection runs on ln y, so that f keeps a
/// relative precision of about 1e-13 far into the tail. α ≤ 0 gives ∞,
/// α ≥ 1 gives 0, NaN gives NaN.
///
/// ```
/// use gpcmod::stats::f_upper_quantile;
/// // Tables: F₀.₉₉(4, 4) = 15.977, F₀.₉₉(8, 8) = 6.0289, F₀.₉₉₉(4, 4) = 53.436,
/// // F₀.₉₅(10, 20) = 2.3479.
/// let close = |x: f64, table: f64| (x / table - 1.0).abs() < 1e-4;
/// assert!(close(f_upper_quantile(4, 4, 0.01), 15.977));
/// assert!(close(f_upper_quantile(8, 8, 0.01), 6.0289));
/// assert!(close(f_upper_quantile(4, 4, 0.001), 53.436));
/// assert!(close(f_upper_quantile(10, 20, 0.05), 2.3479));
/// // F(d, d) is symmetric about 1 on a log scale: its median is 1.
/// assert!((f_upper_quantile(6, 6, 0.5) - 1.0).abs() < 1e-9);
/// ```
pub fn f_upper_quantile(d1: usize, d2: usize, alpha: f64) -> f64 {
    if alpha.is_nan() {
        return f64::NAN;
    }
    if !(alpha > 0.0) {
        return f64::INFINITY;
    }
    if alpha >= 1.0 {
        return 0.0;
    }
    let (n1, n2) = (d1.max(1) as f64, d2.max(1) as f64);
    let tail = |ln_y: f64| regularized_beta(ln_y.exp(), n2 / 2.0, n1 / 2.0);
    let (mut lo, mut hi) = (f64::MIN_POSITIVE.ln(), 0.0_f64);
    if tail(lo) >= alpha {
        // y below the smallest normal number: f beyond f64's range.
        return f64::INFINITY;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi || hi - lo <= 1e-14 {
            break;
        }
        if tail(mid) < alpha {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let y = (0.5 * (lo + hi)).exp();
    n2 * (1.0 - y) / (n1 * y)
}

/// The regularized incomplete beta function I_x(a, b), by its continued
/// fraction (modified Lentz; Numerical Recipes 6.4) on the side where it
/// converges fast.
fn regularized_beta(x: f64, a: f64, b: f64) -> f64 {
    if !(x > 0.0) {
        return 0.0;
    }
    if !(x < 1.0) {
        return 1.0;
    }
    let front =
        (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_fraction(x, a, b) / a
    } else {
        1.0 - front * beta_fraction(1.0 - x, b, a) / b
    }
}

/// The continued fraction of I_x(a, b) (without its prefactor).
fn beta_fraction(x: f64, a: f64, b: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let mut c = 1.0;
    let mut d = 1.0 - (a + b) * x / (a + 1.0);
    d = 1.0 / if d.abs() < TINY { TINY } else { d };
    let mut h = d;
    for m in 1..=300 {
        let m = m as f64;
        let m2 = 2.0 * m;
        for numerator in [
            m * (b - m) * x / ((a + m2 - 1.0) * (a + m2)),
            -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1.0)),
        ] {
            d = 1.0 + numerator * d;
            d = 1.0 / if d.abs() < TINY { TINY } else { d };
            c = 1.0 + numerator / c;
            if c.abs() < TINY {
                c = TINY;
            }
            h *= d * c;
            if (d * c - 1.0).abs() < 1e-15 {
                return h;
            }
        }
    }
    h
}

/// ln Γ(x), x > 0, by Lanczos's approximation (g = 7, 9 terms; relative
/// error below 1e-15).
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x)Γ(1 − x) = π / sin(πx).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let series = G[1..]
        .iter()
        .enumerate()
        .fold(G[0], |s, (i, g)| s + g / (x + i as f64 + 1.0));
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + series.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_gamma_at_integers_and_halves() {
        // ln Γ(n) = ln (n − 1)!, Γ(½) = √π.
        let mut fact = 0.0_f64;
        for n in 1..40 {
            assert!(
                (ln_gamma(n as f64) - fact).abs() < 1e-12 * fact.max(1.0),
                "n = {n}"
            );
            fact += (n as f64).ln();
        }
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-14);
    }

    #[test]
    fn the_f_quantile_keeps_its_precision_in_the_tail() {
        // Closed forms: F(2, 2) has P(F > f) = 1/(1 + f); F(2, d) has
        // P(F > f) = (1 + 2f/d)^(−d/2).
        for alpha in [0.3, 1e-3, 1e-6, 1e-10, 1e-14, 1e-30] {
            let f = f_upper_quantile(2, 2, alpha);
            let exact = 1.0 / alpha - 1.0;
            assert!(
                (f / exact - 1.0).abs() < 1e-11,
                "α = {alpha}: {f} against {exact}"
            );
            for d in [4usize, 10, 50] {
                let f = f_upper_quantile(2, d, alpha);
                let dd = d as f64;
                let exact = dd / 2.0 * (alpha.powf(-2.0 / dd) - 1.0);
                assert!(
                    (f / exact - 1.0).abs() < 1e-10,
                    "F(2, {d}), α = {alpha}: {f} against {exact}"
                );
            }
        }
        assert_eq!(f_upper_quantile(4, 4, 0.0), f64::INFINITY);
        assert_eq!(f_upper_quantile(4, 4, 1.0), 0.0);
        assert!(f_upper_quantile(4, 4, f64::NAN).is_nan());
    }

    #[test]
    fn the_f_quantile_of_even_degrees_matches_the_binomial_sum() {
        // For F(m, m), m = 2n: P(F > f) = Σ_{j<n} C(2n−1, j) p^j q^(2n−1−j),
        // p = f/(1 + f), q = 1/(1 + f).
        for n in [2usize, 4, 8, 32, 128] {
            for alpha in [0.4, 0.05, 0.01, 1e-4, 1e-8] {
                let f = f_upper_quantile(2 * n, 2 * n, alpha);
                let (p, q) = (f / (1.0 + f), 1.0 / (1.0 + f));
                let mut ln_c = 0.0_f64;
                let mut tail = 0.0;
                for j in 0..n {
                    if j > 0 {
                        ln_c += ((2 * n - j) as f64).ln() - (j as f64).ln();
                    }
                    tail += (ln_c + j as f64 * p.ln() + (2 * n - 1 - j) as f64 * q.ln()).exp();
                }
                assert!(
                    (tail / alpha - 1.0).abs() < 1e-8,
                    "m = {}, α = {alpha}: tail {tail}",
                    2 * n
                );
            }
        }
    }
}
