//! Sensor model: which pantograph signals are measured, Gaussian noise, Bernoulli arrival.
//!
//! The state layout is the control-oriented model's `[ỹ1, ỹ1', ỹ2, ỹ2', ỹ3, ỹ3', (ξ)]`
//! ([`crate::control::plant`]). A channel reads the displacement or velocity of a stage, or the
//! contact-force deviation `Fpc − Fr`, which the caller passes in (it contains the wire
//! disturbance, so it is not a function of the state alone). Each step draws the arrival: one
//! Bernoulli(γ̄) for the whole vector ([`ArrivalMode::PerVector`]) or one per channel
//! ([`ArrivalMode::PerChannel`]); a lost channel reads noise only (`y = η·signal + v`), which is
//! what [`UnknownArrivalFilter`](super::UnknownArrivalFilter) expects. All randomness comes from a
//! seeded generator, so runs are reproducible.

use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha12Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::ConfigError;

/// A measured pantograph signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Signal {
    /// Displacement deviation of stage `i` (0 = head) \[m\].
    Displacement(usize),
    /// Velocity of stage `i` [m/s].
    Velocity(usize),
    /// Contact-force deviation `Fpc − Fr` \[N\].
    ContactForce,
}

/// How arrivals are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum ArrivalMode {
    /// One flag for the whole measurement vector (a packet).
    #[default]
    PerVector,
    /// One independent flag per channel.
    PerChannel,
}

/// Sensor settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorConfig {
    /// Measured signals, in measurement order; default the three displacements; non-empty.
    pub channels: Vec<Signal>,
    /// Noise standard deviation per channel (SI units of the channel); default 1 mm each; finite, > 0.
    pub noise_std: Vec<f64>,
    /// Arrival probability γ̄ per step; default 1; in (0, 1].
    pub arrival_probability: f64,
    /// One draw per vector or per channel; default per vector.
    pub arrival_mode: ArrivalMode,
    /// Seed of the noise and arrival generator; default 1.
    pub seed: u64,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            channels: vec![
                Signal::Displacement(0),
                Signal::Displacement(1),
                Signal::Displacement(2),
            ],
            noise_std: vec![1e-3; 3],
            arrival_probability: 1.0,
            arrival_mode: ArrivalMode::PerVector,
            seed: 1,
        }
    }
}

/// `Ok` if `p` is in (0, 1], else an [`ConfigError::OutOfRange`] naming `field`.
pub(crate) fn require_probability(field: &str, p: f64) -> Result<(), ConfigError> {
    if p.is_finite() && p > 0.0 && p <= 1.0 {
        Ok(())
    } else {
        Err(ConfigError::out_of_range(field, p, "in (0, 1]"))
    }
}

impl SensorConfig {
    /// Checks the channel list against a chain of `n_stages` stages, the noise levels and γ̄.
    pub fn validate(&self, n_stages: usize) -> Result<(), ConfigError> {
        if self.channels.is_empty() {
            return Err(ConfigError::invalid(
                "sensor.channels",
                "needs at least one channel",
            ));
        }
        for (i, ch) in self.channels.iter().enumerate() {
            if let Signal::Displacement(s) | Signal::Velocity(s) = ch {
                if *s >= n_stages {
                    return Err(ConfigError::out_of_range(
                        format!("sensor.channels[{i}]"),
                        *s as f64,
                        format!("stage index < {n_stages}"),
                    ));
                }
            }
        }
        if self.noise_std.len() != self.channels.len() {
            return Err(ConfigError::invalid(
                "sensor.noise_std",
                format!(
                    "needs one value per channel ({}), got {}",
                    self.channels.len(),
                    self.noise_std.len()
                ),
            ));
        }
        for (i, s) in self.noise_std.iter().enumerate() {
            crate::error::require_positive(&format!("sensor.noise_std[{i}]"), *s)?;
        }
        require_probability("sensor.arrival_probability", self.arrival_probability)
    }

    /// Number of channels p.
    pub fn n_channels(&self) -> usize {
        self.channels.len()
    }

    /// Measurement matrix (p×n) on the state `[ỹ1, ỹ1', ỹ2, ỹ2', ỹ3, ỹ3', (ξ)]`; the force channel
    /// reads `stiffness · ỹ1` (its feedthrough of the wire disturbance is not part of C).
    pub fn output_matrix(&self, n_states: usize, stiffness: f64) -> DMatrix<f64> {
        let mut c = DMatrix::zeros(self.channels.len(), n_states);
        for (i, ch) in self.channels.iter().enumerate() {
            match *ch {
                Signal::Displacement(s) => c[(i, 2 * s)] = 1.0,
                Signal::Velocity(s) => c[(i, 2 * s + 1)] = 1.0,
                Signal::ContactForce => c[(i, 0)] = stiffness,
            }
        }
        c
    }

    /// Derivative of [`Self::output_matrix`] with respect to the stiffness.
    pub fn output_matrix_stiffness_derivative(&self, n_states: usize) -> DMatrix<f64> {
        let mut c = DMatrix::zeros(self.channels.len(), n_states);
        for (i, ch) in self.channels.iter().enumerate() {
            if *ch == Signal::ContactForce {
                c[(i, 0)] = 1.0;
            }
        }
        c
    }

    /// Measurement-noise covariance `diag(noise_std²)` (p×p).
    pub fn noise_covariance(&self) -> DMatrix<f64> {
        DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
            self.noise_std.len(),
            self.noise_std.iter().map(|s| s * s),
        ))
    }
}

/// A seeded sensor producing noisy, randomly arriving measurements.
#[derive(Debug, Clone)]
pub struct Sensor {
    config: SensorConfig,
    // rand's StdRng is this generator; named here so that its state serialises.
    rng: ChaCha12Rng,
}

/// What a [`Sensor`] remembers between draws (its generator's state), for a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorMemory {
    rng: ChaCha12Rng,
}

impl Sensor {
    /// A sensor for a chain of `n_stages` stages.
    pub fn new(config: SensorConfig, n_stages: usize) -> Result<Self, ConfigError> {
        config.validate(n_stages)?;
        let rng = ChaCha12Rng::seed_from_u64(config.seed);
        Ok(Self { config, rng })
    }

    /// The settings.
    pub fn config(&self) -> &SensorConfig {
        &self.config
    }

    /// The generator's state: [`restore`](Self::restore) on a sensor of the same settings
    /// continues the same draws.
    pub fn memory(&self) -> SensorMemory {
        SensorMemory {
            rng: self.rng.clone(),
        }
    }

    /// Continues from `memory` (taken with [`memory`](Self::memory)).
    pub fn restore(&mut self, memory: &SensorMemory) {
        self.rng = memory.rng.clone();
    }

    /// Draws one measurement of the true `state` (≥ 2·n_stages entries) and contact-force
    /// deviation `force_deviation` \[N\] into `y` and the arrival flags into `arrived` (both of
    /// length p). Allocation-free.
    pub fn measure(
        &mut self,
        state: &[f64],
        force_deviation: f64,
        y: &mut [f64],
        arrived: &mut [bool],
    ) -> Result<(), ConfigError> {
        let p = self.config.channels.len();
        if y.len() != p || arrived.len() != p {
            return Err(ConfigError::invalid(
                "y",
                format!(
                    "y and arrived need length {p}, got {} and {}",
                    y.len(),
                    arrived.len()
                ),
            ));
        }
        let g = self.config.arrival_probability;
        let vector_flag = self.rng.random::<f64>() < g;
        for i in 0..p {
            let signal = match self.config.channels[i] {
                Signal::Displacement(s) => state.get(2 * s),
                Signal::Velocity(s) => state.get(2 * s + 1),
                Signal::ContactForce => Some(&force_deviation),
            }
            .copied()
            .ok_or_else(|| {
                ConfigError::invalid("state", "shorter than the measured stage needs")
            })?;
            let on = match self.config.arrival_mode {
                ArrivalMode::PerVector => vector_flag,
                ArrivalMode::PerChannel => {
                    if i == 0 {
                        vector_flag
                    } else {
                        self.rng.random::<f64>() < g
                    }
                }
            };
            let noise: f64 = StandardNormal.sample(&mut self.rng);
            arrived[i] = on;
            y[i] = if on { signal } else { 0.0 } + self.config.noise_std[i] * noise;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrival_rate_and_noise_level_match_the_settings() {
        let cfg = SensorConfig {
            channels: vec![
                Signal::Displacement(0),
                Signal::Velocity(2),
                Signal::ContactForce,
            ],
            noise_std: vec![1e-3, 0.02, 5.0],
            arrival_probability: 0.7,
            arrival_mode: ArrivalMode::PerChannel,
            seed: 42,
        };
        let mut s = Sensor::new(cfg, 3).unwrap();
        let state = [0.01, 0.0, 0.0, 0.0, 0.0, -0.3];
        let (mut y, mut a) = ([0.0; 3], [false; 3]);
        let n = 100_000;
        let mut count = [0usize; 3];
        let mut sum = [0.0; 3];
        let mut sum2 = [0.0; 3];
        for _ in 0..n {
            s.measure(&state, 40.0, &mut y, &mut a).unwrap();
            for i in 0..3 {
                if a[i] {
                    count[i] += 1;
                    sum[i] += y[i];
                    sum2[i] += y[i] * y[i];
                }
            }
        }
        let truth = [0.01, -0.3, 40.0];
        let std = [1e-3, 0.02, 5.0];
        for i in 0..3 {
            let rate = count[i] as f64 / n as f64;
            // Binomial sd of the rate is 1.4e-3; 5 sd.
            assert!((rate - 0.7).abs() < 7e-3, "channel {i}: rate {rate}");
            let mean = sum[i] / count[i] as f64;
            let var = sum2[i] / count[i] as f64 - mean * mean;
            assert!((mean - truth[i]).abs() < 5.0 * std[i] / (count[i] as f64).sqrt());
            assert!((var.sqrt() / std[i] - 1.0).abs() < 0.02);
        }
    }

    #[test]
    fn per_vector_arrival_is_all_or_nothing_and_seeded() {
        let cfg = SensorConfig {
            arrival_probability: 0.5,
            ..Default::default()
        };
        let mut s1 = Sensor::new(cfg.clone(), 3).unwrap();
        let mut s2 = Sensor::new(cfg, 3).unwrap();
        let state = [0.0; 6];
        let (mut y1, mut a1, mut y2, mut a2) = ([0.0; 3], [false; 3], [0.0; 3], [false; 3]);
        for _ in 0..200 {
            s1.measure(&state, 0.0, &mut y1, &mut a1).unwrap();
            s2.measure(&state, 0.0, &mut y2, &mut a2).unwrap();
            assert!(a1.iter().all(|&f| f == a1[0]));
            assert_eq!(y1, y2);
            assert_eq!(a1, a2);
        }
    }

    #[test]
    fn bad_settings_are_typed_errors() {
        for g in [0.0, 1.5, f64::NAN, -0.1] {
            let cfg = SensorConfig {
                arrival_probability: g,
                ..Default::default()
            };
            assert!(matches!(
                Sensor::new(cfg, 3),
                Err(ConfigError::OutOfRange { ref field, .. }) if field == "sensor.arrival_probability"
            ));
        }
        let cfg = SensorConfig {
            channels: vec![Signal::Velocity(3)],
            noise_std: vec![1.0],
            ..Default::default()
        };
        assert!(matches!(
            Sensor::new(cfg, 3),
            Err(ConfigError::OutOfRange { ref field, .. }) if field == "sensor.channels[0]"
        ));
        let cfg = SensorConfig {
            noise_std: vec![1e-3; 2],
            ..Default::default()
        };
        assert!(matches!(
            Sensor::new(cfg, 3),
            Err(ConfigError::Invalid { ref field, .. }) if field == "sensor.noise_std"
        ));
    }
}
