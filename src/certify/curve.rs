//! The `[curve]` rule, measured on the shaper under test: the certificate's
//! own scan of the curve finds the spec's humps at the limit, the zeros
//! between them and around them, and nothing above the limit between the
//! outermost zeros (docs/mathematics.md, "The certificate").
//!
//! The scan covers the insensitivity interval of the limit: the contiguous
//! range around the mode's frequency where V stays at or below
//! `limit (1 + 1e-9)`. Every feature of the rule lies in it (V <= limit
//! between the outermost zeros is part of the rule), so humps and zeros are
//! looked for there: its local maxima within a relative 1e-9 of the limit
//! are the humps at the limit, its local minima with V <= [`ZERO_TOLERANCE`]
//! the zeros.

use std::f64::consts::PI;

use super::certificate::{CurveCheck, Feature, ZERO_TOLERANCE};
use super::region::{self, Region, Verdict};
use super::requirements::{CurveRequirement, Heights};
use crate::sensitivity::{limit_threshold, Curve, ExtremumKind, Insensitivity, LIMIT_SLACK};
use crate::shaper::Shaper;
use crate::spec::AtModel;

/// Largest distance (ratio) of a hump from the model frequency for it to
/// count as the hump at the model.
pub(super) const AT_MODEL: f64 = 1e-6;

/// What the curve rule found.
pub(crate) struct CurveOutcome {
    /// The summary for the certificate.
    pub check: CurveCheck,
    /// The humps at the limit.
    pub humps: Vec<Feature>,
    /// The zeros in the scanned interval.
    pub zeros: Vec<Feature>,
    /// The scanned interval: I(limit) of this curve.
    pub insensitivity: Insensitivity,
    /// Failures: excess and message.
    pub failures: Vec<(f64, String)>,
}

/// Holds `shaper` (times in reference periods) to one curve requirement.
pub(crate) fn check_curve(shaper: &Shaper, req: &CurveRequirement) -> CurveOutcome {
    let curve = Curve::new(shaper, 2.0 * PI * req.mode_ratio, req.damping);
    let limit = req.limit;
    let ins = curve.insensitivity(limit);
    let mut failures = Vec::new();
    let (lo, hi) = (ins.low, ins.high);
    if ins.width <= 0.0 {
        let v = curve.value(1.0);
        failures.push((
            v - limit_threshold(limit),
            format!(
                "V is {v:.6} at the mode's frequency (ratio {}), above the curve's limit {limit}",
                crate::spec::number(req.mode_ratio)
            ),
        ));
    }
    let extrema = if ins.width > 0.0 {
        curve.extrema(lo, hi)
    } else {
        Vec::new()
    };
    let floor = limit * (1.0 - LIMIT_SLACK);
    let at_limit = |v: f64| v >= floor;
    let humps: Vec<Feature> = extrema
        .iter()
        .filter(|e| {
            e.kind == ExtremumKind::Hump && (req.heights == Heights::AtMost || at_limit(e.value))
        })
        .map(|e| Feature {
            ratio: e.ratio,
            value: e.value,
        })
        .collect();
    let zeros: Vec<Feature> = extrema
        .iter()
        .filter(|e| e.kind == ExtremumKind::Dip && e.value <= ZERO_TOLERANCE)
        .map(|e| Feature {
            ratio: e.ratio,
            value: e.value,
        })
        .collect();
    let side = |r: f64| {
        if r < 1.0 - AT_MODEL {
            std::cmp::Ordering::Less
        } else if r > 1.0 + AT_MODEL {
            std::cmp::Ordering::Greater
        } else {
            std::cmp::Ordering::Equal
        }
    };
    let count = |list: &[Feature], o| list.iter().filter(|f| side(f.ratio) == o).count() as u32;
    let (zeros_below, zeros_above) = req.zeros_around();
    let what = match req.heights {
        Heights::AtLimit => format!("humps at the limit {limit}"),
        Heights::AtMost => "zeros".to_string(),
    };
    if ins.width > 0.0 {
        match req.heights {
            Heights::AtLimit => {
                let at_model = u32::from(req.at_model == AtModel::Hump);
                let sides = [
                    std::cmp::Ordering::Less,
                    std::cmp::Ordering::Equal,
                    std::cmp::Ordering::Greater,
                ];
                let want = [req.below, at_model, req.above];
                let got = sides.map(|o| count(&humps, o));
                if got != want {
                    // How far the spec's humps are from the limit: on each
                    // side that misses some, the hump there nearest to the
                    // limit, looked for beyond the interval too (a hump just
                    // above the limit ends the interval before it).
                    let wider =
                        curve.extrema((lo - 0.5 * ins.width).max(1e-6), hi + 0.5 * ins.width);
                    let excess = sides
                        .iter()
                        .zip(got.iter().zip(&want))
                        .filter(|(_, (g, w))| g != w)
                        .map(|(&o, _)| match o {
                            std::cmp::Ordering::Equal => (curve.value(1.0) - limit).abs(),
                            _ => nearest(&wider, o, limit, side),
                        })
                        .fold(0.0, f64::max);
                    let maxima: Vec<String> = extrema
                        .iter()
                        .filter(|e| e.kind == ExtremumKind::Hump)
                        .map(|e| format!("{:.6} (V = {:.6})", e.ratio, e.value))
                        .collect();
                    failures.push((
                        excess,
                        format!(
                            "the scan of ratios {lo:.6} to {hi:.6} (where V <= {limit}) finds {}/{}/{} humps at the limit below/at/above the mode's frequency, the spec asks for {}/{}/{} (local maxima there: {})",
                            got[0],
                            got[1],
                            got[2],
                            want[0],
                            want[1],
                            want[2],
                            if maxima.is_empty() { "none".to_string() } else { maxima.join(", ") }
                        ),
                    ));
                }
                if let Some(gap) = uninterleaved(&humps, &zeros) {
                    failures.push((limit * LIMIT_SLACK, gap));
                }
            }
            Heights::AtMost => {
                for (order, name, want) in [
                    (std::cmp::Ordering::Less, "below", zeros_below),
                    (std::cmp::Ordering::Greater, "above", zeros_above),
                ] {
                    let got = count(&zeros, order);
                    if got < want {
                        failures.push((
                            ZERO_TOLERANCE,
                            format!(
                                "the scan of ratios {lo:.6} to {hi:.6} finds {got} {what} {name} the mode's frequency, the spec's curve has {want}"
                            ),
                        ));
                    }
                }
            }
        }
        if req.at_model == AtModel::Hump {
            let v = curve.value(1.0);
            if (v - limit).abs() > LIMIT_SLACK * limit {
                failures.push((
                    (v - limit).abs().max(limit * LIMIT_SLACK),
                    format!(
                        "V is {v:.10} at the mode's frequency, not the limit {limit} of the hump there"
                    ),
                ));
            }
        }
    }
    // Between the outermost zeros V stays within the limit: proven by the
    // band bound on that interval (the scan found the interval; the bound
    // shows nothing rises above the limit between its evaluation points).
    // Without two zeros there is no such interval (the counts say why), and
    // the worst point of the scanned interval is reported.
    let (worst_ratio, worst_value, bound, region) = match (zeros.first(), zeros.last()) {
        (Some(a), Some(b)) if a.ratio < b.ratio => {
            let (z_lo, z_hi) = (a.ratio, b.ratio);
            let threshold = limit_threshold(limit);
            let proven = region::search(
                shaper,
                &Region {
                    mode_ratio: req.mode_ratio,
                    ratio: [z_lo, z_hi],
                    damping: [req.damping, req.damping],
                },
                threshold,
                &|| false,
            );
            let (worst_ratio, _, worst_value) = proven.worst;
            let bound = match proven.verdict {
                Verdict::Cleared { bound } => Some(bound),
                Verdict::Exceeded => {
                    failures.push((
                        worst_value - threshold,
                        format!(
                            "V reaches {worst_value:.6} at ratio {worst_ratio:.6}, above the limit {limit}, between the outermost zeros {z_lo:.6} and {z_hi:.6}"
                        ),
                    ));
                    None
                }
                // Stopped never comes: this search has no `stop`.
                Verdict::Unresolved | Verdict::Stopped => {
                    failures.push((
                        limit * LIMIT_SLACK,
                        format!(
                            "V reaches {worst_value:.6} at ratio {worst_ratio:.6} and the bound between evaluation points cannot show it stays below the limit {limit} between the outermost zeros"
                        ),
                    ));
                    None
                }
            };
            (worst_ratio, worst_value, bound, [z_lo, z_hi])
        }
        _ => {
            let located: Vec<_> = extrema
                .iter()
                .copied()
                .filter(|e| e.kind == ExtremumKind::Hump)
                .collect();
            let (r, v) = curve.max_among(lo, hi, &located);
            (r, v, None, [lo, hi])
        }
    };
    CurveOutcome {
        check: CurveCheck {
            mode_ratio: req.mode_ratio,
            damping: req.damping,
            region,
            limit,
            worst_ratio,
            worst_value,
            bound,
        },
        humps,
        zeros,
        insensitivity: ins,
        failures,
    }
}

/// The distance from the limit of the hump on one side nearest to it (the
/// whole limit when that side has none).
fn nearest(
    extrema: &[crate::sensitivity::Extremum],
    order: std::cmp::Ordering,
    limit: f64,
    side: impl Fn(f64) -> std::cmp::Ordering,
) -> f64 {
    extrema
        .iter()
        .filter(|e| e.kind == ExtremumKind::Hump && side(e.ratio) == order)
        .map(|e| (e.value - limit).abs())
        .fold(limit, f64::min)
        .max(limit * LIMIT_SLACK)
}

/// Why the humps are not interleaved with zeros (a zero below the first,
/// between each two and above the last), if they are not.
fn uninterleaved(humps: &[Feature], zeros: &[Feature]) -> Option<String> {
    let zero_between = |a: f64, b: f64| zeros.iter().any(|z| z.ratio > a && z.ratio < b);
    let (first, last) = (humps.first()?, humps.last()?);
    if !zero_between(f64::NEG_INFINITY, first.ratio) {
        return Some(format!(
            "no zero (V <= {ZERO_TOLERANCE:e}) below the hump at ratio {:.6}",
            first.ratio
        ));
    }
    if !zero_between(last.ratio, f64::INFINITY) {
        return Some(format!(
            "no zero (V <= {ZERO_TOLERANCE:e}) above the hump at ratio {:.6}",
            last.ratio
        ));
    }
    humps.windows(2).find_map(|w| {
        (!zero_between(w[0].ratio, w[1].ratio)).then(|| {
            format!(
                "no zero (V <= {ZERO_TOLERANCE:e}) between the humps at ratios {:.6} and {:.6}",
                w[0].ratio, w[1].ratio
            )
        })
    })
}
