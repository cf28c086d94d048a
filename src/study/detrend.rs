//! Removing a log's offsets before identification (MATLAB's `detrend`):
//! an ARX model has no constant term, so an operating point left in u or y
//! (a pressure level, a boom angle) is fitted by the poles instead.

use serde::Serialize;

/// What to remove from a signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Detrend {
    /// Nothing. Default: on an integrating plant (valve command → angle)
    /// u = 0 means no motion, and removing u's mean would invent a drift.
    #[default]
    None,
    /// The mean: for signals around an operating point (a pressure, a
    /// speed).
    Mean,
    /// The least-squares straight line a + b·k.
    Linear,
}

/// What [`detrend`] removed: x(k) − (offset + slope·k).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Removed {
    /// The constant removed.
    pub offset: f64,
    /// The slope removed, per sample.
    pub slope: f64,
}

impl Removed {
    /// The trend removed at sample `k` (counted as in [`detrend`]; a
    /// negative `k` lies before the detrended samples): offset + slope·k.
    pub fn at(&self, k: f64) -> f64 {
        self.offset + self.slope * k
    }
}

/// Removes the trend `how` from `x` in place and says what it removed.
/// Values anywhere in f64's range are fitted without overflow; where the
/// trend or a value less its trend lies beyond the range (a step between
/// ±1.7e308 under a linear trend) the result holds infinite values, which
/// the caller checks for.
///
/// ```
/// use gpcmod::study::detrend::{detrend, Detrend};
/// let mut x = vec![1.0, 3.0, 5.0, 7.0];
/// let r = detrend(&mut x, Detrend::Linear);
/// assert!((r.offset - 1.0).abs() < 1e-12 && (r.slope - 2.0).abs() < 1e-12);
/// assert!(x.iter().all(|v| v.abs() < 1e-12));
/// let mut big = vec![1e308, 1e308, 1e308];
/// assert_eq!(detrend(&mut big, Detrend::Mean).offset, 1e308);
/// ```
pub fn detrend(x: &mut [f64], how: Detrend) -> Removed {
    let n = x.len() as f64;
    // Sums of values near f64's range overflow: the fit runs on x/s, with
    // s the largest magnitude, and is scaled back.
    let s = x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let s = if s > 0.0 && s.is_finite() { s } else { 1.0 };
    let removed = match how {
        Detrend::None => Removed {
            offset: 0.0,
            slope: 0.0,
        },
        _ if x.is_empty() => Removed {
            offset: 0.0,
            slope: 0.0,
        },
        Detrend::Mean => Removed {
            offset: x.iter().map(|v| v / s).sum::<f64>() / n * s,
            slope: 0.0,
        },
        Detrend::Linear => {
            // Centred time: the slope's normal equation decouples.
            let k_mean = (n - 1.0) / 2.0;
            let x_mean = x.iter().map(|v| v / s).sum::<f64>() / n;
            let (mut sxy, mut sxx) = (0.0, 0.0);
            for (k, v) in x.iter().enumerate() {
                let dk = k as f64 - k_mean;
                sxy += dk * (v / s - x_mean);
                sxx += dk * dk;
            }
            let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
            Removed {
                offset: (x_mean - slope * k_mean) * s,
                slope: slope * s,
            }
        }
    };
    if how != Detrend::None {
        for (k, v) in x.iter_mut().enumerate() {
            *v -= removed.offset + removed.slope * k as f64;
        }
    }
    removed
}
