//! From a measured machine to a shaper: read accelerometer recordings or
//! spectra, estimate the power spectrum, identify the modes, score shapers
//! with the 3D-printer field's reference measures, tune mainline Klipper's
//! own families, design custom shapers within what the firmware runs, and
//! recommend to each firmware the best shaper it can run.
//!
//! Data flows one way: [`input`] (files) -> the spectrum (Welch PSD, the
//! resonance test's normalisation; [`Measured`]) -> the modes with their
//! damping ([`Peak`]) -> the reference measures (remaining vibrations;
//! smoothing and max_accel, [`KlipperMeasures`]) -> the fixed families' scan (the reference
//! selection rule) -> mainline Klipper's families with frequency, damping
//! ratio and arguments tuned against the fixed pick, and the custom conic
//! designs (Pareto front) refined to custom shapers within each firmware's
//! impulse limit by sequential convex programming -> one recommendation per
//! [`Firmware`] ([`tune()`], [`TuneResult`]).
//!
//! Only what a caller needs is public here; the stages' own modules are
//! crate-private.
//!
//! Every fallible function returns [`crate::Error`]: a file or array that
//! cannot be used is [`Error::TuneInput`](crate::Error::TuneInput) (its
//! [`input::TuneInputError`] names the file, line and column), everything
//! else of the tune's is [`Error::Tune`](crate::Error::Tune) ([`TuneError`]).

/// One power spectral density on a frequency grid, the quantity every
/// scoring measure reads.
///
/// `psd` is the spectrum that is scored: for a recording that is the Welch
/// estimate after the resonance test's frequency normalisation; for a
/// spectrum CSV it is the column as written.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Spectrum {
    /// Bin frequencies, Hz, strictly increasing, all >= 0.
    pub frequency_hz: Vec<f64>,
    /// Power spectral density at each bin, >= 0, same length.
    pub psd: Vec<f64>,
}

pub(crate) mod config;
pub(crate) mod custom;
mod error;
pub(crate) mod firmware;
pub mod input;
mod mainline;
pub(crate) mod measured;
pub(crate) mod measures;
pub(crate) mod peaks;
mod refine;
pub(crate) mod report;
pub(crate) mod result;
pub(crate) mod run;
pub(crate) mod scan;
pub(crate) mod spectrum;
#[cfg(feature = "synth")]
pub(crate) mod synth;
pub(crate) mod table;
pub(crate) mod warning;

pub use crate::solve::control::TuneStage;
pub use error::TuneError;
pub use firmware::Firmware;
pub use measured::Measured;
pub use measures::{KlipperMeasures, MeasureError};
pub use peaks::Peak;
pub use report::{
    run as run_files, AxisMeasures, AxisTune, OptionsEcho, SharedTune, TuneReport, TuneRequest,
};
pub use result::{Candidate, CandidateKind, Comparison, Recommendation, TuneResult};
pub use run::{tune, TuneOptions};
pub use spectrum::PsdChoice;
pub use table::render as render_table;
pub use warning::Warning;
