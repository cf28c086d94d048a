//! `gpcmod replay`: RLS order studies on logged machine data (thesis
//! Appendix A, Fig. 5.1). The study itself is `gpcmod::study::order_study`; this
//! shell streams the log, checks it and writes the results.

use crate::cli_error::{CliError, Result};
use crate::log_reader::LogReader;
use crate::output::Staged;
use crate::plot::{render_panels, Panel, Series};
use clap::{Args, ValueEnum};
use gpcmod::study::order_study::{
    closed_loop_contrast, ContrastResult, ContrastTwin, OpenLoopStudy, StudyConfig, StudyMethod,
    StudyResult,
};
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, ValueEnum, PartialEq)]
pub enum Method {
    /// One RLS per order.
    Bank,
    /// One Niu–Fisher augmented-UD recursion for all orders.
    Aud,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
pub enum ClosedLoop {
    /// The hydraulic boom model the generated 215B-style trials come from.
    HydraulicBoom,
    /// An ARX twin identified from the log (order --twin-order), its residuals replayed.
    ArxTwin,
}

#[derive(Args)]
#[command(
    after_help = "Log policy (every violation is an error naming file, line and column; nothing is written):\n  header row required; columns chosen by name; a duplicate or missing column is an error\n  CRLF line ends, a UTF-8 byte-order mark and quoted fields are accepted\n  a row with a different number of fields than the header (ragged) is an error\n  an empty, non-numeric, NaN or infinite value in a selected column is an error\n  time (--t) must increase, uniformly within --time-tolerance × Ts (Ts from the first step, or --ts): a gap or a step back is an error\n  fewer samples than --at or than 4 × the largest order + 1 is an error; an input that never changes is an error\n  a --w column marks the data as closed-loop: the study runs and says so"
)]
pub struct ReplayArgs {
    /// The log (CSV with a header row).
    log: PathBuf,
    /// Input column(s), comma-separated (paired with --y in order).
    #[arg(long, default_value = "u")]
    u: String,
    /// Output column(s), comma-separated.
    #[arg(long, default_value = "y")]
    y: String,
    /// Setpoint column: marks the log as closed-loop data.
    #[arg(long)]
    w: Option<String>,
    /// Time column (used unless --ts is given).
    #[arg(long, default_value = "t")]
    t: String,
    /// Sampling time [s]; without it, taken from the time column.
    #[arg(long)]
    ts: Option<f64>,
    /// Allowed deviation of each time step from Ts, as a fraction of Ts.
    #[arg(long, default_value_t = 0.01)]
    time_tolerance: f64,
    /// Field delimiter (one character, e.g. ';').
    #[arg(long, default_value = ",")]
    delimiter: char,
    /// Candidate orders, FIRST..LAST (inclusive).
    #[arg(long, default_value = "1..12")]
    orders: String,
    /// Extra input delay in samples.
    #[arg(long, default_value_t = 0)]
    delay: usize,
    /// Report J after this many samples [default: min(2000, the log's
    /// samples); the thesis: 2000]. A given value beyond the log is an error.
    #[arg(long)]
    at: Option<usize>,
    /// Forgetting factor λ in (0, 1].
    #[arg(long, default_value_t = 1.0)]
    forgetting: f64,
    /// Initial covariance P₀ = p0·I.
    #[arg(long, default_value_t = 1000.0)]
    p0: f64,
    /// Estimator.
    #[arg(long, value_enum, default_value = "bank")]
    method: Method,
    /// Also run each order in the adaptive GPC loop (MOD off) against this plant and contrast J.
    #[arg(long, value_enum)]
    closed_loop: Option<ClosedLoop>,
    /// Order of the ARX twin [default: largest candidate order + 8].
    #[arg(long)]
    twin_order: Option<usize>,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Also print the study as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
}

/// `--at` when not given (the excavator's 2000, or the log's end if shorter).
const DEFAULT_AT: usize = 2000;

fn parse_orders(s: &str) -> Result<(usize, usize)> {
    let bad = || {
        CliError(format!(
            "invalid --orders `{s}`: expected FIRST..LAST, e.g. 1..12"
        ))
    };
    let (a, b) = s.split_once("..").ok_or_else(bad)?;
    let a: usize = a.trim().parse().map_err(|_| bad())?;
    let b: usize = b
        .trim_start_matches('=')
        .trim()
        .parse()
        .map_err(|_| bad())?;
    if a == 0 || a > b {
        return Err(bad());
    }
    Ok((a, b))
}

#[derive(Serialize)]
struct StudyJson<'a> {
    log: String,
    input: &'a str,
    output: &'a str,
    data: &'static str,
    ts: f64,
    method: &'static str,
    orders: (usize, usize),
    delay: usize,
    /// How `at` (in the result) was chosen.
    at_rule: &'static str,
    forgetting: f64,
    #[serde(flatten)]
    result: &'a StudyResult,
    #[serde(skip_serializing_if = "Option::is_none")]
    closed_loop: Option<&'a ContrastResult>,
}

pub fn run(a: &ReplayArgs) -> Result<()> {
    let (n_min, n_max) = parse_orders(&a.orders)?;
    if !(a.forgetting > 0.0 && a.forgetting <= 1.0) {
        return Err(CliError(format!(
            "invalid --forgetting {}: must be in (0, 1]",
            a.forgetting
        )));
    }
    if let Some(ts) = a.ts {
        if !(ts.is_finite() && ts > 0.0) {
            return Err(CliError(format!(
                "invalid --ts {ts}: must be finite and > 0"
            )));
        }
    }
    if !a.delimiter.is_ascii() {
        return Err(CliError(format!(
            "invalid --delimiter `{}`: must be one ASCII character",
            a.delimiter
        )));
    }
    let us: Vec<String> = a.u.split(',').map(|s| s.trim().to_string()).collect();
    let ys: Vec<String> = a.y.split(',').map(|s| s.trim().to_string()).collect();
    if us.len() != ys.len() {
        return Err(CliError(format!(
            "--u has {} columns and --y {}: they are paired in order",
            us.len(),
            ys.len()
        )));
    }
    let mut columns: Vec<String> = vec![];
    let use_t = a.ts.is_none();
    if use_t {
        columns.push(a.t.clone());
    }
    for (u, y) in us.iter().zip(&ys) {
        columns.push(u.clone());
        columns.push(y.clone());
    }
    if let Some(w) = &a.w {
        columns.push(w.clone());
    }
    let mut reader = LogReader::open(&a.log, a.delimiter as u8, &columns)?;
    let cfg = StudyConfig {
        n_min,
        n_max,
        delay: a.delay,
        at: a.at.unwrap_or(DEFAULT_AT),
        at_or_end: a.at.is_none(),
        forgetting: a.forgetting,
        p0: a.p0,
        method: if a.method == Method::Aud {
            StudyMethod::Aud
        } else {
            StudyMethod::Bank
        },
        twin_order: (a.closed_loop == Some(ClosedLoop::ArxTwin))
            .then(|| a.twin_order.unwrap_or(n_max + 8)),
        ..StudyConfig::default()
    };
    let mut studies: Vec<OpenLoopStudy> = us
        .iter()
        .map(|_| OpenLoopStudy::new(cfg, None))
        .collect::<std::result::Result<_, _>>()?;
    let progress = progress_bar(&a.log, a.quiet);
    let mut row = vec![0.0; columns.len()];
    let (mut t_prev, mut ts) = (None::<f64>, a.ts);
    let off = usize::from(use_t);
    while let Some(line) = reader.next_row(&mut row)? {
        if use_t {
            let t = row[0];
            if let Some(tp) = t_prev {
                let dt = t - tp;
                if dt <= 0.0 {
                    return Err(CliError(format!(
                        "{}:{line}: time `{}` does not increase ({t} after {tp})",
                        reader.path().display(),
                        a.t
                    )));
                }
                match ts {
                    None => ts = Some(dt),
                    Some(h) if (dt - h).abs() > a.time_tolerance * h => {
                        let what = if dt > h { "gap" } else { "irregular step" };
                        return Err(CliError(format!("{}:{line}: {what} in `{}`: Δt = {dt} where Ts = {h} (tolerance {} × Ts)", reader.path().display(), a.t, a.time_tolerance)));
                    }
                    Some(_) => {}
                }
            }
            t_prev = Some(t);
        }
        for (i, s) in studies.iter_mut().enumerate() {
            s.push(row[off + 2 * i + 1], row[off + 2 * i])?;
        }
        if line % 4096 == 0 {
            progress.set_position(reader.bytes_read());
        }
    }
    progress.finish_and_clear();
    let ts = ts.unwrap_or(1.0);
    let data = if a.w.is_some() {
        "closed-loop"
    } else {
        "open-loop"
    };
    let mut staged = Staged::default();
    let mut jsons = vec![];
    for (i, s) in studies.into_iter().enumerate() {
        let twin = match a.closed_loop {
            Some(ClosedLoop::HydraulicBoom) => Some(ContrastTwin::HydraulicBoom),
            Some(ClosedLoop::ArxTwin) => s.arx_twin(ts),
            None => None,
        };
        let result = s
            .finish()
            .map_err(|e| CliError(format!("{}: {e}", a.log.display())))?;
        let contrast = match &twin {
            Some(t) => Some(
                closed_loop_contrast(t, n_min, n_max, result.at, &result).map_err(|e| {
                    CliError(format!("{}: closed-loop contrast: {e}", a.log.display()))
                })?,
            ),
            None => None,
        };
        let dir = if us.len() == 1 {
            a.out.clone()
        } else {
            a.out.join(format!("{}__{}", us[i], ys[i]))
        };
        let json = StudyJson {
            log: a.log.display().to_string(),
            input: &us[i],
            output: &ys[i],
            data,
            ts,
            method: if cfg.method == StudyMethod::Aud {
                "aud"
            } else {
                "bank"
            },
            orders: (n_min, n_max),
            delay: a.delay,
            at_rule: if a.at.is_some() {
                "given (--at)"
            } else {
                "default: min(2000, samples)"
            },
            forgetting: a.forgetting,
            result: &result,
            closed_loop: contrast.as_ref(),
        };
        write_study(&mut staged, &dir, &json, ts)?;
        if !a.quiet {
            // Human lines go to stderr: stdout is the JSON channel.
            print_summary(&json);
        }
        jsons.push(serde_json::to_value(&json)?);
    }
    staged.commit()?;
    if a.json {
        let out = if jsons.len() == 1 {
            jsons.remove(0)
        } else {
            serde_json::Value::Array(jsons)
        };
        println!("{}", serde_json::to_string_pretty(&out)?);
    }
    Ok(())
}

/// A byte-based progress bar on stderr, hidden when stderr is not a
/// terminal or with --quiet.
fn progress_bar(path: &Path, quiet: bool) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let len = std::fs::metadata(path).map_or(0, |m| m.len());
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{bar:40} {percent:>3}% {bytes}/{total_bytes} {eta}",
    ) {
        bar.set_style(style);
    }
    bar
}

fn print_summary(j: &StudyJson) {
    let r = j.result;
    eprintln!(
        "{} ({} → {}, {} data, {} samples, Ts = {} s): J at {} picks order {} (separation {:.3}); PLS {}, AIC {}, BIC {}, FPE {}",
        j.log, j.input, j.output, j.data, r.samples, j.ts, r.at, r.picks.j_at, r.separation, r.picks.pls, r.picks.aic, r.picks.bic, r.picks.fpe
    );
}

fn write_study(staged: &mut Staged, dir: &Path, j: &StudyJson, ts: f64) -> Result<()> {
    let r = j.result;
    staged.write(&dir.join("study.csv"), |w| {
        let mut csv = csv::Writer::from_writer(w);
        csv.write_record([
            "order",
            "J_at",
            "J_final",
            "loss",
            "sigma2",
            "aic",
            "bic",
            "fpe",
            "pls",
            "J_cl_at",
            "J_ol_rel",
            "J_cl_rel",
            "parameters",
        ])?;
        let ol_min = r
            .orders
            .iter()
            .map(|o| o.j_at)
            .fold(f64::INFINITY, f64::min);
        let cl_min = j.closed_loop.map_or(f64::NAN, |c| {
            c.orders
                .iter()
                .map(|o| o.j_at)
                .fold(f64::INFINITY, f64::min)
        });
        for o in &r.orders {
            let cl = j
                .closed_loop
                .and_then(|c| c.orders.iter().find(|x| x.order == o.order))
                .map_or(f64::NAN, |x| x.j_at);
            let c = &o.criteria;
            let params = o
                .parameters
                .iter()
                .map(|p| p.to_string())
                .collect::<Vec<_>>()
                .join(" ");
            csv.write_record([
                o.order.to_string(),
                o.j_at.to_string(),
                o.j_final.to_string(),
                c.loss.to_string(),
                c.sigma2.to_string(),
                c.aic.to_string(),
                c.bic.to_string(),
                c.fpe.to_string(),
                c.pls.to_string(),
                cl.to_string(),
                (o.j_at / ol_min).to_string(),
                (cl / cl_min).to_string(),
                params,
            ])?;
        }
        csv.flush()?;
        Ok(())
    })?;
    staged.write(&dir.join("study.json"), |w| {
        serde_json::to_writer_pretty(&mut *w, j)?;
        w.write_all(b"\n")?;
        Ok(())
    })?;
    let ol_min = r
        .orders
        .iter()
        .map(|o| o.j_at)
        .fold(f64::INFINITY, f64::min);
    let by_order: Vec<(f64, f64)> = r
        .orders
        .iter()
        .map(|o| (o.order as f64, o.j_at / ol_min))
        .collect();
    let closed: Vec<(f64, f64)> = j.closed_loop.map_or(vec![], |c| {
        let m = c
            .orders
            .iter()
            .map(|o| o.j_at)
            .fold(f64::INFINITY, f64::min);
        // A diverged order has J = ∞: drawn at 1e6 × the minimum, off the top.
        c.orders
            .iter()
            .map(|o| {
                (
                    o.order as f64,
                    if o.j_at.is_finite() { o.j_at / m } else { 1e6 },
                )
            })
            .collect()
    });
    let mut series = vec![Series {
        label: "open loop: J / min J".into(),
        points: &by_order,
    }];
    if j.closed_loop.is_some() {
        series.push(Series {
            label: "closed loop (GPC): J / min J".into(),
            points: &closed,
        });
    }
    let svg = render_panels(
        &dir.join("cost_vs_order.svg"),
        &format!(
            "{}: J after {} samples vs model order ({} data; Fig. A.8/A.9 view)",
            j.log, j.result.at, j.data
        ),
        &[Panel {
            title: "J / min J over the orders (log)".into(),
            x_label: "model order",
            series,
            log_y: true,
        }],
    )?;
    staged.write(&dir.join("cost_vs_order.svg"), |w| {
        w.write_all(svg.as_bytes())?;
        Ok(())
    })?;
    let curves: Vec<Vec<(f64, f64)>> = (0..r.orders.len())
        .map(|i| {
            r.history
                .iter()
                .map(|(k, js)| (*k as f64 * ts, js[i]))
                .collect()
        })
        .collect();
    let series = r
        .orders
        .iter()
        .zip(&curves)
        .map(|(o, c)| Series {
            label: format!("order {}", o.order),
            points: c,
        })
        .collect();
    let svg = render_panels(
        &dir.join("cost_vs_time.svg"),
        &format!("{}: J(t) per order (Fig. 5.4–5.15 view)", j.log),
        &[Panel {
            title: "J (log)".into(),
            x_label: "t [s]",
            series,
            log_y: true,
        }],
    )?;
    staged.write(&dir.join("cost_vs_time.svg"), |w| {
        w.write_all(svg.as_bytes())?;
        Ok(())
    })
}
