//! `[[band]]`, `[grid]` and `[objective]` to a band problem on a timing grid.

use crate::certify::GridRule;
use crate::model::band::{BandAmplitudes, BandObjective, BandProblem, BandRegion, GridUse};
use crate::spec::{Amplitudes, Band, FrequencyRange, Length, Minimize, Spec};

/// Spacing of the damping samples across a `[[band]]` damping range.
pub(super) const DAMPING_STEP: f64 = 0.01;
/// Fewest and most damping samples of a range.
const DAMPING_SAMPLES: (usize, usize) = (3, 21);

/// Compiles the `[[band]]`s, `[grid]`, `[objective]` and amplitude rule.
pub fn compile_bands(spec: &Spec) -> BandProblem {
    let f0 = spec.reference().frequency;
    let grid = spec.grid_or_default();
    let step = grid.step.periods(f0);
    let max_points = ((grid.max_duration.periods(f0) / step + 1e-9).floor() as usize).max(1);
    let amplitudes = amplitude_rule(spec.shaper.amplitudes);
    let objective = match spec.objective {
        Some(o) if o.minimize == Minimize::Peak => BandObjective::Peak {
            points: o.duration.map_or(max_points, |d| {
                ((d.periods(f0) / step + 1e-9).floor() as usize).clamp(1, max_points)
            }),
        },
        _ => BandObjective::Duration,
    };
    BandProblem {
        bands: band_regions(spec),
        step,
        max_points,
        amplitudes,
        objective,
        // A step in seconds is a controller's sample period: stay on it.
        grid_use: match grid.step {
            Length::Seconds(_) => GridUse::KeepOnGrid,
            Length::Periods(_) if spec.solver.polish => GridUse::Polish,
            Length::Periods(_) => GridUse::Merge,
        },
    }
}

/// The spec's amplitude rule as the band solver and the certificate use it
/// (on the exact path `unity` amplitudes are +1, -1, +1, ..., which keeps
/// the partial sums in [0, 1] too).
pub(super) fn amplitude_rule(a: Amplitudes) -> BandAmplitudes {
    match a {
        Amplitudes::Positive => BandAmplitudes::Positive,
        Amplitudes::Free => BandAmplitudes::Free,
        Amplitudes::Unity => BandAmplitudes::Unity,
        Amplitudes::Bounded { min, max } => BandAmplitudes::Bounded { min, max },
    }
}

/// The timing grid a band-only spec's shaper must keep.
pub(super) fn grid_rule(spec: &Spec) -> Option<GridRule> {
    if spec.curve.is_some() || spec.bands.is_empty() {
        return None;
    }
    let f0 = spec.reference().frequency;
    let grid = spec.grid_or_default();
    Some(GridRule {
        step: grid.step.periods(f0),
        on_grid: matches!(grid.step, Length::Seconds(_)),
        max_duration: grid.max_duration.periods(f0),
    })
}

/// Every band in ratios to its own mode, with its damping samples.
pub(super) fn band_regions(spec: &Spec) -> Vec<BandRegion> {
    let f0 = spec.reference().frequency;
    spec.bands
        .iter()
        .map(|b: &Band| {
            let mode = spec.modes.get(b.mode).copied().unwrap_or(spec.reference());
            let [low, high] = match b.at {
                FrequencyRange::Ratio(r) => r,
                FrequencyRange::Hertz([lo, hi]) => [lo / mode.frequency, hi / mode.frequency],
            };
            let dampings = match b.damping {
                Some([lo, hi]) => damping_samples(lo, hi),
                None => vec![mode.damping],
            };
            BandRegion {
                mode_ratio: mode.frequency / f0,
                low,
                high,
                dampings,
                limit: b.limit,
            }
        })
        .collect()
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
