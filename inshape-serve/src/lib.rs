//! `inshape serve`: the designer, tuner and checker in a browser, and an HTTP
//! API that is the command line's contract (docs/serve.md).
//!
//! Every computation is the library's; this crate reads requests, bounds them
//! (body size, deadline, one solve per core, a bounded queue), calls the same
//! library functions as the command line and writes their output unchanged.
//! No request touches the file system: spec text, shaper lines and recordings
//! come in the request body, and every page asset is compiled into the binary.

mod app;
mod assets;
mod check;
mod design;
mod edit;
mod events;
mod figure;
mod form;
mod gate;
mod input;
mod plot;
mod problem;
mod tune;

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::sync::Arc;
use std::time::Duration;

use tokio::net::TcpListener;

pub use app::router;

/// Default request body cap: 64 MiB (a long recording, gzipped or not).
pub const DEFAULT_BODY_LIMIT: usize = 64 << 20;
/// Default deadline of one request, from its arrival to its last byte.
pub const DEFAULT_DEADLINE: Duration = Duration::from_secs(120);
/// Requests that may wait for a solver at once; more are refused (503).
pub const DEFAULT_QUEUE: usize = 256;
/// How long a request waits for a solver before it is refused (503).
pub const DEFAULT_QUEUE_WAIT: Duration = Duration::from_secs(5);
/// Most connections open at once; further ones wait in the kernel's backlog.
const MAX_CONNECTIONS: usize = 1024;
/// How long a client may take to send a request's header.
const HEADER_TIMEOUT: Duration = Duration::from_secs(10);

/// How the server bounds its work.
#[derive(Debug, Clone)]
pub struct Limits {
    /// Largest request body in bytes; a longer one is refused (413) before
    /// the rest of it is read.
    pub body: usize,
    /// Deadline of every request (504 past it; the solve is cancelled).
    pub deadline: Duration,
    /// Solves that run at once (default: one per core).
    pub solvers: usize,
    /// Requests that may wait for a solver.
    pub queue: usize,
    /// How long one may wait.
    pub queue_wait: Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            body: DEFAULT_BODY_LIMIT,
            deadline: DEFAULT_DEADLINE,
            solvers: std::thread::available_parallelism().map_or(1, |n| n.get()),
            queue: DEFAULT_QUEUE,
            queue_wait: DEFAULT_QUEUE_WAIT,
        }
    }
}

/// Where the server listens and how it bounds its work.
#[derive(Debug, Clone)]
pub struct Config {
    /// Address to bind (default 127.0.0.1: only this machine can connect).
    pub bind: IpAddr,
    /// Port (0: any free port).
    pub port: u16,
    /// The limits of every request.
    pub limits: Limits,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            bind: IpAddr::V4(Ipv4Addr::LOCALHOST),
            port: 8731,
            limits: Limits::default(),
        }
    }
}

/// A server bound to its address, not yet serving.
pub struct Server {
    listener: TcpListener,
    app: axum::Router,
}

impl Server {
    /// Binds `config.bind:config.port`.
    pub async fn bind(config: &Config) -> std::io::Result<Self> {
        let listener = TcpListener::bind(SocketAddr::new(config.bind, config.port)).await?;
        Ok(Self {
            listener,
            app: router(Arc::new(config.limits.clone()), config.bind),
        })
    }

    /// The address actually bound (the port chosen for port 0).
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.listener.local_addr()
    }

    /// Serves until `shutdown` completes; connections in progress are
    /// dropped then (their solves cancelled).
    pub async fn run(self, shutdown: impl std::future::Future<Output = ()>) {
        app::accept_loop(self.listener, self.app, shutdown).await;
    }
}

/// Runs the server on a runtime of its own until Ctrl-C, calling `started`
/// with the bound address once it listens (the command line prints it).
pub fn serve(config: &Config, started: impl FnOnce(SocketAddr)) -> std::io::Result<()> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    runtime.block_on(async {
        let server = Server::bind(config).await?;
        started(server.local_addr()?);
        server
            .run(async {
                let _ = tokio::signal::ctrl_c().await;
            })
            .await;
        Ok(())
    })
}

/// A server on a thread of its own, stopped when dropped: for tests and for
/// programs that embed the application.
pub struct Background {
    addr: SocketAddr,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Background {
    /// Binds `config` (port 0 picks a free port) and serves on a new thread.
    pub fn start(config: &Config) -> std::io::Result<Self> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .build()?;
        let server = runtime.block_on(Server::bind(config))?;
        let addr = server.local_addr()?;
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let thread = std::thread::Builder::new()
            .name("inshape-serve".into())
            .spawn(move || {
                runtime.block_on(server.run(async {
                    let _ = stopped.await;
                }));
                // Solves still running are cancelled with their requests;
                // do not wait for them.
                runtime.shutdown_background();
            })?;
        Ok(Self {
            addr,
            stop: Some(stop),
            thread: Some(thread),
        })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// `http://ADDR` followed by `path`.
    pub fn url(&self, path: &str) -> String {
        format!("http://{}{path}", self.addr)
    }
}

impl Drop for Background {
    fn drop(&mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
