//! One folder per FMU: its variable table and its runtime. All three run
//! in the same library and share the FMI layer of [`crate::fmi::instance`].

pub mod flexible_link;
pub mod gpc_mod;
pub mod hydraulic_arm;

use super::variables::{ModelSpec, Values};
use crate::error::Result;
use crate::plant::sensor::SensorNoise;
use crate::plant::Plant;
use crate::snapshot::{Restore, Save, SnapshotReader, SnapshotWriter};

/// What a model does between the FMI calls, once built from its parameters.
pub trait Runtime: Send + std::fmt::Debug {
    /// Applies tunable parameters changed while stepping; on error nothing changed.
    fn retune(&mut self, values: &Values) -> Result<()>;
    /// Refuses a step from `t` by `dt` that the model cannot take (its size,
    /// its work bound), before anything changes.
    fn check_step(&self, values: &Values, t: f64, dt: f64) -> Result<()>;
    /// Advances from `t` by `dt`, reading inputs from and writing outputs to
    /// `values`; messages for the `logEvents` category go to `events`. Only
    /// called for a step [`check_step`](Self::check_step) accepted: an error
    /// here comes from inside the step, which may have changed the state.
    fn do_step(
        &mut self,
        values: &mut Values,
        t: f64,
        dt: f64,
        events: &mut Vec<String>,
    ) -> Result<()>;
    /// Writes the dynamic state.
    fn save(&self, w: &mut SnapshotWriter);
    /// Reads the dynamic state into a runtime built from the same parameters.
    fn restore(&mut self, r: &mut SnapshotReader<'_>) -> Result<()>;
    /// A copy (for fmi2GetFMUstate).
    fn clone_box(&self) -> Box<dyn Runtime>;
}

/// A runtime is cloned through [`Runtime::clone_box`], so that a snapshot
/// holding one derives `Clone`.
impl Clone for Box<dyn Runtime> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// An FMU model: its table and how to build its runtime.
pub struct ModelKind {
    /// The variable table (built once per process, immutable).
    pub spec: fn() -> &'static ModelSpec,
    /// Builds the runtime from the parameter values, writes the initial
    /// outputs into `values`.
    pub build: fn(&mut Values, start_time: f64) -> Result<Box<dyn Runtime>>,
}

/// The three models.
pub static KINDS: [ModelKind; 3] = [
    ModelKind {
        spec: gpc_mod::spec,
        build: gpc_mod::build,
    },
    ModelKind {
        spec: flexible_link::spec,
        build: flexible_link::build,
    },
    ModelKind {
        spec: hydraulic_arm::spec,
        build: hydraulic_arm::build,
    },
];

/// The model whose identifier in `api` (GUID or instantiation token) is `token`.
pub fn by_token(api: super::instance::Api, token: &str) -> Option<&'static ModelKind> {
    KINDS.iter().find(|k| (k.spec)().token(api) == token)
}

/// The model named `identifier`.
pub fn by_identifier(identifier: &str) -> Option<&'static ModelKind> {
    KINDS.iter().find(|k| (k.spec)().identifier == identifier)
}

/// The FMU parameters of `table` that give `wanted`, or `None` if the
/// model built from them (`config`) would not be `wanted`: a setting the
/// FMU does not expose.
pub(crate) fn parameters_reproducing<T: PartialEq>(
    table: &[crate::params::Param<T>],
    spec: &ModelSpec,
    wanted: &T,
    config: impl Fn(&Values) -> Result<T>,
) -> Option<Vec<(&'static str, f64)>> {
    let p = super::variables::params_of(table, wanted);
    let mut v = spec.start_values();
    for (n, x) in &p {
        v.set(spec.vr(n), *x);
    }
    (config(&v).ok()? == *wanted).then_some(p)
}

/// `n` whole samples of period `h` in a communication step `dt`, each
/// costing `work` plant sub-steps, or an error naming the model (plants
/// advance in whole samples; a step's work is bounded).
pub(crate) fn whole_samples(model: &str, h: f64, dt: f64, work: f64) -> Result<usize> {
    let n = (dt / h).round();
    let max = crate::fmi::instance::MAX_PLANT_WORK_PER_STEP;
    if !(n * work <= max) {
        return Err(crate::error::Error::invalid(
            "communicationStepSize",
            dt,
            format!(
                "{model}: {n:e} samples of h = {h} × {work} sub-steps in one step; at most {max:e} sub-steps: use a shorter step"
            ),
        ));
    }
    if n < 1.0 || (n * h - dt).abs() > 1e-9 * h {
        return Err(crate::error::Error::invalid(
            "communicationStepSize",
            dt,
            format!("{model} advances in whole samples: must be a positive multiple of h = {h}"),
        ));
    }
    Ok(n as usize)
}

/// What a plant FMU adds to its first `channels` outputs: the sensor
/// noise (`None` when every σ is 0) and the load step, with the time of the
/// outputs' first sample and the sample period.
#[derive(Debug, Clone)]
pub(crate) struct OutputAdditions {
    pub noise: Option<SensorNoise>,
    pub load: Vec<f64>,
    pub load_time: f64,
    pub start_time: f64,
    pub h: f64,
}

impl OutputAdditions {
    pub fn new(
        d: &crate::params::plant::OutputDisturbance,
        channels: usize,
        start_time: f64,
        h: f64,
    ) -> Result<Self> {
        let std = &[d.noise.std1, d.noise.std2][..channels];
        let noise = if std.iter().all(|s| *s == 0.0) {
            None
        } else {
            Some(SensorNoise::new(d.noise.seed as u64, d.noise.pole, std)?)
        };
        Ok(OutputAdditions {
            noise,
            load: [d.load.step1, d.load.step2][..channels].to_vec(),
            load_time: d.load.time,
            start_time,
            h,
        })
    }
}

/// A sampled plant as an FMU runtime: each communication step holds the
/// inputs (times `input_scale`) over whole samples, then writes the first
/// outputs of [`Plant::outputs`] to the variables in `outputs`, the first
/// of them with the sensor's noise of the last sample added.
#[derive(Debug, Clone)]
pub(crate) struct PlantRuntime<P> {
    pub plant: P,
    pub model: &'static str,
    pub inputs: Vec<u32>,
    pub outputs: Vec<u32>,
    pub input_scale: f64,
    /// Sub-steps per sample (the bound on a step's work).
    pub work_per_sample: f64,
    /// Scratch for the inputs and outputs of one sample.
    pub u: Vec<f64>,
    pub y: Vec<f64>,
    /// What is added to the first outputs, one channel each.
    pub additions: OutputAdditions,
    /// The noise at the current sample, per channel.
    pub noise_now: Vec<f64>,
    /// The outputs' sample: t = start_time + sample·h.
    pub sample: u64,
}

/// How a plant FMU connects to its variables.
pub(crate) struct PlantIo<'a> {
    /// The model's identifier (for messages).
    pub model: &'static str,
    /// Input variables, in the plant's input order.
    pub inputs: &'a [&'a str],
    /// Output variables, in the plant's output order.
    pub outputs: &'a [&'a str],
    /// Plant input = variable × `input_scale`.
    pub input_scale: f64,
    /// Sub-steps per sample (the bound on a step's work).
    pub work_per_sample: f64,
    /// What is added to the first outputs.
    pub additions: OutputAdditions,
}

impl<P: Plant> PlantRuntime<P> {
    /// The runtime, with the plant's initial outputs written to `values`.
    pub fn new(plant: P, spec: &ModelSpec, io: PlantIo<'_>, values: &mut Values) -> Self {
        let channels = io.additions.load.len();
        let mut rt = PlantRuntime {
            u: vec![0.0; io.inputs.len()],
            y: vec![0.0; plant.output_names().len().max(io.outputs.len())],
            plant,
            model: io.model,
            inputs: io.inputs.iter().map(|n| spec.vr(n)).collect(),
            outputs: io.outputs.iter().map(|n| spec.vr(n)).collect(),
            input_scale: io.input_scale,
            work_per_sample: io.work_per_sample,
            additions: io.additions,
            noise_now: vec![0.0; channels],
            sample: 0,
        };
        // Sample 0's noise, as the simulator draws it before the first control step.
        rt.draw_noise();
        rt.write_outputs(values);
        rt
    }

    /// The noise of the next sample, channel by channel.
    fn draw_noise(&mut self) {
        if let Some(n) = self.additions.noise.as_mut() {
            for (c, v) in self.noise_now.iter_mut().enumerate() {
                *v = n.sample(c);
            }
        }
    }

    /// The plant's outputs with the load (from its time on, as the
    /// simulator adds it) and the noise of the current sample added.
    fn measure(&mut self) {
        self.plant.outputs(&mut self.y);
        let a = &self.additions;
        let t = a.start_time + self.sample as f64 * a.h;
        let loaded = t + 1e-9 * a.h >= a.load_time;
        for ((y, n), l) in self.y.iter_mut().zip(&self.noise_now).zip(&a.load) {
            // In the simulator's order: the loaded output, then its measurement.
            if loaded {
                *y += l;
            }
            *y += n;
        }
    }

    fn write_outputs(&mut self, values: &mut Values) {
        self.measure();
        for (vr, v) in self.outputs.iter().zip(&self.y) {
            values.set(*vr, *v);
        }
    }
}

impl<P> Runtime for PlantRuntime<P>
where
    P: Plant + Save + Restore + Clone + Send + std::fmt::Debug + 'static,
{
    fn retune(&mut self, _values: &Values) -> Result<()> {
        // The plants have no tunable parameters.
        Ok(())
    }

    fn check_step(&self, _values: &Values, _t: f64, dt: f64) -> Result<()> {
        whole_samples(
            self.model,
            self.plant.sample_period(),
            dt,
            self.work_per_sample,
        )
        .map(|_| ())
    }

    fn do_step(
        &mut self,
        values: &mut Values,
        _t: f64,
        dt: f64,
        _events: &mut Vec<String>,
    ) -> Result<()> {
        let n = whole_samples(
            self.model,
            self.plant.sample_period(),
            dt,
            self.work_per_sample,
        )?;
        for (u, vr) in self.u.iter_mut().zip(&self.inputs) {
            *u = values.get(*vr) * self.input_scale;
        }
        for _ in 0..n {
            self.plant.step(&self.u)?;
            self.sample += 1;
            self.draw_noise();
        }
        self.measure();
        if let Some(v) = self.y.iter().find(|v| !v.is_finite()) {
            return Err(crate::error::Error::Numerical {
                context: "plant step",
                reason: format!(
                    "{}: an output became {v} (the input drove the state beyond f64)",
                    self.model
                ),
            });
        }
        for (vr, v) in self.outputs.iter().zip(&self.y) {
            values.set(*vr, *v);
        }
        Ok(())
    }

    fn save(&self, w: &mut SnapshotWriter) {
        self.plant.save(w);
        w.usize(self.sample as usize);
        if let Some(n) = &self.additions.noise {
            n.save(w);
            w.f64s(&self.noise_now);
        }
    }

    fn restore(&mut self, r: &mut SnapshotReader<'_>) -> Result<()> {
        // Into copies: a snapshot refused part-way changes nothing.
        let mut plant = self.plant.clone();
        plant.restore(r)?;
        let sample = r.usize()? as u64;
        let mut noise = self.additions.noise.clone();
        let mut noise_now = self.noise_now.clone();
        if let Some(n) = noise.as_mut() {
            n.restore(r)?;
            r.f64s_into("snapshot.noise.current", &mut noise_now)?;
            if let Some(v) = noise_now.iter().find(|v| !v.is_finite()) {
                return Err(crate::error::Error::invalid(
                    "snapshot.noise.current",
                    v,
                    "must be finite",
                ));
            }
        }
        (self.plant, self.additions.noise) = (plant, noise);
        (self.noise_now, self.sample) = (noise_now, sample);
        Ok(())
    }

    fn clone_box(&self) -> Box<dyn Runtime> {
        Box::new(self.clone())
    }
}
