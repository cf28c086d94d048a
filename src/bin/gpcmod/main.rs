//! `gpcmod`: the command-line shell around the library.

// First: the stdout macros (out!, outln!) are textually scoped.
#[macro_use]
mod output;
mod cli_error;
mod compare_cmd;
mod datasets_cmd;
mod demo;
mod fmu_cmd;
mod log_reader;
mod plant_cmd;
mod plot;
mod replay_cmd;
mod robustness_cmd;
mod sim_cmd;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use std::process::ExitCode;

/// Adaptive GPC with on-line model order determination: plants, models, simulations.
#[derive(Parser)]
#[command(name = "gpcmod", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the built-in demonstration on default settings (writes under out/demo/).
    Demo(demo::DemoArgs),
    /// Plant models: modal data, sampled ARX models, open-loop simulation.
    #[command(subcommand)]
    Plant(plant_cmd::PlantCommand),
    /// List the built-in closed-loop scenarios (one per thesis figure).
    Scenarios,
    /// Run a closed-loop scenario; writes DIR/trace.csv, DIR/summary.json, DIR/plot.svg.
    Simulate(sim_cmd::SimulateArgs),
    /// Run a scenario once per order-determination method (MOD, PLS, AIC, BIC, FPE) and compare.
    Compare(compare_cmd::CompareArgs),
    /// Project datasets: simulated 215B-style boom logs.
    #[command(subcommand)]
    Datasets(datasets_cmd::DatasetsCommand),
    /// FMI 2.0 Co-Simulation FMUs: build them, print a scenario's co-simulation set-up, run it through them.
    #[command(subcommand)]
    Fmu(fmu_cmd::FmuCommand),
    /// Every MOD scenario under each robustness condition (cold start, delayed exchange, dead time, amplitudes, noise over five seeds, a load step): accepted / track / diverged.
    Robustness(robustness_cmd::RobustnessArgs),
    /// Every tunable parameter: --set key, FMU name, unit, range, default, description (Markdown; docs/parameters.md).
    Params,
    /// Order and ARX structure studies on logged CSVs (one, many, or a folder): study.json, study.csv, structures.csv, plots, a verdict; summary.* for many.
    Replay(Box<replay_cmd::ReplayArgs>),
}

/// The command line, with a negative number taken as the value it is
/// (`--p0 -1` reaches the option's own range check and its message) in
/// every subcommand.
fn parse_args() -> Cli {
    fn negative_numbers(cmd: clap::Command) -> clap::Command {
        cmd.allow_negative_numbers(true)
            .mut_subcommands(negative_numbers)
    }
    let matches = negative_numbers(Cli::command()).get_matches();
    Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit())
}

fn main() -> ExitCode {
    let cli = parse_args();
    output::remove_partial_output_on_interrupt();
    let result = match cli.command {
        Command::Demo(args) => demo::run(&args),
        Command::Plant(cmd) => plant_cmd::run(cmd),
        Command::Scenarios => sim_cmd::list(),
        Command::Simulate(args) => sim_cmd::run(&args),
        Command::Replay(args) => replay_cmd::run(&args),
        Command::Datasets(cmd) => datasets_cmd::run(cmd),
        Command::Compare(args) => compare_cmd::run(&args),
        Command::Fmu(cmd) => fmu_cmd::run(cmd),
        Command::Robustness(args) => robustness_cmd::run(&args),
        Command::Params => {
            out!("{}", gpcmod::params::markdown());
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
