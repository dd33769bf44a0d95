//! Run control shared by every computation: [`RunOptions`] (the deadline,
//! the caller's cancel flag and a progress callback) that design, sweep and
//! tune take, and its solvers' face, `Control`, checked at the same points
//! (before every seed, continuation step and Levenberg-Marquardt evaluation,
//! before every conic solve and inside clarabel's iterations, before every
//! kernel block of the band solver's hump scans and every cell of its region
//! search, in a certificate's long parts, between sweep members and tune
//! stages).

use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::SolveError;
use crate::usage::UsageError;

/// What a long computation reports while it runs: its stage and, where its
/// work is known in advance, the fraction done ([`Progress::fraction`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Progress {
    /// A design's exact solver starts seed `tried` (1-based) of `total`.
    Seed {
        /// This seed's number, from 1.
        tried: usize,
        /// Seeds the problem has (fallback seeds come on top).
        total: usize,
    },
    /// A spec is being compiled (once per design).
    Compiling,
    /// A shaper is being certified against the spec (once per shaper).
    Certifying,
    /// A design's band solver probed a grid of `points` columns.
    GridSize {
        /// Grid columns of the program.
        points: usize,
        /// Its sampled optimum of max V / limit (feasible when at most 1).
        peak: f64,
    },
    /// A sweep has solved `done` of its `total` members (midpoints included).
    Members {
        /// Members solved.
        done: usize,
        /// Members in all.
        total: usize,
    },
    /// A tune is in `stage`, this fraction of it done.
    Tune {
        /// The stage.
        stage: TuneStage,
        /// Share of the stage done, in [0, 1].
        fraction: f64,
    },
}

impl Progress {
    /// Whether this reports a solve starting (an exact solver's seed, a band
    /// solver's grid probe): what the count of solves tried in a time-out
    /// error, from a caller that stops the computation itself, counts.
    pub fn starts_solve(&self) -> bool {
        matches!(self, Progress::Seed { .. } | Progress::GridSize { .. })
    }

    /// The share of the work done, in [0, 1], where it is known: a sweep's
    /// members, a tune stage's fraction, a seed's number among the seeds.
    pub fn fraction(&self) -> Option<f64> {
        match *self {
            Progress::Seed { tried, total } if total > 0 => {
                Some((tried.saturating_sub(1)) as f64 / total as f64)
            }
            Progress::Members { done, total } if total > 0 => Some(done as f64 / total as f64),
            Progress::Tune { fraction, .. } => Some(fraction),
            _ => None,
        }
    }
}

/// The stage of a tune a progress report is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TuneStage {
    /// The fixed-family scan.
    FixedScan,
    /// Mainline Klipper's families with their arguments tuned.
    Mainline,
    /// The custom design (centroid scan, Pareto front, refinement).
    Custom,
}

/// A progress callback.
pub(crate) type ProgressFn = dyn Fn(&Progress) + Send + Sync;

/// When a computation gives up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Deadline {
    Never,
    /// This long after the computation starts.
    After(Duration),
    /// At this instant.
    At(Instant),
}

/// How a design, a sweep or a tune runs: its deadline, the caller's cancel
/// flag and a progress callback. What to compute is the request's own
/// (the spec, the [`SweepRequest`](crate::sweep::SweepRequest), the
/// [`TuneOptions`](crate::tune::TuneOptions)); this is only how long and who
/// is told.
///
/// ```
/// use std::sync::atomic::AtomicBool;
/// use std::sync::Arc;
/// use std::time::Duration;
///
/// let cancel = Arc::new(AtomicBool::new(false));
/// let options = inshape::RunOptions::default()
///     .with_timeout(Duration::from_secs(10))
///     .with_cancel_flag(Arc::clone(&cancel))
///     .on_progress(|p| eprintln!("{p:?} {:?}", p.fraction()));
/// assert_eq!(options.timeout(), Some(Duration::from_secs(10)));
/// ```
#[derive(Clone)]
pub struct RunOptions {
    deadline: Deadline,
    cancel: Option<Arc<AtomicBool>>,
    progress: Option<Arc<ProgressFn>>,
}

/// The longest time limit [`RunOptions::with_timeout_seconds`] accepts.
pub(crate) const MAX_TIMEOUT_SECONDS: f64 = 1e6;

/// The default time limit: a computation that has not finished in two
/// minutes is reported as timed out rather than left to run.
const DEFAULT_TIMEOUT: Duration = Duration::from_secs(120);

impl Default for RunOptions {
    /// A time limit of [`RunOptions::DEFAULT_TIMEOUT`], no cancel flag, no progress.
    fn default() -> Self {
        Self {
            deadline: Deadline::After(DEFAULT_TIMEOUT),
            cancel: None,
            progress: None,
        }
    }
}

impl fmt::Debug for RunOptions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RunOptions")
            .field("deadline", &self.deadline)
            .field("cancel", &self.cancel)
            .field("progress", &self.progress.as_ref().map(|_| "callback"))
            .finish()
    }
}

impl RunOptions {
    /// The default time limit, two minutes: a computation that has not
    /// finished by then is reported as timed out rather than left to run.
    pub const DEFAULT_TIMEOUT: Duration = DEFAULT_TIMEOUT;

    /// These options with a time limit, counted from when the computation
    /// starts.
    pub fn with_timeout(mut self, timeout: Duration) -> Self {
        self.deadline = Deadline::After(timeout);
        self
    }

    /// These options stopping at `deadline` (an instant: for a caller whose
    /// own limit started before the computation, e.g. with reading its input).
    pub fn with_deadline(mut self, deadline: Instant) -> Self {
        self.deadline = Deadline::At(deadline);
        self
    }

    /// These options without a time limit.
    pub fn without_timeout(mut self) -> Self {
        self.deadline = Deadline::Never;
        self
    }

    /// These options with a cancel flag: set it (from any thread) to stop the
    /// computation with its cancelled error
    /// ([`SolveError::Cancelled`](crate::solve::SolveError::Cancelled), or the
    /// tune's [`TuneError::Cancelled`](crate::tune::TuneError::Cancelled)).
    pub fn with_cancel_flag(mut self, cancel: Arc<AtomicBool>) -> Self {
        self.cancel = Some(cancel);
        self
    }

    /// These options with a progress callback (called on the computation's
    /// threads).
    pub fn on_progress(mut self, progress: impl Fn(&Progress) + Send + Sync + 'static) -> Self {
        self.progress = Some(Arc::new(progress));
        self
    }

    /// Options from a user-given timeout in seconds (`None`: the default);
    /// anything but a positive finite number is a usage error naming the
    /// parameter `timeout`.
    pub fn with_timeout_seconds(seconds: Option<f64>) -> Result<Self, UsageError> {
        match seconds {
            None => Ok(Self::default()),
            Some(t) if t.is_finite() && t > 0.0 && t <= MAX_TIMEOUT_SECONDS => {
                Ok(Self::default().with_timeout(Duration::from_secs_f64(t)))
            }
            Some(t) => Err(UsageError::new(
                format!(
                    "`timeout` = {} is not a time limit: give seconds above 0 and at most {MAX_TIMEOUT_SECONDS:e} (11.6 days)",
                    crate::readable::number(t)
                ),
                "give e.g. `timeout` = 10",
            )),
        }
    }

    /// The time limit from the start (`None`: none, or an instant given
    /// with [`RunOptions::with_deadline`]).
    pub fn timeout(&self) -> Option<Duration> {
        match self.deadline {
            Deadline::After(t) => Some(t),
            _ => None,
        }
    }

    /// The solvers' view: the deadline from now, the flag and the callback.
    pub(crate) fn control(&self) -> Control<'_> {
        Control {
            deadline: match self.deadline {
                Deadline::Never => None,
                Deadline::After(t) => Some(Instant::now() + t),
                Deadline::At(at) => Some(at),
            },
            cancel: self.cancel.as_ref(),
            progress: self.progress.as_deref(),
        }
    }
}

/// The deadline, cancel flag and progress callback of one computation as
/// its solvers see them ([`RunOptions::control`]), checked between steps.
/// `Control::default()` has none of them.
#[derive(Clone, Copy, Default)]
pub(crate) struct Control<'a> {
    /// Give up at this instant.
    pub(crate) deadline: Option<Instant>,
    /// Give up once this is set.
    pub(crate) cancel: Option<&'a Arc<AtomicBool>>,
    /// Told about every seed and grid size.
    pub(crate) progress: Option<&'a (dyn Fn(&Progress) + Send + Sync + 'a)>,
}

impl<'a> Control<'a> {
    /// No deadline, no cancellation, no progress.
    pub(crate) fn unlimited() -> Self {
        Self::default()
    }

    /// Whether the caller cancelled.
    pub(crate) fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }

    /// Whether the solve must stop (cancelled or past the deadline).
    pub(crate) fn expired(&self) -> bool {
        self.cancelled() || self.deadline.is_some_and(|d| Instant::now() > d)
    }

    /// The error of a stopped solve.
    pub(crate) fn stopped(&self, seeds_tried: usize) -> SolveError {
        if self.cancelled() {
            SolveError::Cancelled { seeds_tried }
        } else {
            SolveError::TimedOut { seeds_tried }
        }
    }

    /// Runs `work` over `jobs` on rayon's pool (results in the order of
    /// `jobs`); `None` once the computation must stop (checked before each
    /// job).
    pub(crate) fn parallel<J: Sync, T: Send>(
        &self,
        jobs: &[J],
        work: impl Fn(&J) -> T + Sync,
    ) -> Option<Vec<T>> {
        use rayon::prelude::*;
        jobs.par_iter()
            .map(|x| (!self.expired()).then(|| work(x)))
            .collect()
    }

    /// Reports progress, if anyone listens.
    pub(crate) fn report(&self, progress: Progress) {
        if let Some(f) = self.progress {
            f(&progress);
        }
    }
}
