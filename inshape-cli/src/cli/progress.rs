//! Progress on stderr: one spinner or bar per run, drawn on a terminal once
//! the run has taken [`DELAY`] (quick runs show nothing), and phase lines
//! with `-v`.
//!
//! The bar is process-wide because progress comes from library callbacks on
//! the main thread while the watchdog thread ticks it; anything else written to
//! stderr clears it first ([`clear`]), so that messages never mix with it.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::LazyLock;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Progress appears only for runs longer than this.
pub const DELAY: Duration = Duration::from_secs(1);

/// What the bar currently draws.
const NOTHING: u8 = 0;
const SPINNER: u8 = 1;
const COUNTER: u8 = 2;
const FRACTION: u8 = 3;

/// Not quiet, stderr a terminal, not yet cleared. Outside [`BAR`], so that
/// a run that draws nothing never builds one.
static ENABLED: AtomicBool = AtomicBool::new(false);

struct Bar {
    bar: ProgressBar,
    start: Instant,
    /// Drawn on stderr (after [`DELAY`]).
    shown: AtomicBool,
    /// [`NOTHING`] until the first report, then the style in use.
    kind: AtomicU8,
}

static BAR: LazyLock<Bar> = LazyLock::new(|| Bar {
    bar: ProgressBar::with_draw_target(None, ProgressDrawTarget::hidden()),
    start: Instant::now(),
    shown: AtomicBool::new(false),
    kind: AtomicU8::new(NOTHING),
});

/// Enables the bar unless `quiet` or stderr is not a terminal (the run's
/// clock starts here).
pub fn init(quiet: bool) {
    if !quiet && std::io::stderr().is_terminal() {
        LazyLock::force(&BAR);
        ENABLED.store(true, Ordering::Relaxed);
    }
}

/// Whether the bar may be drawn (not quiet, stderr a terminal, not cleared).
pub fn enabled() -> bool {
    ENABLED.load(Ordering::Relaxed)
}

fn style(kind: u8) {
    if BAR.kind.swap(kind, Ordering::Relaxed) == kind {
        return;
    }
    let template = match kind {
        SPINNER => "{spinner} {elapsed} {wide_msg}",
        FRACTION => "{msg} [{bar:40}] {percent}% ({elapsed})",
        _ => "{msg} [{bar:40}] {pos}/{len} ({eta})",
    };
    if let Ok(s) = ProgressStyle::with_template(template) {
        BAR.bar.set_style(s.progress_chars("=> "));
    }
}

/// The current phase of a computation without a known length (a spinner).
pub fn phase(message: String) {
    if !enabled() {
        return;
    }
    style(SPINNER);
    BAR.bar.set_message(message);
}

/// `done` of `total` steps of `message` (a bar).
pub fn count(message: &'static str, done: usize, total: usize) {
    if !enabled() {
        return;
    }
    style(COUNTER);
    BAR.bar.set_message(message);
    BAR.bar.set_length(total as u64);
    BAR.bar.set_position(done as u64);
}

/// A `fraction` (0 to 1) of `message` done (a bar in percent).
pub fn fraction(message: &'static str, fraction: f64) {
    if !enabled() {
        return;
    }
    style(FRACTION);
    BAR.bar.set_message(message);
    BAR.bar.set_length(1000);
    BAR.bar
        .set_position((1000.0 * fraction.clamp(0.0, 1.0)) as u64);
}

/// Shows the bar once it is due and has something to show, and redraws it
/// (called by the watchdog about ten times a second).
pub fn tick() {
    if !enabled() || BAR.kind.load(Ordering::Relaxed) == NOTHING {
        return;
    }
    if BAR.start.elapsed() >= DELAY && !BAR.shown.swap(true, Ordering::Relaxed) {
        BAR.bar.set_draw_target(ProgressDrawTarget::stderr());
    }
    BAR.bar.tick();
}

/// A line on stderr above the bar (`-v` phases).
pub fn line(text: &str) {
    if enabled() && BAR.shown.load(Ordering::Relaxed) {
        BAR.bar.println(text);
    } else {
        eprintln!("{text}");
    }
}

/// Removes the bar for good: the run writes its results and messages now.
pub fn clear() {
    if ENABLED.swap(false, Ordering::Relaxed) && BAR.shown.load(Ordering::Relaxed) {
        BAR.bar.finish_and_clear();
    }
}
