//! `[curve]` to an exact system: the feature layout of each curve form,
//! its conditions, unknowns and amplitude rule.

use super::error::CompileError;
use super::layout::{feature_layout, Kind};
use super::seeds::{band_seeds, seeds};

use crate::model::{AmplitudeBounds, At, Condition, ExactAmplitudes, ExactModel, ExactProblem};
use crate::spec::{Amplitudes, CurveForm, CurveSpec, Frequency, Method, Spec};

/// The `[[curve.zero]]`s as (ratio to the reference, damping).
pub(super) fn curve_zeros(spec: &Spec, curve: &CurveSpec) -> Vec<(f64, f64)> {
    let f0 = spec.reference().frequency;
    curve
        .zeros
        .iter()
        .map(|z| {
            let ratio = match z.at {
                Frequency::Ratio(r) => r,
                Frequency::Hertz(f) => f / f0,
            };
            (ratio, z.damping.unwrap_or(spec.reference().damping))
        })
        .collect()
}

/// Compiles `[curve]` for a mode of damping `zeta` (model frequency = ratio 1),
/// with extra pinned zeros `(ratio, damping)`.
pub fn compile_curve(
    spec: &Spec,
    curve: &CurveSpec,
    zeta: f64,
    zeros: &[(f64, f64)],
) -> Result<ExactProblem, CompileError> {
    let unity = spec.shaper.amplitudes == Amplitudes::Unity;
    let limit = curve.limit.unwrap_or(0.05);
    let mut conditions = Vec::new();
    if !unity {
        conditions.push(Condition::Sum);
    }
    let mut ordered = Vec::new();
    let mut frequencies = 0;
    match feature_layout(curve.form) {
        Some((kinds, pinned)) => {
            for (j, kind) in kinds.iter().enumerate() {
                let at = if j == pinned {
                    At::Pinned(1.0)
                } else {
                    frequencies += 1;
                    At::Unknown(frequencies - 1)
                };
                ordered.push(conditions.len());
                conditions.push(match kind {
                    Kind::Zero => Condition::Zero {
                        at,
                        damping: zeta,
                        order: 0,
                    },
                    Kind::Hump => Condition::Hump {
                        at,
                        damping: zeta,
                        limit,
                    },
                });
            }
        }
        None => {
            let CurveForm::Derivatives(k) = curve.form else {
                unreachable!("feature_layout covers every other form")
            };
            for order in 0..=k {
                conditions.push(Condition::Zero {
                    at: At::Pinned(1.0),
                    damping: zeta,
                    order,
                });
            }
        }
    }
    for &(ratio, damping) in zeros {
        conditions.push(Condition::Zero {
            at: At::Pinned(ratio),
            damping,
            order: 0,
        });
    }
    // The counting rule lives with the spec (validation checks `impulses`
    // against it); the model built here must agree with it.
    let counts = curve.counts(unity);
    let model = ExactModel {
        impulses: counts.impulses,
        amplitudes: if unity {
            ExactAmplitudes::Alternating
        } else {
            ExactAmplitudes::Unknown
        },
        frequencies,
        conditions,
        ordered,
    };
    if !model.is_square() || (unity && model.impulses.is_multiple_of(2)) {
        return Err(CompileError::NotSquare {
            unknowns: model.unknowns(),
            equations: model.equations(),
            hint: format!(
                "the curve needs impulses = {}; remove `impulses` or change the curve",
                counts.impulses
            ),
        });
    }
    let bounds = match spec.shaper.amplitudes {
        Amplitudes::Positive => AmplitudeBounds {
            min: 0.0,
            max: f64::INFINITY,
        },
        Amplitudes::Free | Amplitudes::Unity => AmplitudeBounds::FREE,
        Amplitudes::Bounded { min, max } => AmplitudeBounds { min, max },
    };
    let (seeds, first_acceptable) = seeds(curve, &model, limit, zeta, !zeros.is_empty());
    let base = if zeros.is_empty() {
        None
    } else {
        let plain = CurveSpec {
            zeros: Vec::new(),
            ..curve.clone()
        };
        Some(Box::new(compile_curve(spec, &plain, zeta, &[])?))
    };
    // Multi-start problems get band seeds as a last resort.
    let band_seeds = if (unity || !zeros.is_empty()) && curve.hump_count() > 0 {
        band_seeds(curve, limit, zeta, zeros, unity)
    } else {
        Vec::new()
    };
    Ok(ExactProblem {
        model,
        seeds,
        bounds,
        tolerance: spec.solver.tolerance,
        levenberg_marquardt_first: spec.solver.method == Method::Lm,
        first_acceptable,
        base,
        band_seeds,
    })
}
