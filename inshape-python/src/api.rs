//! The module's functions: each converts its arguments, calls the library
//! (long solves through [`crate::run::interruptible`]) and converts back.

use std::f64::consts::PI;

use pyo3::prelude::*;

use inshape::builtin::{self as named, BuiltinRequest, Family, PublishedFit};
use inshape::sensitivity::Curve;
use inshape::shaper::Shaper;
use inshape::{Design, Error, RunOptions};

use crate::arrays::vector;
use crate::design::{PyCertificate, PyDesign, PyInsensitivity};
use crate::errors::{
    integer, optional_real, optional_text, py_float, real, text, to_py, usage_error,
};
use crate::run::interruptible;
use crate::source::spec_from;

/// Run options from the `timeout` argument, seconds (`None`: the CLI's
/// default, 120 s).
pub fn options(py: Python<'_>, timeout: Option<&Bound<'_, PyAny>>) -> PyResult<RunOptions> {
    let timeout = optional_real(timeout, "timeout")?;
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
pub fn design(
    py: Python<'_>,
    spec: &Bound<'_, PyAny>,
    timeout: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyDesign> {
    let spec = spec_from(py, spec)?;
    let options = options(py, timeout)?;
    let designed = spec.clone();
    let result = interruptible(py, move |cancel| {
        inshape::design_with(&designed, &options.with_cancel_flag(cancel))
            .and_then(Design::certified)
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
// The defaults apply inside (each argument is converted there, so that a
// TypeError names it); the signature Python shows states them.
#[pyo3(
    signature = (name, frequency, damping = None, *, humps = None, limit = None, fit = None, timeout = None),
    text_signature = "(name, frequency, damping=0.0, *, humps=None, limit=None, fit=None, timeout=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn builtin(
    py: Python<'_>,
    name: &Bound<'_, PyAny>,
    frequency: &Bound<'_, PyAny>,
    damping: Option<&Bound<'_, PyAny>>,
    humps: Option<&Bound<'_, PyAny>>,
    limit: Option<&Bound<'_, PyAny>>,
    fit: Option<&Bound<'_, PyAny>>,
    timeout: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyDesign> {
    let family: Family = text(name, "name")?.parse().map_err(|e| to_py(py, e))?;
    let frequency = real(frequency, "frequency")?;
    let damping = optional_real(damping, "damping")?.unwrap_or(0.0);
    let limit = optional_real(limit, "limit")?;
    let fit = optional_text(fit, "fit")?;
    let humps = humps
        .map(|h| integer::<u32>(h, "humps", "a number of humps (1 to 16)"))
        .transpose()?;
    let fit = match fit.as_deref() {
        None => None,
        Some("paper") => Some(PublishedFit::Paper),
        Some(other) => {
            return Err(usage_error(
                format!("fit must be None or \"paper\", not {other:?}"),
                "give fit=\"paper\" for Table 1's fit, or leave it out for the exact shaper",
            ))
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
        named::builtin_with(&request, options.with_cancel_flag(cancel)).and_then(Design::certified)
    })?;
    design_result(py, result, spec)
}

/// A validated shaper from times (seconds) and amplitudes.
pub fn shaper_from(
    py: Python<'_>,
    times: &Bound<'_, PyAny>,
    amplitudes: &Bound<'_, PyAny>,
) -> PyResult<Shaper> {
    let t = vector(py, times, "times")?;
    let a = vector(py, amplitudes, "amplitudes")?;
    if t.len() != a.len() {
        return Err(usage_error(
            format!(
                "times and amplitudes differ in length ({} and {})",
                t.len(),
                a.len()
            ),
            "give one amplitude per impulse time",
        ));
    }
    Shaper::from_parts(&t, &a).map_err(|e| to_py(py, e))
}

/// Insensitivity I(limit) of a design: the contiguous band of normalised
/// frequency (over `design.frequency`) around 1 where V <= `limit`.
///
/// >>> import inshape
/// >>> i = inshape.insensitivity(inshape.builtin("ei", 50.0), 0.05)
/// >>> round(i.low, 3), round(i.high, 3)
/// (0.8, 1.2)
#[pyfunction]
#[pyo3(signature = (design, limit = None), text_signature = "(design, limit=0.05)")]
pub fn insensitivity(
    design: &PyDesign,
    limit: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyInsensitivity> {
    let limit = optional_real(limit, "limit")?.unwrap_or(0.05);
    if !(limit.is_finite() && limit > 0.0 && limit < 1.0) {
        return Err(usage_error(
            format!("limit must be in (0, 1), not {}", py_float(limit)),
            "give the vibration limit as a fraction, e.g. 0.05",
        ));
    }
    let d = &design.inner;
    let curve = Curve::new(&d.shaper_in_periods(), 2.0 * PI, d.damping);
    Ok(PyInsensitivity::from(&curve.insensitivity(limit)))
}

/// `shaper` with amplitudes summing to 1: divided by their sum, with a
/// warning, when they do not.
pub fn normalised(py: Python<'_>, shaper: Shaper) -> PyResult<Shaper> {
    let sum = shaper.amplitude_sum();
    if (sum - 1.0).abs() <= 1e-9 {
        return Ok(shaper);
    }
    let shaper = shaper.normalized().map_err(|e| to_py(py, e))?;
    py.import("warnings")?.call_method1(
        "warn",
        (format!(
            "the amplitudes sum to {}, not 1; using them divided by their sum",
            py_float(sum)
        ),),
    )?;
    Ok(shaper)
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
    timeout: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyCertificate> {
    let spec = spec_from(py, spec)?;
    let shaper = normalised(py, shaper_from(py, times, amplitudes)?)?;
    let f0 = spec.reference().frequency;
    let options = options(py, timeout)?;
    let certificate = interruptible(py, move |cancel| {
        inshape::certify_shaper(&spec, &shaper, &options.with_cancel_flag(cancel))
    })?
    .map_err(|e| to_py(py, e))?;
    Ok(PyCertificate::new(certificate, f0))
}
