//! From a measured machine to a shaper: read accelerometer recordings or
//! spectra, estimate the power spectrum, identify the modes, score shapers
//! with the 3D-printer field's reference measures and design a custom shaper
//! for the measured spectrum.
//!
//! Data flows one way: [`input`] (files) -> [`spectrum`] (Welch PSD, the
//! resonance test's normalisation) -> [`peaks`] (modes with damping) ->
//! [`measures`] (remaining vibrations, smoothing, max_accel) -> [`scan`]
//! (fixed families, the reference selection rule) and [`custom`] (conic
//! designs, Pareto front) -> the recommendation.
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

pub mod custom;
mod error;
pub mod firmware;
pub mod input;
pub mod measured;
pub mod measures;
pub mod peaks;
pub mod result;
pub mod run;
pub mod scan;
pub mod spectrum;
pub mod synth;
pub mod table;
pub mod warning;

pub use crate::solve::control::TuneStage;
pub use error::TuneError;
pub use measured::{load, Measured};
pub use run::{tune, TuneOptions};
