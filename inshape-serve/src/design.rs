//! `POST /api/design` (the command line's `design`) and `POST /api/designer`
//! (everything the designer page shows of one design, solved once).

use axum::body::Body;
use axum::extract::{RawQuery, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Extension;
use serde_json::{json, Value};

use inshape::branches::Branch;
use inshape::export::{self, Format};
use inshape::firmware::klipper as mainline;
use inshape::firmware::Axis;
use inshape::plot::{self, BandContext, DesignPlot, DesignPlotKind};
use inshape::spec::Spec;
use inshape::{Design, Error, RunOptions};

use crate::app::{App, Arrival};
use crate::events;
use crate::figure::figure_json;
use crate::gate::{self, Job};
use crate::input::{self, SpecKind};
use crate::problem::ApiError;

/// The format named `name`, as `design --format` takes it: every format the
/// library writes, and `klipper` (mainline, alias `klipper-mainline`: the
/// closest mainline family compared with the design).
fn out_format(name: &str) -> Result<Format, ApiError> {
    Format::from_name(name).ok_or_else(|| {
        ApiError::usage(
            format!("unknown format `{name}`"),
            format!(
                "use one of {}, klipper (mainline)",
                Format::names_that(Format::writes)
            ),
        )
    })
}

/// The content type of a response in `format`.
fn content_type(format: Format) -> &'static str {
    match format {
        Format::Json => "application/json",
        Format::Toml => "application/toml",
        Format::Csv => "text/csv; charset=utf-8",
        _ => "text/plain; charset=utf-8",
    }
}

/// `x` or `y`.
pub fn axis(name: Option<&str>) -> Result<Axis, ApiError> {
    match name.unwrap_or("x") {
        "x" => Ok(Axis::X),
        "y" => Ok(Axis::Y),
        other => Err(ApiError::usage(
            format!("unknown axis `{other}`"),
            "use axis=x or axis=y",
        )),
    }
}

/// `design` rendered in `format`, as `inshape design --format` prints it.
fn render(
    design: &Design,
    spec: &Spec,
    format: Format,
    axis: Axis,
    options: &RunOptions,
) -> Result<String, ApiError> {
    if !format.writes() {
        let comparison = mainline::MainlineComparison::of(spec, design, options)?;
        return Ok(export::klipper_mainline(design, &comparison, axis));
    }
    export::render_for_axis(design, format, axis).map_err(|e| {
        // The command line reports a format the shaper does not fit as misuse.
        ApiError::library(&Error::Usage {
            message: e.to_string(),
            help: e.help(),
        })
    })
}

/// The body of a rendered output: a JSON value for `json`, the text otherwise.
fn as_value(text: &str, format: Format) -> Value {
    match format {
        Format::Json => serde_json::from_str(text).unwrap_or_else(|_| Value::String(text.into())),
        _ => Value::String(text.into()),
    }
}

fn text_response(status: StatusCode, text: String, content_type: &'static str) -> Response {
    let mut r = (status, text).into_response();
    r.headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    r
}

/// The spec of a request body (TOML or JSON by its content type).
pub fn body_spec(headers: &HeaderMap, bytes: &[u8]) -> Result<Spec, ApiError> {
    let kind = if input::is_json(headers) {
        SpecKind::Json
    } else {
        SpecKind::Toml
    };
    let text = input::spec_text(bytes, kind)?;
    input::parse_spec(&text, kind)
}

/// A certified design, or the uncertified one for a 422 (or another error).
fn designed(spec: &Spec, branch: Option<usize>, job: &Job) -> Result<Design, Error> {
    let options = job.options();
    match branch {
        None => inshape::design_with(spec, &options).and_then(Design::certified),
        Some(k) => {
            let mut all = certified_branches(spec, &options)?;
            let n = all.len();
            if k == 0 || k > n {
                return Err(Error::Usage {
                    message: format!("`branch` = {k}: the spec has {n} certified branch(es)"),
                    help: format!("give `branch` from 1 to {n} (see `branches`)"),
                });
            }
            Ok(all.swap_remove(k - 1).design)
        }
    }
}

/// The spec's certified branches; none certified is the failure (the list
/// is then the shortest solution alone, its certificate failed).
fn certified_branches(spec: &Spec, options: &RunOptions) -> Result<Vec<Branch>, Error> {
    let all = inshape::branches::branches(spec, options)?;
    if let Some(b) = all.first() {
        b.design.clone().certified()?;
    }
    Ok(all)
}

/// `POST /api/design?format=F&axis=x|y&branch=K&branches=true`: the spec in
/// the body (`application/toml`, or `application/json` with the same keys);
/// the output is exactly what `inshape design --format F` prints. A design
/// that fails its certificate is 422 with the error and the design.
pub async fn design(
    State(app): State<App>,
    Extension(arrival): Extension<Arrival>,
    RawQuery(raw): RawQuery,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    let q = input::query(raw.as_deref(), &["format", "axis", "branch", "branches"])?;
    let format = out_format(input::param(&q, "format").unwrap_or("json"))?;
    let axis = axis(input::param(&q, "axis"))?;
    let branch = match input::param(&q, "branch") {
        Some(k) => Some(k.parse::<usize>().map_err(|_| {
            ApiError::usage(
                format!("`branch` = {k} is not a count"),
                "give branch=K with K from 1",
            )
        })?),
        None => None,
    };
    let list = match input::param(&q, "branches") {
        None | Some("false") => false,
        Some("true") => true,
        Some(other) => {
            return Err(ApiError::usage(
                format!("`branches` = {other} is neither true nor false"),
                "give branches=true",
            ))
        }
    };
    if list && branch.is_some() {
        return Err(ApiError::usage(
            "`branches` lists every branch; `branch` picks one",
            "give one of the two",
        ));
    }
    if list && format.takes_one_shaper() {
        return Err(ApiError::usage(
            format!(
                "`branches` lists several shapers; format={} takes one",
                format.as_str()
            ),
            "list them with branches=true (table or json), then export one with branch=K",
        ));
    }
    let bytes = input::read_body(body, app.limits.body).await?;
    let spec = body_spec(&headers, &bytes)?;
    let work = move |job: &Job| -> Result<(String, &'static str), ApiError> {
        if list {
            let all = certified_branches(&spec, &job.options())?;
            let f = if format == Format::Json {
                Format::Json
            } else {
                Format::Table
            };
            let text = export::render_branches(&all, f).unwrap_or_default();
            return Ok((text, content_type(f)));
        }
        match designed(&spec, branch, job) {
            Ok(d) => {
                let text = render(&d, &spec, format, axis, &job.options())?;
                Ok((text, content_type(format)))
            }
            Err(Error::NotCertified(d)) => {
                let text = render(&d, &spec, format, axis, &job.options())?;
                let mut e = ApiError::library(&Error::NotCertified(d));
                e.design = Some(as_value(&text, format));
                Err(e)
            }
            Err(e) => Err(e.into()),
        }
    };
    answer(app, arrival, &headers, work).await
}

/// `work`'s text with its content type, or as server-sent events (progress,
/// then the text or the error) when the client accepts them.
async fn answer<F>(
    app: App,
    arrival: Arrival,
    headers: &HeaderMap,
    work: F,
) -> Result<Response, ApiError>
where
    F: FnOnce(&Job) -> Result<(String, &'static str), ApiError> + Send + 'static,
{
    if events::wanted(headers) {
        return Ok(events::answer(
            app,
            arrival,
            events::design_progress,
            move |job| Ok(work(job)?.0),
        ));
    }
    let (text, media) = gate::solve(&app, arrival, work).await?;
    Ok(text_response(StatusCode::OK, text, media))
}

/// The formats the designer bundle renders with every design; the page asks
/// `/api/design` for `klipper` (mainline) when its tab is shown (the comparison
/// designs every mainline family against the spec: up to tens of ms).
const TABS: [Format; 9] = [
    Format::Rrf,
    Format::Rrf35,
    Format::KlipperFork,
    Format::Marlin,
    Format::C,
    Format::Table,
    Format::Json,
    Format::Toml,
    Format::Csv,
];

/// `POST /api/designer?compare=NAME,NAME&axis=x|y`: one solve of the spec in
/// the body, and everything the designer page draws from it: the design's
/// JSON (as `--format json`), every firmware output but `klipper` (mainline)
/// (each exactly the command line's text, or its error), the sensitivity figure with the
/// compared families, and whether the spec has branches to list. Status 200
/// also for a design that fails its certificate (`passed` false, `error`).
pub async fn designer(
    State(app): State<App>,
    Extension(arrival): Extension<Arrival>,
    RawQuery(raw): RawQuery,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    let q = input::query(raw.as_deref(), &["compare", "axis"])?;
    let axis = axis(input::param(&q, "axis"))?;
    let compare: Vec<String> = input::param(&q, "compare")
        .unwrap_or("")
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect();
    let bytes = input::read_body(body, app.limits.body).await?;
    let text = input::spec_text(&bytes, SpecKind::Toml)?;
    let spec = input::parse_spec(&text, SpecKind::Toml)?;
    let work = move |job: &Job| -> Result<(String, &'static str), ApiError> {
        let options = job.options();
        let (design, error) =
            match inshape::design_with(&spec, &options).and_then(Design::certified) {
                Ok(d) => (d, None),
                Err(Error::NotCertified(d)) => {
                    let e = ApiError::library(&Error::NotCertified(d.clone()));
                    (*d, Some(e))
                }
                Err(e) => return Err(e.into()),
            };
        let outputs: serde_json::Map<String, Value> = TABS
            .iter()
            .map(|&f| {
                let v = match render(&design, &spec, f, axis, &options) {
                    Ok(text) => json!({ "text": text }),
                    Err(e) => json!({ "error": e }),
                };
                (f.as_str().to_string(), v)
            })
            .collect();
        let limit = design.certificate.curve.first().map(|c| c.limit);
        let others = plot::compared(&compare, &design, limit)?;
        let request = DesignPlot {
            in_hertz: true,
            ..DesignPlot::new(DesignPlotKind::Sensitivity)
        };
        let figure = plot::design_figure(&request, &design, &others, &BandContext::of_spec(&spec))?;
        let body = json!({
            "passed": design.certificate.passed,
            "error": error,
            "design": as_value(&export::render_for_axis(&design, Format::Json, axis)?, Format::Json),
            "outputs": outputs,
            "figure": figure_json(&figure),
            "exact": spec.curve.is_some(),
            "form": crate::edit::form_of(&text),
            "compared": others.iter().map(|d| json!({"name": d.name, "passed": d.certificate.passed})).collect::<Vec<_>>(),
        });
        Ok((body.to_string(), "application/json"))
    };
    answer(app, arrival, &headers, work).await
}
