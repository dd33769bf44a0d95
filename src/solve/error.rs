//! Why a solve produced no shaper, with each reason's stable code and fix.

use thiserror::Error;

/// Why a solve produced no shaper.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SolveError {
    /// No branch of the system was found: no seed converged to an
    /// acceptable solution.
    #[error("{}", not_converged(*.best_residual, *.seeds_tried))]
    NotConverged {
        /// Smallest residual (infinity norm) reached.
        best_residual: f64,
        /// Seeds tried.
        seeds_tried: usize,
    },
    /// The end of the family: continued in damping from its closed form,
    /// the solution path folds before the target damping, and no other
    /// branch was found there either.
    #[error("{}", end_of_family(*.ends_at, *.target_damping, *.seeds_tried, *.best_residual))]
    EndOfFamily {
        /// Damping where the continued solution path folds.
        ends_at: f64,
        /// The damping asked for.
        target_damping: f64,
        /// Seeds tried past the fold (the structured ones included).
        seeds_tried: usize,
        /// Smallest residual (infinity norm) reached by those seeds.
        best_residual: f64,
    },
    /// Solutions exist but none meets the bounds or the feature order.
    #[error(
        "{solutions_found} solution(s) found from {seeds_tried} seed(s), none acceptable: {reason}"
    )]
    NoAcceptableSolution {
        /// Seeds tried.
        seeds_tried: usize,
        /// Converged solutions.
        solutions_found: usize,
        /// Why the first was rejected.
        reason: String,
    },
    /// The deadline passed.
    #[error("the design did not finish within the time limit{}", if *.seeds_tried > 0 { format!(" ({} solve(s) tried)", .seeds_tried) } else { String::new() })]
    TimedOut {
        /// Seeds tried before the deadline.
        seeds_tried: usize,
    },
    /// The caller's cancel flag was set.
    #[error("the design was cancelled{}", if *.seeds_tried > 0 { format!(" ({} solve(s) tried)", .seeds_tried) } else { String::new() })]
    Cancelled {
        /// Seeds tried before the cancellation.
        seeds_tried: usize,
    },
    /// No shaper up to the longest allowed duration meets every band.
    #[error(
        "no shaper of at most {} reference periods meets every band: the lowest peak reached is {best_peak:.4} times the limit (V = {best_value:.6})",
        crate::readable::rounded(*.max_duration, 6)
    )]
    Infeasible {
        /// The longest duration tried (reference periods).
        max_duration: f64,
        /// The lowest worst V / limit over the bands reached at that duration.
        best_peak: f64,
        /// `best_peak` times the smallest band limit.
        best_value: f64,
    },
    /// A band limit below what the conic solver resolves.
    #[error("a band limit of {} is below {smallest:e}, finer than the conic solver resolves (its tolerances are 1e-8)", crate::readable::number(*.limit))]
    LimitTooSmall {
        /// The band's limit.
        limit: f64,
        /// The smallest accepted limit.
        smallest: f64,
    },
    /// The conic solver stopped without a solution.
    #[error("the conic solver stopped with status {status} on {points} grid points")]
    ConicFailed {
        /// clarabel's status.
        status: String,
        /// Grid points (columns) of the program.
        points: usize,
    },
}

/// A damping for messages: six decimals at most, trailing zeros dropped.
fn short(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() || s == "-" {
        "0".into()
    } else {
        s.into()
    }
}

/// ", best residual R" when one was reached.
fn best(residual: f64) -> String {
    if residual.is_finite() {
        format!(", best residual {residual:.3e}")
    } else {
        String::new()
    }
}

fn not_converged(residual: f64, seeds: usize) -> String {
    format!(
        "no branch of the exact system found from {seeds} seed(s){}",
        best(residual)
    )
}

fn end_of_family(ends_at: f64, target: f64, seeds: usize, residual: f64) -> String {
    format!(
        "no solution at damping {}: end of the family, continued in damping from its closed form it ends near damping {ends_at:.4}, where its solution path folds (a zero or hump runs away and the system turns singular); no other branch found past the fold from {seeds} seed(s){}",
        short(target),
        best(residual)
    )
}

impl SolveError {
    /// Stable error code.
    pub fn code(&self) -> &'static str {
        match self {
            Self::NotConverged { .. } => "inshape::solve::not_converged",
            Self::EndOfFamily { .. } => "inshape::solve::end_of_family",
            Self::NoAcceptableSolution { .. } => "inshape::solve::no_acceptable_solution",
            Self::TimedOut { .. } => "inshape::solve::timed_out",
            Self::Cancelled { .. } => "inshape::solve::cancelled",
            Self::Infeasible { .. } => "inshape::solve::infeasible",
            Self::ConicFailed { .. } => "inshape::solve::conic_failed",
            Self::LimitTooSmall { .. } => "inshape::solve::limit_too_small",
        }
    }

    /// How to fix it.
    pub fn help(&self) -> &'static str {
        match self {
            Self::EndOfFamily { .. } => "use fewer humps or a larger limit at this damping, or describe the tolerance with a [[band]] instead",
            Self::NotConverged { .. } => {
                "try method = \"lm\", a larger limit, or fewer extra zeros; report the spec if it should be solvable"
            }
            Self::NoAcceptableSolution { .. } => {
                "relax the amplitude bounds (amplitudes = \"free\"), or move the extra zeros"
            }
            Self::TimedOut { .. } => "raise `timeout`, or simplify the spec",
            Self::Cancelled { .. } => "the caller cancelled the design; run it again to finish it",
            Self::Infeasible { .. } => {
                "raise [grid] max_duration, narrow the bands, raise their limits, or allow other amplitudes ([shaper] amplitudes = \"free\")"
            }
            Self::LimitTooSmall { .. } => {
                "raise the band's limit to 1e-6 or more, or ask for exact zeros with a [curve] (`derivatives = K` or [[curve.zero]])"
            }
            Self::ConicFailed { .. } => {
                "try a coarser [grid] step or fewer bands, or bound free amplitudes (amplitudes = { min = -1.0, max = 2.0 }); report the spec if it should be solvable"
            }
        }
    }
}
