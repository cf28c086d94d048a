//! `gpcmod robustness`: the robustness matrix of the MOD scenarios.

use crate::cli_error::{CliError, Result};
use crate::output::Staged;
use clap::Args;
use gpcmod::sim::robustness::{
    conditions, mod_scenarios, run_condition, use_fmu_defaults, ConditionResult, START_UP,
};
use std::path::PathBuf;

#[derive(Args)]
pub struct RobustnessArgs {
    /// Scenarios, comma-separated (default: every scenario with MOD on);
    /// `link` or `arm` stands for every MOD scenario on that plant.
    #[arg(long, value_delimiter = ',')]
    scenarios: Vec<String>,
    /// Conditions, comma-separated (default: all; see the table for names).
    #[arg(long, value_delimiter = ',')]
    conditions: Vec<String>,
    /// Override a parameter of every scenario before each condition: --set key=value (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Print the whole result (counts and every run) as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Also write DIR/robustness.json and DIR/robustness.md.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Threads (default: the machine's); the result does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Start every MOD loop at its plant's order (θ₀ from the plant family at
    /// that order): each order change is then a false alarm (column "changes
    /// / 10 s"); mode-appears-at-5s is left out.
    #[arg(long)]
    from_plant_order: bool,
    /// Run every loop on GpcMod.fmu's defaults (θ₀ = 0, the library's
    /// tuning, MOD on), keeping only h and the input limits, and judge every
    /// loop; --set overrides apply on top of the defaults.
    #[arg(long)]
    fmu_defaults: bool,
    /// Seeds per noisy condition: noise.seed = 1..=N (default 5, the table's
    /// figures); the mean and the worst seed are over these.
    #[arg(long, value_name = "N")]
    seeds: Option<usize>,
}

/// "median, worst" of `values` (the largest is the worst), each through
/// `fmt`; "—" without any.
fn median_and_worst(mut values: Vec<f64>, fmt: impl Fn(f64) -> String) -> String {
    values.sort_by(f64::total_cmp);
    match (values.get(values.len() / 2), values.last()) {
        (Some(&median), Some(&worst)) => format!("{}, {}", fmt(median), fmt(worst)),
        _ => "—".to_string(),
    }
}

/// The counts as a Markdown table.
fn table(results: &[ConditionResult]) -> String {
    let mut s = format!(
        "| condition | runs | accepted | track | diverged | time to track (median, worst) [s] | excursion (median, worst) [× amplitude] | changes / 10 s (mean, worst run) | after {START_UP} s (mean) | what |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in results {
        let seeds = r.accepted.len();
        // Per seed: the mean and the worst seed (fewest accepted or
        // tracking, most diverged).
        let counts = |v: &[usize], more_is_worse: bool| {
            if seeds == 1 {
                v[0].to_string()
            } else {
                let mean = v.iter().sum::<usize>() as f64 / seeds as f64;
                let worst = if more_is_worse {
                    v.iter().max()
                } else {
                    v.iter().min()
                };
                format!("{mean:.1} (worst {})", worst.unwrap_or(&0))
            }
        };
        let time = median_and_worst(
            r.runs
                .iter()
                .flat_map(|run| run.time_to_track.iter().map(|t| t.unwrap_or(f64::INFINITY)))
                .collect(),
            |t| {
                if t.is_finite() {
                    format!("{t:.2}")
                } else {
                    "never".into()
                }
            },
        );
        let excursion = median_and_worst(
            r.runs
                .iter()
                .filter(|run| !run.diverged)
                .flat_map(|run| run.excursions.iter().copied())
                .collect(),
            |x| format!("{x:.2}"),
        );
        let mut what = r.condition.description.to_string();
        if let Some(d) = r.condition.min_duration {
            what.push_str(&format!("; runs ≥ {d} s"));
        }
        match r.condition.judge {
            gpcmod::sim::robustness::Judge::Tracks => what.push_str("; judged on tracking only"),
            gpcmod::sim::robustness::Judge::NoiseWindow => what.push_str(&format!(
                "; {seeds} seeds; order window [u → y order, plant order + 2]"
            )),
            gpcmod::sim::robustness::Judge::Acceptance => {}
        }
        if r.condition.from_plant_order {
            what.push_str("; every MOD loop started at its plant's order");
        }
        if r.condition.fmu_defaults {
            what.push_str(
                "; every loop on GpcMod.fmu's defaults (h and the input limits kept), all judged",
            );
        }
        let changes = format!(
            "{:.2}, {:.1}",
            r.mean_changes_per_10s(),
            r.worst_changes_per_10s()
        );
        let after = format!("{:.2}", r.mean_changes_after_start_up_per_10s());
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {time} | {excursion} | {changes} | {after} | {what} |\n",
            r.condition.name,
            r.scenarios * seeds,
            counts(&r.accepted, false),
            counts(&r.track, false),
            counts(&r.diverged, true),
        ));
    }
    s
}

pub fn run(a: &RobustnessArgs) -> Result<()> {
    let mut scenarios = mod_scenarios(&a.scenarios)?;
    for s in &mut scenarios {
        if a.fmu_defaults {
            use_fmu_defaults(&mut s.config);
        }
        for kv in &a.sets {
            let (k, v) = kv
                .split_once('=')
                .ok_or_else(|| CliError(format!("--set {kv}: expected key=value")))?;
            gpcmod::params::set(&mut s.config, k.trim(), v.trim())?;
        }
    }
    let all = conditions();
    for name in &a.conditions {
        if !all.iter().any(|c| c.name == name) {
            let known: Vec<&str> = all.iter().map(|c| c.name).collect();
            return Err(CliError(format!(
                "--conditions: unknown condition `{name}`; known: {}",
                known.join(", ")
            )));
        }
    }
    if let Some(dir) = &a.out {
        crate::output::check_out_dir(dir)?;
    }
    let threads = a
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    // Every condition is prepared and checked before the first one runs.
    let mut prepared = vec![];
    for c in all
        .iter()
        .filter(|c| a.conditions.is_empty() || a.conditions.iter().any(|n| n == c.name))
    {
        let mut c = if a.from_plant_order {
            c.clone().at_plant_order()
        } else {
            c.clone()
        };
        if a.fmu_defaults {
            c = c.on_fmu_defaults();
        }
        if let Some(n) = a.seeds {
            c = c
                .with_seed_count(n)
                .map_err(|e| CliError(format!("--seeds: {e}")))?;
        }
        if !a.conditions.is_empty() && !scenarios.iter().any(|s| c.applies_to(s)) {
            return Err(CliError(format!(
                "--conditions: `{}` applies to none of the chosen scenarios ({})",
                c.name, c.description
            )));
        }
        prepared.push(c);
    }
    let mut results = vec![];
    for c in &prepared {
        if !a.json {
            eprintln!("running {} ({} scenarios)…", c.name, scenarios.len());
        }
        results.push(run_condition(&scenarios, c, threads)?);
    }
    let md = table(&results);
    if let Some(dir) = &a.out {
        let mut staged = Staged::default();
        staged.write(&dir.join("robustness.json"), |w| {
            serde_json::to_writer_pretty(&mut *w, &results)?;
            Ok(())
        })?;
        staged.write(&dir.join("robustness.md"), |w| {
            w.write_all(md.as_bytes())
                .map_err(|e| CliError::io(&dir.join("robustness.md"), e))
        })?;
        staged.commit()?;
    }
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&results)?);
    } else {
        out!("{md}");
    }
    Ok(())
}
