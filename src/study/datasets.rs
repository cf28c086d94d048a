//! Simulated counterparts of the thesis's Caterpillar 215B boom trials
//! (Appendix A: S1f–S4f, R1f, R2f) and a closed-loop boom log, generated
//! from the hydraulic arm model with fixed seeds. The 215B recordings are
//! not public; these are **simulated** and labelled so.
//!
//! Set-up: boom = link 1 of [`HydraulicArm`] (default SI parameters, square-root
//! valves, gravity), stick valve closed; valve voltage V → spool
//! x_v = [`SPOOL_PER_VOLT`]·V (chosen so that the trials swing the boom by
//! tenths of a radian, as a boom moves); angle sensor with Gaussian noise
//! σ = [`ANGLE_NOISE`]; h = 5 ms, 2000 samples (10 s) per trial. The S trials
//! are sines of the printed amplitude and period ("frequency of 4 seconds");
//! the R trials hold uniform random voltages in [−max, max] for 0.1 s each.

use crate::error::Result;
use crate::plant::hydraulic_arm::{HydraulicArm, HydraulicArmConfig};
use crate::plant::Plant;
use crate::sim::{simulate, LoopRecord};
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

/// Spool displacement per volt of valve signal \[m/V\] (0.004 cm/V).
pub const SPOOL_PER_VOLT: f64 = 0.004e-2;
/// Standard deviation of the angle sensor noise \[rad\].
pub const ANGLE_NOISE: f64 = 1e-4;
/// Samples per trial (the thesis reads J after 2000 steps).
pub const SAMPLES: usize = 2000;

/// The input of one trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrialInput {
    /// amplitude·sin(2πt/period) \[V\].
    Sine {
        /// Volts.
        amplitude: f64,
        /// Seconds.
        period: f64,
    },
    /// Uniform random levels in [−max, max] V, each held `hold` seconds.
    Random {
        /// Volts.
        max: f64,
        /// Seconds.
        hold: f64,
    },
}

/// One open-loop trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trial {
    /// File stem (S1f, …).
    pub name: &'static str,
    /// Input.
    pub input: TrialInput,
    /// Seed of the noise (and of the random input).
    pub seed: u64,
}

/// The six trials of Appendix A.3.
pub const TRIALS: [Trial; 6] = [
    Trial {
        name: "S1f",
        input: TrialInput::Sine {
            amplitude: 1.0,
            period: 4.0,
        },
        seed: 1,
    },
    Trial {
        name: "S2f",
        input: TrialInput::Sine {
            amplitude: 1.5,
            period: 3.0,
        },
        seed: 2,
    },
    Trial {
        name: "S3f",
        input: TrialInput::Sine {
            amplitude: 1.5,
            period: 2.0,
        },
        seed: 3,
    },
    Trial {
        name: "S4f",
        input: TrialInput::Sine {
            amplitude: 1.3,
            period: 6.0,
        },
        seed: 4,
    },
    Trial {
        name: "R1f",
        input: TrialInput::Random {
            max: 2.0,
            hold: 0.1,
        },
        seed: 5,
    },
    Trial {
        name: "R2f",
        input: TrialInput::Random {
            max: 3.0,
            hold: 0.1,
        },
        seed: 6,
    },
];

/// Rows (t \[s\], valve voltage u \[V\], boom angle y \[rad\]) of one trial.
pub fn open_loop_trial(trial: &Trial) -> Result<Vec<[f64; 3]>> {
    let cfg = HydraulicArmConfig::default();
    let h = cfg.h;
    let mut arm = HydraulicArm::new(cfg)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(trial.seed);
    let noise = Normal::new(0.0, ANGLE_NOISE).expect("valid σ");
    let mut out = vec![0.0; 8];
    let mut level = 0.0;
    let mut rows = Vec::with_capacity(SAMPLES);
    for k in 0..SAMPLES {
        let t = k as f64 * h;
        let v = match trial.input {
            TrialInput::Sine { amplitude, period } => {
                amplitude * (2.0 * std::f64::consts::PI * t / period).sin()
            }
            TrialInput::Random { max, hold } => {
                let every = ((hold / h).round() as usize).max(1);
                if k % every == 0 {
                    level = rng.random_range(-max..=max);
                }
                level
            }
        };
        arm.outputs(&mut out);
        rows.push([t, v, out[0] + noise.sample(&mut rng)]);
        arm.step(&[v * SPOOL_PER_VOLT, 0.0])?;
    }
    Ok(rows)
}

/// Rows (t, w, u \[V\], y \[rad\]) of the boom under adaptive GPC: the thesis's
/// hydraulic tuning (scenario fig4.4, loop 1) tracking a ±0.3 rad square wave
/// of period 5 s, the stick held at 0.05 rad by its own loop, 2000 samples.
pub fn closed_loop_boom() -> Result<Vec<[f64; 4]>> {
    let mut s = crate::sim::scenario::find("fig4.4")?;
    crate::params::set(&mut s.config, "setpoint1.amplitude", "0.3")?;
    crate::params::set(&mut s.config, "setpoint1.period", "5")?;
    crate::params::set(&mut s.config, "setpoint2.kind", "step")?;
    crate::params::set(&mut s.config, "setpoint2.amplitude", "0.05")?;
    crate::params::set(&mut s.config, "noise.std", &ANGLE_NOISE.to_string())?;
    crate::params::set(&mut s.config, "noise.seed", "7")?;
    s.config.duration = SAMPLES as f64 * s.config.plant.h();
    let scale = s.config.loops[0].input_scale;
    let o = simulate(&s.config)?;
    Ok(o.records
        .iter()
        .map(|r| {
            let b: &LoopRecord = &r[0];
            // Controller u is in cm of spool; the log carries the valve voltage.
            [b.t, b.w, b.control.u * scale / SPOOL_PER_VOLT, b.y]
        })
        .collect())
}
