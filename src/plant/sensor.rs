//! Measurement noise on a plant's controlled outputs: what a sensor adds
//! between the plant and its controller.
//!
//! Each channel i carries the AR(1) process n_i(k) = p·n_i(k−1) +
//! σ_i·√(1 − p²)·e_i(k), e_i(k) ~ N(0, 1), whose stationary standard
//! deviation is σ_i (p = 0: white). The innovations come from one ChaCha8
//! stream, drawn channel by channel at each sample, so that the closed-loop
//! simulator and the plant FMUs, fed the same seed, add the same noise.
//!
//! ```
//! use gpcmod::plant::sensor::SensorNoise;
//! let mut a = SensorNoise::new(7, 0.9, &[1e-3, 2e-3]).unwrap();
//! let mut b = a.clone();
//! let (x, y) = (a.sample(0), a.sample(1));
//! assert_eq!((x, y), (b.sample(0), b.sample(1)));
//! ```

use crate::error::{Error, Result};
use crate::snapshot::{Restore, Save, SnapshotReader, SnapshotWriter};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The largest AR(1) pole accepted (the process's memory is then ~1000
/// samples).
pub const MAX_POLE: f64 = 0.999;

/// Measurement noise on `channels` outputs (module docs).
#[derive(Debug, Clone)]
pub struct SensorNoise {
    seed: u64,
    rng: ChaCha8Rng,
    pole: f64,
    /// σ_i·√(1 − p²) per channel.
    innovation: Vec<f64>,
    /// n_i(k) per channel.
    state: Vec<f64>,
}

impl SensorNoise {
    /// Noise of standard deviations `std` (one per channel, ≥ 0) with AR(1)
    /// pole `pole` in [0, [`MAX_POLE`]], from generator seed `seed`.
    pub fn new(seed: u64, pole: f64, std: &[f64]) -> Result<Self> {
        if !(0.0..=MAX_POLE).contains(&pole) {
            return Err(Error::invalid(
                "noise.pole",
                pole,
                format!("must lie in [0, {MAX_POLE}]"),
            ));
        }
        if let Some(s) = std.iter().find(|s| !(s.is_finite() && **s >= 0.0)) {
            return Err(Error::invalid(
                "noise.std",
                s,
                "must be finite and non-negative",
            ));
        }
        Ok(SensorNoise {
            seed,
            rng: ChaCha8Rng::seed_from_u64(seed),
            pole,
            innovation: std.iter().map(|s| s * (1.0 - pole * pole).sqrt()).collect(),
            state: vec![0.0; std.len()],
        })
    }

    /// The number of channels.
    pub fn channels(&self) -> usize {
        self.state.len()
    }

    /// Channel `channel`'s next sample: one draw from the stream.
    ///
    /// # Panics
    /// If `channel` ≥ [`channels`](Self::channels).
    pub fn sample(&mut self, channel: usize) -> f64 {
        let e: f64 = StandardNormal.sample(&mut self.rng);
        let n = &mut self.state[channel];
        *n = self.pole * *n + self.innovation[channel] * e;
        *n
    }
}

impl Save for SensorNoise {
    fn save(&self, w: &mut SnapshotWriter) {
        let pos = self.rng.get_word_pos();
        w.usize(pos as u64 as usize);
        w.usize((pos >> 64) as u64 as usize);
        w.f64s(&self.state);
    }
}

impl Restore for SensorNoise {
    fn restore(&mut self, r: &mut SnapshotReader<'_>) -> Result<()> {
        let (low, high) = (r.usize()? as u64, r.usize()? as u64);
        let mut state = vec![0.0; self.state.len()];
        r.f64s_into("snapshot.noise.state", &mut state)?;
        if let Some(v) = state.iter().find(|v| !v.is_finite()) {
            return Err(Error::invalid("snapshot.noise.state", v, "must be finite"));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_word_pos(u128::from(high) << 64 | u128::from(low));
        self.rng = rng;
        self.state = state;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_restored_stream_goes_on_where_the_saved_one_stood() {
        let mut a = SensorNoise::new(3, 0.5, &[1.0, 0.1]).unwrap();
        for k in 0..17 {
            a.sample(k % 2);
        }
        let mut w = SnapshotWriter::default();
        a.save(&mut w);
        let bytes = w.into_bytes();
        let mut b = SensorNoise::new(3, 0.5, &[1.0, 0.1]).unwrap();
        b.restore(&mut SnapshotReader::new(&bytes)).unwrap();
        for k in 0..50 {
            assert_eq!(a.sample(k % 2).to_bits(), b.sample(k % 2).to_bits(), "{k}");
        }
    }

    #[test]
    fn the_process_keeps_its_standard_deviation_whatever_the_pole() {
        for pole in [0.0, 0.9] {
            let mut n = SensorNoise::new(11, pole, &[2.0]).unwrap();
            let samples = 200_000;
            let var = (0..samples).map(|_| n.sample(0).powi(2)).sum::<f64>() / samples as f64;
            approx::assert_relative_eq!(var.sqrt(), 2.0, max_relative = 0.03);
        }
    }

    #[test]
    fn bad_levels_are_refused_by_name() {
        let e = SensorNoise::new(1, 1.0, &[1.0]).unwrap_err().to_string();
        assert!(e.contains("noise.pole"), "{e}");
        let e = SensorNoise::new(1, 0.0, &[-1.0]).unwrap_err().to_string();
        assert!(e.contains("noise.std"), "{e}");
        let e = SensorNoise::new(1, 0.0, &[f64::NAN])
            .unwrap_err()
            .to_string();
        assert!(e.contains("noise.std"), "{e}");
    }
}
