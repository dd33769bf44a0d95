//! A spec from Python: TOML text, a path, or a dict with the spec's keys
//! (written as TOML and parsed like a file, so every rule and error code is
//! the same).

use std::path::Path;

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use inshape::spec::{self, Spec, SpecError, SpecErrorCode};
use inshape::Error;

use crate::errors::{to_py, type_error, DICT_SOURCE};

/// The name under which TOML text given as a string is parsed.
const TEXT_SOURCE: &str = "<string>";

/// Deepest nesting of tables and arrays a dict spec may have: the spec
/// format needs three levels (`band[0].ratio[1]`); the limit keeps hostile
/// nesting far from the stack's end.
const MAX_DEPTH: usize = 32;

/// Parses `spec` (str: TOML text, or the path of an existing file;
/// `os.PathLike`: a file; dict: the spec's keys).
pub fn spec_from(py: Python<'_>, spec: &Bound<'_, PyAny>) -> PyResult<Spec> {
    let parsed = if let Ok(text) = spec.cast::<PyString>() {
        text_or_path(&text.extract::<String>()?)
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

/// A string is TOML text, unless it is one line naming an existing file
/// (`design("specs/zv.toml")`); one line that looks like a file name but
/// names none is reported as the missing file, not as bad TOML.
fn text_or_path(text: &str) -> Result<Spec, Error> {
    let one_line = !text.contains('\n');
    if one_line && !text.trim().is_empty() && Path::new(text).is_file() {
        return Ok(spec::load(text)?);
    }
    if one_line && looks_like_path(text) {
        return Err(SpecError::new(
            SpecErrorCode::Unreadable,
            None,
            format!("`{text}` names no file (a one-line string that is not TOML is read as a path)"),
            "check the path (relative paths start at the current directory, os.getcwd()), or give the spec's TOML text",
        )
        .into());
    }
    Ok(spec::parse(text, TEXT_SOURCE)?)
}

/// A one-line string no spec's TOML text could be: no `=` or `[`, and a
/// `.toml` ending or a path separator.
fn looks_like_path(text: &str) -> bool {
    let t = text.trim();
    !t.contains('=')
        && !t.starts_with('[')
        && (t.to_ascii_lowercase().ends_with(".toml") || t.contains('/') || t.contains('\\'))
}

fn dict_spec(dict: &Bound<'_, PyDict>) -> Result<Spec, Error> {
    let table = table(dict, "", &mut Vec::new())?;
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

/// The containers (dicts, lists) on the way from the spec to the value being
/// converted, by address: a container met again contains itself.
type Ancestors = Vec<usize>;

/// Enters the container `v` at `key`: an error if it is already on the
/// path (the dict contains itself) or the nesting is deeper than [`MAX_DEPTH`].
fn enter(v: &Bound<'_, PyAny>, key: &str, path: &mut Ancestors) -> Result<(), SpecError> {
    let id = v.as_ptr() as usize;
    let at = if key.is_empty() { "the spec" } else { key };
    if path.contains(&id) {
        return Err(SpecError::new(
            SpecErrorCode::WrongType,
            (!key.is_empty()).then(|| key.to_string()),
            format!(
                "{at} contains itself (a dict or list that holds itself cannot be written as TOML)"
            ),
            "build the spec from fresh dicts and lists",
        ));
    }
    if path.len() >= MAX_DEPTH {
        return Err(SpecError::new(
            SpecErrorCode::WrongType,
            (!key.is_empty()).then(|| key.to_string()),
            format!("{at} is nested more than {MAX_DEPTH} dicts and lists deep"),
            "a spec nests at most three levels (`band[0].ratio`); give tables as dicts, arrays as lists of values",
        ));
    }
    path.push(id);
    Ok(())
}

fn table(
    dict: &Bound<'_, PyDict>,
    prefix: &str,
    path: &mut Ancestors,
) -> Result<toml::Table, SpecError> {
    enter(dict.as_any(), prefix, path)?;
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
        out.insert(name, value(&v, &key, path)?);
    }
    path.pop();
    Ok(out)
}

fn value(v: &Bound<'_, PyAny>, key: &str, path: &mut Ancestors) -> Result<toml::Value, SpecError> {
    use toml::Value;
    if v.is_instance_of::<PyBool>() {
        return Ok(Value::Boolean(v.is_truthy().unwrap_or(false)));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(Value::String(s.to_string()));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        return table(d, key, path).map(Value::Table);
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        enter(v, key, path)?;
        let items = v
            .try_iter()
            .map_err(|e| wrong_type(key, e.to_string()))?
            .enumerate()
            .map(|(i, item)| {
                let item = item.map_err(|e| wrong_type(key, e.to_string()))?;
                value(&item, &format!("{key}[{i}]"), path)
            })
            .collect::<Result<Vec<_>, _>>()?;
        path.pop();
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
