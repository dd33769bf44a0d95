//! Errors as the API reports them: the library's stable code, its message
//! and hint, the file, line and column where there is one, and the status the
//! command line's exit code maps to.

use std::time::Duration;

use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use inshape::solve::SolveError;
use inshape::Error;
use serde::Serialize;
use serde_json::Value;

/// An error response (boxed: it travels in every handler's `Result`).
#[derive(Debug)]
pub struct ApiError(Box<Problem>);

impl std::ops::Deref for ApiError {
    type Target = Problem;
    fn deref(&self) -> &Problem {
        &self.0
    }
}

impl std::ops::DerefMut for ApiError {
    fn deref_mut(&mut self) -> &mut Problem {
        &mut self.0
    }
}

impl Serialize for ApiError {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(s)
    }
}

/// The error object: `{code, message, file, line, column, hint}` plus, for
/// a design or shaper that fails its certificate, what the command line
/// prints of it.
#[derive(Debug, Serialize)]
pub struct Problem {
    #[serde(skip)]
    pub status: StatusCode,
    /// Stable code, `inshape::stage::name` (docs/errors.md).
    pub code: String,
    /// What is wrong.
    pub message: String,
    /// The input named in the message (a spec, an uploaded file).
    pub file: Option<String>,
    /// 1-based line in that input.
    pub line: Option<usize>,
    /// 1-based column in characters.
    pub column: Option<usize>,
    /// How to fix it.
    pub hint: String,
    /// The uncertified design, in the requested format (a JSON value for
    /// `json`, the text otherwise), shown for inspection.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub design: Option<Value>,
    /// The failed certificate of a check, in the requested format.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub certificate: Option<Value>,
}

/// The HTTP status of a library error, after the command line's exit
/// status: misuse and bad input (exit status 2, and the invalid inputs of
/// exit status 1) are 400; an input that is valid but has no acceptable
/// result (a failed certificate, an unsolved or infeasible spec) is 422; a
/// deadline is 504. Decided by the stable code, which docs/errors.md fixes.
pub fn status_of(code: &str) -> StatusCode {
    if code.ends_with("::timed_out") {
        return StatusCode::GATEWAY_TIMEOUT;
    }
    if code.ends_with("::cancelled") {
        return StatusCode::SERVICE_UNAVAILABLE;
    }
    let stage = code.split("::").nth(1).unwrap_or("");
    let unsolved = matches!(stage, "solve" | "compile")
        || code == "inshape::certify::failed"
        || code == "inshape::family::invalid"
        || code == "inshape::tune::no_solution"
        || code == "inshape::tune::spectrum"
        || code == "inshape::plot::render";
    if unsolved {
        StatusCode::UNPROCESSABLE_ENTITY
    } else {
        StatusCode::BAD_REQUEST
    }
}

impl ApiError {
    /// An error of the server's own (not the library's).
    pub fn new(status: StatusCode, code: &str, message: &str, hint: &str) -> Self {
        Self(Box::new(Problem {
            status,
            code: code.into(),
            message: message.into(),
            file: None,
            line: None,
            column: None,
            hint: hint.into(),
            design: None,
            certificate: None,
        }))
    }

    /// A library error, located where it says.
    pub fn library(error: &Error) -> Self {
        let code = error.code();
        let mut e = Self::new(
            status_of(code),
            code,
            &error.to_string(),
            &error.help_text(),
        );
        match error {
            Error::Spec(s) => {
                if let Some(l) = s.location() {
                    e.file = Some(l.file.clone());
                    e.line = (l.line > 0).then_some(l.line);
                    e.column = (l.line > 0).then_some(l.column);
                }
            }
            Error::TuneInput(t) => {
                e.file = t.file.clone();
                e.line = t.line;
                e.column = t.column;
            }
            _ => {}
        }
        e
    }

    /// A bad request of the API's own (a missing field, an unknown format).
    pub fn usage(message: impl Into<String>, hint: impl Into<String>) -> Self {
        Self::new(
            StatusCode::BAD_REQUEST,
            "inshape::usage",
            &message.into(),
            &hint.into(),
        )
    }

    /// The body is longer than the cap.
    pub fn too_large(limit: usize) -> Self {
        Self::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "inshape::serve::too_large",
            &format!(
                "the request body is larger than the limit of {} MiB",
                limit >> 20
            ),
            "send fewer or shorter files, or start the server with a larger --body-limit",
        )
    }

    /// Every solver busy and the queue full, or the wait too long.
    pub fn busy(queue: usize, wait: Duration) -> Self {
        Self::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "inshape::serve::busy",
            &format!(
                "every solver is busy (at most {queue} requests wait, each at most {} s)",
                wait.as_secs_f64()
            ),
            "try again in a moment",
        )
    }

    /// The request ran past its deadline (and its grace) with the library
    /// still at work, `solves` of them started: the error the command line's
    /// watchdog reports then, word for word.
    pub fn deadline(solves: usize) -> Self {
        Self::library(&Error::Solve(SolveError::TimedOut {
            seeds_tried: solves,
        }))
    }

    /// The client closed its connection (nobody reads this answer).
    pub fn gone() -> Self {
        Self::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "inshape::solve::cancelled",
            "the client went away; the request was cancelled",
            "run it again to finish it",
        )
    }

    /// A cross-site request.
    pub fn forbidden_origin(origin: &str) -> Self {
        Self::new(
            StatusCode::FORBIDDEN,
            "inshape::serve::origin",
            &format!("requests from the page `{origin}` are not served"),
            "use the pages this server serves",
        )
    }

    /// A request naming a host that is not this loopback server.
    pub fn forbidden_host(host: &str) -> Self {
        Self::new(
            StatusCode::FORBIDDEN,
            "inshape::serve::origin",
            &format!(
                "requests for the host `{host}` are not served: this server listens on loopback"
            ),
            "open the pages at http://127.0.0.1:PORT/ or http://localhost:PORT/",
        )
    }

    /// A solve that ended without a result (a panic in the library).
    pub fn internal() -> Self {
        Self::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "inshape::serve::internal",
            "the computation stopped unexpectedly",
            "report the request that caused it",
        )
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::to_string(&self).unwrap_or_else(|_| "{}".into());
        let mut response = (self.status, body).into_response();
        response.headers_mut().insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/json"),
        );
        response
    }
}

impl From<Error> for ApiError {
    fn from(e: Error) -> Self {
        Self::library(&e)
    }
}

/// The stages' own errors, as the library's `Error` reports them.
macro_rules! from_stage {
    ($($t:ty),*) => {$(
        impl From<$t> for ApiError {
            fn from(e: $t) -> Self {
                Self::library(&Error::from(e))
            }
        }
    )*};
}

from_stage!(
    inshape::spec::SpecError,
    inshape::export::ExportError,
    inshape::plot::PlotError,
    inshape::tune::MeasureError
);
