//! NumPy arrays in and out: any 1-D array-like of real numbers (lists,
//! integer arrays, strided views) is accepted and copied; anything else is a
//! `TypeError` (the wrong type) or `inshape.UsageError` (a `ValueError`: the
//! wrong shape, a value that is not finite), never a panic.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyString};

use crate::errors::{py_float, type_error, usage_error};

/// The values of a 1-D array-like of finite real numbers named `name`.
pub fn vector(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    with_vector(py, obj, name, <[f64]>::to_vec)
}

/// `f` of the values of a 1-D array-like of finite real numbers named
/// `name`, lent while the GIL is held (a contiguous float64 array is not
/// copied).
pub fn with_vector<R>(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
    f: impl FnOnce(&[f64]) -> R,
) -> PyResult<R> {
    if obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() {
        return Err(type_error(format!(
            "{name} must be a 1-D array of numbers, not a string"
        )));
    }
    let np = py.import("numpy")?;
    let array = np
        .call_method1("asarray", (obj,))
        .map_err(|_| type_error(format!("{name} must be a 1-D array of numbers")))?;
    let kind: String = array.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "b" | "i" | "u" | "f") {
        return Err(type_error(format!(
            "{name} must hold real numbers, not dtype {}",
            array.getattr("dtype")?.str()?
        )));
    }
    let ndim: usize = array.getattr("ndim")?.extract()?;
    if ndim != 1 {
        return Err(usage_error(
            format!(
                "{name} must be 1-D, not of shape {}",
                array.getattr("shape")?.str()?
            ),
            "give a 1-D array (numpy.ravel flattens one)",
        ));
    }
    // A copy only when the array is strided or of another dtype.
    let array = np.call_method1("ascontiguousarray", (array, "float64"))?;
    let array = array.cast::<PyArray1<f64>>()?.readonly();
    let copied: Vec<f64>;
    let values = match array.as_slice() {
        Ok(slice) => slice,
        // Not reached after `ascontiguousarray`; walking the strides is always right.
        Err(_) => {
            copied = array.as_array().iter().copied().collect();
            &copied
        }
    };
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(usage_error(
            format!(
                "{name}[{i}] is {}; every value must be finite",
                py_float(values[i])
            ),
            "remove or replace the NaN and infinite values",
        ));
    }
    Ok(f(values))
}

/// A finite float argument named `name`.
pub fn finite(value: f64, name: &str) -> PyResult<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(usage_error(
            format!("{name} must be finite, not {}", py_float(value)),
            &format!("give {name} as a finite number"),
        ))
    }
}

/// A fresh NumPy array holding `values`.
pub fn array<'py>(py: Python<'py>, values: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, values)
}
