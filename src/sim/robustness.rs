//! The robustness matrix: every built-in scenario with MOD on, run under
//! each of a list of conditions the thesis never tried (a cold start, a
//! co-simulation master's extra sample of delay, plant dead time, other
//! setpoint amplitudes), judged by MOD's acceptance rule.
//!
//! A condition is a set of `--set` overrides ([`crate::params::set`]) with
//! the scenarios it applies to and how a run is judged. Conditions with a
//! random element (noise) run once per seed; the counts are reported per
//! seed, with their mean and worst.
//!
//! **Judging a run.** With [`Judge::Acceptance`] a run is *accepted* when it
//! does not diverge, every MOD loop ends at an order in [plant order,
//! plant order + 2] ([`PlantSpec::loop_orders`](crate::sim::PlantSpec::loop_orders)),
//! and every MOD loop's RMS error over the last 2 s is below 5 % of its
//! setpoint amplitude (the scenarios' 0.05 for the link's unit square wave
//! and 0.025 rad for the arm's 0.5 rad step, scaled with the amplitude). A
//! run *tracks* when it meets the RMS bound without diverging, whatever the
//! order. With [`Judge::Tracks`] a run is accepted when it tracks (the
//! order window does not apply: e.g. with unmodelled dead time the plant's
//! order is not the controller's business). With [`Judge::NoiseWindow`]
//! (the noise conditions) the order window widens downwards to the order of
//! the plant's sampled u → y model once pole–zero pairs closer than
//! [`IO_CANCELLATION`] are removed
//! ([`PlantSpec::loop_io_orders`](crate::sim::PlantSpec::loop_io_orders)).
//!
//! Every error statistic is taken on the plant's true output, without the
//! measurement noise (the simulator knows it), so that noise itself is not
//! counted as tracking error.
//!
//! **On `GpcMod.fmu`'s defaults.** [`use_fmu_defaults`] gives every loop of
//! a scenario the controller the FMU runs from its start values (θ₀ = 0,
//! the library's tuning, MOD on), keeping only what an FMU user sets: the
//! sample period and the input limits. [`Condition::on_fmu_defaults`] then
//! judges every loop, not only the scenario's MOD loops.

use crate::control::adaptive::AdaptiveGpcConfig;
use crate::error::Result;
use crate::sim::config::{ClosedLoopConfig, EstimatorInit};
use crate::sim::record::TRACKING_BAND;
use crate::sim::scenario::{builtin, Scenario};
use crate::sim::{simulate, PlantSpec};
use serde::Serialize;

/// How a condition's runs are judged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Judge {
    /// MOD's acceptance rule: no divergence, final order in [plant, plant + 2], RMS bound.
    Acceptance,
    /// Tracking only: no divergence and the RMS bound.
    Tracks,
    /// Under measurement noise: no divergence, the RMS bound, and a final
    /// order in [u → y order, plant order + 2] (a mode whose signature lies
    /// below the noise floor cannot be seen).
    NoiseWindow,
}

/// Which scenarios a condition applies to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Applies {
    /// Every MOD scenario.
    All,
    /// The MOD scenarios on the hydraulic arm.
    HydraulicArm,
}

/// One condition of the matrix.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Condition {
    /// Short name (`baseline`, `cold-start`, …).
    pub name: &'static str,
    /// One line.
    pub description: &'static str,
    /// `--set` overrides applied to the scenario.
    pub sets: Vec<(&'static str, String)>,
    /// A run at least this long \[s\] (the scenario's duration if longer).
    pub min_duration: Option<f64>,
    /// The scenarios it applies to.
    pub applies: Applies,
    /// How runs are judged.
    pub judge: Judge,
    /// Seeds to run (`noise.seed`); one run without a seed if empty.
    pub seeds: Vec<u64>,
    /// Every MOD loop starts at its plant's order (after the condition's
    /// overrides; θ₀ as the scenario's `estimator.init` says), so that each
    /// order change is a false alarm ([`Condition::at_plant_order`]).
    pub from_plant_order: bool,
    /// Every loop is judged, for scenarios on `GpcMod.fmu`'s defaults
    /// ([`Condition::on_fmu_defaults`]).
    pub fmu_defaults: bool,
}

impl Condition {
    /// `scenario`'s run under the condition with noise seed `seed`: its
    /// settings and its least duration (the start at the plant's order is
    /// [`run_one`]'s, which judges it).
    pub fn configure(&self, scenario: &Scenario, seed: Option<u64>) -> Result<ClosedLoopConfig> {
        let mut cfg = scenario.config.clone();
        for (k, v) in &self.sets {
            crate::params::set(&mut cfg, k, v)?;
        }
        if let Some(seed) = seed {
            crate::params::set(&mut cfg, "noise.seed", &seed.to_string())?;
        }
        if let Some(d) = self.min_duration {
            cfg.duration = cfg.duration.max(d);
        }
        Ok(cfg)
    }

    /// Whether the condition runs `scenario`: on its plant, and, from the
    /// plant's order, not on a plant that changes order mid-run.
    pub fn applies_to(&self, scenario: &Scenario) -> bool {
        let plant = match self.applies {
            Applies::All => true,
            Applies::HydraulicArm => {
                matches!(scenario.config.plant, PlantSpec::HydraulicArm { .. })
            }
        };
        plant
            && !(self.from_plant_order
                && matches!(
                    scenario.config.plant,
                    PlantSpec::FlexibleLink {
                        mode_change: Some(_),
                        ..
                    }
                ))
    }

    fn new(name: &'static str, description: &'static str, sets: &[(&'static str, &str)]) -> Self {
        Condition {
            name,
            description,
            sets: sets.iter().map(|(k, v)| (*k, v.to_string())).collect(),
            min_duration: None,
            applies: Applies::All,
            judge: Judge::Acceptance,
            seeds: vec![],
            from_plant_order: false,
            fmu_defaults: false,
        }
    }

    /// The condition for scenarios whose loops all run `GpcMod.fmu`'s
    /// defaults ([`use_fmu_defaults`]): every loop is judged, since every
    /// loop runs MOD (a scenario's fixed-order joint included).
    pub fn on_fmu_defaults(mut self) -> Self {
        self.fmu_defaults = true;
        self
    }

    /// The condition with every MOD loop started at its plant's order (the
    /// plant's order once the condition's overrides apply: the arm's with
    /// dead time counts the delay), from the plant family's model at that
    /// order unless the condition starts from θ₀ = 0. A loop started at the
    /// right order has nothing to correct, so each order change it makes is
    /// a false alarm ([`Run::changes_per_10s`]). Scenarios whose plant
    /// changes its order during the run (mode-appears-at-5s) have no one
    /// right order and are left out.
    pub fn at_plant_order(mut self) -> Self {
        self.from_plant_order = true;
        self
    }

    /// The condition over seeds 1..=`count` instead of [`NOISE_SEEDS`] if it
    /// has seeds (a noisy condition); unchanged if it has none. More seeds
    /// narrow the mean's sampling spread: a count out of 20 varies by about
    /// two runs from seed to seed (docs/robustness.md). `count` must lie in
    /// 1..=[`MAX_SEEDS`].
    pub fn with_seed_count(mut self, count: usize) -> Result<Self> {
        if !(1..=MAX_SEEDS).contains(&count) {
            return Err(crate::error::Error::invalid(
                "seeds",
                count,
                format!("must lie in [1, {MAX_SEEDS}]"),
            ));
        }
        if !self.seeds.is_empty() {
            self.seeds = (1..=count as u64).collect();
        }
        Ok(self)
    }
}

/// The most seeds [`Condition::with_seed_count`] accepts.
pub const MAX_SEEDS: usize = 1000;

/// Pole–zero pairs closer than this do not count in the u → y order of
/// [`Judge::NoiseWindow`] (the tolerance `mod_acceptance` prints with).
pub const IO_CANCELLATION: f64 = 0.02;

/// The start-up \[s\] that [`Run::changes_after_start_up_per_10s`] leaves
/// out: it holds MOD's decisions before its first noise estimate (0.52 s
/// into a link run) and its first look-ahead (0.59 s on the link, 0.2 s on
/// the arm), so that the order changes after it are those of the loop in
/// operation.
pub const START_UP: f64 = 1.0;

/// The seeds every noisy condition runs (`noise.seed`).
pub const NOISE_SEEDS: [u64; 5] = [1, 2, 3, 4, 5];

/// Duration of the cold-start runs \[s\]: at least this long, so that the
/// probing phase does not eat into the last 2 s the acceptance judges.
pub const COLD_START_DURATION: f64 = 10.0;

/// The conditions `gpcmod robustness` runs by default.
pub fn conditions() -> Vec<Condition> {
    // A cold start: θ₀ = 0, and a run long enough that probing stays out
    // of the judged last 2 s.
    let cold = |mut c: Condition| {
        c.sets.insert(0, ("estimator.init", "zero".to_string()));
        c.min_duration = Some(COLD_START_DURATION);
        c
    };
    let arm = |mut c: Condition| {
        c.applies = Applies::HydraulicArm;
        c.judge = Judge::Tracks;
        c
    };
    let noisy = |mut c: Condition| {
        c.judge = Judge::NoiseWindow;
        c.seeds = NOISE_SEEDS.to_vec();
        c
    };
    vec![
        Condition::new("baseline", "the scenarios as the thesis runs them", &[]),
        cold(Condition::new(
            "cold-start",
            "estimator started from θ₀ = 0 (no plant-family prior)",
            &[],
        )),
        Condition::new(
            "delayed-exchange",
            "u reaches the plant one sample later (a step-all-then-exchange master)",
            &[("sim.exchange", "delayed")],
        ),
        cold(Condition::new(
            "cold-start+delayed",
            "both: θ₀ = 0 and the master's extra sample of delay",
            &[("sim.exchange", "delayed")],
        )),
        arm(Condition::new(
            "arm-dead-time-1",
            "hydraulic arm with 1 sample of transport delay, unknown to the controller",
            &[("plant.delay_steps", "1")],
        )),
        arm(Condition::new(
            "arm-dead-time-3",
            "hydraulic arm with 3 samples of transport delay, unknown to the controller",
            &[("plant.delay_steps", "3")],
        )),
        Condition::new(
            "amplitude-0.1",
            "every setpoint amplitude 0.1 (rad)",
            &[("setpoint.amplitude", "0.1")],
        ),
        Condition::new(
            "amplitude-5",
            "every setpoint amplitude 5 (rad)",
            &[("setpoint.amplitude", "5")],
        ),
        cold(Condition::new(
            "cold-start+amplitude-0.1",
            "the cold start with every setpoint amplitude 0.1 (rad)",
            &[("setpoint.amplitude", "0.1")],
        )),
        cold(Condition::new(
            "cold-start+amplitude-5",
            "the cold start with every setpoint amplitude 5 (rad)",
            &[("setpoint.amplitude", "5")],
        )),
        noisy(Condition::new(
            "noise-1e-3",
            "white measurement noise, σ = 1e-3 × the setpoint amplitude, not told to MOD",
            &[("noise.std", "1e-3"), ("noise.relative", "true")],
        )),
        noisy(Condition::new(
            "noise-3e-3",
            "white measurement noise, σ = 3e-3 × the setpoint amplitude, not told to MOD",
            &[("noise.std", "3e-3"), ("noise.relative", "true")],
        )),
        noisy(Condition::new(
            "noise-1e-2",
            "white measurement noise, σ = 1e-2 × the setpoint amplitude, not told to MOD",
            &[("noise.std", "1e-2"), ("noise.relative", "true")],
        )),
        noisy(Condition::new(
            "coloured-3e-3",
            "AR(1) measurement noise (pole 0.9), σ = 3e-3 × the setpoint amplitude, not told to MOD",
            &[("noise.std", "3e-3"), ("noise.relative", "true"), ("noise.pole", "0.9")],
        )),
        cold(noisy(Condition::new(
            "cold-start+noise-1e-3",
            "the cold start under white measurement noise, σ = 1e-3 × the setpoint amplitude, not told to MOD",
            &[("noise.std", "1e-3"), ("noise.relative", "true")],
        ))),
        cold(noisy(Condition::new(
            "cold-start+noise-1e-2",
            "the cold start under white measurement noise, σ = 1e-2 × the setpoint amplitude, not told to MOD",
            &[("noise.std", "1e-2"), ("noise.relative", "true")],
        ))),
        cold(noisy(Condition::new(
            "cold-start+delayed+noise-1e-3",
            "the cold start behind the delayed exchange under white measurement noise, σ = 1e-3 × the setpoint amplitude, not told to MOD (the FMU's defaults in a step-all-then-exchange master)",
            &[("sim.exchange", "delayed"), ("noise.std", "1e-3"), ("noise.relative", "true")],
        ))),
        noisy(Condition::new(
            "delayed+noise-1e-3",
            "the delayed exchange under white measurement noise, σ = 1e-3 × the setpoint amplitude, not told to MOD",
            &[("sim.exchange", "delayed"), ("noise.std", "1e-3"), ("noise.relative", "true")],
        )),
        Condition::new(
            "load-step",
            "an output load step of 10 % of the setpoint amplitude at mid-run",
            &[("disturbance.step", "0.1")],
        ),
    ]
}

/// One scenario under one condition and seed. Its "MOD loops" are the
/// loops whose order MOD decides in the scenario as built in
/// ([`judged_loops`]), judged also when `--set mod.enabled=false` turns
/// MOD off (their final order is then the estimator's order throughout).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Run {
    /// Scenario name.
    pub scenario: &'static str,
    /// `noise.seed`, if the condition has seeds.
    pub seed: Option<u64>,
    /// Accepted by the condition's judge.
    pub accepted: bool,
    /// Tracks: no divergence, every MOD loop within its RMS bound.
    pub tracks: bool,
    /// Diverged.
    pub diverged: bool,
    /// Why the run stopped early, if it did.
    pub stop_reason: Option<String>,
    /// Simulated duration \[s\].
    pub duration: f64,
    /// Per MOD loop: final order.
    pub final_orders: Vec<usize>,
    /// Per MOD loop: the plant's order.
    pub plant_orders: Vec<usize>,
    /// Per MOD loop: the order of the plant's sampled u → y model
    /// (pole–zero pairs closer than [`IO_CANCELLATION`] removed).
    pub io_orders: Vec<usize>,
    /// Per MOD loop: RMS error over the last 2 s.
    pub rms_last_2s: Vec<f64>,
    /// Per MOD loop: the RMS bound (5 % of the setpoint amplitude).
    pub rms_bounds: Vec<f64>,
    /// Per MOD loop: time to track \[s\] (|w − y| < 5 % of the step, held).
    pub time_to_track: Vec<Option<f64>>,
    /// Per MOD loop: time to the first informative estimate \[s\].
    pub time_to_informative: Vec<Option<f64>>,
    /// Per MOD loop: the largest excursion of y outside the range its
    /// setpoints span, relative to the setpoint amplitude
    /// ([`LoopSummary::excursion`](crate::sim::record::LoopSummary::excursion)).
    pub excursions: Vec<f64>,
    /// Order changes in all MOD loops.
    pub order_changes: usize,
    /// Order changes in all MOD loops per 10 s of simulated time (up to the
    /// divergence, in a run that diverged).
    pub changes_per_10s: f64,
    /// Order changes in all MOD loops after the first [`START_UP`] seconds,
    /// per 10 s of the run after them (0 for a run no longer than that).
    pub changes_after_start_up_per_10s: f64,
}

/// A condition's runs and counts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConditionResult {
    /// The condition.
    pub condition: Condition,
    /// Scenarios it applied to.
    pub scenarios: usize,
    /// Accepted runs, per seed (one entry without seeds).
    pub accepted: Vec<usize>,
    /// Tracking runs, per seed.
    pub track: Vec<usize>,
    /// Diverged runs, per seed.
    pub diverged: Vec<usize>,
    /// Every run.
    pub runs: Vec<Run>,
}

impl ConditionResult {
    /// Mean accepted count over the seeds.
    pub fn mean_accepted(&self) -> f64 {
        self.accepted.iter().sum::<usize>() as f64 / self.accepted.len().max(1) as f64
    }
    /// Fewest accepted over the seeds.
    pub fn worst_accepted(&self) -> usize {
        self.accepted.iter().copied().min().unwrap_or(0)
    }
    /// Order changes per 10 s, mean over the runs that do not diverge (a
    /// diverged run's rate is over its last instants; the diverged count
    /// reports it).
    pub fn mean_changes_per_10s(&self) -> f64 {
        self.mean_over_kept_runs(|r| r.changes_per_10s)
    }
    /// Order changes after the first [`START_UP`] seconds, per 10 s of the
    /// runs after them, mean over the runs that do not diverge.
    pub fn mean_changes_after_start_up_per_10s(&self) -> f64 {
        self.mean_over_kept_runs(|r| r.changes_after_start_up_per_10s)
    }
    /// The mean of `rate` over the runs that do not diverge (0 without any).
    fn mean_over_kept_runs(&self, rate: impl Fn(&Run) -> f64) -> f64 {
        let (sum, runs) = self
            .runs
            .iter()
            .filter(|r| !r.diverged)
            .fold((0.0, 0usize), |(s, n), r| (s + rate(r), n + 1));
        sum / runs.max(1) as f64
    }
    /// Order changes per 10 s of the run that does not diverge with the most.
    pub fn worst_changes_per_10s(&self) -> f64 {
        self.runs
            .iter()
            .filter(|r| !r.diverged)
            .map(|r| r.changes_per_10s)
            .fold(0.0, f64::max)
    }
}

/// The names that stand for every MOD scenario on one plant in
/// [`mod_scenarios`]: `link` (the flexible link) and `arm` (the hydraulic
/// arm), so that a row can be read per plant.
pub const PLANT_GROUPS: [&str; 2] = ["link", "arm"];

/// The name of [`PLANT_GROUPS`] that `plant` belongs to (none for a
/// logged machine's twin).
fn plant_group(plant: &PlantSpec) -> Option<&'static str> {
    match plant {
        PlantSpec::FlexibleLink { .. } => Some(PLANT_GROUPS[0]),
        PlantSpec::HydraulicArm { .. } => Some(PLANT_GROUPS[1]),
        PlantSpec::ArxTwin { .. } => None,
    }
}

/// The MOD scenarios called `names` (all of them if empty), in the order
/// given; a name of [`PLANT_GROUPS`] stands for every MOD scenario on that
/// plant, in the built-in order.
///
/// ```
/// use gpcmod::sim::robustness::mod_scenarios;
/// let arm = mod_scenarios(&["arm".into()]).unwrap();
/// assert_eq!(arm.len(), 6);
/// assert!(arm.iter().any(|s| s.name == "servo-from-3"));
/// let all = mod_scenarios(&[]).unwrap();
/// let link = mod_scenarios(&["link".into()]).unwrap();
/// assert_eq!(link.len() + arm.len(), all.len());
/// ```
pub fn mod_scenarios(names: &[String]) -> Result<Vec<Scenario>> {
    let all: Vec<Scenario> = builtin()
        .into_iter()
        .filter(|s| !s.config.mod_loops().is_empty())
        .collect();
    if names.is_empty() {
        return Ok(all);
    }
    let mut chosen = Vec::new();
    for n in names {
        if PLANT_GROUPS.contains(&n.as_str()) {
            chosen.extend(
                all.iter()
                    .filter(|s| plant_group(&s.config.plant) == Some(n.as_str()))
                    .cloned(),
            );
            continue;
        }
        let s = crate::sim::scenario::find(n).map_err(|_| {
            crate::Error::invalid(
                "scenarios",
                n,
                format!(
                    "unknown; MOD scenarios: {}; plant groups: {}",
                    all.iter().map(|s| s.name).collect::<Vec<_>>().join(", "),
                    PLANT_GROUPS.join(", ")
                ),
            )
        })?;
        if s.config.mod_loops().is_empty() {
            return Err(crate::Error::invalid("scenarios", n, "has no MOD loop"));
        }
        chosen.push(s);
    }
    // A scenario named twice (or by name and by its plant group) runs once.
    let mut seen = std::collections::HashSet::new();
    chosen.retain(|s| seen.insert(s.name));
    Ok(chosen)
}

/// The loops a study of MOD judges in `scenario`: those whose order MOD
/// decides in the scenario as built in, whatever a `--set` or a condition
/// does. A `mod.*` key set on every loop gives a loop without MOD a MOD
/// configuration (off unless `mod.enabled` turns it on); judged, such a
/// loop would count against a variant of MOD that never acts on it. A
/// scenario that is not built in is judged on the loops it configures
/// with MOD.
pub fn judged_loops(scenario: &Scenario) -> Vec<usize> {
    match crate::sim::scenario::find(scenario.name) {
        Ok(builtin) => builtin.config.mod_loops(),
        Err(_) => scenario.config.mod_configured_loops(),
    }
}

/// Gives every loop of `cfg` the controller `GpcMod.fmu` runs from its
/// start values: [`Tuning::default`](crate::params::Tuning) (its estimator,
/// GPC law and MOD, MOD on), θ₀ = 0, no order switches, selector or
/// setpoint preview. The loop keeps what an FMU user sets: the sample
/// period `h` and the input limits `u_min`, `u_max`, `du_max` (and the
/// plant side: the input scale, the setpoint).
pub fn use_fmu_defaults(cfg: &mut ClosedLoopConfig) {
    let defaults = crate::params::Tuning::default();
    for l in &mut cfg.loops {
        let kept = &l.controller;
        let controller = AdaptiveGpcConfig {
            h: kept.h,
            u_min: kept.u_min,
            u_max: kept.u_max,
            du_max: kept.du_max,
            ..defaults.controller.clone()
        };
        l.controller = controller;
        l.mod_config = Some(defaults.mod_config);
        l.init = EstimatorInit::Zero;
        l.order_switches.clear();
        l.selector = None;
        l.preview = false;
    }
}

/// Runs `scenario` under `condition` (with `seed`, if given).
pub fn run_one(scenario: &Scenario, condition: &Condition, seed: Option<u64>) -> Result<Run> {
    let mut cfg = condition.configure(scenario, seed)?;
    let mod_loops = if condition.fmu_defaults {
        (0..cfg.loops.len()).collect()
    } else {
        judged_loops(scenario)
    };
    let plant = cfg.plant.loop_orders();
    if condition.from_plant_order {
        for &i in &mod_loops {
            if let Some(m) = cfg.loops[i].mod_config {
                if !(m.n_min..=m.n_max).contains(&plant[i]) {
                    return Err(crate::Error::invalid(
                        "from_plant_order",
                        plant[i],
                        format!(
                            "{} loop {}: its plant's order lies outside [mod.n_min, mod.n_max] = [{}, {}]",
                            scenario.name,
                            i + 1,
                            m.n_min,
                            m.n_max
                        ),
                    ));
                }
            }
            let estimator = &mut cfg.loops[i].controller.estimator;
            estimator.order = plant[i];
            estimator.theta0 = None;
        }
    }
    let o = simulate(&cfg)?;
    let pick = |f: &dyn Fn(usize) -> f64| mod_loops.iter().map(|&i| f(i)).collect::<Vec<_>>();
    let rms = pick(&|i| o.summary.loops[i].rms_error_last_2s);
    let bounds = pick(&|i| TRACKING_BAND * cfg.loops[i].setpoint.amplitude().abs());
    let final_orders: Vec<usize> = mod_loops
        .iter()
        .map(|&i| o.summary.loops[i].final_order)
        .collect();
    let plant_orders: Vec<usize> = mod_loops.iter().map(|&i| plant[i]).collect();
    let io = cfg.plant.loop_io_orders(IO_CANCELLATION)?;
    let io_orders: Vec<usize> = mod_loops.iter().map(|&i| io[i]).collect();
    let tracks = !o.summary.diverged && rms.iter().zip(&bounds).all(|(r, b)| r <= b);
    let in_window = final_orders
        .iter()
        .zip(&plant_orders)
        .all(|(n, p)| n >= p && *n <= p + 2);
    let in_noise_window = final_orders
        .iter()
        .zip(plant_orders.iter().zip(&io_orders))
        .all(|(n, (p, lo))| n >= lo && *n <= p + 2);
    let order_changes: usize = mod_loops
        .iter()
        .map(|&i| o.summary.loops[i].order_changes.len())
        .sum();
    let changes_after_start_up = mod_loops
        .iter()
        .flat_map(|&i| &o.summary.loops[i].order_changes)
        .filter(|c| c.t > START_UP)
        .count();
    let simulated = o.summary.steps as f64 * cfg.plant.h();
    Ok(Run {
        scenario: scenario.name,
        seed,
        accepted: match condition.judge {
            Judge::Acceptance => tracks && in_window,
            Judge::Tracks => tracks,
            Judge::NoiseWindow => tracks && in_noise_window,
        },
        tracks,
        diverged: o.summary.diverged,
        stop_reason: o.summary.stop_reason.clone(),
        duration: cfg.duration,
        final_orders,
        plant_orders,
        io_orders,
        rms_last_2s: rms,
        rms_bounds: bounds,
        time_to_track: mod_loops
            .iter()
            .map(|&i| o.summary.loops[i].time_to_track)
            .collect(),
        time_to_informative: mod_loops
            .iter()
            .map(|&i| o.summary.loops[i].time_to_informative)
            .collect(),
        excursions: mod_loops
            .iter()
            .map(|&i| o.summary.loops[i].excursion)
            .collect(),
        order_changes,
        changes_per_10s: order_changes as f64 * 10.0 / simulated.max(cfg.plant.h()),
        changes_after_start_up_per_10s: if simulated > START_UP {
            changes_after_start_up as f64 * 10.0 / (simulated - START_UP)
        } else {
            0.0
        },
    })
}

/// Runs every scenario of `scenarios` that `condition` applies to, on up
/// to `threads` threads; the result does not depend on the thread count.
pub fn run_condition(
    scenarios: &[Scenario],
    condition: &Condition,
    threads: usize,
) -> Result<ConditionResult> {
    let applicable: Vec<&Scenario> = scenarios
        .iter()
        .filter(|s| condition.applies_to(s))
        .collect();
    let seeds: Vec<Option<u64>> = if condition.seeds.is_empty() {
        vec![None]
    } else {
        condition.seeds.iter().map(|s| Some(*s)).collect()
    };
    let jobs: Vec<(&Scenario, Option<u64>)> = seeds
        .iter()
        .flat_map(|seed| applicable.iter().map(move |s| (*s, *seed)))
        .collect();
    let threads = threads.clamp(1, jobs.len().max(1));
    let chunk = jobs.len().div_ceil(threads).max(1);
    let runs: Vec<Run> = std::thread::scope(|scope| {
        let handles: Vec<_> = jobs
            .chunks(chunk)
            .map(|part| {
                scope.spawn(move || {
                    part.iter()
                        .map(|(s, seed)| run_one(s, condition, *seed))
                        .collect::<Result<Vec<_>>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a scenario run panicked"))
            .collect::<Result<Vec<Vec<Run>>>>()
    })?
    .into_iter()
    .flatten()
    .collect();
    let count = |f: fn(&Run) -> bool| -> Vec<usize> {
        seeds
            .iter()
            .map(|seed| runs.iter().filter(|r| r.seed == *seed && f(r)).count())
            .collect()
    };
    Ok(ConditionResult {
        condition: condition.clone(),
        scenarios: applicable.len(),
        accepted: count(|r| r.accepted),
        track: count(|r| r.tracks),
        diverged: count(|r| r.diverged),
        runs,
    })
}
