//! The certificate: an independent check of a shaper against what its spec asks.
//!
//! Certification never trusts a solver. What it checks comes from the spec
//! alone (`Requirements`, built by the crate's `requirements` function from
//! a validated spec; the compiler builds the solvers' models from the same
//! value), and what it measures comes from the shaper alone. The pass rule
//! (docs/mathematics.md, "The certificate"):
//!
//! - every band: V <= limit (1 + 1e-9) everywhere in its ratio x damping
//!   region, proven between evaluation points by a curvature bound
//!   (`region.rs`), not sampled;
//! - a `[curve]` with a limit: the certificate's own scan of the shaper's
//!   curve finds exactly the spec's humps at the limit (below, at and above
//!   the model frequency), within a relative 1e-9, zeros interleaved with
//!   them, and V <= limit (1 + 1e-9) between the outermost zeros
//!   (`curve.rs`);
//! - every pinned residual `|d^j Q / dw^j|` <= 1e-9 (absolute; times in
//!   reference periods);
//! - the spec's amplitude rule, sample grid, `max_duration`, fixed
//!   duration and impulse count (`rules.rs`).
//!
//! Limits below 1e-6 are refused before any design: the slack is
//! relative, but solvers and the pinned tolerance resolve no finer.
//!
//! The shaper is a `PeriodShaper`: times in reference periods, a type of
//! its own, so that a shaper in seconds cannot be held to a spec as if it
//! were in periods. Hold a shaper from elsewhere to a spec with
//! [`crate::certify_shaper`].

mod certificate;
mod curve;
pub(crate) mod region;
mod requirements;
mod rules;

use std::f64::consts::PI;

pub use certificate::*;

#[cfg(test)]
use requirements::Pinned;
pub(crate) use requirements::{requirements, AmplitudeRule, BandRequirement, Requirements};
pub(crate) use rules::amplitude_violation;

use crate::sensitivity::{self, limit_threshold, Curve, ExtremumKind};
use crate::shaper::{Shaper, ShaperError};

pub(crate) use crate::sensitivity::MIN_LIMIT;
/// A shaper whose times are in periods of the reference mode: what a
/// certificate holds to a spec. Made from a shaper in seconds with
/// `PeriodShaper::from_seconds` (which needs the reference frequency), or
/// by a solver, whose shapers are dimensionless.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PeriodShaper(Shaper);

impl PeriodShaper {
    /// Converts a shaper in seconds for a reference mode of `frequency` Hz;
    /// one longer than [`MAX_CERTIFIED_PERIODS`] is
    /// [`ShaperError::TooLongToEvaluate`].
    pub(crate) fn from_seconds(shaper: &Shaper, frequency: f64) -> Result<Self, ShaperError> {
        let periods = shaper.in_periods(frequency)?;
        let duration = periods.duration();
        if duration > MAX_CERTIFIED_PERIODS {
            return Err(ShaperError::TooLongToEvaluate {
                periods: duration,
                max: MAX_CERTIFIED_PERIODS,
            });
        }
        Ok(Self(periods))
    }

    /// A solver's shaper, whose times are already in reference periods.
    pub(crate) fn from_periods(shaper: Shaper) -> Self {
        Self(shaper)
    }

    /// The shaper (times in reference periods).
    pub(crate) fn shaper(&self) -> &Shaper {
        &self.0
    }

    /// The same shaper in seconds for a reference mode of `frequency` Hz.
    pub(crate) fn in_seconds(&self, frequency: f64) -> Result<Shaper, ShaperError> {
        self.0.in_seconds(frequency)
    }
}

/// Checks `shaper` against `req`.
pub(crate) fn certify(shaper: &PeriodShaper, req: &Requirements) -> Certificate {
    certify_until(shaper, req, &|| false)
        .unwrap_or_else(|Unfinished| unreachable!("a certificate never asked to stop finishes"))
}

/// A certificate given up before it finished: it says nothing about the
/// shaper (neither passed nor failed).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Unfinished;

/// [`certify`] that gives up once `stop` returns true (a deadline or cancel
/// flag): asked as it starts, before each curve check, before each kernel
/// block of the bands' scans and before each cell of the bands' proven
/// bounds, the long parts (minutes for a band out to ratio 1e8). Until it
/// fires the checks are the same, so a finished certificate is the same
/// numbers.
pub(crate) fn certify_until(
    shaper: &PeriodShaper,
    req: &Requirements,
    stop: &dyn Fn() -> bool,
) -> Result<Certificate, Unfinished> {
    if stop() {
        return Err(Unfinished);
    }
    let shaper = shaper.shaper();
    crate::audit::certified(|| (shaper.times(), shaper.amplitudes()));
    let mut failures = Vec::new();
    let mut max_excess: f64 = 0.0;
    let mut note = |excess: f64, message: String, failures: &mut Vec<String>| {
        max_excess = max_excess.max(excess.max(f64::MIN_POSITIVE));
        failures.push(message);
    };

    let mut humps = Vec::new();
    let mut zeros = Vec::new();
    let mut curve = Vec::new();
    let mut insensitivity = None;
    for c in &req.curves {
        if stop() {
            return Err(Unfinished);
        }
        let outcome = curve::check_curve(shaper, c);
        for (excess, message) in outcome.failures {
            note(excess, message, &mut failures);
        }
        if c.mode_ratio == 1.0 && c.damping == req.damping && c.limit == req.insensitivity_limit {
            insensitivity = Some(outcome.insensitivity);
        }
        humps.extend(outcome.humps);
        zeros.extend(outcome.zeros);
        curve.push(outcome.check);
    }
    let reference = Curve::new(shaper, 2.0 * PI, req.damping);
    let mut dips = Vec::new();
    if req.curves.is_empty() {
        // Only what the spec asked for: features inside its bands, and the
        // zeros it pinned; nothing measured outside them.
        for (lo, hi) in band_ranges(&req.bands) {
            for e in reference
                .located_until(lo, hi, None, stop)
                .ok_or(Unfinished)?
            {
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
        if p.value.is_nan() || p.value > PINNED_TOLERANCE {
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
    }

    let bands = req
        .bands
        .iter()
        .map(|b| check_band(shaper, b, stop))
        .collect::<Result<Vec<BandCheck>, Unfinished>>()?;
    for b in &bands {
        let threshold = limit_threshold(b.limit);
        if b.worst_value > threshold {
            note(
                b.worst_value - threshold,
                format!(
                    "band [{}, {}]: V reaches {:.6} at ratio {:.6}, damping {}, above its limit {}",
                    b.ratio[0], b.ratio[1], b.worst_value, b.worst_ratio, b.worst_damping, b.limit
                ),
                &mut failures,
            );
        } else if b.bound.is_none() {
            note(
                threshold - b.worst_value,
                format!(
                    "band [{}, {}]: V reaches {:.6} at ratio {:.6}, damping {}, and the bound between evaluation points cannot show it stays below the limit {} (the refinement budget ran out)",
                    b.ratio[0], b.ratio[1], b.worst_value, b.worst_ratio, b.worst_damping, b.limit
                ),
                &mut failures,
            );
        }
    }

    let mut rules = Vec::new();
    for (check, violation) in rules::shaper_rules(shaper, req) {
        if let Some((excess, message)) = violation {
            note(excess, message, &mut failures);
        }
        rules.push(check);
    }

    Ok(Certificate {
        passed: failures.is_empty(),
        max_excess: if failures.is_empty() { 0.0 } else { max_excess },
        humps,
        zeros,
        dips,
        curve,
        pinned,
        bands,
        rules,
        insensitivity: insensitivity
            .unwrap_or_else(|| reference.insensitivity(req.insensitivity_limit)),
        duration_periods: shaper.duration(),
        failures,
    })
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

fn derivative_name(order: u32) -> String {
    match order {
        0 => String::new(),
        1 => "'s first derivative".into(),
        2 => "'s second derivative".into(),
        3 => "'s third derivative".into(),
        k => format!("'s derivative of order {k}"),
    }
}

/// The worst point of a band over its whole ratio x damping region, with
/// the proven bound when V stays at or below the limit everywhere
/// ([`Unfinished`] when `stop` ended the search).
pub(crate) fn check_band(
    shaper: &Shaper,
    band: &BandRequirement,
    stop: &dyn Fn() -> bool,
) -> Result<BandCheck, Unfinished> {
    let found = region::search(shaper, &band.region(), limit_threshold(band.limit), stop);
    if found.verdict == region::Verdict::Stopped {
        return Err(Unfinished);
    }
    let (worst_ratio, worst_damping, worst_value) = found.worst;
    Ok(BandCheck {
        ratio: [band.low, band.high],
        worst_ratio,
        worst_damping,
        worst_value,
        limit: band.limit,
        margin: band.limit - worst_value,
        bound: match found.verdict {
            region::Verdict::Cleared { bound } => Some(bound),
            _ => None,
        },
    })
}

impl BandRequirement {
    /// The band's region for the bound.
    pub(crate) fn region(&self) -> region::Region {
        region::Region {
            mode_ratio: self.mode_ratio,
            ratio: [self.low, self.high],
            damping: self.damping,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::{CurveSpec, Mode, Spec, ZeroSpec};
    use approx::{abs_diff_eq, assert_abs_diff_eq};

    /// Requirements with nothing in them but what a test sets.
    fn bare() -> Requirements {
        Requirements {
            damping: 0.0,
            insensitivity_limit: 0.05,
            curves: Vec::new(),
            pinned: Vec::new(),
            bands: Vec::new(),
            amplitudes: AmplitudeRule::Free,
            sample_step: None,
            max_duration: None,
            fixed_duration: None,
            impulses: None,
        }
    }

    fn periods(times: &[f64], amplitudes: &[f64]) -> PeriodShaper {
        PeriodShaper::from_periods(Shaper::from_parts(times, amplitudes).unwrap())
    }

    /// The ZV shaper (0.5 at 0 and at half a period) has V(r) = |cos(pi r / 2)|
    /// undamped, so a narrow band just above ratio 1 has its worst V at the
    /// upper edge, known in closed form.
    fn zv_band(high: f64, limit: f64) -> (Certificate, f64) {
        let zv = periods(&[0.0, 0.5], &[0.5, 0.5]);
        let req = Requirements {
            bands: vec![BandRequirement {
                mode_ratio: 1.0,
                low: 1.0,
                high,
                damping: [0.0, 0.0],
                limit,
            }],
            ..bare()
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
        let s = periods(&[0.0, 0.5, 1.0], &[1.0, 0.5, -0.5]);
        let req = |amplitudes, impulses| Requirements {
            pinned: vec![Pinned {
                ratio: 1.0,
                damping: 0.0,
                order: 0,
            }],
            amplitudes,
            impulses,
            ..bare()
        };
        assert!(certify(&s, &req(AmplitudeRule::Free, None)).passed);
        let c = certify(&s, &req(AmplitudeRule::Positive, None));
        assert!(
            !c.passed && abs_diff_eq!(c.max_excess, 0.5, epsilon = 1e-12),
            "{c:?}"
        );
        let bounded = AmplitudeRule::Bounded {
            min: -0.4,
            max: 1.5,
        };
        let c = certify(&s, &req(bounded, None));
        assert!(
            !c.passed && abs_diff_eq!(c.max_excess, 0.1, epsilon = 1e-12),
            "{c:?}"
        );
        // Partial sums 1, 1.5, 1: above 1; and not +1, -1, +1.
        assert!(!certify(&s, &req(AmplitudeRule::PartialSums, None)).passed);
        assert!(!certify(&s, &req(AmplitudeRule::Alternating, None)).passed);
        assert!(!certify(&s, &req(AmplitudeRule::Free, Some(4))).passed);
        assert!(certify(&s, &req(AmplitudeRule::Free, Some(3))).passed);
        let timed = |sample_step, max_duration, fixed_duration| Requirements {
            sample_step,
            max_duration,
            fixed_duration,
            ..req(AmplitudeRule::Free, None)
        };
        assert!(certify(&s, &timed(Some(0.25), Some(1.0), None)).passed);
        assert!(!certify(&s, &timed(Some(0.3), Some(2.0), None)).passed);
        assert!(certify(&s, &timed(None, Some(2.0), None)).passed);
        assert!(!certify(&s, &timed(Some(0.25), Some(0.9), None)).passed);
        assert!(!certify(&s, &timed(None, None, Some(0.9))).passed);
        assert!(certify(&s, &timed(None, None, Some(1.0))).passed);
        // UM-ZV's +1, -1, +1 meets the curve's unity rule.
        let um = periods(&[0.0, 1.0 / 6.0, 1.0 / 3.0], &[1.0, -1.0, 1.0]);
        assert!(certify(&um, &req(AmplitudeRule::Alternating, None)).passed);
    }

    #[test]
    fn band_worst_point_is_found_between_damping_samples() {
        // A shaper with zeros at the model frequency at damping 0 and 0.3 has
        // V(1, zeta) = 0 at both ends of a damping range, and a peak in
        // between. The certificate must find that peak: compare with brute
        // force over 301 dampings and 201 ratios.
        let spec = Spec::new(Mode::hertz(1.0)).with_curve(
            CurveSpec::derivatives(0).with_zero(ZeroSpec::ratio(1.0).with_damping(0.3)),
        );
        let shaper = crate::design(&spec).unwrap().shaper_in_periods();
        let band = BandRequirement {
            mode_ratio: 1.0,
            low: 0.99,
            high: 1.01,
            damping: [0.0, 0.3],
            limit: 0.5,
        };
        let check = check_band(&shaper, &band, &|| false).unwrap();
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
        // The proven bound lies at or above every brute-force value.
        let bound = check.bound.expect("below the limit 0.5 everywhere");
        assert!(bound >= brute && bound <= limit_threshold(0.5), "{bound}");
    }
}
