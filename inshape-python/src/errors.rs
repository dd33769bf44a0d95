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

/// A `ValueError` for an argument that is of the right type but unusable.
pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// A `TypeError` for an argument of the wrong type.
pub fn type_error(message: impl Into<String>) -> PyErr {
    PyTypeError::new_err(message.into())
}
