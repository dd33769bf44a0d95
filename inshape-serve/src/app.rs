//! The router, the layers every request passes (origin check, body cap,
//! deadline, security headers) and the accept loop.

use std::future::Future;
use std::net::IpAddr;
use std::pin::pin;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::body::Body;
use axum::extract::DefaultBodyLimit;
use axum::extract::{Request, State};
use axum::http::{header, HeaderValue, Method};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::Router;
use hyper::server::conn::http1;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use tokio::net::TcpListener;
use tokio::sync::{watch, Semaphore};
use tower::ServiceExt;

use crate::gate::Gate;
use crate::problem::ApiError;
use crate::{assets, check, design, edit, plot, tune, Limits};

/// What every handler shares.
#[derive(Clone)]
pub struct App {
    /// The limits of every request.
    pub limits: Arc<Limits>,
    /// Whether the server listens on loopback only: then a request must name
    /// a loopback host (`127.0.0.1:PORT`, `localhost:PORT`, `[::1]:PORT`).
    pub loopback: bool,
    /// One solve per core, a bounded queue.
    pub gate: Arc<Gate>,
}

/// When a request arrived (its deadline counts from here) and whether its
/// client is still connected.
#[derive(Debug, Clone)]
pub struct Arrival {
    /// The arrival.
    pub at: Instant,
    /// Turns true when the client's connection closes.
    pub gone: watch::Receiver<bool>,
    /// Solves the library reported starting for this request
    /// ([`inshape::Progress::starts_solve`]): how far a request answered 504
    /// by the server itself got.
    pub solves: Arc<AtomicUsize>,
}

impl Arrival {
    /// Completes when the client has gone away (never, for a request
    /// that did not come over a connection of the accept loop).
    pub async fn client_gone(&self) {
        let mut gone = self.gone.clone();
        if gone.wait_for(|g| *g).await.is_err() {
            // The connection's watcher ended without seeing a close.
            std::future::pending::<()>().await;
        }
    }
}

/// The close watch of the connection a request came on.
#[derive(Debug, Clone)]
struct Peer(watch::Receiver<bool>);

/// How long past its deadline a request may run before it is answered 504
/// whatever the solve is doing (the library stops at its next check).
pub const GRACE: Duration = Duration::from_millis(500);

/// The content-security policy of every response: nothing but this server's
/// own assets and API, no inline script, no framing.
const CSP: &str = "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; connect-src 'self'; font-src 'self'; form-action 'self'; base-uri 'none'; frame-ancestors 'none'";

/// The application for a server bound to `bind`: pages, assets and the
/// API, behind the layers.
pub fn router(limits: Arc<Limits>, bind: IpAddr) -> Router {
    let app = App {
        gate: Arc::new(Gate::new(limits.solvers, limits.queue, limits.queue_wait)),
        limits,
        loopback: bind.is_loopback(),
    };
    Router::new()
        .route("/api/design", post(design::design))
        .route("/api/designer", post(design::designer))
        .route("/api/check", post(check::check))
        .route("/api/tune", post(tune::tune))
        .route("/api/tuner", post(tune::tuner))
        .route("/api/plot", post(plot::plot))
        .route("/api/spec/edit", post(edit::edit))
        .route("/api/spec/form", post(edit::form))
        .route("/api/health", get(health))
        .fallback(assets::asset)
        .layer(DefaultBodyLimit::max(app.limits.body))
        .layer(middleware::from_fn_with_state(app.clone(), bounded))
        .layer(middleware::from_fn(headers))
        .with_state(app)
}

async fn health() -> &'static str {
    "ok\n"
}

/// Refuses a cross-site request, a body declared longer than the cap (413,
/// before reading any of it) and a request past its deadline (504).
async fn bounded(State(app): State<App>, mut request: Request, next: Next) -> Response {
    if let Err(e) = local_host(&request, app.loopback).and_then(|()| same_origin(&request)) {
        return e.into_response();
    }
    let declared = request
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    if declared.is_some_and(|n| n > app.limits.body as u64) {
        let mut response = ApiError::too_large(app.limits.body).into_response();
        // The unread body makes the connection unusable: close it.
        response
            .headers_mut()
            .insert(header::CONNECTION, HeaderValue::from_static("close"));
        return response;
    }
    let gone = match request.extensions().get::<Peer>() {
        Some(Peer(gone)) => gone.clone(),
        None => watch::channel(false).1,
    };
    let solves = Arc::new(AtomicUsize::new(0));
    request.extensions_mut().insert(Arrival {
        at: Instant::now(),
        gone,
        solves: Arc::clone(&solves),
    });
    let budget = app.limits.deadline + GRACE;
    match tokio::time::timeout(budget, next.run(request)).await {
        Ok(response) => response,
        // The handler's future is dropped here, which cancels its solve.
        Err(_) => ApiError::deadline(solves.load(Ordering::Relaxed)).into_response(),
    }
}

/// A browser sends `Origin` with every cross-origin POST: one that is not
/// this server's own page is refused, so that a web site cannot make the
/// visitor's machine run solves (or, by DNS rebinding, read results).
fn same_origin(request: &Request) -> Result<(), ApiError> {
    if request.method() == Method::GET || request.method() == Method::HEAD {
        return Ok(());
    }
    let Some(origin) = request.headers().get(header::ORIGIN) else {
        return Ok(());
    };
    let host = request
        .headers()
        .get(header::HOST)
        .and_then(|h| h.to_str().ok());
    let origin = origin.to_str().unwrap_or("");
    let own = host.is_some_and(|h| origin == format!("http://{h}"));
    if own {
        Ok(())
    } else {
        Err(ApiError::forbidden_origin(origin))
    }
}

/// On a loopback server, the `Host` a request names must be a loopback
/// name: a web page whose own name was made to resolve to 127.0.0.1 (DNS
/// rebinding) sends its own name, and is refused.
fn local_host(request: &Request, loopback: bool) -> Result<(), ApiError> {
    if !loopback {
        return Ok(());
    }
    let host = request
        .headers()
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .unwrap_or("");
    // Without the port: `[::1]:8731`, `localhost:8731`, `127.0.0.1`.
    let name = match host.rsplit_once(':') {
        Some((name, port)) if port.bytes().all(|b| b.is_ascii_digit()) => name,
        _ => host,
    };
    let name = name.trim_start_matches('[').trim_end_matches(']');
    let local = name.eq_ignore_ascii_case("localhost")
        || name.parse::<IpAddr>().is_ok_and(|ip| ip.is_loopback());
    if local {
        Ok(())
    } else {
        Err(ApiError::forbidden_host(host))
    }
}

/// Security headers on every response.
async fn headers(request: Request, next: Next) -> Response {
    let mut response = next.run(request).await;
    let h = response.headers_mut();
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(CSP),
    );
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    h.insert(
        header::REFERRER_POLICY,
        HeaderValue::from_static("no-referrer"),
    );
    h.insert(header::X_FRAME_OPTIONS, HeaderValue::from_static("DENY"));
    h.entry(header::CACHE_CONTROL)
        .or_insert(HeaderValue::from_static("no-store"));
    response
}

/// Accepts connections until `shutdown`, each served on a task of its own
/// (HTTP/1.1 with keep-alive; a header must arrive within
/// [`crate::HEADER_TIMEOUT`]), at most [`crate::MAX_CONNECTIONS`] at once.
pub async fn accept_loop(listener: TcpListener, app: Router, shutdown: impl Future<Output = ()>) {
    let open = Arc::new(Semaphore::new(crate::MAX_CONNECTIONS));
    let mut shutdown = pin!(shutdown);
    loop {
        let permit = tokio::select! {
            p = Arc::clone(&open).acquire_owned() => match p {
                Ok(p) => p,
                Err(_) => return,
            },
            () = &mut shutdown => return,
        };
        let stream = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok((stream, _)) => stream,
                // Out of descriptors, say: wait a moment rather than spin.
                Err(_) => {
                    tokio::time::sleep(Duration::from_millis(20)).await;
                    continue;
                }
            },
            () = &mut shutdown => return,
        };
        let _ = stream.set_nodelay(true);
        let Ok((stream, gone)) = watch_close(stream) else {
            continue;
        };
        let peer = Peer(gone);
        let service = TowerToHyperService::new(app.clone().map_request(
            move |mut r: Request<hyper::body::Incoming>| {
                r.extensions_mut().insert(peer.clone());
                r.map(Body::new)
            },
        ));
        tokio::spawn(async move {
            let _permit = permit;
            let mut builder = http1::Builder::new();
            builder
                .timer(TokioTimer::new())
                .header_read_timeout(crate::HEADER_TIMEOUT);
            let _ = builder
                .serve_connection(TokioIo::new(stream), service)
                .await;
        });
    }
}

/// How often a watcher looks again when the client has sent more than the
/// request being served (a pipelined request it will read later).
const PEEK_AGAIN: Duration = Duration::from_millis(100);

/// The connection, and a watch that turns true once its client has closed
/// it: hyper does not notice a close while a request is being computed, so
/// a second handle on the socket waits for it to become readable and peeks
/// (0 bytes: closed). The watcher ends with the connection.
fn watch_close(
    stream: tokio::net::TcpStream,
) -> std::io::Result<(tokio::net::TcpStream, watch::Receiver<bool>)> {
    let std = stream.into_std()?;
    let probe = tokio::net::TcpStream::from_std(std.try_clone()?)?;
    let stream = tokio::net::TcpStream::from_std(std)?;
    let (tx, rx) = watch::channel(false);
    tokio::spawn(async move {
        let mut byte = [0u8; 1];
        loop {
            tokio::select! {
                peeked = probe.peek(&mut byte) => match peeked {
                    Ok(0) | Err(_) => {
                        let _ = tx.send(true);
                        return;
                    }
                    Ok(_) => tokio::time::sleep(PEEK_AGAIN).await,
                },
                () = tx.closed() => return,
            }
        }
    });
    Ok((stream, rx))
}
