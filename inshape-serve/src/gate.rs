//! One solve per core at once, a bounded queue in front, and the deadline and
//! cancel flag of each solve.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use inshape::{Progress, RunOptions};
use tokio::sync::{OwnedSemaphorePermit, Semaphore};

use crate::app::{App, Arrival, GRACE};
use crate::problem::ApiError;

/// The solvers and their queue.
pub struct Gate {
    permits: Arc<Semaphore>,
    waiting: AtomicUsize,
    queue: usize,
    wait: Duration,
}

/// Counts a waiting request for as long as it waits (also when its client
/// goes away meanwhile and its future is dropped).
struct Waiting<'a>(&'a AtomicUsize);

impl Drop for Waiting<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

impl Gate {
    /// `solvers` solves at once, `queue` requests waiting at most `wait`.
    pub fn new(solvers: usize, queue: usize, wait: Duration) -> Self {
        Self {
            permits: Arc::new(Semaphore::new(solvers.max(1))),
            waiting: AtomicUsize::new(0),
            queue,
            wait,
        }
    }

    /// A solver, or 503 when the queue is full or the wait too long.
    async fn enter(&self) -> Result<OwnedSemaphorePermit, ApiError> {
        if let Ok(p) = Arc::clone(&self.permits).try_acquire_owned() {
            return Ok(p);
        }
        if self.waiting.fetch_add(1, Ordering::SeqCst) >= self.queue {
            self.waiting.fetch_sub(1, Ordering::SeqCst);
            return Err(ApiError::busy(self.queue, self.wait));
        }
        let _waiting = Waiting(&self.waiting);
        match tokio::time::timeout(self.wait, Arc::clone(&self.permits).acquire_owned()).await {
            Ok(Ok(p)) => Ok(p),
            _ => Err(ApiError::busy(self.queue, self.wait)),
        }
    }
}

/// What a solve gets: library options with the request's deadline and a
/// cancel flag that is set when the client goes away.
#[derive(Clone)]
pub struct Job {
    /// Set when the request is dropped (client gone, deadline passed).
    pub cancel: Arc<AtomicBool>,
    /// The request's deadline.
    pub deadline: Instant,
    /// Where the library's progress goes (a request that streams events).
    progress: Option<Sink>,
    /// The request's count of solves started ([`Arrival::solves`]).
    solves: Arc<AtomicUsize>,
}

/// A receiver of the library's progress reports.
pub type Sink = Arc<dyn Fn(&Progress) + Send + Sync>;

impl Job {
    /// Run options: the request's deadline, the cancel flag and, for a
    /// request that streams events, the progress callback.
    pub fn options(&self) -> RunOptions {
        let sink = self.progress.clone();
        let solves = Arc::clone(&self.solves);
        RunOptions::default()
            .with_deadline(self.deadline)
            .with_cancel_flag(Arc::clone(&self.cancel))
            .on_progress(move |p| {
                if p.starts_solve() {
                    solves.fetch_add(1, Ordering::Relaxed);
                }
                if let Some(sink) = &sink {
                    sink(p);
                }
            })
    }
}

/// Sets the flag when dropped: the request's future is dropped when its
/// client disconnects or its deadline passes.
struct CancelOnDrop(Arc<AtomicBool>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// Runs `work` on a blocking thread once a solver is free, under the
/// request's deadline; the solver stays taken until `work` returns, also
/// when the request has already been answered 504 or its client is gone.
pub async fn solve<T, F>(app: &App, arrival: Arrival, work: F) -> Result<T, ApiError>
where
    T: Send + 'static,
    F: FnOnce(&Job) -> Result<T, ApiError> + Send + 'static,
{
    solve_reporting(app, arrival, None, work).await
}

/// [`solve`], the library's progress reports going to `progress`.
pub async fn solve_reporting<T, F>(
    app: &App,
    arrival: Arrival,
    progress: Option<Sink>,
    work: F,
) -> Result<T, ApiError>
where
    T: Send + 'static,
    F: FnOnce(&Job) -> Result<T, ApiError> + Send + 'static,
{
    // A client that leaves stops its request, waiting or solving: the
    // dropped future sets the cancel flag.
    tokio::select! {
        result = run(app, &arrival, progress, work) => result,
        () = arrival.client_gone() => Err(ApiError::gone()),
    }
}

async fn run<T, F>(
    app: &App,
    arrival: &Arrival,
    progress: Option<Sink>,
    work: F,
) -> Result<T, ApiError>
where
    T: Send + 'static,
    F: FnOnce(&Job) -> Result<T, ApiError> + Send + 'static,
{
    let permit = app.gate.enter().await?;
    let job = Job {
        cancel: Arc::new(AtomicBool::new(false)),
        deadline: arrival.at + app.limits.deadline,
        progress,
        solves: Arc::clone(&arrival.solves),
    };
    let _cancel = CancelOnDrop(Arc::clone(&job.cancel));
    let left = job.deadline.saturating_duration_since(Instant::now()) + GRACE;
    let handle = tokio::task::spawn_blocking(move || {
        let _permit = permit;
        work(&job)
    });
    match tokio::time::timeout(left, handle).await {
        Ok(Ok(result)) => result,
        Ok(Err(_)) => Err(ApiError::internal()),
        Err(_) => Err(ApiError::deadline(arrival.solves.load(Ordering::Relaxed))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use std::sync::mpsc;

    use tokio::sync::watch;

    use crate::Limits;

    /// Solves that the library reports starting for `spec`.
    fn solves_of(spec: &inshape::spec::Spec) -> usize {
        let solves = Arc::new(AtomicUsize::new(0));
        let counted = Arc::clone(&solves);
        let options = RunOptions::default().on_progress(move |p| {
            if p.starts_solve() {
                counted.fetch_add(1, Ordering::Relaxed);
            }
        });
        inshape::design_with(spec, &options).expect("a design");
        solves.load(Ordering::Relaxed)
    }

    /// A library still busy half a second past the deadline (here a work
    /// that designs, then blocks until the test lets it go) is answered 504
    /// by the server, in the command line's words with the solves it
    /// reported; its solver stays taken until the work returns.
    #[test]
    fn a_solve_still_busy_past_its_grace_is_504_and_keeps_its_solver() {
        // Long enough for the work's design (milliseconds) to finish within it.
        let deadline = Duration::from_secs(1);
        let app = App {
            limits: Arc::new(Limits {
                deadline,
                ..Limits::default()
            }),
            loopback: true,
            gate: Arc::new(Gate::new(1, 0, Duration::from_secs(5))),
        };
        // A request that did not come over a connection: its client never goes.
        let arrival = Arrival {
            at: Instant::now(),
            gone: watch::channel(false).1,
            solves: Arc::new(AtomicUsize::new(0)),
        };
        let spec: inshape::spec::Spec =
            "[[mode]]\nfrequency = 40.0\ndamping = 0.1\n\n[curve]\nderivatives = 0\n"
                .parse()
                .unwrap();
        let expected = solves_of(&spec);
        assert!(expected >= 1);
        let (release, released) = mpsc::channel::<()>();
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .unwrap();
        let answer = runtime.block_on(solve(&app, arrival.clone(), move |job| {
            let design = inshape::design_with(&spec, &job.options());
            // Busy, without looking at the deadline, until let go.
            let _ = released.recv();
            Ok(design.is_ok())
        }));
        let e = answer.expect_err("the server's own 504");
        assert!(arrival.at.elapsed() >= deadline + GRACE);
        assert_eq!(e.status.as_u16(), 504);
        assert_eq!(e.code, "inshape::solve::timed_out");
        assert_eq!(
            e.message,
            format!("the design did not finish within the time limit ({expected} solve(s) tried)")
        );
        assert_eq!(app.gate.permits.available_permits(), 0);
        release.send(()).unwrap();
        // The solver comes back once the work returns.
        let back = runtime.block_on(async {
            tokio::time::timeout(Duration::from_secs(60), app.gate.permits.acquire()).await
        });
        assert!(matches!(back, Ok(Ok(_))));
    }
}
