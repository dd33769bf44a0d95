//! `POST /api/tune`: the command line's `tune`, the recordings or spectra as
//! multipart files and its options as fields; progress as server-sent
//! events when the client accepts `text/event-stream`.

use axum::extract::multipart::{Multipart, MultipartRejection};
use axum::extract::State;
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Extension;
use serde_json::json;

use inshape::firmware::Axis;
use inshape::plot;
use inshape::tune::input::{self as tune_input, Columns, InputFile};
use inshape::tune::{self, Firmware, PsdChoice, TuneOptions};

use crate::app::{App, Arrival};
use crate::events;
use crate::figure::figure_json;
use crate::form::{self, Part};
use crate::gate::{self, Job};
use crate::problem::ApiError;

/// The form's fields: `file` (repeatable) and the command line's options.
const FIELDS: [&str; 7] = [
    "file", "firmware", "psd", "axis", "drift", "columns", "format",
];

/// Most bytes one uploaded file may expand to when it is gzipped.
const MAX_TEXT: usize = 1 << 30;

/// What the form asks for.
struct TuneRequest {
    files: Vec<(String, Vec<u8>)>,
    firmware: Firmware,
    psd: Option<PsdChoice>,
    axis: Option<Axis>,
    drift: f64,
    columns: Columns,
    table: bool,
}

fn option<T: std::str::FromStr>(parts: &[Part], name: &str) -> Result<Option<T>, ApiError>
where
    T::Err: Into<inshape::Error>,
{
    form::field(parts, name)?
        .filter(|v| !v.is_empty())
        .map(|v| v.parse::<T>().map_err(|e| ApiError::library(&e.into())))
        .transpose()
}

fn request(parts: &[Part]) -> Result<TuneRequest, ApiError> {
    let files: Vec<(String, Vec<u8>)> = parts
        .iter()
        .filter(|p| p.name == "file")
        .enumerate()
        .map(|(k, p)| {
            let name = p
                .file_name
                .clone()
                .filter(|n| !n.is_empty())
                .unwrap_or_else(|| format!("file{}.csv", k + 1));
            (name, p.bytes.to_vec())
        })
        .collect();
    let drift = match form::field(parts, "drift")?.filter(|v| !v.is_empty()) {
        Some(v) => v
            .parse::<f64>()
            .ok()
            .filter(|d| d.is_finite())
            .ok_or_else(|| {
                ApiError::usage(
                    format!("`drift` = {v} is not a number"),
                    "give a fraction such as 0.03",
                )
            })?,
        None => tune::DEFAULT_DRIFT,
    };
    let table = match form::field(parts, "format")?.as_deref() {
        None | Some("") | Some("json") => false,
        Some("table") => true,
        Some(other) => {
            return Err(ApiError::usage(
                format!("unknown format `{other}`"),
                "use format json or table",
            ))
        }
    };
    Ok(TuneRequest {
        files,
        firmware: option(parts, "firmware")?.unwrap_or_default(),
        psd: option(parts, "psd")?,
        axis: option(parts, "axis")?,
        drift,
        columns: option(parts, "columns")?.unwrap_or_default(),
        table,
    })
}

/// A finished tune: every axis's result and the one configuration.
struct Tuned {
    report: tune::TuneReport,
}

/// Reads, measures and tunes as `inshape tune` does (the same library
/// composition, `tune::run_files`).
fn run(request: &TuneRequest, job: &Job) -> Result<Tuned, ApiError> {
    let files = request
        .files
        .iter()
        .map(|(name, bytes)| {
            let text = tune_input::text_of_bytes(name, bytes.clone(), MAX_TEXT)?;
            tune_input::parse(name, &text, &request.columns)
        })
        .collect::<Result<Vec<InputFile>, _>>()?;
    let options = TuneOptions::default()
        .with_drift(request.drift)
        .with_firmware(request.firmware);
    let tune_request = tune::TuneRequest::new(options)
        .with_psd(request.psd)
        .with_axis(request.axis);
    Ok(Tuned {
        report: tune::run_files(files, &tune_request, &job.options())?,
    })
}

/// The output `inshape tune --format F` prints, and its content type.
fn printed(tuned: &Tuned, table: bool) -> (String, &'static str) {
    if table {
        (
            tune::render_table(&tuned.report),
            "text/plain; charset=utf-8",
        )
    } else {
        (tuned.report.to_json(), "application/json")
    }
}

/// Everything the tuner page draws: the tune's JSON and table (as the
/// command line prints them), the figure's two panels, and for every
/// candidate and Pareto point its configuration lines and its vibration
/// curve over the spectrum.
fn page(tuned: &Tuned) -> Result<(String, &'static str), ApiError> {
    let report = &tuned.report;
    let figures = plot::tune_report_figure(report)?;
    // The page draws the first axis's candidates (one axis per upload today).
    let Some(first) = report.axes.first() else {
        return Err(ApiError::usage(
            "no axis was tuned",
            "upload a recording or spectrum",
        ));
    };
    let (result, measured) = (&first.result, &first.measured);
    let describe = |c: &tune::Candidate| -> Result<serde_json::Value, ApiError> {
        let config = match (&c.config, &c.config_problem) {
            (Some(text), _) => json!({ "text": text }),
            (None, problem) => json!({ "error": { "message": problem } }),
        };
        let over = match c.to_shaper() {
            Some(s) => plot::shaper_over_spectrum(measured, &s)?,
            None => plot::ShaperOverSpectrum {
                vibration: Vec::new(),
                shaped: Vec::new(),
            },
        };
        let points = |p: &[(f64, f64)]| -> Vec<[f64; 2]> {
            p.iter()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|&(x, y)| [x, y])
                .collect()
        };
        Ok(json!({
            "name": c.name,
            "frequency_hz": c.frequency_hz,
            "vibrations": c.vibrations,
            "smoothing_mm": c.smoothing_mm,
            "config": config,
            "curve": points(&over.vibration),
            "shaped": points(&over.shaped),
        }))
    };
    let candidates = result
        .candidates
        .iter()
        .map(describe)
        .collect::<Result<Vec<_>, _>>()?;
    let pareto = result
        .pareto
        .iter()
        .map(describe)
        .collect::<Result<Vec<_>, _>>()?;
    let (table, _) = printed(tuned, true);
    let json_text = report.to_json();
    let body = json!({
        "result": serde_json::from_str::<serde_json::Value>(&json_text).unwrap_or_default(),
        "table": table,
        "firmware": report.firmware.name(),
        "axis": first.axis.map(Axis::key),
        "figures": figures.iter().map(figure_json).collect::<Vec<_>>(),
        "candidates": candidates,
        "pareto": pareto,
    });
    Ok((body.to_string(), "application/json"))
}

/// What a finished tune is answered with.
type Finish = fn(&Tuned, bool) -> Result<(String, &'static str), ApiError>;

/// Reads the form, tunes, answers with `finish`'s text, or streams progress
/// events and the text when the client accepts `text/event-stream`.
async fn answer(
    app: App,
    arrival: Arrival,
    headers: HeaderMap,
    multipart: Result<Multipart, MultipartRejection>,
    finish: Finish,
) -> Result<Response, ApiError> {
    let parts = form::parts(multipart, &FIELDS, app.limits.body).await?;
    let request = request(&parts)?;
    drop(parts);
    if events::wanted(&headers) {
        return Ok(events::answer(
            app,
            arrival,
            events::tune_progress,
            move |job| Ok(finish(&run(&request, job)?, request.table)?.0),
        ));
    }
    let (text, content_type) = gate::solve(&app, arrival, move |job| {
        finish(&run(&request, job)?, request.table)
    })
    .await?;
    let mut r = (StatusCode::OK, text).into_response();
    r.headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    Ok(r)
}

/// Fields `file` (one or more recordings or spectra of one axis, gzip
/// allowed), `firmware`, `psd`, `axis`, `drift`, `columns`, `format`
/// (`json`, the default, or `table`), as `inshape tune` takes them. The
/// output is exactly what `inshape tune --format F` prints. With `Accept:
/// text/event-stream` the answer is a stream of `progress` events
/// (`{"stage", "fraction"}`) and one `result` (the output) or `error` (the
/// error object with its `status`).
pub async fn tune(
    State(app): State<App>,
    Extension(arrival): Extension<Arrival>,
    headers: HeaderMap,
    multipart: Result<Multipart, MultipartRejection>,
) -> Result<Response, ApiError> {
    answer(app, arrival, headers, multipart, |t, table| {
        Ok(printed(t, table))
    })
    .await
}

/// `POST /api/tuner`: the form of `/api/tune`; the answer is what the tuner
/// page draws (see [`page`]), progress as for `/api/tune`.
pub async fn tuner(
    State(app): State<App>,
    Extension(arrival): Extension<Arrival>,
    headers: HeaderMap,
    multipart: Result<Multipart, MultipartRejection>,
) -> Result<Response, ApiError> {
    answer(app, arrival, headers, multipart, |t, _| page(t)).await
}
