//! How a shaper was found and why none was: the solvers' reports
//! ([`SolverMethod`], [`SolveReport`], [`BandReport`]), their progress events
//! ([`Progress`]) and errors ([`SolveError`]). The solvers themselves (Newton
//! and Levenberg-Marquardt for exact systems, clarabel on a timing grid for
//! bands) are internal.

pub(crate) mod band;
pub(crate) mod branches;
pub(crate) mod conic;
pub(crate) mod control;
mod error;
pub(crate) mod exact;
pub(crate) mod lm;
pub(crate) mod newton;
mod report;
#[cfg(test)]
mod test_systems;

pub(crate) use band::solve_band;
pub(crate) use control::{Control, Progress, RunOptions};
pub use error::SolveError;
pub(crate) use exact::ExactSolution;
pub use report::{BandReport, SolveReport, SolverMethod};
