//! What a certificate says: the measured features, the checks of every
//! band, curve region, pinned condition and rule, and the tolerances that
//! define a pass.

use serde::{Deserialize, Serialize};

use crate::sensitivity::Insensitivity;

/// Most impulses of a shaper held to a spec (`certify_shaper`): every
/// evaluation of V costs one term per impulse, and the certificate takes
/// thousands of them.
pub(crate) const MAX_CERTIFIED_IMPULSES: usize = 4096;
/// Longest shaper held to a spec, in reference periods: beyond it a double
/// holds the phase of the last impulse to worse than 0.1 rad (and past
/// 1e300 the phases overflow), so no value of its curve means anything.
pub(crate) const MAX_CERTIFIED_PERIODS: f64 = 1e15;
/// Largest accepted pinned residual or derivative.
pub(crate) const PINNED_TOLERANCE: f64 = 1e-9;
/// Slack of the amplitude rules (amplitudes are normalised to unit sum).
pub(crate) const AMPLITUDE_SLACK: f64 = 1e-9;
/// Largest distance of an impulse from its grid time, as a fraction of the step.
pub(crate) const GRID_SLACK: f64 = 1e-6;

/// A measured curve feature.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Feature {
    /// Normalised frequency.
    pub ratio: f64,
    /// V there.
    pub value: f64,
}

/// A measured pinned condition.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PinnedCheck {
    /// Normalised frequency.
    pub ratio: f64,
    /// Damping of the condition.
    pub damping: f64,
    /// Derivative order.
    pub order: u32,
    /// `|d^order Q / dw^order|`, times in reference periods.
    pub value: f64,
}

/// The worst point of one band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BandCheck {
    /// Band edges (ratios to the band's mode).
    pub ratio: [f64; 2],
    /// Where V is largest (ratio to the band's mode).
    pub worst_ratio: f64,
    /// Damping at the worst point.
    pub worst_damping: f64,
    /// V there.
    pub worst_value: f64,
    /// The band's limit.
    pub limit: f64,
    /// `limit - worst_value` (negative when violated).
    pub margin: f64,
    /// The proven upper bound of V over the whole band (ratio and damping
    /// range), at most `limit (1 + 1e-9)`; `None` when V exceeds the limit
    /// or the bound could not show it does not.
    #[serde(default)]
    pub bound: Option<f64>,
}

/// The result of certification.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Certificate {
    /// Whether every requirement is met.
    pub passed: bool,
    /// Largest violation over all checks (0 when passed): V above a limit, or a
    /// pinned residual above 1e-9.
    pub max_excess: f64,
    /// Measured humps: the humps at the limit that the curve rule found
    /// (every shaped mode of a `[curve]`), or the local maxima of V inside
    /// the bands of a band spec (reference damping).
    pub humps: Vec<Feature>,
    /// Measured zeros: those the curve rule found (V <= 1e-6
    /// inside the scanned interval), or the local minima inside the bands
    /// with V <= 1e-6 (and the pinned zeros) of a band spec.
    pub zeros: Vec<Feature>,
    /// Local minima inside the bands that are not zeros (V above
    /// 1e-6).
    #[serde(default)]
    pub dips: Vec<Feature>,
    /// The curve region checks: edges and worst point of each.
    #[serde(default)]
    pub curve: Vec<CurveCheck>,
    /// Pinned residuals and derivatives.
    pub pinned: Vec<PinnedCheck>,
    /// Band checks.
    pub bands: Vec<BandCheck>,
    /// The spec's rules on the shaper itself (amplitudes, grid, duration,
    /// impulse count).
    #[serde(default)]
    pub rules: Vec<RuleCheck>,
    /// I(limit) of the reference curve.
    pub insensitivity: Insensitivity,
    /// Duration in reference periods.
    pub duration_periods: f64,
    /// Human-readable reasons for failure (empty when passed).
    pub failures: Vec<String>,
}

/// One rule of the spec on the shaper itself: amplitudes, grid, duration,
/// impulse count.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RuleCheck {
    /// `amplitudes`, `grid`, `max_duration` or `impulses`.
    pub rule: String,
    /// What the spec asks, e.g. `positive` or `multiples of 0.025 periods`.
    pub requirement: String,
    /// Whether the shaper meets it.
    pub passed: bool,
}

/// The worst point of the `[curve]` region.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurveCheck {
    /// The shaped mode's frequency as a ratio to the reference mode.
    pub mode_ratio: f64,
    /// The shaped mode's damping (the curve's).
    #[serde(default)]
    pub damping: f64,
    /// Region edges: the outermost zeros the curve rule found (the scanned
    /// interval when it found none).
    pub region: [f64; 2],
    /// The curve's limit.
    pub limit: f64,
    /// Where V is largest in the region.
    pub worst_ratio: f64,
    /// V there.
    pub worst_value: f64,
    /// The proven upper bound of V over the region (the band bound on one
    /// damping); `None` when V exceeds the limit there or the bound could
    /// not show it does not.
    #[serde(default)]
    pub bound: Option<f64>,
}

/// Largest V of a local minimum reported as a zero; deeper minima of a band
/// shaper are true zeros to solver precision, shallower ones are dips.
pub(crate) const ZERO_TOLERANCE: f64 = 1e-6;
