//! A spec from Python: TOML text, a path, or a dict with the spec's keys
//! (written as TOML and parsed like a file, so every rule and error code is
//! the same).

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use inshape::spec::{self, Spec, SpecError, SpecErrorCode};
use inshape::Error;

use crate::errors::{to_py, type_error, DICT_SOURCE};

/// The name under which TOML text given as a string is parsed.
const TEXT_SOURCE: &str = "<string>";

/// Parses `spec` (str: TOML text; `os.PathLike`: a file; dict: the spec's keys).
pub fn spec_from(py: Python<'_>, spec: &Bound<'_, PyAny>) -> PyResult<Spec> {
    let parsed = if let Ok(text) = spec.cast::<PyString>() {
        spec::parse(&text.extract::<String>()?, TEXT_SOURCE).map_err(Error::from)
    } else if let Ok(dict) = spec.cast::<PyDict>() {
        dict_spec(dict)
    } else if spec.hasattr("__fspath__")? {
        let path: std::path::PathBuf = spec.extract()?;
        spec::load(path).map_err(Error::from)
    } else {
        return Err(type_error(format!(
            "spec must be TOML text (str), a pathlib.Path or a dict, not {}",
            spec.get_type().name()?
        )));
    };
    parsed.map_err(|e| to_py(py, e))
}

fn dict_spec(dict: &Bound<'_, PyDict>) -> Result<Spec, Error> {
    let table = table(dict, "")?;
    let text = toml::to_string(&table).map_err(|e| {
        SpecError::new(
            SpecErrorCode::WrongType,
            None,
            format!("the dict cannot be written as TOML: {e}"),
            "give tables as dicts, arrays of tables as lists of dicts",
        )
    })?;
    Ok(spec::parse(&text, DICT_SOURCE)?)
}

fn wrong_type(key: &str, what: String) -> SpecError {
    SpecError::new(
        SpecErrorCode::WrongType,
        Some(key.to_string()),
        what,
        "give strings, numbers, booleans, dicts (tables) and lists (arrays)",
    )
}

fn table(dict: &Bound<'_, PyDict>, prefix: &str) -> Result<toml::Table, SpecError> {
    let mut out = toml::Table::new();
    for (k, v) in dict.iter() {
        let Ok(name) = k.cast::<PyString>().map(|s| s.to_string()) else {
            return Err(wrong_type(
                prefix.trim_end_matches('.'),
                format!("a key is not a string: {k}"),
            ));
        };
        let key = if prefix.is_empty() {
            name.clone()
        } else {
            format!("{prefix}.{name}")
        };
        out.insert(name, value(&v, &key)?);
    }
    Ok(out)
}

fn value(v: &Bound<'_, PyAny>, key: &str) -> Result<toml::Value, SpecError> {
    use toml::Value;
    if v.is_instance_of::<PyBool>() {
        return Ok(Value::Boolean(v.is_truthy().unwrap_or(false)));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(Value::String(s.to_string()));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        return table(d, key).map(Value::Table);
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items = v
            .try_iter()
            .map_err(|e| wrong_type(key, e.to_string()))?
            .enumerate()
            .map(|(i, item)| {
                let item = item.map_err(|e| wrong_type(key, e.to_string()))?;
                value(&item, &format!("{key}[{i}]"))
            })
            .collect::<Result<Vec<_>, _>>()?;
        return Ok(Value::Array(items));
    }
    // NumPy scalars by their dtype; integers stay integers (the spec tells
    // counts from numbers).
    let kind = v
        .getattr("dtype")
        .and_then(|d| d.getattr("kind"))
        .and_then(|k| k.extract::<String>())
        .ok();
    let integer = v.is_instance_of::<PyInt>() || matches!(kind.as_deref(), Some("i" | "u"));
    let float = v.is_instance_of::<PyFloat>() || kind.as_deref() == Some("f");
    if kind.as_deref() == Some("b") {
        return Ok(Value::Boolean(v.is_truthy().unwrap_or(false)));
    }
    if integer {
        return v
            .extract::<i64>()
            .map(Value::Integer)
            .map_err(|_| wrong_type(key, format!("the integer {v} is too large")));
    }
    if float {
        if let Ok(x) = v.extract::<f64>() {
            return Ok(Value::Float(x));
        }
    }
    let type_name = v
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into());
    Err(wrong_type(
        key,
        format!("a {type_name} is not a spec value"),
    ))
}
