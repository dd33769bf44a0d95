//! Families over a damping range (`inshape sweep`) and mass-spring
//! simulations (`inshape simulate`), returned as NumPy arrays.

use std::f64::consts::PI;

use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use inshape::builtin::{BuiltinRequest, Family};
use inshape::sim::{self, Command, Hold};
use inshape::sweep::{self as family_sweep, SweepRequest};
use inshape::Error;

use crate::api::options;
use crate::arrays::{array, finite, vector};
use crate::design::PyDesign;
use crate::errors::{integer, optional_real, py_float, text, to_py, type_error, usage_error};
use crate::run::interruptible;

/// A built-in family solved over dampings (times in periods of the undamped
/// mode, T = 1/f), with an optional polynomial fit.
#[pyclass(frozen, name = "Sweep", module = "inshape")]
pub struct PySweep {
    /// Family name, e.g. "ei2".
    #[pyo3(get)]
    family: String,
    /// The EI family's limit V (None for the ZV family and MZV).
    #[pyo3(get)]
    limit: Option<f64>,
    /// Damping ratios of the solved rows, shape (n,).
    #[pyo3(get)]
    dampings: Py<PyArray1<f64>>,
    /// Impulse times in periods, shape (n, impulses).
    #[pyo3(get)]
    times: Py<PyArray2<f64>>,
    /// Amplitudes, shape (n, impulses).
    #[pyo3(get)]
    amplitudes: Py<PyArray2<f64>>,
    /// Whether each row passed its certificate, shape (n,).
    #[pyo3(get)]
    passed: Py<PyArray1<bool>>,
    /// Each row's largest certificate violation, shape (n,).
    #[pyo3(get)]
    max_excess: Py<PyArray1<f64>>,
    /// Why the sweep stopped before the last damping (None: it did not).
    #[pyo3(get)]
    stopped: Option<String>,
    /// The fit (None unless `fit=DEGREE` was given).
    #[pyo3(get)]
    fit: Option<Py<PyFit>>,
}

/// A least-squares polynomial in the damping ratio for every impulse time and
/// amplitude (Table 1's form), with its measured errors. Coefficients are in
/// ascending powers, `M0 + M1 zeta + M2 zeta^2 + ...` (the order of
/// `numpy.polynomial.polynomial.polyval`; `numpy.polyval` reads descending
/// powers and gives something else). Fits compare equal when every field
/// is equal, pickle, and `to_dict()` gives the `fit` object of
/// `inshape sweep --format json` without its per-damping `checked` list.
///
/// >>> import numpy as np, inshape
/// >>> from numpy.polynomial import polynomial as P
/// >>> s = inshape.sweep("ei2", np.linspace(0.0, 0.2, 11), fit=3)
/// >>> t2 = P.polyval(0.2, s.fit.time_coefficients[0])  # t2 at zeta = 0.2, periods
/// >>> bool(abs(t2 - s.times[-1, 1]) <= s.fit.max_time_error)
/// True
/// >>> s.fit.to_dict()["powers"]
/// 'ascending'
#[pyclass(frozen, eq, name = "Fit", module = "inshape")]
#[derive(Clone, PartialEq)]
pub struct PyFit {
    /// Polynomial degree.
    #[pyo3(get)]
    degree: usize,
    times: Vec<Vec<f64>>,
    amplitudes: Vec<Vec<f64>>,
    /// Largest |fitted - exact| amplitude over rows and midpoints.
    #[pyo3(get)]
    max_amplitude_error: f64,
    /// Largest |fitted - exact| time, periods.
    #[pyo3(get)]
    max_time_error: f64,
    /// Largest V - limit of the fitted shaper in the exact region (None without a limit).
    #[pyo3(get)]
    max_hump_excess: Option<f64>,
}

#[pymethods]
impl PyFit {
    /// `t_i = sum_k time_coefficients[i-2, k] zeta^k` (periods, ascending
    /// powers), i = 2..n; a new array of shape (impulses - 1, degree + 1).
    #[getter]
    fn time_coefficients<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix(py, &self.times)
    }

    /// `A_i = sum_k amplitude_coefficients[i-1, k] zeta^k` (ascending powers),
    /// i = 1..n; a new array of shape (impulses, degree + 1).
    #[getter]
    fn amplitude_coefficients<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix(py, &self.amplitudes)
    }

    /// The fit as the JSON's `fit` object (without `checked`), a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("degree", self.degree)?;
        d.set_item("powers", "ascending")?;
        let coefficients = PyDict::new(py);
        coefficients.set_item("times", self.times.clone())?;
        coefficients.set_item("amplitudes", self.amplitudes.clone())?;
        d.set_item("coefficients", coefficients)?;
        d.set_item("max_amplitude_error", self.max_amplitude_error)?;
        d.set_item("max_time_error", self.max_time_error)?;
        d.set_item("max_hump_excess", self.max_hump_excess)?;
        Ok(d)
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let rebuild = py.import("inshape._native")?.getattr("_fit_from_state")?;
        let state = (
            self.degree,
            self.times.clone(),
            self.amplitudes.clone(),
            self.max_amplitude_error,
            self.max_time_error,
            self.max_hump_excess,
        )
            .into_pyobject(py)?;
        PyTuple::new(py, [rebuild, PyTuple::new(py, [state])?.into_any()])
    }

    fn __repr__(&self) -> String {
        format!(
            "<inshape.Fit degree {} of {} times and {} amplitudes (ascending powers): max error amplitude {:.3e}, time {:.3e} T{}>",
            self.degree,
            self.times.len(),
            self.amplitudes.len(),
            self.max_amplitude_error,
            self.max_time_error,
            self.max_hump_excess
                .map_or(String::new(), |e| format!(", hump excess {e:+.3e}"))
        )
    }
}

/// The state `PyFit.__reduce__` pickles.
type FitState = (usize, Vec<Vec<f64>>, Vec<Vec<f64>>, f64, f64, Option<f64>);

/// Unpickles a [`PyFit`].
#[pyfunction]
pub fn _fit_from_state(state: FitState) -> PyFit {
    let (degree, times, amplitudes, max_amplitude_error, max_time_error, max_hump_excess) = state;
    PyFit {
        degree,
        times,
        amplitudes,
        max_amplitude_error,
        max_time_error,
        max_hump_excess,
    }
}

#[pymethods]
impl PySweep {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "<inshape.Sweep {} limit={}: {} rows{}>",
            self.family,
            self.limit.map_or("None".to_string(), |v| format!("{v:?}")),
            self.dampings.bind(py).len().unwrap_or(0),
            if self.fit.is_some() { ", with fit" } else { "" }
        )
    }
}

fn matrix<'py>(py: Python<'py>, rows: &[Vec<f64>]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    // Every row of a sweep has the family's impulse count.
    PyArray2::from_vec2(py, rows)
        .map_err(|e| PyRuntimeError::new_err(format!("ragged rows (an internal error): {e}")))
}

/// Solves a built-in family at every damping, each member warm-started from
/// the previous one and certified, as `inshape sweep --builtin NAME`.
/// `fit=DEGREE` fits polynomials and measures them at every row and midpoint.
/// `timeout` (seconds, default 120) bounds the sweep: members solved in time
/// are kept and `stopped` says why it ended. Ctrl-C stops it between members.
///
/// >>> import inshape
/// >>> s = inshape.sweep("ei2", [0.0, 0.05, 0.1])
/// >>> s.times.shape, bool(s.passed.all())
/// ((3, 4), True)
#[pyfunction]
#[pyo3(signature = (name, dampings, *, humps = None, limit = None, fit = None, timeout = None))]
pub fn sweep(
    py: Python<'_>,
    name: &Bound<'_, PyAny>,
    dampings: &Bound<'_, PyAny>,
    humps: Option<&Bound<'_, PyAny>>,
    limit: Option<&Bound<'_, PyAny>>,
    fit: Option<&Bound<'_, PyAny>>,
    timeout: Option<&Bound<'_, PyAny>>,
) -> PyResult<PySweep> {
    let mut family: Family = text(name, "name")?.parse().map_err(|e| to_py(py, e))?;
    let limit = optional_real(limit, "limit")?;
    let humps = humps
        .map(|h| integer::<u32>(h, "humps", "a number of humps (1 to 16)"))
        .transpose()?;
    let fit = fit
        .map(|f| integer::<usize>(f, "fit", "a polynomial degree (0 or more)"))
        .transpose()?;
    if humps.is_some() {
        // The built-in's own rules for `humps` (frequency and damping are not swept here).
        let mut probe = BuiltinRequest::new(family, 1.0);
        probe.humps = humps;
        family = probe.resolve().map_err(|e| to_py(py, e))?;
    }
    let mut request = SweepRequest::new(family, vector(py, dampings, "dampings")?);
    request.limits = limit.into_iter().collect();
    // Midpoints are only needed to measure a fit.
    request.midpoints = fit.is_some();
    let options = options(py, timeout)?;
    // An interrupt raises the cancel flag: the sweep stops between members.
    let solved = interruptible(py, move |cancel| -> Result<_, Error> {
        let options = options.with_cancel_flag(cancel);
        // One limit at most was asked for, so one sweep comes back.
        let s = family_sweep::sweep(&request, &options)?
            .into_iter()
            .next()
            .ok_or_else(|| Error::Usage {
                message: "the sweep solved nothing".into(),
                help: "give one or more dampings".into(),
            })?;
        let f = fit.map(|d| s.fit(d)).transpose()?;
        Ok((s, f))
    })?;
    let (s, f) = solved.map_err(|e| to_py(py, e))?;
    let times: Vec<Vec<f64>> = s.rows.iter().map(|r| r.shaper.times()).collect();
    let amplitudes: Vec<Vec<f64>> = s.rows.iter().map(|r| r.shaper.amplitudes()).collect();
    let fit = match f {
        None => None,
        Some(f) => Some(Py::new(
            py,
            PyFit {
                degree: f.degree,
                times: f.coefficients.times.clone(),
                amplitudes: f.coefficients.amplitudes.clone(),
                max_amplitude_error: f.max_amplitude_error,
                max_time_error: f.max_time_error,
                max_hump_excess: f.max_hump_excess,
            },
        )?),
    };
    Ok(PySweep {
        family: s.family.clone(),
        limit: s.limit,
        dampings: array(py, &s.rows.iter().map(|r| r.damping).collect::<Vec<_>>()).unbind(),
        times: matrix(py, &times)?.unbind(),
        amplitudes: matrix(py, &amplitudes)?.unbind(),
        passed: PyArray1::from_vec(py, s.rows.iter().map(|r| r.certificate.passed).collect())
            .unbind(),
        max_excess: array(
            py,
            &s.rows
                .iter()
                .map(|r| r.certificate.max_excess)
                .collect::<Vec<_>>(),
        )
        .unbind(),
        stopped: s.stopped.clone(),
        fit,
    })
}

/// A mass on a spring driven by a shaped command, over stiffnesses.
#[pyclass(frozen, name = "Simulation", module = "inshape")]
pub struct PySimulation {
    /// The stiffnesses, shape (runs,).
    #[pyo3(get)]
    stiffness: Py<PyArray1<f64>>,
    /// Residual vibration amplitude of each run when the shaped command ends, shape (runs,).
    #[pyo3(get)]
    residual: Py<PyArray1<f64>>,
    /// Output sample times, seconds, shape (samples,).
    #[pyo3(get)]
    time: Py<PyArray1<f64>>,
    /// The shaped command at those times, shape (samples,).
    #[pyo3(get)]
    command: Py<PyArray1<f64>>,
    /// The mass's position, shape (runs, samples).
    #[pyo3(get)]
    output: Py<PyArray2<f64>>,
    /// Width (max - min) of the output over all runs after the command ends.
    #[pyo3(get)]
    envelope: f64,
}

#[pymethods]
impl PySimulation {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "<inshape.Simulation {} runs, envelope {:.3e}>",
            self.stiffness.bind(py).len().unwrap_or(0),
            self.envelope
        )
    }
}

/// Command samples per period of the fastest spring (or the design frequency).
const SAMPLES_PER_PERIOD: f64 = 1000.0;
/// Output points per period of the fastest spring.
const POINTS_PER_PERIOD: f64 = 100.0;

fn positive(value: f64, name: &str) -> PyResult<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(usage_error(
            format!("{name} must be a positive number, not {}", py_float(value)),
            &format!("give {name} as a positive, finite number"),
        ))
    }
}

/// The unshaped command and its sample step, as `inshape simulate --command`.
fn unshaped(
    py: Python<'_>,
    command: &Bound<'_, PyAny>,
    move_time: Option<f64>,
    dt: Option<f64>,
    period: f64,
    default_dt: f64,
) -> PyResult<(Command, f64)> {
    if let Ok(name) = command.extract::<String>() {
        let t = move_time
            .map(|t| positive(t, "move_time"))
            .transpose()?
            .unwrap_or(period);
        let c = match name.as_str() {
            "step" if move_time.is_some() => {
                return Err(usage_error(
                    "move_time applies to the ramp and trapezoid commands",
                    "drop move_time for a step",
                ))
            }
            "step" => Command::step(1.0),
            "ramp" => Command::ramp(1.0, t),
            "trapezoid" => Command::trapezoid(1.0, t, 0.25 * t),
            other => {
                return Err(usage_error(
                    format!("command must be \"step\", \"ramp\", \"trapezoid\" or an array of samples, not {other:?}"),
                    "give one of the named commands, or the command's samples with dt",
                ))
            }
        };
        return Ok((c.map_err(|e| to_py(py, e))?, dt.unwrap_or(default_dt)));
    }
    if move_time.is_some() {
        return Err(usage_error(
            "move_time applies to the named commands, not samples",
            "drop move_time: the samples give the move",
        ));
    }
    let Some(dt) = dt else {
        return Err(type_error(
            "a sampled command needs dt (its sample step, seconds)",
        ));
    };
    let samples = vector(py, command, "command")?;
    Ok((
        Command::from_samples(&samples, dt, Hold::First).map_err(|e| to_py(py, e))?,
        dt,
    ))
}

/// Simulates `m x'' = k (u - x) - c x'` (damping ratio `plant_damping`) for
/// every stiffness `k`, driven by `design`'s shaping of `command` ("step",
/// "ramp", "trapezoid" (a unit move in `move_time` seconds, default one
/// period of the design frequency) or an array of samples every `dt`
/// seconds), as `inshape simulate`. The command is sampled every `dt`
/// (default 1/1000 of the fastest period), shaped and held linearly.
///
/// >>> import inshape, math
/// >>> d = inshape.builtin("zv", 1 / (2 * math.pi))
/// >>> float(inshape.simulate(d, [1.0]).residual[0]) < 1e-4
/// True
#[pyfunction]
#[pyo3(
    signature = (design, stiffness, *, mass = None, plant_damping = None, command = None, move_time = None, dt = None),
    text_signature = "(design, stiffness, *, mass=1.0, plant_damping=0.0, command=None, move_time=None, dt=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    py: Python<'_>,
    design: &PyDesign,
    stiffness: &Bound<'_, PyAny>,
    mass: Option<&Bound<'_, PyAny>>,
    plant_damping: Option<&Bound<'_, PyAny>>,
    command: Option<&Bound<'_, PyAny>>,
    move_time: Option<&Bound<'_, PyAny>>,
    dt: Option<&Bound<'_, PyAny>>,
) -> PyResult<PySimulation> {
    let mass = optional_real(mass, "mass")?.unwrap_or(1.0);
    let plant_damping = optional_real(plant_damping, "plant_damping")?.unwrap_or(0.0);
    let move_time = optional_real(move_time, "move_time")?;
    let dt = optional_real(dt, "dt")?;
    let design = &design.inner;
    let k = vector(py, stiffness, "stiffness")?;
    positive(mass, "mass")?;
    finite(plant_damping, "plant_damping")?;
    if let Some(dt) = dt {
        positive(dt, "dt")?;
    }
    if k.is_empty() || k.iter().any(|&k| k <= 0.0) {
        return Err(usage_error(
            "stiffness must hold one or more positive numbers",
            "give the springs' stiffnesses, e.g. [1.0, 1.21, 1.44]",
        ));
    }
    let stiffest = k.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let fastest = (2.0 * PI * (mass / stiffest).sqrt()).min(1.0 / design.frequency);
    let step_name = pyo3::types::PyString::new(py, "step").into_any();
    let command = command.unwrap_or(&step_name);
    let (unshaped, dt) = unshaped(
        py,
        command,
        move_time,
        dt,
        1.0 / design.frequency,
        // Never coarser than the impulses' spacing (a polished design's may be fine).
        (fastest / SAMPLES_PER_PERIOD).min(design.shaper.min_spacing().unwrap_or(f64::INFINITY)),
    )?;
    let shaper = design.shaper.clone();
    let run = interruptible(py, move |_cancel| -> Result<_, Error> {
        Ok(sim::StiffnessSweep::shaped(
            mass,
            plant_damping,
            &k,
            &unshaped,
            &shaper,
            dt,
            fastest / POINTS_PER_PERIOD,
        )?)
    })?
    .map_err(|e| to_py(py, e))?;
    let first = run.runs.first().map(|r| &r.response);
    let outputs: Vec<Vec<f64>> = run.runs.iter().map(|r| r.response.output.clone()).collect();
    Ok(PySimulation {
        stiffness: array(
            py,
            &run.runs.iter().map(|r| r.stiffness).collect::<Vec<_>>(),
        )
        .unbind(),
        residual: array(
            py,
            &run.runs
                .iter()
                .map(|r| r.response.residual())
                .collect::<Vec<_>>(),
        )
        .unbind(),
        time: array(py, first.map_or(&[][..], |r| &r.times)).unbind(),
        command: array(py, first.map_or(&[][..], |r| &r.command)).unbind(),
        output: matrix(py, &outputs)?.unbind(),
        envelope: run.envelope.width(),
    })
}
