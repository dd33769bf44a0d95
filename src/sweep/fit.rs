//! Least-squares polynomial fits of a sweep in the damping ratio, measured
//! at every row and midpoint.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::request::{usage, Sweep, SweepRow};
use std::f64::consts::PI;

use crate::error::Error;
use crate::sensitivity::Curve;
use crate::shaper::Shaper;

impl Sweep {
    /// Fits every time and amplitude of the rows with a polynomial of
    /// `degree` in the damping, measured at every row and every midpoint
    /// the sweep solved ([`SweepRequest::midpoints`](super::SweepRequest::midpoints)).
    pub fn fit(&self, degree: usize) -> Result<Fit, Error> {
        fit(self, degree)
    }
}

/// A polynomial fit of a sweep, with its measured errors.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fit {
    /// Polynomial degree in the damping ratio.
    pub degree: usize,
    /// Coefficients `M0, M1, ...` (ascending powers of zeta).
    pub coefficients: FitCoefficients,
    /// Largest |fitted - exact| amplitude over the checked dampings.
    pub max_amplitude_error: f64,
    /// Largest |fitted - exact| time over the checked dampings, periods.
    pub max_time_error: f64,
    /// Largest `V - limit` of the fitted shaper over the checked dampings, in
    /// the exact member's certificate region (negative: below the limit;
    /// `None` for families without a limit).
    pub max_hump_excess: Option<f64>,
    /// Every checked damping (rows and midpoints) with its errors.
    pub checked: Vec<FitCheck>,
}

/// Fit coefficients, one row per impulse time (t2..tn) and amplitude (A1..An).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitCoefficients {
    /// `t_i = sum_k times[i-2][k] zeta^k` (periods), for i = 2..n.
    pub times: Vec<Vec<f64>>,
    /// `A_i = sum_k amplitudes[i-1][k] zeta^k`, for i = 1..n.
    pub amplitudes: Vec<Vec<f64>>,
}

/// The fit's errors at one damping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FitCheck {
    /// Damping ratio.
    pub damping: f64,
    /// Whether this damping is a sweep row (false: a midpoint).
    pub row: bool,
    /// Largest amplitude error.
    pub amplitude_error: f64,
    /// Largest time error, periods.
    pub time_error: f64,
    /// Worst `V - limit` of the fitted shaper in the exact region.
    pub hump_excess: Option<f64>,
}

impl FitCoefficients {
    /// The fitted (raw, unnormalised) times and amplitudes at `damping`.
    pub fn evaluate(&self, damping: f64) -> (Vec<f64>, Vec<f64>) {
        let poly = |c: &Vec<f64>| c.iter().rev().fold(0.0, |acc, m| acc * damping + m);
        let times = std::iter::once(0.0)
            .chain(self.times.iter().map(poly))
            .collect();
        (times, self.amplitudes.iter().map(poly).collect())
    }

    /// The fitted shaper at `damping`, amplitudes divided by their sum.
    pub fn shaper(&self, damping: f64) -> Result<Shaper, Error> {
        let (t, a) = self.evaluate(damping);
        let s = Shaper::from_parts(&t, &a)
            .and_then(|s| s.normalized())
            .map_err(|e| {
                usage(
                    format!("the fitted shaper at damping {damping} is not a shaper: {e}"),
                    "use a higher `fit` degree or a finer `damping` step",
                )
            })?;
        Ok(s)
    }
}

/// Least-squares polynomial `coefficients` of `degree` through `(x, y)`.
fn polyfit(x: &[f64], y: &[f64], degree: usize) -> Vec<f64> {
    let a = DMatrix::from_fn(x.len(), degree + 1, |i, k| x[i].powi(k as i32));
    let b = DVector::from_column_slice(y);
    // SVD least squares: well-posed for distinct dampings and degree < rows.
    a.svd(true, true)
        .solve(&b, 1e-14)
        .map(|c| c.iter().copied().collect())
        .unwrap_or_else(|_| vec![f64::NAN; degree + 1])
}

/// Fits every time and amplitude of the sweep's rows with a polynomial of
/// `degree` in the damping, and measures the fit at every row and every
/// midpoint the sweep solved ([`SweepRequest::midpoints`](super::SweepRequest::midpoints)).
pub(crate) fn fit(sweep: &Sweep, degree: usize) -> Result<Fit, Error> {
    let rows = &sweep.rows;
    if degree > 12 {
        return Err(usage(
            format!("`fit` = {degree} is too high a degree"),
            "use a degree up to 12 (Table 1 uses 3)",
        ));
    }
    if rows.len() <= degree {
        return Err(usage(
            format!(
                "a degree-{degree} fit needs at least {} dampings, the sweep has {}",
                degree + 1,
                rows.len()
            ),
            "use a finer `damping` step or a lower `fit` degree",
        ));
    }
    let n = rows[0].shaper.len();
    if rows.iter().any(|r| r.shaper.len() != n) {
        return Err(usage(
            "the members have different impulse counts; a fit needs one layout".into(),
            "sweep a single family",
        ));
    }
    let z: Vec<f64> = rows.iter().map(|r| r.damping).collect();
    let column =
        |f: &dyn Fn(&Shaper) -> f64| -> Vec<f64> { rows.iter().map(|r| f(&r.shaper)).collect() };
    let coefficients = FitCoefficients {
        times: (1..n)
            .map(|i| polyfit(&z, &column(&|s: &Shaper| s.times()[i]), degree))
            .collect(),
        amplitudes: (0..n)
            .map(|i| polyfit(&z, &column(&|s: &Shaper| s.amplitudes()[i]), degree))
            .collect(),
    };
    if coefficients
        .times
        .iter()
        .chain(&coefficients.amplitudes)
        .flatten()
        .any(|c| !c.is_finite())
    {
        return Err(usage(
            "the fit is singular".into(),
            "use distinct dampings and a lower degree",
        ));
    }
    // Each member's check is independent: in parallel, collected in order.
    use rayon::prelude::*;
    let members: Vec<(&SweepRow, bool)> = rows
        .iter()
        .map(|r| (r, true))
        .chain(sweep.midpoints.iter().map(|r| (r, false)))
        .collect();
    let mut checked = members
        .par_iter()
        .map(|&(row, is_row)| {
            let (t, a) = coefficients.evaluate(row.damping);
            let max_diff = |x: &[f64], y: Vec<f64>| {
                x.iter()
                    .zip(y)
                    .map(|(p, q)| (p - q).abs())
                    .fold(0.0, f64::max)
            };
            let fitted = coefficients.shaper(row.damping)?;
            // Over the exact member's region: between the outermost zeros
            // its certificate found.
            let hump_excess = sweep.limit.map(|limit| {
                row.certificate.curve.first().map_or(f64::NAN, |r| {
                    let [lo, hi] = r.region;
                    Curve::new(&fitted, 2.0 * PI, row.damping).max_on(lo, hi).1 - limit
                })
            });
            Ok(FitCheck {
                damping: row.damping,
                row: is_row,
                amplitude_error: max_diff(&a, row.shaper.amplitudes()),
                time_error: max_diff(&t, row.shaper.times()),
                hump_excess,
            })
        })
        .collect::<Vec<Result<FitCheck, Error>>>()
        // The first failure in order, whichever thread met it first.
        .into_iter()
        .collect::<Result<Vec<FitCheck>, Error>>()?;
    checked.sort_by(|a, b| a.damping.total_cmp(&b.damping));
    let max =
        |f: &dyn Fn(&FitCheck) -> f64| checked.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
    Ok(Fit {
        degree,
        max_amplitude_error: max(&|c| c.amplitude_error),
        max_time_error: max(&|c| c.time_error),
        max_hump_excess: sweep
            .limit
            .map(|_| max(&|c| c.hump_excess.unwrap_or(f64::NEG_INFINITY))),
        coefficients,
        checked,
    })
}
