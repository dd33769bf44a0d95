//! The native half of the `inshape` Python package (`inshape._native`);
//! the pure-Python package around it re-exports the API and defines the
//! exceptions.

mod api;
mod arrays;
mod design;
mod errors;
mod run;
mod source;
mod study;
mod tune;
mod vibration;

use pyo3::prelude::*;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<design::PyDesign>()?;
    m.add_class::<design::PyCertificate>()?;
    m.add_class::<design::PyFeature>()?;
    m.add_class::<design::PyInsensitivity>()?;
    m.add_class::<design::PyBandCheck>()?;
    m.add_class::<study::PySweep>()?;
    m.add_class::<study::PyFit>()?;
    m.add_class::<study::PySimulation>()?;
    m.add_function(wrap_pyfunction!(api::design, m)?)?;
    m.add_function(wrap_pyfunction!(api::builtin, m)?)?;
    m.add_function(wrap_pyfunction!(vibration::vibration, m)?)?;
    m.add_function(wrap_pyfunction!(api::insensitivity, m)?)?;
    m.add_function(wrap_pyfunction!(api::check, m)?)?;
    m.add_function(wrap_pyfunction!(study::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(study::simulate, m)?)?;
    m.add_class::<tune::PyTuneResult>()?;
    m.add_class::<tune::PyCandidate>()?;
    m.add_class::<tune::PyPeak>()?;
    m.add_class::<tune::PyParetoFront>()?;
    m.add_function(wrap_pyfunction!(tune::tune, m)?)?;
    // What pickles rebuild their objects with.
    m.add_function(wrap_pyfunction!(design::_design_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(study::_fit_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(tune::_front_from_state, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
