//! `POST /api/plot`: the command line's `plot` of a spec, as SVG.

use axum::body::Body;
use axum::extract::{RawQuery, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Extension;

use inshape::plot::{self, BandContext, DesignPlot, DesignPlotKind};
use inshape::{Design, Error};

use crate::app::{App, Arrival};
use crate::design::body_spec;
use crate::gate;
use crate::input;
use crate::problem::ApiError;

fn number(name: &str, v: &str) -> Result<f64, ApiError> {
    v.trim()
        .parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .ok_or_else(|| {
            ApiError::usage(
                format!("`{name}` = {v} is not a number"),
                format!("give {name} as a number"),
            )
        })
}

/// The plot the query asks for, as `inshape plot`'s flags do.
fn request(q: &[(String, String)]) -> Result<(DesignPlot, Vec<String>), ApiError> {
    let kind = match input::param(q, "kind").unwrap_or("sensitivity") {
        "sensitivity" => DesignPlotKind::Sensitivity,
        "splane" => DesignPlotKind::Splane,
        "vector" => DesignPlotKind::Vector,
        "response" => DesignPlotKind::Response,
        other => {
            return Err(ApiError::usage(
                format!("unknown kind `{other}`"),
                "use kind=sensitivity, splane, vector or response",
            ))
        }
    };
    let mut plot = DesignPlot::new(kind);
    plot.in_hertz = input::param(q, "normalised") != Some("true");
    if let Some(v) = input::param(q, "damping_ratios") {
        plot.damping_ratios = Some(
            v.split(',')
                .map(|z| number("damping_ratios", z))
                .collect::<Result<_, _>>()?,
        );
    }
    if let Some(v) = input::param(q, "ratios") {
        let (a, b) = v.split_once(':').ok_or_else(|| {
            ApiError::usage(
                format!("`ratios` = {v} is not A:B"),
                "give e.g. ratios=0.3:1.8",
            )
        })?;
        let (a, b) = (number("ratios", a)?, number("ratios", b)?);
        if b <= a {
            return Err(ApiError::usage(
                format!("`ratios` = {v} is empty: A must be below B"),
                "give e.g. ratios=0.3:1.8",
            ));
        }
        plot.ratios = Some((a, b));
    }
    if let Some(v) = input::param(q, "vmax") {
        plot.vmax = Some(number("vmax", v)?);
    }
    if let Some(v) = input::param(q, "at_ratio") {
        plot.at_ratio = number("at_ratio", v)?;
    }
    let compare = input::param(q, "compare")
        .unwrap_or("")
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect();
    Ok((plot, compare))
}

/// `POST /api/plot?kind=K&compare=A,B&damping_ratios=Z,Z&ratios=A:B&vmax=V&at_ratio=R&normalised=true`:
/// the spec in the body (TOML or JSON); the SVG `inshape plot` writes. A
/// design that fails its certificate is 422 with the error and the SVG.
pub async fn plot(
    State(app): State<App>,
    Extension(arrival): Extension<Arrival>,
    RawQuery(raw): RawQuery,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    let q = input::query(
        raw.as_deref(),
        &[
            "kind",
            "compare",
            "damping_ratios",
            "ratios",
            "vmax",
            "at_ratio",
            "normalised",
        ],
    )?;
    let (request, compare) = request(&q)?;
    request.validate(compare.len())?;
    let bytes = input::read_body(body, app.limits.body).await?;
    let spec = body_spec(&headers, &bytes)?;
    gate::solve(&app, arrival, move |job| {
        let (design, failure) =
            match inshape::design_with(&spec, &job.options()).and_then(Design::certified) {
                Ok(d) => (d, None),
                Err(Error::NotCertified(d)) => {
                    let e = ApiError::library(&Error::NotCertified(d.clone()));
                    (*d, Some(e))
                }
                Err(e) => return Err(e.into()),
            };
        let limit = design.certificate.curve.first().map(|c| c.limit);
        let others = plot::compared(&compare, &design, limit)?;
        let figure = plot::design_figure(&request, &design, &others, &BandContext::of_spec(&spec))?;
        let svg = plot::render_svg(&figure)?;
        if let Some(mut e) = failure {
            e.design = Some(serde_json::Value::String(svg));
            return Err(e);
        }
        let mut r = (StatusCode::OK, svg).into_response();
        r.headers_mut().insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static("image/svg+xml"),
        );
        Ok(r)
    })
    .await
}
