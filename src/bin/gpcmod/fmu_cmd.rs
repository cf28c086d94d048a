//! `gpcmod fmu build|setup|run`: packages the three FMUs, prints the
//! co-simulation set-up of a scenario for other masters, and runs a
//! scenario through the FMUs with the built-in Rust master.

use crate::cli_error::{CliError, Result};
use crate::output::Staged;
use crate::sim_cmd;
use clap::{Args, Subcommand, ValueEnum};
use gpcmod::fmi::description::{documentation, model_description};
use gpcmod::fmi::description3;
use gpcmod::fmi::ffi::import::Library;
use gpcmod::fmi::instance::Api;
use gpcmod::fmi::master::{self, Algorithm};
use gpcmod::fmi::models::KINDS;
use gpcmod::fmi::setup::cosim_setup;
use gpcmod::fmi::ssp::system_structure;
use gpcmod::sim::simulate;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Subcommand)]
pub enum FmuCommand {
    /// Write GpcMod.fmu, FlexibleLink.fmu and HydraulicArm.fmu: FMI 2.0 into OUT/, FMI 3.0 into OUT/fmi3/ (Co-Simulation, x86-64 Linux).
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
    /// The shared library to package [default: libgpcmod.so next to this
    /// executable; `bash tools/build-fmus.sh` packages the glibc 2.17 build].
    #[arg(long)]
    library: Option<PathBuf>,
    /// Which FMI versions to write: both by default (the same binary serves
    /// both; FMI 2 is what libcosim and most masters load, FMI 3 what new
    /// tools import first).
    #[arg(long, value_enum, default_value = "all")]
    fmi: FmiVersions,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FmiVersions {
    /// FMI 2.0 only, into OUT/.
    #[value(name = "2")]
    Two,
    /// FMI 3.0 only, into OUT/fmi3/.
    #[value(name = "3")]
    Three,
    /// Both.
    All,
}

#[derive(Args)]
pub struct SetupArgs {
    /// Scenario name.
    name: String,
    /// Override a parameter (as for `simulate`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Write an SSP 1.0 package (SystemStructure.ssd + the FMI 2 FMUs under
    /// resources/) instead of printing the JSON; libcosim opens it with
    /// `CosimExecution.from_ssp_file`. The setpoint w starts at its t = 0
    /// value (a master may drive it).
    #[arg(long, value_name = "OUT.ssp")]
    ssp: Option<PathBuf>,
    /// The shared library the SSP's FMUs carry [default: libgpcmod.so next
    /// to this executable].
    #[arg(long, requires = "ssp")]
    library: Option<PathBuf>,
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
        FmuCommand::Build(a) => build(&a.out, a.library.as_deref(), a.fmi).map(|paths| {
            for p in paths {
                outln!("{}", p.display());
            }
        }),
        FmuCommand::Setup(a) => {
            let s = sim_cmd::configure(&a.name, &a.sets, None)?;
            let setup = cosim_setup(&s.config).map_err(|e| CliError(format!("{}: {e}", a.name)))?;
            let Some(out) = a.ssp else {
                outln!("{}", serde_json::to_string_pretty(&setup)?);
                return Ok(());
            };
            let w0: Vec<f64> = s.config.loops.iter().map(|l| l.setpoint.at(0.0)).collect();
            let ssd = system_structure(&setup, &a.name, &w0)
                .map_err(|e| CliError(format!("{}: {e}", a.name)))?;
            let lib = library_path(a.library.as_deref())?;
            let binary = std::fs::read(&lib).map_err(|e| CliError::io(&lib, e))?;
            let mut staged = Staged::default();
            staged.write(&out, |w| {
                let mut files = vec![("SystemStructure.ssd".to_string(), ssd.into_bytes())];
                let mut models: Vec<&str> = setup.instances.iter().map(|i| i.model).collect();
                models.dedup();
                for kind in KINDS
                    .iter()
                    .filter(|k| models.contains(&(k.spec)().identifier))
                {
                    let spec = (kind.spec)();
                    files.push((
                        format!("resources/{}.fmu", spec.identifier),
                        fmu_bytes(spec, Api::Fmi2, &binary, &out)?,
                    ));
                }
                w.write_all(&zip_of(&files, &out)?)?;
                Ok(())
            })?;
            staged.commit()?;
            outln!("{}", out.display());
            Ok(())
        }
        FmuCommand::Run(a) => {
            let algorithm = match a.algorithm {
                MasterAlgorithm::GaussSeidel => Algorithm::GaussSeidel,
                MasterAlgorithm::Jacobi => Algorithm::Jacobi,
            };
            let d = compare_native(&a.name, &a.sets, algorithm, a.library.as_deref())?;
            outln!(
                "{}: {} samples through the FMUs ({algorithm:?} master) — max |difference| of w, y, u from `gpcmod simulate --exchange {}`: {d:.3e}{}",
                a.name,
                d.samples,
                if algorithm == Algorithm::Jacobi { "delayed" } else { "immediate" },
                d.native_stop.as_ref().map_or(String::new(), |r| format!(
                    " (the native run stops there: {r})"
                )),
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

/// The FMUs' shared library: `--library`, or the one beside this
/// executable; loaded once to check that it is one (every FMI function
/// resolves), so that nothing else is packaged as an FMU's binary.
pub fn library_path(library: Option<&Path>) -> Result<PathBuf> {
    loaded_library(library).map(|(path, _)| path)
}

/// [`library_path`] and the library it loaded, for a command that runs it.
fn loaded_library(library: Option<&Path>) -> Result<(PathBuf, Library)> {
    let path = match library {
        // A bare file name is a file here, not a name for the system's
        // library search (which dlopen would make of it).
        Some(p) if p.parent() == Some(Path::new("")) => Path::new(".").join(p),
        Some(p) => p.to_path_buf(),
        None => master::find_library().ok_or_else(|| {
            CliError("libgpcmod.so not found next to this executable: build it with `cargo build --release` or pass --library".into())
        })?,
    };
    let lib = Library::load(&path).map_err(|e| CliError(format!("not the FMUs' library ({e})")))?;
    Ok((path, lib))
}

/// Writes the three FMUs of each FMI version `versions` asks for (FMI 2
/// into `out`, FMI 3 into `out/fmi3`); all or none.
pub fn build(out: &Path, library: Option<&Path>, versions: FmiVersions) -> Result<Vec<PathBuf>> {
    let lib = library_path(library)?;
    let binary = std::fs::read(&lib).map_err(|e| CliError::io(&lib, e))?;
    let mut staged = Staged::default();
    let mut paths = Vec::new();
    let fmi2 = (versions != FmiVersions::Three).then(|| (out.to_path_buf(), Api::Fmi2));
    let fmi3 = (versions != FmiVersions::Two).then(|| (out.join("fmi3"), Api::Fmi3));
    for (dir, api) in fmi2.into_iter().chain(fmi3) {
        for kind in &KINDS {
            let spec = (kind.spec)();
            let path = dir.join(format!("{}.fmu", spec.identifier));
            let bytes = fmu_bytes(spec, api, &binary, &path)?;
            staged.write(&path, |w| Ok(w.write_all(&bytes)?))?;
            paths.push(path);
        }
    }
    staged.commit()?;
    Ok(paths)
}

/// A zip archive of (name, contents), deflated; `path` names it in errors.
fn zip_of(files: &[(String, Vec<u8>)], path: &Path) -> Result<Vec<u8>> {
    let mut buf = std::io::Cursor::new(Vec::new());
    let mut zip = zip::ZipWriter::new(&mut buf);
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    let z = |e: zip::result::ZipError| CliError(format!("{}: {e}", path.display()));
    for (name, bytes) in files {
        zip.start_file(name.as_str(), opts).map_err(z)?;
        zip.write_all(bytes)?;
    }
    zip.finish().map_err(z)?;
    Ok(buf.into_inner())
}

/// The FMU of `spec` for the FMI version of `api`, carrying `binary`.
fn fmu_bytes(
    spec: &gpcmod::fmi::variables::ModelSpec,
    api: Api,
    binary: &[u8],
    path: &Path,
) -> Result<Vec<u8>> {
    let (description, platform) = match api {
        Api::Fmi2 => (model_description(spec), "linux64"),
        Api::Fmi3 => (description3::model_description(spec), "x86_64-linux"),
    };
    zip_of(
        &[
            ("modelDescription.xml".into(), description.into_bytes()),
            (
                format!("binaries/{platform}/{}.so", spec.identifier),
                binary.to_vec(),
            ),
            (
                "documentation/index.html".into(),
                documentation(spec, api).into_bytes(),
            ),
        ],
        path,
    )
}

/// How far a run through the FMUs is from the native simulation.
pub struct Deviation {
    pub max: f64,
    pub samples: usize,
    /// Why the native run stopped early (it diverged), if it did.
    pub native_stop: Option<String>,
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
    let (_, lib) = loaded_library(library)?;
    // A native run that stopped is followed as far as it went.
    let native_stop = native.summary.diverged.then(|| {
        native
            .summary
            .stop_reason
            .clone()
            .unwrap_or_else(|| "diverged".into())
    });
    let samples = match native_stop {
        Some(_) => native.records.len(),
        None => usize::MAX,
    };
    let fmu = master::run_for(&lib, &setup, &s.config, algorithm, samples).map_err(CliError)?;
    let n = native.records.len().min(fmu.len());
    Ok(Deviation {
        max: master::max_deviation(&fmu[..n], &native.records[..n]),
        samples: n,
        native_stop,
    })
}

/// Extracts the binary of `fmu` (`binaries/linux64/<id>.so`) into
/// `scratch` and returns its path, so that a run loads exactly what the FMU
/// ships.
pub fn extract_binary(fmu: &Path, scratch: &mut crate::output::Scratch) -> Result<PathBuf> {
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
    let out = scratch.file(&format!("{id}.so"));
    let mut f = std::fs::File::create(&out).map_err(|e| CliError::io(&out, e))?;
    std::io::copy(&mut entry, &mut f).map_err(|e| CliError::io(&out, e))?;
    Ok(out)
}
