//! `gpcmod compare`: one scenario, once per order-determination method, side by side.

use crate::cli_error::{CliError, Result};
use crate::sim_cmd;
use clap::Args;
use gpcmod::estimate::order_criteria::Criterion;
use gpcmod::order::machine::ModConfig;
use gpcmod::sim::{simulate, OrderSelector};
use serde::Serialize;

#[derive(Args)]
pub struct CompareArgs {
    /// Scenario name (see `gpcmod scenarios`).
    name: String,
    /// Methods, comma-separated: mod; pls, aic, bic, fpe (RLS bank); aud
    /// (= aud-bic), aud-aic, aud-fpe (augmented UD).
    #[arg(long, default_value = "mod,pls,aic,bic,fpe,aud")]
    methods: String,
    /// Override a parameter: --set key=value (repeatable), applied before each method.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Row {
    method: String,
    final_order: usize,
    settle_time: Option<f64>,
    overshoot: f64,
    rms_error_last_2s: f64,
    diverged: bool,
    order_changes: usize,
    selector_us_per_step: Option<f64>,
}

/// The comparison table of `name` with the given methods, printed.
pub fn print_table(name: &str, methods: &str) -> Result<()> {
    run(&CompareArgs {
        name: name.into(),
        methods: methods.into(),
        sets: vec![],
        json: false,
    })
}

pub fn run(a: &CompareArgs) -> Result<()> {
    let base = sim_cmd::configure(&a.name, &a.sets, None)?;
    let mut rows = vec![];
    for method in a.methods.split(',').map(str::trim) {
        let mut s = base.clone();
        for l in &mut s.config.loops {
            // Candidate range: the scenario's MOD bounds, else the preset for this sample period.
            let m = l
                .mod_config
                .unwrap_or_else(|| ModConfig::preset_for_period(l.controller.h));
            use gpcmod::sim::SelectorEngine::{Aud, Bank};
            let criterion = match method {
                "mod" => None,
                "pls" => Some((Criterion::Pls, Bank)),
                "aic" => Some((Criterion::Aic, Bank)),
                "bic" => Some((Criterion::Bic, Bank)),
                "fpe" => Some((Criterion::Fpe, Bank)),
                "aud" | "aud-bic" => Some((Criterion::Bic, Aud)),
                "aud-aic" => Some((Criterion::Aic, Aud)),
                "aud-fpe" => Some((Criterion::Fpe, Aud)),
                other => return Err(CliError(format!("unknown method `{other}`: expected mod, pls, aic, bic, fpe, aud, aud-aic, aud-bic, aud-fpe"))),
            };
            match criterion {
                None => {
                    l.mod_config = Some(ModConfig { enabled: true, ..m });
                    l.selector = None;
                }
                Some((criterion, engine)) => {
                    l.mod_config = None;
                    l.selector = Some(OrderSelector {
                        criterion,
                        engine,
                        n_min: m.n_min,
                        n_max: m.n_max,
                        every: 1,
                    });
                }
            }
            let n0 = l.controller.estimator.order;
            if n0 < m.n_min || n0 > m.n_max {
                return Err(CliError(format!(
                    "{}: initial order {n0} outside the candidate range {}..{}",
                    s.name, m.n_min, m.n_max
                )));
            }
        }
        let o = simulate(&s.config)?;
        let l = &o.summary.loops[0];
        let h = s.config.plant.h();
        let peak = s.config.loops[0].setpoint.peak().max(1e-12);
        let last_out = o
            .records
            .iter()
            .rposition(|r| (r[0].w - r[0].y_plant).abs() > 0.05 * peak);
        rows.push(Row {
            method: method.to_string(),
            final_order: l.final_order,
            settle_time: if o.summary.diverged {
                None
            } else {
                Some(last_out.map_or(0.0, |k| (k + 1) as f64 * h))
            },
            overshoot: l.overshoot,
            rms_error_last_2s: o.summary.rms_error_last_2s,
            diverged: o.summary.diverged,
            order_changes: l.order_changes.len(),
            selector_us_per_step: (method != "mod").then_some(l.selector_us_per_step),
        });
    }
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    outln!(
        "{} — {} (loop 1; settle = last time |w − y| > 5 % of the setpoint peak, y the plant's true output)",
        base.name,
        base.description
    );
    outln!(
        "{:6} {:>6} {:>10} {:>10} {:>12} {:>9} {:>8} {:>14}",
        "method",
        "order",
        "settle [s]",
        "overshoot",
        "RMS last 2s",
        "diverged",
        "changes",
        "selector µs/step"
    );
    for r in &rows {
        outln!(
            "{:6} {:>6} {:>10} {:>9.0}% {:>12.2e} {:>9} {:>8} {:>14}",
            r.method,
            r.final_order,
            r.settle_time.map_or("-".into(), |t| format!("{t:.2}")),
            100.0 * r.overshoot,
            r.rms_error_last_2s,
            r.diverged,
            r.order_changes,
            r.selector_us_per_step
                .map_or("(MOD)".into(), |v| format!("{v:.2}"))
        );
    }
    Ok(())
}
