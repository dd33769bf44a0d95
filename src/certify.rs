//! The certificate: an independent check of a shaper against what its spec asks.
//!
//! Certification never trusts a solver: it evaluates the sensitivity curve
//! densely (at least [`BAND_SAMPLES`] points per band and damping sample),
//! refines every local maximum by Brent's method, and evaluates every pinned
//! residual directly. The pass rule (docs/mathematics.md):
//!
//! - every band: max V <= limit (1 + 1e-9) at every damping sample;
//! - a `[curve]` with a limit: max V <= limit (1 + 1e-9) between the
//!   outermost designed zeros of the spec's own exact design;
//! - every pinned residual `|d^j Q / dw^j|` <= 1e-9 (absolute; times in
//!   reference periods);
//! - the spec's amplitude rule, timing grid and impulse count.
//!
//! Limits below 1e-6 are refused before any design: the slack is
//! relative, but solvers and the pinned tolerance resolve no finer.
//!
//! What to check is derived from a spec by the compiler (the crate's
//! requirements); this module knows nothing of spec files. Hold a shaper to a
//! spec with [`crate::certify_shaper`].

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::sensitivity::{
    self, limit_threshold, Curve, Extremum, ExtremumKind, HumpScan, Insensitivity,
};
use crate::shaper::Shaper;
use crate::spec::number;

pub(crate) use crate::sensitivity::MIN_LIMIT;
/// Most impulses of a shaper held to a spec (`certify_shaper`): every
/// evaluation of V costs one term per impulse, and the certificate takes
/// thousands of them.
pub const MAX_CERTIFIED_IMPULSES: usize = 4096;
/// Largest accepted pinned residual or derivative.
pub const PINNED_TOLERANCE: f64 = 1e-9;
/// Dense evaluation points per band and damping sample (refined maxima come on top).
pub const BAND_SAMPLES: usize = 2001;

/// What a shaper must satisfy; every frequency is a ratio to the reference mode
/// unless stated otherwise, and the shaper is given in reference periods.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Requirements {
    /// Damping of the reference mode (for the curve and the insensitivity).
    pub damping: f64,
    /// The `[curve]` region checks: one per shaped mode of a curve with a limit.
    pub curve: Vec<CurveRegion>,
    /// Pinned residuals and derivatives that must vanish.
    pub pinned: Vec<Pinned>,
    /// Tolerance bands.
    pub bands: Vec<BandRequirement>,
    /// The limit at which the insensitivity is reported (the curve's or the
    /// first band's limit, 5 % otherwise).
    pub insensitivity_limit: f64,
    /// The spec's amplitude rule (`None`: any amplitudes).
    pub amplitudes: Option<AmplitudeRule>,
    /// The timing grid of a band spec.
    pub grid: Option<GridRule>,
    /// The impulse count the spec states (`[shaper] impulses`).
    pub impulses: Option<usize>,
}

/// An amplitude rule (amplitudes normalised to unit sum).
pub(crate) type AmplitudeRule = crate::model::band::BandAmplitudes;

/// The timing grid of a band spec, in reference periods.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct GridRule {
    /// Grid step.
    pub step: f64,
    /// Whether every impulse must sit on a multiple of `step` (a
    /// controller's sample grid, `step_seconds`).
    pub on_grid: bool,
    /// Longest allowed duration.
    pub max_duration: f64,
}

/// Slack of the amplitude rules (amplitudes are normalised to unit sum).
pub const AMPLITUDE_SLACK: f64 = 1e-9;
/// Largest distance of an impulse from its grid time, as a fraction of the step.
pub const GRID_SLACK: f64 = 1e-6;

/// The region of a `[curve]` where V may not exceed its limit.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct CurveRegion {
    /// Frequency of the shaped mode as a ratio to the reference mode (ratios
    /// below are to this mode).
    pub mode_ratio: f64,
    /// Damping of the shaped mode.
    pub damping: f64,
    /// V, the height of every hump.
    pub limit: f64,
    /// Lowest and highest designed zero (ratios) of the spec's own exact design.
    pub low: f64,
    /// See `low`.
    pub high: f64,
    /// Designed hump ratios (reported with their measured height).
    pub humps: Vec<f64>,
    /// Designed zero ratios (reported with their measured depth).
    pub zeros: Vec<f64>,
}

/// A pinned condition: `d^order Q / dw^order = 0` at a ratio and damping.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Pinned {
    /// Normalised frequency (to the reference mode).
    pub ratio: f64,
    /// Damping ratio of the condition.
    pub damping: f64,
    /// Derivative order (0: the residual itself).
    pub order: u32,
}

/// A tolerance band to certify: the same region the band solver works on
/// (mode, edges as ratios to that mode, damping samples, limit).
pub(crate) type BandRequirement = crate::model::band::BandRegion;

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
}

/// The result of certification.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Certificate {
    /// Whether every requirement is met.
    pub passed: bool,
    /// Largest violation over all checks (0 when passed): V above a limit, or a
    /// pinned residual above 1e-9.
    pub max_excess: f64,
    /// Measured humps of the reference curve: the designed humps of a
    /// `[curve]`, or the local maxima of V inside the bands of a band spec.
    pub humps: Vec<Feature>,
    /// Measured zeros of the reference curve: the designed zeros of a
    /// `[curve]` (or its pinned zeros), or the local minima inside the bands
    /// with V <= [`ZERO_TOLERANCE`].
    pub zeros: Vec<Feature>,
    /// Local minima inside the bands that are not zeros (V above
    /// [`ZERO_TOLERANCE`]).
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
    /// Region edges (the outermost designed zeros).
    pub region: [f64; 2],
    /// The curve's limit.
    pub limit: f64,
    /// Where V is largest in the region.
    pub worst_ratio: f64,
    /// V there.
    pub worst_value: f64,
}

/// Largest V of a local minimum reported as a zero; deeper minima of a band
/// shaper are true zeros to solver precision, shallower ones are dips.
pub const ZERO_TOLERANCE: f64 = 1e-6;

/// Checks `shaper` (times in reference periods) against `req`.
pub(crate) fn certify(shaper: &Shaper, req: &Requirements) -> Certificate {
    certify_reusing(shaper, req, &[])
}

/// [`certify`], taking the humps of a curve region from `known` where one
/// of them is a scan of that very curve and interval (a scan depends on
/// nothing else, so the verdict and every number are the same).
pub(crate) fn certify_reusing(
    shaper: &Shaper,
    req: &Requirements,
    known: &[HumpScan],
) -> Certificate {
    let reference = Curve::new(shaper, 2.0 * PI, req.damping);
    let mut failures = Vec::new();
    let mut max_excess: f64 = 0.0;
    let mut note = |excess: f64, message: String, failures: &mut Vec<String>| {
        if excess > 0.0 {
            max_excess = max_excess.max(excess);
            failures.push(message);
        }
    };

    let mut humps = Vec::new();
    let mut zeros = Vec::new();
    let mut curve = Vec::new();
    for region in &req.curve {
        let shaped = Curve::new(shaper, 2.0 * PI * region.mode_ratio, region.damping);
        let located = shaped.humps_reusing(region.low, region.high, known);
        let (worst_ratio, worst_value) = shaped.max_among(region.low, region.high, &located);
        note(
            worst_value - limit_threshold(region.limit),
            format!(
                "V reaches {worst_value:.6} at ratio {worst_ratio:.6}, above the limit {} between the designed zeros {:.6} and {:.6}",
                region.limit, region.low, region.high
            ),
            &mut failures,
        );
        humps.extend(measured_humps(&shaped, region, &located));
        zeros.extend(region.zeros.iter().map(|&r| Feature {
            ratio: r,
            value: shaped.value(r),
        }));
        curve.push(CurveCheck {
            mode_ratio: region.mode_ratio,
            region: [region.low, region.high],
            limit: region.limit,
            worst_ratio,
            worst_value,
        });
    }
    let mut dips = Vec::new();
    // A checked region of the reference curve at the insensitivity's limit
    // holds no edge of it.
    let known = req
        .curve
        .iter()
        .zip(&curve)
        .find(|(region, check)| {
            region.mode_ratio == 1.0
                && region.damping == req.damping
                && region.limit == req.insensitivity_limit
                && check.worst_value <= limit_threshold(region.limit)
        })
        .map_or((1.0, 1.0), |(region, _)| (region.low, region.high));
    if req.curve.is_empty() {
        // Only what the spec asked for: features inside its bands, and the
        // zeros it pinned; nothing measured outside them.
        for (lo, hi) in band_ranges(&req.bands) {
            for e in reference.extrema(lo, hi) {
                let f = Feature {
                    ratio: e.ratio,
                    value: e.value,
                };
                match e.kind {
                    ExtremumKind::Hump => humps.push(f),
                    ExtremumKind::Dip if e.value <= ZERO_TOLERANCE => zeros.push(f),
                    ExtremumKind::Dip => dips.push(f),
                }
            }
        }
        for p in req.pinned.iter().filter(|p| p.order == 0) {
            if p.damping == req.damping && !zeros.iter().any(|z| (z.ratio - p.ratio).abs() < 1e-9) {
                zeros.push(Feature {
                    ratio: p.ratio,
                    value: reference.value(p.ratio),
                });
            }
        }
        zeros.sort_by(|a, b| a.ratio.total_cmp(&b.ratio));
    }

    let pinned: Vec<PinnedCheck> = req
        .pinned
        .iter()
        .map(|p| PinnedCheck {
            ratio: p.ratio,
            damping: p.damping,
            order: p.order,
            value: sensitivity::residual_derivative(shaper, 2.0 * PI * p.ratio, p.damping, p.order)
                .norm(),
        })
        .collect();
    for p in &pinned {
        note(
            p.value - PINNED_TOLERANCE,
            format!(
                "the residual{} at ratio {:.6}, damping {} is {:.3e}, not below {PINNED_TOLERANCE:e}",
                derivative_name(p.order),
                p.ratio,
                p.damping,
                p.value
            ),
            &mut failures,
        );
    }

    let bands: Vec<BandCheck> = req.bands.iter().map(|b| check_band(shaper, b)).collect();
    for b in &bands {
        note(
            b.worst_value - limit_threshold(b.limit),
            format!(
                "band [{}, {}]: V reaches {:.6} at ratio {:.6}, damping {}, above its limit {}",
                b.ratio[0], b.ratio[1], b.worst_value, b.worst_ratio, b.worst_damping, b.limit
            ),
            &mut failures,
        );
    }

    let mut rules = Vec::new();
    for (check, excess, failure) in shaper_rules(shaper, req) {
        if let Some(message) = failure {
            note(excess.max(f64::MIN_POSITIVE), message, &mut failures);
        }
        rules.push(check);
    }

    Certificate {
        passed: failures.is_empty(),
        max_excess,
        humps,
        zeros,
        dips,
        curve,
        pinned,
        bands,
        rules,
        insensitivity: reference.insensitivity_beyond(req.insensitivity_limit, known),
        duration_periods: shaper.duration(),
        failures,
    }
}

/// The spec's rules on the shaper itself: each check, its excess and the
/// failure message when it is violated.
fn shaper_rules(shaper: &Shaper, req: &Requirements) -> Vec<(RuleCheck, f64, Option<String>)> {
    let mut out = Vec::new();
    let mut push = |rule: &str, requirement: String, violation: Option<(f64, String)>| {
        let (excess, message) = match violation {
            Some((e, m)) => (e, Some(m)),
            None => (0.0, None),
        };
        let check = RuleCheck {
            rule: rule.into(),
            requirement,
            passed: message.is_none(),
        };
        out.push((check, excess, message));
    };
    if let Some(rule) = req.amplitudes {
        let requirement = match rule {
            AmplitudeRule::Positive => "positive".to_string(),
            AmplitudeRule::Free => "any sign".to_string(),
            AmplitudeRule::Unity => "unity (partial sums in [0, 1])".to_string(),
            AmplitudeRule::Bounded { min, max } => format!("in [{min}, {max}]"),
        };
        push("amplitudes", requirement, amplitude_violation(rule, shaper));
    }
    if let Some(g) = req.grid {
        if g.on_grid {
            let off = shaper
                .times()
                .iter()
                .map(|t| ((t / g.step).round() - t / g.step).abs())
                .fold(0.0, f64::max);
            push(
                "grid",
                format!("every time a multiple of {} periods", number(g.step)),
                (off > GRID_SLACK).then(|| {
                    (
                        off * g.step,
                        format!(
                            "an impulse lies {off:.3e} steps off the sample grid of {} periods",
                            number(g.step)
                        ),
                    )
                }),
            );
        }
        let d = shaper.duration();
        push(
            "max_duration",
            format!("at most {} periods", number(g.max_duration)),
            (d > g.max_duration * (1.0 + GRID_SLACK)).then(|| {
                (
                    d - g.max_duration,
                    format!(
                        "the shaper lasts {d:.6} periods, longer than the grid's {} periods",
                        number(g.max_duration)
                    ),
                )
            }),
        );
    }
    if let Some(n) = req.impulses {
        let len = shaper.len();
        push(
            "impulses",
            format!("exactly {n}"),
            (len != n).then(|| {
                (
                    len.abs_diff(n) as f64,
                    format!("the shaper has {len} impulses, the spec asks for {n}"),
                )
            }),
        );
    }
    out
}

/// How `shaper` breaks the amplitude rule: the size of the violation and
/// a message, or `None` when it meets it (within [`AMPLITUDE_SLACK`]).
pub(crate) fn amplitude_violation(rule: AmplitudeRule, shaper: &Shaper) -> Option<(f64, String)> {
    let amps = shaper.amplitudes();
    let bad = |what: &str, k: usize, v: f64, excess: f64| {
        Some((
            excess,
            format!(
                "{what} {} is {v:.6e}, outside the amplitude rule ({})",
                k + 1,
                match rule {
                    AmplitudeRule::Positive => "positive".to_string(),
                    AmplitudeRule::Unity => "partial sums in [0, 1]".to_string(),
                    AmplitudeRule::Bounded { min, max } => format!("[{min}, {max}]"),
                    AmplitudeRule::Free => "any sign".to_string(),
                }
            ),
        ))
    };
    match rule {
        AmplitudeRule::Free => None,
        AmplitudeRule::Positive => amps
            .iter()
            .position(|&a| a < -AMPLITUDE_SLACK)
            .and_then(|k| bad("amplitude", k, amps[k], -amps[k])),
        AmplitudeRule::Bounded { min, max } => amps
            .iter()
            .position(|&a| a < min - AMPLITUDE_SLACK || a > max + AMPLITUDE_SLACK)
            .and_then(|k| {
                let a = amps[k];
                bad("amplitude", k, a, (min - a).max(a - max))
            }),
        AmplitudeRule::Unity => {
            let mut partial = 0.0;
            for (k, a) in amps.iter().enumerate() {
                partial += a;
                if !(-AMPLITUDE_SLACK..=1.0 + AMPLITUDE_SLACK).contains(&partial) {
                    return bad("partial sum", k, partial, (-partial).max(partial - 1.0));
                }
            }
            None
        }
    }
}

/// The bands' ranges as ratios to the reference mode, overlapping ones merged.
fn band_ranges(bands: &[BandRequirement]) -> Vec<(f64, f64)> {
    let mut ranges: Vec<(f64, f64)> = bands
        .iter()
        .map(|b| (b.low * b.mode_ratio, b.high * b.mode_ratio))
        .collect();
    ranges.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut merged: Vec<(f64, f64)> = Vec::new();
    for (lo, hi) in ranges {
        match merged.last_mut() {
            Some(last) if lo <= last.1 => last.1 = last.1.max(hi),
            _ => merged.push((lo, hi)),
        }
    }
    merged
}

/// Certificates of many shapers against the same requirements: in parallel
/// (rayon, in the current thread pool), in the order given, each exactly what
/// [`certify`] returns for that shaper.
pub(crate) fn certify_all(shapers: &[Shaper], req: &Requirements) -> Vec<Certificate> {
    use rayon::prelude::*;
    shapers.par_iter().map(|s| certify(s, req)).collect()
}

fn derivative_name(order: u32) -> String {
    match order {
        0 => String::new(),
        1 => "'s first derivative".into(),
        2 => "'s second derivative".into(),
        3 => "'s third derivative".into(),
        k => format!("'s derivative of order {k}"),
    }
}

/// Humps located independently in the region, matched to the designed ones
/// (each designed hump reports the located hump nearest to it).
fn measured_humps(curve: &Curve, region: &CurveRegion, located: &[Extremum]) -> Vec<Feature> {
    let mut out: Vec<Feature> = region
        .humps
        .iter()
        .map(|&designed| {
            located
                .iter()
                .min_by(|a, b| {
                    (a.ratio - designed)
                        .abs()
                        .total_cmp(&(b.ratio - designed).abs())
                })
                .map_or(
                    Feature {
                        ratio: designed,
                        value: curve.value(designed),
                    },
                    |h| Feature {
                        ratio: h.ratio,
                        value: h.value,
                    },
                )
        })
        .collect();
    // A hump at the model frequency of a curve whose slope vanishes there is
    // found by the scan as well; the designed list decides what is reported.
    out.dedup_by(|a, b| (a.ratio - b.ratio).abs() < 1e-9);
    out
}

/// Between damping samples V can rise a little above its sampled maximum:
/// from a worst sampled point `start` (ratio, damping, V) of the band
/// `[low, high]` around a mode at `mode_ratio`, alternate a Brent maximisation
/// in damping (between the neighbouring samples) with one in frequency (a few
/// grid steps around the point) until the value settles.
pub(crate) fn worst_between_dampings(
    shaper: &Shaper,
    mode_ratio: f64,
    (low, high): (f64, f64),
    dampings: &[f64],
    start: (f64, f64, f64),
) -> (f64, f64, f64) {
    let (mut r, mut zeta, mut v) = start;
    let Some(last) = dampings.len().checked_sub(1) else {
        return start;
    };
    let w0 = 2.0 * PI * mode_ratio;
    let value = |r: f64, z: f64| crate::sensitivity::vibration(shaper, w0 * r, z);
    let i = dampings.iter().position(|&d| d >= zeta).unwrap_or(last);
    let (z_lo, z_hi) = (dampings[i.saturating_sub(1)], dampings[(i + 1).min(last)]);
    let dr = 4.0 * (high - low) / BAND_SAMPLES as f64;
    for _ in 0..4 {
        let (z, vz) = crate::sensitivity::bracketed_max(|z| value(r, z), z_lo, z_hi);
        let (rr, vr) = crate::sensitivity::bracketed_max(
            |x| value(x, z),
            (r - dr).max(low),
            (r + dr).min(high),
        );
        if vz.max(vr) <= v + 1e-15 {
            break;
        }
        (r, zeta, v) = if vr >= vz { (rr, z, vr) } else { (r, z, vz) };
    }
    (r, zeta, v)
}

/// The worst point of a band over all damping samples: dense evaluation plus
/// every refined local maximum, then refined between damping samples.
pub(crate) fn check_band(shaper: &Shaper, band: &BandRequirement) -> BandCheck {
    let mut worst = (
        band.low,
        band.dampings.first().copied().unwrap_or(0.0),
        f64::MIN,
    );
    for &zeta in &band.dampings {
        let curve = Curve::new(shaper, 2.0 * PI * band.mode_ratio, zeta);
        for (r, v) in curve.sample(band.low, band.high, BAND_SAMPLES) {
            if v > worst.2 {
                worst = (r, zeta, v);
            }
        }
        let (r, v) = curve.max_on(band.low, band.high);
        if v > worst.2 {
            worst = (r, zeta, v);
        }
    }
    if band.dampings.len() > 1 {
        worst = worst_between_dampings(
            shaper,
            band.mode_ratio,
            (band.low, band.high),
            &band.dampings,
            worst,
        );
    }
    BandCheck {
        ratio: [band.low, band.high],
        worst_ratio: worst.0,
        worst_damping: worst.1,
        worst_value: worst.2,
        limit: band.limit,
        margin: band.limit - worst.2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::{CurveSpec, Mode, Spec, ZeroSpec};
    use approx::{abs_diff_eq, assert_abs_diff_eq};

    /// The ZV shaper (0.5 at 0 and at half a period) has V(r) = |cos(pi r / 2)|
    /// undamped, so a narrow band just above ratio 1 has its worst V at the
    /// upper edge, known in closed form.
    fn zv_band(high: f64, limit: f64) -> (Certificate, f64) {
        let zv = Shaper::from_parts(&[0.0, 0.5], &[0.5, 0.5]).unwrap();
        let req = Requirements {
            bands: vec![BandRequirement {
                mode_ratio: 1.0,
                low: 1.0,
                high,
                dampings: vec![0.0],
                limit,
            }],
            insensitivity_limit: 0.05,
            ..Requirements::default()
        };
        (certify(&zv, &req), (PI * high / 2.0).cos().abs())
    }

    #[test]
    fn the_limit_slack_is_relative() {
        // V = 9e-10 against a limit of 1e-10 fails (an absolute slack of
        // 1e-9 would pass it).
        let high = 1.0 + 2.0 * 9e-10 / PI;
        let (c, v) = zv_band(high, 1e-10);
        assert!(abs_diff_eq!(v, 9e-10, epsilon = 1e-13), "{v}");
        assert!(!c.passed, "{c:?}");
        // Within a relative 1e-9 of the limit passes; 2e-9 above fails.
        let (c, v) = zv_band(1.02, 0.05);
        assert!(zv_band(1.02, v / (1.0 + 0.5e-9)).0.passed);
        assert!(!zv_band(1.02, v / (1.0 + 2e-9)).0.passed);
        assert_abs_diff_eq!(c.bands[0].worst_value, v, epsilon = 1e-15);
    }

    #[test]
    fn amplitude_rules_impulse_counts_and_grids_are_certified() {
        // 1, 0.5, -0.5 at 0, 1/2, 1 period: R = 1 - 0.5 - 0.5 = 0 at ratio 1.
        let s = Shaper::from_parts(&[0.0, 0.5, 1.0], &[1.0, 0.5, -0.5]).unwrap();
        let pinned = vec![Pinned {
            ratio: 1.0,
            damping: 0.0,
            order: 0,
        }];
        let req = |amplitudes, grid, impulses| Requirements {
            pinned: pinned.clone(),
            insensitivity_limit: 0.05,
            amplitudes: Some(amplitudes),
            grid,
            impulses,
            ..Requirements::default()
        };
        assert!(certify(&s, &req(AmplitudeRule::Free, None, None)).passed);
        let c = certify(&s, &req(AmplitudeRule::Positive, None, None));
        assert!(
            !c.passed && abs_diff_eq!(c.max_excess, 0.5, epsilon = 1e-12),
            "{c:?}"
        );
        let bounded = AmplitudeRule::Bounded {
            min: -0.4,
            max: 1.5,
        };
        let c = certify(&s, &req(bounded, None, None));
        assert!(
            !c.passed && abs_diff_eq!(c.max_excess, 0.1, epsilon = 1e-12),
            "{c:?}"
        );
        // Partial sums 1, 1.5, 1: above 1.
        assert!(!certify(&s, &req(AmplitudeRule::Unity, None, None)).passed);
        assert!(!certify(&s, &req(AmplitudeRule::Free, None, Some(4))).passed);
        assert!(certify(&s, &req(AmplitudeRule::Free, None, Some(3))).passed);
        let grid = |step, on_grid, max_duration| GridRule {
            step,
            on_grid,
            max_duration,
        };
        let free = AmplitudeRule::Free;
        assert!(certify(&s, &req(free, Some(grid(0.25, true, 1.0)), None)).passed);
        assert!(!certify(&s, &req(free, Some(grid(0.3, true, 2.0)), None)).passed);
        assert!(certify(&s, &req(free, Some(grid(0.3, false, 2.0)), None)).passed);
        assert!(!certify(&s, &req(free, Some(grid(0.25, true, 0.9)), None)).passed);
    }

    #[test]
    fn band_worst_point_is_found_between_damping_samples() {
        // A shaper with zeros at the model frequency at damping 0 and 0.3 has
        // V(1, zeta) = 0 at both samples of a band sampled only at its ends, and
        // a peak in between. The certificate must find that peak: compare with
        // brute force over 301 dampings and 201 ratios.
        let spec = Spec::new(Mode::hertz(1.0)).with_curve(
            CurveSpec::derivatives(0).with_zero(ZeroSpec::ratio(1.0).with_damping(0.3)),
        );
        let shaper = crate::design(&spec).unwrap().shaper_in_periods();
        let band = BandRequirement {
            mode_ratio: 1.0,
            low: 0.99,
            high: 1.01,
            dampings: vec![0.0, 0.3],
            limit: 0.5,
        };
        let check = check_band(&shaper, &band);
        let (mut brute, mut at) = (0.0, 0.0);
        for i in 0..=300 {
            let z = 0.3 * i as f64 / 300.0;
            for (_, v) in Curve::new(&shaper, 2.0 * PI, z).sample(0.99, 1.01, 201) {
                if v > brute {
                    (brute, at) = (v, z);
                }
            }
        }
        assert!(at > 0.05 && at < 0.25, "brute-force peak at damping {at}");
        assert!(check.worst_value >= brute - 1e-12, "{check:?} vs {brute}");
        assert!(
            check.worst_damping > 0.0 && check.worst_damping < 0.3,
            "{check:?}"
        );
    }
}
