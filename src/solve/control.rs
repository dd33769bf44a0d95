//! Run control shared by every solver: the deadline, the caller's cancel
//! flag and the progress callback, checked at the same points (before every
//! seed, continuation step and Levenberg-Marquardt evaluation, before every
//! conic solve and inside clarabel's iterations).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use super::SolveError;

/// What a long solve reports while it runs (see [`crate::DesignOptions::on_progress`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Progress {
    /// The exact solver starts seed `tried` (1-based) of `total`.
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
    /// The band solver probed a grid of `points` columns.
    GridSize {
        /// Grid columns of the program.
        points: usize,
        /// Its sampled optimum of max V / limit (feasible when at most 1).
        peak: f64,
    },
    /// A computation whose work is known in advance (the measured-spectrum
    /// design of [`crate::tune`]) has done this much of it.
    Fraction {
        /// Share of the work done, in [0, 1].
        done: f64,
    },
}

/// A progress callback.
pub type ProgressFn = dyn Fn(&Progress) + Send + Sync;

/// The deadline, cancel flag and progress callback of one computation,
/// checked by every solver (and the measured-spectrum design) between steps.
/// `Control::default()` has none of them.
#[derive(Clone, Copy, Default)]
pub struct Control<'a> {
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

    /// Stops the computation at `deadline`.
    pub fn with_deadline(mut self, deadline: Instant) -> Self {
        self.deadline = Some(deadline);
        self
    }

    /// Stops the computation once `cancel` is set.
    pub fn with_cancel(mut self, cancel: &'a Arc<AtomicBool>) -> Self {
        self.cancel = Some(cancel);
        self
    }

    /// Tells `progress` how the computation goes.
    pub fn with_progress(mut self, progress: &'a (dyn Fn(&Progress) + Send + Sync + 'a)) -> Self {
        self.progress = Some(progress);
        self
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

    /// Reports progress, if anyone listens.
    pub(crate) fn report(&self, progress: Progress) {
        if let Some(f) = self.progress {
            f(&progress);
        }
    }
}
