//! `inshape.vibration`: V of eq. 1 at NumPy arrays of frequencies, broadcast
//! against the dampings, with the GIL released and Ctrl-C checked between
//! blocks of points.
//!
//! The kernel is loaded with the times scaled by `2 pi`, so it takes the
//! frequencies in Hz as they are: a float32 array is read without a
//! converted copy. Evenly spaced float64 frequencies (ascending or
//! descending, as `numpy.linspace` and `numpy.arange` make them) are one
//! uniform grid; any others, float32 included, go through
//! [`Kernel::vibration_at`], which evaluates them from a fine grid of
//! anchors.

use std::f64::consts::PI;
use std::ops::ControlFlow;

use numpy::{PyArray1, PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyFloat, PyString, PyTuple};

use inshape::kernel::{Kernel, UniformGrid};
use inshape::shaper::Shaper;

use crate::api::shaper_from;
use crate::design::PyDesign;
use crate::errors::{py_float, type_error, usage_error};
use crate::run::Signals;

/// Impulse-points per piece of a uniform grid (a signal check after each,
/// a millisecond or so of work).
const GRID_PIECE: usize = 1 << 19;

/// V of eq. 1 (Singhose, Porter & Singer) as a fraction (1 = the residual
/// vibration of a single unit impulse), at `frequencies` (Hz, finite, at
/// least 0) for a mode of damping ratio `damping` (each in [0, 1)).
///
/// Call it as `vibration(times, amplitudes, frequencies, damping=0.0)`
/// (times in seconds, the first 0) or `vibration(design, frequencies,
/// damping=design.damping)`. `frequencies` and `damping` are scalars or
/// arrays of any shape, broadcast against each other as NumPy does; the
/// result has the broadcast shape (a float when both are scalars). Evenly
/// spaced float64 frequencies (`numpy.linspace`, `numpy.arange`, either
/// direction) are one uniform grid; others, float32 included, are evaluated
/// from a fine grid of anchors. Ctrl-C interrupts a long call.
///
/// >>> import inshape
/// >>> inshape.vibration([0.0, 0.01], [0.5, 0.5], 50.0) < 1e-12
/// True
/// >>> inshape.vibration([0.0, 0.01], [0.5, 0.5], [[25.0], [50.0]], [0.0, 0.1]).shape
/// (2, 2)
#[pyfunction]
#[pyo3(signature = (times, amplitudes = None, frequencies = None, damping = None))]
pub fn vibration<'py>(
    py: Python<'py>,
    times: &Bound<'py, PyAny>,
    amplitudes: Option<&Bound<'py, PyAny>>,
    frequencies: Option<&Bound<'py, PyAny>>,
    damping: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    if let Ok(design) = times.cast::<PyDesign>() {
        let design = &design.get().inner;
        // The runtime signature is the array form's: `vibration(design, hz,
        // z)` arrives as (amplitudes, frequencies).
        let (frequencies, positional) = match (amplitudes, frequencies, damping) {
            (Some(f), None, _) | (None, Some(f), _) => (f, None),
            (Some(f), Some(z), None) => (f, Some(z)),
            _ => {
                return Err(type_error(
                    "vibration(design, frequencies, damping=None) takes one frequency array and one damping",
                ))
            }
        };
        let damping = positional.or(damping);
        return at(
            py,
            design.shaper.clone(),
            frequencies,
            damping,
            design.damping,
        );
    }
    let (Some(amplitudes), Some(frequencies)) = (amplitudes, frequencies) else {
        return Err(type_error(
            "vibration needs times, amplitudes and frequencies (or a Design and frequencies)",
        ));
    };
    at(
        py,
        shaper_from(py, times, amplitudes)?,
        frequencies,
        damping,
        0.0,
    )
}

/// V of `shaper` at `frequencies` broadcast against `damping` (or
/// `default_damping` when it is `None`).
fn at<'py>(
    py: Python<'py>,
    shaper: Shaper,
    frequencies: &Bound<'py, PyAny>,
    damping: Option<&Bound<'py, PyAny>>,
    default_damping: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let np = py.import("numpy")?;
    let hz = real_array(&np, frequencies, "frequencies")?;
    let zeta = match damping {
        None => np.call_method1("asarray", (default_damping,))?,
        Some(z) if z.is_none() => np.call_method1("asarray", (default_damping,))?,
        Some(z) => real_array(&np, z, "damping")?,
    };
    let hz_shape = hz.getattr("shape")?;
    let zeta_shape = zeta.getattr("shape")?;
    let shape = np
        .call_method1("broadcast_shapes", (&hz_shape, &zeta_shape))
        .map_err(|_| {
            usage_error(
                format!(
                    "frequencies of shape {} and damping of shape {} do not broadcast together",
                    hz_shape.str().map(|s| s.to_string()).unwrap_or_default(),
                    zeta_shape.str().map(|s| s.to_string()).unwrap_or_default(),
                ),
                "give one damping, or dampings whose shape broadcasts against the frequencies' (NumPy's rules)",
            )
        })?;
    // One damping for every point keeps the frequencies as they are;
    // several are laid out point by point beside them.
    let per_point = zeta.getattr("ndim")?.extract::<usize>()? > 0;
    let (hz, zeta) = if per_point {
        (
            np.call_method1("broadcast_to", (&hz, &shape))?,
            np.call_method1("broadcast_to", (&zeta, &shape))?,
        )
    } else {
        (hz, zeta)
    };
    let hz_ndim: usize = hz.getattr("ndim")?.extract()?;
    let zeta_ndim: usize = zeta.getattr("ndim")?.extract()?;
    let float32 = hz.getattr("dtype")?.eq(np.getattr("float32")?)?;
    let hz = np.call_method1(
        "ascontiguousarray",
        (&hz, if float32 { "float32" } else { "float64" }),
    )?;
    let zeta = np.call_method1("ascontiguousarray", (&zeta, "float64"))?;
    let zeta = zeta.cast::<PyArrayDyn<f64>>()?.readonly();
    let zeta = zeta.as_slice().map_err(contiguous)?;
    if let Some(i) = zeta
        .iter()
        .position(|z| !(z.is_finite() && (0.0..1.0).contains(z)))
    {
        return Err(usage_error(
            format!(
                "damping{} is {}; every damping ratio must be in [0, 1)",
                index(zeta_ndim, i),
                py_float(zeta[i])
            ),
            "give damping ratios such as 0.05",
        ));
    }
    let dampings = if per_point {
        Dampings::PerPoint(zeta)
    } else {
        Dampings::One(zeta[0])
    };
    let v = if float32 {
        let hz = hz.cast::<PyArrayDyn<f32>>()?.readonly();
        let hz = hz.as_slice().map_err(contiguous)?;
        check_frequencies(hz, hz_ndim)?;
        evaluate(py, &shaper, Hz::F32(hz), dampings)?
    } else {
        let hz = hz.cast::<PyArrayDyn<f64>>()?.readonly();
        let hz = hz.as_slice().map_err(contiguous)?;
        check_frequencies(hz, hz_ndim)?;
        evaluate(py, &shaper, Hz::F64(hz), dampings)?
    };
    let shape = shape.cast_into::<PyTuple>()?;
    if shape.is_empty() {
        return Ok(PyFloat::new(py, v[0]).into_any());
    }
    PyArray1::from_vec(py, v).call_method1("reshape", (shape,))
}

/// `obj` as a NumPy array of real numbers (any shape; booleans and
/// integers too), or a `TypeError` naming `name`.
fn real_array<'py>(
    np: &Bound<'py, PyModule>,
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<Bound<'py, PyAny>> {
    if obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() {
        return Err(type_error(format!(
            "{name} must be a number or an array of numbers, not a string"
        )));
    }
    let array = np
        .call_method1("asarray", (obj,))
        .map_err(|_| type_error(format!("{name} must be a number or an array of numbers")))?;
    let dtype = array.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "b" | "i" | "u" | "f") {
        return Err(type_error(format!(
            "{name} must hold real numbers, not dtype {}",
            dtype.str()?
        )));
    }
    Ok(array)
}

/// Every frequency finite and at least 0, or a `ValueError` naming the first that is not.
fn check_frequencies<F: Copy + Into<f64>>(hz: &[F], ndim: usize) -> PyResult<()> {
    match hz.iter().position(|&f| {
        let f: f64 = f.into();
        !(f.is_finite() && f >= 0.0)
    }) {
        None => Ok(()),
        Some(i) => Err(usage_error(
            format!(
                "frequencies{} is {} Hz; every frequency must be finite and at least 0",
                index(ndim, i),
                py_float(hz[i].into())
            ),
            "give frequencies in Hz, 0 or above",
        )),
    }
}

/// How NumPy names the `i`-th value (C order) of an array of `ndim` dimensions.
fn index(ndim: usize, i: usize) -> String {
    match ndim {
        0 => String::new(),
        1 => format!("[{i}]"),
        _ => format!(".flat[{i}]"),
    }
}

/// The frequencies (Hz), in the dtype they came in.
#[derive(Clone, Copy)]
enum Hz<'a> {
    F64(&'a [f64]),
    F32(&'a [f32]),
}

impl Hz<'_> {
    fn len(self) -> usize {
        match self {
            Hz::F64(s) => s.len(),
            Hz::F32(s) => s.len(),
        }
    }

    fn at(self, i: usize) -> f64 {
        match self {
            Hz::F64(s) => s[i],
            Hz::F32(s) => s[i].into(),
        }
    }
}

/// The damping ratio of every point: one for all, or one each.
#[derive(Clone, Copy)]
enum Dampings<'a> {
    One(f64),
    PerPoint(&'a [f64]),
}

/// V at every point, with the GIL released, checking for signals (Ctrl-C
/// raises `KeyboardInterrupt`) as [`Signals`] does.
fn evaluate(
    py: Python<'_>,
    shaper: &Shaper,
    hz: Hz<'_>,
    dampings: Dampings<'_>,
) -> PyResult<Vec<f64>> {
    let times: Vec<f64> = shaper.times().iter().map(|t| 2.0 * PI * t).collect();
    let amplitudes = shaper.amplitudes();
    let t_ref = 2.0 * PI * shaper.duration();
    py.detach(|| {
        let mut signals = Signals::new();
        let mut between = || signals.check();
        let mut kernel = Kernel::new();
        let mut out = vec![0.0; hz.len()];
        let flow = match dampings {
            Dampings::One(zeta) => {
                kernel.load(&times, &amplitudes, t_ref, zeta);
                at_frequencies(&mut kernel, hz, &mut out, &mut between)
            }
            Dampings::PerPoint(zeta) => {
                // Points of one damping share a loaded kernel.
                let mut order: Vec<usize> = (0..zeta.len()).collect();
                order.sort_unstable_by(|&a, &b| zeta[a].total_cmp(&zeta[b]));
                let (mut group, mut values) = (Vec::new(), Vec::new());
                let mut flow = ControlFlow::Continue(());
                for run in order.chunk_by(|&a, &b| zeta[a] == zeta[b]) {
                    kernel.load(&times, &amplitudes, t_ref, zeta[run[0]]);
                    group.clear();
                    group.extend(run.iter().map(|&i| hz.at(i)));
                    values.clear();
                    values.resize(run.len(), 0.0);
                    flow = at_frequencies(&mut kernel, Hz::F64(&group), &mut values, &mut between);
                    if flow.is_break() {
                        break;
                    }
                    for (&i, &v) in run.iter().zip(&values) {
                        out[i] = v;
                    }
                }
                flow
            }
        };
        match flow {
            ControlFlow::Continue(()) => Ok(out),
            ControlFlow::Break(e) => Err(e),
        }
    })
}

/// V at `hz` for the loaded kernel: an evenly spaced float64 array as one
/// uniform grid (walked in pieces), anything else from the anchors.
fn at_frequencies(
    kernel: &mut Kernel,
    hz: Hz<'_>,
    out: &mut [f64],
    between: &mut impl FnMut() -> ControlFlow<PyErr>,
) -> ControlFlow<PyErr> {
    match hz {
        Hz::F64(values) => match uniform(values) {
            Some((grid, descending)) => {
                let block = Kernel::BLOCK;
                let piece = (GRID_PIECE / kernel.impulses().max(1)).div_ceil(block) * block;
                let mut done = 0;
                while done < grid.len {
                    let len = piece.min(grid.len - done);
                    let piece = UniformGrid::new(grid.at(done), grid.step, len);
                    kernel.vibration(piece, &mut out[done..done + len]);
                    done += len;
                    between()?;
                }
                if descending {
                    out.reverse();
                }
                ControlFlow::Continue(())
            }
            None => kernel.vibration_at(values, out, between),
        },
        Hz::F32(values) => kernel.vibration_at(values, out, between),
    }
}

/// The ascending grid (Hz) of frequencies that are evenly spaced to a few
/// roundings (as `numpy.linspace` and `numpy.arange` make them), and
/// whether they descend: the uniform-grid kernel evaluates those with one
/// transcendental per impulse per block of points instead of per point.
/// Shorter arrays than a block gain nothing from it.
fn uniform(hz: &[f64]) -> Option<(UniformGrid, bool)> {
    let n = hz.len();
    if n < Kernel::BLOCK {
        return None;
    }
    let (first, last) = (hz[0], hz[n - 1]);
    let step = (last - first) / (n - 1) as f64;
    // A few roundings of the largest frequency: what evaluating there
    // instead changes in V is far below the kernel's own error.
    let slack = 8.0 * f64::EPSILON * last.abs().max(first.abs());
    let even = step != 0.0
        && hz
            .iter()
            .enumerate()
            .all(|(k, &f)| (f - (first + k as f64 * step)).abs() <= slack);
    even.then(|| {
        let descending = step < 0.0;
        let start = if descending { last } else { first };
        (UniformGrid::new(start, step.abs(), n), descending)
    })
}

/// Not reached after `ascontiguousarray`.
fn contiguous(e: numpy::AsSliceError) -> PyErr {
    pyo3::exceptions::PyRuntimeError::new_err(format!("an array is not contiguous: {e}"))
}
