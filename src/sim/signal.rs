//! Test signals for open-loop excitation and setpoint profiles.

use crate::error::{finite, positive, Error, Result};
use serde::Serialize;

/// A signal s(t) sampled at t = k·h.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Signal {
    /// `amplitude` for t ≥ `start`, else 0.
    Step {
        /// Level after the step.
        amplitude: f64,
        /// Step time \[s\].
        start: f64,
    },
    /// +`amplitude` for the first half of each period, −`amplitude` for the second.
    Square {
        /// Half peak-to-peak.
        amplitude: f64,
        /// Period \[s\].
        period: f64,
    },
    /// `amplitude`·sin(2π f t).
    Sine {
        /// Amplitude.
        amplitude: f64,
        /// Frequency \[Hz\].
        frequency: f64,
    },
    /// Pseudo-random binary sequence ±`amplitude` from a maximal-length
    /// 15-bit LFSR (x¹⁵ + x¹⁴ + 1), each bit held for `hold` samples.
    Prbs {
        /// Level.
        amplitude: f64,
        /// Samples per bit (≥ 1).
        hold: u32,
        /// Non-zero LFSR seed (low 15 bits used).
        seed: u16,
    },
}

impl Signal {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        match *self {
            Signal::Step { amplitude, start } => {
                finite("amplitude", amplitude)?;
                finite("start", start)?;
            }
            Signal::Square { amplitude, period } => {
                finite("amplitude", amplitude)?;
                positive("period", period)?;
            }
            Signal::Sine {
                amplitude,
                frequency,
            } => {
                finite("amplitude", amplitude)?;
                positive("frequency", frequency)?;
            }
            Signal::Prbs {
                amplitude,
                hold,
                seed,
            } => {
                finite("amplitude", amplitude)?;
                if hold == 0 {
                    return Err(Error::invalid("hold", hold, "must be ≥ 1"));
                }
                if seed & 0x7fff == 0 {
                    return Err(Error::invalid(
                        "seed",
                        seed,
                        "low 15 bits must not all be zero",
                    ));
                }
            }
        }
        Ok(())
    }

    /// A sampler producing s(k·h) for k = 0, 1, 2, …
    pub fn sampler(&self, h: f64) -> Result<SignalSampler> {
        self.validate()?;
        positive("h", h)?;
        let state = match *self {
            Signal::Prbs { seed, .. } => seed & 0x7fff,
            _ => 0,
        };
        Ok(SignalSampler {
            signal: *self,
            h,
            k: 0,
            lfsr: state,
            bit: 0.0,
        })
    }
}

/// Iterator over the samples of a [`Signal`].
#[derive(Debug, Clone)]
pub struct SignalSampler {
    signal: Signal,
    h: f64,
    k: u64,
    lfsr: u16,
    bit: f64,
}

impl Iterator for SignalSampler {
    type Item = f64;
    fn next(&mut self) -> Option<f64> {
        let t = self.k as f64 * self.h;
        let v = match self.signal {
            Signal::Step { amplitude, start } => {
                if t + 1e-9 * self.h >= start {
                    amplitude
                } else {
                    0.0
                }
            }
            Signal::Square { amplitude, period } => {
                // t = k·h from the sample index (not accumulated), so the phase does not drift.
                let phase = (t / period).fract();
                if phase < 0.5 - 1e-12 {
                    amplitude
                } else {
                    -amplitude
                }
            }
            Signal::Sine {
                amplitude,
                frequency,
            } => amplitude * (2.0 * std::f64::consts::PI * frequency * t).sin(),
            Signal::Prbs {
                amplitude, hold, ..
            } => {
                if self.k % hold as u64 == 0 {
                    let new = ((self.lfsr >> 14) ^ (self.lfsr >> 13)) & 1;
                    self.lfsr = ((self.lfsr << 1) | new) & 0x7fff;
                    self.bit = if new == 1 { 1.0 } else { -1.0 };
                }
                amplitude * self.bit
            }
        };
        self.k += 1;
        Some(v)
    }
}
