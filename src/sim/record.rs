//! What a closed-loop run leaves: a record per loop per sample, and the
//! summary computed from them (RMS error over the last 2 s, overshoot,
//! final order and model, the closed-loop poles, the order changes).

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
    /// Controller's step.
    #[serde(flatten)]
    pub control: ControlStep,
}

/// Per-loop summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopSummary {
    /// RMS of w − y over the last 2 s simulated.
    pub rms_error_last_2s: f64,
    /// max |w − y| over the run.
    pub max_abs_error: f64,
    /// Largest overshoot past a setpoint step, relative to the step (0 = none).
    pub overshoot: f64,
    /// Time to track \[s\]: the first instant from which |w − y| stays
    /// below [`TRACKING_BAND`] × the setpoint's amplitude until the setpoint
    /// next changes (or the run ends), in the first setpoint segment that
    /// ends so; `None` if none does.
    pub time_to_track: Option<f64>,
    /// Time to the first informative estimate \[s\] (0 with a prior;
    /// `None` if the loop never left probing; see [`crate::control::probing`]).
    pub time_to_informative: Option<f64>,
    /// Final model order.
    pub final_order: usize,
    /// Final estimator cost J.
    pub final_j: f64,
    /// Accumulated GPC cost.
    pub gpc_cost_total: f64,
    /// Nominal closed-loop poles of the final model with the final GPC law.
    pub poles: Vec<Pole>,
    /// Order changes made by MOD, in time order.
    pub order_changes: Vec<OrderChange>,
    /// Dead-time changes of the on-line delay estimate (`from`, `to` in samples).
    pub delay_changes: Vec<OrderChange>,
    /// The dead time in use at the end \[samples\].
    pub final_delay: usize,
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
    /// `records[k][i]`: loop i at sample k.
    pub records: Vec<Vec<LoopRecord>>,
    /// Summary.
    pub summary: Summary,
}

/// Collects a run's records, order changes and selector time as the run
/// goes, and makes the summary at its end.
pub(crate) struct Recorder {
    records: Vec<Vec<LoopRecord>>,
    changes: Vec<Vec<OrderChange>>,
    delay_changes: Vec<Vec<OrderChange>>,
    selector_time: Vec<std::time::Duration>,
}

impl Recorder {
    /// Room for `steps` samples of `loops` loops.
    pub fn new(loops: usize, steps: usize) -> Self {
        Recorder {
            records: Vec::with_capacity(steps),
            changes: vec![vec![]; loops],
            delay_changes: vec![vec![]; loops],
            selector_time: vec![std::time::Duration::ZERO; loops],
        }
    }

    /// Every loop's record of one sample.
    pub fn push(&mut self, row: Vec<LoopRecord>) {
        self.records.push(row);
    }

    /// An order change of loop `index`.
    pub fn order_change(&mut self, index: usize, change: OrderChange) {
        self.changes[index].push(change);
    }

    /// A dead-time change of loop `index`.
    pub fn delay_change(&mut self, index: usize, change: OrderChange) {
        self.delay_changes[index].push(change);
    }

    /// Wall time loop `index`'s selector took at one sample.
    pub fn selector_time(&mut self, index: usize, elapsed: std::time::Duration) {
        self.selector_time[index] += elapsed;
    }

    /// The outcome: the records and their summary, with the controllers'
    /// final state, where the run diverged and why it stopped.
    pub fn finish(
        self,
        cfg: &ClosedLoopConfig,
        ctrls: &[ModGpc],
        diverged_at: Option<f64>,
        stop_reason: Option<String>,
    ) -> Outcome {
        let records = self.records;
        let mut summary = summarise(cfg, &records, ctrls, diverged_at);
        for ((l, ch), st) in summary
            .loops
            .iter_mut()
            .zip(self.changes)
            .zip(self.selector_time)
        {
            l.time_to_last_order_change = ch.last().map(|c| c.t);
            l.order_changes = ch;
            l.selector_us_per_step = if records.is_empty() {
                0.0
            } else {
                st.as_secs_f64() * 1e6 / records.len() as f64
            };
        }
        for (l, d) in summary.loops.iter_mut().zip(self.delay_changes) {
            l.delay_changes = d;
        }
        summary.stop_reason = stop_reason;
        Outcome { records, summary }
    }
}

fn summarise(
    cfg: &ClosedLoopConfig,
    records: &[Vec<LoopRecord>],
    ctrls: &[ModGpc],
    diverged_at: Option<f64>,
) -> Summary {
    let h = cfg.plant.h();
    let last = ((2.0 / h).round() as usize).min(records.len());
    let loops: Vec<LoopSummary> = (0..cfg.loops.len())
        .map(|i| {
            let series: Vec<&LoopRecord> = records.iter().filter_map(|r| r.get(i)).collect();
            let tail = &series[series.len().saturating_sub(last)..];
            let rms = if tail.is_empty() {
                f64::NAN
            } else {
                (tail.iter().map(|r| (r.w - r.y).powi(2)).sum::<f64>() / tail.len() as f64).sqrt()
            };
            let max_abs_error = series.iter().map(|r| (r.w - r.y).abs()).fold(0.0, f64::max);
            let c = ctrls[i].controller();
            let est = c.estimator();
            let poles = closed_loop_poles(est.a(), est.b(), &c.config().gpc, est.a(), est.b())
                .unwrap_or_default();
            LoopSummary {
                rms_error_last_2s: if diverged_at.is_some() {
                    f64::INFINITY
                } else {
                    rms
                },
                max_abs_error,
                overshoot: overshoot(&series),
                time_to_track: time_to_track(&series, cfg.loops[i].setpoint.amplitude()),
                time_to_informative: c.probing().first_informative().map(|k| k as f64 * h),
                final_order: c.order(),
                final_j: c.cost().j,
                gpc_cost_total: c.gpc_cost_total(),
                poles,
                order_changes: vec![],
                delay_changes: vec![],
                final_delay: c.delay(),
                time_to_last_order_change: None,
                selector_us_per_step: 0.0,
            }
        })
        .collect();
    Summary {
        diverged: diverged_at.is_some(),
        diverged_at,
        stop_reason: None,
        steps: records.len(),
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

/// See [`LoopSummary::time_to_track`].
fn time_to_track(series: &[&LoopRecord], amplitude: f64) -> Option<f64> {
    let band = TRACKING_BAND * amplitude.abs();
    let mut start = 0;
    while start < series.len() {
        let w = series[start].w;
        let end = start + series[start..].iter().take_while(|r| r.w == w).count();
        let segment = &series[start..end];
        let outside = segment.iter().rposition(|r| !((r.w - r.y).abs() < band));
        match outside {
            None => return Some(segment[0].t),
            Some(k) if k + 1 < segment.len() => return Some(segment[k + 1].t),
            Some(_) => start = end,
        }
    }
    None
}

/// Largest excursion past the new level after each setpoint step, relative
/// to the step height.
fn overshoot(series: &[&LoopRecord]) -> f64 {
    let mut worst = 0.0f64;
    let mut from = series.first().map_or(0.0, |r| r.y);
    let mut target = series.first().map_or(0.0, |r| r.w);
    let mut peak_excess = 0.0f64;
    for r in series {
        if r.w != target {
            worst = worst.max(peak_excess);
            from = target;
            target = r.w;
            peak_excess = 0.0;
        }
        let step = target - from;
        if step.abs() > 1e-12 {
            peak_excess = peak_excess.max((r.y - target) / step);
        }
    }
    worst.max(peak_excess)
}
