//! The certificate: an independent check of a shaper against what its spec asks.
//!
//! Certification never trusts a solver: it evaluates the sensitivity curve
//! densely (at least [`BAND_SAMPLES`] points per band and damping sample),
//! refines every local maximum by Brent's method, and evaluates every pinned
//! residual directly. The pass rule (docs/mathematics.md):
//!
//! - every band: max V <= limit + 1e-9 at every damping sample;
//! - a `[curve]` with a limit: max V <= limit + 1e-9 between the outermost
//!   designed zeros of the spec's own exact design;
//! - every pinned residual `|d^j Q / dw^j|` <= 1e-9 (times in reference periods).
//!
//! What to check is described by [`Requirements`], which the compiler derives
//! from a spec; this module knows nothing of spec files.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::sensitivity::{self, Curve, Extremum, ExtremumKind, Insensitivity, LIMIT_SLACK};
use crate::shaper::Shaper;

/// Largest accepted pinned residual or derivative.
pub const PINNED_TOLERANCE: f64 = 1e-9;
/// Dense evaluation points per band and damping sample (refined maxima come on top).
pub const BAND_SAMPLES: usize = 2001;

/// What a shaper must satisfy; every frequency is a ratio to the reference mode
/// unless stated otherwise, and the shaper is given in reference periods.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Requirements {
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
}

/// The region of a `[curve]` where V may not exceed its limit.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveRegion {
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
pub struct Pinned {
    /// Normalised frequency (to the reference mode).
    pub ratio: f64,
    /// Damping ratio of the condition.
    pub damping: f64,
    /// Derivative order (0: the residual itself).
    pub order: u32,
}

/// A tolerance band to certify: the same region the band solver works on
/// (mode, edges as ratios to that mode, damping samples, limit).
pub type BandRequirement = crate::model::band::BandRegion;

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
    /// Measured humps of the reference curve (designed humps, or all humps in
    /// the scanned range when there is no design).
    pub humps: Vec<Feature>,
    /// Measured zeros and dips of the reference curve.
    pub zeros: Vec<Feature>,
    /// The curve region checks: edges and worst point of each.
    #[serde(default)]
    pub curve: Vec<CurveCheck>,
    /// Pinned residuals and derivatives.
    pub pinned: Vec<PinnedCheck>,
    /// Band checks.
    pub bands: Vec<BandCheck>,
    /// I(limit) of the reference curve.
    pub insensitivity: Insensitivity,
    /// Duration in reference periods.
    pub duration_periods: f64,
    /// Human-readable reasons for failure (empty when passed).
    pub failures: Vec<String>,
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

/// Ratio range scanned for features when there is no designed region.
const FEATURE_SCAN: (f64, f64) = (0.05, 2.5);

/// Checks `shaper` (times in reference periods) against `req`.
pub fn certify(shaper: &Shaper, req: &Requirements) -> Certificate {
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
        let located = shaped.humps(region.low, region.high);
        let (worst_ratio, worst_value) = shaped.max_among(region.low, region.high, &located);
        note(
            worst_value - region.limit - LIMIT_SLACK,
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
                && check.worst_value <= region.limit + LIMIT_SLACK
        })
        .map_or((1.0, 1.0), |(region, _)| (region.low, region.high));
    if req.curve.is_empty() {
        for e in reference.extrema(FEATURE_SCAN.0, FEATURE_SCAN.1) {
            let f = Feature {
                ratio: e.ratio,
                value: e.value,
            };
            match e.kind {
                ExtremumKind::Hump => humps.push(f),
                ExtremumKind::Dip => zeros.push(f),
            }
        }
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
            -b.margin - LIMIT_SLACK,
            format!(
                "band [{}, {}]: V reaches {:.6} at ratio {:.6}, damping {}, above its limit {}",
                b.ratio[0], b.ratio[1], b.worst_value, b.worst_ratio, b.worst_damping, b.limit
            ),
            &mut failures,
        );
    }

    Certificate {
        passed: failures.is_empty(),
        max_excess,
        humps,
        zeros,
        curve,
        pinned,
        bands,
        insensitivity: reference.insensitivity_beyond(req.insensitivity_limit, known),
        duration_periods: shaper.duration(),
        failures,
    }
}

/// Certificates of many shapers against the same requirements: in parallel
/// (rayon, in the current thread pool), in the order given, each exactly what
/// [`certify`] returns for that shaper.
pub fn certify_all(shapers: &[Shaper], req: &Requirements) -> Vec<Certificate> {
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
pub fn worst_between_dampings(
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
pub fn check_band(shaper: &Shaper, band: &BandRequirement) -> BandCheck {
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

    #[test]
    fn band_worst_point_is_found_between_damping_samples() {
        // A shaper with zeros at the model frequency at damping 0 and 0.3 has
        // V(1, zeta) = 0 at both samples of a band sampled only at its ends, and
        // a peak in between. The certificate must find that peak: compare with
        // brute force over 301 dampings and 201 ratios.
        let spec = Spec::new(Mode::new(1.0, 0.0)).with_curve(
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
