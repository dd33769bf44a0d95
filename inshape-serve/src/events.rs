//! Server-sent events of a long request (`Accept: text/event-stream`):
//! `progress` events while the library works, then one `result` event (the
//! answer's text) or one `error` event (the error object and its `status`).

use std::convert::Infallible;
use std::future::Future;
use std::sync::Arc;

use axum::http::{header, HeaderMap};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use futures_util::{stream, Stream, StreamExt};
use serde_json::{json, Value};
use tokio::sync::mpsc;

use inshape::tune::TuneStage;
use inshape::Progress;

use crate::app::{App, Arrival};
use crate::gate::{self, Job, Sink};
use crate::problem::ApiError;

/// Whether the client asked for events.
pub fn wanted(headers: &HeaderMap) -> bool {
    headers
        .get(header::ACCEPT)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|a| a.contains("text/event-stream"))
}

/// A tune's report as an event's data: `{"stage", "fraction"}`, the stages
/// of the command line's progress bar (what its designs report inside is
/// not shown).
pub fn tune_progress(p: &Progress) -> Option<Value> {
    let Progress::Tune { stage, fraction } = *p else {
        return None;
    };
    let stage = match stage {
        TuneStage::FixedScan => "fixed",
        TuneStage::Mainline => "mainline",
        TuneStage::Custom => "custom",
    };
    Some(json!({ "stage": stage, "fraction": fraction }))
}

/// A design's report as an event's data: `{"stage": "seed", "tried",
/// "total"}` (the exact solver starts a seed), `{"stage": "grid", "points",
/// "peak"}` (the band solver probed a grid) or `{"stage": "certifying"}`.
pub fn design_progress(p: &Progress) -> Option<Value> {
    Some(match *p {
        Progress::Seed { tried, total } => {
            json!({ "stage": "seed", "tried": tried, "total": total })
        }
        Progress::GridSize { points, peak } => json!({
            "stage": "grid",
            "points": points,
            "peak": if peak.is_finite() { json!(peak) } else { Value::Null },
        }),
        Progress::Certifying => json!({ "stage": "certifying" }),
        _ => return None,
    })
}

/// `work` solved as [`gate::solve`] does, answered as events: its progress
/// (the reports `shown` turns into data) while it runs, then its text or its
/// error. Dropping the stream (the client went away) drops the solve, which
/// cancels it.
pub fn answer<F>(
    app: App,
    arrival: Arrival,
    shown: fn(&Progress) -> Option<Value>,
    work: F,
) -> Response
where
    F: FnOnce(&Job) -> Result<String, ApiError> + Send + 'static,
{
    let (tx, rx) = mpsc::unbounded_channel::<Value>();
    let sink: Sink = Arc::new(move |p: &Progress| {
        if let Some(v) = shown(p) {
            let _ = tx.send(v);
        }
    });
    let solve =
        Box::pin(async move { gate::solve_reporting(&app, arrival, Some(sink), work).await });
    let events = messages(solve, rx).map(|m| {
        let (name, data) = m.parts();
        Ok::<_, Infallible>(Event::default().event(name).data(data))
    });
    Sse::new(events)
        .keep_alive(KeepAlive::default())
        .into_response()
}

/// One event of a long request.
enum Message {
    /// A progress report's data.
    Progress(Value),
    /// The answer: the text, or the error.
    Answer(Result<String, ApiError>),
}

impl Message {
    /// The event's name and data.
    fn parts(self) -> (&'static str, String) {
        match self {
            Message::Progress(data) => ("progress", data.to_string()),
            Message::Answer(Ok(text)) => ("result", text),
            Message::Answer(Err(e)) => {
                let mut v = serde_json::to_value(&e).unwrap_or_default();
                v["status"] = json!(e.status.as_u16());
                ("error", v.to_string())
            }
        }
    }
}

/// Where the stream of a solve is.
enum Stage<F> {
    /// Solving: reports are passed on as they come.
    Solving(F),
    /// Solved: the reports still queued go first, then this answer.
    Answered(Result<String, ApiError>),
    /// The answer has gone: nothing follows it (a solve answered 504 by the
    /// server may still be reporting).
    Done,
}

/// The reports from `reports` while `solve` runs, then every report still
/// queued when it ends, then its answer. The queue must be read again after
/// the end: the poll that starts a solve may also see it end (its blocking
/// thread can finish all its work before the poll looks at its handle),
/// after the queue was found empty in that same poll, and everything it
/// reported is queued by the time its end is seen.
fn messages<F>(solve: F, reports: mpsc::UnboundedReceiver<Value>) -> impl Stream<Item = Message>
where
    F: Future<Output = Result<String, ApiError>> + Unpin,
{
    stream::unfold(
        (Stage::Solving(solve), reports),
        |(stage, mut reports)| async move {
            let answer = match stage {
                Stage::Solving(mut solve) => tokio::select! {
                    biased;
                    Some(data) = reports.recv() => {
                        return Some((Message::Progress(data), (Stage::Solving(solve), reports)));
                    }
                    answer = &mut solve => answer,
                },
                Stage::Answered(answer) => answer,
                Stage::Done => return None,
            };
            match reports.try_recv() {
                Ok(data) => Some((Message::Progress(data), (Stage::Answered(answer), reports))),
                Err(_) => Some((Message::Answer(answer), (Stage::Done, reports))),
            }
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The events of `solve` with the reports of `reports`, as (name, data).
    fn events_of<F>(solve: F, reports: mpsc::UnboundedReceiver<Value>) -> Vec<(String, String)>
    where
        F: Future<Output = Result<String, ApiError>> + Unpin,
    {
        let runtime = tokio::runtime::Builder::new_current_thread()
            .build()
            .expect("a runtime");
        runtime.block_on(
            messages(solve, reports)
                .map(|m| {
                    let (name, data) = m.parts();
                    (name.to_string(), data)
                })
                .collect(),
        )
    }

    /// What a design of the race reports: two seeds, then its certificate.
    fn reported() -> Vec<Value> {
        vec![
            json!({ "stage": "seed", "tried": 1, "total": 2 }),
            json!({ "stage": "seed", "tried": 2, "total": 2 }),
            json!({ "stage": "certifying" }),
        ]
    }

    /// A solve whose work ends within the poll that starts it, the case that
    /// lost every progress event once in about 17 runs of the API tests
    /// under load (the blocking thread finished before the server's thread
    /// looked at its handle): its reports still come, in order, before its
    /// answer.
    #[test]
    fn a_solve_that_ends_in_the_poll_that_starts_it_streams_its_reports_first() {
        let (tx, rx) = mpsc::unbounded_channel();
        let solve = Box::pin(async move {
            for r in reported() {
                tx.send(r).expect("the stream reads");
            }
            Ok("the answer".to_string())
        });
        let mut expected: Vec<(String, String)> = reported()
            .iter()
            .map(|r| ("progress".to_string(), r.to_string()))
            .collect();
        expected.push(("result".into(), "the answer".into()));
        assert_eq!(events_of(solve, rx), expected);
    }

    /// Reports that come while the solve runs are passed on as they come;
    /// the error that ends it is the last event, even while a sender lives
    /// on (the server answers 504 while the library is still busy).
    #[test]
    fn reports_stream_while_the_solve_runs_and_nothing_follows_its_error() {
        let (tx, rx) = mpsc::unbounded_channel();
        let still_busy = tx.clone();
        let solve = Box::pin(async move {
            for r in reported() {
                tx.send(r).expect("the stream reads");
                tokio::task::yield_now().await;
            }
            Err(ApiError::deadline(2))
        });
        let events = events_of(solve, rx);
        drop(still_busy);
        let names: Vec<&str> = events.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["progress", "progress", "progress", "error"]);
        let error: Value = serde_json::from_str(&events[3].1).unwrap();
        assert_eq!(error["status"], 504);
        assert_eq!(error["code"], "inshape::solve::timed_out");
        assert_eq!(
            error["message"],
            "the design did not finish within the time limit (2 solve(s) tried)"
        );
    }
}
