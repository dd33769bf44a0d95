//! A log of the pipeline's costly steps, every compile of a spec, every
//! derivation of a spec's requirements and every shaper certified, so a
//! test can hold the pipeline to one compile per design and one
//! certificate per shaper. It is off unless a test turns
//! it on with [`record`]. When off, each step costs one relaxed atomic load.
//! It sees every thread of the process, so a test that records runs alone
//! in its own test binary.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, MutexGuard, PoisonError};

static ON: AtomicBool = AtomicBool::new(false);
static LOG: Mutex<Log> = Mutex::new(Log {
    compiles: 0,
    requirements: 0,
    certified: Vec::new(),
});
/// Held for the whole of one [`record`], so two never overlap.
static RECORDING: Mutex<()> = Mutex::new(());

/// What ran while [`record`] was on.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Log {
    /// Specs compiled (`compile::compile`).
    pub compiles: usize,
    /// Requirements derived from a spec (`certify::requirements`).
    pub requirements: usize,
    /// Every shaper certified, in periods, as `(times, amplitudes)`, in the
    /// order certified (per thread).
    pub certified: Vec<(Vec<f64>, Vec<f64>)>,
}

fn log() -> MutexGuard<'static, Log> {
    LOG.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Notes one compile.
pub(crate) fn compiled() {
    if ON.load(Ordering::Relaxed) {
        log().compiles += 1;
    }
}

/// Notes one derivation of a spec's requirements.
pub(crate) fn derived() {
    if ON.load(Ordering::Relaxed) {
        log().requirements += 1;
    }
}

/// Notes one certificate, of the shaper with these times and amplitudes.
pub(crate) fn certified(shaper: impl FnOnce() -> (Vec<f64>, Vec<f64>)) {
    if ON.load(Ordering::Relaxed) {
        let shaper = shaper();
        log().certified.push(shaper);
    }
}

/// Turns the log off when a [`record`] ends, also by a panic.
struct Off;

impl Drop for Off {
    fn drop(&mut self) {
        ON.store(false, Ordering::SeqCst);
    }
}

/// Runs `f` with the log on and returns its result with what it compiled
/// and certified.
pub fn record<T>(f: impl FnOnce() -> T) -> (T, Log) {
    let _one = RECORDING.lock().unwrap_or_else(PoisonError::into_inner);
    *log() = Log::default();
    ON.store(true, Ordering::SeqCst);
    let out = {
        let _off = Off;
        f()
    };
    (out, std::mem::take(&mut *log()))
}
