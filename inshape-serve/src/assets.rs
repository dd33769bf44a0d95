//! The pages and their assets, compiled into the binary: nothing is read
//! from the file system and nothing is fetched from elsewhere.

use axum::extract::Request;
use axum::http::{header, HeaderValue, Method, StatusCode};
use axum::response::{IntoResponse, Response};

use crate::problem::ApiError;

/// Path, content type, content.
pub const ASSETS: [(&str, &str, &[u8]); 14] = [
    ("/", HTML, include_bytes!("../assets/designer.html")),
    ("/tune", HTML, include_bytes!("../assets/tuner.html")),
    ("/check", HTML, include_bytes!("../assets/checker.html")),
    (
        "/assets/style.css",
        CSS,
        include_bytes!("../assets/style.css"),
    ),
    (
        "/assets/common.js",
        JS,
        include_bytes!("../assets/common.js"),
    ),
    ("/assets/chart.js", JS, include_bytes!("../assets/chart.js")),
    (
        "/assets/designer.js",
        JS,
        include_bytes!("../assets/designer.js"),
    ),
    ("/assets/tuner.js", JS, include_bytes!("../assets/tuner.js")),
    (
        "/assets/checker.js",
        JS,
        include_bytes!("../assets/checker.js"),
    ),
    (
        "/assets/vendor/uPlot.iife.min.js",
        JS,
        include_bytes!("../assets/vendor/uPlot.iife.min.js"),
    ),
    (
        "/assets/vendor/uPlot.min.css",
        CSS,
        include_bytes!("../assets/vendor/uPlot.min.css"),
    ),
    (
        "/assets/vendor/uPlot-LICENSE",
        TEXT,
        include_bytes!("../assets/vendor/uPlot-LICENSE"),
    ),
    ("/favicon.ico", SVG, include_bytes!("../assets/icon.svg")),
    (
        "/assets/icon.svg",
        SVG,
        include_bytes!("../assets/icon.svg"),
    ),
];

/// The shipped specs (`specs/*.toml`), the designer's examples.
pub const SPECS: [(&str, &str); 27] = [
    (
        "damping-band",
        include_str!("../../specs/damping-band.toml"),
    ),
    (
        "damping-robust",
        include_str!("../../specs/damping-robust.toml"),
    ),
    ("ei", include_str!("../../specs/ei.toml")),
    (
        "four-hump-ei",
        include_str!("../../specs/four-hump-ei.toml"),
    ),
    (
        "sample-grid-1khz",
        include_str!("../../specs/sample-grid-1khz.toml"),
    ),
    (
        "second-mode-zero",
        include_str!("../../specs/second-mode-zero.toml"),
    ),
    (
        "si-0.4-damped",
        include_str!("../../specs/si-0.4-damped.toml"),
    ),
    ("si-0.4", include_str!("../../specs/si-0.4.toml")),
    (
        "si-0.6-damped",
        include_str!("../../specs/si-0.6-damped.toml"),
    ),
    ("si-0.6", include_str!("../../specs/si-0.6.toml")),
    (
        "si-0.8-damped",
        include_str!("../../specs/si-0.8-damped.toml"),
    ),
    ("si-0.8", include_str!("../../specs/si-0.8.toml")),
    (
        "si-1.0-damped",
        include_str!("../../specs/si-1.0-damped.toml"),
    ),
    ("si-1.0", include_str!("../../specs/si-1.0.toml")),
    ("skewed-band", include_str!("../../specs/skewed-band.toml")),
    ("skewed-ei", include_str!("../../specs/skewed-ei.toml")),
    (
        "three-hump-ei-damped",
        include_str!("../../specs/three-hump-ei-damped.toml"),
    ),
    (
        "three-hump-ei",
        include_str!("../../specs/three-hump-ei.toml"),
    ),
    (
        "two-hump-ei-band",
        include_str!("../../specs/two-hump-ei-band.toml"),
    ),
    (
        "two-hump-ei-undamped",
        include_str!("../../specs/two-hump-ei-undamped.toml"),
    ),
    ("two-hump-ei", include_str!("../../specs/two-hump-ei.toml")),
    (
        "two-mode-band",
        include_str!("../../specs/two-mode-band.toml"),
    ),
    ("um-zv", include_str!("../../specs/um-zv.toml")),
    ("unity-band", include_str!("../../specs/unity-band.toml")),
    ("zv", include_str!("../../specs/zv.toml")),
    ("zvd", include_str!("../../specs/zvd.toml")),
    ("zvdd", include_str!("../../specs/zvdd.toml")),
];

const HTML: &str = "text/html; charset=utf-8";
const CSS: &str = "text/css; charset=utf-8";
const JS: &str = "text/javascript; charset=utf-8";
const SVG: &str = "image/svg+xml";
const TEXT: &str = "text/plain; charset=utf-8";

/// The asset at the request's path (GET or HEAD), or 404; an unknown
/// `/api/` path is 404 with the JSON error body.
pub async fn asset(request: Request) -> Response {
    let path = request.uri().path();
    if path.starts_with("/api/") {
        return ApiError::new(
            StatusCode::NOT_FOUND,
            "inshape::usage",
            &format!("no endpoint {} {path}", request.method()),
            "the endpoints are POST /api/design, /api/designer, /api/check, /api/tune, /api/plot, /api/spec/edit, /api/spec/form (docs/serve.md)",
        )
        .into_response();
    }
    if path == "/assets/specs.json" {
        let specs: serde_json::Map<String, serde_json::Value> = SPECS
            .iter()
            .map(|(name, text)| {
                (
                    name.to_string(),
                    serde_json::Value::String(text.to_string()),
                )
            })
            .collect();
        let mut r = (StatusCode::OK, serde_json::Value::Object(specs).to_string()).into_response();
        r.headers_mut().insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/json"),
        );
        return r;
    }
    let Some((_, content_type, body)) = ASSETS.iter().find(|(p, _, _)| *p == path) else {
        return (StatusCode::NOT_FOUND, "not found\n").into_response();
    };
    if request.method() != Method::GET && request.method() != Method::HEAD {
        return (StatusCode::METHOD_NOT_ALLOWED, "only GET\n").into_response();
    }
    let mut r = (StatusCode::OK, *body).into_response();
    let h = r.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    r
}
