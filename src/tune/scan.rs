//! The reference calibration's fixed-family scan and its selection rules.
//!
//! Every family is evaluated at test frequencies from its minimum up to (not
//! including) 150 Hz in 0.2 Hz steps, highest first, at the design damping
//! 0.1, and scored `score = smoothing (vib^1.5 + 0.2 vib + 0.01)`.
//!
//! - **Within a family** ([`select_in_family`]): `best` is the result of least
//!   vib (the first in scan order on ties); then, from the lowest frequency up,
//!   a result replaces the selection when its vib is below
//!   `1.1 best.vib + 0.0005` and its score below the selection's.
//! - **Across families** ([`select_across`], families in firmware order): a
//!   family's selection replaces the pick when `score 1.2 < pick.score`, or
//!   `score 1.05 < pick.score` and `smoothing 1.1 < pick.smoothing`; then any
//!   scanned result (families in order, each in scan order) with both lower
//!   vib and lower smoothing than the pick replaces it; finally a `zv` pick
//!   yields to the first other family's selection whose `vib 1.1` is below
//!   the pick's vib.
//!
//! The reference's trade-off options ([`Limits`]): with `max_smoothing`, a
//! family's scan (highest frequency first) stops at the first frequency
//! whose smoothing exceeds it once some result exists, so lower
//! frequencies are never tried; with `max_vibrations`, when a family's
//! least vib is above it the selection ignores the score (of the results
//! within `1.1 best.vib + 0.0005`, the one of highest frequency), and across
//! families a family replaces a pick whose vib exceeds it whenever its own
//! vib is lower.

use crate::firmware::klipper::{FixedFamily, DESIGN_DAMPING};
use crate::tune::measures::{Clock, Scorer};
use crate::Error;

/// Upper end (exclusive) of the test frequencies, Hz.
pub const MAX_SHAPER_FREQUENCY: f64 = 150.0;
/// Step of the test frequencies, Hz.
pub const FREQUENCY_STEP: f64 = 0.2;

/// The reference score of a shaper from its smoothing (mm) and remaining
/// vibrations (fraction).
pub fn score(smoothing_mm: f64, vibrations: f64) -> f64 {
    smoothing_mm * (vibrations.powf(1.5) + 0.2 * vibrations + 0.01)
}

/// The reference tool's trade-off options (None: no limit).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Limits {
    /// Largest smoothing scanned, mm.
    pub max_smoothing: Option<f64>,
    /// Vibrations above which fewer vibrations win over the score, fraction.
    pub max_vibrations: Option<f64>,
}

impl Limits {
    /// Whether `vibrations` exceed `max_vibrations`.
    fn too_many(&self, vibrations: f64) -> bool {
        self.max_vibrations.is_some_and(|m| vibrations > m)
    }
}

/// One family at one test frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanResult {
    /// The family.
    pub family: FixedFamily,
    /// Test frequency, Hz.
    pub frequency_hz: f64,
    /// Remaining vibrations (reference measure), fraction.
    pub vibrations: f64,
    /// Smoothing, mm.
    pub smoothing_mm: f64,
    /// [`score`].
    pub score: f64,
}

/// Test frequencies of `family`, highest first: `min + 0.2 k < 150`.
pub fn test_frequencies(family: FixedFamily) -> Vec<f64> {
    let min = family.min_frequency();
    let mut freqs: Vec<f64> = (0..)
        .map(|k| min + k as f64 * FREQUENCY_STEP)
        .take_while(|&f| f < MAX_SHAPER_FREQUENCY - 1e-9)
        .collect();
    freqs.reverse();
    freqs
}

/// A family's whole scan.
#[derive(Debug, Clone, PartialEq)]
pub struct FamilyScan {
    /// The family.
    pub family: FixedFamily,
    /// Every test frequency's result, in scan order (highest frequency first).
    pub results: Vec<ScanResult>,
    /// Index of the result of least vib.
    pub best: usize,
    /// Index of the selected result.
    pub selected: usize,
}

impl FamilyScan {
    /// The selected result.
    pub fn pick(&self) -> &ScanResult {
        &self.results[self.selected]
    }
}

/// The within-family rule: `(best, selected)` indices into `results`, which
/// are in scan order (highest frequency first). `None` for no results.
pub fn select_in_family(results: &[ScanResult], limits: &Limits) -> Option<(usize, usize)> {
    let mut best = 0;
    for (i, r) in results.iter().enumerate() {
        if r.vibrations < results[best].vibrations {
            best = i;
        }
    }
    let limit = results.get(best)?.vibrations * 1.1 + 0.0005;
    // Above max_vibrations the score is ignored: the last one taken, from
    // the lowest frequency up, is the highest frequency within the limit.
    let ignore_score = limits.too_many(results[best].vibrations);
    let mut selected = best;
    for (i, r) in results.iter().enumerate().rev() {
        if r.vibrations < limit && (ignore_score || r.score < results[selected].score) {
            selected = i;
        }
    }
    Some((best, selected))
}

/// The across-family rule over the scans (in firmware order). `None` for
/// no scans.
pub fn select_across(scans: &[FamilyScan], limits: &Limits) -> Option<ScanResult> {
    let mut pick: Option<ScanResult> = None;
    for s in scans {
        let c = *s.pick();
        let replaces = match pick {
            None => true,
            Some(p) => {
                c.score * 1.2 < p.score
                    || (c.score * 1.05 < p.score && c.smoothing_mm * 1.1 < p.smoothing_mm)
                    || (limits.too_many(p.vibrations) && c.vibrations < p.vibrations)
            }
        };
        if replaces {
            pick = Some(c);
        }
    }
    let mut pick = pick?;
    for r in scans.iter().flat_map(|s| &s.results) {
        if r.vibrations < pick.vibrations && r.smoothing_mm < pick.smoothing_mm {
            pick = *r;
        }
    }
    if pick.family == FixedFamily::Zv {
        if let Some(other) = scans
            .iter()
            .filter(|s| s.family != FixedFamily::Zv)
            .map(|s| *s.pick())
            .find(|c| c.vibrations * 1.1 < pick.vibrations)
        {
            pick = other;
        }
    }
    Some(pick)
}

/// Scans one family over its test frequencies on the user's data (smoothing
/// at the scorer's motion), highest first, stopping below `max_smoothing`.
pub fn scan_family(
    scorer: &Scorer,
    family: FixedFamily,
    limits: &Limits,
) -> Result<FamilyScan, Error> {
    let motion = scorer.motion();
    let mut results = Vec::new();
    for f in test_frequencies(family) {
        let shaper = family.shaper(f, DESIGN_DAMPING)?;
        let smoothing_mm = motion.smoothing(&shaper);
        if limits.max_smoothing.is_some_and(|m| smoothing_mm > m) && !results.is_empty() {
            break;
        }
        let vibrations = scorer.remaining(&shaper, Clock::LastImpulse);
        results.push(ScanResult {
            family,
            frequency_hz: f,
            vibrations,
            smoothing_mm,
            score: score(smoothing_mm, vibrations),
        });
    }
    // Every family has test frequencies below 150 Hz, and the first is
    // always kept, so the scan is non-empty.
    let (best, selected) = select_in_family(&results, limits).unwrap_or((0, 0));
    Ok(FamilyScan {
        family,
        results,
        best,
        selected,
    })
}

/// The whole fixed-family scan: every family's scan and the pick.
#[derive(Debug, Clone, PartialEq)]
pub struct FixedScan {
    /// One scan per family, in firmware order.
    pub families: Vec<FamilyScan>,
    /// What the reference selection rule picks.
    pub pick: ScanResult,
}

/// Scans `families` (put in firmware order, duplicates dropped) and applies
/// the across-family rule, under the trade-off `limits`.
pub fn scan(
    scorer: &Scorer,
    families: &[FixedFamily],
    limits: &Limits,
) -> Result<Option<FixedScan>, Error> {
    let scans = FixedFamily::ALL
        .into_iter()
        .filter(|f| families.contains(f))
        .map(|f| scan_family(scorer, f, limits))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(select_across(&scans, limits).map(|pick| FixedScan {
        families: scans,
        pick,
    }))
}
