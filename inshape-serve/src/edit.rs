//! The designer's form: reading a spec's keys for the form controls, and
//! writing a control's value back into the TOML text with its comments,
//! order and layout kept (toml_edit).

use axum::body::Body;
use axum::extract::State;
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use serde_json::{json, Value};
use toml_edit::{DocumentMut, Item, Table};

use crate::app::App;
use crate::input;
use crate::problem::ApiError;

/// One step of a key path: a key or an index into an array of tables.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum Step {
    Key(String),
    Index(usize),
}

/// One change: `value` at `path` (null removes the key), or with `append`
/// a new table at the end of the array of tables at `path`, or with
/// `remove` the table at `path` (ending in an index).
#[derive(Debug, Deserialize)]
struct Change {
    path: Vec<Step>,
    #[serde(default)]
    value: Option<Value>,
    #[serde(default)]
    append: Option<Ordered>,
    #[serde(default)]
    remove: bool,
}

/// A JSON object's entries in the order written (a new table's keys keep
/// the order the form sends them in).
#[derive(Debug)]
struct Ordered(Vec<(String, Value)>);

impl<'de> Deserialize<'de> for Ordered {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Entries;
        impl<'de> serde::de::Visitor<'de> for Entries {
            type Value = Ordered;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an object of a new table's keys")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<Ordered, A::Error> {
                let mut out = Vec::new();
                while let Some(entry) = map.next_entry::<String, Value>()? {
                    out.push(entry);
                }
                Ok(Ordered(out))
            }
        }
        d.deserialize_map(Entries)
    }
}

#[derive(Debug, Deserialize)]
struct EditRequest {
    text: String,
    changes: Vec<Change>,
}

fn syntax(e: &toml_edit::TomlError) -> ApiError {
    ApiError::usage(
        format!(
            "the spec is not valid TOML, so the form cannot change it: {}",
            e.message()
        ),
        "fix the TOML in the editor first",
    )
}

fn bad_path(path: &[Step]) -> ApiError {
    ApiError::usage(
        format!("no such place in the spec: {path:?}"),
        "a path is keys and indices into arrays of tables, e.g. [\"mode\", 0, \"frequency\"]",
    )
}

/// A JSON value as a TOML value (numbers, strings, booleans, arrays).
fn toml_value(v: &Value) -> Option<toml_edit::Value> {
    Some(match v {
        Value::Bool(b) => (*b).into(),
        Value::Number(n) => match n.as_i64() {
            Some(i) => i.into(),
            None => n.as_f64()?.into(),
        },
        Value::String(s) => s.as_str().into(),
        Value::Array(a) => {
            let mut out = toml_edit::Array::new();
            for x in a {
                out.push(toml_value(x)?);
            }
            toml_edit::Value::Array(out)
        }
        _ => return None,
    })
}

/// The table at `path` (keys, each optionally followed by an index into an
/// array of tables); a missing plain table is created.
fn table_at<'a>(table: &'a mut Table, path: &[Step]) -> Option<&'a mut Table> {
    let mut here = table;
    let mut steps = path.iter().peekable();
    while let Some(step) = steps.next() {
        let Step::Key(key) = step else { return None };
        here = match steps.peek() {
            Some(Step::Index(i)) => {
                let i = *i;
                steps.next();
                here.get_mut(key)?.as_array_of_tables_mut()?.get_mut(i)?
            }
            _ => {
                if !here.contains_key(key) {
                    here.insert(key, Item::Table(Table::new()));
                }
                here.get_mut(key)?.as_table_mut()?
            }
        };
    }
    Some(here)
}

/// The longest key path of a spec (`curve.zero[2].damping` is four steps).
const MAX_PATH: usize = 6;

fn apply(doc: &mut DocumentMut, change: &Change) -> Result<(), ApiError> {
    let path = &change.path;
    if path.is_empty() || path.len() > MAX_PATH {
        return Err(bad_path(path));
    }
    if change.remove {
        let (Some(Step::Index(i)), Some(Step::Key(key))) = (path.last(), path.iter().rev().nth(1))
        else {
            return Err(bad_path(path));
        };
        let parent =
            table_at(doc.as_table_mut(), &path[..path.len() - 2]).ok_or_else(|| bad_path(path))?;
        let tables = parent
            .get_mut(key)
            .and_then(Item::as_array_of_tables_mut)
            .ok_or_else(|| bad_path(path))?;
        if *i >= tables.len() {
            return Err(bad_path(path));
        }
        tables.remove(*i);
        if tables.is_empty() {
            parent.remove(key);
        }
        return Ok(());
    }
    if let Some(Ordered(fields)) = &change.append {
        let (Some(Step::Key(key)), parent_path) =
            (path.last(), &path[..path.len().saturating_sub(1)])
        else {
            return Err(bad_path(path));
        };
        let parent = table_at(doc.as_table_mut(), parent_path).ok_or_else(|| bad_path(path))?;
        let mut table = Table::new();
        for (k, v) in fields {
            table.insert(k, Item::Value(toml_value(v).ok_or_else(|| bad_path(path))?));
        }
        match parent.get_mut(key) {
            Some(item) => item
                .as_array_of_tables_mut()
                .ok_or_else(|| bad_path(path))?
                .push(table),
            None => {
                let mut tables = toml_edit::ArrayOfTables::new();
                tables.push(table);
                parent.insert(key, Item::ArrayOfTables(tables));
            }
        }
        return Ok(());
    }
    let (Some(Step::Key(key)), parent_path) = (path.last(), &path[..path.len().saturating_sub(1)])
    else {
        return Err(bad_path(path));
    };
    let parent = table_at(doc.as_table_mut(), parent_path).ok_or_else(|| bad_path(path))?;
    match change.value.as_ref().filter(|v| !v.is_null()) {
        None => {
            parent.remove(key);
        }
        Some(v) => {
            let mut value = toml_value(v).ok_or_else(|| bad_path(path))?;
            // Keep the comment after the old value (`frequency = 50.0   # Hz`).
            if let Some(old) = parent.get(key).and_then(Item::as_value) {
                *value.decor_mut() = old.decor().clone();
            }
            parent.insert(key, Item::Value(value));
        }
    }
    Ok(())
}

/// The document's keys as JSON (tables as objects, arrays of tables as
/// arrays), for the form controls.
pub fn form_of(text: &str) -> Option<Value> {
    let doc: DocumentMut = text.parse().ok()?;
    Some(table_json(doc.as_table()))
}

fn table_json(t: &Table) -> Value {
    let mut out = serde_json::Map::new();
    for (k, item) in t.iter() {
        out.insert(k.to_string(), item_json(item));
    }
    Value::Object(out)
}

fn item_json(item: &Item) -> Value {
    match item {
        Item::Value(v) => value_json(v),
        Item::Table(t) => table_json(t),
        Item::ArrayOfTables(a) => Value::Array(a.iter().map(table_json).collect()),
        Item::None => Value::Null,
    }
}

fn value_json(v: &toml_edit::Value) -> Value {
    match v {
        toml_edit::Value::String(s) => json!(s.value()),
        toml_edit::Value::Integer(i) => json!(i.value()),
        toml_edit::Value::Float(f) => json!(f.value()),
        toml_edit::Value::Boolean(b) => json!(b.value()),
        toml_edit::Value::Datetime(d) => json!(d.value().to_string()),
        toml_edit::Value::Array(a) => Value::Array(a.iter().map(value_json).collect()),
        toml_edit::Value::InlineTable(t) => Value::Object(
            t.iter()
                .map(|(k, v)| (k.to_string(), value_json(v)))
                .collect(),
        ),
    }
}

fn json_response(v: &Value) -> Response {
    let mut r = (StatusCode::OK, v.to_string()).into_response();
    r.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/json"),
    );
    r
}

/// `POST /api/spec/edit` with `{"text", "changes": [{"path", "value"} |
/// {"path", "append"} | {"path", "remove": true}]}`: the text with the
/// changes made and everything else kept, and its form.
pub async fn edit(State(app): State<App>, body: Body) -> Result<Response, ApiError> {
    let bytes = input::read_body(body, app.limits.body).await?;
    let request: EditRequest = serde_json::from_slice(&bytes).map_err(|e| {
        ApiError::usage(
            format!("the edit is not valid JSON: {e}"),
            "send {\"text\": \"...\", \"changes\": [{\"path\": [\"curve\", \"humps\"], \"value\": 3}]}",
        )
    })?;
    let mut doc: DocumentMut = request.text.parse().map_err(|e| syntax(&e))?;
    for change in &request.changes {
        apply(&mut doc, change)?;
    }
    let text = doc.to_string();
    let form = form_of(&text).unwrap_or(Value::Null);
    Ok(json_response(&json!({ "text": text, "form": form })))
}

/// `POST /api/spec/form` with the TOML text: its keys for the form.
pub async fn form(State(app): State<App>, body: Body) -> Result<Response, ApiError> {
    let bytes = input::read_body(body, app.limits.body).await?;
    let text = input::text(&bytes, "the spec")?;
    let doc: DocumentMut = text.parse().map_err(|e| syntax(&e))?;
    Ok(json_response(&table_json(doc.as_table())))
}
