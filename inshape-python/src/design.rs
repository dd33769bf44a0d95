//! `inshape.Design` and its `Certificate`: frozen views of the library's
//! values, exported with the same functions the CLI uses.

use numpy::PyArray1;
use pyo3::prelude::*;

use inshape::certify::{BandCheck, Certificate, Feature};
use inshape::export::{self, Format};
use inshape::firmware::klipper::compare_mainline;
use inshape::sensitivity::Insensitivity;
use inshape::spec::Spec;
use inshape::Design;

use crate::arrays::{array, finite, vector};
use crate::errors::{to_py, value_error};

/// A shaper with its certificate. Times are seconds from the first impulse;
/// amplitudes sum to 1.
///
/// >>> import inshape
/// >>> d = inshape.builtin("zv", 50.0)
/// >>> d.times.tolist(), d.amplitudes.tolist()
/// ([0.0, 0.01], [0.5, 0.5])
#[pyclass(frozen, name = "Design", module = "inshape")]
#[derive(Clone)]
pub struct PyDesign {
    pub inner: Design,
    /// The spec it was designed for (mainline Klipper's lines compare the
    /// design with it); None for a design that came with an error.
    pub spec: Option<Spec>,
}

impl From<Design> for PyDesign {
    fn from(inner: Design) -> Self {
        Self { inner, spec: None }
    }
}

impl PyDesign {
    /// A design with the spec it was designed for.
    pub fn with_spec(inner: Design, spec: Spec) -> Self {
        Self {
            inner,
            spec: Some(spec),
        }
    }
}

/// `"x"`/`"y"` (either case) as an axis.
fn axis_of(axis: &str) -> PyResult<inshape::firmware::Axis> {
    match axis {
        "x" | "X" => Ok(inshape::firmware::Axis::X),
        "y" | "Y" => Ok(inshape::firmware::Axis::Y),
        other => Err(value_error(format!(
            "axis must be \"x\" or \"y\", not {other:?}"
        ))),
    }
}

#[pymethods]
impl PyDesign {
    /// Impulse times in seconds (a new float64 array).
    #[getter]
    fn times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, &self.inner.shaper.times())
    }

    /// Impulse amplitudes (a new float64 array), summing to 1.
    #[getter]
    fn amplitudes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, &self.inner.shaper.amplitudes())
    }

    /// Reference mode frequency, Hz.
    #[getter]
    fn frequency(&self) -> f64 {
        self.inner.frequency
    }

    /// Reference mode damping ratio.
    #[getter]
    fn damping(&self) -> f64 {
        self.inner.damping
    }

    /// Which solver produced the shaper: "closed-form", "newton", "lm", "conic", ...
    #[getter]
    fn method(&self) -> &'static str {
        self.inner.method.as_str()
    }

    /// Display name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// Time of the last impulse, seconds.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }

    /// The independent check of the shaper against its spec.
    #[getter]
    fn certificate(&self) -> PyCertificate {
        PyCertificate {
            inner: self.inner.certificate.clone(),
            frequency: self.inner.frequency,
        }
    }

    /// The JSON object `inshape design --format json` prints.
    fn to_json(&self) -> String {
        written(export::render(&self.inner, Format::Json))
    }

    /// Mainline Klipper's lines `inshape design --format klipper` prints:
    /// every fixed family held to the design's spec and the closest one's
    /// `[input_shaper]` lines (commented out when none is close), for `axis`
    /// "x" or "y". `timeout` bounds the certificates (default 120 s).
    #[pyo3(signature = (axis = "x", *, timeout = None))]
    fn to_klipper(&self, py: Python<'_>, axis: &str, timeout: Option<f64>) -> PyResult<String> {
        let axis = axis_of(axis)?;
        let Some(spec) = &self.spec else {
            return Err(value_error(
                "this design came without its spec, which mainline Klipper's comparison needs; use to_klipper_fork() for the fork's lines",
            ));
        };
        let options = crate::api::options(py, timeout)?;
        let comparison = compare_mainline(spec, &self.inner, &options).map_err(|e| to_py(py, e))?;
        Ok(export::klipper_mainline(&self.inner, &comparison, axis))
    }

    /// The `[input_shaper]` custom shaper lines `inshape design --format
    /// klipper-fork` prints (for the Klipper fork with custom shapers,
    /// dmbutyugin/klipper), for `axis` "x" or "y"; a shaper the fork refuses
    /// (more than 5 impulses, a duration outside 0.001 to 0.2 s) raises
    /// `UsageError`.
    #[pyo3(signature = (axis = "x"))]
    fn to_klipper_fork(&self, py: Python<'_>, axis: &str) -> PyResult<String> {
        let axis = axis_of(axis)?;
        export::render_for_axis(&self.inner, Format::KlipperFork, axis)
            .map_err(|e| export_error(py, e))
    }

    /// The RepRapFirmware `M593 P"custom"` line `inshape design --format rrf` prints.
    fn to_rrf(&self, py: Python<'_>) -> PyResult<String> {
        export::render(&self.inner, Format::Rrf).map_err(|e| export_error(py, e))
    }

    /// The C header `inshape design --format c` prints.
    fn to_c(&self) -> String {
        written(export::render(&self.inner, Format::C))
    }

    /// The table `inshape design` prints.
    fn to_table(&self) -> String {
        written(export::render(&self.inner, Format::Table))
    }

    /// Shapes a command sampled every `dt` seconds: each impulse is a delayed,
    /// scaled copy (delays between samples interpolate linearly); the result
    /// is longer by the duration rounded up to whole samples.
    ///
    /// >>> import numpy as np, inshape
    /// >>> inshape.builtin("zv", 50.0).apply(np.ones(3), 0.005).tolist()
    /// [0.5, 0.5, 1.0, 1.0, 1.0]
    fn apply<'py>(
        &self,
        py: Python<'py>,
        signal: &Bound<'py, PyAny>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let command = vector(py, signal, "signal")?;
        finite(dt, "dt")?;
        let shaper = self.inner.shaper.clone();
        let shaped = py
            .detach(move || shaper.apply(&command, dt))
            .map_err(|e| crate::errors::to_py(py, e))?;
        Ok(PyArray1::from_vec(py, shaped))
    }

    fn __len__(&self) -> usize {
        self.inner.shaper.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "<inshape.Design {:?}: {} impulses, {:.6} s, {}{}>",
            self.inner.name,
            self.inner.shaper.len(),
            self.inner.duration(),
            self.inner.method.as_str(),
            if self.inner.certificate.passed {
                ", certified"
            } else {
                ", NOT certified"
            }
        )
    }
}

/// An export the shaper does not fit (e.g. a firmware's bounds): a `UsageError`.
/// The text of a format that cannot fail (table, JSON, C).
fn written(text: Result<String, inshape::export::ExportError>) -> String {
    text.expect("the table, JSON and C formats write every design")
}

fn export_error(py: Python<'_>, e: impl Into<inshape::Error>) -> PyErr {
    crate::errors::to_py(py, e)
}

/// The result of certification: every check the shaper was held to.
/// Ratios are frequencies over the reference frequency.
#[pyclass(frozen, name = "Certificate", module = "inshape")]
#[derive(Clone)]
pub struct PyCertificate {
    pub inner: Certificate,
    frequency: f64,
}

impl PyCertificate {
    pub fn new(inner: Certificate, frequency: f64) -> Self {
        Self { inner, frequency }
    }
}

#[pymethods]
impl PyCertificate {
    /// Whether every requirement is met.
    #[getter]
    fn passed(&self) -> bool {
        self.inner.passed
    }

    /// Largest violation over all checks (0.0 when passed).
    #[getter]
    fn max_excess(&self) -> f64 {
        self.inner.max_excess
    }

    /// Measured humps of the reference curve.
    #[getter]
    fn humps(&self) -> Vec<PyFeature> {
        self.inner.humps.iter().map(PyFeature::from).collect()
    }

    /// Measured zeros and dips of the reference curve.
    #[getter]
    fn zeros(&self) -> Vec<PyFeature> {
        self.inner.zeros.iter().map(PyFeature::from).collect()
    }

    /// I(limit) of the reference curve.
    #[getter]
    fn insensitivity(&self) -> PyInsensitivity {
        PyInsensitivity::from(&self.inner.insensitivity)
    }

    /// Worst point of every tolerance band.
    #[getter]
    fn bands(&self) -> Vec<PyBandCheck> {
        self.inner.bands.iter().map(PyBandCheck::from).collect()
    }

    /// Why it failed (empty when passed).
    #[getter]
    fn failures(&self) -> Vec<String> {
        self.inner.failures.clone()
    }

    /// Duration in reference periods.
    #[getter]
    fn duration_periods(&self) -> f64 {
        self.inner.duration_periods
    }

    /// The JSON object `inshape check --format json` prints.
    fn to_json(&self) -> String {
        export::certificates_json(std::slice::from_ref(&self.inner), self.frequency)
    }

    fn __bool__(&self) -> bool {
        self.inner.passed
    }

    fn __repr__(&self) -> String {
        format!(
            "<inshape.Certificate passed={} max_excess={:.3e} humps={} zeros={} bands={}>",
            if self.inner.passed { "True" } else { "False" },
            self.inner.max_excess,
            self.inner.humps.len(),
            self.inner.zeros.len(),
            self.inner.bands.len()
        )
    }
}

/// A measured curve feature: V `value` at normalised frequency `ratio`.
#[pyclass(frozen, get_all, eq, name = "Feature", module = "inshape")]
#[derive(Clone, PartialEq)]
pub struct PyFeature {
    /// Frequency over the reference frequency.
    pub ratio: f64,
    /// V there.
    pub value: f64,
}

impl From<&Feature> for PyFeature {
    fn from(f: &Feature) -> Self {
        Self {
            ratio: f.ratio,
            value: f.value,
        }
    }
}

#[pymethods]
impl PyFeature {
    fn __repr__(&self) -> String {
        format!("Feature(ratio={:?}, value={:?})", self.ratio, self.value)
    }
}

/// Insensitivity I(limit): the band of normalised frequency around 1 where V <= limit.
#[pyclass(frozen, get_all, eq, name = "Insensitivity", module = "inshape")]
#[derive(Clone, PartialEq)]
pub struct PyInsensitivity {
    /// The vibration limit V.
    pub limit: f64,
    /// Lower edge (frequency over the reference frequency).
    pub low: f64,
    /// Upper edge.
    pub high: f64,
    /// `high - low`.
    pub width: f64,
}

impl From<&Insensitivity> for PyInsensitivity {
    fn from(i: &Insensitivity) -> Self {
        Self {
            limit: i.limit,
            low: i.low,
            high: i.high,
            width: i.width,
        }
    }
}

#[pymethods]
impl PyInsensitivity {
    fn __repr__(&self) -> String {
        format!(
            "Insensitivity(limit={:?}, low={:?}, high={:?}, width={:?})",
            self.limit, self.low, self.high, self.width
        )
    }
}

/// The worst point of one tolerance band.
#[pyclass(frozen, get_all, eq, name = "BandCheck", module = "inshape")]
#[derive(Clone, PartialEq)]
pub struct PyBandCheck {
    /// Band edges (ratios to the band's mode).
    pub ratio: (f64, f64),
    /// Where V is largest.
    pub worst_ratio: f64,
    /// Damping there.
    pub worst_damping: f64,
    /// V there.
    pub worst_value: f64,
    /// The band's limit.
    pub limit: f64,
    /// `limit - worst_value` (negative when violated).
    pub margin: f64,
}

impl From<&BandCheck> for PyBandCheck {
    fn from(b: &BandCheck) -> Self {
        Self {
            ratio: (b.ratio[0], b.ratio[1]),
            worst_ratio: b.worst_ratio,
            worst_damping: b.worst_damping,
            worst_value: b.worst_value,
            limit: b.limit,
            margin: b.margin,
        }
    }
}

#[pymethods]
impl PyBandCheck {
    fn __repr__(&self) -> String {
        format!(
            "BandCheck(ratio={:?}, worst_ratio={:?}, worst_value={:?}, limit={:?}, margin={:?})",
            self.ratio, self.worst_ratio, self.worst_value, self.limit, self.margin
        )
    }
}
