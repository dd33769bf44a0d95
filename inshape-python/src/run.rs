//! Long solves off the Python thread: the GIL is released, and the calling
//! thread wakes every [`POLL`] to run Python's signal handlers, so Ctrl-C
//! (`KeyboardInterrupt`) returns within a fraction of a second.
//!
//! Solves run on a small pool of reused worker threads: starting a thread
//! per call would cost more than the rest of the call's overhead.

use std::ops::ControlFlow;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, RecvTimeoutError, SyncSender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

/// How often the waiting thread checks for signals.
const POLL: Duration = Duration::from_millis(50);

/// How often a long computation on the calling thread (GIL released) runs
/// Python's signal handlers.
const SIGNAL_EVERY: Duration = Duration::from_millis(20);

/// Most idle workers kept for reuse.
const MAX_IDLE: usize = 8;

type Job = Box<dyn FnOnce() + Send>;

/// Idle workers, each waiting on its own channel for one job.
static IDLE: Mutex<Vec<SyncSender<Job>>> = Mutex::new(Vec::new());

fn idle() -> std::sync::MutexGuard<'static, Vec<SyncSender<Job>>> {
    // A worker never panics while holding the lock; recover the list anyway.
    IDLE.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Runs `job` on an idle worker, or on a new one.
fn submit(job: Job) -> std::io::Result<()> {
    let mut job = job;
    while let Some(worker) = idle().pop() {
        match worker.send(job) {
            Ok(()) => return Ok(()),
            // That worker has exited; try the next.
            Err(returned) => job = returned.0,
        }
    }
    std::thread::Builder::new()
        .name("inshape-solve".into())
        .spawn(move || worker(job))
        .map(|_| ())
}

fn worker(first: Job) {
    let mut job = first;
    loop {
        // A panic is reported to the caller by its dropped result channel.
        let _ = catch_unwind(AssertUnwindSafe(job));
        let (tx, rx) = sync_channel::<Job>(0);
        {
            let mut idle = idle();
            if idle.len() >= MAX_IDLE {
                return;
            }
            idle.push(tx);
        }
        match rx.recv() {
            Ok(next) => job = next,
            Err(_) => return,
        }
    }
}

/// Runs `job` on a worker thread with the GIL released, returning its result
/// or the exception a signal handler raised. `job` is handed a cancel flag,
/// set when a signal handler raises: a job that passes it to the solver
/// (`RunOptions::with_cancel_flag`) stops within one solver step; the
/// caller returns at once either way.
pub fn interruptible<T, F>(py: Python<'_>, job: F) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce(Arc<AtomicBool>) -> T + Send + 'static,
{
    let cancel = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&cancel);
    let (tx, rx) = sync_channel(1);
    submit(Box::new(move || {
        // The receiver is gone only after an interrupt; nothing to tell then.
        let _ = tx.send(job(flag));
    }))
    .map_err(|e| PyRuntimeError::new_err(format!("cannot start a solver thread: {e}")))?;
    py.detach(move || loop {
        match rx.recv_timeout(POLL) {
            Ok(value) => return Ok(value),
            Err(RecvTimeoutError::Disconnected) => {
                return Err(PyRuntimeError::new_err(
                    "the solver thread stopped without a result (an internal error; please report the spec)",
                ))
            }
            Err(RecvTimeoutError::Timeout) => {
                if let Err(e) = Python::attach(|py| py.check_signals()) {
                    cancel.store(true, Ordering::Relaxed);
                    return Err(e);
                }
            }
        }
    })
}

/// Python's signal handlers, run at most every [`SIGNAL_EVERY`] (taking the
/// GIL only then); the exception a handler raises breaks the evaluation.
pub struct Signals {
    next: Instant,
}

impl Signals {
    /// Checks from now on.
    pub fn new() -> Self {
        Self {
            next: Instant::now() + SIGNAL_EVERY,
        }
    }

    /// Runs the handlers if [`SIGNAL_EVERY`] has passed since the last run.
    pub fn check(&mut self) -> ControlFlow<PyErr> {
        let now = Instant::now();
        if now < self.next {
            return ControlFlow::Continue(());
        }
        self.next = now + SIGNAL_EVERY;
        match Python::attach(|py| py.check_signals()) {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => ControlFlow::Break(e),
        }
    }
}
