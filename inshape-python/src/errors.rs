//! Library errors as the Python exceptions of `inshape._errors`, each carrying
//! the stable code and the hint the CLI shows.

use miette::Diagnostic;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use inshape::solve::SolveError;
use inshape::spec::SpecError;
use inshape::tune::input::TuneInputError;
use inshape::tune::TuneError;
use inshape::Error;

use crate::design::PyDesign;

/// The file name under which a dict spec is parsed: its positions point into
/// text the user never saw, so they are not reported.
pub const DICT_SOURCE: &str = "<dict>";

/// The Python exception for a library error.
pub fn to_py(py: Python<'_>, error: impl Into<Error>) -> PyErr {
    match build(py, error.into()) {
        Ok(e) => e,
        Err(e) => e,
    }
}

fn exception<'py>(
    py: Python<'py>,
    class: &str,
    message: &str,
    code: &str,
    hint: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let class = py.import("inshape._errors")?.getattr(class)?;
    let exc = class.call1((message,))?;
    exc.setattr("code", code)?;
    exc.setattr("hint", hint)?;
    Ok(exc)
}

fn build(py: Python<'_>, error: Error) -> PyResult<PyErr> {
    let code = error.code();
    let hint = error.help().map(|h| h.to_string()).unwrap_or_default();
    let exc = match error {
        Error::Spec(e) => spec_exception(py, &e, &hint)?,
        Error::Compile(e) => exception(py, "SpecError", &e.to_string(), code, &hint)?,
        Error::Solve(e @ SolveError::TimedOut { .. }) => {
            exception(py, "TimeoutError", &e.to_string(), code, &hint)?
        }
        Error::Solve(e) => exception(py, "SolveError", &e.to_string(), code, &hint)?,
        Error::TuneInput(e) => input_exception(py, &e, &hint)?,
        Error::Tune(e @ TuneError::TimedOut) => {
            exception(py, "TimeoutError", &e.to_string(), code, &hint)?
        }
        Error::Tune(e @ TuneError::Measure(_)) => {
            exception(py, "InputError", &e.to_string(), code, &hint)?
        }
        Error::NotCertified(design) => {
            let message = Error::NotCertified(design.clone()).to_string();
            let exc = exception(py, "NotCertified", &message, code, &hint)?;
            exc.setattr("design", Py::new(py, PyDesign::from(*design))?)?;
            exc
        }
        // Family, shaper, import, export, simulation and usage errors: a
        // request that does not make sense.
        e => exception(py, "UsageError", &e.to_string(), code, &hint)?,
    };
    Ok(PyErr::from_value(exc))
}

/// A spec error: file, line and column when they point into what the user wrote.
fn spec_exception<'py>(py: Python<'py>, e: &SpecError, hint: &str) -> PyResult<Bound<'py, PyAny>> {
    let location = e.location().filter(|l| l.file != DICT_SOURCE);
    let message = match (location, &e.key) {
        (Some(_), _) => e.to_string(),
        (None, Some(key)) => format!("`{key}`: {}", e.message),
        (None, None) => e.message.clone(),
    };
    let exc = exception(py, "SpecError", &message, e.code.as_str(), hint)?;
    exc.setattr("key", e.key.clone())?;
    exc.setattr("file", location.map(|l| l.file.clone()))?;
    let position = location.filter(|l| l.line > 0);
    exc.setattr("line", position.map(|l| l.line))?;
    exc.setattr("column", position.map(|l| l.column))?;
    Ok(exc)
}

/// A measurement input error: file, line and column where there is one.
fn input_exception<'py>(
    py: Python<'py>,
    e: &TuneInputError,
    hint: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let exc = exception(py, "InputError", &e.to_string(), e.code(), hint)?;
    exc.setattr("file", e.file.clone())?;
    exc.setattr("line", e.line)?;
    exc.setattr("column", e.column)?;
    Ok(exc)
}

/// An `inshape.UsageError` (a `ValueError`) for an argument of the right
/// type but an unusable value: the class every such fault raises, whichever
/// function it is given to (the library's own usage errors included).
pub fn usage_error(message: impl Into<String>, hint: &str) -> PyErr {
    let message = message.into();
    Python::attach(|py| {
        match exception(py, "UsageError", &message, "inshape::usage", hint) {
            Ok(exc) => PyErr::from_value(exc),
            // The package's own module is missing: still a ValueError.
            Err(_) => PyValueError::new_err(message),
        }
    })
}

/// A `TypeError` for an argument of the wrong type.
pub fn type_error(message: impl Into<String>) -> PyErr {
    PyTypeError::new_err(message.into())
}

/// A float as Python's `repr` writes it (`1e+300`, `-1.0`, `nan`), for
/// messages about the caller's own arguments.
pub fn py_float(v: f64) -> String {
    if v.is_nan() {
        return "nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf" } else { "-inf" }.into();
    }
    // The shortest digits that read back as `v`, and their exponent.
    let scientific = format!("{v:e}");
    let (mantissa, exponent) = scientific.split_once('e').unwrap_or((&scientific, "0"));
    let exponent: i32 = exponent.parse().unwrap_or(0);
    if (-4..16).contains(&exponent) {
        let fixed = format!("{v}");
        if fixed.contains('.') {
            fixed
        } else {
            fixed + ".0"
        }
    } else {
        let sign = if exponent < 0 { '-' } else { '+' };
        format!("{mantissa}e{sign}{:02}", exponent.abs())
    }
}

/// An integer argument named `name` that must fit `T` (a count, a degree),
/// or the `UsageError` (for a negative or huge value) or `TypeError` (for a
/// non-integer) that names it.
pub fn integer<T: TryFrom<i64>>(value: &Bound<'_, PyAny>, name: &str, what: &str) -> PyResult<T> {
    if value.is_instance_of::<pyo3::types::PyBool>() {
        return Err(type_error(format!("{name} must be an integer, not bool")));
    }
    let too_large = || {
        usage_error(
            format!("{name} = {value} is not {what}"),
            &format!("give {name} as {what}"),
        )
    };
    let n: i64 = value.extract().map_err(|_| {
        if value.is_instance_of::<pyo3::types::PyInt>() {
            return too_large();
        }
        type_error(format!(
            "{name} must be an integer, not {}",
            type_name(value)
        ))
    })?;
    T::try_from(n).map_err(|_| too_large())
}

/// The Python type name of `value`, for messages.
fn type_name(value: &Bound<'_, PyAny>) -> String {
    value
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// A real-number argument named `name` (a float, an int or a NumPy scalar),
/// or a `TypeError` that names it (PyO3's own conversion error does not).
pub fn real(value: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    if value.is_instance_of::<pyo3::types::PyBool>() {
        return Err(type_error(format!(
            "{name} must be a real number, not bool"
        )));
    }
    value.extract::<f64>().map_err(|_| {
        type_error(format!(
            "{name} must be a real number, not {}",
            type_name(value)
        ))
    })
}

/// [`real`] of an optional argument (None stays None).
pub fn optional_real(value: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<f64>> {
    value.map(|v| real(v, name)).transpose()
}

/// A string argument named `name`, or a `TypeError` that names it.
pub fn text(value: &Bound<'_, PyAny>, name: &str) -> PyResult<String> {
    value
        .extract::<String>()
        .map_err(|_| type_error(format!("{name} must be a string, not {}", type_name(value))))
}

/// [`text`] of an optional argument (None stays None).
pub fn optional_text(value: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<String>> {
    value.map(|v| text(v, name)).transpose()
}
