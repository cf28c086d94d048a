//! Start-up without a model: probing (persistent excitation) while the
//! estimate is not informative, and the hand-over to GPC once it is
//! (Åström & Wittenmark, *Adaptive Control*, the practical issues of
//! start-up, excitation and safety nets).
//!
//! **Phases.** A controller whose estimator starts from a prior (θ₀ given)
//! starts in [`Phase::Control`]; one that starts from θ₀ = 0 knows nothing,
//! GPC's law on a zero B̂ gives Δu = 0 for ever, and it starts in
//! [`Phase::Probing`]: the input is held at its level u_h and a
//! pseudo-random binary sequence of amplitude a is added, u = u_h ± a
//! (within the input and rate limits), GPC's Δu is not applied.
//!
//! **Informative** (measured, not timed): over the last W samples the
//! estimator's a-priori prediction errors e explain the output's
//! increments Δy: Σe² ≤ ε·Σ(Δy)² (ε = `informative_ratio`), with at least
//! W = 2·(number of parameters) samples probed at the current order and an
//! estimated B̂(1) = Σb̂ that is not zero. A model that predicts one step
//! ahead better than "y does not move" by that factor has seen the input's
//! effect. The hand-over is bumpless: GPC's incremental law continues from
//! the last applied u. B̂(1)'s sign at the hand-over is the loop's sign.
//!
//! **Informative under noise** (ours). Under measurement noise the ratio
//! test cannot pass: at a fast sample rate the output's increments are
//! mostly noise, and a correct model's a-priori error keeps the noise's
//! equation error A(q⁻¹)v, of variance f = σ²·(1 + Σâᵢ²) per sample. With
//! a noise level σ known (MOD's on-line estimate, or the told `noiseStd`),
//! the estimate is also informative when its errors lie within the noise,
//! Σe² ≤ [`NOISE_FIT_FACTOR`]·f·(the window's weight), and its gain is
//! significant, B̂(1)² ≥ z²·f·sᵀPs with z = [`GAIN_CONFIDENCE`] (sᵀPs the
//! RLS covariance summed over B̂'s coefficients). A window that fits within
//! the noise with an insignificant gain says the probing signal lies below
//! the noise: the amplitude doubles, once per window, up to
//! `max_scale` × its set value (and half the input range). On noise-free
//! data f = 0 and neither rule acts.
//!
//! **Gain guard.** In control, a B̂(1) whose sign is not the loop's, or
//! whose magnitude falls below `gain_floor` × its value at the hand-over,
//! would make GPC's gain huge or of the wrong sign: the controller goes
//! back to probing (u held at its last value) until the estimate is
//! informative again. A sign change whose model still passes the
//! informativeness ratio test on the current window (Σe² ≤ ε·Σ(Δy)²) is
//! not that: the input's larger moves in control have corrected a sign the
//! probing window got wrong, and the new sign becomes the loop's, control
//! going on. A gain below the floor always hands back.

use crate::error::{Error, Result};
use crate::estimate::rls::{output_noise_gain, Rls};
use serde::Serialize;

/// Probing configuration. `Default`: on, amplitude 0 (automatic), ε = 0.01,
/// gain floor 0.1, a new PRBS bit every sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ProbingConfig {
    /// Whether a loop without a model probes (off: it waits for a
    /// setpoint-driven excitation that GPC on a zero model never makes).
    pub enabled: bool,
    /// Amplitude a of the probing signal, in u's units; 0 chooses
    /// [`AUTO_RANGE_FRACTION`] of the input range when both limits are
    /// finite, else [`AUTO_AMPLITUDE`].
    pub amplitude: f64,
    /// ε of the informativeness test Σe² ≤ ε·Σ(Δy)², in (0, 1).
    pub informative_ratio: f64,
    /// Fraction of the hand-over's |B̂(1)| below which control hands back
    /// to probing, in [0, 1) (0: only a sign change does).
    pub gain_floor: f64,
    /// Samples each PRBS bit is held (≥ 1).
    pub period: usize,
    /// Largest factor, ≥ 1, the probing amplitude may grow by when the
    /// signal lies below the measurement noise (1: it never grows).
    pub max_scale: f64,
}

/// Under noise, the estimate's a-priori errors are within the noise when
/// their mean square is at most this many times the noise floor f.
pub const NOISE_FIT_FACTOR: f64 = 4.0;
/// Under noise, the gain B̂(1) is significant at this many standard errors
/// from zero (3: a chance of 0.27 % for a zero gain, Gaussian errors).
pub const GAIN_CONFIDENCE: f64 = 3.0;

/// Automatic amplitude, as a fraction of (u_max − u_min)/2.
pub const AUTO_RANGE_FRACTION: f64 = 0.05;
/// Automatic amplitude without finite input limits (u's units).
pub const AUTO_AMPLITUDE: f64 = 1.0;

impl Default for ProbingConfig {
    fn default() -> Self {
        ProbingConfig {
            enabled: true,
            amplitude: 0.0,
            informative_ratio: 0.01,
            gain_floor: 0.1,
            period: 1,
            max_scale: 8.0,
        }
    }
}

impl ProbingConfig {
    /// Checks every parameter, naming the offending one; `u_min`, `u_max`
    /// are the input limits the amplitude must fit in.
    pub fn validate(&self, u_min: f64, u_max: f64) -> Result<()> {
        if !(self.amplitude >= 0.0 && self.amplitude.is_finite()) {
            return Err(Error::invalid(
                "probe.amplitude",
                self.amplitude,
                "must be finite and ≥ 0 (0: automatic)",
            ));
        }
        if self.amplitude > 0.0
            && u_min.is_finite()
            && u_max.is_finite()
            && 2.0 * self.amplitude > u_max - u_min
        {
            return Err(Error::invalid(
                "probe.amplitude",
                self.amplitude,
                format!("must fit in the input range [{u_min}, {u_max}]: 2a ≤ u_max − u_min"),
            ));
        }
        if !(self.informative_ratio > 0.0 && self.informative_ratio < 1.0) {
            return Err(Error::invalid(
                "probe.informative_ratio",
                self.informative_ratio,
                "must be in (0, 1)",
            ));
        }
        if !(self.gain_floor >= 0.0 && self.gain_floor < 1.0) {
            return Err(Error::invalid(
                "probe.gain_floor",
                self.gain_floor,
                "must be in [0, 1)",
            ));
        }
        if self.period == 0 {
            return Err(Error::invalid("probe.period", self.period, "must be ≥ 1"));
        }
        if !(self.max_scale >= 1.0 && self.max_scale.is_finite()) {
            return Err(Error::invalid(
                "probe.max_scale",
                self.max_scale,
                "must be finite and ≥ 1 (1: the amplitude never grows)",
            ));
        }
        Ok(())
    }

    /// The amplitude set for input limits `u_min`, `u_max` (before any
    /// growth under noise, [`Probing::scale`]).
    pub fn amplitude_for(&self, u_min: f64, u_max: f64) -> f64 {
        if self.amplitude > 0.0 {
            self.amplitude
        } else if u_min.is_finite() && u_max.is_finite() {
            AUTO_RANGE_FRACTION * 0.5 * (u_max - u_min)
        } else {
            AUTO_AMPLITUDE
        }
    }
}

/// What the controller is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    /// Input held, PRBS added; the estimate is not informative yet.
    Probing,
    /// GPC acts.
    Control,
}

impl Phase {
    /// 0 probing, 1 control (the trace column and FMU output).
    pub fn code(self) -> u8 {
        match self {
            Phase::Probing => 0,
            Phase::Control => 1,
        }
    }
}

/// The probing state of one loop.
#[derive(Debug, Clone, PartialEq)]
pub struct Probing {
    cfg: ProbingConfig,
    phase: Phase,
    /// 16-bit Fibonacci LFSR (taps 16, 14, 13, 11): period 65 535.
    lfsr: u16,
    /// Samples the current bit has been held.
    held: usize,
    /// Σe² and Σ(Δy)² over the current window (exponentially weighted).
    sum_e2: f64,
    sum_dy2: f64,
    /// Samples seen at the current order since probing (re)started.
    samples: usize,
    y_prev: Option<f64>,
    /// B̂(1) at the hand-over (its sign is the loop's).
    gain_ref: f64,
    /// Samples since start until the first hand-over.
    first_informative: Option<u64>,
    t: u64,
    /// The factor the amplitude has grown by under noise.
    scale: f64,
    /// Samples since the amplitude last grew.
    since_growth: usize,
}

/// The LFSR's start state.
const LFSR_SEED: u16 = 0xACE1;

impl Probing {
    /// The probing state of a controller whose estimate starts informative
    /// (a prior) or not.
    pub fn new(cfg: ProbingConfig, informative: bool, gain: f64) -> Self {
        Probing {
            cfg,
            phase: if informative || !cfg.enabled {
                Phase::Control
            } else {
                Phase::Probing
            },
            lfsr: LFSR_SEED,
            held: 0,
            sum_e2: 0.0,
            sum_dy2: 0.0,
            samples: 0,
            y_prev: None,
            gain_ref: if gain.is_finite() { gain } else { 0.0 },
            first_informative: informative.then_some(0),
            t: 0,
            scale: 1.0,
            since_growth: 0,
        }
    }

    /// The phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The configuration.
    pub fn config(&self) -> &ProbingConfig {
        &self.cfg
    }

    /// Replaces the configuration (between samples).
    pub fn set_config(&mut self, cfg: ProbingConfig) {
        self.cfg = cfg;
    }

    /// Samples from the start to the first informative estimate (0 with a
    /// prior), if reached.
    pub fn first_informative(&self) -> Option<u64> {
        self.first_informative
    }

    /// The factor the probing amplitude has grown by under noise (1 until
    /// the signal is found below the noise).
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// Restarts the informativeness window (e.g. at an order change: the
    /// new model's errors are a new test).
    pub fn restart_window(&mut self) {
        self.sum_e2 = 0.0;
        self.sum_dy2 = 0.0;
        self.samples = 0;
    }

    /// The ratio test of the current window: Σe² ≤ ε·Σ(Δy)².
    fn explains_increments(&self) -> bool {
        self.sum_dy2 > 0.0 && self.sum_e2 <= self.cfg.informative_ratio * self.sum_dy2
    }

    /// Takes one sample — the estimator's a-priori error `error` on the
    /// measurement `y`, with the estimator `rls` after its update and the
    /// measurement noise's standard deviation `noise_std` (0: noise-free or
    /// unknown) — and decides the phase for this sample's input.
    pub fn observe(&mut self, y: f64, error: f64, rls: &Rls, noise_std: f64) -> Phase {
        if !self.cfg.enabled {
            self.phase = Phase::Control;
            return self.phase;
        }
        if self.phase == Phase::Control && self.first_informative == Some(0) {
            // Started from a prior: it never goes back to probing, and
            // nothing here needs to be tracked.
            return self.phase;
        }
        let gain: f64 = rls.b().iter().sum();
        self.t = self.t.saturating_add(1);
        let dy = self.y_prev.map_or(0.0, |p| y - p);
        self.y_prev = Some(y);
        let window = 2 * rls.parameters().max(1);
        let keep = 1.0 - 1.0 / window as f64;
        self.sum_e2 = keep * self.sum_e2 + error * error;
        self.sum_dy2 = keep * self.sum_dy2 + dy * dy;
        self.samples = self.samples.saturating_add(1);
        match self.phase {
            Phase::Probing => {
                let full = self.samples >= window;
                let explains_increments = self.explains_increments();
                // The window's weight Σ keepᵏ: the noise floor's sum over it.
                let weight = (1.0 - keep.powf(self.samples as f64)) / (1.0 - keep);
                let noise_floor = noise_std * noise_std * output_noise_gain(rls.a());
                let within_noise =
                    noise_floor > 0.0 && self.sum_e2 <= NOISE_FIT_FACTOR * noise_floor * weight;
                let significant = within_noise
                    && gain * gain
                        >= GAIN_CONFIDENCE
                            * GAIN_CONFIDENCE
                            * noise_floor
                            * rls.gain_variance_factor();
                self.since_growth = self.since_growth.saturating_add(1);
                if full && within_noise && !significant && self.since_growth >= window {
                    self.scale = (2.0 * self.scale).min(self.cfg.max_scale);
                    self.since_growth = 0;
                }
                let informative = full
                    && (explains_increments || (within_noise && significant))
                    && gain != 0.0
                    && gain.is_finite();
                if informative {
                    self.phase = Phase::Control;
                    self.gain_ref = gain;
                    self.first_informative.get_or_insert(self.t);
                }
            }
            Phase::Control => {
                let wrong_sign = gain * self.gain_ref <= 0.0 && self.gain_ref != 0.0;
                let too_small = gain.abs() < self.cfg.gain_floor * self.gain_ref.abs();
                // A sign the controlled data have turned while the model
                // still explains the output's increments is the estimate
                // correcting the hand-over's sign (the probing window's gain
                // can be wrong at a few standard errors): control goes on
                // with the new sign, instead of holding an input the failing
                // sign drove to its limit.
                let corrected = wrong_sign
                    && !too_small
                    && gain != 0.0
                    && gain.is_finite()
                    && self.explains_increments();
                if corrected {
                    self.gain_ref = gain;
                } else if wrong_sign || too_small {
                    self.phase = Phase::Probing;
                    self.restart_window();
                }
            }
        }
        self.phase
    }

    /// The probing signal's next value, ±amplitude × [`scale`](Self::scale)
    /// (0 in control), at most `half_range` in magnitude.
    pub fn signal(&mut self, amplitude: f64, half_range: f64) -> f64 {
        if self.phase != Phase::Probing {
            return 0.0;
        }
        if self.held >= self.cfg.period {
            self.held = 0;
            let bit = (self.lfsr ^ (self.lfsr >> 2) ^ (self.lfsr >> 3) ^ (self.lfsr >> 5)) & 1;
            self.lfsr = (self.lfsr >> 1) | (bit << 15);
        }
        self.held += 1;
        let amplitude = (amplitude * self.scale).min(half_range.max(amplitude));
        if self.lfsr & 1 == 1 {
            amplitude
        } else {
            -amplitude
        }
    }
}

impl crate::snapshot::Save for Probing {
    fn save(&self, w: &mut crate::snapshot::SnapshotWriter) {
        w.usize(self.phase.code() as usize);
        w.usize(self.lfsr as usize);
        w.usize(self.held);
        w.f64(self.sum_e2);
        w.f64(self.sum_dy2);
        w.usize(self.samples);
        w.opt_f64(self.y_prev);
        w.f64(self.gain_ref);
        w.opt_usize(self.first_informative.map(|t| t as usize));
        w.usize(self.t as usize);
        w.f64(self.scale);
        w.usize(self.since_growth);
    }
}

impl crate::snapshot::Restore for Probing {
    fn restore(&mut self, r: &mut crate::snapshot::SnapshotReader<'_>) -> Result<()> {
        let bad = |what: &str, v: String| {
            Error::invalid(format!("snapshot.probing.{what}"), v, "out of range")
        };
        self.phase = match r.usize()? {
            0 => Phase::Probing,
            1 => Phase::Control,
            p => return Err(bad("phase", p.to_string())),
        };
        let lfsr = r.usize()?;
        self.lfsr = u16::try_from(lfsr)
            .ok()
            .filter(|l| *l != 0)
            .ok_or_else(|| bad("lfsr", lfsr.to_string()))?;
        self.held = r.usize()?;
        self.sum_e2 = r.f64()?;
        self.sum_dy2 = r.f64()?;
        self.samples = r.usize()?;
        self.y_prev = r.opt_f64()?;
        self.gain_ref = r.f64()?;
        self.first_informative = r.opt_usize()?.map(|t| t as u64);
        self.t = r.usize()? as u64;
        self.scale = r.f64()?;
        self.since_growth = r.usize()?;
        if !(self.scale >= 1.0 && self.scale.is_finite()) {
            return Err(bad("scale", self.scale.to_string()));
        }
        if let Some(first) = self.first_informative.filter(|f| *f > self.t) {
            return Err(bad("first_informative", first.to_string()));
        }
        for (name, v) in [
            ("sum_e2", self.sum_e2),
            ("sum_dy2", self.sum_dy2),
            ("gain_ref", self.gain_ref),
        ] {
            if !v.is_finite() || (name != "gain_ref" && v < 0.0) {
                return Err(bad(name, v.to_string()));
            }
        }
        Ok(())
    }
}
