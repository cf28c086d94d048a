//! `gpcmod scenarios` and `gpcmod simulate`: the closed-loop built-ins.

use crate::cli_error::{CliError, Result};
use crate::output::Staged;
use crate::plot::{render_panels, Panel, Series};
use clap::Args;
use gpcmod::sim::scenario::{self, Expectation, Scenario};
use gpcmod::sim::{Outcome, Summary};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The `--set` keys of the parameter registry, one line per group.
fn set_keys_help() -> String {
    let mut groups: Vec<(&str, Vec<&str>)> = vec![];
    for key in gpcmod::params::keys() {
        let prefix = key.split('.').next().unwrap_or(key);
        match groups.iter_mut().find(|(g, _)| *g == prefix) {
            Some((_, keys)) => keys.push(key),
            None => groups.push((prefix, vec![key])),
        }
    }
    let mut help = String::from(
        "Parameter keys for --set (estimator.*, gpc.*, mod.*, setpoint.* apply to every loop; estimator2.*, gpc1.* … to one; \
         `gpcmod params` lists each with its unit, range, default and meaning):",
    );
    for (_, keys) in groups {
        help.push_str("\n  ");
        help.push_str(&keys.join(" "));
    }
    help
}

#[derive(Args)]
#[command(after_help = set_keys_help())]
pub struct SimulateArgs {
    /// Scenario name (see `gpcmod scenarios`).
    name: String,
    /// Override a parameter: --set key=value (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Duration [s] (same as --set sim.duration=S).
    #[arg(long, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// When u reaches the plant: `immediate` (u(t) over [t, t+h), as a
    /// Gauss-Seidel co-simulation master) or `delayed` (one step later, as a
    /// master that steps every FMU and then exchanges, e.g. libcosim).
    /// Same as --set sim.exchange=….
    #[arg(long, value_name = "immediate|delayed")]
    exchange: Option<String>,
    /// Output directory: trace.csv, summary.json, plot.svg [default:
    /// out/NAME].
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Applies `--set` overrides and `--duration`.
pub fn configure(name: &str, sets: &[String], duration: Option<f64>) -> Result<Scenario> {
    let mut s = scenario::find(name)?;
    for kv in sets {
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| CliError(format!("invalid --set `{kv}`: expected key=value")))?;
        gpcmod::params::set(&mut s.config, k.trim(), v.trim())?;
    }
    if let Some(d) = duration {
        s.config.duration = d;
    }
    Ok(s)
}

pub fn list() -> Result<()> {
    let all = scenario::builtin();
    let width = all.iter().map(|s| s.name.len()).max().unwrap_or(8);
    for s in &all {
        let outcome = |e: &Expectation| e.outcome();
        let differs = if outcome(&s.thesis) != outcome(&s.ours) {
            format!(
                " [thesis: {}; here: {}]",
                outcome(&s.thesis),
                outcome(&s.ours)
            )
        } else {
            String::new()
        };
        outln!(
            "{:width$}  figs {:16} {}{}",
            s.name,
            s.figures,
            s.description,
            differs
        );
    }
    Ok(())
}

#[derive(Serialize)]
struct SummaryJson<'a> {
    scenario: &'a str,
    figures: &'a str,
    description: &'a str,
    thesis: Expectation,
    expected: Expectation,
    meets_expectation: bool,
    note: &'a str,
    #[serde(flatten)]
    summary: &'a Summary,
    config: &'a gpcmod::sim::ClosedLoopConfig,
}

/// Whether a run shows the outcome `e`.
pub fn meets(e: Expectation, s: &Summary) -> bool {
    e.holds(s.diverged, s.rms_error_last_2s)
}

pub fn run(a: &SimulateArgs) -> Result<()> {
    let mut sets = a.sets.clone();
    if let Some(e) = &a.exchange {
        sets.push(format!("sim.exchange={e}"));
    }
    let s = configure(&a.name, &sets, a.duration)?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(s.name));
    // Streamed: the trace goes to disk and the plot's series are decimated
    // as the run goes, so a run of any length keeps nothing per sample.
    let outcome = write_run(&s, &out, |sink| {
        Ok(gpcmod::sim::simulate_into(&s.config, sink)?)
    })?;
    let m = &outcome.summary;
    outln!(
        "{}: diverged = {}{}, rms error (last 2 s) = {:.3e}, max |error| = {:.3e}, final order = {}, {} steps -> {}",
        s.name,
        m.diverged,
        m.diverged_at.map_or(String::new(), |t| format!(" at {t:.3} s")),
        m.rms_error_last_2s,
        m.max_abs_error,
        m.final_order,
        m.steps,
        out.display()
    );
    Ok(())
}

/// Writes trace.csv, summary.json and plot.svg of a run whose records are
/// kept in `o` into `dir`, all or nothing.
pub fn write_outputs(s: &Scenario, o: &Outcome, dir: &Path) -> Result<()> {
    write_run(s, dir, |sink| {
        for row in &o.records {
            sink(row)?;
        }
        Ok(o.clone())
    })
    .map(|_| ())
}

/// The quantities plotted per loop, in panel order: w, y, u, J, dJ/dt, order, Σ GPC cost.
const PLOTTED: [&str; 7] = ["w", "y", "u", "J", "dJ/dt", "order", "GPC cost Σ"];

fn plotted(r: &gpcmod::sim::LoopRecord) -> [f64; 7] {
    let c = &r.control;
    [
        r.w,
        r.y,
        c.u,
        c.j,
        c.j_dot,
        c.order as f64,
        c.gpc_cost_total,
    ]
}

/// A plotted point (t, value).
type Point = (f64, f64);

/// Pixel columns a series is decimated to.
const PLOT_COLUMNS: usize = 1000;

/// One series reduced to its minimum and maximum in each of
/// [`PLOT_COLUMNS`] time columns, so that a spike survives any run length.
#[derive(Clone)]
struct Decimated {
    t_end: f64,
    /// Per column: (t, min), (t, max).
    bins: Vec<Option<(Point, Point)>>,
}

impl Decimated {
    fn new(t_end: f64) -> Self {
        Decimated {
            t_end: t_end.max(f64::MIN_POSITIVE),
            bins: vec![None; PLOT_COLUMNS],
        }
    }

    fn push(&mut self, t: f64, v: f64) {
        if !v.is_finite() {
            return;
        }
        let k = ((t / self.t_end * PLOT_COLUMNS as f64) as usize).min(PLOT_COLUMNS - 1);
        let bin = self.bins[k].get_or_insert(((t, v), (t, v)));
        if v < bin.0 .1 {
            bin.0 = (t, v);
        }
        if v > bin.1 .1 {
            bin.1 = (t, v);
        }
    }

    /// The kept points in time order.
    fn points(&self) -> Vec<(f64, f64)> {
        let mut p = Vec::with_capacity(2 * PLOT_COLUMNS);
        for (lo, hi) in self.bins.iter().flatten() {
            let (a, b) = if lo.0 <= hi.0 { (lo, hi) } else { (hi, lo) };
            p.push(*a);
            if b != a {
                p.push(*b);
            }
        }
        p
    }
}

/// Runs `produce` with a sink that streams every sample into trace.csv and
/// the plot's decimated series, then writes summary.json and plot.svg; all
/// three files appear together or none does.
fn write_run(
    s: &Scenario,
    dir: &Path,
    produce: impl FnOnce(&mut gpcmod::sim::RecordSink<'_>) -> Result<Outcome>,
) -> Result<Outcome> {
    let loops = s.config.loops.len();
    let suffix = |i: usize| {
        if loops == 1 {
            String::new()
        } else {
            format!("_{}", i + 1)
        }
    };
    let mut series = vec![Decimated::new(s.config.duration); loops * PLOTTED.len()];
    let mut outcome = None;
    let mut staged = Staged::default();
    staged.write(&dir.join("trace.csv"), |w| {
        let mut csv = csv::Writer::from_writer(w);
        let mut header = vec!["t".to_string()];
        for i in 0..loops {
            for c in [
                "w",
                "y",
                "u",
                "du",
                "yhat",
                "error",
                "J",
                "dJ",
                "gpc_cost",
                "gpc_cost_total",
                "order",
                "N2",
                "phase",
                "y_plant",
            ] {
                header.push(format!("{c}{}", suffix(i)));
            }
        }
        csv.write_record(&header)?;
        let mut rec: Vec<String> = Vec::with_capacity(header.len());
        let mut sink = |row: &[gpcmod::sim::LoopRecord]| -> gpcmod::Result<()> {
            rec.clear();
            rec.push(row[0].t.to_string());
            for (i, r) in row.iter().enumerate() {
                let c = &r.control;
                for v in [
                    r.w,
                    r.y,
                    c.u,
                    c.du,
                    c.yhat,
                    c.error,
                    c.j,
                    c.j_dot,
                    c.gpc_cost,
                    c.gpc_cost_total,
                ] {
                    rec.push(v.to_string());
                }
                rec.push(c.order.to_string());
                rec.push(c.n2.to_string());
                rec.push(c.phase.code().to_string());
                rec.push(r.y_plant.to_string());
                for (k, v) in plotted(r).into_iter().enumerate() {
                    series[i * PLOTTED.len() + k].push(r.t, v);
                }
            }
            csv.write_record(&rec)
                .map_err(|e| gpcmod::Error::Sink(e.to_string()))
        };
        outcome = Some(produce(&mut sink)?);
        csv.flush()?;
        Ok(())
    })?;
    let o = outcome.expect("the run produced an outcome");
    let json = SummaryJson {
        scenario: s.name,
        figures: s.figures,
        description: s.description,
        thesis: s.thesis,
        expected: s.ours,
        meets_expectation: meets(s.ours, &o.summary),
        note: s.note,
        summary: &o.summary,
        config: &s.config,
    };
    staged.write(&dir.join("summary.json"), |w| {
        serde_json::to_writer_pretty(&mut *w, &json)?;
        w.write_all(b"\n")?;
        Ok(())
    })?;
    let svg_path = dir.join("plot.svg");
    let svg = plot(s, &series, &svg_path)?;
    staged.write(&svg_path, |w| {
        w.write_all(svg.as_bytes())?;
        Ok(())
    })?;
    staged.commit()?;
    Ok(o)
}

fn plot(s: &Scenario, series: &[Decimated], path: &Path) -> Result<String> {
    let loops = s.config.loops.len();
    let data: Vec<Vec<(f64, f64)>> = series.iter().map(Decimated::points).collect();
    let labels: Vec<String> = (0..loops)
        .flat_map(|i| {
            PLOTTED.iter().map(move |name| {
                if loops == 1 {
                    name.to_string()
                } else {
                    format!("{name} {}", i + 1)
                }
            })
        })
        .collect();
    let pick = |kinds: &[usize]| -> Vec<Series> {
        (0..loops)
            .flat_map(|i| kinds.iter().map(move |k| i * PLOTTED.len() + k))
            .map(|k| Series {
                label: labels[k].clone(),
                points: &data[k],
            })
            .collect()
    };
    let panels = vec![
        Panel {
            x_label: "t [s]",
            title: "setpoint w and output y".into(),
            series: pick(&[0, 1]),
            log_y: false,
            ..Default::default()
        },
        Panel {
            x_label: "t [s]",
            title: "input u".into(),
            series: pick(&[2]),
            log_y: false,
            ..Default::default()
        },
        Panel {
            x_label: "t [s]",
            title: "estimator cost J, its slope dJ/dt and the accumulated GPC cost (log)".into(),
            series: pick(&[3, 4, 6]),
            log_y: true,
            ..Default::default()
        },
        Panel {
            x_label: "t [s]",
            title: "model order".into(),
            series: pick(&[5]),
            log_y: false,
            ..Default::default()
        },
    ];
    render_panels(
        path,
        &format!("{} — {} (thesis figs {})", s.name, s.description, s.figures),
        &panels,
    )
}
