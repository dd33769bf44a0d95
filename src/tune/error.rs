//! The tune's own failures (the input stage has its located
//! [`TuneInputError`](crate::tune::input::TuneInputError)): the payload of
//! [`Error::Tune`](crate::Error::Tune).

use thiserror::Error;

use crate::tune::measures::MeasureError;

/// Why a tune (or one of its stages: scoring, the custom design) failed.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum TuneError {
    /// A spectrum cannot be scored.
    #[error(transparent)]
    Measure(#[from] MeasureError),
    /// An option is out of range.
    #[error("{0}")]
    Option(String),
    /// The cancel flag was raised.
    #[error("the tune was cancelled")]
    Cancelled,
    /// The deadline passed.
    #[error("the tune ran past its deadline")]
    TimedOut,
    /// The custom design found no solvable conic program (the tune then
    /// recommends a fixed family and says why in a warning).
    #[error("no custom shaper could be designed: {0}")]
    NoSolution(String),
}

impl TuneError {
    /// Stable error code, `inshape::tune::<name>`.
    pub fn code(&self) -> &'static str {
        match self {
            TuneError::Measure(_) => "inshape::tune::spectrum",
            TuneError::Option(_) => "inshape::tune::option",
            TuneError::Cancelled => "inshape::tune::cancelled",
            TuneError::TimedOut => "inshape::tune::timed_out",
            TuneError::NoSolution(_) => "inshape::tune::no_solution",
        }
    }

    /// How to fix it.
    pub fn help(&self) -> &'static str {
        match self {
            TuneError::Measure(_) => "check the spectrum: finite, non-negative PSD values on strictly increasing frequencies, with some energy",
            TuneError::Option(_) => "give the option in the range the message names",
            TuneError::Cancelled => "the caller cancelled the tune; run it again to finish it",
            TuneError::TimedOut => "raise `timeout`, or give fewer or shorter recordings",
            TuneError::NoSolution(_) => "use the fixed pick, or check that the spectrum's peaks lie below 200 Hz and the reference measures are finite",
        }
    }
}
