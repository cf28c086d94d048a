//! What a closed-loop run leaves: a record per loop per sample, and the
//! summary computed from them (RMS error over the last 2 s, overshoot,
//! excursion, final order and model, the closed-loop poles, the order
//! changes).

use crate::control::adaptive::ControlStep;
use crate::control::poles::{closed_loop_poles, Pole};
use crate::order::controller::ModGpc;
use crate::order::machine::OrderChange;
use crate::sim::config::ClosedLoopConfig;
use serde::Serialize;

/// One loop at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LoopRecord {
    /// Time \[s\].
    pub t: f64,
    /// Setpoint w(t).
    pub w: f64,
    /// Measured output y(t) (with noise).
    pub y: f64,
    /// The plant's true output (load disturbance included, no measurement
    /// noise): what the tracking statistics judge.
    pub y_plant: f64,
    /// Controller's step.
    #[serde(flatten)]
    pub control: ControlStep,
}

/// Per-loop summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopSummary {
    /// RMS of w − y over the last 2 s simulated (y the plant's true output,
    /// without measurement noise, here and in the statistics below).
    pub rms_error_last_2s: f64,
    /// max |w − y| over the run.
    pub max_abs_error: f64,
    /// Largest overshoot past a setpoint step, relative to the step (0 = none).
    pub overshoot: f64,
    /// Largest excursion: how far y left the range spanned by its initial
    /// value and every setpoint so far, relative to the setpoint's
    /// amplitude (0: y never left it). Unlike the overshoot it also counts
    /// a swing the wrong way, as when a start-up's first model has the
    /// wrong gain.
    pub excursion: f64,
    /// Time to track \[s\]: the first instant from which |w − y| stays
    /// below [`TRACKING_BAND`] × the setpoint's amplitude until the setpoint
    /// next changes (or the run ends), in the first setpoint segment that
    /// ends so; `None` if none does.
    pub time_to_track: Option<f64>,
    /// Time to the first informative estimate \[s\] (0 with a prior;
    /// `None` if the loop never left probing; see [`crate::control::probing`]).
    pub time_to_informative: Option<f64>,
    /// The factor the probing amplitude grew by under measurement noise
    /// (1 if it never grew; [`crate::control::probing`]).
    pub probing_scale: f64,
    /// Final model order.
    pub final_order: usize,
    /// Final estimator cost J.
    pub final_j: f64,
    /// Accumulated GPC cost.
    pub gpc_cost_total: f64,
    /// Nominal closed-loop poles of the final model q^-d B̂/Â (its dead time
    /// d included) with the final GPC law (T = 1).
    pub poles: Vec<Pole>,
    /// Order changes made by MOD, in time order.
    pub order_changes: Vec<OrderChange>,
    /// Dead-time changes of the on-line delay estimate (`from`, `to` in samples).
    pub delay_changes: Vec<OrderChange>,
    /// Changes of B̂'s extra coefficients (Clarke's extended B; `from`, `to`
    /// in coefficients): the extension MOD takes when the prior's dead-time
    /// check is left open at its order change, and its end at MOD's first
    /// look-ahead.
    pub b_extra_changes: Vec<OrderChange>,
    /// The dead time in use at the end \[samples\].
    pub final_delay: usize,
    /// The measurement-noise σ MOD's decisions stood on at the end: the
    /// told `mod.noise_std`, or its on-line estimate (0 without MOD, or
    /// before its first estimate).
    pub final_noise_level: f64,
    /// Final estimate â₁ … â_n of Â(q⁻¹) = 1 + â₁q⁻¹ + … .
    pub final_a: Vec<f64>,
    /// Final estimate b̂₁ … b̂_n of B̂(q⁻¹) = b̂₁ + b̂₂q⁻¹ + … of the CARIMA
    /// model Â y(t) = B̂ u(t − 1 − d) + ξ/Δ, d = `final_delay`.
    pub final_b: Vec<f64>,
    /// Time of the last MOD order change \[s\], if any.
    pub time_to_last_order_change: Option<f64>,
    /// Wall time of the criterion selector per sample \[µs\] (0 without one).
    pub selector_us_per_step: f64,
}

/// What a run produced.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// |y| beyond `divergence_factor` × setpoint peak, or non-finite, at some sample.
    pub diverged: bool,
    /// Time of divergence.
    pub diverged_at: Option<f64>,
    /// Why the run stopped early: the bound that was crossed, or the
    /// numerical failure (e.g. the estimator's covariance overflowing).
    pub stop_reason: Option<String>,
    /// Samples simulated.
    pub steps: usize,
    /// Worst loop's RMS tracking error over the last 2 s.
    pub rms_error_last_2s: f64,
    /// Worst loop's max |w − y|.
    pub max_abs_error: f64,
    /// Loop 1's final order.
    pub final_order: usize,
    /// Per loop.
    pub loops: Vec<LoopSummary>,
}

/// Records of every loop at every sample, and the summary.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// `records[k][i]`: loop i at sample k (empty when the records went to
    /// a sink, [`crate::sim::simulate_into`]).
    pub records: Vec<Vec<LoopRecord>>,
    /// Summary.
    pub summary: Summary,
}

/// Receives every sample's records as the run makes them (a trace writer, a
/// plot's decimator), so that a long run keeps nothing per sample.
pub type RecordSink<'a> = dyn FnMut(&[LoopRecord]) -> crate::error::Result<()> + 'a;

/// One loop's statistics, kept as the run goes: the last 2 s of squared
/// errors (a ring), the largest error, the overshoot and the time to track.
#[derive(Debug, Clone)]
struct LoopStats {
    /// Squared errors of the last `window` samples, oldest at `head` once full.
    ring: Vec<f64>,
    head: usize,
    window: usize,
    max_abs_error: f64,
    overshoot: Overshoot,
    excursion: Excursion,
    track: Track,
}

impl LoopStats {
    fn new(window: usize, amplitude: f64) -> Self {
        LoopStats {
            ring: Vec::with_capacity(window),
            head: 0,
            window,
            max_abs_error: 0.0,
            overshoot: Overshoot::default(),
            excursion: Excursion::new(amplitude),
            track: Track::new(TRACKING_BAND * amplitude),
        }
    }

    fn push(&mut self, r: &LoopRecord) {
        let e = r.w - r.y_plant;
        if self.window > 0 {
            if self.ring.len() < self.window {
                self.ring.push(e.powi(2));
            } else {
                self.ring[self.head] = e.powi(2);
                self.head = (self.head + 1) % self.window;
            }
        }
        self.max_abs_error = self.max_abs_error.max(e.abs());
        self.overshoot.push(r);
        self.excursion.push(r);
        self.track.push(r);
    }

    /// RMS over the ring, summed oldest first (as over the records' tail).
    fn rms(&self) -> f64 {
        if self.ring.is_empty() {
            return f64::NAN;
        }
        let n = self.ring.len();
        let sum: f64 = (0..n).map(|k| self.ring[(self.head + k) % n]).sum();
        (sum / n as f64).sqrt()
    }
}

/// Collects a run's records (or hands them to a sink), its statistics,
/// order changes and selector time as the run goes, and makes the summary
/// at its end.
pub(crate) struct Recorder<'s> {
    records: Vec<Vec<LoopRecord>>,
    sink: Option<&'s mut RecordSink<'s>>,
    stats: Vec<LoopStats>,
    steps: usize,
    changes: Vec<Vec<OrderChange>>,
    delay_changes: Vec<Vec<OrderChange>>,
    b_extra_changes: Vec<Vec<OrderChange>>,
    selector_time: Vec<std::time::Duration>,
}

impl<'s> Recorder<'s> {
    /// For a run of `steps` samples of `cfg`; records go to `sink` if given,
    /// else they are kept.
    pub fn new(cfg: &ClosedLoopConfig, steps: usize, sink: Option<&'s mut RecordSink<'s>>) -> Self {
        let loops = cfg.loops.len();
        let window = (2.0 / cfg.plant.h()).round() as usize;
        Recorder {
            records: if sink.is_some() {
                vec![]
            } else {
                Vec::with_capacity(steps)
            },
            sink,
            stats: cfg
                .loops
                .iter()
                .map(|l| LoopStats::new(window, l.setpoint.amplitude().abs()))
                .collect(),
            steps: 0,
            changes: vec![vec![]; loops],
            delay_changes: vec![vec![]; loops],
            b_extra_changes: vec![vec![]; loops],
            selector_time: vec![std::time::Duration::ZERO; loops],
        }
    }

    /// Every loop's record of one sample.
    pub fn push(&mut self, row: Vec<LoopRecord>) -> crate::error::Result<()> {
        for (st, r) in self.stats.iter_mut().zip(&row) {
            st.push(r);
        }
        self.steps += 1;
        match self.sink.as_mut() {
            Some(sink) => sink(&row),
            None => {
                self.records.push(row);
                Ok(())
            }
        }
    }

    /// An order change of loop `index`.
    pub fn order_change(&mut self, index: usize, change: OrderChange) {
        self.changes[index].push(change);
    }

    /// A dead-time change of loop `index`.
    pub fn delay_change(&mut self, index: usize, change: OrderChange) {
        self.delay_changes[index].push(change);
    }

    /// A change of loop `index`'s extra B coefficients.
    pub fn b_extra_change(&mut self, index: usize, change: OrderChange) {
        self.b_extra_changes[index].push(change);
    }

    /// Wall time loop `index`'s selector took at one sample.
    pub fn selector_time(&mut self, index: usize, elapsed: std::time::Duration) {
        self.selector_time[index] += elapsed;
    }

    /// The outcome: the records (if kept) and the summary, with the
    /// controllers' final state, where the run diverged and why it stopped.
    pub fn finish(
        self,
        cfg: &ClosedLoopConfig,
        ctrls: &[ModGpc],
        diverged_at: Option<f64>,
        stop_reason: Option<String>,
    ) -> Outcome {
        let steps = self.steps;
        let mut summary = summarise(cfg, &self.stats, steps, ctrls, diverged_at);
        for ((l, ch), st) in summary
            .loops
            .iter_mut()
            .zip(self.changes)
            .zip(self.selector_time)
        {
            l.time_to_last_order_change = ch.last().map(|c| c.t);
            l.order_changes = ch;
            l.selector_us_per_step = if steps == 0 {
                0.0
            } else {
                st.as_secs_f64() * 1e6 / steps as f64
            };
        }
        for ((l, d), b) in summary
            .loops
            .iter_mut()
            .zip(self.delay_changes)
            .zip(self.b_extra_changes)
        {
            l.delay_changes = d;
            l.b_extra_changes = b;
        }
        summary.stop_reason = stop_reason;
        Outcome {
            records: self.records,
            summary,
        }
    }
}

fn summarise(
    cfg: &ClosedLoopConfig,
    stats: &[LoopStats],
    steps: usize,
    ctrls: &[ModGpc],
    diverged_at: Option<f64>,
) -> Summary {
    let h = cfg.plant.h();
    let loops: Vec<LoopSummary> = (0..cfg.loops.len())
        .map(|i| {
            let st = &stats[i];
            let c = ctrls[i].controller();
            let est = c.estimator();
            let b = c.model_b();
            let poles =
                closed_loop_poles(est.a(), &b, &c.config().gpc, est.a(), &b).unwrap_or_default();
            LoopSummary {
                rms_error_last_2s: if diverged_at.is_some() {
                    f64::INFINITY
                } else {
                    st.rms()
                },
                max_abs_error: st.max_abs_error,
                overshoot: st.overshoot.worst(),
                excursion: st.excursion.worst(),
                time_to_track: st.track.time(),
                time_to_informative: c.probing().first_informative().map(|k| k as f64 * h),
                probing_scale: c.probing().scale(),
                final_order: c.order(),
                final_j: c.cost().j,
                gpc_cost_total: c.gpc_cost_total(),
                poles,
                order_changes: vec![],
                delay_changes: vec![],
                b_extra_changes: vec![],
                final_delay: c.delay(),
                final_noise_level: ctrls[i].noise_level(),
                final_a: est.a().to_vec(),
                final_b: est.b().to_vec(),
                time_to_last_order_change: None,
                selector_us_per_step: 0.0,
            }
        })
        .collect();
    Summary {
        diverged: diverged_at.is_some(),
        diverged_at,
        stop_reason: None,
        steps,
        rms_error_last_2s: loops
            .iter()
            .map(|l| l.rms_error_last_2s)
            .fold(0.0, f64::max),
        max_abs_error: loops.iter().map(|l| l.max_abs_error).fold(0.0, f64::max),
        final_order: loops.first().map_or(0, |l| l.final_order),
        loops,
    }
}

/// The band around the setpoint that counts as tracking: 5 % of the
/// setpoint's amplitude (the step, or the square wave's half peak-to-peak).
pub const TRACKING_BAND: f64 = 0.05;

/// [`LoopSummary::time_to_track`], sample by sample: per setpoint segment
/// the first sample after its last one outside the band.
#[derive(Debug, Clone)]
struct Track {
    band: f64,
    /// The current segment's setpoint, and the time of its first sample
    /// after the last one outside the band (None while the last is outside).
    segment: Option<(f64, Option<f64>)>,
    found: Option<f64>,
}

impl Track {
    fn new(band: f64) -> Self {
        Track {
            band,
            segment: None,
            found: None,
        }
    }

    fn push(&mut self, r: &LoopRecord) {
        if self.found.is_some() {
            return;
        }
        let inside = (r.w - r.y_plant).abs() < self.band;
        match &mut self.segment {
            Some((w, since)) if *w == r.w => {
                if !inside {
                    *since = None;
                } else if since.is_none() {
                    *since = Some(r.t);
                }
            }
            _ => {
                // A new segment: the one that ended inside the band settles.
                if let Some((_, Some(t))) = self.segment {
                    self.found = Some(t);
                    return;
                }
                self.segment = Some((r.w, inside.then_some(r.t)));
            }
        }
    }

    fn time(&self) -> Option<f64> {
        self.found.or(self.segment.and_then(|(_, since)| since))
    }
}

/// Largest excursion past the new level after each setpoint step, relative
/// to the step height, sample by sample.
#[derive(Debug, Clone, Default)]
struct Overshoot {
    started: bool,
    worst: f64,
    from: f64,
    target: f64,
    peak_excess: f64,
}

/// The range spanned by the initial output and the setpoints so far, and
/// the largest distance of y outside it.
#[derive(Debug, Clone)]
struct Excursion {
    amplitude: f64,
    range: Option<(f64, f64)>,
    worst: f64,
}

impl Excursion {
    fn new(amplitude: f64) -> Self {
        Excursion {
            amplitude,
            range: None,
            worst: 0.0,
        }
    }

    fn push(&mut self, r: &LoopRecord) {
        let (lo, hi) = self.range.get_or_insert((r.y_plant, r.y_plant));
        *lo = lo.min(r.w);
        *hi = hi.max(r.w);
        let outside = (*lo - r.y_plant).max(r.y_plant - *hi).max(0.0);
        self.worst = self.worst.max(outside);
    }

    fn worst(&self) -> f64 {
        if self.amplitude > 0.0 {
            self.worst / self.amplitude
        } else {
            0.0
        }
    }
}

impl Overshoot {
    fn push(&mut self, r: &LoopRecord) {
        if !self.started {
            self.started = true;
            self.from = r.y_plant;
            self.target = r.w;
        }
        if r.w != self.target {
            self.worst = self.worst.max(self.peak_excess);
            self.from = self.target;
            self.target = r.w;
            self.peak_excess = 0.0;
        }
        let step = self.target - self.from;
        if step.abs() > 1e-12 {
            self.peak_excess = self.peak_excess.max((r.y_plant - self.target) / step);
        }
    }

    fn worst(&self) -> f64 {
        self.worst.max(self.peak_excess)
    }
}
