//! The spec's rules on the shaper itself: amplitudes, sample grid,
//! durations, impulse count.

use super::certificate::{RuleCheck, AMPLITUDE_SLACK, GRID_SLACK};
use super::requirements::{AmplitudeRule, Requirements};
use crate::shaper::Shaper;
use crate::spec::number;

/// A rule's check, and its excess and message when it is violated.
pub(super) type Checked = (RuleCheck, Option<(f64, String)>);

/// Every rule `req` states, checked on `shaper` (times in reference periods).
pub(super) fn shaper_rules(shaper: &Shaper, req: &Requirements) -> Vec<Checked> {
    let mut out = Vec::new();
    let mut push = |rule: &str, requirement: String, violation: Option<(f64, String)>| {
        let check = RuleCheck {
            rule: rule.into(),
            requirement,
            passed: violation.is_none(),
        };
        out.push((check, violation));
    };
    push(
        "amplitudes",
        req.amplitudes.describe(),
        amplitude_violation(req.amplitudes, shaper),
    );
    if let Some(step) = req.sample_step {
        let off = shaper
            .times()
            .iter()
            .map(|t| ((t / step).round() - t / step).abs())
            .fold(0.0, f64::max);
        push(
            "grid",
            format!("every time a multiple of {} periods", number(step)),
            (off > GRID_SLACK).then(|| {
                (
                    off * step,
                    format!(
                        "an impulse lies {off:.3e} steps off the sample grid of {} periods",
                        number(step)
                    ),
                )
            }),
        );
    }
    let d = shaper.duration();
    for (rule, longest, what) in [
        ("max_duration", req.max_duration, "the grid's max_duration"),
        ("duration", req.fixed_duration, "the objective's duration"),
    ] {
        if let Some(longest) = longest {
            push(
                rule,
                format!("at most {} periods", number(longest)),
                (d > longest * (1.0 + GRID_SLACK)).then(|| {
                    (
                        d - longest,
                        format!(
                            "the shaper lasts {d:.6} periods, longer than {what} of {} periods",
                            number(longest)
                        ),
                    )
                }),
            );
        }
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
                rule.describe()
            ),
        ))
    };
    let outside =
        |a: f64, lo: f64, hi: f64| !(a >= lo - AMPLITUDE_SLACK && a <= hi + AMPLITUDE_SLACK);
    match rule {
        AmplitudeRule::Free => amps
            .iter()
            .position(|a| !a.is_finite())
            .and_then(|k| bad("amplitude", k, amps[k], f64::INFINITY)),
        AmplitudeRule::Positive => amps
            .iter()
            .position(|&a| outside(a, 0.0, f64::INFINITY))
            .and_then(|k| bad("amplitude", k, amps[k], -amps[k])),
        AmplitudeRule::Bounded { min, max } => amps
            .iter()
            .position(|&a| outside(a, min, max))
            .and_then(|k| {
                let a = amps[k];
                bad("amplitude", k, a, (min - a).max(a - max))
            }),
        AmplitudeRule::PartialSums => {
            let mut partial = 0.0;
            for (k, a) in amps.iter().enumerate() {
                partial += a;
                if outside(partial, 0.0, 1.0) {
                    return bad("partial sum", k, partial, (-partial).max(partial - 1.0));
                }
            }
            None
        }
        AmplitudeRule::Alternating => amps.iter().enumerate().find_map(|(k, &a)| {
            let want = if k % 2 == 0 { 1.0 } else { -1.0 };
            outside(a, want, want).then(|| bad("amplitude", k, a, (a - want).abs()))?
        }),
        AmplitudeRule::UnitMagnitude => amps
            .iter()
            .position(|&a| outside(a.abs(), 1.0, 1.0))
            .and_then(|k| bad("amplitude", k, amps[k], (amps[k].abs() - 1.0).abs())),
    }
}
