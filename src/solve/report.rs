//! How a shaper was found: the solver, its counters and the band solver's.

use serde::{Deserialize, Serialize};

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

impl SolveReport {
    /// One line on how the solver found the shaper: Newton/LM counters for
    /// the exact path, conic counters for the band path.
    pub fn summary(&self) -> String {
        match &self.band {
            Some(b) => format!(
                "{} conic solves ({} interior-point iterations) over {} grid sizes, {} cone samples after {} rounds, {} impulse(s) merged, {} polish step(s), residual {:.2e}",
                b.solves, b.iterations, b.probes, b.samples, b.rounds, b.merged, b.polish_steps, b.residual
            ),
            None => format!(
                "{} iterations, residual {:.2e}, {} continuation steps, {} seed(s) tried",
                self.iterations, self.residual, self.continuation_steps, self.seeds_tried
            ),
        }
    }
}

/// Counters of a band solve.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BandReport {
    /// Conic programs solved.
    pub solves: usize,
    /// Interior-point iterations over all solves.
    pub iterations: usize,
    /// Grid sizes probed.
    pub probes: usize,
    /// Sample refinement rounds.
    pub rounds: usize,
    /// Cone samples at the end.
    pub samples: usize,
    /// Impulses removed by merging.
    pub merged: usize,
    /// Primal residual of the last solve.
    pub residual: f64,
    /// Linearised steps of the continuous-time polish.
    #[serde(default)]
    pub polish_steps: usize,
    /// Duration (reference periods) before the continuous-time polish, when
    /// it ran.
    #[serde(default)]
    pub grid_duration: Option<f64>,
}

impl BandReport {
    /// The pipeline's report: `iterations` are interior-point iterations and
    /// `residual` the last primal residual; there is no continuation, and
    /// `seeds_tried` / `solutions_found` count conic solves and grid sizes
    /// probed. Everything else is in `band`.
    pub fn solve_report(&self, method: SolverMethod) -> SolveReport {
        SolveReport {
            method,
            iterations: self.iterations,
            residual: self.residual,
            continuation_steps: 0,
            seeds_tried: self.solves,
            solutions_found: self.probes,
            band: Some(*self),
        }
    }
}
