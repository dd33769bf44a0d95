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
mod error;
mod layout;
mod requirements;
mod seeds;

pub use bands::compile_bands;
pub use curve::compile_curve;
pub use error::CompileError;
pub(crate) use requirements::requirements;

use crate::model::{ModeProblem, Model};
use crate::spec::{Method, Multimode, Spec};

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
