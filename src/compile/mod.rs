//! Spec to model: counts unknowns and equations, places humps and zeros,
//! derives initial guesses, and says what the certificate must check.
//!
//! Counting (docs/mathematics.md): n humps and n + 1 zeros with N impulses of
//! free amplitude have `2N - 1` unknowns plus the unpinned feature frequencies
//! and `1 + 2(n + 1) + 2n` equations, so N = n + 2; every `[[curve.zero]]`
//! adds two equations and one impulse. With `amplitudes = "unity"` the
//! amplitudes are fixed and the sum holds by itself, so N = 2n + 3 (and two
//! impulses per extra zero). `derivatives = k` pins `d^j Q/dw^j = 0`, j = 0..k.

mod bands;
mod curve;
mod requirements;
mod seeds;

pub use bands::compile_bands;
pub use curve::compile_curve;
pub(crate) use requirements::requirements;

use thiserror::Error;

use crate::model::{ModeProblem, Model};
use crate::spec::{Method, Multimode, Spec};

/// Why a spec cannot be compiled.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum CompileError {
    /// Unknowns and equations differ.
    #[error(
        "the exact system is not square: {unknowns} unknowns but {equations} equations ({hint})"
    )]
    NotSquare {
        /// Unknown count.
        unknowns: usize,
        /// Equation count.
        equations: usize,
        /// What to add or remove.
        hint: String,
    },
    /// The spec combines things this version cannot compile.
    #[error("{0}")]
    Unsupported(String),
}

impl CompileError {
    /// Stable error code.
    pub fn code(&self) -> &'static str {
        match self {
            Self::NotSquare { .. } => "inshape::compile::not_square",
            Self::Unsupported(_) => "inshape::compile::unsupported",
        }
    }

    /// How to fix it.
    pub fn help(&self) -> String {
        match self {
            Self::NotSquare { hint, .. } => hint.clone(),
            Self::Unsupported(_) => {
                "see docs/spec.md for the combinations this version supports".into()
            }
        }
    }
}

/// Compiles a (validated) spec.
pub fn compile(spec: &Spec) -> Result<Model, CompileError> {
    if !spec.bands.is_empty() {
        let band = compile_bands(spec);
        return match &spec.curve {
            Some(curve) if spec.solver.method != Method::Conic => Ok(Model::Hybrid {
                band,
                exact: compile_curve(
                    spec,
                    curve,
                    spec.reference().damping,
                    &curve::curve_zeros(spec, curve),
                )?,
            }),
            _ => Ok(Model::Band(band)),
        };
    }
    let Some(curve) = &spec.curve else {
        return Err(CompileError::Unsupported(
            "the spec has neither [curve] nor [[band]]".into(),
        ));
    };
    let f0 = spec.reference().frequency;
    match spec.shaper.multimode {
        Multimode::Simultaneous => Ok(Model::Exact(compile_curve(
            spec,
            curve,
            spec.reference().damping,
            &curve::curve_zeros(spec, curve),
        )?)),
        Multimode::Convolve => spec
            .modes
            .iter()
            .enumerate()
            .map(|(mode, m)| {
                Ok(ModeProblem {
                    mode,
                    ratio: m.frequency / f0,
                    problem: compile_curve(spec, curve, m.damping, &[])?,
                })
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Model::Convolve),
    }
}
