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
    if (!stops_itself || progress::enabled()) && watchdog(budget, *out).is_err() {
        out.failure(
            "inshape::io::thread",
            "cannot start the watchdog thread",
            "the system is out of threads or memory; try again",
        );
        return EXIT_FAILED;
    }
    // A panic is a failure of the run (its message is already on stderr).
    let code = panic::catch_unwind(AssertUnwindSafe(command)).unwrap_or(EXIT_FAILED);
    if budget.cancel.load(Ordering::Relaxed) {
        code.max(EXIT_INTERRUPTED)
    } else {
        code
    }
}

/// Starts the thread that ticks the spinner and ends the process
/// [`GRACE`] after the deadline, or after Ctrl-C, while the command runs.
fn watchdog(budget: &Budget, out: Output) -> io::Result<()> {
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
        })?;
    Ok(())
}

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
