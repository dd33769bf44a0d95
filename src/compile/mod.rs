//! Spec to model: counts unknowns and equations, places humps and zeros,
//! derives initial guesses, and hands on what the certificate must check
//! (certify's requirements of the spec, from which the band models are
//! built).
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
mod seeds;

pub(crate) use bands::compile_bands;
pub use curve::compile_curve;
pub use error::CompileError;

use crate::certify::{requirements, Requirements};
use crate::model::{ModeProblem, Model};
use crate::spec::{Method, Multimode, ValidSpec};

/// A compiled spec: the model the solvers consume and the requirements its
/// shapers are certified against (both from the spec alone).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Compiled {
    /// What the solvers consume.
    pub model: Model,
    /// What every shaper of this spec is held to.
    pub requirements: Requirements,
}

/// Compiles a validated spec: its requirements first, then the model
/// (band problems are built from the requirements' bands).
pub(crate) fn compile(spec: &ValidSpec) -> Result<Compiled, CompileError> {
    crate::audit::compiled();
    let requirements = requirements(spec);
    let model = model(spec, &requirements)?;
    Ok(Compiled {
        model,
        requirements,
    })
}

fn model(spec: &ValidSpec, req: &Requirements) -> Result<Model, CompileError> {
    if !spec.bands.is_empty() {
        let band = bands::band_problem(spec, req);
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
