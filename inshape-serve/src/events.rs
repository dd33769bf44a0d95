//! Server-sent events of a long request (`Accept: text/event-stream`):
//! `progress` events while the library works, then one `result` event (the
//! answer's text) or one `error` event (the error object and its `status`).

use std::convert::Infallible;
use std::sync::Arc;

use axum::http::{header, HeaderMap};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use futures_util::stream;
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
    let events = stream::unfold((Some(solve), rx), |(solve, mut rx)| async move {
        let mut solve = solve?;
        let event = tokio::select! {
            biased;
            Some(data) = rx.recv() => {
                let event = Event::default().event("progress").data(data.to_string());
                return Some((Ok::<_, Infallible>(event), (Some(solve), rx)));
            }
            result = &mut solve => match result {
                Ok(text) => Event::default().event("result").data(text),
                Err(e) => {
                    let mut v = serde_json::to_value(&e).unwrap_or_default();
                    v["status"] = json!(e.status.as_u16());
                    Event::default().event("error").data(v.to_string())
                }
            },
        };
        Some((Ok(event), (None, rx)))
    });
    Sse::new(events)
        .keep_alive(KeepAlive::default())
        .into_response()
}
