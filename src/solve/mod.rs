//! How a shaper was found and why none was: the solvers' reports
//! ([`SolverMethod`], [`SolveReport`], [`BandReport`]), their progress events
//! ([`Progress`]) and errors ([`SolveError`]). The solvers themselves (Newton
//! and Levenberg-Marquardt for exact systems, clarabel on a timing grid for
//! bands) are internal.

pub(crate) mod band;
pub(crate) mod branches;
pub(crate) mod conic;
mod control;
pub(crate) mod exact;
pub(crate) mod lm;
pub(crate) mod newton;

pub(crate) use band::solve_band;
pub use band::BandReport;
pub use control::{Control, Progress, ProgressFn};
pub(crate) use exact::ExactSolution;

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Which solver produced a shaper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum SolverMethod {
    /// A closed-form family member.
    #[serde(rename = "closed-form")]
    ClosedForm,
    /// Newton's method (possibly with continuation).
    #[serde(rename = "newton")]
    Newton,
    /// Levenberg-Marquardt, polished by Newton.
    #[serde(rename = "lm")]
    Lm,
    /// The conic band solver.
    #[serde(rename = "conic")]
    Conic,
    /// A band solution polished by Newton on the exact system.
    #[serde(rename = "conic+newton")]
    ConicNewton,
    /// Not solved: impulses given by the caller, certified against a spec.
    #[serde(rename = "given")]
    Given,
}

impl SolverMethod {
    /// The name used in JSON and tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::ClosedForm => "closed-form",
            Self::Newton => "newton",
            Self::Lm => "lm",
            Self::Conic => "conic",
            Self::ConicNewton => "conic+newton",
            Self::Given => "given",
        }
    }
}

/// How a solution was found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    /// The solver that produced the result.
    pub method: SolverMethod,
    /// Newton iterations (plus Levenberg-Marquardt evaluations) of the chosen solution.
    pub iterations: usize,
    /// Final residual, infinity norm.
    pub residual: f64,
    /// Accepted continuation steps.
    pub continuation_steps: usize,
    /// Seeds tried.
    pub seeds_tried: usize,
    /// Converged solutions among them (acceptable or not).
    pub solutions_found: usize,
    /// The band solver's own counters (band and hybrid designs only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub band: Option<BandReport>,
}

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
        crate::readable::number(*.max_duration)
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
}
