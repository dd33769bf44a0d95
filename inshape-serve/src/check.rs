//! `POST /api/check`: the command line's `check`, a spec and optionally
//! shapers (any format `check --shaper` reads) as form fields.

use axum::extract::multipart::{Multipart, MultipartRejection};
use axum::extract::State;
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Extension;

use inshape::certify::Certificate;
use inshape::export::{self, Format};
use inshape::firmware::read_firmware_shaper;
use inshape::shaper::Shaper;

use crate::app::{App, Arrival};
use crate::form::{self, Part};
use crate::gate;
use crate::input::{self, SpecKind};
use crate::problem::ApiError;

/// The form's fields.
const FIELDS: [&str; 4] = ["spec", "shaper", "shaper_format", "format"];

/// A shaper field's name in the output: its file name, else `shaper N`.
fn label(part: &Part, k: usize) -> String {
    part.file_name
        .clone()
        .filter(|n| !n.is_empty())
        .unwrap_or_else(|| format!("shaper {}", k + 1))
}

/// The shaper of one field, as `check --shaper` reads a file.
fn shaper(part: &Part, name: &str, format: Option<Format>) -> Result<Shaper, ApiError> {
    let text = input::text(&part.bytes, name)?;
    let format = Format::of_shaper_file(format, name);
    read_firmware_shaper(&text, format)
        .map(|imported| imported.shaper)
        .map_err(|e| {
            let mut api = ApiError::library(&e);
            api.message = format!("{name}: {}", api.message);
            api
        })
}

/// Fields `spec` (TOML text), `shaper` (repeatable; JSON, CSV, Klipper or
/// M593 lines), `shaper_format` (default `auto`), `format` (`json`, the
/// default, or `table`). With no shaper, the certificate of the spec's own
/// design. The output is exactly what `inshape check --format F` prints; a
/// failed certificate is 422 with the error and the certificate.
pub async fn check(
    State(app): State<App>,
    Extension(arrival): Extension<Arrival>,
    multipart: Result<Multipart, MultipartRejection>,
) -> Result<Response, ApiError> {
    let parts = form::parts(multipart, &FIELDS, app.limits.body).await?;
    let spec_text = form::field(&parts, "spec")?.ok_or_else(|| {
        ApiError::usage(
            "the field `spec` is missing",
            "send the spec's TOML text as the field `spec`",
        )
    })?;
    let spec = input::parse_spec(&spec_text, SpecKind::Toml)?;
    let table = match form::field(&parts, "format")?.as_deref() {
        None | Some("json") => false,
        Some("table") => true,
        Some(other) => {
            return Err(ApiError::usage(
                format!("unknown format `{other}`"),
                "use format json or table",
            ))
        }
    };
    // `auto` (or no field) decides from each file's name or text.
    let shaper_format = match form::field(&parts, "shaper_format")?.as_deref() {
        None | Some("auto") => None,
        Some(name) => Some(
            Format::from_name(name)
                .filter(|f| f.reads())
                .ok_or_else(|| {
                    ApiError::usage(
                        format!("unknown shaper format `{name}`"),
                        format!("use one of auto, {}", Format::names_that(Format::reads)),
                    )
                })?,
        ),
    };
    let mut names = Vec::new();
    let mut shapers = Vec::new();
    for (k, part) in parts.iter().filter(|p| p.name == "shaper").enumerate() {
        let name = label(part, k);
        shapers.push(shaper(part, &name, shaper_format)?);
        names.push(name);
    }
    gate::solve(&app, arrival, move |job| {
        let options = job.options();
        let f0 = spec.reference().frequency;
        let certificates: Vec<Certificate> = if shapers.is_empty() {
            match inshape::design_with(&spec, &options) {
                Ok(d) => vec![d.certificate],
                Err(e) => return Err(e.into()),
            }
        } else {
            inshape::certify_shapers(&spec, &shapers, &options)?
        };
        let (text, content_type) = if table {
            let named: Vec<(String, Certificate)> = names
                .iter()
                .cloned()
                .chain(std::iter::repeat(String::new()))
                .zip(certificates.iter().cloned())
                .collect();
            (
                export::certificates_table(&named, f0),
                "text/plain; charset=utf-8",
            )
        } else {
            (
                export::certificates_json(&certificates, f0),
                "application/json",
            )
        };
        let failed: Vec<String> = certificates
            .iter()
            .enumerate()
            .filter(|(_, c)| !c.passed)
            .map(|(k, c)| {
                let which = names.get(k).map_or(String::new(), |n| format!("{n}: "));
                format!(
                    "{which}max excess {:.3e}: {}",
                    c.max_excess,
                    c.failures.join("; ")
                )
            })
            .collect();
        if failed.is_empty() {
            let mut r = (StatusCode::OK, text).into_response();
            r.headers_mut()
                .insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
            return Ok(r);
        }
        let mut e = ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "inshape::certify::failed",
            &format!("the shaper fails the spec ({})", failed.join("; ")),
            "the certificate lists every check; do not use the shaper where the spec matters",
        );
        e.certificate = Some(if table {
            serde_json::Value::String(text)
        } else {
            serde_json::from_str(&text).unwrap_or(serde_json::Value::String(text))
        });
        Err(e)
    })
    .await
}
