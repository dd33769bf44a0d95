//! `[[band]]`, `[grid]` and `[objective]` to a band problem on a timing
//! grid, built from the certificate's requirements (the same bands, damping
//! ranges and amplitude rule), with damping samples for the solver.

use crate::certify::{requirements, BandRequirement, Requirements};
use crate::model::band::{BandAmplitudes, BandObjective, BandProblem, BandRegion, GridUse};
use crate::spec::{Length, Minimize, Spec, ValidSpec};

/// Spacing of the damping samples across a `[[band]]` damping range.
pub(super) const DAMPING_STEP: f64 = 0.01;
/// Fewest and most damping samples of a range.
const DAMPING_SAMPLES: (usize, usize) = (3, 21);

/// Compiles the `[[band]]`s, `[grid]`, `[objective]` and amplitude rule.
pub(crate) fn compile_bands(spec: &ValidSpec) -> BandProblem {
    band_problem(spec, &requirements(spec))
}

/// The band problem of `spec`, whose requirements are `req`.
pub(super) fn band_problem(spec: &Spec, req: &Requirements) -> BandProblem {
    let f0 = spec.reference().frequency;
    let grid = spec.grid_or_default();
    let step = grid.step.periods(f0);
    let max_points = ((grid.max_duration.periods(f0) / step + 1e-9).floor() as usize).max(1);
    let objective = match spec.objective {
        Some(o) if o.minimize == Minimize::Peak => BandObjective::Peak {
            points: o.duration.map_or(max_points, |d| {
                ((d.periods(f0) / step + 1e-9).floor() as usize).clamp(1, max_points)
            }),
        },
        _ => BandObjective::Duration,
    };
    BandProblem {
        bands: req.bands.iter().map(region).collect(),
        step,
        max_points,
        amplitudes: BandAmplitudes::from_rule(req.amplitudes),
        objective,
        // A step in seconds is a controller's sample period: stay on it.
        grid_use: match grid.step {
            Length::Seconds(_) => GridUse::KeepOnGrid,
            Length::Periods(_) if spec.solver.polish => GridUse::Polish,
            Length::Periods(_) => GridUse::Merge,
        },
    }
}

/// A band requirement as the solver works on it: its damping range
/// sampled (the certificate holds the whole range).
fn region(b: &BandRequirement) -> BandRegion {
    let [lo, hi] = b.damping;
    BandRegion {
        mode_ratio: b.mode_ratio,
        low: b.low,
        high: b.high,
        dampings: damping_samples(lo, hi),
        limit: b.limit,
    }
}

/// Evenly spaced damping samples across `[lo, hi]`, about [`DAMPING_STEP`] apart.
pub(super) fn damping_samples(lo: f64, hi: f64) -> Vec<f64> {
    if hi - lo < 1e-12 {
        return vec![lo];
    }
    let n = (((hi - lo) / DAMPING_STEP).ceil() as usize + 1)
        .clamp(DAMPING_SAMPLES.0, DAMPING_SAMPLES.1);
    crate::sensitivity::grid(lo, hi, n).collect()
}
