//! Synthetic resonance-test recordings: what an accelerometer on the
//! toolhead would record while the firmware runs its resonance test on a
//! machine whose axis is a given [`Plant`].
//!
//! The test commands, along the tested axis, the acceleration ([`ResonanceTest`])
//!
//! ```text
//! a(t) = k f(t) sin(2 pi (f0 t + r t^2 / 2)) + s(t),   f(t) = f0 + r t,
//! ```
//!
//! a frequency sweep from `f0` = 5 Hz to 135 Hz at `r` = 1 Hz/s whose
//! amplitude grows with frequency (`k` = 60 mm/s² per Hz), plus the slow
//! back-and-forth sweeping motion `s(t)`: ±400 mm/s² in a square wave of
//! period 1.2 s (+ for the first and last quarter, − in between, so the
//! velocity returns to 0 every period).
//!
//! The toolhead follows the commanded position through the plant, `x_j'' +
//! 2 zeta_j w_j x_j' + w_j^2 x_j = w_j^2 p` with output `y = sum_j g_j x_j`;
//! the plant is linear and time-invariant, so its acceleration `y''` is the
//! plant's response to the commanded acceleration, which
//! [`Plant::response`] integrates exactly with the command held linearly
//! between samples. The sensor ([`Accelerometer`]) adds, per axis, a
//! share of the response on the other horizontal axis (`cross_axis`),
//! gravity, white Gaussian noise from a seeded ChaCha generator (the same
//! seed gives the same file on every machine), and quantises to its
//! resolution. Samples in [`Synthesis::dropped`] are left out, as a sensor
//! that loses samples would.
//!
//! ```
//! use inshape::sim::{Plant, PlantMode};
//! use inshape::firmware::Axis;
//! use inshape::__bench::tune::synth::{record, ResonanceTest, Synthesis};
//!
//! let plant = Plant::single(PlantMode::from_hertz(45.0, 0.1)?);
//! let mut synthesis = Synthesis::new(Axis::X, 7);
//! synthesis.test = ResonanceTest { freq_start_hz: 30.0, freq_end_hz: 60.0, ..ResonanceTest::default() };
//! let recording = record(&plant, &synthesis)?;
//! assert_eq!(recording.len(), 30 * 3200);
//! # Ok::<(), inshape::Error>(())
//! ```

use std::f64::consts::PI;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::input::{raw, Recording};
use crate::firmware::Axis;
use crate::sim::{require, Command, Hold, Plant, SimError};
use crate::Error;

/// Standard gravity, mm/s².
pub const GRAVITY: f64 = 9806.65;

/// The resonance test's excitation (defaults: the firmware's defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResonanceTest {
    /// First sweep frequency, Hz (5).
    pub freq_start_hz: f64,
    /// Last sweep frequency, Hz (135).
    pub freq_end_hz: f64,
    /// Sweep rate, Hz per second (1).
    pub sweep_rate_hz_per_s: f64,
    /// Acceleration amplitude per Hz of the sweep frequency, mm/s² per Hz (60).
    pub accel_per_hz: f64,
    /// Amplitude of the slow sweeping motion, mm/s² (400; 0 for none).
    pub sweeping_accel: f64,
    /// Period of the slow sweeping motion, s (1.2).
    pub sweeping_period_s: f64,
}

impl Default for ResonanceTest {
    fn default() -> Self {
        Self {
            freq_start_hz: 5.0,
            freq_end_hz: 135.0,
            sweep_rate_hz_per_s: 1.0,
            accel_per_hz: 60.0,
            sweeping_accel: 400.0,
            sweeping_period_s: 1.2,
        }
    }
}

impl ResonanceTest {
    /// How long the sweep takes, s.
    pub fn duration(&self) -> f64 {
        (self.freq_end_hz - self.freq_start_hz) / self.sweep_rate_hz_per_s
    }

    /// The commanded acceleration at `t` seconds from the start, mm/s².
    pub fn acceleration(&self, t: f64) -> f64 {
        let (f0, r) = (self.freq_start_hz, self.sweep_rate_hz_per_s);
        let sweep =
            self.accel_per_hz * (f0 + r * t) * (2.0 * PI * (f0 * t + 0.5 * r * t * t)).sin();
        let phase = (t / self.sweeping_period_s).rem_euclid(1.0);
        let sweeping = if (0.25..0.75).contains(&phase) {
            -self.sweeping_accel
        } else {
            self.sweeping_accel
        };
        sweep + sweeping
    }

    fn validate(&self) -> Result<(), SimError> {
        let finite_positive = |x: f64| x.is_finite() && x > 0.0;
        require(
            finite_positive(self.freq_start_hz),
            "freq_start_hz",
            self.freq_start_hz,
            "must be positive",
        )?;
        require(
            self.freq_end_hz.is_finite() && self.freq_end_hz > self.freq_start_hz,
            "freq_end_hz",
            self.freq_end_hz,
            "must be above freq_start_hz",
        )?;
        require(
            finite_positive(self.sweep_rate_hz_per_s),
            "sweep_rate_hz_per_s",
            self.sweep_rate_hz_per_s,
            "must be positive",
        )?;
        require(
            self.accel_per_hz.is_finite(),
            "accel_per_hz",
            self.accel_per_hz,
            "must be finite",
        )?;
        require(
            self.sweeping_accel.is_finite(),
            "sweeping_accel",
            self.sweeping_accel,
            "must be finite",
        )?;
        require(
            finite_positive(self.sweeping_period_s),
            "sweeping_period_s",
            self.sweeping_period_s,
            "must be positive",
        )
    }
}

/// The sensor: sample rate, noise, gravity, resolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accelerometer {
    /// Sample rate, Hz (3200, an ADXL345's top rate).
    pub sample_rate_hz: f64,
    /// RMS of the white noise on x, y, z, mm/s² (40, 40, 60: about 4 to 6 mg,
    /// an ADXL345 at 3200 Hz).
    pub noise_rms: [f64; 3],
    /// Gravity on x, y, z, mm/s² (0, 0, [`GRAVITY`]).
    pub gravity: [f64; 3],
    /// Resolution, mm/s² (an ADXL345's 3.9 mg: `GRAVITY / 256`); None: unquantised.
    pub resolution: Option<f64>,
    /// Share of the tested axis's acceleration seen on the other horizontal
    /// axis (0.05: a slightly rotated mount).
    pub cross_axis: f64,
    /// Printer clock at the first sample, s (the firmware's clock does not start at 0).
    pub start_time_s: f64,
}

impl Default for Accelerometer {
    fn default() -> Self {
        Self {
            sample_rate_hz: 3200.0,
            noise_rms: [40.0, 40.0, 60.0],
            gravity: [0.0, 0.0, GRAVITY],
            resolution: Some(GRAVITY / 256.0),
            cross_axis: 0.05,
            start_time_s: 1234.5,
        }
    }
}

/// Everything that makes one synthetic recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Synthesis {
    /// The excitation.
    pub test: ResonanceTest,
    /// The sensor.
    pub sensor: Accelerometer,
    /// The tested axis: the plant's response appears on it.
    pub axis: Axis,
    /// Seed of the noise.
    pub seed: u64,
    /// Intervals `(start, length)` in seconds from the first sample whose
    /// samples are dropped (a sensor losing samples).
    pub dropped: Vec<(f64, f64)>,
}

impl Synthesis {
    /// The default test and sensor on `axis`, noise seeded by `seed`.
    pub fn new(axis: Axis, seed: u64) -> Self {
        Self {
            test: ResonanceTest::default(),
            sensor: Accelerometer::default(),
            axis,
            seed,
            dropped: Vec::new(),
        }
    }
}

/// The commanded acceleration of `test` at `k / sample_rate_hz` s for
/// `k = 0 .. round(duration * sample_rate_hz)`.
pub fn command_samples(test: &ResonanceTest, sample_rate_hz: f64) -> Vec<f64> {
    let n = (test.duration() * sample_rate_hz).round() as usize;
    (0..n)
        .map(|k| test.acceleration(k as f64 / sample_rate_hz))
        .collect()
}

/// Simulates the resonance test on `plant` and records it as the sensor
/// would (see the module docs). The recording is named `synthetic`.
pub fn record(plant: &Plant, synthesis: &Synthesis) -> Result<Recording, Error> {
    let (test, sensor) = (&synthesis.test, &synthesis.sensor);
    test.validate()?;
    let fs = sensor.sample_rate_hz;
    require(
        fs.is_finite() && fs >= 100.0,
        "sample_rate_hz",
        fs,
        "must be at least 100 Hz",
    )?;
    for &rms in &sensor.noise_rms {
        require(
            rms.is_finite() && rms >= 0.0,
            "noise_rms",
            rms,
            "must be finite and not negative",
        )?;
    }
    if let Some(q) = sensor.resolution {
        require(
            q.is_finite() && q > 0.0,
            "resolution",
            q,
            "must be positive",
        )?;
    }
    require(
        sensor.cross_axis.is_finite(),
        "cross_axis",
        sensor.cross_axis,
        "must be finite",
    )?;
    require(
        sensor.start_time_s.is_finite(),
        "start_time_s",
        sensor.start_time_s,
        "must be finite",
    )?;
    let samples = command_samples(test, fs);
    let dt = 1.0 / fs;
    let command = Command::from_samples(&samples, dt, Hold::First)?;
    let horizon = (samples.len().max(1) - 1) as f64 * dt;
    let response = plant.response(&command, dt, horizon)?;
    let measured = &response.output[..samples.len().min(response.output.len())];

    let mut rng = ChaCha8Rng::seed_from_u64(synthesis.seed);
    let noise: Vec<Normal<f64>> = sensor
        .noise_rms
        .iter()
        .map(|&rms| Normal::new(0.0, rms))
        .collect::<Result<_, _>>()
        .map_err(|_| SimError::Parameter {
            name: "noise_rms",
            value: f64::NAN,
            requirement: "must be finite and not negative",
        })?;
    let (tested, other) = match synthesis.axis {
        Axis::X => (0, 1),
        Axis::Y => (1, 0),
    };
    let kept = |k: usize| {
        let t = k as f64 * dt;
        !synthesis
            .dropped
            .iter()
            .any(|&(start, length)| t >= start && t < start + length)
    };
    let mut time = Vec::with_capacity(measured.len());
    let mut accel: [Vec<f64>; 3] = std::array::from_fn(|_| Vec::with_capacity(measured.len()));
    for (k, &y) in measured.iter().enumerate() {
        // Noise is drawn for every sample, dropped or not, so dropping
        // samples does not change the others.
        let mut value = [0.0; 3];
        value[tested] = y;
        value[other] = sensor.cross_axis * y;
        for axis in 0..3 {
            let v = value[axis] + sensor.gravity[axis] + noise[axis].sample(&mut rng);
            value[axis] = match sensor.resolution {
                Some(q) => (v / q).round() * q,
                None => v,
            };
        }
        if kept(k) {
            time.push(sensor.start_time_s + k as f64 * dt);
            for axis in 0..3 {
                accel[axis].push(value[axis]);
            }
        }
    }
    raw::recording("synthetic", time, accel, &[])
}
