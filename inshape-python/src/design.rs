//! `inshape.Design` and its `Certificate`: frozen views of the library's
//! values, exported with the same functions the CLI uses; a design can also
//! be made from the caller's own impulses, pickled and compared.

use std::ops::ControlFlow;

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use serde::Deserialize;

use inshape::certify::{BandCheck, Certificate, Feature};
use inshape::export::{self, Format};
use inshape::firmware::klipper::MainlineComparison;
use inshape::sensitivity::Insensitivity;
use inshape::shaper::{Impulse, Shaper};
use inshape::solve::{SolveReport, SolverMethod};
use inshape::spec::{CurveSpec, Mode, Spec};
use inshape::{Design, RunOptions};

use crate::api::{normalised, options, shaper_from};
use crate::arrays::{array, finite, vector};
use crate::errors::{optional_real, optional_text, py_float, real, to_py, usage_error};
use crate::run::{interruptible, Signals};
use crate::source::spec_from;

/// A shaper with its certificate. Times are seconds from the first impulse;
/// amplitudes sum to 1. Designs compare equal when every field is equal,
/// pickle, and `to_dict()` gives the JSON object as a dict.
///
/// >>> import pickle, inshape
/// >>> d = inshape.builtin("zv", 50.0)
/// >>> d.times.tolist(), d.amplitudes.tolist()
/// ([0.0, 0.01], [0.5, 0.5])
/// >>> pickle.loads(pickle.dumps(d)) == d
/// True
/// >>> d.to_dict()["impulses"][1]
/// {'time': 0.01, 'amplitude': 0.5}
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

    /// The design in `format` as the command line writes it; a format that
    /// cannot write it (a firmware's bounds, a format only read) raises the
    /// library's error (`UsageError` and its code), never a panic.
    fn rendered(&self, py: Python<'_>, format: Format) -> PyResult<String> {
        export::render(&self.inner, format).map_err(|e| export_error(py, e))
    }
}

/// The `axis` argument, `"x"`/`"y"` (either case; default "x").
fn axis_of(axis: Option<&Bound<'_, PyAny>>) -> PyResult<inshape::firmware::Axis> {
    let axis = optional_text(axis, "axis")?.unwrap_or_else(|| "x".into());
    match axis.as_str() {
        "x" | "X" => Ok(inshape::firmware::Axis::X),
        "y" | "Y" => Ok(inshape::firmware::Axis::Y),
        other => Err(usage_error(
            format!("axis must be \"x\" or \"y\", not {other:?}"),
            "give axis=\"x\" or axis=\"y\"",
        )),
    }
}

/// The fields of a [`Design`] as its serde form holds them (what
/// `__reduce__` pickles: the design's own JSON, every field included).
#[derive(Deserialize)]
struct DesignState {
    name: String,
    frequency: f64,
    damping: f64,
    shaper: ShaperState,
    method: SolverMethod,
    report: Option<SolveReport>,
    certificate: Certificate,
    notes: Vec<String>,
}

#[derive(Deserialize)]
struct ShaperState {
    impulses: Vec<Impulse>,
}

/// Unpickles a [`PyDesign`] (see `PyDesign.__reduce__`).
#[pyfunction]
pub fn _design_from_state(py: Python<'_>, state: &str) -> PyResult<PyDesign> {
    let s: DesignState = serde_json::from_str(state).map_err(|e| {
        usage_error(
            format!("not a pickled Design: {e}"),
            "pickle the Design again",
        )
    })?;
    let shaper = Shaper::new(s.shaper.impulses).map_err(|e| to_py(py, e))?;
    // A Design is only ever built by certifying its shaper: rebuild it on the
    // least spec of its reference mode (zero vibration there, quick to
    // certify), then give it back every part it was saved with.
    let spec = zero_at(s.frequency, s.damping, "pickled");
    let mut design =
        inshape::given_design(&spec, &shaper, &RunOptions::default()).map_err(|e| to_py(py, e))?;
    design.name = s.name;
    design.method = s.method;
    design.report = s.report;
    design.certificate = s.certificate;
    design.notes = s.notes;
    Ok(PyDesign::from(design))
}

/// The spec a bare frequency stands for: zero vibration at that mode
/// (`[curve] derivatives = 0`), the least any shaper for it must meet.
fn zero_at(frequency: f64, damping: f64, name: &str) -> Spec {
    Spec::new(Mode::hertz(frequency).with_damping(damping))
        .with_name(name)
        .with_curve(CurveSpec::derivatives(0))
}

#[pymethods]
impl PyDesign {
    /// A design from your own impulses (times in seconds, the first 0;
    /// amplitudes not summing to 1 are divided by their sum, with a warning),
    /// usable wherever a design is: held to `spec` (any form `design` takes),
    /// or, given `frequency` (Hz) and `damping` instead, to zero vibration at
    /// that mode. The certificate says whether it passes (a warning when it
    /// does not); `method` is "given".
    ///
    /// >>> import inshape
    /// >>> d = inshape.Design.from_impulses([0.0, 0.01], [0.5, 0.5], frequency=50.0)
    /// >>> d.certificate.passed, d.method, len(d)
    /// (True, 'given', 2)
    /// >>> d == inshape.Design.from_impulses(d.times, d.amplitudes, frequency=50.0)
    /// True
    #[staticmethod]
    #[pyo3(
        signature = (times, amplitudes, spec = None, *, frequency = None, damping = None, name = None, timeout = None),
        text_signature = "(times, amplitudes, spec=None, *, frequency=None, damping=0.0, name=None, timeout=None)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn from_impulses(
        py: Python<'_>,
        times: &Bound<'_, PyAny>,
        amplitudes: &Bound<'_, PyAny>,
        spec: Option<&Bound<'_, PyAny>>,
        frequency: Option<&Bound<'_, PyAny>>,
        damping: Option<&Bound<'_, PyAny>>,
        name: Option<&Bound<'_, PyAny>>,
        timeout: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let frequency = optional_real(frequency, "frequency")?;
        let damping = optional_real(damping, "damping")?.unwrap_or(0.0);
        let name = optional_text(name, "name")?.unwrap_or_else(|| "given".to_string());
        let spec = match (spec, frequency) {
            (Some(s), None) => spec_from(py, s)?,
            (None, Some(f)) => {
                // Arguments, so their faults are usage errors, not the spec's.
                if !(f.is_finite() && f > 0.0) {
                    return Err(usage_error(
                        format!("frequency must be a positive number of Hz, not {}", py_float(f)),
                        "give the mode's frequency in Hz, e.g. frequency=50.0",
                    ));
                }
                if !(damping.is_finite() && (0.0..1.0).contains(&damping)) {
                    return Err(usage_error(
                        format!("damping must be in [0, 1), not {}", py_float(damping)),
                        "give a damping ratio such as 0.05",
                    ));
                }
                let spec = zero_at(f, damping, &name);
                spec.validate().map_err(|e| to_py(py, e))?;
                spec
            }
            _ => {
                return Err(usage_error(
                    "from_impulses takes a spec or a frequency (and damping), not both or neither",
                    "give spec=... to hold the impulses to a spec, or frequency=HZ for zero vibration at that mode",
                ))
            }
        };
        let shaper = normalised(py, shaper_from(py, times, amplitudes)?)?;
        let options = options(py, timeout)?;
        let held = spec.clone();
        let mut design = interruptible(py, move |cancel| {
            inshape::given_design(&held, &shaper, &options.with_cancel_flag(cancel))
        })?
        .map_err(|e| to_py(py, e))?;
        if !design.certificate.passed {
            py.import("warnings")?.call_method1(
                "warn",
                (format!(
                    "the impulses fail their certificate: {}",
                    design.certificate.failures.join("; ")
                ),),
            )?;
        }
        design.name = name;
        Ok(Self::with_spec(design, spec))
    }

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
    fn to_json(&self, py: Python<'_>) -> PyResult<String> {
        self.rendered(py, Format::Json)
    }

    /// Mainline Klipper's lines `inshape design --format klipper` prints:
    /// every fixed family held to the design's spec and the closest one's
    /// `[input_shaper]` lines (commented out when none is close), for `axis`
    /// "x" or "y". `timeout` bounds the certificates (default 120 s).
    #[pyo3(signature = (axis = None, *, timeout = None), text_signature = "($self, axis='x', *, timeout=None)")]
    fn to_klipper(
        &self,
        py: Python<'_>,
        axis: Option<&Bound<'_, PyAny>>,
        timeout: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<String> {
        let axis = axis_of(axis)?;
        let Some(spec) = &self.spec else {
            return Err(usage_error(
                "this design came without its spec (an unpickled design, or one carried by an error), which mainline Klipper's comparison needs",
                "use to_klipper_fork() for the fork's lines, or design it again",
            ));
        };
        let options = crate::api::options(py, timeout)?;
        let comparison =
            MainlineComparison::of(spec, &self.inner, &options).map_err(|e| to_py(py, e))?;
        Ok(export::klipper_mainline(&self.inner, &comparison, axis))
    }

    /// The `[input_shaper]` custom shaper lines `inshape design --format
    /// klipper-fork` prints (for the Klipper fork with custom shapers,
    /// dmbutyugin/klipper), for `axis` "x" or "y"; a shaper the fork refuses
    /// (more than 5 impulses, a duration outside 0.001 to 0.2 s) raises
    /// `UsageError`.
    #[pyo3(signature = (axis = None), text_signature = "($self, axis='x')")]
    fn to_klipper_fork(&self, py: Python<'_>, axis: Option<&Bound<'_, PyAny>>) -> PyResult<String> {
        let axis = axis_of(axis)?;
        export::render_for_axis(&self.inner, Format::KlipperFork, axis)
            .map_err(|e| export_error(py, e))
    }

    /// The RepRapFirmware `M593 P"custom"` line `inshape design --format rrf` prints.
    fn to_rrf(&self, py: Python<'_>) -> PyResult<String> {
        self.rendered(py, Format::Rrf)
    }

    /// The C header `inshape design --format c` prints.
    fn to_c(&self, py: Python<'_>) -> PyResult<String> {
        self.rendered(py, Format::C)
    }

    /// The table `inshape design` prints.
    fn to_table(&self, py: Python<'_>) -> PyResult<String> {
        self.rendered(py, Format::Table)
    }

    /// Shapes a command sampled every `dt` seconds: each impulse is a delayed,
    /// scaled copy (delays between samples interpolate linearly); the result
    /// is longer by the duration rounded up to whole samples. Before its
    /// first sample the command is held at that sample, and after its last
    /// at the last (a machine at rest stays where it is), unlike
    /// `numpy.convolve`, which pads with zeros: shaping a constant gives the
    /// constant.
    ///
    /// >>> import numpy as np, inshape
    /// >>> zv = inshape.builtin("zv", 50.0)  # impulses 0.5 at 0 s and 0.5 at 0.01 s
    /// >>> zv.apply(np.array([0.0, 1.0, 1.0]), 0.005).tolist()
    /// [0.0, 0.5, 0.5, 1.0, 1.0]
    /// >>> zv.apply(np.ones(3), 0.005).tolist()
    /// [1.0, 1.0, 1.0, 1.0, 1.0]
    /// >>> np.convolve(np.ones(3), [0.5, 0.0, 0.5]).tolist()
    /// [0.5, 0.5, 1.0, 0.5, 0.5]
    fn apply<'py>(
        &self,
        py: Python<'py>,
        signal: &Bound<'py, PyAny>,
        dt: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let command = vector(py, signal, "signal")?;
        let dt = finite(real(dt, "dt")?, "dt")?;
        let shaper = self.inner.shaper.clone();
        // Shaped here with the GIL released; Ctrl-C stops it between blocks.
        let shaped = py.detach(move || {
            let mut signals = Signals::new();
            let mut out = Vec::new();
            shaper
                .apply_until(&command, dt, &mut out, || signals.check())
                .map(|flow| match flow {
                    ControlFlow::Continue(()) => Ok(out),
                    ControlFlow::Break(interrupt) => Err(interrupt),
                })
        });
        let shaped = shaped.map_err(|e| to_py(py, e))??;
        Ok(PyArray1::from_vec(py, shaped))
    }

    /// The JSON object of `to_json()` as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_dict(py, &self.rendered(py, Format::Json)?)
    }

    fn __len__(&self) -> usize {
        self.inner.shaper.len()
    }

    fn __eq__(&self, other: &Self) -> bool {
        same_design(&self.inner, &other.inner)
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let state = serde_json::to_string(&self.inner)
            .map_err(|e| usage_error(format!("the design cannot be pickled: {e}"), ""))?;
        let rebuild = py
            .import("inshape._native")?
            .getattr("_design_from_state")?;
        PyTuple::new(py, [rebuild, PyTuple::new(py, [state])?.into_any()])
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

/// `json.loads(text)`.
pub fn json_dict<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// Whether two designs agree in every part a user sees (the shaper in
/// reference periods is derived from those, and after a pickle it may
/// differ in its last bit).
fn same_design(a: &Design, b: &Design) -> bool {
    a.name == b.name
        && a.frequency == b.frequency
        && a.damping == b.damping
        && a.shaper == b.shaper
        && a.method == b.method
        && a.report == b.report
        && a.certificate == b.certificate
        && a.notes == b.notes
}

/// An export the shaper does not fit (e.g. a firmware's bounds): a `UsageError`.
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
