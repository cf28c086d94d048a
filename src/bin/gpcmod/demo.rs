//! `gpcmod demo`: the plants on their default settings.

use crate::cli_error::Result;
use crate::output::{write_atomic, Scratch};
use crate::plant_cmd::{arx_model, physics_mode_rows, print_arx, print_modes, ArxPlant};
use crate::sim_cmd;
use clap::Args;
use gpcmod::fmi::master::Algorithm;
use gpcmod::plant::flexible_link::{FlexibleLink, FlexibleLinkConfig};
use gpcmod::plant::hydraulic_arm::{HydraulicArm, HydraulicArmConfig};
use gpcmod::plant::hydraulic_linear::Link;
use gpcmod::plant::{open_loop, ParameterSource, Plant};
use gpcmod::sim::simulate;
use gpcmod::units::pa_to_kgf_cm2;
use std::path::PathBuf;

#[derive(Args)]
pub struct DemoArgs {
    /// Where the demo writes its traces.
    #[arg(long, default_value = "out/demo")]
    out: PathBuf,
    /// The FMUs' shared library [default: libgpcmod.so beside this executable].
    #[arg(long)]
    library: Option<PathBuf>,
}

pub fn run(args: &DemoArgs) -> Result<()> {
    // The FMU section needs the library: found (or refused) before
    // anything is written.
    let library = crate::fmu_cmd::library_path(args.library.as_deref())?;
    plants(args)?;
    closed_loop(args)?;
    mod_headline(args)?;
    cold_start(args)?;
    fmus(args, &library)?;
    open_vs_closed()
}

/// The three FMUs, and the headline MOD loop run through them by the Rust
/// master over the C ABI.
fn fmus(args: &DemoArgs, library: &std::path::Path) -> Result<()> {
    outln!("\n== FMI 2.0 Co-Simulation FMUs ==");
    let dir = args.out.join("fmu");
    for p in crate::fmu_cmd::build(&dir, Some(library), crate::fmu_cmd::FmiVersions::Two)? {
        outln!("  wrote {}", p.display());
    }
    // Load the binary the FMU ships, as a master would after unzipping it.
    // Removed when this function returns, whether the comparison passes or not.
    let mut scratch = Scratch::new(std::env::temp_dir().join(format!(
        "gpcmod-demo-{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos())
    )))?;
    let binary = crate::fmu_cmd::extract_binary(&dir.join("GpcMod.fmu"), &mut scratch)?;
    for algorithm in [Algorithm::GaussSeidel, Algorithm::Jacobi] {
        let name = match algorithm {
            Algorithm::GaussSeidel => "fig6.4-B",
            // The 2-mode headline loop does not survive the extra step of delay; the 1-mode one does.
            Algorithm::Jacobi => "fig6.12-A",
        };
        let d = crate::fmu_cmd::compare_native(name, &[], algorithm, Some(&binary))?;
        outln!(
            "  {name} through GpcMod.fmu + FlexibleLink.fmu ({algorithm:?} master, {} samples): max |difference| of w, y, u from the native run = {:.1e} — {}",
            d.samples,
            d.max,
            if d.max <= 1e-9 { "equal" } else { "DIFFERENT" }
        );
        if d.max > 1e-9 {
            return Err(crate::cli_error::CliError(format!(
                "{name}: the FMU trace differs from the native one"
            )));
        }
    }
    outln!("  (the binary was loaded from GpcMod.fmu; fmpy and libcosim masters: tools/fmu_check.py; docs/fmu.md)");
    Ok(())
}

/// The 2-mode link started under-modelled (order 4), without and with MOD.
fn mod_headline(args: &DemoArgs) -> Result<()> {
    outln!("\n== MOD: 2-mode link started at order 4 (plant order 6, u → y order 4: docs/mod.md), without and with MOD ==");
    for name in ["fig6.4-A", "fig6.4-B"] {
        let s = sim_cmd::configure(name, &[], None)?;
        let o = simulate(&s.config)?;
        sim_cmd::write_outputs(&s, &o, &args.out.join(name))?;
        let l = &o.summary.loops[0];
        let changes: Vec<String> = l
            .order_changes
            .iter()
            .map(|c| format!("{}→{} at {:.2} s", c.from, c.to, c.t))
            .collect();
        outln!(
            "  {name} (MOD {}): final order {:2}, diverged {}, RMS error (last 2 s) {:.1e}, max |error| {:.1}, order changes: {}",
            if s.config.loops[0].mod_config.is_some() { "on" } else { "off" },
            l.final_order,
            o.summary.diverged,
            l.rms_error_last_2s,
            l.max_abs_error,
            if changes.is_empty() { "none".to_string() } else { changes.join(", ") }
        );
    }
    outln!("  The same case with the comparison methods (gpcmod compare fig6.4-B):");
    crate::compare_cmd::print_table("fig6.4-B", "mod,pls,aic,bic,fpe,aud")?;
    outln!("  (MOD's status and its open problems: docs/mod.md)");
    Ok(())
}

/// The 2-mode link from θ₀ = 0: probing, the hand-over, MOD, tracking.
fn cold_start(args: &DemoArgs) -> Result<()> {
    outln!("\n== Cold start: 2-mode link, MOD from order 2, estimator started from θ₀ = 0 (no model) ==");
    let sets = ["estimator.init=zero".to_string()];
    let s = sim_cmd::configure("fig6.2-B", &sets, None)?;
    let o = simulate(&s.config)?;
    sim_cmd::write_outputs(&s, &o, &args.out.join("cold-start"))?;
    let l = &o.summary.loops[0];
    let handover = o
        .records
        .iter()
        .position(|r| r[0].control.phase == gpcmod::control::probing::Phase::Control);
    let probe_u = o.records[..handover.unwrap_or(0)]
        .iter()
        .map(|r| r[0].control.u.abs())
        .fold(0.0, f64::max);
    let changes: Vec<String> = l
        .order_changes
        .iter()
        .map(|c| format!("{}→{} at {:.2} s", c.from, c.to, c.t))
        .collect();
    let secs = |t: Option<f64>| t.map_or("never".to_string(), |t| format!("{t:.2} s"));
    outln!(
        "  probing (PRBS, |u| ≤ {probe_u:.2} N·m) until the estimate is informative at {}; GPC from then on",
        secs(l.time_to_informative)
    );
    outln!(
        "  MOD: {}; final order {}, tracks (|w − y| < 5 %) from {}, RMS error (last 2 s) {:.1e}, diverged {}",
        if changes.is_empty() { "no change".to_string() } else { changes.join(", ") },
        l.final_order,
        secs(l.time_to_track),
        l.rms_error_last_2s,
        o.summary.diverged
    );
    outln!("  (every MOD scenario under a cold start, delayed exchange, dead time, noise, a load step: gpcmod robustness; docs/robustness.md)");
    Ok(())
}

/// Open- against closed-loop order study on the simulated 215B-style trials.
fn open_vs_closed() -> Result<()> {
    use gpcmod::study::order_study::{
        closed_loop_contrast, ContrastTwin, OpenLoopStudy, StudyConfig,
    };
    outln!("\n== Open loop vs closed loop: J after 2000 samples, orders 1..8, simulated 215B-style boom trials ==");
    outln!(
        "  {:5} {:>18} {:>12} {:>22} {:>12}",
        "trial",
        "open-loop pick",
        "separation",
        "closed-loop pick",
        "separation"
    );
    let cfg = StudyConfig {
        n_min: 1,
        n_max: 8,
        at: 2000,
        ..StudyConfig::default()
    };
    let mut closed = None;
    for trial in &gpcmod::study::datasets::TRIALS {
        let mut study = OpenLoopStudy::new(cfg, Some(gpcmod::study::datasets::SAMPLES))?;
        for r in gpcmod::study::datasets::open_loop_trial(trial)? {
            study.push(r[2], r[1])?;
        }
        let result = study.finish()?;
        // The closed-loop side depends only on the boom model: run it once.
        if closed.is_none() {
            closed = Some(closed_loop_contrast(
                &ContrastTwin::HydraulicBoom,
                1,
                8,
                2000,
                &result,
            )?);
        }
        let c = closed.as_ref().expect("set above");
        let or_dash = |v: Option<String>| v.unwrap_or_else(|| "—".into());
        outln!(
            "  {:5} {:>18} {:>12} {:>22} {:>12}",
            trial.name,
            result.picks.j_at,
            or_dash(result.separation.map(|s| format!("{s:.3}"))),
            or_dash(c.pick.map(|k| k.to_string())),
            or_dash(c.separation.map(|s| format!("{s:.3}")))
        );
    }
    outln!("  (separation = J(best)/J(next best): near 1, the orders are not told apart; docs/replay.md)");
    Ok(())
}

/// fig3.2 (correct order) and fig3.7 (under-modelled) side by side.
fn closed_loop(args: &DemoArgs) -> Result<()> {
    outln!("\n== Adaptive GPC on the 2-mode flexible link: correct vs under-modelled estimator ==");
    let names = ["fig3.2", "fig3.7"];
    let mut rows: Vec<(String, Vec<String>)> = vec![];
    let labels = [
        "estimator order",
        "diverged",
        "diverged at [s]",
        "RMS error, last 2 s",
        "max |error|",
        "overshoot",
        "final J",
        "largest closed-loop |pole|",
        "plot",
    ];
    for l in labels {
        rows.push((l.to_string(), vec![]));
    }
    for name in names {
        let s = sim_cmd::configure(name, &[], None)?;
        let o = simulate(&s.config)?;
        let dir = args.out.join(name);
        sim_cmd::write_outputs(&s, &o, &dir)?;
        let m = &o.summary;
        let l = &m.loops[0];
        let vals = [
            m.final_order.to_string(),
            m.diverged.to_string(),
            m.diverged_at.map_or("-".into(), |t| format!("{t:.2}")),
            format!("{:.2e}", m.rms_error_last_2s),
            format!("{:.3}", m.max_abs_error),
            format!("{:.1} %", 100.0 * l.overshoot),
            format!("{:.2e}", l.final_j),
            l.poles
                .first()
                .map_or("-".into(), |p| format!("{:.4}", p.modulus)),
            dir.join("plot.svg").display().to_string(),
        ];
        for (row, v) in rows.iter_mut().zip(vals) {
            row.1.push(v);
        }
    }
    outln!("{:28} {:>28} {:>28}", "", names[0], names[1]);
    for (label, vals) in rows {
        outln!("{label:28} {:>28} {:>28}", vals[0], vals[1]);
    }
    Ok(())
}

fn plants(args: &DemoArgs) -> Result<()> {
    outln!("== Cantilever modes of the thesis's arm (Appendix B, computed) ==");
    print_modes(&physics_mode_rows(5)?);

    outln!("\n== Flexible link, sampled at h = 0.01 s (eqs 3.19-3.23) ==");
    let h = 0.01;
    for modes in 0..=2 {
        for source in [ParameterSource::Thesis, ParameterSource::Physics] {
            print_arx(&arx_model(
                ArxPlant::FlexibleLink,
                source,
                modes,
                h,
                0.05,
                Link::Two,
            )?);
        }
        let model = FlexibleLinkConfig {
            modes,
            ..Default::default()
        }
        .model()?;
        let w = model.coupled_frequencies()?;
        if !w.is_empty() {
            let nyquist = std::f64::consts::PI / h;
            let list: Vec<String> = w.iter().map(|w| format!("{w:.0}")).collect();
            outln!("  hub-coupled mode frequencies [rad/s]: {} (Nyquist π/h = {nyquist:.0}: they alias)", list.join(", "));
        }
    }

    outln!("\n== Linearised hydraulic joint, h = 0.005 s (eq. 4.21) ==");
    print_arx(&arx_model(
        ArxPlant::HydraulicLinear,
        ParameterSource::Thesis,
        0,
        0.005,
        0.0,
        Link::Two,
    )?);
    print_arx(&arx_model(
        ArxPlant::HydraulicLinear,
        ParameterSource::Physics,
        0,
        0.005,
        0.0,
        Link::Two,
    )?);

    outln!("\n== Open loop, 2 s ==");
    let mut link = FlexibleLink::new(&FlexibleLinkConfig::default(), h)?;
    run_trace(
        &mut link,
        200,
        |k, u| u[0] = if k < 50 { 0.1 } else { 0.0 },
        &args.out.join("open-loop").join("flexible_link.csv"),
    )?;
    let mut arm = HydraulicArm::new(HydraulicArmConfig::default())?;
    run_trace(
        &mut arm,
        400,
        |k, u| u[0] = if k < 50 { 0.0001 } else { 0.0 },
        &args.out.join("open-loop").join("hydraulic_arm.csv"),
    )?;
    let p = arm.pressures();
    outln!(
        "  hydraulic arm after a 0.25 s, 0.01 cm spool pulse on joint 1: θ1 = {:.4} rad, θ2 = {:.4} rad, P1 in/out = {:.1}/{:.1} kgf/cm²",
        arm.angles()[0],
        arm.angles()[1],
        pa_to_kgf_cm2(p[0]),
        pa_to_kgf_cm2(p[1])
    );
    Ok(())
}

fn run_trace(
    plant: &mut dyn Plant,
    steps: usize,
    input: impl FnMut(usize, &mut [f64]),
    path: &std::path::Path,
) -> Result<()> {
    let mut header = vec!["t".to_string()];
    header.extend(plant.input_names());
    header.extend(plant.output_names());
    let mut rows: Vec<Vec<f64>> = Vec::with_capacity(steps);
    open_loop(plant, steps, input, |r| rows.push(r.to_vec()))?;
    write_atomic(path, |w| {
        let mut csv = csv::Writer::from_writer(w);
        csv.write_record(&header)?;
        for r in &rows {
            csv.write_record(r.iter().map(|v| v.to_string()))?;
        }
        csv.flush()?;
        Ok(())
    })?;
    let last = rows
        .last()
        .map(|r| r[1 + plant.input_names().len()])
        .unwrap_or(0.0);
    outln!(
        "  wrote {} ({} samples; final {} = {last:.5})",
        path.display(),
        steps,
        header[1 + plant.input_names().len()]
    );
    Ok(())
}
