//! A multipart form read whole (under the body cap): its fields in order.

use axum::body::Bytes;
use axum::extract::multipart::{Multipart, MultipartRejection};

use crate::input;
use crate::problem::ApiError;

/// One field: its name, the file name it was sent under (if a file) and
/// its bytes.
pub struct Part {
    /// The field name.
    pub name: String,
    /// The file's name as the client gave it, without any directory: it is a
    /// label in messages and for the axis (`raw_data_x_...`), never a path.
    pub file_name: Option<String>,
    /// The content.
    pub bytes: Bytes,
}

/// The last path component of a client's file name (`../../x.csv` is `x.csv`).
fn base_name(name: &str) -> String {
    name.rsplit(['/', '\\']).next().unwrap_or("").to_string()
}

fn malformed(e: impl std::fmt::Display) -> ApiError {
    ApiError::usage(
        format!("the multipart form is malformed: {e}"),
        "send multipart/form-data, e.g. curl -F file=@raw_data_x.csv",
    )
}

/// Every field of the form, whose fields must all be among `known`.
pub async fn parts(
    form: Result<Multipart, MultipartRejection>,
    known: &[&str],
    limit: usize,
) -> Result<Vec<Part>, ApiError> {
    let mut form = form.map_err(|e| malformed(e.body_text()))?;
    let mut out = Vec::new();
    loop {
        let field = form.next_field().await.map_err(|e| {
            if e.status() == axum::http::StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::too_large(limit)
            } else {
                malformed(e.body_text())
            }
        })?;
        let Some(field) = field else { break };
        let name = field.name().unwrap_or("").to_string();
        if !known.contains(&name.as_str()) {
            return Err(ApiError::usage(
                format!("unknown form field `{name}`"),
                format!("the fields here are {}", known.join(", ")),
            ));
        }
        let file_name = field.file_name().map(base_name);
        let bytes = field.bytes().await.map_err(|e| {
            if e.status() == axum::http::StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::too_large(limit)
            } else {
                malformed(e.body_text())
            }
        })?;
        out.push(Part {
            name,
            file_name,
            bytes,
        });
    }
    Ok(out)
}

/// The text of the last field called `name`, if any.
pub fn field(parts: &[Part], name: &str) -> Result<Option<String>, ApiError> {
    parts
        .iter()
        .rev()
        .find(|p| p.name == name)
        .map(|p| {
            input::text(&p.bytes, &format!("the field `{name}`")).map(|t| t.trim().to_string())
        })
        .transpose()
}
