//! The amplitude rules of a band solution: checking and conforming a grid
//! solution to positive, bounded or unity amplitudes.

use crate::model::band::BandAmplitudes;
use crate::shaper::Shaper;

/// Grid amplitudes at or below this magnitude are zero impulses.
pub(crate) const ZERO_AMPLITUDE: f64 = 1e-6;

/// Whether `shaper` meets the amplitude rule, as the certificate checks it.
pub(super) fn respects(rule: BandAmplitudes, shaper: &Shaper) -> Result<(), String> {
    match crate::certify::amplitude_violation(rule.rule(), shaper) {
        Some((_, message)) => Err(message),
        None => Ok(()),
    }
}

/// Grid indices of the nonzero amplitudes.
pub(super) fn support(amplitudes: &[f64]) -> Vec<usize> {
    amplitudes
        .iter()
        .enumerate()
        .filter(|(_, a)| a.abs() > ZERO_AMPLITUDE)
        .map(|(k, _)| k)
        .collect()
}

/// A shaper from times (the first at 0) and amplitudes, zeros dropped and
/// the rest renormalised to unit sum.
pub(super) fn shaper_from(
    rule: BandAmplitudes,
    times: &[f64],
    amplitudes: &[f64],
) -> Option<Shaper> {
    let keep: Vec<usize> = support(amplitudes);
    let first = *keep.first()?;
    let t: Vec<f64> = keep.iter().map(|&k| times[k] - times[first]).collect();
    let a: Vec<f64> = keep.iter().map(|&k| amplitudes[k]).collect();
    conform(rule, &t, &a)
}

/// A shaper normalised to unit sum and with the solver's last 1e-9 of
/// infeasibility removed: amplitudes clamped to their bounds (the change of
/// the sum moved to the impulse with the most room), unity partial sums
/// clamped to [0, 1] (the last is 1).
pub(super) fn conform(rule: BandAmplitudes, times: &[f64], amplitudes: &[f64]) -> Option<Shaper> {
    let normalized = Shaper::from_parts(times, amplitudes)
        .ok()?
        .normalized()
        .ok()?;
    let a = normalized.amplitudes();
    let conforming = match rule {
        BandAmplitudes::Free => return Some(normalized),
        BandAmplitudes::Positive => within(&a, 0.0, f64::INFINITY),
        BandAmplitudes::Bounded { min, max } => within(&a, min, max),
        BandAmplitudes::Unity => {
            let last = a.len() - 1;
            let (mut previous, mut partial) = (0.0, 0.0);
            a.iter()
                .enumerate()
                .map(|(k, &x)| {
                    partial += x;
                    let s = if k == last {
                        1.0
                    } else {
                        partial.clamp(0.0, 1.0)
                    };
                    let out = s - previous;
                    previous = s;
                    out
                })
                .collect()
        }
    };
    Shaper::from_parts(times, &conforming).ok()
}

/// Amplitudes summing to 1 clamped to `[min, max]`; the clamping's change of
/// the sum goes to the impulse with the most room, so that the sum stays 1
/// without rescaling.
pub(super) fn within(a: &[f64], min: f64, max: f64) -> Vec<f64> {
    let mut c: Vec<f64> = a.iter().map(|&x| x.clamp(min, max)).collect();
    let deficit = 1.0 - c.iter().sum::<f64>();
    let room = |x: f64| if deficit > 0.0 { max - x } else { x - min };
    if let Some(k) = (0..c.len()).max_by(|&i, &j| room(c[i]).total_cmp(&room(c[j]))) {
        c[k] += deficit;
    }
    c
}
