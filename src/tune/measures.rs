//! The 3D-printer field's reference measures of a shaper on a measured
//! spectrum, re-implemented from their definitions: remaining vibrations,
//! smoothing and max_accel, plus the centroid-clock vibrations `V_c` that a
//! tiny late impulse cannot game.
//!
//! **Remaining vibrations.** With `thr = max(psd) / 20` over the bins up to
//! 200 Hz,
//!
//! ```text
//! vib = sum_f max(V(f, z) psd(f) - thr, 0) / sum_f max(psd(f) - thr, 0)
//! ```
//!
//! worst case over the test dampings `z` in {0.075, 0.1, 0.15} and over
//! datasets. `V` is eq. 1 of Singhose, Porter & Singer normalised by the
//! amplitude sum, with its exponential clock set at `t_ref`:
//! `V = |sum_i A_i exp(-z w (t_ref - T_i)) exp(i w_d T_i)| / sum A`. The
//! reference measure puts `t_ref` at the shaper's last impulse
//! ([`Clock::LastImpulse`]); the centroid measure at the time centroid
//! `c = sum A_i T_i / sum A` ([`Clock::Centroid`]), the shaper's delay, so
//! that it compares with an unshaped move at the same delay.
//!
//! **Smoothing** at acceleration `a` and square-corner velocity `scv`, with
//! `d_i = T_i - c`: `offset_90 = sqrt 2 sum_{d_i >= 0} A_i (scv + a d_i / 2) d_i
//! / sum A`, `offset_180 = sum_i A_i a d_i^2 / 2 / sum A`, smoothing their
//! maximum. **max_accel** is the acceleration at which smoothing reaches
//! 0.12 mm: both offsets are affine in `a`, so it is solved in closed form
//! (the reference tool bisects to 1e-8 mm/s²; the two agree to that).

use std::f64::consts::PI;

use num_complex::Complex64;

use crate::sensitivity::{direction, Terms};
use crate::shaper::Shaper;
use crate::tune::Spectrum;

/// Damping ratios over which the remaining vibrations are pessimised.
pub const TEST_DAMPINGS: [f64; 3] = [0.075, 0.1, 0.15];
/// Highest bin frequency scored, Hz.
pub const MAX_FREQUENCY_HZ: f64 = 200.0;
/// The vibration threshold is the spectrum's maximum divided by this.
pub const THRESHOLD_DIVISOR: f64 = 20.0;
/// Acceleration at which smoothing is scored, mm/s².
pub const SCORING_ACCEL: f64 = 5000.0;
/// Square-corner velocity of the smoothing measure, mm/s.
pub const SQUARE_CORNER_VELOCITY: f64 = 5.0;
/// Smoothing that defines max_accel, mm.
pub const TARGET_SMOOTHING: f64 = 0.12;

/// Where the exponential clock of eq. 1 is set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clock {
    /// At the shaper's last impulse: the field's reference measure.
    LastImpulse,
    /// At the shaper's time centroid: the measure a late impulse cannot game.
    Centroid,
}

impl Clock {
    /// The clock time `t_ref` of `shaper` (seconds, like its times).
    pub fn time(self, shaper: &Shaper) -> f64 {
        match self {
            Clock::LastImpulse => shaper.duration(),
            Clock::Centroid => centroid(shaper),
        }
    }
}

/// The time centroid `sum A_i T_i / sum A`.
pub fn centroid(shaper: &Shaper) -> f64 {
    let weighted: f64 = shaper.impulses().iter().map(|i| i.amplitude * i.time).sum();
    weighted / shaper.amplitude_sum()
}

/// Why a spectrum cannot be scored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeasureError {
    /// `frequency_hz` and `psd` differ in length.
    #[error("the spectrum has {frequencies} frequencies but {values} PSD values")]
    Length {
        /// Number of frequencies.
        frequencies: usize,
        /// Number of PSD values.
        values: usize,
    },
    /// A frequency or PSD value is negative, NaN or infinite, or the
    /// frequencies do not strictly increase.
    #[error("spectrum bin {index} is invalid: frequencies must be finite, >= 0 and strictly increasing, PSD values finite and >= 0")]
    Bin {
        /// Position of the bin, from 0.
        index: usize,
    },
    /// No bin at or below 200 Hz, or every PSD value there is 0.
    #[error("the spectrum has no energy at or below {MAX_FREQUENCY_HZ} Hz")]
    NoEnergy,
    /// No spectrum was given.
    #[error("no spectrum to score")]
    NoDatasets,
    /// The shaper's amplitudes sum to zero or less.
    #[error("the shaper's amplitudes sum to {0}, not a positive number")]
    AmplitudeSum(f64),
}

/// One dataset prepared for scoring: the bins up to 200 Hz, the threshold
/// and the normaliser of the hinge sum.
#[derive(Debug, Clone, PartialEq)]
pub struct ScoredSpectrum {
    frequency_hz: Vec<f64>,
    psd: Vec<f64>,
    threshold: f64,
    excess: f64,
    /// `(thr / psd)^2` per bin (infinite where psd is 0).
    cut: Vec<f64>,
    /// The bins' pattern, when they repeat one ([`Periodic`]).
    periodic: Option<Periodic>,
}

/// Bins that repeat a pattern: bin `k = q p + j` is at `f_j + q D` (to
/// 1e-12 relative) for a period `p` of at most [`MAX_PERIOD`] bins. Evenly
/// spaced bins have `p = 1`; evenly spaced bins written with rounded
/// frequencies repeat too (Klipper writes multiples of 1.5625 Hz with one
/// decimal: every 8 bins, 12.5 Hz). The terms of eq. 1 then follow a
/// geometric recurrence in `q`, one exponential per impulse and pattern bin
/// instead of one per impulse and bin.
#[derive(Debug, Clone, PartialEq)]
struct Periodic {
    /// Angular frequencies of the first `p` bins.
    first: Vec<f64>,
    /// Angular step `2 pi D` from one period to the next.
    step: f64,
}

/// Longest pattern looked for, bins.
const MAX_PERIOD: usize = 16;

impl Periodic {
    fn of(f: &[f64]) -> Option<Self> {
        let n = f.len();
        let tol = 1e-12 * f.last()?.max(1.0);
        (1..=MAX_PERIOD.min(n.saturating_sub(1))).find_map(|p| {
            let d = f[p] - f[0];
            let fits = (0..n).all(|k| (f[k] - f[k % p] - (k / p) as f64 * d).abs() <= tol);
            (d > 0.0 && fits).then(|| Self {
                first: f[..p].iter().map(|&x| 2.0 * PI * x).collect(),
                step: 2.0 * PI * d,
            })
        })
    }
}

impl ScoredSpectrum {
    /// Validates `spectrum` and keeps its bins at or below 200 Hz.
    pub fn new(spectrum: &Spectrum) -> Result<Self, MeasureError> {
        let (f, p) = (&spectrum.frequency_hz, &spectrum.psd);
        if f.len() != p.len() {
            return Err(MeasureError::Length {
                frequencies: f.len(),
                values: p.len(),
            });
        }
        for i in 0..f.len() {
            let bad_order = i > 0 && f[i] <= f[i - 1];
            if !f[i].is_finite() || f[i] < 0.0 || !p[i].is_finite() || p[i] < 0.0 || bad_order {
                return Err(MeasureError::Bin { index: i });
            }
        }
        let keep = f.partition_point(|&x| x <= MAX_FREQUENCY_HZ);
        let (frequency_hz, psd) = (f[..keep].to_vec(), p[..keep].to_vec());
        let max = psd.iter().copied().fold(0.0, f64::max);
        if max <= 0.0 {
            return Err(MeasureError::NoEnergy);
        }
        let threshold = max / THRESHOLD_DIVISOR;
        let excess = psd.iter().map(|&v| (v - threshold).max(0.0)).sum();
        let cut = psd
            .iter()
            .map(|&p| {
                if p > 0.0 {
                    (threshold / p).powi(2)
                } else {
                    f64::INFINITY
                }
            })
            .collect();
        let periodic = Periodic::of(&frequency_hz);
        Ok(Self {
            frequency_hz,
            psd,
            threshold,
            excess,
            cut,
            periodic,
        })
    }

    /// Bin frequencies (Hz) that are scored.
    pub fn frequency_hz(&self) -> &[f64] {
        &self.frequency_hz
    }

    /// PSD at the scored bins.
    pub fn psd(&self) -> &[f64] {
        &self.psd
    }

    /// `max(psd) / 20`.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// `sum_f max(psd(f) - thr, 0)`, the hinge sum of an unshaped move.
    pub fn excess(&self) -> f64 {
        self.excess
    }

    /// `Q(f_k)` of eq. 1 (amplitudes as they are, the clock at `t_ref`) at
    /// every scored bin `k`, handed to `each(k, Q)`; in bin order unless the
    /// bins repeat a pattern ([`Periodic`]).
    fn each_residual(
        &self,
        shaper: &Shaper,
        zeta: f64,
        t_ref: f64,
        mut each: impl FnMut(usize, Complex64),
    ) {
        let Some(pattern) = &self.periodic else {
            let (times, amps) = (shaper.times(), shaper.amplitudes());
            for (k, &f) in self.frequency_hz.iter().enumerate() {
                each(
                    k,
                    Terms::new(&times, t_ref, 2.0 * PI * f, zeta).moment(&amps, 0),
                );
            }
            return;
        };
        // The terms of eq. 1: b_i = u t_i - zeta t_ref, e_i(w) = A_i exp(w b_i),
        // and from one period to the next e_i is multiplied by exp(step b_i).
        let u = direction(zeta);
        let b: Vec<Complex64> = shaper
            .impulses()
            .iter()
            .map(|i| u * i.time - zeta * t_ref)
            .collect();
        let r: Vec<Complex64> = b.iter().map(|&b| (b * pattern.step).exp()).collect();
        let mut e = vec![Complex64::new(0.0, 0.0); b.len()];
        let p = pattern.first.len();
        for (j, &w) in pattern.first.iter().enumerate() {
            for ((e, &b), i) in e.iter_mut().zip(&b).zip(shaper.impulses()) {
                *e = (b * w).exp() * i.amplitude;
            }
            for k in (j..self.psd.len()).step_by(p) {
                each(k, e.iter().sum());
                for (e, r) in e.iter_mut().zip(&r) {
                    *e *= r;
                }
            }
        }
    }

    /// `V(f, zeta)` of `shaper` at every scored bin (times in seconds).
    pub fn vibration_curve(&self, shaper: &Shaper, zeta: f64, clock: Clock) -> Vec<f64> {
        let sum = shaper.amplitude_sum();
        let mut out = vec![0.0; self.psd.len()];
        self.each_residual(shaper, zeta, clock.time(shaper), |k, q| {
            out[k] = q.norm() / sum;
        });
        out
    }

    /// Remaining vibrations at one damping: the hinge-sum ratio.
    pub fn remaining_at(&self, shaper: &Shaper, zeta: f64, clock: Clock) -> f64 {
        let sum = shaper.amplitude_sum();
        // A bin contributes only when |Q| psd / sum > thr, i.e. |Q|^2 >
        // cut sum^2: the square root is taken only for contributing bins.
        let mut shaped = 0.0;
        self.each_residual(shaper, zeta, clock.time(shaper), |k, q| {
            let q2 = q.norm_sqr();
            if q2 > self.cut[k] * sum * sum {
                shaped += q2.sqrt() / sum * self.psd[k] - self.threshold;
            }
        });
        shaped / self.excess
    }

    /// Remaining vibrations, worst case over [`TEST_DAMPINGS`].
    pub fn remaining(&self, shaper: &Shaper, clock: Clock) -> f64 {
        TEST_DAMPINGS
            .iter()
            .map(|&z| self.remaining_at(shaper, z, clock))
            .fold(0.0, f64::max)
    }

    /// `max_zeta V(f, zeta) psd(f)` at every scored bin: the spectrum left
    /// after the shaper, worst case over [`TEST_DAMPINGS`].
    pub fn shaped_psd(&self, shaper: &Shaper, clock: Clock) -> Vec<f64> {
        let mut worst = vec![0.0f64; self.psd.len()];
        for &z in &TEST_DAMPINGS {
            for (w, v) in worst.iter_mut().zip(self.vibration_curve(shaper, z, clock)) {
                *w = w.max(v);
            }
        }
        worst.iter().zip(&self.psd).map(|(v, p)| v * p).collect()
    }
}

/// Every dataset prepared for scoring; measures are the worst case over them.
#[derive(Debug, Clone, PartialEq)]
pub struct Scorer {
    datasets: Vec<ScoredSpectrum>,
    motion: Motion,
}

/// The move the smoothing measure assumes: its acceleration and
/// square-corner velocity (the reference's 5000 mm/s² and 5 mm/s by
/// default; `--accel`, `--scv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Acceleration, mm/s².
    pub accel: f64,
    /// Square-corner velocity, mm/s.
    pub scv: f64,
}

impl Default for Motion {
    fn default() -> Self {
        Self {
            accel: SCORING_ACCEL,
            scv: SQUARE_CORNER_VELOCITY,
        }
    }
}

impl Motion {
    /// [`smoothing`] at this motion, mm.
    pub fn smoothing(&self, shaper: &Shaper) -> f64 {
        smoothing(shaper, self.accel, self.scv)
    }

    /// [`max_accel`] at this square-corner velocity, mm/s².
    pub fn max_accel(&self, shaper: &Shaper) -> f64 {
        max_accel(shaper, self.scv)
    }

    /// The frequency (Hz) at which `shape`, its times given for 1 Hz and
    /// divided by the frequency, has smoothing `target` mm: both corner
    /// offsets are `p / f + q / f^2`, so each has a closed-form root, and
    /// the smoothing (their maximum) reaches `target` at the larger one.
    /// Above it the smoothing is lower.
    pub(crate) fn frequency_for_smoothing(&self, shape: &Shaper, target: f64) -> f64 {
        let (p90, q90, q180) = corner_offsets(shape, self.scv);
        let (q90, q180) = (q90 * self.accel, q180 * self.accel);
        let f90 = (p90 + (p90 * p90 + 4.0 * q90 * target).sqrt()) / (2.0 * target);
        f90.max((q180 / target).sqrt())
    }
}

impl Scorer {
    /// Prepares every dataset (at least one).
    pub fn new(datasets: &[Spectrum]) -> Result<Self, MeasureError> {
        if datasets.is_empty() {
            return Err(MeasureError::NoDatasets);
        }
        Ok(Self {
            datasets: datasets
                .iter()
                .map(ScoredSpectrum::new)
                .collect::<Result<_, _>>()?,
            motion: Motion::default(),
        })
    }

    /// The same scorer with smoothing measured at `motion`.
    pub fn with_motion(mut self, motion: Motion) -> Self {
        self.motion = motion;
        self
    }

    /// The motion smoothing is measured at.
    pub fn motion(&self) -> Motion {
        self.motion
    }

    /// The prepared datasets.
    pub fn datasets(&self) -> &[ScoredSpectrum] {
        &self.datasets
    }

    /// Remaining vibrations, worst case over dampings and datasets.
    pub fn remaining(&self, shaper: &Shaper, clock: Clock) -> f64 {
        self.datasets
            .iter()
            .map(|d| d.remaining(shaper, clock))
            .fold(0.0, f64::max)
    }

    /// All four measures of `shaper` (times in seconds).
    pub fn measure(&self, shaper: &Shaper) -> Result<Measures, MeasureError> {
        let sum = shaper.amplitude_sum();
        if sum.is_nan() || sum <= 0.0 {
            return Err(MeasureError::AmplitudeSum(sum));
        }
        Ok(Measures {
            vibrations: self.remaining(shaper, Clock::LastImpulse),
            vibrations_centroid: self.remaining(shaper, Clock::Centroid),
            smoothing_mm: self.motion.smoothing(shaper),
            max_accel_mm_s2: self.motion.max_accel(shaper),
        })
    }
}

/// The measures of one shaper on the user's data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measures {
    /// Remaining vibrations (fraction), the reference measure.
    pub vibrations: f64,
    /// Remaining vibrations (fraction) with the centroid clock, `V_c`.
    pub vibrations_centroid: f64,
    /// Smoothing at 5000 mm/s² and 5 mm/s, mm.
    pub smoothing_mm: f64,
    /// Acceleration at which smoothing reaches 0.12 mm, mm/s² (infinite for
    /// a shaper without spread, such as a single impulse).
    pub max_accel_mm_s2: f64,
}

/// The two corner offsets as affine functions of the acceleration:
/// `(p_90, q_90, q_180)` with `offset_90 = p_90 + q_90 a`, `offset_180 = q_180 a`.
fn corner_offsets(shaper: &Shaper, scv: f64) -> (f64, f64, f64) {
    let c = centroid(shaper);
    let sum = shaper.amplitude_sum();
    let (mut p90, mut q90, mut q180) = (0.0, 0.0, 0.0);
    for i in shaper.impulses() {
        let d = i.time - c;
        if d >= 0.0 {
            p90 += i.amplitude * scv * d;
            q90 += i.amplitude * 0.5 * d * d;
        }
        q180 += i.amplitude * 0.5 * d * d;
    }
    let root2 = 2f64.sqrt();
    (root2 * p90 / sum, root2 * q90 / sum, q180 / sum)
}

/// Klipper's two measures of what a shaper costs in print quality, as the
/// tune's candidates carry them: the corner smoothing at
/// [`SCORING_ACCEL`](Self::SCORING_ACCEL) and the acceleration at which
/// smoothing reaches [`TARGET_SMOOTHING`](Self::TARGET_SMOOTHING), both at
/// square-corner velocity [`SQUARE_CORNER_VELOCITY`](Self::SQUARE_CORNER_VELOCITY).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KlipperMeasures {
    /// Smoothing at the scoring acceleration, mm.
    pub smoothing_mm: f64,
    /// The acceleration at which smoothing reaches the target, mm/s² (0
    /// when the velocity term alone exceeds it, infinite when smoothing does
    /// not grow with acceleration).
    pub max_accel_mm_s2: f64,
}

impl KlipperMeasures {
    /// Acceleration at which smoothing is scored, mm/s².
    pub const SCORING_ACCEL: f64 = SCORING_ACCEL;
    /// Square-corner velocity of both measures, mm/s.
    pub const SQUARE_CORNER_VELOCITY: f64 = SQUARE_CORNER_VELOCITY;
    /// Smoothing that defines max_accel, mm.
    pub const TARGET_SMOOTHING: f64 = TARGET_SMOOTHING;

    /// Both measures of `shaper` (times in seconds).
    pub fn of(shaper: &Shaper) -> Self {
        Self {
            smoothing_mm: smoothing(shaper, SCORING_ACCEL, SQUARE_CORNER_VELOCITY),
            max_accel_mm_s2: max_accel(shaper, SQUARE_CORNER_VELOCITY),
        }
    }
}

/// Smoothing (mm) at acceleration `accel` (mm/s²) and square-corner velocity
/// `scv` (mm/s): the larger of the 90° and 180° corner offsets.
pub fn smoothing(shaper: &Shaper, accel: f64, scv: f64) -> f64 {
    let (p90, q90, q180) = corner_offsets(shaper, scv);
    (p90 + q90 * accel).max(q180 * accel)
}

/// The acceleration (mm/s²) at which [`smoothing`] reaches
/// [`TARGET_SMOOTHING`]: 0 when the velocity term alone exceeds it, infinite
/// when smoothing does not grow with acceleration.
pub fn max_accel(shaper: &Shaper, scv: f64) -> f64 {
    let (p90, q90, q180) = corner_offsets(shaper, scv);
    if p90 > TARGET_SMOOTHING {
        return 0.0;
    }
    // Smoothing is the maximum of two increasing affine functions: it reaches
    // the target where the first of them does.
    [(p90, q90), (0.0, q180)]
        .iter()
        .filter(|(_, q)| *q > 0.0)
        .map(|(p, q)| (TARGET_SMOOTHING - p) / q)
        .fold(f64::INFINITY, f64::min)
}

/// `V(f, zeta)` of eq. 1 (divided by the amplitude sum) of `shaper` at one
/// frequency `f` in Hz, with its clock at `clock`.
pub fn vibration(shaper: &Shaper, frequency_hz: f64, zeta: f64, clock: Clock) -> f64 {
    Terms::new(
        &shaper.times(),
        clock.time(shaper),
        2.0 * PI * frequency_hz,
        zeta,
    )
    .moment(&shaper.amplitudes(), 0)
    .norm()
        / shaper.amplitude_sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::firmware::klipper::FixedFamily;

    #[test]
    fn frequency_for_smoothing_is_where_the_smoothing_is_the_target() {
        let motions = [(5000.0, 5.0), (500.0, 50.0), (20000.0, 0.0)];
        for family in FixedFamily::ALL {
            let shape = family.shaper(1.0, 0.1).unwrap();
            for (accel, scv) in motions {
                let motion = Motion { accel, scv };
                for target in [0.02, 0.1, 0.4] {
                    let f = motion.frequency_for_smoothing(&shape, target);
                    let at = |f: f64| motion.smoothing(&shape.time_scaled(1.0 / f).unwrap());
                    assert!(
                        (at(f) / target - 1.0).abs() < 1e-12,
                        "{family} {accel} {scv}"
                    );
                    assert!(at(0.99 * f) > target && at(1.01 * f) < target);
                }
            }
        }
    }
}
