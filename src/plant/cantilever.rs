//! Modal analysis of a uniform clamped–free (cantilever) Euler–Bernoulli
//! beam, thesis Appendix B, computed rather than tabulated.
//!
//! The frequency equation is cos(bL)·cosh(bL) = −1 (the thesis prints eq. B.7
//! with "= 1", whose roots are those of the free–free/clamped–clamped beam;
//! its tabulated roots are the cantilever's). The mode shape is eq. B.8,
//! φ(x) = D[Δ(sinh bx − sin bx) + cosh bx − cos bx], with Δ from eq. B.9
//! evaluated in radians, and D normalising φ(L) = 1:
//! D = (cos bL + cosh bL) / (2 sinh bL · sin bL), which equals ±½ on the roots
//! (eq. B.10 as printed has cosh bL in place of sin bL). See
//! `docs/thesis-errata.md`.

use crate::error::{positive, Error, Result};
use serde::Serialize;

/// Geometry and material of the beam. Defaults are the thesis's arm
/// (Appendix B): EI = 574.024 N·m², m = 0.8451 kg/m, L = 1 m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Beam {
    /// Bending stiffness EI \[N·m²\]. Default 574.024.
    pub ei: f64,
    /// Mass per unit length m \[kg/m\]. Default 0.8451.
    pub mass_per_length: f64,
    /// Length L \[m\]. Default 1.
    pub length: f64,
}

impl Default for Beam {
    fn default() -> Self {
        Beam {
            ei: 574.024,
            mass_per_length: 0.8451,
            length: 1.0,
        }
    }
}

impl Beam {
    /// Checks every field is finite and positive.
    pub fn validate(&self) -> Result<()> {
        positive("beam.ei", self.ei)?;
        positive("beam.mass_per_length", self.mass_per_length)?;
        positive("beam.length", self.length)?;
        Ok(())
    }

    /// Inertia of the rigid beam about the hub, m L³ / 3 \[kg·m²\]
    /// (0.2817 for the thesis's arm: the thesis's I_T).
    pub fn rigid_inertia(&self) -> f64 {
        self.mass_per_length * self.length.powi(3) / 3.0
    }
}

/// One cantilever mode, with the quantities of Table B.1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CantileverMode {
    /// Root bL of cos(bL)·cosh(bL) = −1 \[rad\].
    pub bl: f64,
    /// Natural frequency ω = (bL)² √(EI / (m L⁴)) \[rad/s\].
    pub omega: f64,
    /// Δ of eq. B.9 (radians).
    pub delta: f64,
    /// Normalising coefficient D (φ(L) = 1), ±½.
    pub d: f64,
    /// I₁ = m ∫ x φ dx (eq. B.11) \[kg·m\], by quadrature.
    pub i1: f64,
    /// I₂ = m ∫ φ² dx \[kg\], by quadrature.
    pub i2: f64,
    /// I₃ = EI ∫ φ''² dx \[N/m\] (= ω² I₂), by quadrature.
    pub i3: f64,
    /// b \[1/m\], kept for evaluating the shape.
    #[serde(skip)]
    b: f64,
    /// (1 + Δ), computed without cancellation.
    #[serde(skip)]
    one_plus_delta: f64,
}

/// Root k (1-based) of cos x · cosh x = −1, to full double precision.
///
/// # Panics
///
/// If `k` = 0 ([`CantileverMode::new`] refuses it with an error).
///
/// ```
/// let r = gpcmod::plant::cantilever::frequency_root(1);
/// assert!((r - 1.875_104_068_711_961).abs() < 1e-14);
/// ```
pub fn frequency_root(k: usize) -> f64 {
    assert!(k >= 1, "mode numbers start at 1");
    // cos x + sech x has exactly one root in ((k−1)π, kπ) and, unlike
    // cos·cosh + 1, stays O(1) for large x.
    let f = |x: f64| x.cos() + 1.0 / x.cosh();
    let (mut lo, mut hi) = (
        (k - 1) as f64 * std::f64::consts::PI,
        k as f64 * std::f64::consts::PI,
    );
    let flo = f(lo);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if (f(mid) > 0.0) == (flo > 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The highest mode number [`CantileverMode::new`] computes: β_k·L =
/// (k − ½)π stays below 709.78, where sinh overflows f64.
pub const MAX_MODE_NUMBER: usize = 225;

impl CantileverMode {
    /// Mode `k` (1-based) of `beam`.
    pub fn new(beam: &Beam, k: usize) -> Result<Self> {
        beam.validate()?;
        if k == 0 {
            return Err(Error::invalid("mode", k, "mode numbers start at 1"));
        }
        // β_k L ≈ (k − ½)π: past mode 225 sinh(β_k L) overflows f64.
        if k > MAX_MODE_NUMBER {
            return Err(Error::invalid(
                "mode",
                k,
                format!("must be ≤ {MAX_MODE_NUMBER} (sinh β_k L overflows beyond)"),
            ));
        }
        let l = beam.length;
        let bl = frequency_root(k);
        let b = bl / l;
        let omega = bl * bl * (beam.ei / (beam.mass_per_length * l.powi(4))).sqrt();
        let (s, c) = bl.sin_cos();
        let delta = (s - bl.sinh()) / (c + bl.cosh());
        let one_plus_delta = (c + s + (-bl).exp()) / (c + bl.cosh());
        let d = (c + bl.cosh()) / (2.0 * bl.sinh() * s);
        let mut mode = CantileverMode {
            bl,
            omega,
            delta,
            d,
            i1: 0.0,
            i2: 0.0,
            i3: 0.0,
            b,
            one_plus_delta,
        };
        let m = beam.mass_per_length;
        mode.i1 = m * simpson(l, |x| x * mode.shape(x));
        mode.i2 = m * simpson(l, |x| mode.shape(x).powi(2));
        mode.i3 = beam.ei * simpson(l, |x| mode.curvature(x).powi(2));
        Ok(mode)
    }

    /// cosh y + Δ sinh y without the cancellation of two large terms.
    fn hyperbolic_part(&self, y: f64) -> f64 {
        let one_minus_delta = 2.0 - self.one_plus_delta;
        0.5 * (self.one_plus_delta * y.exp() + one_minus_delta * (-y).exp())
    }

    /// Mode shape φ(x) of eq. B.8, φ(L) = 1.
    pub fn shape(&self, x: f64) -> f64 {
        let y = self.b * x;
        self.d * (self.hyperbolic_part(y) - y.cos() - self.delta * y.sin())
    }

    /// Curvature φ''(x).
    pub fn curvature(&self, x: f64) -> f64 {
        let y = self.b * x;
        self.d * self.b * self.b * (self.hyperbolic_part(y) + y.cos() + self.delta * y.sin())
    }
}

/// The first `count` modes of `beam`.
pub fn modes(beam: &Beam, count: usize) -> Result<Vec<CantileverMode>> {
    (1..=count).map(|k| CantileverMode::new(beam, k)).collect()
}

/// Composite Simpson rule on \[0, l\]; 4000 panels integrate the smooth mode
/// products of the first five modes to ~1e-13 relative.
fn simpson(l: f64, f: impl Fn(f64) -> f64) -> f64 {
    const PANELS: usize = 4000;
    let h = l / PANELS as f64;
    let mut s = f(0.0) + f(l);
    for i in 1..PANELS {
        s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(i as f64 * h);
    }
    s * h / 3.0
}

/// One row of Table B.1 as printed in the thesis (blank cells are `None`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PrintedModeRow {
    /// Printed bL.
    pub bl: f64,
    /// Printed ω \[rad/s\] (the table's heading says "rad/dec").
    pub omega: f64,
    /// Printed Δ.
    pub delta: Option<f64>,
    /// Printed D.
    pub d: Option<f64>,
    /// Printed I₁ (mode 3's 0.00138 is a misprint of 0.0137).
    pub i1: f64,
    /// Printed I₂.
    pub i2: Option<f64>,
    /// Printed I₃.
    pub i3: Option<f64>,
}

/// Table B.1 exactly as printed, misprints and blank cells included.
pub const THESIS_TABLE_B1: [PrintedModeRow; 5] = [
    PrintedModeRow {
        bl: 1.8752,
        omega: 91.644,
        delta: Some(-0.7266),
        d: Some(0.5),
        i1: 0.2404,
        i2: Some(0.2113),
        i3: Some(1774.4),
    },
    PrintedModeRow {
        bl: 4.6942,
        omega: 574.294,
        delta: Some(-0.9805),
        d: Some(-0.5),
        i1: -0.03835,
        i2: Some(0.2113),
        i3: Some(69681.4),
    },
    PrintedModeRow {
        bl: 7.854,
        omega: 1606.0,
        delta: None,
        d: None,
        i1: 0.00138,
        i2: None,
        i3: None,
    },
    PrintedModeRow {
        bl: 10.9956,
        omega: 3151.0,
        delta: Some(-0.99998),
        d: Some(-0.5),
        i1: -0.00699,
        i2: Some(0.2113),
        i3: Some(2_097_707.0),
    },
    PrintedModeRow {
        bl: 14.137,
        omega: 5208.77,
        delta: Some(-0.9999),
        d: Some(0.5),
        i1: 0.00423,
        i2: Some(0.2113),
        i3: Some(5_732_162.0),
    },
];

/// The thesis's printed total inertia I_T \[kg·m²\] (= m L³/3 to the digits).
pub const THESIS_TOTAL_INERTIA: f64 = 0.2817;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_mode_up_to_the_bound_is_finite_and_the_next_is_refused() {
        let beam = Beam::default();
        for k in 1..=MAX_MODE_NUMBER {
            let m = CantileverMode::new(&beam, k).unwrap();
            let fields = [
                m.bl,
                m.omega,
                m.delta,
                m.d,
                m.i1,
                m.i2,
                m.i3,
                m.b,
                m.one_plus_delta,
            ];
            assert!(fields.iter().all(|v| v.is_finite()), "mode {k}: {fields:?}");
        }
        assert!(CantileverMode::new(&beam, MAX_MODE_NUMBER + 1).is_err());
    }
}
