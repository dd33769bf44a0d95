//! Shapers for a fixed-rate control loop: impulse times on the loop's sample
//! grid (integer sample delays) and amplitudes as fixed-point coefficients.
//!
//! A `[curve]` cannot keep its zeros with times fixed on a grid, so a curve
//! request (or a built-in family's spec) on a sample grid is designed as its
//! equivalent band on that grid (see [`crate::design_with`]); a band spec
//! keeps its bands and takes the sample period as its grid step. The
//! quantised coefficients are then certified again against the same spec:
//! rounding to Q15 or Q31 moves the curve, and what it costs is measured,
//! never assumed.
//!
//! ```
//! use inshape::sampled::{on_sample_grid, quantise};
//! use inshape::{spec::Spec, RunOptions};
//! let spec: Spec = "[[mode]]\nfrequency = 40.0\n\n[[band]]\nratio = [0.8, 1.2]\nlimit = 0.05\n"
//!     .parse()
//!     .unwrap();
//! let (gridded, _notes) = on_sample_grid(&spec, 1000.0).unwrap();
//! let design = inshape::design(&gridded).unwrap();
//! let q = quantise(&design, &gridded, 1000.0, &RunOptions::default()).unwrap();
//! // Every delay is a whole number of 1 ms samples.
//! for (d, t) in q.delays.iter().zip(design.shaper.times()) {
//!     assert_eq!(*d as f64, (t * 1000.0).round());
//! }
//! ```

use crate::certify::Certificate;
use crate::error::Error;
use crate::outcome::Design;
use crate::pipeline::certify_shaper;
use crate::shaper::Shaper;
use crate::solve::RunOptions;
use crate::spec::{number, Grid, Length, Spec, MAX_GRID_POINTS};

/// Highest accepted sample rate, Hz (a 10 MHz loop; any real controller is slower).
pub(crate) const MAX_SAMPLE_RATE: f64 = 1e7;

/// Scale of Q15 coefficients: `a` is stored as `round(a * 2^15)`.
pub(crate) const Q15_SCALE: f64 = 32768.0;
/// Scale of Q31 coefficients: `a` is stored as `round(a * 2^31)`.
pub(crate) const Q31_SCALE: f64 = 2147483648.0;

/// How far (in samples) a designed time may sit from the grid and still be
/// on it (the band solver's times are grid multiples up to rounding).
const ON_GRID: f64 = 1e-6;

/// A design quantised for a loop of `sample_rate` Hz.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantised {
    /// The loop's sample rate, Hz.
    pub sample_rate: f64,
    /// Impulse delays in samples: `round(t * sample_rate)`.
    pub delays: Vec<u64>,
    /// The designed amplitudes (double precision).
    pub amplitudes: Vec<f64>,
    /// One fixed-point rendering per format.
    pub q15: FixedPoint<i16>,
    /// See `q15`.
    pub q31: FixedPoint<i32>,
}

/// Coefficients in one fixed-point format and what they do.
#[derive(Debug, Clone, PartialEq)]
pub struct FixedPoint<T> {
    /// `round(a * scale)`, saturated to the format's range.
    pub coefficients: Vec<T>,
    /// How many coefficients saturated (an amplitude at or beyond +-1).
    pub saturated: usize,
    /// The coefficients' sum over the scale: the filter's gain at rest
    /// (1 for the designed amplitudes).
    pub gain: f64,
    /// The quantised shaper (delays over the sample rate, coefficients over
    /// the scale, unnormalised as the firmware runs it) held to the spec.
    pub certificate: Certificate,
}

/// The spec with the sample period as its grid step (`[grid]
/// step_seconds = 1 / sample_rate`, the spec's own `max_duration` or the
/// default), and notes on what changed.
pub fn on_sample_grid(spec: &Spec, sample_rate: f64) -> Result<(Spec, Vec<String>), Error> {
    if !(sample_rate.is_finite() && sample_rate > 0.0 && sample_rate <= MAX_SAMPLE_RATE) {
        return Err(Error::Usage {
            message: format!(
                "`sample_rate` = {} is not a rate in (0, {MAX_SAMPLE_RATE:e}] Hz",
                number(sample_rate)
            ),
            help: "give the control loop's rate in Hz, e.g. `sample_rate` = 1000".into(),
        });
    }
    let step = Length::Seconds(1.0 / sample_rate);
    let mut notes = Vec::new();
    let mut gridded = spec.clone();
    let grid = match spec.grid {
        Some(g) => {
            if g.step != step {
                notes.push(format!(
                    "the spec's [grid] step is replaced by the sample period 1/{sample_rate} s"
                ));
            }
            Grid { step, ..g }
        }
        None => Grid {
            step,
            ..Grid::default()
        },
    };
    // Said here, about the rate the user gave, rather than by the spec's
    // validation about a `[grid] step_seconds` the user never wrote.
    let f0 = spec.reference().frequency;
    let longest = grid.max_duration.periods(f0);
    let points = (longest / grid.step.periods(f0) + 1e-9).floor();
    if points > MAX_GRID_POINTS {
        return Err(Error::Usage {
            message: format!(
                "`sample_rate` = {} Hz is too fine for this spec: up to its longest duration ({} periods of the {} Hz mode) the sample grid has {points:.0} points, more than {MAX_GRID_POINTS}",
                number(sample_rate),
                number(longest),
                number(f0)
            ),
            help: format!(
                "give `sample_rate` = {} or less (a faster loop can run the shaper designed for a slower rate), or a shorter [grid] max_duration",
                (MAX_GRID_POINTS * f0 / longest).floor()
            ),
        });
    }
    gridded.grid = Some(grid);
    Ok((gridded, notes))
}

/// Rounds `design` (made on the sample grid of `spec`, see
/// [`on_sample_grid`]) to integer delays and Q15/Q31 coefficients and
/// certifies each quantised shaper against `spec`.
///
/// An `Err` means a time is not on the sample grid (the design was not made
/// for this rate), or the spec cannot be judged ([`certify_shaper`]).
pub fn quantise(
    design: &Design,
    spec: &Spec,
    sample_rate: f64,
    options: &RunOptions,
) -> Result<Quantised, Error> {
    let mut delays = Vec::with_capacity(design.shaper.len());
    for (k, t) in design.shaper.times().into_iter().enumerate() {
        let samples = t * sample_rate;
        if (samples - samples.round()).abs() > ON_GRID || samples > u32::MAX as f64 {
            return Err(Error::Usage {
                message: format!(
                    "impulse {} at {t} s is not on the grid of `sample_rate` = {sample_rate} Hz ({samples} samples)",
                    k + 1
                ),
                help: "design the shaper on the sample grid first (a [grid] with step_seconds = 1 / sample_rate)"
                    .into(),
            });
        }
        delays.push(samples.round() as u64);
    }
    let amplitudes = design.shaper.amplitudes();
    let times: Vec<f64> = delays.iter().map(|&d| d as f64 / sample_rate).collect();
    let q15 = fixed_point(&amplitudes, Q15_SCALE, i16::MIN, i16::MAX, |q| q as i16);
    let q31 = fixed_point(&amplitudes, Q31_SCALE, i32::MIN, i32::MAX, |q| q as i32);
    let certified = |coefficients: &[f64], scale: f64| -> Result<Certificate, Error> {
        let a: Vec<f64> = coefficients.iter().map(|&q| q / scale).collect();
        let shaper = Shaper::from_parts(&times, &a)?;
        certify_shaper(spec, &shaper, options)
    };
    Ok(Quantised {
        sample_rate,
        q15: FixedPoint {
            certificate: certified(&q15.0, Q15_SCALE)?,
            gain: q15.0.iter().sum::<f64>() / Q15_SCALE,
            coefficients: q15.1,
            saturated: q15.2,
        },
        q31: FixedPoint {
            certificate: certified(&q31.0, Q31_SCALE)?,
            gain: q31.0.iter().sum::<f64>() / Q31_SCALE,
            coefficients: q31.1,
            saturated: q31.2,
        },
        delays,
        amplitudes,
    })
}

/// `round(a * scale)` saturated to `[min, max]`: the values as f64, as the
/// integer type, and the saturation count.
fn fixed_point<T: Copy + Into<i64>>(
    amplitudes: &[f64],
    scale: f64,
    min: T,
    max: T,
    cast: impl Fn(i64) -> T,
) -> (Vec<f64>, Vec<T>, usize) {
    let (lo, hi) = (min.into() as f64, max.into() as f64);
    let mut saturated = 0;
    let values: Vec<f64> = amplitudes
        .iter()
        .map(|&a| {
            let q = (a * scale).round();
            if q < lo || q > hi {
                saturated += 1;
            }
            q.clamp(lo, hi)
        })
        .collect();
    let ints = values.iter().map(|&q| cast(q as i64)).collect();
    (values, ints, saturated)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_point_rounds_and_saturates() {
        let (v, q, sat) = fixed_point(
            &[0.5, -1.5, 1.0, 1e-6],
            Q15_SCALE,
            i16::MIN,
            i16::MAX,
            |q| q as i16,
        );
        assert_eq!(q, vec![16384, -32768, 32767, 0]);
        assert_eq!(v, vec![16384.0, -32768.0, 32767.0, 0.0]);
        assert_eq!(sat, 2);
    }
}
