//! Long solves off the Python thread: the GIL is released, and the calling
//! thread wakes every [`POLL`] to run Python's signal handlers, so Ctrl-C
//! (`KeyboardInterrupt`) returns within a fraction of a second.

use std::sync::mpsc::{sync_channel, RecvTimeoutError};
use std::time::Duration;

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

/// How often the waiting thread checks for signals.
const POLL: Duration = Duration::from_millis(50);

/// Runs `job` on a worker thread with the GIL released, returning its result
/// or the exception a signal handler raised (then the worker is abandoned:
/// it stops at its own deadline).
pub fn interruptible<T, F>(py: Python<'_>, job: F) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce() -> T + Send + 'static,
{
    let (tx, rx) = sync_channel(1);
    std::thread::Builder::new()
        .name("inshape-solve".into())
        .spawn(move || {
            // The receiver is gone only after an interrupt; nothing to tell then.
            let _ = tx.send(job());
        })
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start a solver thread: {e}")))?;
    py.detach(move || loop {
        match rx.recv_timeout(POLL) {
            Ok(value) => return Ok(value),
            Err(RecvTimeoutError::Disconnected) => {
                return Err(PyRuntimeError::new_err(
                    "the solver thread stopped without a result (an internal error; please report the spec)",
                ))
            }
            Err(RecvTimeoutError::Timeout) => Python::attach(|py| py.check_signals())?,
        }
    })
}
