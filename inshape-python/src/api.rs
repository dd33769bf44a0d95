//! The module's functions: each converts its arguments, calls the library
//! (long solves through [`crate::run::interruptible`]) and converts back.

use std::f64::consts::PI;

use numpy::PyArray1;
use pyo3::prelude::*;

use inshape::builtin::{self as named, BuiltinRequest, Family, PublishedFit};
use inshape::kernel::{Kernel, UniformGrid};
use inshape::sensitivity::{self, Curve};
use inshape::shaper::Shaper;
use inshape::{Error, RunOptions};

use crate::arrays::{vector, with_vector};
use crate::design::{PyCertificate, PyDesign, PyInsensitivity};
use crate::errors::{to_py, type_error, value_error};
use crate::run::interruptible;
use crate::source::spec_from;

/// Design options from a timeout in seconds (`None`: the CLI's default, 120 s).
pub fn options(py: Python<'_>, timeout: Option<f64>) -> PyResult<RunOptions> {
    RunOptions::with_timeout_seconds(timeout).map_err(|e| to_py(py, e))
}

fn design_result(
    py: Python<'_>,
    result: Result<inshape::Design, Error>,
    spec: inshape::spec::Spec,
) -> PyResult<PyDesign> {
    result
        .map(|d| PyDesign::with_spec(d, spec))
        .map_err(|e| to_py(py, e))
}

/// Designs and certifies the shaper a spec asks for.
///
/// `spec` is TOML text (str), a `pathlib.Path` to a spec file, or a dict
/// with the spec's keys (the TOML tables as nested dicts, arrays of tables
/// as lists of dicts). Raises `SpecError` for an invalid spec, `SolveError`
/// or `TimeoutError` when no shaper is found (in `timeout` seconds, default
/// 120), and `NotCertified` (carrying `.design`) when the shaper fails its
/// certificate. The GIL is released while solving; Ctrl-C interrupts.
///
/// >>> import inshape
/// >>> d = inshape.design({"mode": [{"frequency": 50.0, "damping": 0.1}],
/// ...                     "curve": {"humps": 2, "limit": 0.05}})
/// >>> len(d), d.certificate.passed
/// (4, True)
#[pyfunction]
#[pyo3(signature = (spec, *, timeout = None))]
pub fn design(py: Python<'_>, spec: &Bound<'_, PyAny>, timeout: Option<f64>) -> PyResult<PyDesign> {
    let spec = spec_from(py, spec)?;
    let options = options(py, timeout)?;
    let designed = spec.clone();
    let result = interruptible(py, move |cancel| {
        inshape::design_with(&designed, &options.with_cancel_flag(cancel))
    })?;
    design_result(py, result, spec)
}

/// A built-in family at `frequency` Hz and `damping`, as
/// `inshape design --builtin NAME`: "zv", "zvd", "zvdd", "zvddd", "mzv",
/// "ei", "ei2", "ei3". `humps` (for "ei") and `limit` (the EI family's V,
/// default 0.05) only where the family takes them; `fit="paper"` gives
/// Table 1's fit instead of the exact shaper (ei2, ei3).
///
/// >>> import inshape
/// >>> inshape.builtin("zvd", 10.0).amplitudes.tolist()
/// [0.25, 0.5, 0.25]
#[pyfunction]
#[pyo3(signature = (name, frequency, damping = 0.0, *, humps = None, limit = None, fit = None, timeout = None))]
#[allow(clippy::too_many_arguments)]
pub fn builtin(
    py: Python<'_>,
    name: &str,
    frequency: f64,
    damping: f64,
    humps: Option<u32>,
    limit: Option<f64>,
    fit: Option<&str>,
    timeout: Option<f64>,
) -> PyResult<PyDesign> {
    let family: Family = name.parse().map_err(|e| to_py(py, e))?;
    let fit = match fit {
        None => None,
        Some("paper") => Some(PublishedFit::Paper),
        Some(other) => {
            return Err(value_error(format!(
                "fit must be None or \"paper\", not {other:?}"
            )))
        }
    };
    let mut request = BuiltinRequest::new(family, frequency).with_damping(damping);
    request.limit = limit;
    request.humps = humps;
    request.fit = fit;
    let resolved = request.resolve().map_err(|e| to_py(py, e))?;
    let spec = resolved.spec(frequency, damping, limit);
    let options = options(py, timeout)?;
    let result = interruptible(py, move |cancel| {
        named::builtin_with(&request, options.with_cancel_flag(cancel))
    })?;
    design_result(py, result, spec)
}

/// A validated shaper from times (seconds) and amplitudes.
fn shaper_from(
    py: Python<'_>,
    times: &Bound<'_, PyAny>,
    amplitudes: &Bound<'_, PyAny>,
) -> PyResult<Shaper> {
    let t = vector(py, times, "times")?;
    let a = vector(py, amplitudes, "amplitudes")?;
    if t.len() != a.len() {
        return Err(value_error(format!(
            "times and amplitudes differ in length ({} and {})",
            t.len(),
            a.len()
        )));
    }
    Shaper::from_parts(&t, &a).map_err(|e| to_py(py, e))
}

fn damping_ratio(zeta: f64) -> PyResult<f64> {
    if zeta.is_finite() && (0.0..1.0).contains(&zeta) {
        Ok(zeta)
    } else {
        Err(value_error(format!(
            "damping must be in [0, 1), not {zeta}"
        )))
    }
}

/// Percentage vibration V of eq. 1 (Singhose, Porter & Singer) at every
/// frequency (Hz) of a 1-D array, for a mode of damping ratio `damping`:
/// the residual vibration with the shaper over that of a unit impulse.
///
/// Evenly spaced ascending frequencies (`numpy.linspace`, `numpy.arange`)
/// are evaluated by the uniform-grid kernel, many times faster than one
/// evaluation per frequency.
///
/// Call it as `vibration(times, amplitudes, frequencies, damping=0.0)`
/// (times in seconds, the first 0) or `vibration(design, frequencies,
/// damping=design.damping)`.
///
/// >>> import inshape
/// >>> float(inshape.vibration([0.0, 0.01], [0.5, 0.5], [50.0])[0]) < 1e-12
/// True
#[pyfunction]
#[pyo3(signature = (times, amplitudes = None, frequencies = None, damping = None))]
pub fn vibration<'py>(
    py: Python<'py>,
    times: &Bound<'py, PyAny>,
    amplitudes: Option<&Bound<'py, PyAny>>,
    frequencies: Option<&Bound<'py, PyAny>>,
    damping: Option<f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (shaper, frequencies, zeta) = if let Ok(design) = times.cast::<PyDesign>() {
        let design = &design.get().inner;
        let frequencies = match (amplitudes, frequencies) {
            (Some(f), None) | (None, Some(f)) => f,
            _ => {
                return Err(type_error(
                    "vibration(design, frequencies, damping=None) takes one frequency array",
                ))
            }
        };
        (
            design.shaper.clone(),
            frequencies,
            damping.unwrap_or(design.damping),
        )
    } else {
        let (Some(amplitudes), Some(frequencies)) = (amplitudes, frequencies) else {
            return Err(type_error(
                "vibration needs times, amplitudes and frequencies (or a Design and frequencies)",
            ));
        };
        (
            shaper_from(py, times, amplitudes)?,
            frequencies,
            damping.unwrap_or(0.0),
        )
    };
    let zeta = damping_ratio(zeta)?;
    // Evenly spaced frequencies are a grid: only its ends and length cross over.
    let frequencies = with_vector(py, frequencies, "frequencies", |hz| match uniform(hz) {
        Some(grid) => Frequencies::Uniform(grid),
        None => Frequencies::Scattered(hz.to_vec()),
    })?;
    let v = py.detach(move || match frequencies {
        Frequencies::Uniform(grid) => {
            let mut out = vec![0.0; grid.len];
            Kernel::with_impulses(
                &shaper.times(),
                &shaper.amplitudes(),
                shaper.duration(),
                zeta,
            )
            .vibration(grid, &mut out);
            out
        }
        Frequencies::Scattered(hz) => hz
            .iter()
            .map(|f| sensitivity::vibration(&shaper, 2.0 * PI * f, zeta))
            .collect(),
    });
    Ok(PyArray1::from_vec(py, v))
}

/// Where to evaluate: a uniform grid of angular frequencies, or any frequencies in Hz.
enum Frequencies {
    Uniform(UniformGrid),
    Scattered(Vec<f64>),
}

/// The grid (angular frequencies) when the frequencies (Hz) ascend evenly
/// from 0 or above, to rounding (as `numpy.linspace` and `numpy.arange` make
/// them): the uniform-grid kernel evaluates those with one transcendental per
/// impulse per block of points instead of per point. Shorter arrays than a
/// block gain nothing from it.
fn uniform(hz: &[f64]) -> Option<UniformGrid> {
    let n = hz.len();
    if n < Kernel::BLOCK {
        return None;
    }
    let (first, last) = (hz[0], hz[n - 1]);
    let step = (last - first) / (n - 1) as f64;
    // A few roundings of the largest frequency: what evaluating there
    // instead changes in V is far below the kernel's own error.
    let slack = 8.0 * f64::EPSILON * last.abs().max(first.abs());
    let even = hz
        .iter()
        .enumerate()
        .all(|(k, &f)| (f - (first + k as f64 * step)).abs() <= slack);
    (first >= 0.0 && step > 0.0 && even)
        .then(|| UniformGrid::new(2.0 * PI * first, 2.0 * PI * step, n))
}

/// Insensitivity I(limit) of a design: the contiguous band of normalised
/// frequency (over `design.frequency`) around 1 where V <= `limit`.
///
/// >>> import inshape
/// >>> i = inshape.insensitivity(inshape.builtin("ei", 50.0), 0.05)
/// >>> round(i.low, 3), round(i.high, 3)
/// (0.8, 1.2)
#[pyfunction]
#[pyo3(signature = (design, limit = 0.05))]
pub fn insensitivity(design: &PyDesign, limit: f64) -> PyResult<PyInsensitivity> {
    if !(limit.is_finite() && limit > 0.0 && limit < 1.0) {
        return Err(value_error(format!("limit must be in (0, 1), not {limit}")));
    }
    let d = &design.inner;
    let curve = Curve::new(&d.shaper_in_periods(), 2.0 * PI, d.damping);
    Ok(PyInsensitivity::from(&curve.insensitivity(limit)))
}

/// Holds any shaper (times in seconds, e.g. a firmware's) to a spec, as
/// `inshape check SPEC --shaper FILE`: V <= limit between the outermost zeros
/// of the spec's own design, every pinned residual, every band. Amplitudes
/// not summing to 1 are divided by their sum (with a warning).
///
/// >>> import inshape
/// >>> spec = {"mode": [{"frequency": 50.0}], "curve": {"derivatives": 0}}
/// >>> inshape.check(spec, [0.0, 0.01], [0.5, 0.5]).passed
/// True
#[pyfunction]
#[pyo3(signature = (spec, times, amplitudes, *, timeout = None))]
pub fn check(
    py: Python<'_>,
    spec: &Bound<'_, PyAny>,
    times: &Bound<'_, PyAny>,
    amplitudes: &Bound<'_, PyAny>,
    timeout: Option<f64>,
) -> PyResult<PyCertificate> {
    let spec = spec_from(py, spec)?;
    let mut shaper = shaper_from(py, times, amplitudes)?;
    let sum = shaper.amplitude_sum();
    if (sum - 1.0).abs() > 1e-9 {
        shaper = shaper
            .normalized()
            .map_err(|e| value_error(e.to_string()))?;
        let warnings = py.import("warnings")?;
        warnings.call_method1(
            "warn",
            (format!(
                "the amplitudes sum to {sum}, not 1; checking them divided by their sum"
            ),),
        )?;
    }
    let f0 = spec.reference().frequency;
    let options = options(py, timeout)?;
    let certificate = interruptible(py, move |cancel| {
        inshape::certify_shaper(&spec, &shaper, &options.with_cancel_flag(cancel))
    })?
    .map_err(|e| to_py(py, e))?;
    Ok(PyCertificate::new(certificate, f0))
}
