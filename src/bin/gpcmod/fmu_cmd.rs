//! `gpcmod fmu build|setup|run`: packages the three FMUs, prints the
//! co-simulation set-up of a scenario for other masters, and runs a
//! scenario through the FMUs with the built-in Rust master.

use crate::cli_error::{CliError, Result};
use crate::output::Staged;
use crate::sim_cmd;
use clap::{Args, Subcommand, ValueEnum};
use gpcmod::fmi::description::{documentation, model_description};
use gpcmod::fmi::ffi::import::Library;
use gpcmod::fmi::master::{self, Algorithm};
use gpcmod::fmi::models::KINDS;
use gpcmod::fmi::setup::cosim_setup;
use gpcmod::sim::simulate;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Subcommand)]
pub enum FmuCommand {
    /// Write GpcMod.fmu, FlexibleLink.fmu and HydraulicArm.fmu (FMI 2.0 Co-Simulation, linux64).
    Build(BuildArgs),
    /// Print, as JSON, the FMU instances, parameters and connections that reproduce a scenario.
    Setup(SetupArgs),
    /// Run a scenario through the FMUs with the built-in master and compare with the native simulation.
    Run(RunArgs),
}

#[derive(Args)]
pub struct BuildArgs {
    /// Output directory.
    #[arg(long, default_value = "target/fmu")]
    out: PathBuf,
    /// The shared library to package [default: libgpcmod.so next to this executable].
    #[arg(long)]
    library: Option<PathBuf>,
}

#[derive(Args)]
pub struct SetupArgs {
    /// Scenario name.
    name: String,
    /// Override a parameter (as for `simulate`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum MasterAlgorithm {
    /// Controllers step first and pass u on at once (u acts in the same step).
    GaussSeidel,
    /// Every FMU steps, then values are exchanged (u acts one step later).
    Jacobi,
}

#[derive(Args)]
pub struct RunArgs {
    /// Scenario name.
    name: String,
    /// Override a parameter (as for `simulate`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Exchange order of the master.
    #[arg(long, value_enum, default_value = "gauss-seidel")]
    algorithm: MasterAlgorithm,
    /// The shared library [default: libgpcmod.so next to this executable].
    #[arg(long)]
    library: Option<PathBuf>,
}

pub fn run(cmd: FmuCommand) -> Result<()> {
    match cmd {
        FmuCommand::Build(a) => build(&a.out, a.library.as_deref()).map(|paths| {
            for p in paths {
                println!("{}", p.display());
            }
        }),
        FmuCommand::Setup(a) => {
            let s = sim_cmd::configure(&a.name, &a.sets, None)?;
            let setup = cosim_setup(&s.config).map_err(|e| CliError(format!("{}: {e}", a.name)))?;
            println!("{}", serde_json::to_string_pretty(&setup)?);
            Ok(())
        }
        FmuCommand::Run(a) => {
            let algorithm = match a.algorithm {
                MasterAlgorithm::GaussSeidel => Algorithm::GaussSeidel,
                MasterAlgorithm::Jacobi => Algorithm::Jacobi,
            };
            let d = compare_native(&a.name, &a.sets, algorithm, a.library.as_deref())?;
            println!(
                "{}: {} samples through the FMUs ({algorithm:?} master) — max |difference| of w, y, u from `gpcmod simulate --exchange {}`: {d:.3e}",
                a.name,
                d.samples,
                if algorithm == Algorithm::Jacobi { "delayed" } else { "immediate" },
            );
            if d.max > 1e-9 {
                return Err(CliError(format!(
                    "the FMU trace deviates from the native one by {:.3e} > 1e-9",
                    d.max
                )));
            }
            Ok(())
        }
    }
}

fn library_path(library: Option<&Path>) -> Result<PathBuf> {
    match library {
        Some(p) => Ok(p.to_path_buf()),
        None => master::find_library().ok_or_else(|| {
            CliError("libgpcmod.so not found next to this executable: build it with `cargo build --release` or pass --library".into())
        }),
    }
}

/// Writes the three FMUs into `out`; all or none.
pub fn build(out: &Path, library: Option<&Path>) -> Result<Vec<PathBuf>> {
    let lib = library_path(library)?;
    let binary = std::fs::read(&lib).map_err(|e| CliError::io(&lib, e))?;
    let mut staged = Staged::default();
    let mut paths = Vec::new();
    for kind in &KINDS {
        let spec = (kind.spec)();
        let path = out.join(format!("{}.fmu", spec.identifier));
        staged.write(&path, |w| {
            let mut buf = std::io::Cursor::new(Vec::new());
            let mut zip = zip::ZipWriter::new(&mut buf);
            let opts = zip::write::SimpleFileOptions::default()
                .compression_method(zip::CompressionMethod::Deflated);
            let z = |e: zip::result::ZipError| CliError(format!("{}: {e}", path.display()));
            zip.start_file("modelDescription.xml", opts).map_err(z)?;
            zip.write_all(model_description(spec).as_bytes())?;
            zip.start_file(format!("binaries/linux64/{}.so", spec.identifier), opts)
                .map_err(z)?;
            zip.write_all(&binary)?;
            zip.start_file("documentation/index.html", opts)
                .map_err(z)?;
            zip.write_all(documentation(spec).as_bytes())?;
            zip.finish().map_err(z)?;
            w.write_all(buf.get_ref())?;
            Ok(())
        })?;
        paths.push(path);
    }
    staged.commit()?;
    Ok(paths)
}

/// How far a run through the FMUs is from the native simulation.
pub struct Deviation {
    pub max: f64,
    pub samples: usize,
}

impl std::fmt::LowerExp for Deviation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::LowerExp::fmt(&self.max, f)
    }
}

/// Runs scenario `name` natively (with the master's exchange order) and
/// through the FMUs, and returns the largest difference of w, y and u.
pub fn compare_native(
    name: &str,
    sets: &[String],
    algorithm: Algorithm,
    library: Option<&Path>,
) -> Result<Deviation> {
    let mut s = sim_cmd::configure(name, sets, None)?;
    s.config.exchange = algorithm.exchange();
    let setup = cosim_setup(&s.config).map_err(|e| CliError(format!("{name}: {e}")))?;
    let native = simulate(&s.config)?;
    let lib_path = library_path(library)?;
    let lib = Library::load(&lib_path).map_err(CliError)?;
    let fmu = master::run(&lib, &setup, &s.config, algorithm).map_err(CliError)?;
    let n = native.records.len().min(fmu.len());
    Ok(Deviation {
        max: master::max_deviation(&fmu[..n], &native.records[..n]),
        samples: n,
    })
}

/// Extracts the binary of `fmu` (`binaries/linux64/<id>.so`) into `dir` and
/// returns its path, so that a run loads exactly what the FMU ships.
pub fn extract_binary(fmu: &Path, dir: &Path) -> Result<PathBuf> {
    let file = std::fs::File::open(fmu).map_err(|e| CliError::io(fmu, e))?;
    let z = |e: zip::result::ZipError| CliError(format!("{}: {e}", fmu.display()));
    let mut archive = zip::ZipArchive::new(file).map_err(z)?;
    let id = fmu
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut entry = archive
        .by_name(&format!("binaries/linux64/{id}.so"))
        .map_err(z)?;
    std::fs::create_dir_all(dir).map_err(|e| CliError::io(dir, e))?;
    let out = dir.join(format!("{id}.so"));
    let mut f = std::fs::File::create(&out).map_err(|e| CliError::io(&out, e))?;
    std::io::copy(&mut entry, &mut f).map_err(|e| CliError::io(&out, e))?;
    Ok(out)
}
