//! The time budget of one run: `--timeout` (default 120 s) for every command,
//! and Ctrl-C.
//!
//! The library stops cooperatively (its deadline and cancel flag are checked
//! before every seed, conic solve, band region cell and sweep member); a
//! command still running [`GRACE`] after its budget, or after Ctrl-C, is
//! ended here with the same error and the count of solves the library
//! reported, so that no command outlives `--timeout` by more than a second.
//! The command runs on the main thread; the watchdog that ends it is a
//! second thread, started only where the library cannot bound the command
//! by itself or a spinner is drawn, so that a built-in design's process
//! starts no thread at all (a thread's start, wake-up and exit cost more
//! than the design on a busy machine).

use std::io;
use std::panic::{self, AssertUnwindSafe};
use std::process;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use signal_hook::consts::SIGINT;

use inshape::solve::SolveError;
use inshape::{Error, Progress, RunOptions};

use super::output::Output;
use super::progress;
use super::EXIT_FAILED;

/// How long a command may overrun its budget before it is ended.
pub const GRACE: Duration = Duration::from_millis(500);
/// How often the watchdog redraws the progress spinner.
const TICK: Duration = Duration::from_millis(100);
/// Exit status after Ctrl-C (128 + SIGINT, as shells report it).
pub const EXIT_INTERRUPTED: i32 = 130;

/// The deadline and cancel flag every stage of one run shares.
#[derive(Clone)]
pub struct Budget {
    /// The user's time limit.
    pub timeout: Duration,
    /// When the run started.
    start: Instant,
    /// Set by Ctrl-C.
    pub cancel: Arc<AtomicBool>,
    /// Solves the library has reported so far (seeds started, band grids
    /// probed): how far a command the watchdog ends got.
    solves: Arc<AtomicUsize>,
}

impl Budget {
    /// A budget of `timeout` seconds (`None`: the default), validated.
    pub fn new(timeout: Option<f64>) -> Result<Self, Error> {
        let options = RunOptions::with_timeout_seconds(timeout)?;
        Ok(Self {
            timeout: options
                .timeout()
                .unwrap_or(inshape::RunOptions::DEFAULT_TIMEOUT),
            start: Instant::now(),
            cancel: Arc::new(AtomicBool::new(false)),
            solves: Arc::new(AtomicUsize::new(0)),
        })
    }

    /// Time left until the deadline.
    pub fn remaining(&self) -> Duration {
        self.timeout.saturating_sub(self.start.elapsed())
    }

    /// The error of a stopped command, with the solves the library reported
    /// (at least that many were tried).
    pub fn stopped(&self) -> Error {
        let seeds_tried = self.solves.load(Ordering::Relaxed);
        if self.cancel.load(Ordering::Relaxed) {
            Error::Solve(SolveError::Cancelled { seeds_tried })
        } else {
            Error::Solve(SolveError::TimedOut { seeds_tried })
        }
    }

    /// Design options for the library: the time left and the cancel flag,
    /// without progress (for commands that show their own, such as `sweep`).
    pub fn limits(&self) -> RunOptions {
        RunOptions::default()
            .with_timeout(self.remaining())
            .with_cancel_flag(Arc::clone(&self.cancel))
    }

    /// [`Budget::limits`] with the design's solves counted (for
    /// [`Budget::stopped`]) and its phases shown: on the spinner of a
    /// terminal, and as lines with `-v`.
    pub fn options(&self, out: &Output) -> RunOptions {
        let verbose = out.verbose();
        let shown = verbose || progress::enabled();
        let solves = Arc::clone(&self.solves);
        let probes = AtomicUsize::new(0);
        self.limits().on_progress(move |p| {
            if p.starts_solve() {
                solves.fetch_add(1, Ordering::Relaxed);
            }
            if shown {
                let text = phase(p, &probes);
                if verbose {
                    progress::line(&text);
                }
                progress::phase(text);
            }
        })
    }
}

/// One line per progress event; `probes` counts the band duration search's
/// grid solves (its secant and bisection steps).
fn phase(p: &Progress, probes: &AtomicUsize) -> String {
    match p {
        Progress::Seed { tried, total } => format!("exact system: seed {tried} of {total}"),
        Progress::GridSize { points, peak } => {
            let step = probes.fetch_add(1, Ordering::Relaxed) + 1;
            format!(
                "band duration search, step {step}: grid of {points} points, worst V / limit {peak:.4} ({})",
                if *peak <= 1.0 { "feasible" } else { "infeasible" }
            )
        }
        Progress::Compiling => "compiling the spec".to_string(),
        Progress::Certifying => {
            "certificate: dense evaluation and proven bounds of the shaper against the spec"
                .to_string()
        }
        other => format!("{other:?}"),
    }
}

/// Runs `command` on this thread under `budget`: Ctrl-C sets the cancel flag
/// (status 130 once the command stops), and unless `stops_itself` (the
/// library alone stops the command within [`GRACE`], which built-in designs
/// do) a watchdog thread draws the spinner and ends the process with the
/// time-out or cancellation error if the command overruns by more than
/// [`GRACE`]. On a terminal the watchdog always runs (the spinner).
pub fn supervise(
    budget: &Budget,
    out: &Output,
    stops_itself: bool,
    command: impl FnOnce() -> i32,
) -> i32 {
    // A failure only loses Ctrl-C handling.
    let _ = signal_hook::flag::register(SIGINT, Arc::clone(&budget.cancel));
    let watchdog = if !stops_itself || progress::enabled() {
        match watchdog(budget, *out) {
            Ok(handle) => Some(handle),
            Err(_) => {
                out.failure(
                    "inshape::io::thread",
                    "cannot start the watchdog thread",
                    "the system is out of threads or memory; try again",
                );
                return EXIT_FAILED;
            }
        }
    } else {
        None
    };
    // A panic is a failure of the run (its message is already on stderr).
    let code = panic::catch_unwind(AssertUnwindSafe(command)).unwrap_or(EXIT_FAILED);
    if let Some(handle) = &watchdog {
        onto_this_cpu(handle);
    }
    if budget.cancel.load(Ordering::Relaxed) {
        code.max(EXIT_INTERRUPTED)
    } else {
        code
    }
}

/// Starts the thread that ticks the spinner and ends the process
/// [`GRACE`] after the deadline, or after Ctrl-C, while the command runs.
/// Its loop never returns: the handle is kept (not detached) only so that
/// [`onto_this_cpu`] can name the thread.
fn watchdog(budget: &Budget, out: Output) -> io::Result<JoinHandle<()>> {
    let mut wake = Wake::new()?;
    let budget = budget.clone();
    std::thread::Builder::new()
        .name("watchdog".into())
        .spawn(move || {
            let mut deadline = budget.start + budget.timeout + GRACE;
            let mut interrupted = false;
            loop {
                progress::tick();
                if !interrupted && budget.cancel.load(Ordering::Relaxed) {
                    // Ctrl-C: give the command a moment to stop cleanly.
                    interrupted = true;
                    deadline = deadline.min(Instant::now() + GRACE);
                }
                let wait = deadline.saturating_duration_since(Instant::now()).min(TICK);
                if wait.is_zero() {
                    let (rendered, code) = out.ending(&budget.stopped());
                    if !rendered {
                        // The command stopped and wrote its own error: give
                        // it a moment to exit with its status.
                        std::thread::sleep(GRACE);
                    }
                    process::exit(if interrupted { EXIT_INTERRUPTED } else { code });
                }
                wake.wait(wait);
            }
        })
}

/// Moves the watchdog onto this thread's CPU once the command is done.
///
/// The process ends only when every thread has run to its exit, and the
/// kernel wakes the sleeping watchdog on the CPU it last ran on. When that
/// CPU is busy with another process, the exit waited for its time slice
/// (0.45 ms on average, up to 9.8 ms, at load 6; a few hundredths of a
/// millisecond when it is idle: docs/performance.md, "Process start-up").
/// On this CPU it runs as soon as the main thread has exited. Moving a
/// sleeping or waiting thread only rewrites its mask; the command has
/// finished, so the time-out is not at stake. A failure leaves the thread
/// where it is.
#[cfg(target_os = "linux")]
fn onto_this_cpu(handle: &JoinHandle<()>) {
    use std::os::unix::thread::JoinHandleExt;
    // SAFETY: `sched_getcpu` has no preconditions; the set is a zeroed
    // `cpu_set_t` with one bit set below `CPU_SETSIZE`, passed with its own
    // size; the `pthread_t` is of a thread that is not joined or detached
    // (the handle is alive), so it is valid even if the thread has ended.
    unsafe {
        let Ok(cpu) = usize::try_from(libc::sched_getcpu()) else {
            return;
        };
        if cpu >= libc::CPU_SETSIZE as usize {
            return;
        }
        let mut here: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut here);
        libc::pthread_setaffinity_np(
            handle.as_pthread_t(),
            std::mem::size_of::<libc::cpu_set_t>(),
            &here,
        );
    }
}

#[cfg(not(target_os = "linux"))]
fn onto_this_cpu(_handle: &JoinHandle<()>) {}

/// The watchdog's sleep, cut short by Ctrl-C where the platform allows:
/// on Unix the signal handler writes to a socket the watchdog reads.
#[cfg(unix)]
struct Wake(std::os::unix::net::UnixStream);

#[cfg(unix)]
impl Wake {
    fn new() -> io::Result<Self> {
        let (wake, signal) = std::os::unix::net::UnixStream::pair()?;
        signal_hook::low_level::pipe::register(SIGINT, signal)?;
        Ok(Self(wake))
    }

    /// Returns at a signal or after `wait`; the write end lives in the
    /// handler for good, so end of file never comes.
    fn wait(&mut self, wait: Duration) {
        use std::io::Read;
        let _ = self.0.set_read_timeout(Some(wait));
        let _ = self.0.read(&mut [0; 8]);
    }
}

/// Elsewhere the watchdog sees Ctrl-C at its next tick (within [`TICK`]).
#[cfg(not(unix))]
struct Wake;

#[cfg(not(unix))]
impl Wake {
    fn new() -> io::Result<Self> {
        Ok(Self)
    }

    fn wait(&mut self, wait: Duration) {
        std::thread::sleep(wait);
    }
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    /// The CPUs `thread` may run on, read back from the kernel.
    fn cpus_of(thread: &JoinHandle<()>) -> Vec<usize> {
        use std::os::unix::thread::JoinHandleExt;
        // SAFETY: a zeroed `cpu_set_t` of its own size; the thread is not
        // joined or detached while its handle is borrowed.
        let set = unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            let status = libc::pthread_getaffinity_np(
                thread.as_pthread_t(),
                std::mem::size_of::<libc::cpu_set_t>(),
                &mut set,
            );
            assert_eq!(status, 0, "pthread_getaffinity_np");
            set
        };
        // SAFETY: `CPU_ISSET` reads the set below `CPU_SETSIZE`.
        (0..libc::CPU_SETSIZE as usize)
            .filter(|&cpu| unsafe { libc::CPU_ISSET(cpu, &set) })
            .collect()
    }

    #[test]
    fn the_watchdog_is_moved_onto_the_callers_cpu_and_only_there() {
        let (stop, stopped) = std::sync::mpsc::channel::<()>();
        let thread = std::thread::spawn(move || {
            let _ = stopped.recv();
        });
        // The caller could be moved between reading its CPU and the call:
        // hold it on that CPU for the test (this test's thread only).
        // SAFETY: a zeroed `cpu_set_t` with one bit below `CPU_SETSIZE`,
        // passed with its own size.
        let here = unsafe {
            let here = usize::try_from(libc::sched_getcpu()).expect("sched_getcpu");
            let mut one: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(here, &mut one);
            let status = libc::sched_setaffinity(0, std::mem::size_of_val(&one), &one);
            assert_eq!(status, 0, "sched_setaffinity");
            here
        };
        onto_this_cpu(&thread);
        assert_eq!(cpus_of(&thread), vec![here]);
        stop.send(()).unwrap();
        thread.join().unwrap();
    }
}
