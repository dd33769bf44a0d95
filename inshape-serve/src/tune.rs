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
use crate::figure::{figure_json, points};
use crate::form::{self, Part};
use crate::gate::{self, Job};
use crate::problem::ApiError;

/// The form's fields: `file` (repeatable) and the command line's options.
const FIELDS: [&str; 13] = [
    "file",
    "firmware",
    "psd",
    "axis",
    "drift",
    "columns",
    "format",
    "shared",
    "point",
    "max_smoothing",
    "max_vibrations",
    "scv",
    "accel",
];

/// Most bytes one uploaded file may expand to when it is gzipped.
const MAX_TEXT: usize = 1 << 30;

/// The largest `point` (the command line's `--point` range).
const MAX_POINT: usize = 50;

/// What the form asks for.
struct TuneRequest {
    files: Vec<(String, Vec<u8>)>,
    /// The library's request: options, psd, axis, shared, point.
    tune: tune::TuneRequest,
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

/// A finite number field (the library checks its range, as for the
/// command line's flag).
fn number(parts: &[Part], name: &str, example: &str) -> Result<Option<f64>, ApiError> {
    form::field(parts, name)?
        .filter(|v| !v.is_empty())
        .map(|v| {
            v.parse::<f64>()
                .ok()
                .filter(|d| d.is_finite())
                .ok_or_else(|| {
                    ApiError::usage(
                        format!("`{name}` = {v} is not a number"),
                        format!("give a number such as {example}"),
                    )
                })
        })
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
    let shared = match form::field(parts, "shared")?.as_deref() {
        None | Some("") | Some("false") => false,
        Some("true") => true,
        Some(other) => {
            return Err(ApiError::usage(
                format!("`shared` = {other} is not true or false"),
                "send shared=true for one shaper for both axes",
            ))
        }
    };
    let point = match form::field(parts, "point")?.filter(|v| !v.is_empty()) {
        None => None,
        Some(v) => Some(
            v.parse::<usize>()
                .ok()
                .filter(|k| (1..=MAX_POINT).contains(k))
                .ok_or_else(|| {
                    ApiError::usage(
                        format!("`point` = {v} is not a front point from 1 to {MAX_POINT}"),
                        "give the index of a custom front point, as the table lists them",
                    )
                })?,
        ),
    };
    // A firmware's name, or `all` (`None`): what each firmware gets.
    let firmware = match form::field(parts, "firmware")?.filter(|v| !v.is_empty()) {
        Some(v) => Firmware::choice(&v).map_err(|e| ApiError::library(&e))?,
        None => Some(Firmware::default()),
    };
    let defaults = TuneOptions::default();
    let options = defaults
        .clone()
        .with_drift(number(parts, "drift", "0.03")?.unwrap_or(defaults.drift))
        .with_firmware(firmware)
        .with_max_smoothing(number(parts, "max_smoothing", "0.15")?)
        .with_max_vibrations(number(parts, "max_vibrations", "0.05")?)
        .with_scv(number(parts, "scv", "5")?.unwrap_or(defaults.scv))
        .with_accel(number(parts, "accel", "5000")?.unwrap_or(defaults.accel));
    Ok(TuneRequest {
        files,
        tune: tune::TuneRequest::new(options)
            .with_psd(option::<PsdChoice>(parts, "psd")?)
            .with_axis(option::<Axis>(parts, "axis")?)
            .with_shared(shared)
            .with_point(point),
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
            tune_input::read_bytes(name, bytes.clone(), MAX_TEXT, &request.columns)
        })
        .collect::<Result<Vec<InputFile>, _>>()?;
    Ok(Tuned {
        report: tune::run_files(files, &request.tune, &job.options())?,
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
/// command line prints them), the one configuration, every warning, and a
/// view per result (each axis's, then the shared shaper's; see [`view`]).
fn page(tuned: &Tuned) -> Result<(String, &'static str), ApiError> {
    let report = &tuned.report;
    let shared = report
        .shared
        .as_ref()
        .map(|s| ("shared", &s.result, &s.measured));
    let results = report
        .axes
        .iter()
        .map(|a| (a.axis.map_or("unknown", Axis::key), &a.result, &a.measured))
        .chain(shared);
    let views = results
        .zip(plot::tune_report_figure(report)?)
        .map(|((key, result, measured), figures)| view(report, key, result, measured, &figures))
        .collect::<Result<Vec<_>, _>>()?;
    let (table, _) = printed(tuned, true);
    let (config, config_problem) = match &report.config {
        Ok(text) => (Some(text), None),
        Err(problem) => (None, Some(problem)),
    };
    let body = json!({
        "result": serde_json::from_str::<serde_json::Value>(&report.to_json()).unwrap_or_default(),
        "table": table,
        "firmware": Firmware::choice_name(report.firmware),
        "config": config,
        "config_problem": config_problem,
        "warnings": report.warnings,
        "views": views,
    });
    Ok((body.to_string(), "application/json"))
}

/// One result as the page draws it: `key` (`x`, `y`, `unknown` or
/// `shared`), its `figures` (spectrum, front, and the zoomed front when
/// the library draws one), every candidate and Pareto point with its
/// configuration lines and its curve over the spectrum, and which of them
/// the configuration is (`configured`: `{kind, index}`).
fn view(
    report: &tune::TuneReport,
    key: &str,
    result: &tune::TuneResult,
    measured: &tune::Measured,
    figures: &[plot::Figure],
) -> Result<serde_json::Value, ApiError> {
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
    let configured = report.configured_of(result).ok().and_then(|c| {
        let at = |list: &[tune::Candidate]| list.iter().position(|x| std::ptr::eq(x, c));
        at(&result.candidates)
            .map(|k| json!({ "kind": "candidates", "index": k }))
            .or_else(|| at(&result.pareto).map(|k| json!({ "kind": "pareto", "index": k })))
    });
    Ok(json!({
        "key": key,
        "figures": figures.iter().map(figure_json).collect::<Vec<_>>(),
        "candidates": candidates,
        "pareto": pareto,
        "configured": configured,
        "shaped_of": measured.dataset_names.first(),
    }))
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
