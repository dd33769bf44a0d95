//! # inshape
//!
//! Input shapers from declarative sensitivity-curve specifications.
//!
//! An input shaper is a short sequence of impulses; convolved with a motion
//! command it cancels the residual vibration of a flexible machine. `inshape`
//! turns a spec (modes, the shape of the sensitivity curve, constraints) into
//! a shaper, solving exact curve features with Newton's method and checking
//! every result against its spec ([`certify`]).
//!
//! ```
//! use inshape::spec::{CurveSpec, Mode, Spec};
//!
//! // Two-hump EI, V = 5 %, for a 50 Hz mode with 10 % damping.
//! let spec = Spec::new(Mode::new(50.0, 0.1)).with_curve(CurveSpec::humps(2, 0.05));
//! let design = inshape::design(&spec).unwrap();
//! assert!(design.certificate.passed);
//! assert_eq!(design.shaper.len(), 4);
//! let sum: f64 = design.shaper.amplitudes().iter().sum();
//! assert!((sum - 1.0).abs() < 1e-12);
//! // Every designed hump reaches exactly V.
//! for hump in &design.certificate.humps {
//!     assert!((hump.value - 0.05).abs() < 1e-9);
//! }
//! ```
//!
//! The stages, each its own module: [`spec`] (parse and validate), [`compile`]
//! (spec to [`model`]), [`solve`], [`certify`], with [`design()`] wiring them
//! together and [`builtin`] giving the named families. The mathematics lives in
//! [`sensitivity`] (eq. 1 and its derivatives) and [`families`] (closed forms).
//! [`sim`] simulates plants (sums of damped modes) driven by shaped commands.

pub mod builtin;
pub mod certify;
mod compile;
pub mod error;
pub mod export;
pub mod families;
mod hybrid;
pub mod kernel;
mod model;
mod options;
mod outcome;
mod pipeline;
#[cfg(feature = "plot")]
pub mod plot;
pub mod sensitivity;
pub mod shaper;
pub mod sim;
pub mod solve;
pub mod spec;
pub mod sweep;
pub mod tune;

pub use certify::Certificate;
pub use error::Error;
pub use options::{DesignOptions, DEFAULT_TIMEOUT};
pub use outcome::Design;
pub use pipeline::{certify_shaper, certify_shapers, design, design_with};
pub use shaper::{Impulse, Shaper};
pub use solve::Progress;
pub use spec::Spec;

/// Internals for the crate's own tests and benchmarks: not part of the API,
/// may change at any time.
#[doc(hidden)]
pub mod __bench {
    use std::time::Instant;

    pub use crate::compile::{compile, compile_bands, compile_curve};
    pub use crate::model::{
        AmplitudeRule, At, Condition, ExactModel, ExactProblem, ModeProblem, Model, Seed,
        SquareSystem, Unpacked,
    };
    pub use crate::solve::band::BandSolution;
    pub use crate::solve::exact::ExactSolution;

    /// The band model.
    pub mod band {
        pub use crate::model::band::*;
    }

    /// The conic back end.
    pub mod conic {
        pub use crate::solve::conic::{ConicOutcome, ConicSettings, ConicStatus, LdlBackend};

        /// Solves a conic program without time limit.
        pub fn solve(
            program: &crate::model::band::ConicProgram,
            settings: ConicSettings,
        ) -> ConicOutcome {
            crate::solve::conic::solve(program, settings, crate::solve::Control::unlimited())
        }
    }

    fn control(deadline: Option<Instant>) -> crate::solve::Control<'static> {
        crate::solve::Control {
            deadline,
            ..crate::solve::Control::unlimited()
        }
    }

    /// The exact solver (band seeds as the fallback), as the pipeline runs it.
    pub fn solve_exact(
        problem: &ExactProblem,
        deadline: Option<Instant>,
    ) -> Result<ExactSolution, crate::solve::SolveError> {
        crate::hybrid::solve_exact(problem, control(deadline))
    }

    /// The band solver.
    pub fn solve_band(
        problem: &crate::model::band::BandProblem,
        deadline: Option<Instant>,
    ) -> Result<BandSolution, crate::solve::SolveError> {
        crate::solve::solve_band(problem, control(deadline))
    }
}
