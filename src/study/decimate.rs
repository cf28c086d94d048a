//! Decimation before identification (MATLAB's `decimate`): a log sampled
//! much faster than its dynamics gives an ARX fit whose poles crowd at
//! z = 1 and whose one-step loss is won by y(t − 1) alone; keeping every
//! K-th sample after an anti-aliasing low-pass puts the dynamics back in
//! the middle of the band the fit weighs.
//!
//! The low-pass is an order-8 Butterworth at 0.8 × the new Nyquist
//! frequency (0.8·π/K rad per raw sample), as four bilinear second-order
//! sections, run forwards and then backwards so that it shifts nothing in
//! time: the same zero-phase filter on u and on y leaves the relation
//! between them (the plant) as it was. Both ends are padded with the
//! signal's odd reflection and each pass starts in its steady state, so
//! that the filter starts and ends on the signal's own level (a constant
//! or a ramp passes unchanged).

use crate::error::{Error, Result};

/// The Butterworth order of each pass (forwards, backwards).
const ORDER: usize = 8;
/// The cutoff as a fraction of the decimated signal's Nyquist frequency.
const CUTOFF_FRACTION: f64 = 0.8;
/// Padding at each end, in periods of the new sampling (K raw samples):
/// long enough for the filter's transient to die out before the signal.
const PAD_PERIODS: usize = 6 * ORDER;

/// One bilinear second-order section: b = [b0, b1, b2], a = [1, a1, a2].
#[derive(Debug, Clone, Copy)]
struct Section {
    b: [f64; 3],
    a: [f64; 2],
}

/// The low-pass sections for decimation by `factor` (≥ 2).
fn sections(factor: usize) -> Vec<Section> {
    // Prewarped analogue cutoff for s = (1 − z⁻¹)/(1 + z⁻¹).
    let omega = (0.5 * std::f64::consts::PI * CUTOFF_FRACTION / factor as f64).tan();
    let w2 = omega * omega;
    (0..ORDER / 2)
        .map(|k| {
            // The pole pair at angle θ_k from the negative real axis:
            // s² + 2 cos θ_k Ω s + Ω².
            let theta = std::f64::consts::PI * (2 * k + 1) as f64 / (2 * ORDER) as f64;
            let damping = 2.0 * theta.cos() * omega;
            let a0 = 1.0 + damping + w2;
            Section {
                b: [w2 / a0, 2.0 * w2 / a0, w2 / a0],
                a: [2.0 * (w2 - 1.0) / a0, (1.0 - damping + w2) / a0],
            }
        })
        .collect()
}

/// Runs `x` through the sections in place (direct form II transposed),
/// each started in its steady state for x's first value (every section
/// has unit gain at DC, so a signal that starts level starts without a
/// transient).
fn run(sections: &[Section], x: &mut [f64]) {
    let level = x.first().copied().unwrap_or(0.0);
    for s in sections {
        let mut z2 = level * (s.b[2] - s.a[1]);
        let mut z1 = level * (s.b[1] - s.a[0]) + z2;
        for v in x.iter_mut() {
            let input = *v;
            let out = s.b[0] * input + z1;
            z1 = s.b[1] * input - s.a[0] * out + z2;
            z2 = s.b[2] * input - s.a[1] * out;
            *v = out;
        }
    }
}

/// `x` low-passed for decimation by `factor` without a time shift, at the
/// raw rate (the samples [`decimate`] keeps are taken from this).
pub fn zero_phase_lowpass(x: &[f64], factor: usize) -> Vec<f64> {
    if factor <= 1 || x.len() < 2 {
        return x.to_vec();
    }
    let pad = (PAD_PERIODS * factor).min(x.len() - 1);
    let (first, last) = (x[0], x[x.len() - 1]);
    let mut y = Vec::with_capacity(x.len() + 2 * pad);
    y.extend((1..=pad).rev().map(|i| 2.0 * first - x[i]));
    y.extend_from_slice(x);
    y.extend((1..=pad).map(|i| 2.0 * last - x[x.len() - 1 - i]));
    let s = sections(factor);
    run(&s, &mut y);
    y.reverse();
    run(&s, &mut y);
    y.reverse();
    y[pad..pad + x.len()].to_vec()
}

/// Every `factor`-th sample of `x` low-passed ([`zero_phase_lowpass`]),
/// starting at index `phase` (< `factor`); `factor` = 1 returns `x`.
///
/// ```
/// use gpcmod::study::decimate::decimate;
/// // A slow sine keeps its samples; a constant stays exactly constant.
/// let x: Vec<f64> = (0..2000).map(|k| (0.01 * k as f64).sin()).collect();
/// let d = decimate(&x, 4, 0).unwrap();
/// assert_eq!(d.len(), 500);
/// assert!((d[250] - x[1000]).abs() < 1e-6);
/// let c = decimate(&[3.0; 100], 5, 2).unwrap();
/// assert!(c.iter().all(|v| (v - 3.0).abs() < 1e-12));
/// ```
pub fn decimate(x: &[f64], factor: usize, phase: usize) -> Result<Vec<f64>> {
    if factor == 0 {
        return Err(Error::invalid("decimate", factor, "must be ≥ 1"));
    }
    if factor > x.len().max(1) {
        return Err(Error::invalid(
            "decimate",
            factor,
            format!("must not exceed the {} samples", x.len()),
        ));
    }
    if let Some(v) = x.iter().find(|v| !v.is_finite()) {
        return Err(Error::NonFiniteInput {
            name: "decimate sample",
            value: *v,
        });
    }
    if phase >= factor {
        return Err(Error::invalid(
            "decimate phase",
            phase,
            format!("must be below the factor {factor}"),
        ));
    }
    let filtered = zero_phase_lowpass(x, factor);
    if filtered.iter().any(|v| !v.is_finite()) {
        return Err(Error::Numerical {
            context: "decimate",
            reason: "the low-pass overflowed (samples near the f64 limit)".into(),
        });
    }
    Ok(filtered.into_iter().skip(phase).step_by(factor).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    /// The amplitude of a unit sine at `omega` rad/sample after the
    /// filter: its in-phase and quadrature parts over the middle of a long
    /// record (the ends hold the padding's transients).
    fn gain(omega: f64, factor: usize) -> f64 {
        let n = 20_000;
        let x: Vec<f64> = (0..n).map(|k| (omega * k as f64).sin()).collect();
        let y = zero_phase_lowpass(&x, factor);
        let (mut s, mut c, mut ss, mut cc) = (0.0, 0.0, 0.0, 0.0);
        for (k, v) in y.iter().enumerate().take(3 * n / 4).skip(n / 4) {
            let (sk, ck) = (omega * k as f64).sin_cos();
            s += v * sk;
            c += v * ck;
            ss += sk * sk;
            cc += ck * ck;
        }
        ((s / ss).powi(2) + (c / cc).powi(2)).sqrt()
    }

    #[test]
    fn the_pass_band_passes_and_the_aliases_are_stopped() {
        for factor in [2, 5, 10] {
            let nyquist = std::f64::consts::PI / factor as f64;
            // Half the cutoff: the order-8 Butterworth, twice, loses < 1e-4.
            assert_abs_diff_eq!(gain(0.4 * nyquist, factor), 1.0, epsilon = 1e-4);
            // At the new Nyquist frequency (1.25 × the cutoff), the
            // bilinear Butterworth twice: (1 + (tan(ω/2)/tan(ω_c/2))¹⁶)⁻¹.
            let ratio = (0.5 * nyquist).tan() / (0.5 * CUTOFF_FRACTION * nyquist).tan();
            let at_nyquist = 1.0 / (1.0 + ratio.powi(16));
            assert!(at_nyquist < 0.03);
            assert_abs_diff_eq!(gain(nyquist, factor), at_nyquist, epsilon = 1e-4);
            // Well above it (1.8 × the new Nyquist frequency): gone.
            assert!(gain(1.8 * nyquist, factor) < 1e-5);
        }
    }

    #[test]
    fn nothing_is_shifted_and_the_ends_keep_their_level() {
        // A sine in the pass band comes out on its own samples (zero phase).
        let x: Vec<f64> = (0..3000).map(|k| (0.02 * k as f64).sin()).collect();
        let y = zero_phase_lowpass(&x, 5);
        for k in (500..2500).step_by(97) {
            assert_abs_diff_eq!(y[k], x[k], epsilon = 1e-6);
        }
        // A ramp keeps its ends (the odd reflection continues it).
        let r: Vec<f64> = (0..400).map(|k| 1.0 + 0.01 * k as f64).collect();
        let z = zero_phase_lowpass(&r, 4);
        assert_abs_diff_eq!(z[0], r[0], epsilon = 1e-9);
        assert_abs_diff_eq!(z[399], r[399], epsilon = 1e-9);
    }

    #[test]
    fn factor_one_is_the_identity_and_bad_arguments_are_refused() {
        let x = [1.0, -2.0, 3.5];
        assert_eq!(decimate(&x, 1, 0).unwrap(), x.to_vec());
        assert!(decimate(&x, 0, 0).is_err());
        assert!(decimate(&x, 3, 3).is_err());
        assert_eq!(decimate(&[1.0; 10], 3, 1).unwrap().len(), 3);
    }
}
