//! The crate's error type: one variant per pipeline stage, each with a stable
//! code, rendered by miette at the edge.

use std::fmt;

use miette::{Diagnostic, LabeledSpan, SourceCode};
use thiserror::Error;

use crate::compile::CompileError;
use crate::export::ExportError;
use crate::families::FamilyError;
use crate::outcome::Design;
#[cfg(feature = "plot")]
use crate::plot::PlotError;
use crate::shaper::ImportError;
use crate::shaper::ShaperError;
use crate::sim::SimError;
use crate::solve::SolveError;
use crate::spec::SpecError;
use crate::tune::input::TuneInputError;
use crate::tune::measures::MeasureError;
use crate::tune::TuneError;
use crate::usage::UsageError;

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
    Family(FamilyError),
    /// A shaper that fails its certificate, made an error by [`Design::certified`] for callers that want one (the library returns the design with its failed certificate); it is carried along.
    #[error("the shaper fails its certificate (max excess {:.3e}): {}", .0.certificate.max_excess, .0.certificate.failures.join("; "))]
    NotCertified(Box<Design>),
    /// Impulses that are not a shaper (or a shaper operation out of range).
    #[error(transparent)]
    Shaper(#[from] ShaperError),
    /// A shaper file that cannot be read back.
    #[error(transparent)]
    Import(ImportError),
    /// A design that cannot be written in a format.
    #[error(transparent)]
    Export(ExportError),
    /// A plant or command that cannot be simulated.
    #[error(transparent)]
    Sim(SimError),
    /// A figure that cannot be drawn.
    #[cfg(feature = "plot")]
    #[error(transparent)]
    Plot(PlotError),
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

impl From<UsageError> for Error {
    fn from(e: UsageError) -> Self {
        Error::Usage {
            message: e.message,
            help: e.help,
        }
    }
}

// A stage's error that carries a lower stage's is that stage's error here,
// so that each failure has one variant and one code.

impl From<FamilyError> for Error {
    fn from(e: FamilyError) -> Self {
        match e {
            FamilyError::Shaper(e) => Error::Shaper(e),
            e => Error::Family(e),
        }
    }
}

impl From<ImportError> for Error {
    fn from(e: ImportError) -> Self {
        match e {
            ImportError::Shaper(e) => Error::Shaper(e),
            e => Error::Import(e),
        }
    }
}

impl From<ExportError> for Error {
    fn from(e: ExportError) -> Self {
        match e {
            ExportError::Shaper(e) => Error::Shaper(e),
            e => Error::Export(e),
        }
    }
}

#[cfg(feature = "plot")]
impl From<PlotError> for Error {
    fn from(e: PlotError) -> Self {
        match e {
            PlotError::Sim(e) => e.into(),
            e => Error::Plot(e),
        }
    }
}

impl From<SimError> for Error {
    fn from(e: SimError) -> Self {
        match e {
            SimError::Shaper(e) => Error::Shaper(e),
            e => Error::Sim(e),
        }
    }
}

impl Design {
    /// `Ok(self)` if its certificate passed, else [`Error::NotCertified`]
    /// carrying it: for a caller that treats a shaper failing its spec as a
    /// failure (the command line's exit status 1, Python's `NotCertified`).
    /// The library itself returns every design with its certificate, passed
    /// or not; none of its functions returns `NotCertified`.
    pub fn certified(self) -> Result<Design, Error> {
        if self.certificate.passed {
            Ok(self)
        } else {
            Err(Error::NotCertified(Box::new(self)))
        }
    }
}

impl Error {
    /// Stable error code, e.g. `inshape::spec::unknown_key`.
    pub fn code(&self) -> &'static str {
        match self {
            Error::Spec(e) => e.code.as_str(),
            Error::Compile(e) => e.code(),
            Error::Solve(e) => e.code(),
            Error::Family(e) => e.code(),
            Error::NotCertified(_) => "inshape::certify::failed",
            Error::Shaper(e) => e.code(),
            Error::Import(e) => e.code(),
            Error::Export(e) => e.code(),
            Error::Sim(e) => e.code(),
            #[cfg(feature = "plot")]
            Error::Plot(e) => e.code(),
            Error::TuneInput(e) => e.code(),
            Error::Tune(e) => e.code(),
            Error::Usage { .. } => "inshape::usage",
        }
    }

    /// How to fix it (the `help:` line of the diagnostic).
    pub fn help_text(&self) -> String {
        match self {
            Error::Spec(e) => e.help.clone(),
            Error::Compile(e) => e.help(),
            Error::Solve(e) => e.help().into(),
            Error::Family(e) => e.help().into(),
            Error::NotCertified(_) => {
                "the shaper is printed for inspection; do not use it where the spec matters".into()
            }
            Error::Shaper(e) => e.help().into(),
            Error::Import(e) => e.help().into(),
            Error::Export(e) => e.help(),
            Error::Sim(e) => e.help().into(),
            #[cfg(feature = "plot")]
            Error::Plot(e) => e.help().into(),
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
