//! Why a plant, a command or a simulation request is invalid, the limits on
//! the work one simulation may do, and the checks that raise them.

use crate::readable::{number, rounded};
use crate::shaper::ShaperError;

/// Largest number of output samples one simulation may use.
pub(crate) const MAX_SAMPLES: usize = 50_000_000;
/// Largest number of samples (and so pieces, 32 bytes each) of a sampled
/// command, checked before any is allocated: 10^7 samples keep a shaped
/// command under half a gigabyte.
pub(crate) const MAX_COMMAND_SAMPLES: usize = 10_000_000;
/// Most output points of all runs of a [`StiffnessSweep::run`](super::StiffnessSweep::run) together (each
/// point keeps a time, the command and the output: 24 bytes), checked
/// before any run is simulated.
pub(crate) const MAX_SWEEP_POINTS: f64 = 1e7;

/// Why a plant, a command or a simulation request is invalid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A mode frequency that is not positive and finite.
    #[error("a mode frequency must be positive and finite, not {}", number(*.0))]
    Frequency(f64),
    /// A damping ratio outside `[0, 1)`.
    #[error("a mode damping ratio must be in [0, 1), not {}", number(*.0))]
    Damping(f64),
    /// A mode gain that is not finite.
    #[error("a mode gain must be finite, not {}", number(*.0))]
    Gain(f64),
    /// A mass or stiffness that is not positive and finite.
    #[error("mass ({}) and stiffness ({}) must be positive and finite", number(*.mass), number(*.stiffness))]
    MassSpring {
        /// The mass.
        mass: f64,
        /// The stiffness.
        stiffness: f64,
    },
    /// A plant without modes.
    #[error("a plant needs at least one mode")]
    NoModes,
    /// A command parameter out of range.
    #[error("{name} = {} is invalid: {requirement}", number(*.value))]
    Parameter {
        /// The parameter's name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// A sampled command without samples.
    #[error("a sampled command needs at least one sample")]
    NoSamples,
    /// A sample that is NaN or infinite.
    #[error("sample {index} is not finite")]
    NonFiniteSample {
        /// Position of the sample, from 0.
        index: usize,
    },
    /// A stiffness sweep whose runs together hold more than
    /// 1e7 output points.
    #[error("{runs} runs of {per_run} output points each are {:.3e} points, more than the limit of {max:.0e}", *.runs as f64 * *.per_run as f64)]
    TooMuchWork {
        /// Runs (stiffnesses).
        runs: usize,
        /// Output points of each run.
        per_run: usize,
        /// The limit on their product.
        max: f64,
    },
    /// A request for more samples than the limit (5e7).
    #[error("{count:.3e} samples requested, more than the limit of {max}")]
    TooManySamples {
        /// Samples requested.
        count: f64,
        /// The limit.
        max: usize,
    },
    /// A sample step too coarse to follow the plant or the shaper (or
    /// longer than everything that is simulated).
    #[error("{}", step_message(*dt, *span, *tenth_period, *spacing))]
    StepTooCoarse {
        /// The sample step.
        dt: f64,
        /// The simulated span: the command, the shaper and two periods of
        /// the slowest plant.
        span: f64,
        /// A tenth of the shortest damped period of the plants.
        tenth_period: f64,
        /// The smallest interval between two impulses (None for one impulse).
        spacing: Option<f64>,
    },
    /// A shaped command whose shaper or samples are invalid.
    #[error(transparent)]
    Shaper(#[from] ShaperError),
    /// A CSV command that cannot be read.
    #[error("line {line}{} of the command file: {message}", column.map_or(String::new(), |c| format!(", column {c}")))]
    Csv {
        /// 1-based line number.
        line: usize,
        /// 1-based column (in characters) of the field at fault, where one is.
        column: Option<usize>,
        /// What is wrong.
        message: String,
    },
}

/// The message of [`SimError::StepTooCoarse`]: both bounds, and the span
/// when the step exceeds even that.
fn step_message(dt: f64, span: f64, tenth_period: f64, spacing: Option<f64>) -> String {
    let what = if dt > span {
        format!(
            "the time step {} s is longer than the whole simulated span of {} s (the command, the shaper and two periods of the softest spring)",
            number(dt),
            rounded(span, 6)
        )
    } else {
        format!("the time step {} s is too coarse", number(dt))
    };
    let spacing = spacing.map_or("none: the shaper has one impulse".to_string(), |s| {
        format!("{} s", rounded(s, 6))
    });
    format!(
        "{what}: it must be at most a tenth of the shortest plant period ({} s) and at most the smallest impulse spacing ({spacing})",
        rounded(tenth_period, 6)
    )
}

/// `Ok` if `ok`, otherwise the [`SimError::Parameter`] naming `name`,
/// `value` and the `requirement` it breaks.
pub(crate) fn require(
    ok: bool,
    name: &'static str,
    value: f64,
    requirement: &'static str,
) -> Result<(), SimError> {
    if ok {
        Ok(())
    } else {
        Err(SimError::Parameter {
            name,
            value,
            requirement,
        })
    }
}

pub(super) fn positive(name: &'static str, value: f64) -> Result<(), SimError> {
    require(
        value.is_finite() && value > 0.0,
        name,
        value,
        "must be positive and finite",
    )
}

/// A sample count `span / step + 1`, checked against `max`.
pub(super) fn sample_count(span: f64, step: f64, max: usize) -> Result<usize, SimError> {
    let count = (span / step + 1e-9).floor() + 1.0;
    if count.is_nan() || count > max as f64 {
        return Err(SimError::TooManySamples { count, max });
    }
    Ok(count as usize)
}

impl SimError {
    /// Stable error code.
    pub fn code(&self) -> &'static str {
        match self {
            SimError::Shaper(e) => e.code(),
            _ => "inshape::sim::invalid",
        }
    }

    /// How to fix it.
    pub fn help(&self) -> &'static str {
        match self {
            SimError::Shaper(e) => e.help(),
            _ => "masses, stiffnesses and frequencies are positive, damping ratios in [0, 1), sample steps positive",
        }
    }
}
