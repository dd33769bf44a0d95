//! The compiler's output: what the solvers consume. Exact equation systems for
//! `[curve]` specs ([`exact`]), second-order cone programs on a timing grid for
//! `[[band]]` specs ([`band`]); nothing here knows about spec files or solver
//! crates.

pub(crate) mod band;

use band::BandProblem;
pub(crate) mod exact;

pub use exact::{At, Condition, ExactAmplitudes, ExactModel, Unpacked};

/// Bounds every impulse amplitude must satisfy (checked on exact solutions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AmplitudeBounds {
    /// Smallest allowed amplitude.
    pub min: f64,
    /// Largest allowed amplitude.
    pub max: f64,
}

impl AmplitudeBounds {
    /// No bounds.
    pub const FREE: Self = Self {
        min: f64::NEG_INFINITY,
        max: f64::INFINITY,
    };

    /// Whether `a` lies within the bounds (with a 1e-12 slack).
    pub fn contains(&self, a: f64) -> bool {
        a >= self.min - 1e-12 && a <= self.max + 1e-12
    }
}

/// A starting point for the exact solver.
#[derive(Debug, Clone, PartialEq)]
pub struct Seed {
    /// A model of the same structure that `x` solves exactly; the solver
    /// continues from it to the target. `None`: `x` is a guess for the target.
    pub start: Option<ExactModel>,
    /// The unknown vector.
    pub x: Vec<f64>,
}

/// An exact design problem: the target system, how to start, what to accept.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactProblem {
    /// The square system to solve.
    pub model: ExactModel,
    /// Starting points, tried in order.
    pub seeds: Vec<Seed>,
    /// Amplitude bounds the solution must meet.
    pub bounds: AmplitudeBounds,
    /// Residual tolerance (infinity norm).
    pub tolerance: f64,
    /// Whether to go straight to Levenberg-Marquardt (`method = "lm"`).
    pub levenberg_marquardt_first: bool,
    /// Stop at the first acceptable solution (seeds from an exact closed form)
    /// instead of comparing every seed's solution for the shortest.
    pub first_acceptable: bool,
    /// A simpler problem with the same unknown frequencies (the curve without
    /// its extra zeros): its solution, resampled to this problem's impulse
    /// count and stretched in time, gives further seeds.
    pub base: Option<Box<ExactProblem>>,
    /// Band problems tried in order when no seed gives an acceptable
    /// solution: each band shaper, clustered, seeds the exact system (the
    /// band path's structure where the exact path has no good guess).
    pub band_seeds: Vec<band::BandProblem>,
}

/// A square nonlinear system `F(x) = 0` with an analytic Jacobian: what the
/// Newton and Levenberg-Marquardt back ends consume.
pub trait SquareSystem {
    /// Number of unknowns (= number of equations).
    fn dimension(&self) -> usize;
    /// `F(x)`.
    fn residual(&self, x: &[f64]) -> Vec<f64>;
    /// `dF/dx`, row-major.
    fn jacobian(&self, x: &[f64]) -> Vec<Vec<f64>>;
}

impl SquareSystem for ExactModel {
    fn dimension(&self) -> usize {
        self.unknowns()
    }
    fn residual(&self, x: &[f64]) -> Vec<f64> {
        ExactModel::residual(self, x)
    }
    fn jacobian(&self, x: &[f64]) -> Vec<Vec<f64>> {
        ExactModel::jacobian(self, x)
    }
}

/// The compiled form of a spec.
#[derive(Debug, Clone, PartialEq)]
pub enum Model {
    /// One exact system (the curve shapes the reference mode).
    Exact(ExactProblem),
    /// One exact system per mode, designed in that mode's periods; the
    /// shapers are rescaled to reference periods and convolved.
    Convolve(Vec<ModeProblem>),
    /// Tolerance bands on a timing grid (`[[band]]` without `[curve]`, or
    /// with `method = "conic"`).
    Band(BandProblem),
    /// `[curve]` and `[[band]]`: the band solution seeds the exact system,
    /// whose shaper is returned if it meets the curve and every band.
    Hybrid {
        /// The band problem.
        band: BandProblem,
        /// The curve's exact problem.
        exact: ExactProblem,
    },
}

/// One mode's exact problem in a convolved design.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeProblem {
    /// Index into the spec's modes.
    pub mode: usize,
    /// The mode's frequency divided by the reference frequency.
    pub ratio: f64,
    /// The problem, in periods of this mode.
    pub problem: ExactProblem,
}
