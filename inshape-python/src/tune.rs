//! `inshape.tune`: recordings or spectra (files or arrays) to the result of
//! `inshape tune --format json`, with the Pareto front also as arrays.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};

use inshape::firmware::Axis;
use inshape::tune::input::{
    read_file, Channel, Columns, InputErrorCode, InputFile, Recording, RecordingFormat,
    SpectrumFile, SpectrumLayout, TuneInputError,
};
use inshape::tune::{
    self as library, Candidate, Firmware, Peak, PsdChoice, TuneOptions, TuneReport, TuneRequest,
    TuneResult,
};
use inshape::{Error, RunOptions};

use crate::arrays::{array, vector};
use crate::errors::{optional_real, optional_text, to_py, type_error, usage_error};
use crate::run::interruptible;

/// A mode identified in the spectrum.
#[pyclass(frozen, name = "Peak", module = "inshape")]
pub struct PyPeak {
    /// Frequency, Hz.
    #[pyo3(get)]
    frequency_hz: f64,
    /// Damping ratio.
    #[pyo3(get)]
    damping: f64,
    /// One standard deviation of the damping estimate.
    #[pyo3(get)]
    damping_uncertainty: f64,
    /// The spectrum's value at the peak.
    #[pyo3(get)]
    height: f64,
    /// Whether the peak may be several modes too close to tell apart.
    #[pyo3(get)]
    possibly_several: bool,
}

#[pymethods]
impl PyPeak {
    fn __repr__(&self) -> String {
        format!(
            "<inshape.Peak {:.2} Hz damping {:.4}>",
            self.frequency_hz, self.damping
        )
    }
}

impl From<&Peak> for PyPeak {
    fn from(p: &Peak) -> Self {
        Self {
            frequency_hz: p.frequency_hz,
            damping: p.damping,
            damping_uncertainty: p.damping_uncertainty,
            height: p.height,
            possibly_several: p.possibly_several,
        }
    }
}

/// One candidate shaper with its measures on the data: a fixed family's
/// pick (`frequency_hz` set) or a custom shaper (`frequency_hz` None).
/// Vibrations are fractions, times seconds.
#[pyclass(frozen, name = "Candidate", module = "inshape")]
pub struct PyCandidate {
    /// Family name ("zv", "mzv", "ei", "2hump_ei", "3hump_ei") or "custom".
    #[pyo3(get)]
    name: String,
    /// Shaper frequency, Hz (None for a custom shaper).
    #[pyo3(get)]
    frequency_hz: Option<f64>,
    /// Design damping ratio.
    #[pyo3(get)]
    damping: f64,
    /// Remaining vibrations, the reference measure (fraction).
    #[pyo3(get)]
    vibrations: f64,
    /// Remaining vibrations with the clock at the time centroid (fraction).
    #[pyo3(get)]
    vibrations_centroid: f64,
    /// Smoothing at 5000 mm/s² and 5 mm/s square-corner velocity, mm.
    #[pyo3(get)]
    smoothing_mm: f64,
    /// Acceleration at which smoothing reaches 0.12 mm, mm/s².
    #[pyo3(get)]
    max_accel_mm_s2: f64,
    /// Time of the last impulse, seconds.
    #[pyo3(get)]
    duration_s: f64,
    /// The configuration lines for the tune's firmware and axis, or None
    /// when that firmware cannot run this shaper (see `config_problem`).
    #[pyo3(get)]
    config: Option<String>,
    /// Why the firmware cannot run it (None when `config` is given).
    #[pyo3(get)]
    config_problem: Option<String>,
    times: Vec<f64>,
    amplitudes: Vec<f64>,
}

#[pymethods]
impl PyCandidate {
    /// Impulse times, seconds from the first (a new float64 array).
    #[getter]
    fn times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, &self.times)
    }

    /// Impulse amplitudes, summing to 1 (a new float64 array).
    #[getter]
    fn amplitudes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, &self.amplitudes)
    }

    fn __len__(&self) -> usize {
        self.times.len()
    }

    fn __repr__(&self) -> String {
        let at = self
            .frequency_hz
            .map_or(String::new(), |f| format!(" {f:.1} Hz"));
        format!(
            "<inshape.Candidate {}{at}: vibrations {:.2} %, smoothing {:.4} mm>",
            self.name,
            100.0 * self.vibrations,
            self.smoothing_mm
        )
    }
}

impl PyCandidate {
    fn new(c: &Candidate) -> Self {
        let (config, config_problem) = (c.config.clone(), c.config_problem.clone());
        Self {
            name: c.name.clone(),
            frequency_hz: c.frequency_hz,
            damping: c.damping,
            vibrations: c.vibrations,
            vibrations_centroid: c.vibrations_centroid,
            smoothing_mm: c.smoothing_mm,
            max_accel_mm_s2: c.max_accel_mm_s2,
            duration_s: c.duration_s,
            config,
            config_problem,
            times: c.shaper.impulses.iter().map(|i| i.time).collect(),
            amplitudes: c.shaper.impulses.iter().map(|i| i.amplitude).collect(),
        }
    }
}

/// The custom Pareto front as arrays, one entry per point by increasing
/// smoothing (the same points as `TuneResult.pareto`). Fronts compare equal
/// when every point is, pickle, and `to_dict()` gives the columns as lists.
#[pyclass(frozen, eq, name = "ParetoFront", module = "inshape")]
#[derive(Clone, PartialEq)]
pub struct PyParetoFront {
    smoothing_mm: Vec<f64>,
    vibrations: Vec<f64>,
    vibrations_centroid: Vec<f64>,
    max_accel_mm_s2: Vec<f64>,
}

/// The state `PyParetoFront.__reduce__` pickles: the four columns.
type FrontState = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

/// Unpickles a [`PyParetoFront`].
#[pyfunction]
pub fn _front_from_state(state: FrontState) -> PyParetoFront {
    let (smoothing_mm, vibrations, vibrations_centroid, max_accel_mm_s2) = state;
    PyParetoFront {
        smoothing_mm,
        vibrations,
        vibrations_centroid,
        max_accel_mm_s2,
    }
}

#[pymethods]
impl PyParetoFront {
    /// Smoothing, mm, shape (points,) (a new array).
    #[getter]
    fn smoothing_mm<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, &self.smoothing_mm)
    }

    /// Remaining vibrations (reference measure), fractions.
    #[getter]
    fn vibrations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, &self.vibrations)
    }

    /// Remaining vibrations with the centroid clock, fractions.
    #[getter]
    fn vibrations_centroid<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, &self.vibrations_centroid)
    }

    /// max_accel, mm/s².
    #[getter]
    fn max_accel_mm_s2<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, &self.max_accel_mm_s2)
    }

    fn __len__(&self) -> usize {
        self.smoothing_mm.len()
    }

    /// The columns as lists, by name.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("smoothing_mm", self.smoothing_mm.clone())?;
        d.set_item("vibrations", self.vibrations.clone())?;
        d.set_item("vibrations_centroid", self.vibrations_centroid.clone())?;
        d.set_item("max_accel_mm_s2", self.max_accel_mm_s2.clone())?;
        Ok(d)
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let rebuild = py.import("inshape._native")?.getattr("_front_from_state")?;
        let state = (
            self.smoothing_mm.clone(),
            self.vibrations.clone(),
            self.vibrations_centroid.clone(),
            self.max_accel_mm_s2.clone(),
        )
            .into_pyobject(py)?;
        PyTuple::new(py, [rebuild, PyTuple::new(py, [state])?.into_any()])
    }

    fn __repr__(&self) -> String {
        let range = |v: &[f64], scale: f64, digits: usize| match (v.first(), v.last()) {
            (Some(a), Some(b)) => format!("{:.digits$} to {:.digits$}", scale * a, scale * b),
            _ => "-".into(),
        };
        format!(
            "<inshape.ParetoFront {} points: smoothing {} mm, vibrations {} %>",
            self.smoothing_mm.len(),
            range(&self.smoothing_mm, 1.0, 4),
            range(&self.vibrations, 100.0, 2)
        )
    }
}

/// What `inshape.tune` found: the fields of `inshape tune --format json`.
#[pyclass(frozen, name = "TuneResult", module = "inshape")]
pub struct PyTuneResult {
    /// The identified modes (list of `Peak`).
    #[pyo3(get)]
    peaks: Py<PyList>,
    /// Every family's pick, then the custom shaper (list of `Candidate`).
    #[pyo3(get)]
    candidates: Py<PyList>,
    /// What the reference selection rule picks.
    #[pyo3(get)]
    fixed_pick: Py<PyCandidate>,
    /// The custom shaper (None when none could be designed).
    #[pyo3(get)]
    custom: Option<Py<PyCandidate>>,
    /// The recommended candidate's name (a `shaper_type_x` value or
    /// "custom").
    #[pyo3(get)]
    recommended: String,
    recommendation: Py<PyCandidate>,
    /// What each firmware gets: its recommended candidate by firmware name
    /// ("klipper", "klipper-fork", "rrf", "rrf35", "marlin").
    #[pyo3(get)]
    recommendations: Py<PyDict>,
    /// The certified custom front by increasing smoothing (list of `Candidate`).
    #[pyo3(get)]
    pareto: Py<PyList>,
    /// The same front as arrays.
    #[pyo3(get)]
    front: Py<PyParetoFront>,
    /// What the user should know (reading, peaks, the recommendation).
    #[pyo3(get)]
    warnings: Vec<String>,
    /// The firmware the configurations are for ("all": every firmware, and
    /// no configuration text).
    #[pyo3(get)]
    firmware: &'static str,
    /// The axis the configurations are for ("x" or "y"; None when neither
    /// the file names nor `axis` say it, and then no candidate has config
    /// text).
    #[pyo3(get)]
    axis: Option<&'static str>,
    /// The text to paste: one section configuring every axis tuned (None
    /// when there is none, see `config_problem`).
    #[pyo3(get)]
    config: Option<String>,
    /// Why there is no `config`.
    #[pyo3(get)]
    config_problem: Option<String>,
    /// With files of both axes, each axis's result by its letter ("x",
    /// "y"); empty for a tune of one axis.
    #[pyo3(get)]
    axes: Py<PyDict>,
    /// With both axes and `shared` (or RepRapFirmware, whose M593 shapes
    /// every axis): the one shaper designed for the worst case over both
    /// axes' spectra; None otherwise.
    #[pyo3(get)]
    shared: Option<Py<PyTuneResult>>,
    json: String,
}

#[pymethods]
impl PyTuneResult {
    /// The recommended candidate for the chosen firmware.
    #[getter]
    fn recommendation(&self, py: Python<'_>) -> Py<PyCandidate> {
        self.recommendation.clone_ref(py)
    }

    /// The text `inshape tune --format json` prints.
    fn to_json(&self) -> String {
        self.json.clone()
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "<inshape.TuneResult recommended={} ({} peaks, {} front points)>",
            self.recommended,
            self.peaks.bind(py).len(),
            self.pareto.bind(py).len()
        )
    }
}

fn candidates<'py>(py: Python<'py>, list: &[Candidate]) -> PyResult<Bound<'py, PyList>> {
    let items = list
        .iter()
        .map(|c| Py::new(py, PyCandidate::new(c)))
        .collect::<PyResult<Vec<_>>>()?;
    PyList::new(py, items)
}

/// One result's Python object; `config` is its own paste, `json` its text.
fn result(
    py: Python<'_>,
    r: &TuneResult,
    firmware: Option<Firmware>,
    axis: Option<Axis>,
    config: Result<String, String>,
    json: String,
) -> PyResult<PyTuneResult> {
    let column = |f: fn(&Candidate) -> f64| -> Vec<f64> { r.pareto.iter().map(f).collect() };
    let front = PyParetoFront {
        smoothing_mm: column(|c| c.smoothing_mm),
        vibrations: column(|c| c.vibrations),
        vibrations_centroid: column(|c| c.vibrations_centroid),
        max_accel_mm_s2: column(|c| c.max_accel_mm_s2),
    };
    let peaks = r
        .peaks
        .iter()
        .map(|p| Py::new(py, PyPeak::from(p)))
        .collect::<PyResult<Vec<_>>>()?;
    let (config, config_problem) = match config {
        Ok(t) => (Some(t), None),
        Err(e) => (None, Some(e)),
    };
    let recommendations = PyDict::new(py);
    for rec in &r.recommendations {
        if let Some(c) = r.candidates.get(rec.index) {
            recommendations.set_item(rec.firmware.name(), Py::new(py, PyCandidate::new(c))?)?;
        }
    }
    Ok(PyTuneResult {
        peaks: PyList::new(py, peaks)?.unbind(),
        candidates: candidates(py, &r.candidates)?.unbind(),
        fixed_pick: Py::new(py, PyCandidate::new(&r.fixed_pick))?,
        custom: r
            .custom
            .as_ref()
            .map(|c| Py::new(py, PyCandidate::new(c)))
            .transpose()?,
        recommended: r.recommended.clone(),
        recommendation: Py::new(py, PyCandidate::new(r.recommendation()))?,
        recommendations: recommendations.unbind(),
        pareto: candidates(py, &r.pareto)?.unbind(),
        front: Py::new(py, front)?,
        warnings: r.warnings.clone(),
        firmware: Firmware::choice_name(firmware),
        axis: axis.map(Axis::key),
        config,
        config_problem,
        axes: PyDict::new(py).unbind(),
        shared: None,
        json,
    })
}

/// The Python object of a whole tune: one axis's result, or (several axes)
/// the configured result (the shared one, else the first axis's) with
/// `axes` and `shared` filled.
fn report_result(py: Python<'_>, report: &TuneReport) -> PyResult<PyTuneResult> {
    let firmware = report.firmware;
    let own = |r: &TuneResult| -> Result<String, String> {
        report.configured_of(r).and_then(|c| {
            c.config
                .clone()
                .ok_or_else(|| c.config_problem.clone().unwrap_or_default())
        })
    };
    let json = report.to_json();
    if let [one] = report.axes.as_slice() {
        return result(py, &one.result, firmware, one.axis, own(&one.result), json);
    }
    let axes = PyDict::new(py);
    for a in &report.axes {
        let key = a.axis.map_or("unknown", Axis::key);
        let single = result(
            py,
            &a.result,
            firmware,
            a.axis,
            own(&a.result),
            String::new(),
        )?;
        axes.set_item(key, Py::new(py, single)?)?;
    }
    let shared = report
        .shared
        .as_ref()
        .map(|s| {
            result(py, &s.result, firmware, None, own(&s.result), String::new())
                .and_then(|r| Py::new(py, r))
        })
        .transpose()?;
    let top = match (&report.shared, report.axes.first()) {
        (Some(s), _) => &s.result,
        (None, Some(a)) => &a.result,
        (None, None) => {
            return Err(usage_error(
                "the tune has no axis",
                "give at least one recording or spectrum",
            ))
        }
    };
    let mut out = result(py, top, firmware, None, report.config.clone(), json)?;
    out.warnings = report.warnings.clone();
    out.axes = axes.unbind();
    out.shared = shared;
    Ok(out)
}

/// One input: a file to read, or data already in memory.
enum Source {
    File(PathBuf),
    Data(InputFile),
}

/// Name of the `index`-th of `count` in-memory inputs.
fn data_source(index: usize, count: usize) -> String {
    if count == 1 {
        "<arrays>".into()
    } else {
        format!("<arrays {}>", index + 1)
    }
}

/// A dict of arrays as a recording (`time` with `accel` or
/// `accel_x`/`accel_y`/`accel_z`) or a spectrum (`freq` with `psd` or
/// `psd_x`/`psd_y`/`psd_z`/`psd_xyz`).
fn dict_input(py: Python<'_>, dict: &Bound<'_, PyDict>, source: &str) -> PyResult<Source> {
    let mut keys: Vec<String> = Vec::new();
    for k in dict.keys() {
        keys.push(
            k.extract::<String>()
                .map_err(|_| type_error("the keys of a data dict must be strings"))?,
        );
    }
    let get = |key: &str| -> PyResult<Option<Vec<f64>>> {
        dict.get_item(key)?.map(|v| vector(py, &v, key)).transpose()
    };
    let has = |k: &str| keys.iter().any(|x| x == k);
    let channels = |names: &[&str]| -> PyResult<Vec<Channel>> {
        names
            .iter()
            .map(|&n| {
                Ok(Channel {
                    name: n.to_string(),
                    values: get(n)?.unwrap_or_default(),
                })
            })
            .collect()
    };
    // What the dict is follows from any of its keys, so a missing `time`
    // or `freq` is named as missing rather than the others as unknown.
    const RECORDING: [&str; 5] = ["time", "accel", "accel_x", "accel_y", "accel_z"];
    const SPECTRUM: [&str; 6] = ["freq", "psd", "psd_x", "psd_y", "psd_z", "psd_xyz"];
    const LAYOUTS: &str = "a recording has \"time\" and \"accel\" (or \"accel_x\", \"accel_y\", \"accel_z\"), a spectrum \"freq\" and \"psd\" (or \"psd_x\", \"psd_y\", \"psd_z\", \"psd_xyz\")";
    let bad = |message: String| {
        to_py(
            py,
            TuneInputError::new(InputErrorCode::Columns, Some(source), message, LAYOUTS),
        )
    };
    let of = |set: &[&str]| keys.iter().filter(|k| set.contains(&k.as_str())).count();
    if let Some(k) = keys
        .iter()
        .find(|k| !RECORDING.contains(&k.as_str()) && !SPECTRUM.contains(&k.as_str()))
    {
        return Err(bad(format!("unknown key {k:?} in a data dict")));
    }
    let recording = match (of(&RECORDING), of(&SPECTRUM)) {
        (0, 0) => {
            return Err(bad(
                "a data dict needs \"time\" (a recording) or \"freq\" (a spectrum)".into(),
            ))
        }
        (_, 0) => true,
        (0, _) => false,
        _ => {
            return Err(bad(format!(
                "the keys {keys:?} mix a recording's and a spectrum's"
            )))
        }
    };
    if recording && !has("time") {
        return Err(bad(format!(
            "a recording dict needs \"time\" (seconds) beside {keys:?}"
        )));
    }
    if !recording && !has("freq") {
        return Err(bad(format!(
            "a spectrum dict needs \"freq\" (Hz) beside {keys:?}"
        )));
    }
    let exactly = |names: &[&str]| names.iter().all(|n| has(n)) && keys.len() == names.len() + 1;
    let file = if recording {
        let time = get("time")?.unwrap_or_default();
        let (format, names): (_, &[&str]) = if exactly(&["accel"]) {
            (RecordingFormat::Generic, &["accel"])
        } else if exactly(&["accel_x", "accel_y", "accel_z"]) {
            (
                RecordingFormat::KlipperRaw,
                &["accel_x", "accel_y", "accel_z"],
            )
        } else {
            return Err(bad(
                "a recording dict has \"time\" and either \"accel\" or all of \"accel_x\", \"accel_y\", \"accel_z\"".into(),
            ));
        };
        let r = Recording::new(source, format, time, channels(names)?, &[])
            .map_err(|e| to_py(py, e))?;
        InputFile::Recording(r)
    } else {
        let freq = get("freq")?.unwrap_or_default();
        let (layout, names, normalised): (_, &[&str], _) = if exactly(&["psd"]) {
            (SpectrumLayout::Generic, &["psd"], true)
        } else if exactly(&["psd_x", "psd_y", "psd_z", "psd_xyz"]) {
            (
                SpectrumLayout::Axes,
                &["psd_x", "psd_y", "psd_z", "psd_xyz"],
                false,
            )
        } else {
            return Err(bad(
                "a spectrum dict has \"freq\" and either \"psd\" or all of \"psd_x\", \"psd_y\", \"psd_z\", \"psd_xyz\"".into(),
            ));
        };
        let s = SpectrumFile::new(source, layout, freq, channels(names)?, normalised)
            .map_err(|e| to_py(py, e))?;
        InputFile::Spectrum(s)
    };
    Ok(Source::Data(file))
}

/// The inputs of `data`: one path, one dict, or a list or tuple of them.
fn sources(py: Python<'_>, data: &Bound<'_, PyAny>) -> PyResult<Vec<Source>> {
    let items: Vec<Bound<'_, PyAny>> =
        if data.is_instance_of::<PyList>() || data.is_instance_of::<PyTuple>() {
            data.try_iter()?.collect::<PyResult<_>>()?
        } else {
            vec![data.clone()]
        };
    if items.is_empty() {
        return Err(to_py(
            py,
            TuneInputError::new(
                InputErrorCode::NoFiles,
                None,
                "data is empty",
                "give a path, a dict of arrays, or a list of them",
            ),
        ));
    }
    let dicts = items
        .iter()
        .filter(|i| i.is_instance_of::<PyDict>())
        .count();
    let mut next = 0;
    items
        .iter()
        .map(|item| {
            if let Ok(dict) = item.cast::<PyDict>() {
                next += 1;
                dict_input(py, dict, &data_source(next - 1, dicts))
            } else if item.is_instance_of::<PyString>() || item.hasattr("__fspath__")? {
                Ok(Source::File(item.extract()?))
            } else {
                Err(type_error(format!(
                    "data must be a path (str or os.PathLike), a dict of arrays, or a list of them, not {}",
                    item.get_type().name()?
                )))
            }
        })
        .collect()
}

fn choice<T: std::str::FromStr<Err = Error>>(
    py: Python<'_>,
    value: Option<&str>,
) -> PyResult<Option<T>> {
    value
        .map(|v| v.parse::<T>().map_err(|e| to_py(py, e)))
        .transpose()
}

/// Tunes a shaper from accelerometer recordings or spectra, as
/// `inshape tune`: Welch spectrum, peaks with damping, the reference
/// fixed-family scan and pick, a custom shaper designed for the spectrum
/// with its certified Pareto front, and the recommendation.
///
/// `data` is a path (Klipper `raw_data_*.csv` recording, `resonances_*.csv`
/// or `calibration_data_*.csv` spectrum, gzip allowed), a dict of arrays
/// (a recording: `"time"` in seconds with `"accel"` or `"accel_x"`,
/// `"accel_y"`, `"accel_z"` in mm/s²; a spectrum: `"freq"` in Hz with
/// `"psd"` (used as given) or `"psd_x"`, `"psd_y"`, `"psd_z"`, `"psd_xyz"`
/// (Klipper's unnormalised columns)), or a list of them. Files of one axis
/// are scored worst case over them; files of both axes (by their names)
/// give each axis its own result in `axes` and one config section for both
/// (`shared=True`, and always for RepRapFirmware: one shaper for both, in
/// `shared`). `psd` ("x", "y", "z" or "xyz", default "xyz"), `axis` ("x" or
/// "y", default from the file names; without either no config text is
/// written), `firmware` ("klipper" (mainline), "klipper-fork", "rrf",
/// "rrf35", "marlin", or "all": what each firmware gets in
/// `recommendations`, and no config text), `drift` (0 to 0.2), `columns` (e.g. "time=1,accel=2" for
/// another tool's CSV), `point` (the custom front point whose config is
/// given), `max_smoothing` (mm), `max_vibrations` (fraction), `scv` (mm/s)
/// and `accel` (mm/s²) are the CLI's options; `timeout` is seconds (default
/// 120; at the limit the result found so far is returned, with a warning).
/// Raises `InputError` (with `file`, `line`, `column`) for a file or array
/// that cannot be used, `UsageError` for a bad option. The GIL is released
/// while tuning; Ctrl-C interrupts within a fraction of a second.
///
/// >>> import numpy as np, inshape
/// >>> f = np.arange(1, 129) * 1.5625  # the resonance test's bins, Hz
/// >>> psd = 1 / ((1 - (f / 45) ** 2) ** 2 + (0.2 * f / 45) ** 2)  # one mode at 45 Hz
/// >>> r = inshape.tune({"freq": f, "psd": psd}, axis="x")
/// >>> round(r.peaks[0].frequency_hz)
/// 45
/// >>> r.fixed_pick.name in ("zv", "mzv", "ei", "2hump_ei", "3hump_ei")
/// True
/// >>> r.front.smoothing_mm.shape == (len(r.pareto),)
/// True
/// >>> print(r.config.splitlines()[0])
/// [input_shaper]
#[pyfunction]
#[pyo3(
    signature = (data, *, psd = None, axis = None, firmware = None, drift = None, columns = None, timeout = None, shared = false, point = None, max_smoothing = None, max_vibrations = None, scv = 5.0, accel = 5000.0),
    text_signature = "(data, *, psd=None, axis=None, firmware='klipper', drift=0.03, columns=None, timeout=None, shared=False, point=None, max_smoothing=None, max_vibrations=None, scv=5.0, accel=5000.0)"
)]
#[allow(clippy::too_many_arguments)]
pub fn tune(
    py: Python<'_>,
    data: &Bound<'_, PyAny>,
    psd: Option<&Bound<'_, PyAny>>,
    axis: Option<&Bound<'_, PyAny>>,
    firmware: Option<&Bound<'_, PyAny>>,
    drift: Option<&Bound<'_, PyAny>>,
    columns: Option<&Bound<'_, PyAny>>,
    timeout: Option<&Bound<'_, PyAny>>,
    shared: bool,
    point: Option<usize>,
    max_smoothing: Option<f64>,
    max_vibrations: Option<f64>,
    scv: f64,
    accel: f64,
) -> PyResult<PyTuneResult> {
    let sources = sources(py, data)?;
    let psd: Option<PsdChoice> = choice(py, optional_text(psd, "psd")?.as_deref())?;
    let axis: Option<Axis> = choice(py, optional_text(axis, "axis")?.as_deref())?;
    let firmware = Firmware::choice(
        optional_text(firmware, "firmware")?
            .as_deref()
            .unwrap_or("klipper"),
    )
    .map_err(|e| to_py(py, e))?;
    let drift = optional_real(drift, "drift")?.unwrap_or(0.03);
    let columns: Columns =
        choice(py, optional_text(columns, "columns")?.as_deref())?.unwrap_or_default();
    let timeout = optional_real(timeout, "timeout")?;
    if point == Some(0) {
        return Err(usage_error(
            "point = 0 is not a point of the Pareto front (they count from 1)",
            "give point=1 for the first point",
        ));
    }
    // The same time limit as a design (and as the CLI's --timeout).
    let limit = RunOptions::with_timeout_seconds(timeout)
        .map_err(|e| to_py(py, e))?
        .timeout();
    let outcome = interruptible(py, move |cancel| -> Result<_, Error> {
        let start = Instant::now();
        let files = sources
            .into_iter()
            .map(|s| match s {
                Source::File(p) => read_file(&p, &columns),
                Source::Data(f) => Ok(f),
            })
            .collect::<Result<Vec<_>, _>>()?;
        let options = TuneOptions::default()
            .with_drift(drift)
            .with_firmware(firmware)
            .with_max_smoothing(max_smoothing)
            .with_max_vibrations(max_vibrations)
            .with_scv(scv)
            .with_accel(accel);
        let mut run = RunOptions::default()
            .without_timeout()
            .with_cancel_flag(Arc::clone(&cancel));
        if let Some(limit) = limit {
            run = run.with_deadline(start + limit);
        }
        let request = TuneRequest::new(options)
            .with_psd(psd)
            .with_axis(axis)
            .with_shared(shared)
            .with_point(point);
        library::run_files(files, &request, &run)
    })?;
    let report = outcome.map_err(|e| to_py(py, e))?;
    report_result(py, &report)
}
