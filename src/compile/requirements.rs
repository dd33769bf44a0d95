//! What a certificate must check for a spec, given the designed features of
//! its own exact design.

use super::bands::{amplitude_rule, band_regions, grid_rule};
use super::layout::{feature_layout, Kind};
use crate::model::DesignedCurve;

use crate::certify::{CurveRegion, Pinned, Requirements};
use crate::spec::{CurveForm, CurveSpec, Frequency, Multimode, Spec};

/// What the certificate must check for `spec`, given the designed features of
/// the spec's own exact design (one per shaped mode: the reference alone, or
/// every mode with `multimode = "convolve"`).
pub(crate) fn requirements(spec: &Spec, designs: &[DesignedCurve]) -> Requirements {
    let f0 = spec.reference().frequency;
    let mut req = Requirements {
        damping: spec.reference().damping,
        insensitivity_limit: spec
            .curve
            .as_ref()
            .and_then(|c| c.limit)
            .or(spec.bands.first().map(|b| b.limit))
            .unwrap_or(0.05),
        bands: band_regions(spec),
        amplitudes: Some(amplitude_rule(spec.shaper.amplitudes)),
        grid: grid_rule(spec),
        impulses: spec
            .shaper
            .impulses
            .filter(|_| spec.shaper.multimode != Multimode::Convolve)
            .map(|n| n as usize),
        ..Requirements::default()
    };
    let Some(curve) = &spec.curve else {
        return req;
    };
    for design in designs {
        let m = spec.modes[design.mode];
        let ratio = m.frequency / f0;
        if let (Some(limit), Some(&low), Some(&high)) =
            (curve.limit, design.zeros.first(), design.zeros.last())
        {
            req.curve.push(CurveRegion {
                mode_ratio: ratio,
                damping: m.damping,
                limit,
                low,
                high,
                humps: design.humps.clone(),
                zeros: design.zeros.clone(),
            });
        }
        req.pinned
            .extend(pinned_conditions(curve, ratio, m.damping));
    }
    for z in &curve.zeros {
        req.pinned.push(Pinned {
            ratio: match z.at {
                Frequency::Ratio(r) => r,
                Frequency::Hertz(f) => f / f0,
            },
            damping: z.damping.unwrap_or(spec.reference().damping),
            order: 0,
        });
    }
    req
}

/// The curve's own pinned residuals for a mode at `ratio` (to the reference).
pub(super) fn pinned_conditions(curve: &CurveSpec, ratio: f64, damping: f64) -> Vec<Pinned> {
    match feature_layout(curve.form) {
        Some((kinds, pinned)) if kinds[pinned] == Kind::Zero => vec![Pinned {
            ratio,
            damping,
            order: 0,
        }],
        Some(_) => Vec::new(),
        None => {
            let CurveForm::Derivatives(k) = curve.form else {
                return Vec::new();
            };
            (0..=k)
                .map(|order| Pinned {
                    ratio,
                    damping,
                    order,
                })
                .collect()
        }
    }
}
