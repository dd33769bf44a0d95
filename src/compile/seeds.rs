//! Initial guesses of an exact system: closed forms continued in damping,
//! multi-start guesses, and the band problems whose solutions seed it.

use super::bands::compile_bands;
use super::layout::feature_layout;

use crate::families;
use crate::model::band::{BandProblem, GridUse};
use crate::model::{At, Condition, ExactAmplitudes, ExactModel, Seed};
use crate::spec::{Amplitudes, Band, CurveForm, CurveSpec, Mode, Spec};

/// Half-widths, as fractions of the positive n-hump EI's notch (its
/// outermost zeros), of the band problems that seed a multi-start system: the
/// notch of the designed curve is a little narrower or wider, and the band
/// solution must cluster into exactly its impulse count.
const SEED_BAND_WIDTHS: [f64; 3] = [0.95, 0.85, 1.05];
/// Half-widths (ratio) of the narrow bands standing in for extra zeros.
const SEED_ZERO_WIDTHS: [f64; 2] = [0.01, 0.03];
/// The limit of a narrow band standing in for an extra zero.
const SEED_ZERO_LIMIT: f64 = 0.002;

/// Band problems whose clustered solutions seed an exact system that has no
/// closed-form start: V <= limit over most of the notch the curve will have
/// and, for each extra zero, a narrow band with a small limit around it. Unity
/// EI shapers (impulses in close pairs) and extra zeros are where evenly
/// spaced guesses fail.
pub(super) fn band_seeds(
    curve: &CurveSpec,
    limit: f64,
    zeta: f64,
    zeros: &[(f64, f64)],
    unity: bool,
) -> Vec<BandProblem> {
    let Ok(features) = families::multi_hump_ei_features(curve.hump_count(), limit) else {
        return Vec::new();
    };
    let (Some(&low), Some(&high)) = (features.first(), features.last()) else {
        return Vec::new();
    };
    let (_, pinned) = feature_layout(curve.form).unwrap_or_default();
    // Skew is a rescaling: centre the band where the pinned feature lands.
    let centre = features.get(pinned).copied().unwrap_or(1.0);
    let zero_widths: &[f64] = if zeros.is_empty() {
        &[0.0]
    } else {
        &SEED_ZERO_WIDTHS
    };
    let mut out = Vec::new();
    for &w in &SEED_BAND_WIDTHS {
        for &zw in zero_widths {
            let lo = 1.0 - w * (centre - low) / centre;
            let hi = 1.0 + w * (high - centre) / centre;
            let mut seed_spec = Spec::new(Mode::hertz(1.0).with_damping(zeta))
                .with_band(Band::ratio(lo.max(0.05), hi, limit))
                .with_amplitudes(if unity {
                    Amplitudes::Unity
                } else {
                    Amplitudes::Positive
                });
            for &(ratio, damping) in zeros {
                seed_spec = seed_spec.with_band(
                    Band::ratio((ratio - zw).max(0.01), ratio + zw, SEED_ZERO_LIMIT)
                        .with_damping(damping, damping),
                );
            }
            // A seed's impulses go to Newton next: no continuous-time polish.
            if let Ok(valid) = seed_spec.validated() {
                let mut problem = compile_bands(&valid);
                problem.grid_use = GridUse::Merge;
                out.push(problem);
            }
        }
    }
    out
}

/// The model with every damping set to 0: the start of damping continuation.
pub(super) fn undamped(model: &ExactModel) -> ExactModel {
    let mut m = model.clone();
    for c in &mut m.conditions {
        match c {
            Condition::Zero { damping, .. } | Condition::Hump { damping, .. } => *damping = 0.0,
            Condition::Sum => {}
        }
    }
    m
}

/// Whether two conditions of the model coincide once damping is removed
/// (e.g. zeros at two damping ratios of one frequency), which would make the
/// undamped start singular.
pub(super) fn degenerate_undamped(model: &ExactModel) -> bool {
    let pinned: Vec<(f64, u32)> = undamped(model)
        .conditions
        .iter()
        .filter_map(|c| match *c {
            Condition::Zero {
                at: At::Pinned(r),
                order,
                ..
            } => Some((r, order)),
            _ => None,
        })
        .collect();
    pinned.iter().enumerate().any(|(i, a)| {
        pinned[..i]
            .iter()
            .any(|b| (a.0 - b.0).abs() < 1e-9 && a.1 == b.1)
    })
}

/// Seeds for the problem, and whether the first acceptable solution is final
/// (true when the seed is an exact closed form continued in damping).
pub(super) fn seeds(
    curve: &CurveSpec,
    model: &ExactModel,
    limit: f64,
    zeta: f64,
    extra_zeros: bool,
) -> (Vec<Seed>, bool) {
    let start = undamped(model);
    let unity = model.amplitudes == ExactAmplitudes::Alternating;
    if !extra_zeros && !unity {
        if let Some(seed) = closed_form_seed(curve, &start, limit, zeta) {
            return (vec![seed], true);
        }
    }
    if !extra_zeros && unity && curve.form == CurveForm::Derivatives(0) {
        // UM-ZV undamped: +1, -1, +1 at 0, T/6, T/3.
        let x = start.pack(&[0.0, 1.0 / 6.0, 1.0 / 3.0], &[1.0, -1.0, 1.0], &[]);
        return (
            vec![Seed {
                start: Some(start),
                x,
            }],
            true,
        );
    }
    let start = (!degenerate_undamped(model)).then_some(start);
    (multi_start(curve, model, limit, start), false)
}

/// The exact closed form of the undamped family member, when there is one.
pub(super) fn closed_form_seed(
    curve: &CurveSpec,
    start: &ExactModel,
    limit: f64,
    zeta: f64,
) -> Option<Seed> {
    match curve.form {
        CurveForm::Derivatives(k) => {
            // The damped ZVD^k closed form solves the target itself.
            let s = families::zvd_family(k, zeta).ok()?;
            Some(Seed {
                start: None,
                x: start.pack(&s.times(), &s.amplitudes(), &[]),
            })
        }
        _ => {
            let n = curve.hump_count();
            let s = families::multi_hump_ei(n, limit).ok()?;
            let features = families::multi_hump_ei_features(n, limit).ok()?;
            let (_, pinned) = feature_layout(curve.form)?;
            // Skew is a rescaling: put the chosen feature on the model frequency.
            let scale = features[pinned];
            let times: Vec<f64> = s.times().iter().map(|t| t * scale).collect();
            let unknown: Vec<f64> = features
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != pinned)
                .map(|(_, r)| r / scale)
                .collect();
            Some(Seed {
                start: Some(start.clone()),
                x: start.pack(&times, &s.amplitudes(), &unknown),
            })
        }
    }
}

/// Structured guesses for systems without a closed form: evenly spaced
/// impulses over a range of durations, bell-shaped (or alternating unity)
/// amplitudes, features spread like the Dolph-Chebyshev design's.
pub(super) fn multi_start(
    curve: &CurveSpec,
    model: &ExactModel,
    limit: f64,
    start: Option<ExactModel>,
) -> Vec<Seed> {
    let n = model.impulses;
    let unity = model.amplitudes == ExactAmplitudes::Alternating;
    let humps = curve.hump_count();
    let (layout_features, pinned) = match feature_layout(curve.form) {
        Some((_, pinned)) => (
            families::multi_hump_ei_features(humps, limit).unwrap_or_default(),
            pinned,
        ),
        None => (Vec::new(), 0),
    };
    debug_assert!(layout_features.is_empty() || layout_features.len() == 2 * humps as usize + 1);
    // Natural duration of the curve alone: half a period per impulse step.
    let natural = if unity {
        (2 * humps + 1) as f64 / 3.0 + if humps == 0 { 1.0 / 3.0 } else { 0.0 }
    } else {
        (n as f64 - 1.0) / 2.0
    };
    let amplitudes: Vec<f64> = if unity {
        (0..n)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect()
    } else {
        families::multi_hump_ei((n as u32).saturating_sub(2).max(1), limit.min(0.2))
            .map(|s| s.amplitudes())
            .ok()
            .filter(|a| a.len() == n)
            .unwrap_or_else(|| vec![1.0 / n as f64; n])
    };
    let scales = [1.0, 0.85, 1.2, 0.7, 1.45, 0.55, 1.75, 2.1];
    let mut out = Vec::new();
    for &scale in &scales {
        let duration = natural * scale;
        let times: Vec<f64> = (0..n)
            .map(|i| duration * i as f64 / (n - 1).max(1) as f64)
            .collect();
        // Features keep the pinned one at the model frequency and spread the
        // others inversely to the duration.
        let base = (humps + 1) as f64 / 2.0;
        let freqs: Vec<f64> = layout_features
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != pinned)
            .map(|(_, &r)| {
                let center = layout_features[pinned];
                (1.0 + (r - center) * base / duration).max(0.05)
            })
            .collect();
        out.push(Seed {
            start: start.clone(),
            x: model.pack(&times, &amplitudes, &freqs),
        });
    }
    out
}
