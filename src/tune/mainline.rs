//! Mainline Klipper's own design space: every family with its frequency,
//! damping ratio and arguments (`mzv(n, t)` for n = 3 to 10, `ei(v_tol)`)
//! tuned for the measured spectrum.
//!
//! For each family (and each `n`), the reference score is minimised subject
//! to the dominance rule against the fixed pick: vibrations and `V_c` at
//! most the fixed pick's (plus the rule's 0.05-point slack),
//! smoothing at most the fixed pick's, and `V_c` or smoothing 10 % lower.
//! The constraints enter as an exact penalty, large enough that a point
//! that breaks one never beats one that keeps them all.
//!
//! **Coarse scan.** For a shape (family, damping ratio, argument) the
//! smoothing falls with the frequency `f` as `p / f + q / f^2`, so the
//! frequency at which it equals the fixed pick's has a closed form; the
//! scan covers 1 to 1.8 times that frequency in 4 % steps, for damping
//! ratios 0.05 to 0.8 (up to the family's maximum) and arguments on a grid
//! (`t` every 0.25 periods, five `v_tol`). **Local search.** Each variant's
//! three best scanned points of different damping ratios start Nelder-Mead
//! over (log frequency, damping ratio, argument) inside the firmware's
//! ranges, the frequency measured from the one at which the smoothing is
//! the fixed pick's (the bound that usually holds the best shapers), so the
//! search moves along that bound. Every point it measures is the shaper the
//! firmware builds from the written text (frequency with
//! [`FREQUENCY_DECIMALS`] decimals, argument and damping ratio with
//! [`ARGUMENT_DECIMALS`](crate::firmware::klipper::ARGUMENT_DECIMALS)), so
//! the search may use the rule's whole slack: every number reported is of
//! that shaper.

use crate::firmware::klipper::{written, written_up, FixedFamily, MainlineType};
use crate::firmware::limits::{MAINLINE_MAX_IMPULSES, MZV_MIN_IMPULSES};
use crate::search::nelder_mead;
use crate::shaper::Shaper;
use crate::solve::Control;
use crate::tune::firmware::FREQUENCY_DECIMALS;
use crate::tune::measures::{Clock, Measures, Scorer};
use crate::tune::result::{MIN_IMPROVEMENT, VIBRATION_SLACK};
use crate::tune::scan::score;

/// Share of the rule's vibration slack the search may use. The search
/// measures the shaper built from the written text, so only the gap
/// between two implementations of the measures needs room.
const SLACK_SHARE: f64 = 0.98;
/// Relative margin inside the smoothing bound and the 10 % gain, for the
/// same reason.
const MARGIN: f64 = 1e-6;
/// Weight of a relative constraint violation against the relative score.
const PENALTY: f64 = 100.0;
/// Damping ratios of the coarse scan (each family's maximum caps them):
/// a high design damping spreads `mzv(n, t)`'s amplitudes, which some
/// spectra need.
const SCAN_DAMPINGS: [f64; 7] = [0.05, 0.1, 0.2, 0.35, 0.5, 0.65, 0.8];
/// Step of `t` in the coarse scan, damped periods.
const SCAN_T_STEP: f64 = 0.25;
/// `v_tol` values of the coarse scan.
const SCAN_V_TOL: [f64; 5] = [0.02, 0.04, 0.06, 0.09, 0.12];
/// The coarse scan's frequencies span this factor above the frequency at
/// which a shape's smoothing is the fixed pick's.
const SCAN_SPAN: f64 = 1.8;
/// Relative step of the scanned frequencies.
const SCAN_STEP: f64 = 0.04;
/// Local searches per variant: from its best scanned points of different
/// damping ratios.
const STARTS: usize = 3;
/// Range of `v_tol` (mainline does not bound it; the fit is made near 0.05).
const V_TOL_RANGE: (f64, f64) = (0.01, 0.2);
/// Smallest `t` tried, damped periods.
const MIN_T: f64 = 0.25;
/// Range of shaper frequencies, Hz.
const FREQUENCY_RANGE: (f64, f64) = (5.0, 200.0);
/// Nelder-Mead iterations per local search.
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
        let s = scorer.motion().smoothing(shaper);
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

/// A point of a variant's search as written: the type with its argument,
/// the frequency and the damping ratio, and the shaper they give.
struct Written {
    shaper_type: MainlineType,
    frequency_hz: f64,
    damping: f64,
    shaper: Shaper,
}

/// The frequency `exp(x0)` times `at_smoothing` (the frequency at which the
/// shape's smoothing is the fixed pick's) as written: with
/// [`FREQUENCY_DECIMALS`] decimals, rounded up, so that `x0 >= 0` keeps the
/// smoothing bound.
fn written_frequency(at_smoothing: f64, x0: f64) -> f64 {
    written_up(at_smoothing * x0.exp(), FREQUENCY_DECIMALS)
}

/// The point `x` = (log of the frequency over the one at which the
/// smoothing is the fixed pick's, damping ratio, argument), rounded as the
/// configuration writes it (argument and damping ratio with
/// [`ARGUMENT_DECIMALS`](crate::firmware::klipper::ARGUMENT_DECIMALS)
/// decimals); `None` outside the firmware's ranges. Measuring the
/// frequency from the smoothing bound lets the search move along it.
fn decode(variant: Variant, target: &Target, scorer: &Scorer, x: &[f64]) -> Option<Written> {
    let damping = written(x[1]);
    let inside = |v: f64, (lo, hi): (f64, f64)| v >= lo && v <= hi;
    if !inside(damping, (0.0, variant.family().max_damping())) {
        return None;
    }
    let argument = match variant.argument_range() {
        None => 0.0,
        Some(range) => Some(written(x[2])).filter(|&a| inside(a, range))?,
    };
    let shaper_type = variant.shaper_type(argument);
    let shape = shaper_type.shaper(1.0, damping).ok()?;
    let at_smoothing = scorer
        .motion()
        .frequency_for_smoothing(&shape, target.fixed.smoothing_mm);
    let frequency_hz = written_frequency(at_smoothing, x[0]);
    if !inside(frequency_hz, FREQUENCY_RANGE) {
        return None;
    }
    // `shape` is the type's shaper at 1 Hz, so this is bit for bit the
    // shaper the type builds at `frequency_hz`.
    let shaper = shape.time_scaled(1.0 / frequency_hz).ok()?;
    Some(Written {
        shaper_type,
        frequency_hz,
        damping,
        shaper,
    })
}

/// Every family's tuned types against the fixed pick's measures `fixed`:
/// the result of each local search (up to [`STARTS`] per variant), as
/// written and measured; `None` once `control` says to stop.
pub(crate) fn search(
    scorer: &Scorer,
    fixed: &Measures,
    control: &Control<'_>,
) -> Option<Vec<Tuned>> {
    let target = Target::new(fixed);
    let variants = Variant::all();
    let scanned = control.parallel(&variants, |&variant| scan(&target, scorer, variant))?;
    let mut jobs: Vec<(Variant, f64, Vec<f64>)> = variants
        .iter()
        .zip(scanned)
        .flat_map(|(&v, starts)| starts.into_iter().map(move |(value, x)| (v, value, x)))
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
            decode(*variant, &target, scorer, x)
                .map_or(f64::INFINITY, |w| target.objective(scorer, &w.shaper))
        };
        let step = [0.02, 0.02, if *variant == Variant::Ei { 0.01 } else { 0.1 }];
        let (x, _) = nelder_mead(value, &start[..dims], &step[..dims], 1e-9, ITERATIONS);
        let w = decode(*variant, &target, scorer, &x)?;
        let measures = scorer.measure(&w.shaper).ok()?;
        Some(Tuned {
            shaper_type: w.shaper_type,
            frequency_hz: w.frequency_hz,
            damping: w.damping,
            shaper: w.shaper,
            measures,
        })
    })?;
    Some(refined.into_iter().flatten().collect())
}

/// The coarse scan of one variant: its best points (penalised objective,
/// point), one per damping ratio, the [`STARTS`] best.
fn scan(target: &Target, scorer: &Scorer, variant: Variant) -> Vec<(f64, Vec<f64>)> {
    let steps = (SCAN_SPAN.ln() / SCAN_STEP).ceil() as usize;
    let mut best: Vec<(f64, Vec<f64>)> = Vec::new();
    for &zeta in SCAN_DAMPINGS
        .iter()
        .filter(|&&z| z <= variant.family().max_damping())
    {
        let mut at_zeta: Option<(f64, Vec<f64>)> = None;
        for &argument in &variant.scan_arguments() {
            let Ok(shape) = variant.shaper_type(argument).shaper(1.0, zeta) else {
                continue;
            };
            let at_smoothing = scorer
                .motion()
                .frequency_for_smoothing(&shape, target.fixed.smoothing_mm);
            for k in 0..=steps {
                let x0 = SCAN_STEP * k as f64;
                let f = written_frequency(at_smoothing, x0);
                if !(FREQUENCY_RANGE.0..=FREQUENCY_RANGE.1).contains(&f) {
                    continue;
                }
                let Ok(shaper) = shape.time_scaled(1.0 / f) else {
                    continue;
                };
                let value = target.objective(scorer, &shaper);
                if at_zeta.as_ref().is_none_or(|b| value < b.0) {
                    at_zeta = Some((value, vec![x0, zeta, argument]));
                }
            }
        }
        best.extend(at_zeta);
    }
    best.sort_by(|a, b| a.0.total_cmp(&b.0));
    best.truncate(STARTS);
    best
}
