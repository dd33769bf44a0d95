//! Mainline Klipper's own design space: every family with its frequency,
//! damping ratio and arguments (`mzv(n, t)` for n = 3 to 10, `ei(v_tol)`)
//! tuned for the measured spectrum.
//!
//! For each family (and each `n`), the reference score is minimised subject
//! to the dominance rule against the fixed pick: vibrations and `V_c` at
//! most the fixed pick's (plus most of the rule's 0.05-point slack),
//! smoothing at most the fixed pick's, and `V_c` or smoothing 10 % lower.
//! The constraints enter as an exact penalty, large enough that a point
//! that breaks one never beats one that keeps them all.
//!
//! **Coarse scan.** For a shape (family, damping ratio, argument) the
//! smoothing falls with the frequency `f` as `p / f + q / f^2`, so the
//! frequency at which it equals the fixed pick's has a closed form; the
//! scan covers 1 to 1.8 times that frequency in 4 % steps, for damping
//! ratios 0.05, 0.1 and 0.2 and arguments on a grid (`t` every 0.35 periods, four
//! `v_tol`). **Local search.** Each variant's best scanned point starts
//! Nelder-Mead over (log frequency, damping ratio, argument) inside the
//! firmware's ranges. The results are rounded to what is written
//! ([`FREQUENCY_DECIMALS`], [`ARGUMENT_DECIMALS`]) and measured again:
//! every number reported is of the shaper the firmware builds from the
//! written text.

use crate::firmware::klipper::{written, FixedFamily, MainlineType, ARGUMENT_DECIMALS};
use crate::firmware::limits::{MAINLINE_MAX_IMPULSES, MZV_MIN_IMPULSES};
use crate::search::nelder_mead;
use crate::shaper::Shaper;
use crate::solve::Control;
use crate::tune::firmware::FREQUENCY_DECIMALS;
use crate::tune::measures::{
    smoothing, Clock, Measures, Scorer, SCORING_ACCEL, SQUARE_CORNER_VELOCITY,
};
use crate::tune::result::{MIN_IMPROVEMENT, VIBRATION_SLACK};
use crate::tune::scan::score;

/// Share of the rule's vibration slack the search may use (the rest keeps
/// the written, rounded shaper inside the rule).
const SLACK_SHARE: f64 = 0.6;
/// Relative margin inside the smoothing bound and the 10 % gain, which
/// rounding to the written text must not undo.
const MARGIN: f64 = 1e-3;
/// Weight of a relative constraint violation against the relative score.
const PENALTY: f64 = 100.0;
/// Damping ratios of the coarse scan.
const SCAN_DAMPINGS: [f64; 3] = [0.05, 0.1, 0.2];
/// Step of `t` in the coarse scan, damped periods.
const SCAN_T_STEP: f64 = 0.35;
/// `v_tol` values of the coarse scan.
const SCAN_V_TOL: [f64; 4] = [0.02, 0.05, 0.08, 0.12];
/// The coarse scan's frequencies span this factor above the frequency at
/// which a shape's smoothing is the fixed pick's.
const SCAN_SPAN: f64 = 1.8;
/// Relative step of the scanned frequencies.
const SCAN_STEP: f64 = 0.04;
/// Range of the tuned damping ratio (each family's maximum caps it).
const DAMPING_RANGE: (f64, f64) = (0.01, 0.3);
/// Range of `v_tol` (mainline does not bound it; the fit is made near 0.05).
const V_TOL_RANGE: (f64, f64) = (0.01, 0.2);
/// Smallest `t` tried, damped periods.
const MIN_T: f64 = 0.25;
/// Range of shaper frequencies, Hz.
const FREQUENCY_RANGE: (f64, f64) = (5.0, 200.0);
/// Nelder-Mead iterations per variant.
const ITERATIONS: u64 = 80;

/// One family (and impulse count) of mainline's design space.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Variant {
    /// A family without arguments: (log f, damping).
    Named(FixedFamily),
    /// `mzv(n, t)`: (log f, damping, t).
    Mzv(usize),
    /// `ei(v_tol)`: (log f, damping, v_tol).
    Ei,
}

impl Variant {
    fn all() -> Vec<Variant> {
        let mut v: Vec<Variant> = [
            FixedFamily::Zv,
            FixedFamily::Zvd,
            FixedFamily::TwoHumpEi,
            FixedFamily::ThreeHumpEi,
        ]
        .into_iter()
        .map(Variant::Named)
        .collect();
        v.extend((MZV_MIN_IMPULSES..=MAINLINE_MAX_IMPULSES).map(Variant::Mzv));
        v.push(Variant::Ei);
        v
    }

    fn family(self) -> FixedFamily {
        match self {
            Variant::Named(f) => f,
            Variant::Mzv(_) => FixedFamily::Mzv,
            Variant::Ei => FixedFamily::Ei,
        }
    }

    fn max_damping(self) -> f64 {
        self.family().max_damping().min(DAMPING_RANGE.1)
    }

    /// The argument's range (`None` for a family without one).
    fn argument_range(self) -> Option<(f64, f64)> {
        match self {
            Variant::Named(_) => None,
            // Below (n - 1) / 2 with room for the firmware's 1e-7 and rounding.
            Variant::Mzv(n) => Some((MIN_T, 0.5 * (n as f64 - 1.0) - 0.002)),
            Variant::Ei => Some(V_TOL_RANGE),
        }
    }

    fn shaper_type(self, argument: f64) -> MainlineType {
        match self {
            Variant::Named(family) => MainlineType::Named { family },
            Variant::Mzv(n) => MainlineType::Mzv { n, t: argument },
            Variant::Ei => MainlineType::Ei { v_tol: argument },
        }
    }

    /// The coarse scan's arguments.
    fn scan_arguments(self) -> Vec<f64> {
        match self.argument_range() {
            None => vec![0.0],
            Some(_) if self == Variant::Ei => SCAN_V_TOL.to_vec(),
            Some((lo, hi)) => {
                let steps = ((hi - lo) / SCAN_T_STEP).floor() as usize;
                (0..=steps).map(|k| lo + k as f64 * SCAN_T_STEP).collect()
            }
        }
    }
}

/// A tuned mainline type.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Tuned {
    /// The type, its arguments as written.
    pub shaper_type: MainlineType,
    /// Shaper frequency as written, Hz.
    pub frequency_hz: f64,
    /// Damping ratio as written.
    pub damping: f64,
    /// The shaper the firmware builds from those (seconds, unit sum).
    pub shaper: Shaper,
    /// Its measures.
    pub measures: Measures,
}

/// The fixed pick's measures and what the penalty compares with them.
struct Target {
    fixed: Measures,
    fixed_score: f64,
}

impl Target {
    fn new(fixed: &Measures) -> Self {
        Self {
            fixed: *fixed,
            fixed_score: score(fixed.smoothing_mm, fixed.vibrations).max(f64::MIN_POSITIVE),
        }
    }

    /// Relative violation of the vibration and smoothing bounds (without
    /// the 10 % rule), from the reference vibrations alone where `V_c` is
    /// not known.
    fn violation(&self, vibrations: f64, centroid: Option<f64>, smoothing_mm: f64) -> f64 {
        let slack = SLACK_SHARE * VIBRATION_SLACK;
        let scale = |x: f64| x.max(0.01);
        let f = &self.fixed;
        let mut v = (vibrations - f.vibrations - slack).max(0.0) / scale(f.vibrations)
            + (smoothing_mm / f.smoothing_mm - 1.0 + MARGIN).max(0.0);
        if let Some(c) = centroid {
            v += (c - f.vibrations_centroid - slack).max(0.0) / scale(f.vibrations_centroid);
            // 10 % better in V_c or in smoothing.
            let gain = (c / ((1.0 - MIN_IMPROVEMENT) * f.vibrations_centroid) - 1.0)
                .min(smoothing_mm / ((1.0 - MIN_IMPROVEMENT) * f.smoothing_mm) - 1.0)
                + MARGIN;
            v += gain.max(0.0);
        }
        v
    }

    /// The penalised objective of `shaper`: the relative score plus the
    /// weighted violation.
    fn objective(&self, scorer: &Scorer, shaper: &Shaper) -> f64 {
        let vib = scorer.remaining(shaper, Clock::LastImpulse);
        let s = smoothing(shaper, SCORING_ACCEL, SQUARE_CORNER_VELOCITY);
        let partial = self.violation(vib, None, s);
        // V_c costs as much as V again: skip it where the point is far out.
        let centroid = (partial < 1.0).then(|| scorer.remaining(shaper, Clock::Centroid));
        let violation = match centroid {
            Some(c) => self.violation(vib, Some(c), s),
            None => partial + 1.0,
        };
        score(s, vib) / self.fixed_score + PENALTY * violation
    }
}

/// The parameters of a point: frequency, damping ratio, argument.
fn decode(variant: Variant, x: &[f64]) -> Option<(MainlineType, f64, f64)> {
    let f = x[0].exp();
    let zeta = x[1];
    let inside = |v: f64, (lo, hi): (f64, f64)| v >= lo && v <= hi;
    if !inside(f, FREQUENCY_RANGE) || !inside(zeta, (DAMPING_RANGE.0, variant.max_damping())) {
        return None;
    }
    let argument = match variant.argument_range() {
        None => 0.0,
        Some(range) => Some(x[2]).filter(|&a| inside(a, range))?,
    };
    Some((variant.shaper_type(argument), f, zeta))
}

/// The frequency at which `shape` (the shaper at 1 Hz) has smoothing
/// `target` mm, by bisection: smoothing falls with the frequency (as
/// `p / f + q / f^2`).
fn frequency_for_smoothing(shape: &Shaper, target: f64) -> f64 {
    let at = |f: f64| {
        shape.time_scaled(1.0 / f).map_or(f64::INFINITY, |s| {
            smoothing(&s, SCORING_ACCEL, SQUARE_CORNER_VELOCITY)
        })
    };
    let (mut lo, mut hi) = (0.1f64, 1000.0f64);
    for _ in 0..50 {
        let mid = (lo * hi).sqrt();
        if at(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// Every family's tuned type against the fixed pick's measures `fixed`:
/// the results of least penalised objective, one per variant, rounded and
/// measured again; `None` once `control` says to stop.
pub(crate) fn search(
    scorer: &Scorer,
    fixed: &Measures,
    control: &Control<'_>,
) -> Option<Vec<Tuned>> {
    let target = Target::new(fixed);
    let variants = Variant::all();
    let starts = control.parallel(&variants, |&variant| {
        let mut best: Option<(f64, Vec<f64>)> = None;
        for &zeta in SCAN_DAMPINGS
            .iter()
            .filter(|&&z| z <= variant.max_damping())
        {
            for &argument in &variant.scan_arguments() {
                let Ok(shape) = variant.shaper_type(argument).shaper(1.0, zeta) else {
                    continue;
                };
                let f0 = frequency_for_smoothing(&shape, fixed.smoothing_mm);
                let steps = (SCAN_SPAN.ln() / SCAN_STEP).ceil() as usize;
                for k in 0..=steps {
                    let f = f0 * (SCAN_STEP * k as f64).exp();
                    if !(FREQUENCY_RANGE.0..=FREQUENCY_RANGE.1).contains(&f) {
                        continue;
                    }
                    let Ok(shaper) = shape.time_scaled(1.0 / f) else {
                        continue;
                    };
                    let value = target.objective(scorer, &shaper);
                    if best.as_ref().is_none_or(|b| value < b.0) {
                        best = Some((value, vec![f.ln(), zeta, argument]));
                    }
                }
            }
        }
        best
    })?;
    let mut jobs: Vec<(Variant, f64, Vec<f64>)> = variants
        .iter()
        .zip(starts)
        .filter_map(|(&v, s)| s.map(|(value, x)| (v, value, x)))
        .collect();
    // The most promising first, so that the pool starts on them.
    jobs.sort_by(|a, b| a.1.total_cmp(&b.1));
    let refined = control.parallel(&jobs, |(variant, _, start)| {
        let dims = if variant.argument_range().is_some() {
            3
        } else {
            2
        };
        let value = |x: &[f64]| {
            decode(*variant, x)
                .and_then(|(t, f, z)| t.shaper(f, z).ok())
                .map_or(f64::INFINITY, |s| target.objective(scorer, &s))
        };
        let step = [0.02, 0.02, if *variant == Variant::Ei { 0.01 } else { 0.1 }];
        let (x, _) = nelder_mead(value, &start[..dims], &step[..dims], 1e-9, ITERATIONS);
        let (shaper_type, f, zeta) = decode(*variant, &x)?;
        let shaper_type = match shaper_type {
            MainlineType::Mzv { n, t } => MainlineType::Mzv { n, t: written(t) },
            MainlineType::Ei { v_tol } => MainlineType::Ei {
                v_tol: written(v_tol),
            },
            named => named,
        };
        let frequency_hz = round(f, FREQUENCY_DECIMALS);
        let damping = round(zeta, ARGUMENT_DECIMALS);
        let shaper = shaper_type.shaper(frequency_hz, damping).ok()?;
        let measures = scorer.measure(&shaper).ok()?;
        Some(Tuned {
            shaper_type,
            frequency_hz,
            damping,
            shaper,
            measures,
        })
    })?;
    Some(refined.into_iter().flatten().collect())
}

/// `x` rounded to `decimals` places.
pub(crate) fn round(x: f64, decimals: usize) -> f64 {
    let scale = 10f64.powi(decimals as i32);
    (x * scale).round() / scale
}
