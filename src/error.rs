//! The crate's error type: one variant per pipeline stage, each with a stable
//! code, rendered by miette at the edge.

use std::fmt;

use miette::{Diagnostic, LabeledSpan, SourceCode};
use thiserror::Error;

pub use crate::compile::CompileError;
pub use crate::export::ExportError;
pub use crate::families::FamilyError;
use crate::outcome::Design;
#[cfg(feature = "plot")]
pub use crate::plot::PlotError;
pub use crate::shaper::ImportError;
pub use crate::shaper::ShaperError;
pub use crate::sim::SimError;
pub use crate::solve::SolveError;
pub use crate::spec::SpecError;
pub use crate::tune::input::TuneInputError;
pub use crate::tune::measures::MeasureError;
pub use crate::tune::TuneError;

/// Everything that can go wrong in the library: one variant per stage, each
/// with a stable [`code`](Error::code) (`docs/errors.md` lists them).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum Error {
    /// The spec is invalid.
    #[error(transparent)]
    Spec(Box<SpecError>),
    /// The spec cannot be compiled (e.g. a non-square system).
    #[error(transparent)]
    Compile(#[from] CompileError),
    /// The solver found no acceptable shaper.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// A closed form could not be built.
    #[error(transparent)]
    Family(#[from] FamilyError),
    /// A shaper was produced but fails its certificate; it is carried along.
    #[error("the shaper fails its certificate (max excess {:.3e}): {}", .0.certificate.max_excess, .0.certificate.failures.join("; "))]
    NotCertified(Box<Design>),
    /// Impulses that are not a shaper (or a shaper operation out of range).
    #[error(transparent)]
    Shaper(#[from] ShaperError),
    /// A shaper file that cannot be read back.
    #[error(transparent)]
    Import(#[from] ImportError),
    /// A design that cannot be written in a format.
    #[error(transparent)]
    Export(#[from] ExportError),
    /// A plant or command that cannot be simulated.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A figure that cannot be drawn.
    #[cfg(feature = "plot")]
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// A measurement file (or set of files) that cannot be used for tuning;
    /// located at the file, line and column where there is one.
    #[error(transparent)]
    TuneInput(Box<TuneInputError>),
    /// A tune, or one of its stages, that failed (options out of range,
    /// deadline, a spectrum that cannot be scored, no custom design).
    #[error(transparent)]
    Tune(#[from] TuneError),
    /// A request that does not make sense (e.g. a `limit` for ZVD). Parameter
    /// names appear in backticks (`` `limit` ``, `` `limit` = 2 ``), so that a
    /// front end can show its own spelling of them (a command-line flag).
    #[error("{message}")]
    Usage {
        /// What is wrong.
        message: String,
        /// How to fix it.
        help: String,
    },
}

impl From<SpecError> for Error {
    fn from(e: SpecError) -> Self {
        Error::Spec(Box::new(e))
    }
}

impl From<MeasureError> for Error {
    fn from(e: MeasureError) -> Self {
        Error::Tune(e.into())
    }
}

impl From<TuneInputError> for Error {
    fn from(e: TuneInputError) -> Self {
        Error::TuneInput(Box::new(e))
    }
}

impl Error {
    /// `Ok(design)` if its certificate passed, [`Error::NotCertified`] (carrying
    /// the design) otherwise.
    pub(crate) fn unless_uncertified(design: Design) -> Result<Design, Error> {
        if design.certificate.passed {
            Ok(design)
        } else {
            Err(Error::NotCertified(Box::new(design)))
        }
    }

    /// Stable error code, e.g. `inshape::spec::unknown_key`.
    pub fn code(&self) -> &'static str {
        match self {
            Error::Spec(e) => e.code.as_str(),
            Error::Compile(e) => e.code(),
            Error::Solve(e) => e.code(),
            Error::Family(_) => "inshape::family::invalid",
            Error::NotCertified(_) => "inshape::certify::failed",
            Error::Shaper(_) => "inshape::shaper::invalid",
            Error::Import(e) => e.code(),
            Error::Export(e) => e.code(),
            Error::Sim(_) => "inshape::sim::invalid",
            #[cfg(feature = "plot")]
            Error::Plot(_) => "inshape::plot::render",
            Error::TuneInput(e) => e.code(),
            Error::Tune(e) => e.code(),
            Error::Usage { .. } => "inshape::usage",
        }
    }

    /// How to fix it (the `help:` line of the diagnostic).
    pub fn help_text(&self) -> String {
        match self {
            Error::Spec(e) => e.help.clone(),
            Error::Compile(CompileError::NotSquare { hint, .. }) => hint.clone(),
            Error::Compile(CompileError::Unsupported(_)) => {
                "see docs/spec.md for the combinations this version supports".into()
            }
            Error::Solve(SolveError::EndOfFamily { .. }) => "use fewer humps or a larger limit at this damping, or describe the tolerance with a [[band]] instead".into(),
            Error::Solve(SolveError::NotConverged { .. }) => {
                "try method = \"lm\", a larger limit, or fewer extra zeros; report the spec if it should be solvable".into()
            }
            Error::Solve(SolveError::NoAcceptableSolution { .. }) => {
                "relax the amplitude bounds (amplitudes = \"free\"), or move the extra zeros".into()
            }
            Error::Solve(SolveError::TimedOut { .. }) => "raise `timeout`, or simplify the spec".into(),
            Error::Solve(SolveError::Cancelled { .. }) => "the caller cancelled the design; run it again to finish it".into(),
            Error::Solve(SolveError::Infeasible { .. }) => {
                "raise [grid] max_duration, narrow the bands, raise their limits, or allow other amplitudes ([shaper] amplitudes = \"free\")".into()
            }
            Error::Solve(SolveError::LimitTooSmall { .. }) => {
                "raise the band's limit to 1e-6 or more, or ask for exact zeros with a [curve] (`derivatives = K` or [[curve.zero]])".into()
            }
            Error::Solve(SolveError::ConicFailed { .. }) => {
                "try a coarser [grid] step or fewer bands, or bound free amplitudes (amplitudes = { min = -1.0, max = 2.0 }); report the spec if it should be solvable".into()
            }
            Error::Family(FamilyError::LimitTooSmall(_)) => {
                "give `limit` = 1e-6 or more; for exact zeros use a ZV-family built-in (zvd, zvdd)".into()
            }
            Error::Family(_) => "check the parameters against `inshape list`".into(),
            Error::NotCertified(_) => {
                "the shaper is printed for inspection; do not use it where the spec matters".into()
            }
            Error::Shaper(ShaperError::ZeroSum { .. }) => {
                "the amplitudes must sum to a finite, nonzero number (a shaper keeps the command's end point)".into()
            }
            Error::Shaper(ShaperError::TooManyImpulses { .. }) => {
                "a firmware shaper has a handful of impulses; check that the file holds one shaper, not a sampled signal".into()
            }
            Error::Shaper(_) => "times are seconds from the first impulse (which is at 0) and must strictly increase".into(),
            Error::Import(e) => e.help().into(),
            Error::Export(e) => e.help(),
            Error::Sim(_) => "masses, stiffnesses and frequencies are positive, damping ratios in [0, 1), sample steps positive".into(),
            #[cfg(feature = "plot")]
            Error::Plot(_) => {
                "the figure has nothing finite to draw; check the ranges and the shaper".into()
            }
            Error::TuneInput(e) => e.help().into(),
            Error::Tune(e) => e.help().into(),
            Error::Usage { help, .. } => help.clone(),
        }
    }
}

impl Diagnostic for Error {
    fn code<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        Some(Box::new(self.code()))
    }

    fn help<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        Some(Box::new(self.help_text()))
    }

    fn source_code(&self) -> Option<&dyn SourceCode> {
        match self {
            Error::Spec(e) => e.source_code(),
            _ => None,
        }
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        match self {
            Error::Spec(e) => e.labels(),
            _ => None,
        }
    }
}
