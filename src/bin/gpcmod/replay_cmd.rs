//! `gpcmod replay`: order and structure studies on logged machine data
//! (thesis Appendix A, Fig. 5.1, and the practitioner's ARX structure
//! selection). The studies are `gpcmod::study::{order_study, structure}`;
//! this shell reads and checks the logs, detrends them, splits off the
//! validation data, runs many logs in parallel and writes the results.

use crate::cli_error::{CliError, Result};
use crate::log_reader::LogReader;
use crate::output::Staged;
use crate::plot::{render_panels, Mark, Panel, Series};
use clap::{Args, ValueEnum};
use gpcmod::error::compact;
use gpcmod::estimate::rls::MAX_ORDER;
use gpcmod::study::decimate::decimate;
use gpcmod::study::detrend::{detrend, Detrend, Removed};
use gpcmod::study::order_study::{
    closed_loop_contrast, ContrastResult, ContrastTwin, OpenLoopStudy, StudyConfig, StudyMethod,
    StudyResult, MAX_DELAY,
};
use gpcmod::study::structure::{self, Grid, GridAxis, StructureConfig, StructureStudy};
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, ValueEnum, PartialEq)]
pub enum Method {
    /// RLS of every order (one square-root recursion whose leading blocks are the orders).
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

#[derive(Clone, Copy, ValueEnum, PartialEq)]
pub enum DetrendArg {
    /// Nothing removed.
    None,
    /// The mean of u and of y.
    Mean,
    /// The least-squares line of u and of y.
    Linear,
}

#[derive(Args)]
#[command(
    after_help = "Log policy (every violation is an error naming file, line and column; nothing is written for that log):\n  header row required; columns chosen by name; a duplicate or missing column is an error\n  CRLF line ends, a UTF-8 byte-order mark and quoted fields are accepted\n  a row with a different number of fields than the header (ragged) is an error\n  an empty, non-numeric, NaN or infinite value in a selected column is an error\n  time (--t) must increase, uniformly within --time-tolerance × Ts (Ts from the first step, or --ts): a gap or a step back is an error\n  with --from/--to, the value, gap and Ts checks apply to the window and to the rows just before it that the RLS study takes as initial conditions (its largest lag); a window with no row is an error\n  fewer samples than --at or than 4 × the largest order + 1 is an error; an input that never changes is an error\n  a log too short for the structure grid (its largest lag and parameter count) is an error\n  a --w column marks the data as closed-loop: the study runs and says so\n\nMany logs (several LOG arguments, or a folder: every *.csv in it, in name order): each log is studied on its own (in parallel; the results do not depend on --threads) into OUT/<log name>/, and OUT/summary.csv, summary.json and summary.md tabulate them. A log that fails is reported with its name and line on stderr and gets no folder (one an earlier run left is kept and the report says so); the others' results are written, and the exit status is non-zero. Each log's folder is written when its study completes: an interrupt keeps the finished ones and writes no summary.\n\nStructures: A(q) y(t) = B(q) u(t − nk) + e(t) with na poles, nb input terms and nk the lag of the first input term (nk = 1: u(t − 1) is the first; nk = 0: direct feedthrough). Every structure is estimated by least squares on the same samples. The parsimonious pick is the smallest na + nb whose one-step validation RMS is within --tolerance % of the best."
)]
pub struct ReplayArgs {
    /// The logs: CSV files with a header row, or folders of them.
    #[arg(required = true, value_name = "LOG")]
    logs: Vec<PathBuf>,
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
    /// Study only the rows from this time on [s, in the time column's
    /// values; with --ts, k·Ts from the first row]. Not applied to --validation.
    #[arg(long, allow_hyphen_values = true, value_name = "SECONDS")]
    from: Option<f64>,
    /// Study only the rows up to this time (inclusive) [s, as --from].
    #[arg(long, allow_hyphen_values = true, value_name = "SECONDS")]
    to: Option<f64>,
    /// Keep every K-th sample after a zero-phase anti-aliasing low-pass
    /// (order-8 Butterworth at 0.8 × the new Nyquist frequency, run
    /// forwards and backwards), for a log sampled much faster than its
    /// dynamics. Ts, --at and every sample count are then the decimated
    /// ones; the log's checks are on its own rows.
    #[arg(long, default_value_t = 1, value_name = "K")]
    decimate: usize,
    /// Field delimiter (one character, e.g. ';').
    #[arg(long, default_value = ",")]
    delimiter: char,
    /// Candidate orders of the RLS study (na = nb), FIRST..LAST (inclusive).
    #[arg(long, default_value = "1..12")]
    orders: String,
    /// Extra input delay of the RLS study in samples (its regressor starts at u(t − 1 − delay)).
    #[arg(long, default_value_t = 0)]
    delay: usize,
    /// Poles na of the structure grid, FIRST..LAST [default: --orders; with
    /// neither --na nor --nb the grid is na = nb over --orders].
    #[arg(long)]
    na: Option<String>,
    /// Input terms nb of the structure grid, FIRST..LAST [default: --orders].
    #[arg(long)]
    nb: Option<String>,
    /// Delays nk of the structure grid (u(t − nk) is the first input term), FIRST..LAST [default: 1 + --delay].
    #[arg(long)]
    delays: Option<String>,
    /// Trend removed from u and y before both studies (the removed offsets
    /// are in study.json). Default none: on an integrating plant (valve
    /// command → boom angle, the thesis's case) u = 0 means no motion, and
    /// removing u's mean invents a drift; use mean for signals around an
    /// operating point (a pressure, a speed), and the structure study then
    /// also fits a constant (docs/replay.md).
    #[arg(long, value_enum, default_value = "none")]
    detrend: DetrendArg,
    /// Validation data: the log's last FRACTION, in (0, 0.9] [default: 0.3 unless --validation].
    #[arg(long, conflicts_with = "validation", value_name = "FRACTION")]
    validate: Option<f64>,
    /// Validation data from another log with the same columns and Ts (detrended as the log).
    #[arg(long, value_name = "OTHER.csv")]
    validation: Option<PathBuf>,
    /// The parsimonious pick's tolerance on the one-step validation RMS [%].
    #[arg(long, default_value_t = 1.0)]
    tolerance: f64,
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
    /// Estimator of the RLS study.
    #[arg(long, value_enum, default_value = "bank")]
    method: Method,
    /// Also run each order in the adaptive GPC loop (MOD off) against this plant and contrast J.
    #[arg(long, value_enum)]
    closed_loop: Option<ClosedLoop>,
    /// Order of the ARX twin [default: largest candidate order + 8, at most 64].
    #[arg(long)]
    twin_order: Option<usize>,
    /// Logs studied at once [default: the machine's cores].
    #[arg(long)]
    threads: Option<usize>,
    /// Output directory [default: out/replay/NAME for one log or folder
    /// NAME, out/replay for several].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also print the study (one log) or the summary (many) as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
    /// A folder's logs include those in its sub-folders, at any depth
    /// (hidden folders and the output folder left out).
    #[arg(long)]
    recursive: bool,
}

/// `--at` when not given (the excavator's 2000, or the log's end if shorter).
const DEFAULT_AT: usize = 2000;
/// `--validate` when neither it nor `--validation` is given.
const DEFAULT_VALIDATION_FRACTION: f64 = 0.3;

/// `FIRST..LAST` with `min` ≤ FIRST ≤ LAST ≤ `max`.
fn parse_range(flag: &str, s: &str, min: usize, max: usize) -> Result<(usize, usize)> {
    let bad = |why: &str| {
        CliError(format!(
            "invalid {flag} `{s}`: {why} (expected FIRST..LAST, e.g. {min}..{})",
            min + 4
        ))
    };
    let (a, b) = s.split_once("..").ok_or_else(|| bad("no `..`"))?;
    let a: usize = a.trim().parse().map_err(|_| bad("not a number"))?;
    let b: usize = b
        .trim_start_matches('=')
        .trim()
        .parse()
        .map_err(|_| bad("not a number"))?;
    if a < min {
        return Err(bad(&format!("must start at {min} or above")));
    }
    if a > b {
        return Err(bad("an empty or inverted range"));
    }
    if b > max {
        return Err(bad(&format!("must end at {max} or below")));
    }
    Ok((a, b))
}

#[derive(Serialize)]
struct DetrendJson {
    method: Detrend,
    /// What was removed from each column: x(k) − (offset + slope·k), k
    /// counted from the first sample studied (the window's, with
    /// `--from`).
    removed: Vec<(String, Removed)>,
}

#[derive(Serialize)]
struct ValidationJson {
    /// "last 30 % of the log" or the other log's path.
    source: String,
    /// Samples of the log used for estimation.
    estimation_samples: usize,
    /// Samples of validation data.
    validation_samples: usize,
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
    /// The rows studied (`--from`/`--to`).
    #[serde(skip_serializing_if = "Option::is_none")]
    window: Option<WindowJson>,
    /// Every `decimate`-th sample kept after the anti-aliasing low-pass
    /// (1: all); `ts` is the decimated one.
    decimate: usize,
    forgetting: f64,
    detrend: DetrendJson,
    validation: ValidationJson,
    #[serde(flatten)]
    result: &'a StudyResult,
    structure: &'a StructureStudy,
    /// One plain-language line.
    verdict: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    closed_loop: Option<&'a ContrastResult>,
}

/// One row of the many-logs summary.
#[derive(Serialize, Clone)]
struct SummaryRow {
    log: String,
    input: String,
    output: String,
    samples: usize,
    ts: f64,
    /// The criteria's picks; `None` (empty in summary.csv) where a
    /// criterion is defined for no order.
    pls: Option<usize>,
    aic: Option<usize>,
    bic: Option<usize>,
    fpe: Option<usize>,
    /// `None` with one candidate order.
    separation: Option<f64>,
    parsimonious: String,
    best_validation: String,
    delay_estimate: usize,
    one_step_fit: Option<f64>,
    simulation_fit: Option<f64>,
    closed_loop_pick: Option<usize>,
    verdict: String,
}

/// Everything checked once, shared by every log.
struct Plan<'a> {
    a: &'a ReplayArgs,
    /// Whether reading a log shows a progress bar: one log at a time only
    /// (bars of logs read in parallel would overwrite each other).
    progress: bool,
    orders: (usize, usize),
    grid: Grid,
    us: Vec<String>,
    ys: Vec<String>,
    columns: Vec<String>,
    /// Rows before `--from` the RLS study needs as initial conditions: its
    /// largest lag (orders, ARX twin, `--delay`).
    history: usize,
}

/// The selected columns of a log and its sampling time.
struct LogData {
    ts: f64,
    /// Per selected column (time excluded), its samples.
    columns: Vec<Vec<f64>>,
    /// Per selected column, the rows before `--from` that the RLS study
    /// takes as initial conditions (oldest first; empty without `--from`).
    history: Vec<Vec<f64>>,
    /// The rows studied; `None` for a log without data rows.
    window: Option<WindowJson>,
}

fn plan(a: &ReplayArgs) -> Result<Plan<'_>> {
    let orders = parse_range("--orders", &a.orders, 1, MAX_ORDER)?;
    let na = match &a.na {
        Some(s) => parse_range("--na", s, 0, MAX_ORDER)?,
        None => orders,
    };
    let nb = match &a.nb {
        Some(s) => parse_range("--nb", s, 1, MAX_ORDER)?,
        None => orders,
    };
    if a.delay > MAX_DELAY {
        return Err(CliError(format!(
            "invalid --delay {}: must be ≤ {MAX_DELAY} samples",
            a.delay
        )));
    }
    let nk = match &a.delays {
        Some(s) => parse_range("--delays", s, 0, MAX_DELAY + 1)?,
        None => (a.delay + 1, a.delay + 1),
    };
    if let Some(k) = a.twin_order {
        if !(1..=MAX_ORDER).contains(&k) {
            return Err(CliError(format!(
                "invalid --twin-order {k}: must be 1..={MAX_ORDER}"
            )));
        }
    }
    if !(a.time_tolerance >= 0.0 && a.time_tolerance < 1.0) {
        return Err(CliError(format!(
            "invalid --time-tolerance {}: must be in [0, 1) (a fraction of Ts)",
            a.time_tolerance
        )));
    }
    if !(a.forgetting > 0.0 && a.forgetting <= 1.0) {
        return Err(CliError(format!(
            "invalid --forgetting {}: must be in (0, 1]",
            a.forgetting
        )));
    }
    if let Some(f) = a.validate {
        if !(f > 0.0 && f <= 0.9) {
            return Err(CliError(format!(
                "invalid --validate {f}: the validation fraction must be in (0, 0.9]"
            )));
        }
    }
    if !(a.tolerance >= 0.0 && a.tolerance.is_finite()) {
        return Err(CliError(format!(
            "invalid --tolerance {}: must be finite and ≥ 0 (%)",
            a.tolerance
        )));
    }
    for (flag, v) in [("--from", a.from), ("--to", a.to)] {
        if let Some(v) = v {
            if !v.is_finite() {
                return Err(CliError(format!("invalid {flag} {v}: must be finite")));
            }
        }
    }
    if let (Some(f), Some(t)) = (a.from, a.to) {
        if f >= t {
            return Err(CliError(format!(
                "invalid --from {} --to {}: the window must end after it starts",
                compact(f.to_string()),
                compact(t.to_string())
            )));
        }
    }
    if a.decimate == 0 {
        return Err(CliError(
            "invalid --decimate 0: must be ≥ 1 (1 keeps every sample)".into(),
        ));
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
    if a.threads == Some(0) {
        return Err(CliError("invalid --threads 0: must be ≥ 1".into()));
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
    for (i, pair) in us.iter().zip(&ys).enumerate() {
        if pair.0 == pair.1 {
            return Err(CliError(format!(
                "--u/--y: pair {} has `{}` as both input and output",
                i + 1,
                pair.0
            )));
        }
        if let Some(j) = us[..i].iter().zip(&ys[..i]).position(|q| q == pair) {
            return Err(CliError(format!(
                "--u/--y: the pair {} → {} is given twice (pairs {} and {})",
                pair.0,
                pair.1,
                j + 1,
                i + 1
            )));
        }
    }
    let mut columns: Vec<String> = vec![];
    for (u, y) in us.iter().zip(&ys) {
        columns.push(u.clone());
        columns.push(y.clone());
    }
    if let Some(w) = &a.w {
        columns.push(w.clone());
    }
    Ok(Plan {
        a,
        progress: !a.quiet,
        orders,
        grid: Grid {
            na,
            nb,
            nk,
            // --orders alone is the na = nb shorthand.
            diagonal: a.na.is_none() && a.nb.is_none(),
        },
        us,
        ys,
        columns,
        history: match a.closed_loop {
            Some(ClosedLoop::ArxTwin) => orders.1.max(twin_order(a, orders.1)),
            _ => orders.1,
        } + a.delay,
    })
}

/// A hint for a failure on columns far from unit scale: their squares
/// (the estimators' sums) leave f64's range above ~1e150 or below ~1e-150.
fn scale_hint(u: &[f64], y: &[f64]) -> String {
    let largest = |c: &[f64]| c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let (lu, ly) = (largest(u), largest(y));
    let off = |m: f64| m > 1e100 || (m > 0.0 && m < 1e-100);
    if off(lu) || off(ly) {
        format!(
            " (the columns' largest magnitudes are |u| = {lu:e} and |y| = {ly:e}, far from unit scale: rescale their units)"
        )
    } else {
        String::new()
    }
}

/// The ARX twin's order: `--twin-order`, or eight above the largest
/// candidate `n_max` within the estimator's limit.
fn twin_order(a: &ReplayArgs, n_max: usize) -> usize {
    a.twin_order.unwrap_or((n_max + 8).min(MAX_ORDER))
}

/// The rows of a log that were studied: the `--from`/`--to` window as
/// given and where it fell in the log.
#[derive(Serialize, Clone, Copy)]
struct WindowJson {
    /// `--from` [s], if given.
    from: Option<f64>,
    /// `--to` [s], if given.
    to: Option<f64>,
    /// Line of the first row studied (the header is line 1).
    first_line: u64,
    /// Line of the last row studied.
    last_line: u64,
    /// Time of the first and the last row studied: the time column's
    /// values, or k·Ts (k from 0 at the log's first row) with `--ts`.
    t_first: f64,
    t_last: f64,
    /// Rows before the window fed to the RLS study as initial conditions
    /// (its largest lag, as far as the log has them; decimated rows with
    /// `--decimate`).
    history_rows: usize,
}

/// The sample time of a log's studied stretch (the window and the rows
/// before it that serve as initial conditions): the first step sets Ts,
/// every later one must stay within the tolerance of it.
struct SampleTime<'a> {
    path: &'a Path,
    column: &'a str,
    tolerance: f64,
    ts: Option<f64>,
}

impl SampleTime<'_> {
    /// Judges the step `dt` that ends at line `line`.
    fn step(&mut self, line: u64, dt: f64) -> Result<()> {
        match self.ts {
            None => self.ts = Some(dt),
            Some(h) if (dt - h).abs() > self.tolerance * h => {
                let what = if dt > h { "gap" } else { "irregular step" };
                return Err(CliError(format!(
                    "{}:{line}: {what} in `{}`: Δt = {dt} where Ts = {h} (tolerance {} × Ts)",
                    self.path.display(),
                    self.column,
                    self.tolerance
                )));
            }
            Some(_) => {}
        }
        Ok(())
    }
}

/// A row read before `--from`, kept in case it becomes one of the
/// estimators' initial conditions: its line, time and values (or the error
/// its values raise).
type EarlyRow = (u64, f64, Result<Vec<f64>>);

/// Reads and checks the selected columns of `path`, keeping the rows
/// whose time lies in the `--from`/`--to` window when `windowed`.
///
/// Every row is checked for its shape and, with a time column, for
/// increasing time. The rows inside the window and the `p.history` rows
/// just before it (the estimators' initial conditions) are checked for
/// their values and for a uniform Ts; rows further before the window are
/// not, so a window can leave out a gap or a bad stretch of the log.
/// Reading stops at the first row past `--to`.
fn read_log(p: &Plan<'_>, path: &Path, windowed: bool) -> Result<LogData> {
    let a = p.a;
    let use_t = a.ts.is_none();
    let mut columns = p.columns.clone();
    if use_t {
        columns.insert(0, a.t.clone());
    }
    let (from, to) = if windowed {
        (a.from, a.to)
    } else {
        (None, None)
    };
    // Times printed with fewer digits than they were computed with must
    // still fall on the window's edges.
    let slack = 1e-9
        * from
            .unwrap_or(0.0)
            .abs()
            .max(to.unwrap_or(0.0).abs())
            .max(1.0);
    // In raw rows: the decimated study needs `p.history` decimated ones.
    let keep_before = if from.is_some() {
        p.history * a.decimate
    } else {
        0
    };
    let mut reader = LogReader::open(path, a.delimiter as u8, &columns)?;
    let progress = progress_bar(path, !p.progress);
    let off = usize::from(use_t);
    let width = p.columns.len();
    let mut clock = SampleTime {
        path,
        column: &a.t,
        tolerance: a.time_tolerance,
        ts: a.ts,
    };
    let mut t_prev = None::<f64>;
    let mut t_log_first = None::<f64>;
    let mut stopped_past_to = false;
    let mut before = std::collections::VecDeque::<EarlyRow>::new();
    let mut history = vec![Vec::new(); width];
    let mut data = vec![Vec::new(); width];
    let mut window: Option<WindowJson> = None;
    let mut row_index = 0usize;
    let values = |reader: &LogReader| -> Result<Vec<f64>> {
        (0..width).map(|k| reader.value(k + off)).collect()
    };
    while let Some(line) = reader.next_record()? {
        let t = if use_t {
            reader.value(0)?
        } else {
            row_index as f64 * a.ts.unwrap_or(1.0)
        };
        row_index += 1;
        t_log_first.get_or_insert(t);
        if let (true, Some(tp)) = (use_t, t_prev) {
            if t - tp <= 0.0 {
                return Err(CliError(format!(
                    "{}:{line}: time `{}` does not increase ({t} after {tp})",
                    path.display(),
                    a.t
                )));
            }
        }
        if to.is_some_and(|e| t > e + slack) {
            stopped_past_to = true;
            break;
        }
        if from.is_some_and(|f| t < f - slack) {
            if keep_before > 0 {
                if before.len() == keep_before {
                    before.pop_front();
                }
                before.push_back((line, t, values(&reader)));
            }
            t_prev = Some(t);
            continue;
        }
        // The step into this row: from the last initial condition for the
        // window's first row, from the previous row after it.
        let t_last = if window.is_none() {
            take_initial_conditions(&mut before, &mut history, &mut clock, use_t, keep_before)?
        } else {
            t_prev
        };
        if let (true, Some(tp)) = (use_t, t_last) {
            clock.step(line, t - tp)?;
        }
        t_prev = Some(t);
        for (c, x) in data.iter_mut().zip(values(&reader)?) {
            c.push(x);
        }
        let w = window.get_or_insert(WindowJson {
            from,
            to,
            first_line: line,
            last_line: line,
            t_first: t,
            t_last: t,
            history_rows: history[0].len(),
        });
        w.last_line = line;
        w.t_last = t;
        if line % 4096 == 0 {
            progress.set_position(reader.bytes_read());
        }
    }
    progress.finish_and_clear();
    let Some(t_first) = t_log_first else {
        return Err(CliError(format!(
            "{}: no data rows after the header",
            path.display()
        )));
    };
    if window.is_none() && (from.is_some() || to.is_some()) {
        let span = LogSpan {
            first: t_first,
            last: t_prev,
            stopped_past_to,
        };
        return Err(no_row_in_window(path, a, (from, to), span));
    }
    Ok(LogData {
        ts: clock.ts.unwrap_or(1.0),
        columns: data,
        history,
        window,
    })
}

/// Moves the rows kept before `--from` into `history`, the estimators'
/// initial conditions, checking them as the window is (their steps and
/// values). Returns the last one's time, if any.
fn take_initial_conditions(
    before: &mut std::collections::VecDeque<EarlyRow>,
    history: &mut [Vec<f64>],
    clock: &mut SampleTime<'_>,
    use_t: bool,
    keep_before: usize,
) -> Result<Option<f64>> {
    let mut t_h = None::<f64>;
    for (line, t, v) in before.drain(..) {
        if let (true, Some(tp)) = (use_t, t_h) {
            clock.step(line, t - tp)?;
        }
        t_h = Some(t);
        let v = v.map_err(|e| {
            CliError(format!(
                "{} (a row before --from that the RLS study takes as one of its {keep_before} initial conditions: start the window after it)",
                e.0
            ))
        })?;
        for (c, x) in history.iter_mut().zip(v) {
            c.push(x);
        }
    }
    Ok(t_h)
}

/// The times a log's rows were read over: the first, the last before
/// reading stopped, and whether it stopped at a row past `--to`.
struct LogSpan {
    first: f64,
    last: Option<f64>,
    stopped_past_to: bool,
}

/// The error of a window (`--from`, `--to`) that holds no row of the log,
/// naming the log's own span and where its time comes from.
fn no_row_in_window(
    path: &Path,
    a: &ReplayArgs,
    (from, to): (Option<f64>, Option<f64>),
    span: LogSpan,
) -> CliError {
    let num = |x: f64| compact(x.to_string());
    let edge = |x: Option<f64>| x.map_or("…".to_string(), num);
    let span = match span {
        LogSpan {
            first,
            stopped_past_to: true,
            ..
        } => format!("the log starts at {}", num(first)),
        LogSpan {
            first,
            last: Some(last),
            ..
        } => format!("the log's time runs from {} to {}", num(first), num(last)),
        LogSpan { first, .. } => format!("the log's time runs from {}", num(first)),
    };
    CliError(format!(
        "{}: no row inside --from {} --to {} ({span}; {})",
        path.display(),
        edge(from),
        edge(to),
        if a.ts.is_none() {
            format!("time from column `{}`", a.t)
        } else {
            "time k·Ts from --ts".to_string()
        }
    ))
}

/// Decimates `data` by `factor` ([`gpcmod::study::decimate`]): each
/// column is filtered together with its rows before the window, so that
/// the window's first row is kept and the rows before it continue the
/// filtered signal; at most `history` of them stay. Ts becomes factor·Ts.
fn decimate_log(data: &mut LogData, factor: usize, history: usize) {
    if factor <= 1 {
        return;
    }
    for (c, h) in data.columns.iter_mut().zip(data.history.iter_mut()) {
        let before = h.len();
        let mut all = std::mem::take(h);
        all.extend_from_slice(c);
        // The phase that keeps the window's first row: `before / factor`
        // kept samples lie before it.
        let mut kept =
            decimate(&all, factor, before % factor).expect("a factor ≥ 2 and a phase below it");
        let mut kept_before: Vec<f64> = kept.drain(..before / factor).collect();
        let extra = kept_before.len().saturating_sub(history);
        kept_before.drain(..extra);
        *h = kept_before;
        *c = kept;
    }
    if let Some(w) = data.window.as_mut() {
        w.history_rows = data.history.first().map_or(0, Vec::len);
    }
    data.ts *= factor as f64;
}

/// The logs the arguments name: files as given, folders as their *.csv
/// files in name order.
fn expand_logs(paths: &[PathBuf], recursive: bool, out: &Path) -> Result<(Vec<PathBuf>, bool)> {
    let mut logs = vec![];
    let mut folder = false;
    // Compared with every sub-folder a walk meets; absent before its run.
    let out = out.canonicalize().ok();
    let out = out.as_deref();
    for p in paths {
        if p.is_dir() {
            folder = true;
            let depth = if recursive { usize::MAX } else { 0 };
            let mut inside = csv_files_below(p, depth, out)?;
            inside.sort();
            if inside.is_empty() {
                let deeper = if recursive {
                    0
                } else {
                    csv_files_below(p, usize::MAX, out)?.len()
                };
                let hint = if deeper > 0 {
                    format!(" ({deeper} in its sub-folders: name them, or add --recursive)")
                } else {
                    String::new()
                };
                return Err(CliError(format!(
                    "{}: a folder without *.csv logs{hint}",
                    p.display()
                )));
            }
            logs.extend(inside);
        } else {
            logs.push(p.clone());
        }
    }
    Ok((logs, folder))
}

/// The *.csv files in `dir` and, `depth` levels down, in its sub-folders;
/// hidden folders and `out` (the run's output folder, canonical, whose
/// tables are no logs) are left out, and links to folders are not followed.
fn csv_files_below(dir: &Path, depth: usize, out: Option<&Path>) -> Result<Vec<PathBuf>> {
    let mut found = vec![];
    for entry in std::fs::read_dir(dir).map_err(|e| CliError::io(dir, e))? {
        let Ok(entry) = entry else { continue };
        let path = entry.path();
        let Ok(kind) = entry.file_type() else {
            continue;
        };
        if kind.is_dir() {
            let hidden = entry.file_name().to_string_lossy().starts_with('.');
            let is_out = || out.is_some_and(|o| path.canonicalize().is_ok_and(|p| p == o));
            if depth > 0 && !hidden && !is_out() {
                found.extend(csv_files_below(&path, depth - 1, out)?);
            }
        } else if path
            .extension()
            .is_some_and(|x| x.eq_ignore_ascii_case("csv"))
        {
            found.push(path);
        }
    }
    Ok(found)
}

/// Each channel's folder name in a log's folder, `U__Y`, made a plain file
/// name: every character but letters, digits, `-` and `_` (a unit's
/// brackets and slashes, a path or a dot in a column name) becomes `_`, so
/// that nothing is written outside the log's folder or hidden in it; a name
/// that two pairs come to share gets `-2`, `-3`, ….
fn pair_dir_names(us: &[String], ys: &[String]) -> Vec<String> {
    let plain = |s: &str| -> String {
        s.chars()
            .map(|c| {
                if c.is_alphanumeric() || matches!(c, '-' | '_') {
                    c
                } else {
                    '_'
                }
            })
            .collect()
    };
    distinct(
        us.iter()
            .zip(ys)
            .map(|(u, y)| format!("{}__{}", plain(u), plain(y))),
        &[],
    )
}

/// `names` made distinct: the second and later of a name, or one in
/// `taken`, get `-2`, `-3`, ….
fn distinct(names: impl Iterator<Item = String>, taken: &[&str]) -> Vec<String> {
    let mut seen: std::collections::HashMap<String, usize> =
        taken.iter().map(|f| (f.to_string(), 1)).collect();
    names
        .map(|name| {
            let n = seen.entry(name.clone()).or_insert(0);
            *n += 1;
            if *n == 1 {
                name
            } else {
                format!("{name}-{n}")
            }
        })
        .collect()
}

/// Each log's folder under OUT: its file name without extension, made
/// unique with `-2`, `-3`, … when two logs share a name or a log's name is
/// one of the summary's files.
fn log_dirs(out: &Path, logs: &[PathBuf]) -> Vec<PathBuf> {
    let stems = logs.iter().map(|l| {
        l.file_stem()
            .map_or("log".into(), |s| s.to_string_lossy().into_owned())
    });
    distinct(stems, &SUMMARY_FILES)
        .into_iter()
        .map(|name| out.join(name))
        .collect()
}

/// The output folder when `--out` is not given: out/replay/NAME for one
/// log (its file name without extension) or folder, out/replay for several.
fn default_out(logs: &[PathBuf]) -> PathBuf {
    let base = PathBuf::from("out").join("replay");
    match logs {
        [one] => one.file_stem().map_or(base.clone(), |name| base.join(name)),
        _ => base,
    }
}

pub fn run(a: &ReplayArgs) -> Result<()> {
    let out_dir = a.out.clone().unwrap_or_else(|| default_out(&a.logs));
    let out_dir = &out_dir;
    let mut p = plan(a)?;
    let (logs, folder) = expand_logs(&a.logs, a.recursive, out_dir)?;
    p.progress &= logs.len() == 1;
    if logs.len() == 1 && !folder {
        let (rows, jsons) = run_one(&p, &logs[0], out_dir, a.json)?;
        if !a.quiet {
            for r in &rows {
                eprintln!("{}", r.verdict);
            }
            eprintln!("study in {}", out_dir.display());
        }
        if a.json {
            let mut jsons = jsons;
            let out = if jsons.len() == 1 {
                jsons.remove(0)
            } else {
                serde_json::Value::Array(jsons)
            };
            outln!("{}", serde_json::to_string_pretty(&out)?);
        }
        return Ok(());
    }
    let dirs = log_dirs(out_dir, &logs);
    let threads = a
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .min(logs.len());
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<std::sync::Mutex<Option<Result<Vec<SummaryRow>>>>> =
        logs.iter().map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                if i >= logs.len() {
                    break;
                }
                let r = run_one(&p, &logs[i], &dirs[i], false).map(|(rows, _)| rows);
                if let Ok(mut slot) = results[i].lock() {
                    *slot = Some(r);
                }
            });
        }
    });
    let mut rows = vec![];
    let mut failed = vec![];
    for ((log, r), dir) in logs.iter().zip(results).zip(&dirs) {
        let mut error = match r.into_inner().ok().flatten() {
            Some(Ok(r)) => {
                rows.extend(r);
                continue;
            }
            Some(Err(e)) => e.0,
            None => "not studied".into(),
        };
        if dir.exists() {
            // Left as it was (a failure writes nothing), but it is not this run's.
            error.push_str(&format!(
                " ({} holds an earlier run's study of this log, not this run's)",
                dir.display()
            ));
        }
        failed.push((log.display().to_string(), error));
    }
    if !a.quiet {
        for r in &rows {
            eprintln!("{}", r.verdict);
        }
    }
    for (_, e) in &failed {
        eprintln!("error: {e}");
    }
    write_summary(out_dir, &rows, &failed)?;
    if !a.quiet {
        eprintln!("studies and their summary in {}", out_dir.display());
    }
    if a.json {
        let doc = summary_document(&rows, &failed);
        outln!("{}", serde_json::to_string_pretty(&doc)?);
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(CliError(format!(
            "{} of {} logs failed (the others' results are in {})",
            failed.len(),
            logs.len(),
            out_dir.display()
        )))
    }
}

/// The many-logs summary as one JSON document: the rows and the failures.
fn summary_document(rows: &[SummaryRow], failed: &[(String, String)]) -> serde_json::Value {
    let failed: Vec<_> = failed
        .iter()
        .map(|(log, error)| serde_json::json!({ "log": log, "error": error }))
        .collect();
    serde_json::json!({ "logs": rows, "failed": failed })
}

/// The many-logs summary's files in OUT.
const SUMMARY_FILES: [&str; 3] = ["summary.csv", "summary.json", "summary.md"];

/// The summary of many logs: summary.csv, summary.json, summary.md.
fn write_summary(out: &Path, rows: &[SummaryRow], failed: &[(String, String)]) -> Result<()> {
    let mut staged = Staged::default();
    let [csv_file, json_file, md_file] = SUMMARY_FILES;
    staged.write(&out.join(csv_file), |w| {
        let mut csv = csv::Writer::from_writer(w);
        csv.write_record([
            "log",
            "input",
            "output",
            "samples",
            "ts",
            "pls",
            "aic",
            "bic",
            "fpe",
            "separation",
            "parsimonious",
            "best_validation",
            "delay_estimate",
            "one_step_fit",
            "simulation_fit",
            "closed_loop_pick",
        ])?;
        let or_empty = |o: Option<usize>| o.map_or(String::new(), |k| k.to_string());
        for r in rows {
            csv.write_record([
                r.log.clone(),
                r.input.clone(),
                r.output.clone(),
                r.samples.to_string(),
                r.ts.to_string(),
                or_empty(r.pls),
                or_empty(r.aic),
                or_empty(r.bic),
                or_empty(r.fpe),
                r.separation.map_or(String::new(), |s| s.to_string()),
                r.parsimonious.clone(),
                r.best_validation.clone(),
                r.delay_estimate.to_string(),
                r.one_step_fit.map_or(String::new(), |f| f.to_string()),
                r.simulation_fit
                    .map_or("diverged".into(), |f| f.to_string()),
                r.closed_loop_pick.map_or(String::new(), |k| k.to_string()),
            ])?;
        }
        csv.flush()?;
        Ok(())
    })?;
    staged.write(&out.join(json_file), |w| {
        let doc = summary_document(rows, failed);
        serde_json::to_writer_pretty(&mut *w, &doc)?;
        w.write_all(b"\n")?;
        Ok(())
    })?;
    staged.write(&out.join(md_file), |w| {
        writeln!(w, "| log | samples | Ts [s] | PLS | AIC | BIC | FPE | parsimonious (na, nb, nk) | delay estimate | one-step fit | simulation fit | separation | closed loop |")?;
        writeln!(w, "|---|---|---|---|---|---|---|---|---|---|---|---|---|")?;
        let or_dash = |o: Option<usize>| o.map_or("—".into(), |k| k.to_string());
        for r in rows {
            writeln!(
                w,
                "| {} ({} → {}) | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                r.log, r.input, r.output, r.samples, r.ts,
                or_dash(r.pls), or_dash(r.aic), or_dash(r.bic), or_dash(r.fpe),
                r.parsimonious, r.delay_estimate,
                r.one_step_fit.map_or("—".into(), |f| format!("{f:.1} %")),
                r.simulation_fit.map_or("diverged".into(), |f| format!("{f:.1} %")),
                r.separation.map_or("—".into(), |s| format!("{s:.3}")),
                r.closed_loop_pick.map_or("—".into(), |k| format!("order {k}")),
            )?;
        }
        writeln!(w)?;
        for r in rows {
            writeln!(w, "- {}", r.verdict)?;
        }
        for (l, e) in failed {
            writeln!(w, "- **{l} failed**: {e}")?;
        }
        Ok(())
    })?;
    staged.commit()
}

/// Refuses a column of `log` whose detrended values left f64's range.
fn detrended_in_range<'a>(
    log: &Path,
    name: &str,
    mut values: impl Iterator<Item = &'a f64>,
) -> Result<()> {
    if values.any(|v| !v.is_finite()) {
        return Err(CliError(format!(
            "{}: column `{name}`: its detrended values exceed f64's range (--detrend)",
            log.display()
        )));
    }
    Ok(())
}

/// Studies one log into `dir`: per channel the RLS order study and the
/// structure study; returns the summary rows and, with `keep_json`, the
/// study JSON documents.
fn run_one(
    p: &Plan<'_>,
    log: &Path,
    dir: &Path,
    keep_json: bool,
) -> Result<(Vec<SummaryRow>, Vec<serde_json::Value>)> {
    let a = p.a;
    let named = |e: gpcmod::Error| CliError(format!("{}: {e}", log.display()));
    let mut data = read_log(p, log, true)?;
    decimate_log(&mut data, a.decimate, p.history);
    let ts = data.ts;
    let method = match a.detrend {
        DetrendArg::None => Detrend::None,
        DetrendArg::Mean => Detrend::Mean,
        DetrendArg::Linear => Detrend::Linear,
    };
    let mut removed = vec![];
    for ((name, c), h) in p
        .columns
        .iter()
        .zip(data.columns.iter_mut())
        .zip(data.history.iter_mut())
    {
        let r = detrend(c, method);
        // The rows before the window continue its trend backwards.
        let n = h.len() as f64;
        for (k, v) in h.iter_mut().enumerate() {
            *v -= r.at(k as f64 - n);
        }
        detrended_in_range(log, name, c.iter().chain(h.iter()))?;
        removed.push((name.clone(), r));
    }
    let other = match &a.validation {
        Some(v) => {
            let mut d = read_log(p, v, false)?;
            decimate_log(&mut d, a.decimate, 0);
            // Its sampling time needs two rows.
            let rows = d.columns[0].len();
            if rows < 2 {
                return Err(CliError(format!(
                    "{}: the validation log has {rows} data row: its sampling time needs at least 2",
                    v.display()
                )));
            }
            if (d.ts - ts).abs() > a.time_tolerance * ts {
                return Err(CliError(format!(
                    "{}: validation log has Ts = {} but {} has Ts = {ts}",
                    v.display(),
                    d.ts,
                    log.display()
                )));
            }
            for (name, c) in p.columns.iter().zip(d.columns.iter_mut()) {
                detrend(c, method);
                detrended_in_range(v, name, c.iter())?;
            }
            Some(d)
        }
        None => None,
    };
    let samples = data.columns[0].len();
    if let Some(at) = a.at.filter(|&at| at > samples) {
        return Err(CliError(format!(
            "{}: --at {at} lies beyond the {samples} samples studied",
            log.display()
        )));
    }
    let fraction = a.validate.unwrap_or(DEFAULT_VALIDATION_FRACTION);
    let split = if other.is_some() {
        samples
    } else {
        samples - (fraction * samples as f64).round() as usize
    };
    let (n_min, n_max) = p.orders;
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
        twin_order: (a.closed_loop == Some(ClosedLoop::ArxTwin)).then(|| twin_order(a, n_max)),
        ..StudyConfig::default()
    };
    let data_kind = if a.w.is_some() {
        "closed-loop"
    } else {
        "open-loop"
    };
    let scfg = StructureConfig {
        grid: p.grid,
        tolerance: a.tolerance,
        // Detrended data need their trend's terms (StructureConfig::offset_terms).
        offset_terms: match method {
            Detrend::None => 0,
            Detrend::Mean => 1,
            Detrend::Linear => 2,
        },
        closed_loop: a.w.is_some(),
        ..StructureConfig::default()
    };
    let pair_dirs = pair_dir_names(&p.us, &p.ys);
    let mut staged = Staged::default();
    let (mut rows, mut jsons) = (vec![], vec![]);
    for (i, (uname, yname)) in p.us.iter().zip(&p.ys).enumerate() {
        let (u, y) = (&data.columns[2 * i], &data.columns[2 * i + 1]);
        // A numerical failure on data far from unit scale says so.
        let scaled = |e: gpcmod::Error| {
            CliError(format!(
                "{} ({uname} → {yname}): {e}{}",
                log.display(),
                scale_hint(u, y)
            ))
        };
        let mut s = OpenLoopStudy::new(cfg, Some(samples)).map_err(named)?;
        for (yk, uk) in data.history[2 * i + 1].iter().zip(&data.history[2 * i]) {
            s.push_history(*yk, *uk).map_err(scaled)?;
        }
        for (yk, uk) in y.iter().zip(u) {
            s.push(*yk, *uk).map_err(scaled)?;
        }
        let twin = match a.closed_loop {
            Some(ClosedLoop::HydraulicBoom) => Some(ContrastTwin::HydraulicBoom),
            Some(ClosedLoop::ArxTwin) => s.arx_twin(ts),
            None => None,
        };
        // The study's u and y are this pair's columns, its delay --delay.
        let result = s.finish().map_err(|e| match e {
            gpcmod::Error::InvalidParameter { name, reason, .. } if name == "u" || name == "y" => {
                let column = if name == "u" { uname } else { yname };
                CliError(format!(
                    "{}: column `{column}` (--{name}): {reason}",
                    log.display()
                ))
            }
            gpcmod::Error::InvalidParameter {
                name,
                value,
                reason,
            } if name == "delay" => CliError(format!(
                "{} ({uname} → {yname}): --delay {value}: {reason}",
                log.display()
            )),
            e => named(e),
        })?;
        let (estimation, validation, source) = match &other {
            Some(o) => (
                structure::Data { u, y, origin: 0 },
                structure::Data {
                    u: &o.columns[2 * i],
                    y: &o.columns[2 * i + 1],
                    origin: 0,
                },
                a.validation
                    .as_ref()
                    .map_or(String::new(), |v| v.display().to_string()),
            ),
            None => (
                structure::Data {
                    u: &u[..split],
                    y: &y[..split],
                    origin: 0,
                },
                structure::Data {
                    u: &u[split..],
                    y: &y[split..],
                    origin: split,
                },
                format!("last {:.0} % of the log", 100.0 * fraction),
            ),
        };
        let st = structure::study(estimation, Some(validation), &scfg).map_err(|e| {
            // A fault of the validation data is the --validation log's.
            let whose = match (&e, &a.validation) {
                (gpcmod::Error::InvalidParameter { name, .. }, Some(v))
                    if name == "validation data" =>
                {
                    v
                }
                _ => log,
            };
            CliError(format!(
                "{} ({uname} → {yname}): structure study: {e}{}",
                whose.display(),
                scale_hint(u, y)
            ))
        })?;
        let contrast = match &twin {
            Some(t) => Some(
                closed_loop_contrast(t, n_min, n_max, result.at, &result).map_err(|e| {
                    CliError(format!("{}: closed-loop contrast: {e}", log.display()))
                })?,
            ),
            None => None,
        };
        let out_dir = if p.us.len() == 1 {
            dir.to_path_buf()
        } else {
            dir.join(&pair_dirs[i])
        };
        let verdict = verdict(
            &log.display().to_string(),
            uname,
            yname,
            &result,
            &st,
            contrast.as_ref(),
            a.tolerance,
        );
        let json = StudyJson {
            log: log.display().to_string(),
            input: uname,
            output: yname,
            data: data_kind,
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
            window: data.window,
            decimate: a.decimate,
            forgetting: a.forgetting,
            detrend: DetrendJson {
                method,
                removed: removed
                    .iter()
                    .filter(|(n, _)| n == uname || n == yname)
                    .cloned()
                    .collect(),
            },
            validation: ValidationJson {
                source,
                estimation_samples: estimation.y.len(),
                validation_samples: validation.y.len(),
            },
            result: &result,
            structure: &st,
            verdict: verdict.clone(),
            closed_loop: contrast.as_ref(),
        };
        write_study(&mut staged, &out_dir, &json, ts)?;
        write_structures(&mut staged, &out_dir, &json)?;
        let pick = &st.structures[st.picks.parsimonious.unwrap_or(st.picks.bic)];
        let best = &st.structures[st.picks.validation_one_step.unwrap_or(st.picks.bic)];
        rows.push(SummaryRow {
            log: log.display().to_string(),
            input: uname.clone(),
            output: yname.clone(),
            samples: result.samples,
            ts,
            pls: result.picks.pls,
            aic: result.picks.aic,
            bic: result.picks.bic,
            fpe: result.picks.fpe,
            separation: result.separation,
            parsimonious: pick.label(),
            best_validation: best.label(),
            delay_estimate: st.delay_estimate,
            one_step_fit: pick.validation.map(|v| v.one_step_fit),
            simulation_fit: pick.validation.and_then(|v| v.fit),
            closed_loop_pick: contrast.as_ref().and_then(|c| c.pick),
            verdict,
        });
        if keep_json {
            jsons.push(serde_json::to_value(&json)?);
        }
    }
    staged.commit()?;
    Ok((rows, jsons))
}

/// The plain-language line for one channel.
fn verdict(
    log: &str,
    input: &str,
    output: &str,
    r: &StudyResult,
    st: &StructureStudy,
    contrast: Option<&ContrastResult>,
    tolerance: f64,
) -> String {
    let pick = &st.structures[st.picks.parsimonious.unwrap_or(st.picks.bic)];
    let best = &st.structures[st.picks.validation_one_step.unwrap_or(st.picks.bic)];
    let v = pick.validation;
    let fits = v.map_or(String::new(), |v| {
        format!(
            "one-step validation fit {:.1} %, simulation fit {}",
            v.one_step_fit,
            v.fit.map_or("diverged".into(), |f| format!("{f:.1} %"))
        )
    });
    let against = if std::ptr::eq(pick, best) {
        "the best one-step validation RMS".to_string()
    } else {
        format!(
            "within {tolerance} % of the best one-step RMS, {}",
            best.label()
        )
    };
    let white = format!(
        "residuals: {} of {} autocorrelation lags and {} of {} input cross-correlation lags beyond the 99 % bound",
        st.residuals.autocorrelation_beyond,
        st.residuals.autocorrelation.len(),
        st.residuals.cross_correlation_beyond,
        st.residuals.cross_correlation.len()
    );
    // An order pick at the largest order offered may be the grid's, not
    // the data's.
    let largest = r.orders.last().map(|o| o.order);
    let edge = |k: usize| {
        if r.orders.len() > 1 && Some(k) == largest {
            ", the largest order tried"
        } else {
            ""
        }
    };
    let bic = |verb: &str| {
        r.picks.bic.map_or("BIC undefined".into(), |k| {
            format!("BIC{verb} {k}{}", edge(k))
        })
    };
    let flat = match r.separation {
        None => format!(
            "one candidate order ({}): the open-loop RLS cost has nothing to compare",
            r.picks.j_at
        ),
        Some(sep) if sep > 0.9 => format!(
            "the open-loop RLS cost does not tell the orders apart ({}, separation {sep:.3})",
            bic(" picks")
        ),
        Some(sep) => format!(
            "the open-loop RLS cost picks order {}{} ({}, separation {sep:.3})",
            r.picks.j_at,
            edge(r.picks.j_at),
            bic("")
        ),
    };
    let on_edge = if st.pick_on_edge.is_empty() {
        String::new()
    } else {
        let what: Vec<String> = st
            .pick_on_edge
            .iter()
            .map(|axis| match axis {
                GridAxis::Na => format!("na = {}", pick.na),
                GridAxis::Nb => format!("nb = {}", pick.nb),
                GridAxis::Nk => format!("nk = {}", pick.nk),
            })
            .collect();
        let mut flags: Vec<&str> = st
            .pick_on_edge
            .iter()
            .map(|axis| match axis {
                GridAxis::Nk => "--delays",
                _ if st.grid.diagonal => "--orders",
                GridAxis::Na => "--na",
                GridAxis::Nb => "--nb",
            })
            .collect();
        // na and nb of a diagonal grid are both --orders.
        flags.dedup();
        let verb = if what.len() == 1 { "is" } else { "are" };
        format!(
            "; the pick is on the grid's edge ({} {verb} the largest tried): a wider {} may fit better",
            what.join(" and "),
            flags.join("/")
        )
    };
    let closed = contrast.map_or(String::new(), |c| match (c.pick, c.separation) {
        (None, _) => "; in closed loop every order diverged".into(),
        (Some(k), Some(sep)) => format!(
            "; in closed loop J picks order {k}{} (separation {sep:.3})",
            edge(k)
        ),
        (Some(k), None) => format!("; in closed loop order {k} does not diverge"),
    });
    let left_out = match st.ill_conditioned.len() {
        0 => String::new(),
        n => format!(
            "; {n} of {} structures left out as numerically singular (collinear lagged regressors)",
            n + st.structures.len()
        ),
    };
    let feedthrough = if st.feedthrough_left_out {
        " (nk = 0 left out: on closed-loop data a direct term fits the controller's u(t) from y(t))"
    } else {
        ""
    };
    format!(
        "{log} ({input} → {output}): na = {}, nb = {}, delay nk = {}{feedthrough} ({fits}; {against}){on_edge}; delay estimate {}; {white}; {flat}{closed}{left_out}",
        pick.na, pick.nb, pick.nk, st.delay_estimate
    )
}

fn write_structures(staged: &mut Staged, dir: &Path, j: &StudyJson) -> Result<()> {
    staged.write(&dir.join("structures.csv"), |w| {
        let mut csv = csv::Writer::from_writer(w);
        csv.write_record([
            "na",
            "nb",
            "nk",
            "loss",
            "aic",
            "bic",
            "fpe",
            "rcond",
            "one_step_rms",
            "one_step_fit",
            "simulation_rms",
            "simulation_fit",
            "parameters",
        ])?;
        for s in &j.structure.structures {
            let v = s.validation;
            let opt = |x: Option<f64>| x.map_or("diverged".into(), |x| x.to_string());
            csv.write_record([
                s.na.to_string(),
                s.nb.to_string(),
                s.nk.to_string(),
                s.loss.to_string(),
                s.aic.to_string(),
                s.bic.to_string(),
                s.fpe.to_string(),
                s.rcond.to_string(),
                v.map_or(String::new(), |v| v.one_step_rms.to_string()),
                v.map_or(String::new(), |v| v.one_step_fit.to_string()),
                v.map_or(String::new(), |v| opt(v.simulation_rms)),
                v.map_or(String::new(), |v| opt(v.fit)),
                s.parameters
                    .iter()
                    .map(|p| p.to_string())
                    .collect::<Vec<_>>()
                    .join(" "),
            ])?;
        }
        csv.flush()?;
        Ok(())
    })?;
    let r = &j.structure.residuals;
    let auto: Vec<(f64, f64)> = r
        .autocorrelation
        .iter()
        .enumerate()
        .map(|(k, v)| ((k + 1) as f64, *v))
        .collect();
    let lags = r.autocorrelation.len() as f64;
    let cross: Vec<(f64, f64)> = r
        .cross_correlation
        .iter()
        .enumerate()
        .map(|(k, v)| (k as f64 - lags, *v))
        .collect();
    let band = |x0: f64, x1: f64, b: f64| (vec![(x0, b), (x1, b)], vec![(x0, -b), (x1, -b)]);
    let (a_hi, a_lo) = band(1.0, lags, r.bound);
    let (c_hi, c_lo) = band(-lags, lags, r.bound);
    let picked = &j.structure.structures[r.structure];
    write_plot(
        staged,
        &dir.join("residuals.svg"),
        &format!(
            "{}: residuals of {} on {} data",
            file_name(&j.log),
            picked.label(),
            r.data
        ),
        &[
            Panel {
                title: "autocorrelation of e (99 % bound)".into(),
                x_label: "lag τ [samples]",
                series: vec![
                    Series {
                        label: "r_ee(τ) / r_ee(0)".into(),
                        points: &auto,
                    },
                    Series {
                        label: "+99 % bound".into(),
                        points: &a_hi,
                    },
                    Series {
                        label: "−99 % bound".into(),
                        points: &a_lo,
                    },
                ],
                log_y: false,
                ..Default::default()
            },
            Panel {
                title: "cross-correlation of u and e (99 % bound; τ < 0: feedback)".into(),
                x_label: "lag τ [samples]",
                series: vec![
                    Series {
                        label: "r_ue(τ), normalised".into(),
                        points: &cross,
                    },
                    Series {
                        label: "+99 % bound".into(),
                        points: &c_hi,
                    },
                    Series {
                        label: "−99 % bound".into(),
                        points: &c_lo,
                    },
                ],
                log_y: false,
                ..Default::default()
            },
        ],
    )
}

/// Renders `panels` under `title` and stages the SVG at `path`.
fn write_plot(staged: &mut Staged, path: &Path, title: &str, panels: &[Panel]) -> Result<()> {
    let svg = render_panels(path, title, panels)?;
    staged.write(path, |w| {
        w.write_all(svg.as_bytes())?;
        Ok(())
    })
}

/// The file name of a path (a plot title: the whole path is too long).
fn file_name(path: &str) -> String {
    Path::new(path)
        .file_name()
        .map_or(path.to_string(), |n| n.to_string_lossy().into_owned())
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

fn write_study(staged: &mut Staged, dir: &Path, j: &StudyJson, ts: f64) -> Result<()> {
    let r = j.result;
    staged.write(&dir.join("study.csv"), |w| {
        let mut csv = csv::Writer::from_writer(w);
        // A criterion undefined at an order (PLS under AUD, FPE with no
        // more samples than parameters) is an empty field.
        let num = |v: f64| {
            if v.is_finite() {
                v.to_string()
            } else {
                String::new()
            }
        };
        let mut header = vec![
            "order", "J_at", "J_final", "loss", "sigma2", "aic", "bic", "fpe", "pls",
        ];
        if j.closed_loop.is_some() {
            header.extend(["J_cl_at", "J_ol_rel", "J_cl_rel"]);
        }
        header.push("parameters");
        csv.write_record(&header)?;
        let ol_min = r
            .orders
            .iter()
            .map(|o| o.j_at)
            .fold(f64::INFINITY, f64::min);
        for o in &r.orders {
            let c = &o.criteria;
            let params = o
                .parameters
                .iter()
                .map(|p| p.to_string())
                .collect::<Vec<_>>()
                .join(" ");
            let mut row = vec![
                o.order.to_string(),
                num(o.j_at),
                num(o.j_final),
                num(c.loss),
                num(c.sigma2),
                num(c.aic),
                num(c.bic),
                num(c.fpe),
                num(c.pls),
            ];
            if let Some(cl) = j.closed_loop {
                let cl_min = cl
                    .orders
                    .iter()
                    .map(|o| o.j_at)
                    .fold(f64::INFINITY, f64::min);
                let at = cl
                    .orders
                    .iter()
                    .find(|x| x.order == o.order)
                    .map_or(f64::NAN, |x| x.j_at);
                row.extend([num(at), num(o.j_at / ol_min), num(at / cl_min)]);
            }
            row.push(params);
            csv.write_record(&row)?;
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
    let at = |k: usize| {
        by_order
            .iter()
            .find(|p| p.0 == k as f64)
            .map_or(f64::NAN, |p| p.1)
    };
    let mut picks: Vec<(usize, Vec<&str>)> = vec![];
    for (name, k) in [
        ("J", Some(r.picks.j_at)),
        ("PLS", r.picks.pls),
        ("AIC", r.picks.aic),
        ("BIC", r.picks.bic),
        ("FPE", r.picks.fpe),
    ] {
        let Some(k) = k else { continue };
        match picks.iter_mut().find(|p| p.0 == k) {
            Some(p) => p.1.push(name),
            None => picks.push((k, vec![name])),
        }
    }
    let marks = picks
        .iter()
        .map(|(k, names)| Mark {
            x: *k as f64,
            y: at(*k),
            label: names.join(", "),
        })
        .collect();
    let orders: Vec<f64> = r.orders.iter().map(|o| o.order as f64).collect();
    // The validation fits per structure size: the best of each size.
    let st = j.structure;
    let diagonal = st.grid.diagonal;
    let x_of = |s: &gpcmod::study::structure::StructureResult| {
        if diagonal {
            s.na as f64
        } else {
            s.size() as f64
        }
    };
    let best_per_x = |f: &dyn Fn(&gpcmod::study::structure::StructureResult) -> Option<f64>| {
        let mut by: std::collections::BTreeMap<i64, f64> = Default::default();
        for s in &st.structures {
            if let Some(v) = f(s) {
                let e = by.entry(x_of(s) as i64).or_insert(f64::NEG_INFINITY);
                *e = e.max(v);
            }
        }
        by.into_iter()
            .map(|(x, v)| (x as f64, v))
            .collect::<Vec<_>>()
    };
    let one_step = best_per_x(&|s| s.validation.map(|v| v.one_step_fit));
    let simulation = best_per_x(&|s| s.validation.and_then(|v| v.fit));
    // Every order (or size) of the grid, so that the left-out ones show as gaps.
    let g = st.grid;
    let fit_ticks: Vec<f64> = if diagonal {
        orders.clone()
    } else {
        (g.na.0 + g.nb.0..=g.na.1 + g.nb.1)
            .map(|s| s as f64)
            .collect()
    };
    let mut fit_marks = vec![];
    if let Some(i) = st.picks.parsimonious {
        let s = &st.structures[i];
        fit_marks.push(Mark {
            x: x_of(s),
            y: s.validation.map_or(f64::NAN, |v| v.one_step_fit),
            label: format!("parsimonious {}", s.label()),
        });
    }
    if let Some(i) = st.picks.validation_fit {
        let s = &st.structures[i];
        fit_marks.push(Mark {
            x: x_of(s),
            y: s.validation.and_then(|v| v.fit).unwrap_or(f64::NAN),
            label: format!("best simulation {}", s.label()),
        });
    }
    write_plot(
        staged,
        &dir.join("cost_vs_order.svg"),
        &format!(
            "{}: J after {} samples against the model order ({} data; the Fig. A.8/A.9 view), and the validation fits",
            file_name(&j.log),
            j.result.at,
            j.data
        ),
        &[
            Panel {
                title: "J / min J per order (log scale), with each criterion's pick".into(),
                x_label: "model order (na = nb)",
                series,
                log_y: true,
                x_ticks: orders,
                markers: true,
                marks,
            },
            Panel {
                title: format!(
                    "validation fit [%] ({}), the best per {}",
                    j.validation.source,
                    if diagonal { "order" } else { "na + nb" }
                ),
                x_label: if diagonal { "model order (na = nb)" } else { "na + nb" },
                series: vec![
                    Series {
                        label: "one-step prediction".into(),
                        points: &one_step,
                    },
                    Series {
                        label: "simulation".into(),
                        points: &simulation,
                    },
                ],
                log_y: false,
                x_ticks: fit_ticks,
                markers: true,
                marks: fit_marks,
            },
        ],
    )?;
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
    write_plot(
        staged,
        &dir.join("cost_vs_time.svg"),
        &format!("{}: J(t) per order (Fig. 5.4–5.15 view)", file_name(&j.log)),
        &[Panel {
            title: "J (log)".into(),
            x_label: "t [s]",
            series,
            log_y: true,
            ..Default::default()
        }],
    )
}
