//! `gpcmod datasets generate`: the simulated 215B-style boom logs.

use crate::cli_error::Result;
use crate::output::Staged;
use clap::{Args, Subcommand};
use gpcmod::study::datasets::{closed_loop_boom, open_loop_trial, TRIALS};
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum DatasetsCommand {
    /// Write S1f–S4f, R1f, R2f (t,u,y) and closed_loop_boom.csv (t,w,u,y) into DIR.
    Generate(GenerateArgs),
}

#[derive(Args)]
pub struct GenerateArgs {
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(cmd: DatasetsCommand) -> Result<()> {
    let DatasetsCommand::Generate(a) = cmd;
    let mut staged = Staged::default();
    for trial in &TRIALS {
        let rows = open_loop_trial(trial)?;
        staged.write(&a.out.join(format!("{}.csv", trial.name)), |w| {
            let mut csv = csv::Writer::from_writer(w);
            csv.write_record(["t", "u", "y"])?;
            for r in &rows {
                csv.write_record(r.iter().map(|v| v.to_string()))?;
            }
            csv.flush()?;
            Ok(())
        })?;
    }
    let rows = closed_loop_boom()?;
    staged.write(&a.out.join("closed_loop_boom.csv"), |w| {
        let mut csv = csv::Writer::from_writer(w);
        csv.write_record(["t", "w", "u", "y"])?;
        for r in &rows {
            csv.write_record(r.iter().map(|v| v.to_string()))?;
        }
        csv.flush()?;
        Ok(())
    })?;
    staged.commit()?;
    outln!(
        "wrote {} simulated 215B-style logs and closed_loop_boom.csv to {}",
        TRIALS.len(),
        a.out.display()
    );
    Ok(())
}
