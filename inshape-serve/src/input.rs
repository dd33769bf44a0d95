//! Reading a request: its body under the cap, its query, and a spec given as
//! TOML text or as a JSON object with the same keys.

use axum::body::{Body, Bytes};
use axum::http::{header, HeaderMap};
use inshape::spec::Spec;
use serde_json::Value;
use toml_edit::{ArrayOfTables, DocumentMut, Item, Table};

use crate::problem::ApiError;

/// The name a spec sent as TOML goes by in messages (`spec.toml:3:9: ...`).
pub const SPEC_FILE: &str = "spec.toml";

/// The body, at most `limit` bytes (413 past it: the rest is not read).
pub async fn read_body(body: Body, limit: usize) -> Result<Bytes, ApiError> {
    axum::body::to_bytes(body, limit).await.map_err(|e| {
        let inner = e.into_inner();
        if inner
            .downcast_ref::<http_body_util::LengthLimitError>()
            .is_some()
        {
            ApiError::too_large(limit)
        } else {
            ApiError::usage(
                format!("the request body could not be read: {inner}"),
                "send the whole body",
            )
        }
    })
}

/// The query's `key=value` pairs; a key that is not in `known` is refused
/// (a typo never passes silently, as in a spec).
pub fn query(raw: Option<&str>, known: &[&str]) -> Result<Vec<(String, String)>, ApiError> {
    let pairs: Vec<(String, String)> =
        serde_urlencoded::from_str(raw.unwrap_or("")).map_err(|e| {
            ApiError::usage(
                format!("the query string is malformed: {e}"),
                "write it as key=value&key=value",
            )
        })?;
    if let Some((k, _)) = pairs.iter().find(|(k, _)| !known.contains(&k.as_str())) {
        return Err(ApiError::usage(
            format!("unknown query parameter `{k}`"),
            format!("the parameters here are {}", known.join(", ")),
        ));
    }
    Ok(pairs)
}

/// The value of `key` in `pairs`, if given.
pub fn param<'a>(pairs: &'a [(String, String)], key: &str) -> Option<&'a str> {
    pairs
        .iter()
        .rev()
        .find(|(k, _)| k == key)
        .map(|(_, v)| v.as_str())
}

/// How a spec was sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpecKind {
    /// TOML text (`application/toml`, `text/plain` or no type).
    Toml,
    /// A JSON object with the spec's keys (`application/json`).
    Json,
}

/// Whether `headers` say JSON.
pub fn is_json(headers: &HeaderMap) -> bool {
    headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|t| {
            t.split(';')
                .next()
                .unwrap_or("")
                .trim()
                .eq_ignore_ascii_case("application/json")
        })
}

/// UTF-8 text of a body.
pub fn text(bytes: &[u8], what: &str) -> Result<String, ApiError> {
    String::from_utf8(bytes.to_vec()).map_err(|e| {
        ApiError::usage(
            format!(
                "{what} is not UTF-8 text (a bad byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
            "send the text as UTF-8",
        )
    })
}

/// The spec's TOML text from a body of either kind.
pub fn spec_text(bytes: &[u8], kind: SpecKind) -> Result<String, ApiError> {
    match kind {
        SpecKind::Toml => text(bytes, "the spec"),
        SpecKind::Json => {
            let value: Value = serde_json::from_slice(bytes).map_err(|e| {
                ApiError::usage(
                    format!("the spec is not valid JSON: {e}"),
                    "send a JSON object with the spec's keys, e.g. {\"mode\": [{\"frequency\": 50}], \"curve\": {\"humps\": 2, \"limit\": 0.05}}",
                )
            })?;
            Ok(json_to_toml(&value)?.to_string())
        }
    }
}

/// Parses a spec; errors of a JSON spec name its key, not a line of the
/// TOML it was turned into.
pub fn parse_spec(text: &str, kind: SpecKind) -> Result<Spec, ApiError> {
    inshape::spec::parse(text, SPEC_FILE).map_err(|s| {
        let json = kind == SpecKind::Json;
        let message = match (&s.key, json) {
            (Some(key), true) => Some(format!("`{key}`: {}", s.message)),
            (None, true) => Some(s.message.clone()),
            _ => None,
        };
        let mut api = ApiError::from(s);
        if let Some(message) = message {
            api.message = message;
            (api.file, api.line, api.column) = (None, None, None);
        }
        api
    })
}

fn json_error(message: String) -> ApiError {
    ApiError::usage(
        message,
        "a spec in JSON has the keys of the TOML format: objects for tables, arrays of objects for [[mode]] and [[band]], no nulls",
    )
}

/// A JSON object as a TOML document: objects become tables, arrays of
/// objects arrays of tables.
fn json_to_toml(value: &Value) -> Result<DocumentMut, ApiError> {
    let Value::Object(map) = value else {
        return Err(json_error("a spec in JSON must be an object".into()));
    };
    let mut doc = DocumentMut::new();
    fill(doc.as_table_mut(), map, "")?;
    Ok(doc)
}

fn fill(
    table: &mut Table,
    map: &serde_json::Map<String, Value>,
    path: &str,
) -> Result<(), ApiError> {
    for (key, v) in map {
        let here = if path.is_empty() {
            key.clone()
        } else {
            format!("{path}.{key}")
        };
        let item = match v {
            Value::Object(m) => {
                let mut sub = Table::new();
                fill(&mut sub, m, &here)?;
                Item::Table(sub)
            }
            Value::Array(a) if !a.is_empty() && a.iter().all(Value::is_object) => {
                let mut tables = ArrayOfTables::new();
                for (i, o) in a.iter().enumerate() {
                    let mut sub = Table::new();
                    if let Value::Object(m) = o {
                        fill(&mut sub, m, &format!("{here}[{i}]"))?;
                    }
                    tables.push(sub);
                }
                Item::ArrayOfTables(tables)
            }
            other => Item::Value(scalar(other, &here)?),
        };
        table.insert(key, item);
    }
    Ok(())
}

fn scalar(v: &Value, path: &str) -> Result<toml_edit::Value, ApiError> {
    Ok(match v {
        Value::Null => {
            return Err(json_error(format!(
                "`{path}` is null; leave the key out instead"
            )))
        }
        Value::Bool(b) => (*b).into(),
        Value::Number(n) => match n.as_i64() {
            Some(i) => i.into(),
            None => n.as_f64().unwrap_or(f64::NAN).into(),
        },
        Value::String(s) => s.as_str().into(),
        Value::Array(a) => {
            let mut out = toml_edit::Array::new();
            for (i, x) in a.iter().enumerate() {
                out.push(scalar(x, &format!("{path}[{i}]"))?);
            }
            toml_edit::Value::Array(out)
        }
        Value::Object(m) => {
            let mut t = toml_edit::InlineTable::new();
            for (k, x) in m {
                t.insert(k, scalar(x, &format!("{path}.{k}"))?);
            }
            toml_edit::Value::InlineTable(t)
        }
    })
}
