//! The prior's dead-time check: in its first samples, a loop that starts
//! from a model (θ₀ given) asks which dead time that model fits the data
//! with.
//!
//! A prior is the plant's model without whatever delay the co-simulation
//! master or the plant adds: a master that steps every FMU and then
//! exchanges values (Jacobi, libcosim) applies u(t) one sample late, and the
//! exact prior then predicts y(t) from the wrong inputs. Left alone, the
//! estimator and MOD read the mismatch as a wrong model within a few samples
//! and the loop can run away (docs/robustness.md, "Dead time").
//!
//! **The check.** For each candidate dead time d, the configured one and up
//! to [`SPAN`] samples more (the type takes any range), the prior's
//! a-priori prediction error
//!
//! ```text
//! e_d(t) = y(t) + Σ a⁰_i y(t−i) − Σ b⁰_i u(t−i−d),    S_d = Σ_t e_d(t)²
//! ```
//!
//! is summed over the first samples. Once S_current > 0 over at least
//! [`MIN_SAMPLES`] samples, the check's target is the shortest candidate d
//! that every shorter candidate predicts a thousand times worse
//! (S_d < [`RATIO`]·S_k for every k < d) and no longer one predicts better.
//! A target longer than the current dead time becomes the controller's at
//! once: the estimator restarts from the prior with it (bumpless: u and Δu
//! are untouched). The check ends after [`WINDOW_PER_PARAMETER`] samples per
//! parameter or at an order change.
//!
//! **Under noise, a variance-ratio test at the end.** Measurement noise
//! keeps every S_d at the noise's level, so the thousandfold test above
//! decides only on noise-free data. At the sample the check ends, m
//! samples in, the current dead time gives way if
//!
//! ```text
//! S_current ≥ F₁₋ₐ(m, m) · min_{d > current} S_d,   α = 1 % by default (LEVEL),
//! ```
//!
//! the one-sided test of two residual variances over the same m samples
//! ([`crate::stats::f_upper_quantile`]), and the dead time taken is, as
//! above, the shortest the data cannot tell from the best: the first d
//! with S_d within F₁₋ₐ(m, m) of that minimum and S_current at least that
//! factor above S_d. α is the test's nominal level: the sums share the
//! noise, the minimum is over up to [`SPAN`] longer candidates, and
//! measurement noise leaves the equation error coloured (A(q⁻¹)v), so the
//! actual rate differs; tests/delay_check.rs measures it on synthetic
//! data, docs/robustness.md on the matrix. It is made once, at the end, because an
//! under-modelled prior can look hundreds of times better one sample later
//! in its first samples and no better over the window (servo-from-3's
//! servovalve lag; docs/robustness.md, "Dead time").
//!
//! **Why the shortest, and why only upward.** Before the input has reached
//! the output, every delay at least as long as the true one predicts the
//! same zeros: the data cannot yet tell them apart, and the shortest of them
//! is the one that keeps the loop acting soonest. Each sample that shows
//! no response yet rules the shortest out, so the target climbs a sample at
//! a time to the true dead time and stops there: behind a master's extra
//! sample the check moves to 1 in the second sample, on the arm with three
//! samples of transport delay it moves 0 → 1 → 2 → 3 in the first three.
//!
//! **Interrupted.** An order change ends the check before its end (the
//! prior is of the first order). If by then a longer candidate has
//! predicted better than the dead time in use
//! ([`favours_longer`](PriorDelayCheck::favours_longer)), the question is
//! open, and MOD hands it to the estimator: Clarke's extended B, one extra
//! coefficient, until MOD's first look-ahead ([`crate::order::ModGpc`]).
//!
//! With the right dead time the prior predicts the noise-free output
//! exactly, so the test is immediate and safe: a loop whose prior fits at
//! its configured delay never changes it (S_current stays at the noise's
//! level and no candidate is a thousand times better).

use crate::error::Result;
use crate::snapshot::{SnapshotReader, SnapshotWriter};
use crate::stats::f_upper_quantile;
use std::fmt;

/// S_d ≤ RATIO·S_current moves the dead time to d.
pub const RATIO: f64 = 1e-3;
/// Level α of the variance-ratio test at the check's end.
pub const LEVEL: f64 = 0.01;
/// Samples the check needs before it may decide.
pub const MIN_SAMPLES: usize = 2;
/// The check runs for this many samples per parameter of the prior's model.
pub const WINDOW_PER_PARAMETER: usize = 2;
/// Most candidate dead times checked.
pub const MAX_CANDIDATES: usize = 8;
/// A controller's check covers its configured dead time and this many
/// samples more: the hydraulic arm's three samples of transport delay and a
/// co-simulation master's extra one.
pub const SPAN: usize = 4;

/// A dead time the check moves the controller to, and the evidence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DelayMove {
    /// The dead time in use before \[samples\].
    pub from: usize,
    /// The dead time the data show \[samples\].
    pub to: usize,
    /// Which test found it.
    pub test: DelayTest,
}

/// The test behind a [`DelayMove`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum DelayTest {
    /// Every shorter candidate predicts at least 1/[`RATIO`] times worse.
    Thousandfold,
    /// At the check's end: S_from / S_to = `ratio` ≥ `bound` = F₁₋ₐ(m, m)
    /// over m = `samples`.
    VarianceRatio {
        /// S_from / S_to.
        ratio: f64,
        /// The test's level α.
        level: f64,
        /// F₁₋ₐ(m, m).
        bound: f64,
        /// m.
        samples: usize,
    },
}

impl fmt::Display for DelayMove {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.test {
            DelayTest::Thousandfold => write!(
                f,
                "every shorter dead time predicts the first samples at least {} times worse than d = {}",
                1.0 / RATIO,
                self.to
            ),
            DelayTest::VarianceRatio {
                ratio,
                level,
                bound,
                samples,
            } => write!(
                f,
                "over the first {samples} samples d = {} predicts {ratio:.3} times better than d = {} (≥ {bound:.3}, the F({samples}, {samples}) quantile at level {level})",
                self.to,
                self.from
            ),
        }
    }
}

/// The check's state.
#[derive(Debug, Clone)]
pub struct PriorDelayCheck {
    /// The prior θ₀ = [a⁰, b⁰] and its order.
    theta0: Vec<f64>,
    order: usize,
    /// The smallest candidate (the configured dead time).
    lowest: usize,
    candidates: usize,
    sums: [f64; MAX_CANDIDATES],
    samples: usize,
    active: bool,
    /// α of the variance-ratio test; 0 turns it off.
    level: f64,
    /// F₁₋ₐ(m, m) at the check's end, m its window (∞ with the test off):
    /// computed once, off the step path.
    bound: f64,
}

impl PriorDelayCheck {
    /// A check of the prior `theta0` (order n = len/2) over dead times
    /// `lowest`..=max(`lowest` + 1, `highest`) (at most [`MAX_CANDIDATES`]).
    pub fn new(theta0: &[f64], lowest: usize, highest: usize) -> Self {
        let highest = highest.max(lowest.saturating_add(1));
        PriorDelayCheck {
            theta0: theta0.to_vec(),
            order: theta0.len() / 2,
            lowest,
            candidates: (highest - lowest).min(MAX_CANDIDATES - 1) + 1,
            sums: [0.0; MAX_CANDIDATES],
            samples: 0,
            active: true,
            level: 0.0,
            bound: f64::INFINITY,
        }
        .with_level(LEVEL)
    }

    /// Samples the check runs for: [`WINDOW_PER_PARAMETER`] per parameter.
    fn window(&self) -> usize {
        WINDOW_PER_PARAMETER * 2 * self.order
    }

    /// The same check with the variance-ratio test at level `level`
    /// (default [`LEVEL`]; 0: the thousandfold test alone; the caller keeps
    /// it in [0, 0.5)).
    pub fn with_level(mut self, level: f64) -> Self {
        debug_assert!((0.0..0.5).contains(&level), "level {level}");
        self.level = level;
        let m = self.window();
        // At least 1 whatever the level's rounding: the best candidate is
        // always within the bound of itself.
        self.bound = if level > 0.0 {
            f_upper_quantile(m, m, level).max(1.0)
        } else {
            f64::INFINITY
        };
        self
    }

    /// The prior θ₀ it checks.
    pub fn prior(&self) -> &[f64] {
        &self.theta0
    }

    /// The prior's order.
    pub fn order(&self) -> usize {
        self.order
    }

    /// Ends the check (e.g. at an order change: the prior is of the first order).
    pub fn stop(&mut self) {
        self.active = false;
    }

    /// Whether the check still runs.
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// Whether the check's question is still open with the data leaning to
    /// a longer dead time: the dead time in use, `delay_in_use`, is still
    /// the configured one (no test has moved it), and over the samples so
    /// far (at least [`MIN_SAMPLES`]) a longer candidate has predicted
    /// better, min_{d > lowest} S_d < S_lowest. Asked when an order change
    /// is about to end the check before its test.
    pub fn favours_longer(&self, delay_in_use: usize) -> bool {
        let sums = &self.sums[..self.candidates];
        delay_in_use == self.lowest
            && self.samples >= MIN_SAMPLES
            && sums[0].is_finite()
            && sums[1..].iter().any(|s| *s < sums[0])
    }

    /// Largest dead time a candidate may have.
    pub fn highest(&self) -> usize {
        self.lowest + (self.candidates - 1)
    }

    /// One sample: the new measurement `y` = y(t), the past outputs
    /// `y_past` = [y(t−1), …] and inputs `u_past` = [u(t−1), …] (at least
    /// n + [`highest`](Self::highest) of them), the dead time in use.
    /// Returns the dead time to change to, if the data show one.
    pub fn observe(
        &mut self,
        y: f64,
        y_past: &[f64],
        u_past: &[f64],
        current: usize,
    ) -> Option<DelayMove> {
        if !self.active {
            return None;
        }
        let n = self.order;
        let (a, b) = self.theta0.split_at(n);
        let ar: f64 = a.iter().zip(y_past).map(|(a, y)| a * y).sum();
        for (k, sum) in self.sums[..self.candidates].iter_mut().enumerate() {
            let d = self.lowest + k;
            let bu: f64 = b.iter().zip(&u_past[d..]).map(|(b, u)| b * u).sum();
            let e = y + ar - bu;
            *sum += e * e;
        }
        self.samples = self.samples.saturating_add(1);
        let ending = self.samples >= self.window();
        if ending {
            self.active = false;
        }
        // A dead time outside the candidates (set by another rule) has no sum
        // to compare with: the check has nothing to decide.
        let at = current.checked_sub(self.lowest)?;
        let s_current = *self.sums[..self.candidates].get(at)?;
        if self.samples < MIN_SAMPLES || !(s_current > 0.0 && s_current.is_finite()) {
            return None;
        }
        let sums = &self.sums[..self.candidates];
        // The shortest dead time every shorter candidate predicts a thousand
        // times worse: before the input has reached the output the longer
        // delays all predict the same zeros, so a longer one is taken only
        // once the data separate it.
        let exact = (0..self.candidates).find(|&k| {
            sums[..k].iter().all(|s| sums[k] < RATIO * s)
                && sums[k + 1..].iter().all(|s| sums[k] <= *s)
        });
        if let Some(k) = exact {
            let to = self.lowest + k;
            return (to > current).then_some(DelayMove {
                from: current,
                to,
                test: DelayTest::Thousandfold,
            });
        }
        if !ending || !(self.level > 0.0) {
            return None;
        }
        let s_best = sums[at + 1..].iter().copied().fold(f64::INFINITY, f64::min);
        let bound = self.bound;
        // As above, the shortest of the candidates the data cannot tell from
        // the best: within the bound of it, and the current dead time the
        // bound worse.
        let k = (at + 1..self.candidates)
            .find(|&k| sums[k] <= bound * s_best && s_current >= bound * sums[k])?;
        let ratio = s_current / sums[k];
        Some(DelayMove {
            from: current,
            to: self.lowest + k,
            test: DelayTest::VarianceRatio {
                ratio,
                level: self.level,
                bound,
                samples: self.samples,
            },
        })
    }

    /// Saves the running state (the prior comes from the configuration).
    pub fn save(&self, w: &mut SnapshotWriter) {
        w.bool(self.active);
        w.usize(self.samples);
        w.f64s(&self.sums[..self.candidates]);
    }

    /// Restores what [`save`](Self::save) wrote.
    pub fn restore(&mut self, r: &mut SnapshotReader<'_>) -> Result<()> {
        let active = r.bool()?;
        let samples = r.usize()?;
        let mut sums = [0.0; MAX_CANDIDATES];
        r.f64s_into("controller.delay_check_sums", &mut sums[..self.candidates])?;
        if let Some(v) = sums.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
            return Err(crate::error::Error::invalid(
                "snapshot.controller.delay_check_sums",
                *v,
                "must be finite and ≥ 0",
            ));
        }
        // A running check has not reached its end: its test is made there.
        if active && samples >= self.window() {
            return Err(crate::error::Error::invalid(
                "snapshot.controller.delay_check_samples",
                samples,
                format!("a running check ends at {}", self.window()),
            ));
        }
        self.active = active;
        self.samples = samples;
        self.sums = sums;
        Ok(())
    }
}
