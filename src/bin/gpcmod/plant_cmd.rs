//! `gpcmod plant …`: modal data, ARX models and open-loop traces.

use crate::cli_error::{CliError, Result};
use crate::output::write_atomic;
use clap::{Args, Subcommand, ValueEnum};
use gpcmod::plant::cantilever::{self, Beam, THESIS_TABLE_B1};
use gpcmod::plant::flexible_link::{FlexibleLink, FlexibleLinkConfig};
use gpcmod::plant::hydraulic_arm::{HydraulicArm, HydraulicArmConfig, ServoValve, ValveModel};
use gpcmod::plant::hydraulic_linear::{HydraulicLinearParameters, Link};
use gpcmod::plant::{open_loop, ParameterSource, Plant};
use gpcmod::sim::signal::Signal;
use serde::Serialize;
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum PlantCommand {
    /// Cantilever modal data of thesis Appendix B (Table B.1).
    Modes(ModesArgs),
    /// Exact sampled input/output model A(q⁻¹) y = B(q⁻¹) u, A = 1 + a₁q⁻¹ + …
    Arx(ArxArgs),
    /// Open-loop simulation; writes DIR/trace.csv.
    Simulate(SimulateArgs),
}

#[derive(Clone, Copy, ValueEnum)]
pub enum Source {
    /// Exact physics in SI units (default).
    Physics,
    /// The thesis's printed values (misprints included).
    Thesis,
}

impl From<Source> for ParameterSource {
    fn from(s: Source) -> Self {
        match s {
            Source::Physics => ParameterSource::Physics,
            Source::Thesis => ParameterSource::Thesis,
        }
    }
}

#[derive(Args)]
pub struct ModesArgs {
    /// Number of modes, 1..=5.
    #[arg(long, default_value_t = 5)]
    count: usize,
    /// `physics`: computed; `thesis`: Table B.1 as printed (blank cells null).
    #[arg(long, value_enum, default_value = "physics")]
    source: Source,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum ArxPlant {
    /// The flexible link τ → y_tip (eqs 3.19–3.23).
    FlexibleLink,
    /// The linearised hydraulic joint x_v → θ (eq. 4.21).
    HydraulicLinear,
}

#[derive(Args)]
pub struct ArxArgs {
    /// Which model.
    #[arg(value_enum)]
    plant: ArxPlant,
    /// Vibration modes of the flexible link, 0..=5 [default: 2].
    #[arg(long)]
    modes: Option<usize>,
    /// Sample period [s] [default: 0.01 for the link, 0.005 for the hydraulic joint].
    #[arg(long, allow_negative_numbers = true)]
    h: Option<f64>,
    /// Parameter source.
    #[arg(long, value_enum, default_value = "physics")]
    source: Source,
    /// Flexible link damping c [N·m·s/rad] [default: 0.05].
    #[arg(long, allow_negative_numbers = true)]
    damping: Option<f64>,
    /// Hydraulic joint whose inertia the physics model uses (1 or 2) [default: 2].
    #[arg(long)]
    link: Option<u8>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum SimPlant {
    /// Flexible link; input tau [N·m].
    FlexibleLink,
    /// Two-link hydraulic arm; inputs xv1, xv2 [m].
    HydraulicArm,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum InputKind {
    Step,
    Square,
    Sine,
    Prbs,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
pub enum Joint {
    #[value(name = "1")]
    One,
    #[value(name = "2")]
    Two,
    Both,
}

#[derive(Args)]
pub struct SimulateArgs {
    /// Which plant.
    #[arg(value_enum)]
    plant: SimPlant,
    /// Input signal.
    #[arg(long, value_enum, default_value = "step")]
    input: InputKind,
    /// Signal amplitude [N·m for the link, m of spool for the arm] [default: 0.1 N·m / 0.001 m].
    #[arg(long, allow_negative_numbers = true)]
    amplitude: Option<f64>,
    /// Square-wave period [s].
    #[arg(long, allow_negative_numbers = true, default_value_t = 2.0)]
    period: f64,
    /// Sine frequency [Hz].
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.5)]
    frequency: f64,
    /// Step time [s].
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    start: f64,
    /// PRBS: samples per bit.
    #[arg(long, default_value_t = 10)]
    hold: u32,
    /// PRBS: LFSR seed (non-zero).
    #[arg(long, default_value_t = 1)]
    seed: u16,
    /// Duration [s].
    #[arg(long, allow_negative_numbers = true, default_value_t = 5.0)]
    duration: f64,
    /// Sample period [s] [default: 0.01 for the link, 0.005 for the arm].
    #[arg(long, allow_negative_numbers = true)]
    h: Option<f64>,
    /// Output directory (trace.csv is written there) [default:
    /// out/plant/PLANT].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Flexible link: vibration modes, 0..=5.
    #[arg(long, default_value_t = 2)]
    modes: usize,
    /// Flexible link: parameter source.
    #[arg(long, value_enum, default_value = "physics")]
    source: Source,
    /// Flexible link: damping c.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.05)]
    damping: f64,
    /// Hydraulic arm: which joint's valve gets the signal (the other stays closed).
    #[arg(long, value_enum, default_value = "1")]
    joint: Joint,
    /// Hydraulic arm: supply pressure [Pa] (thesis range 65–250 kgf/cm² = 6.37–24.5 MPa).
    #[arg(long, allow_negative_numbers = true)]
    supply_pressure: Option<f64>,
    /// Hydraulic arm: linearised valve flow (eqs 4.11/4.12).
    #[arg(long)]
    linear_valve: bool,
    /// Hydraulic arm: second-order servovalve (20 Hz, ζ = 0.6).
    #[arg(long)]
    servo_valve: bool,
    /// Hydraulic arm: transport delay in whole samples.
    #[arg(long, default_value_t = 0)]
    delay_steps: usize,
    /// Hydraulic arm: turn gravity off.
    #[arg(long)]
    no_gravity: bool,
    /// Hydraulic arm: RK4 sub-steps per sample.
    #[arg(long, default_value_t = 10)]
    substeps: usize,
}

pub fn run(cmd: PlantCommand) -> Result<()> {
    match cmd {
        PlantCommand::Modes(a) => modes(&a),
        PlantCommand::Arx(a) => arx(&a),
        PlantCommand::Simulate(a) => simulate(&a),
    }
}

#[derive(Serialize)]
pub struct ModeRow {
    bl: f64,
    omega: f64,
    delta: Option<f64>,
    d: Option<f64>,
    i1: f64,
    i2: Option<f64>,
    i3: Option<f64>,
}

fn modes(a: &ModesArgs) -> Result<()> {
    if !(1..=5).contains(&a.count) {
        return Err(CliError(format!(
            "invalid --count {}: must be 1..=5",
            a.count
        )));
    }
    let rows: Vec<ModeRow> = match a.source {
        Source::Physics => physics_mode_rows(a.count)?,
        Source::Thesis => THESIS_TABLE_B1[..a.count]
            .iter()
            .map(|r| ModeRow {
                bl: r.bl,
                omega: r.omega,
                delta: r.delta,
                d: r.d,
                i1: r.i1,
                i2: r.i2,
                i3: r.i3,
            })
            .collect(),
    };
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        print_modes(&rows);
    }
    Ok(())
}

pub fn print_modes(rows: &[ModeRow]) {
    let opt = |v: Option<f64>, p: usize| v.map_or("-".to_string(), |v| format!("{v:.p$}"));
    outln!(
        "{:>4} {:>9} {:>10} {:>10} {:>6} {:>10} {:>8} {:>12}",
        "mode",
        "bL",
        "ω [rad/s]",
        "Δ",
        "D",
        "I1",
        "I2",
        "I3"
    );
    for (k, r) in rows.iter().enumerate() {
        outln!(
            "{:>4} {:>9.5} {:>10.3} {:>10} {:>6} {:>10.5} {:>8} {:>12}",
            k + 1,
            r.bl,
            r.omega,
            opt(r.delta, 6),
            opt(r.d, 2),
            r.i1,
            opt(r.i2, 5),
            opt(r.i3, 1)
        );
    }
}

/// Physics-source cantilever rows, for the demo.
pub fn physics_mode_rows(count: usize) -> Result<Vec<ModeRow>> {
    Ok(cantilever::modes(&Beam::default(), count)?
        .iter()
        .map(|m| ModeRow {
            bl: m.bl,
            omega: m.omega,
            delta: Some(m.delta),
            d: Some(m.d),
            i1: m.i1,
            i2: Some(m.i2),
            i3: Some(m.i3),
        })
        .collect())
}

#[derive(Serialize)]
pub struct ArxJson {
    pub plant: &'static str,
    pub source: String,
    pub h: f64,
    pub order: usize,
    pub a: Vec<f64>,
    pub b: Vec<f64>,
}

fn parse_link(link: Option<u8>) -> Result<Link> {
    match link {
        None | Some(2) => Ok(Link::Two),
        Some(1) => Ok(Link::One),
        Some(other) => Err(CliError(format!("invalid --link {other}: must be 1 or 2"))),
    }
}

pub fn arx_model(
    plant: ArxPlant,
    source: ParameterSource,
    modes: usize,
    h: f64,
    damping: f64,
    link: Link,
) -> Result<ArxJson> {
    let arx = match plant {
        ArxPlant::FlexibleLink => {
            let cfg = FlexibleLinkConfig {
                modes,
                source,
                damping,
                ..Default::default()
            };
            cfg.model()?.arx(h)?
        }
        ArxPlant::HydraulicLinear => {
            let p = match source {
                ParameterSource::Physics => HydraulicLinearParameters::physics(link),
                ParameterSource::Thesis => HydraulicLinearParameters::thesis(),
            };
            p.arx(h)?
        }
    };
    let name = match plant {
        ArxPlant::FlexibleLink => "flexible-link",
        ArxPlant::HydraulicLinear => "hydraulic-linear",
    };
    Ok(ArxJson {
        plant: name,
        source: source.to_string(),
        h: arx.h,
        order: arx.order(),
        a: arx.a,
        b: arx.b,
    })
}

fn arx(a: &ArxArgs) -> Result<()> {
    let source: ParameterSource = a.source.into();
    let (h, modes, damping, link) = match a.plant {
        ArxPlant::FlexibleLink => {
            if a.link.is_some() {
                return Err(CliError("--link applies to hydraulic-linear only".into()));
            }
            (
                a.h.unwrap_or(0.01),
                a.modes.unwrap_or(2),
                a.damping.unwrap_or(0.05),
                Link::Two,
            )
        }
        ArxPlant::HydraulicLinear => {
            if a.modes.is_some() || a.damping.is_some() {
                return Err(CliError(
                    "--modes and --damping apply to flexible-link only".into(),
                ));
            }
            if a.link.is_some() && source == ParameterSource::Thesis {
                return Err(CliError(
                    "--link applies to --source physics only (the thesis prints one model)".into(),
                ));
            }
            (a.h.unwrap_or(0.005), 0, 0.0, parse_link(a.link)?)
        }
    };
    let model = arx_model(a.plant, source, modes, h, damping, link)?;
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&model)?);
    } else {
        print_arx(&model);
    }
    Ok(())
}

pub fn print_arx(m: &ArxJson) {
    outln!(
        "{} ({}), h = {} s, order {}",
        m.plant,
        m.source,
        m.h,
        m.order
    );
    let fmt = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:+.6e}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    outln!("  a = [{}]", fmt(&m.a));
    outln!("  b = [{}]", fmt(&m.b));
}

fn signal(a: &SimulateArgs, default_amplitude: f64) -> Signal {
    let amplitude = a.amplitude.unwrap_or(default_amplitude);
    match a.input {
        InputKind::Step => Signal::Step {
            amplitude,
            start: a.start,
        },
        InputKind::Square => Signal::Square {
            amplitude,
            period: a.period,
        },
        InputKind::Sine => Signal::Sine {
            amplitude,
            frequency: a.frequency,
        },
        InputKind::Prbs => Signal::Prbs {
            amplitude,
            hold: a.hold,
            seed: a.seed,
        },
    }
}

fn simulate(a: &SimulateArgs) -> Result<()> {
    if !(a.duration.is_finite() && a.duration > 0.0) {
        return Err(CliError(format!(
            "invalid --duration {}: must be finite and > 0",
            a.duration
        )));
    }
    let (mut plant, sig, joint): (Box<dyn Plant>, Signal, Joint) = match a.plant {
        SimPlant::FlexibleLink => {
            let cfg = FlexibleLinkConfig {
                modes: a.modes,
                source: a.source.into(),
                damping: a.damping,
                ..Default::default()
            };
            (
                Box::new(FlexibleLink::new(&cfg, a.h.unwrap_or(0.01))?),
                signal(a, 0.1),
                Joint::One,
            )
        }
        SimPlant::HydraulicArm => {
            let mut cfg = HydraulicArmConfig {
                h: a.h.unwrap_or(0.005),
                substeps: a.substeps,
                delay_steps: a.delay_steps,
                ..Default::default()
            };
            if let Some(p) = a.supply_pressure {
                cfg.supply_pressure = p;
            }
            if a.linear_valve {
                cfg.valve = ValveModel::Linear;
            }
            if a.servo_valve {
                cfg.servo_valve = Some(ServoValve::default());
            }
            if a.no_gravity {
                cfg.gravity = 0.0;
            }
            (Box::new(HydraulicArm::new(cfg)?), signal(a, 0.001), a.joint)
        }
    };
    let h = plant.sample_period();
    // The registry's sample-period range, as for `--set plant.h`.
    gpcmod::params::find(gpcmod::params::plant::FLEXIBLE_LINK, "plant.h")
        .expect("plant.h is registered")
        .check("--h", h)?;
    let max = gpcmod::sim::config::MAX_SAMPLES;
    let samples = a.duration / h;
    if !(1.0..=max as f64).contains(&samples) {
        return Err(CliError(format!(
            "invalid --duration {}: {samples:e} samples of h = {h} s; a run holds 1 to {max:e}",
            a.duration
        )));
    }
    let steps = samples.round() as usize;
    let mut samples = sig.sampler(h)?;
    let mut header = vec!["t".to_string()];
    header.extend(plant.input_names());
    header.extend(plant.output_names());
    let out = a.out.clone().unwrap_or_else(|| {
        let name = a.plant.to_possible_value().expect("no plant is skipped");
        PathBuf::from("out").join("plant").join(name.get_name())
    });
    let path = out.join("trace.csv");
    let mut last = Vec::new();
    write_atomic(&path, |w| {
        let mut csv = csv::Writer::from_writer(w);
        csv.write_record(&header)?;
        let mut failure = None;
        let run = open_loop(
            plant.as_mut(),
            steps,
            |_, u| {
                let s = samples.next().unwrap_or(0.0);
                u.iter_mut().for_each(|v| *v = 0.0);
                match joint {
                    Joint::One => u[0] = s,
                    Joint::Two => u[1] = s,
                    Joint::Both => u.iter_mut().for_each(|v| *v = s),
                }
            },
            |row| {
                if failure.is_none() {
                    if let Err(e) = csv.write_record(row.iter().map(|v| v.to_string())) {
                        failure = Some(e);
                    }
                }
                last = row.to_vec();
            },
        );
        run?;
        if let Some(e) = failure {
            return Err(e.into());
        }
        csv.flush()?;
        Ok(())
    })?;
    let summary: Vec<String> = header
        .iter()
        .zip(&last)
        .skip(1)
        .map(|(n, v)| format!("{n}={v:.6e}"))
        .collect();
    outln!(
        "wrote {} ({} samples, h = {h} s); last sample: {}",
        path.display(),
        steps,
        summary.join(" ")
    );
    Ok(())
}
