//! What a sweep is asked for and what it gives back: the request, its rows
//! and the sweep of one limit.

use crate::builtin::{BuiltinRequest, Family};
use crate::certify::Certificate;
use crate::error::Error;
use crate::shaper::Shaper;
use crate::solve::SolveReport;

/// What to sweep.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct SweepRequest {
    /// The family (`Family::Ei(n)` for n humps).
    pub family: Family,
    /// Damping ratios, in the order they are solved (ascending is best).
    pub dampings: Vec<f64>,
    /// Vibration limits of the EI family (empty: its default 0.05; must be
    /// empty for other families).
    pub limits: Vec<f64>,
    /// Also solve the midpoint between consecutive dampings (what [`Sweep::fit`](super::Sweep::fit)
    /// checks a fit at, besides the rows).
    pub midpoints: bool,
}

impl SweepRequest {
    /// `family` over `dampings` at the default limit, with midpoints.
    pub fn new(family: Family, dampings: Vec<f64>) -> Self {
        Self {
            family,
            dampings,
            limits: Vec::new(),
            midpoints: true,
        }
    }
}

/// One solved member.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRow {
    /// Damping ratio.
    pub damping: f64,
    /// The shaper, times in periods.
    pub shaper: Shaper,
    /// Its certificate against the family's spec at this damping.
    pub certificate: Certificate,
    /// The solver's report (`None` for closed forms).
    pub report: Option<SolveReport>,
}

/// A family at one limit over the damping range.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// Family name.
    pub family: String,
    /// The limit V (`None` for families without one).
    pub limit: Option<f64>,
    /// One row per requested damping, in request order.
    pub rows: Vec<SweepRow>,
    /// Midpoint members (between consecutive rows), solved for fit checks.
    pub(super) midpoints: Vec<SweepRow>,
    /// Why the sweep stopped before its last damping (the first member that
    /// could not be solved, e.g. where the family ends); the rows before it
    /// are kept.
    pub stopped: Option<String>,
    /// When the sweep stopped at the end of its path and another branch of
    /// the family is certified at that damping: the request that designs it
    /// (at 1 Hz; times scale with the period). A front end shows it in its
    /// own terms after [`Self::stopped`] (the command line as a `design`
    /// command).
    pub other_branch: Option<BuiltinRequest>,
    /// Whether it stopped because the time limit passed or the caller
    /// cancelled (then no later limit was swept either).
    pub timed_out: bool,
}

pub(super) fn usage(message: String, help: &str) -> Error {
    Error::Usage {
        message,
        help: help.into(),
    }
}
