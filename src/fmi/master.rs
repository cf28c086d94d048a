//! A fixed-step co-simulation master over the FMUs of this library, loaded
//! through the C ABI ([`crate::fmi::ffi::import`]), for tests, benchmarks
//! and the demo. It runs a [`CosimSetup`] with one of the two usual
//! exchange orders:
//!
//! - [`Algorithm::GaussSeidel`]: per step, each controller reads the plant's
//!   output, steps, and its `u` goes to the plant before the plant steps —
//!   the semantics of [`crate::sim::Exchange::Immediate`];
//! - [`Algorithm::Jacobi`]: every FMU steps with the inputs of the last
//!   exchange, then all values are exchanged (libcosim's fixed-step
//!   algorithm): the plant sees u one step late, as
//!   [`crate::sim::Exchange::Delayed`].

use super::ffi::import::{Library, Slave};
use super::models;
use super::setup::CosimSetup;
use crate::sim::{ClosedLoopConfig, Exchange};

/// Exchange order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Algorithm {
    /// Controllers first, their outputs passed on at once.
    GaussSeidel,
    /// Step all, then exchange.
    Jacobi,
}

impl Algorithm {
    /// The closed-loop simulator's exchange with the same semantics.
    pub fn exchange(self) -> Exchange {
        match self {
            Algorithm::GaussSeidel => Exchange::Immediate,
            Algorithm::Jacobi => Exchange::Delayed,
        }
    }
}

/// One loop at one sample: t, w, y, u.
pub type Sample = [f64; 4];

struct Node<'a> {
    slave: Slave<'a>,
    model: &'static str,
}

fn check(status: i32, what: &str, slave: &Slave<'_>) -> Result<(), String> {
    if status == 0 {
        return Ok(());
    }
    let msgs: Vec<String> = slave.messages().into_iter().map(|m| m.2).collect();
    Err(format!(
        "{what} returned status {status}: {}",
        msgs.join("; ")
    ))
}

fn vr(model: &str, name: &str) -> u32 {
    (models::by_identifier(model).expect("known model").spec)().vr(name)
}

/// Instantiates and initialises every instance of `setup`.
fn instantiate<'a>(lib: &'a Library, setup: &CosimSetup) -> Result<Vec<Node<'a>>, String> {
    let mut nodes = Vec::new();
    for inst in &setup.instances {
        let kind = models::by_identifier(inst.model)
            .ok_or_else(|| format!("unknown model {}", inst.model))?;
        let spec = (kind.spec)();
        let mut slave = lib
            .instantiate(&inst.name, &spec.guid, None, false)
            .map_err(|m| format!("fmi2Instantiate {}: {m:?}", inst.name))?;
        check(
            slave.setup_experiment(0.0, Some(setup.duration + setup.step)),
            "fmi2SetupExperiment",
            &slave,
        )?;
        check(
            slave.enter_initialization_mode(),
            "fmi2EnterInitializationMode",
            &slave,
        )?;
        for (name, value) in &inst.parameters {
            let r = spec.vr(name);
            let s = match spec.variables[r as usize].ty.access() {
                "Real" => slave.set_real(&[r], &[*value]),
                "Integer" => slave.set_integer(&[r], &[*value as i32]),
                _ => slave.set_boolean(&[r], &[*value != 0.0]),
            };
            check(s, &format!("setting {}.{name}", inst.name), &slave)?;
        }
        check(
            slave.exit_initialization_mode(),
            "fmi2ExitInitializationMode",
            &slave,
        )?;
        nodes.push(Node {
            slave,
            model: inst.model,
        });
    }
    Ok(nodes)
}

/// Runs `setup` (made from `cfg` by [`super::setup::cosim_setup`]) and
/// returns, per sample, one [`Sample`] per loop.
pub fn run(
    lib: &Library,
    setup: &CosimSetup,
    cfg: &ClosedLoopConfig,
    algorithm: Algorithm,
) -> Result<Vec<Vec<Sample>>, String> {
    run_for(lib, setup, cfg, algorithm, usize::MAX)
}

/// [`run`] for at most `samples` samples: as far as a native run that
/// stopped (diverged) went, so that the FMUs are not driven past it.
pub fn run_for(
    lib: &Library,
    setup: &CosimSetup,
    cfg: &ClosedLoopConfig,
    algorithm: Algorithm,
    samples: usize,
) -> Result<Vec<Vec<Sample>>, String> {
    let mut nodes = instantiate(lib, setup)?;
    let (plant, controllers) = nodes.split_last_mut().expect("a plant");
    let plant_model = plant.model;
    let wires: Vec<(u32, u32)> = setup
        .connections
        .iter()
        .filter(|c| c.from != "plant")
        .map(|c| (vr(plant_model, c.input), 0))
        .zip(setup.connections.iter().filter(|c| c.from == "plant"))
        .map(|((input, _), back)| (input, vr(plant_model, back.output)))
        .collect();
    let (w_vr, y_vr, u_vr) = (vr("GpcMod", "w"), vr("GpcMod", "y"), vr("GpcMod", "u"));
    let h = setup.step;
    let steps = ((setup.duration / h).round() as usize).min(samples);
    let mut out = Vec::with_capacity(steps);
    let mut u = [0.0];
    let y_outputs: Vec<u32> = wires.iter().map(|w| w.1).collect();
    let read_plant = |plant: &mut Node<'_>, y_now: &mut [f64]| {
        check(
            plant.slave.get_real(&y_outputs, y_now),
            "fmi2GetReal",
            &plant.slave,
        )
    };
    // The initial exchange: plant outputs to the controllers, u(0⁻) = 0 to the plant.
    let mut y_now: Vec<f64> = vec![0.0; controllers.len()];
    read_plant(plant, &mut y_now)?;
    for k in 0..steps {
        let t = k as f64 * h;
        let mut row = Vec::with_capacity(controllers.len());
        let mut u_now = vec![0.0; controllers.len()];
        for (i, c) in controllers.iter_mut().enumerate() {
            let w = cfg.loops[i].setpoint.at(t);
            check(
                c.slave.set_real(&[w_vr, y_vr], &[w, y_now[i]]),
                "fmi2SetReal",
                &c.slave,
            )?;
            check(c.slave.do_step(t, h), "fmi2DoStep", &c.slave)?;
            check(c.slave.get_real(&[u_vr], &mut u), "fmi2GetReal", &c.slave)?;
            u_now[i] = u[0];
            row.push([t, w, y_now[i], u[0]]);
            if algorithm == Algorithm::GaussSeidel {
                check(
                    plant.slave.set_real(&[wires[i].0], &u),
                    "fmi2SetReal",
                    &plant.slave,
                )?;
            }
        }
        check(plant.slave.do_step(t, h), "fmi2DoStep", &plant.slave)?;
        // After the last step no sample reads the exchanged inputs.
        if algorithm == Algorithm::Jacobi && k + 1 < steps {
            for (i, (input, _)) in wires.iter().enumerate() {
                check(
                    plant.slave.set_real(&[*input], &[u_now[i]]),
                    "fmi2SetReal",
                    &plant.slave,
                )?;
            }
        }
        read_plant(plant, &mut y_now)?;
        out.push(row);
    }
    for n in nodes.iter_mut() {
        let _ = n.slave.terminate();
    }
    Ok(out)
}

/// Largest |difference| of (w, y, u) between a master's samples and the
/// closed-loop simulator's records, over the samples both have.
pub fn max_deviation(master: &[Vec<Sample>], records: &[Vec<crate::sim::LoopRecord>]) -> f64 {
    let mut worst = 0.0f64;
    for (m, r) in master.iter().zip(records) {
        for (s, rec) in m.iter().zip(r) {
            worst = worst
                .max((s[0] - rec.t).abs())
                .max((s[1] - rec.w).abs())
                .max((s[2] - rec.y).abs())
                .max((s[3] - rec.control.u).abs());
        }
    }
    if master.len() != records.len() {
        return f64::INFINITY;
    }
    worst
}

/// The shared library beside the running executable, or in `deps/` below
/// it: `target/<profile>/libgpcmod.so` for the `gpcmod` binary after
/// `cargo build`, `target/<profile>/deps/` for tests and benches (cargo
/// builds the cdylib there, and only there, for `cargo test`/`bench`).
pub fn find_library() -> Option<std::path::PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let name = format!(
        "{}gpcmod{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    let dir = exe.parent()?;
    // The newest of the candidates: a `cargo test` after a `cargo build`
    // refreshes only the copy in deps/.
    [dir.join(&name), dir.join("deps").join(&name)]
        .into_iter()
        .filter_map(|p| Some((std::fs::metadata(&p).ok()?.modified().ok()?, p)))
        .max_by_key(|(t, _)| *t)
        .map(|(_, p)| p)
}

/// [`find_library`], refusing a library older than the crate's `rlib`
/// beside it (the two come from one compilation; a mismatch means the
/// binary does not belong to this code).
pub fn find_fresh_library() -> Result<std::path::PathBuf, String> {
    let lib = find_library().ok_or(
        "libgpcmod.so not found beside the executable: build the crate (cargo build / test / bench)",
    )?;
    let dir = lib.parent().unwrap_or(std::path::Path::new("."));
    let modified = |p: &std::path::Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    let rlib = [
        dir.join("libgpcmod.rlib"),
        dir.join("deps").join("libgpcmod.rlib"),
    ]
    .into_iter()
    .find_map(|p| modified(&p));
    if let (Some(so), Some(rl)) = (modified(&lib), rlib) {
        if so + std::time::Duration::from_secs(2) < rl {
            return Err(format!(
                "{} is older than the crate's rlib: rebuild (cargo build) so that the FMU binary matches the code",
                lib.display()
            ));
        }
    }
    Ok(lib)
}
