//! How a design runs: its time limit, the caller's cancel flag and progress
//! callback.

use std::fmt;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::solve::{Control, Progress, ProgressFn};
use crate::usage::UsageError;

/// Options of [`design_with`](crate::design_with) and
/// [`certify_shaper`](crate::certify_shaper).
///
/// ```
/// use std::sync::atomic::AtomicBool;
/// use std::sync::Arc;
/// use std::time::Duration;
///
/// let cancel = Arc::new(AtomicBool::new(false));
/// let options = inshape::DesignOptions::default()
///     .with_timeout(Duration::from_secs(10))
///     .with_cancel_flag(Arc::clone(&cancel))
///     .on_progress(|p| eprintln!("{p:?}"));
/// assert_eq!(options.timeout, Some(Duration::from_secs(10)));
/// ```
#[derive(Clone)]
#[non_exhaustive]
pub struct DesignOptions {
    /// Give up after this long (default [`DEFAULT_TIMEOUT`]; `None`: never).
    pub timeout: Option<Duration>,
    /// Give up as soon as this flag is set (checked before every seed,
    /// continuation step, Levenberg-Marquardt evaluation and conic solve,
    /// and by clarabel once per iteration). Default: none.
    pub cancel: Option<Arc<AtomicBool>>,
    /// Told about every exact seed and band grid size tried. Default: none.
    pub progress: Option<Arc<ProgressFn>>,
}

/// The longest time limit [`DesignOptions::with_timeout_seconds`] accepts.
pub const MAX_TIMEOUT_SECONDS: f64 = 1e6;

/// The default solve-time cap: a spec that has not solved in two minutes is
/// reported as timed out rather than left to run.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(120);

impl Default for DesignOptions {
    fn default() -> Self {
        Self {
            timeout: Some(DEFAULT_TIMEOUT),
            cancel: None,
            progress: None,
        }
    }
}

impl fmt::Debug for DesignOptions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("DesignOptions")
            .field("timeout", &self.timeout)
            .field("cancel", &self.cancel)
            .field("progress", &self.progress.as_ref().map(|_| "callback"))
            .finish()
    }
}

impl DesignOptions {
    /// These options with a time limit.
    pub fn with_timeout(mut self, timeout: Duration) -> Self {
        self.timeout = Some(timeout);
        self
    }

    /// These options without a time limit.
    pub fn without_timeout(mut self) -> Self {
        self.timeout = None;
        self
    }

    /// These options with a cancel flag: set it (from any thread) to stop the
    /// design with [`SolveError::Cancelled`](crate::solve::SolveError::Cancelled).
    pub fn with_cancel_flag(mut self, cancel: Arc<AtomicBool>) -> Self {
        self.cancel = Some(cancel);
        self
    }

    /// These options with a progress callback.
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
                    "`timeout` = {t:e} is not a time limit: give seconds above 0 and at most {MAX_TIMEOUT_SECONDS:e} (11.6 days)"
                ),
                "give e.g. `timeout` = 10",
            )),
        }
    }

    /// The solvers' view: the deadline from now, the flag and the callback.
    pub(crate) fn control(&self) -> Control<'_> {
        Control {
            deadline: self.timeout.map(|t| Instant::now() + t),
            cancel: self.cancel.as_ref(),
            progress: self.progress.as_deref(),
        }
    }
}
