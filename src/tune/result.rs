//! The result of a tune and its JSON form.
//!
//! ```text
//! {"peaks": [{frequency_hz, damping, damping_uncertainty, height}],
//!  "candidates": [C...], "fixed_pick": C, "custom": C | null,
//!  "recommended": "custom" | <family name>, "pareto": [C...], "warnings": [...]}
//! ```
//!
//! where every candidate `C` is `{name, frequency_hz (null for custom),
//! damping, vibrations, vibrations_centroid, smoothing_mm, max_accel_mm_s2,
//! duration_s, shaper: {impulses: [{time, amplitude}]}}`: vibrations as
//! fractions (reference measure and centroid clock), times in seconds,
//! `max_accel_mm_s2` null for a shaper whose smoothing does not grow with
//! acceleration. `custom` is null only when no custom shaper could be designed.

use serde::Serialize;

use crate::firmware::klipper::FixedFamily;
use crate::shaper::{Impulse, Shaper};
use crate::tune::measures::Measures;
use crate::tune::peaks::Peak;

/// A shaper's impulses (seconds, unit sum).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShaperJson {
    /// Impulses in time order.
    pub impulses: Vec<Impulse>,
}

/// One candidate shaper with its measures on the user's data.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// Family name (`zv`, `mzv`, ...) or `custom`.
    pub name: String,
    /// Shaper frequency, Hz (`None` for custom shapers).
    pub frequency_hz: Option<f64>,
    /// Design damping: 0.1 for the families; for custom shapers, designed
    /// over 0.075 to 0.15, the central value 0.1.
    pub damping: f64,
    /// Remaining vibrations, reference measure (fraction).
    pub vibrations: f64,
    /// Remaining vibrations with the centroid clock (fraction).
    pub vibrations_centroid: f64,
    /// Smoothing at 5000 mm/s² and 5 mm/s, mm.
    pub smoothing_mm: f64,
    /// Acceleration at which smoothing reaches 0.12 mm, mm/s².
    pub max_accel_mm_s2: f64,
    /// Time of the last impulse, seconds.
    pub duration_s: f64,
    /// The impulses.
    pub shaper: ShaperJson,
    /// The configuration text of this candidate for the tune's firmware and
    /// axis (a complete paste), or `None` (see `config_problem`).
    pub config: Option<String>,
    /// Why there is no configuration text: the firmware cannot run the
    /// shaper, or the axis is not known.
    pub config_problem: Option<String>,
    /// The family (`None` for custom shapers).
    #[serde(skip)]
    pub family: Option<FixedFamily>,
}

impl Candidate {
    /// A candidate from a shaper and its certified measures.
    pub fn new(
        family: Option<FixedFamily>,
        frequency_hz: Option<f64>,
        damping: f64,
        shaper: &Shaper,
        m: &Measures,
    ) -> Self {
        Self {
            name: family.map_or("custom", FixedFamily::name).to_string(),
            frequency_hz,
            damping,
            vibrations: m.vibrations,
            vibrations_centroid: m.vibrations_centroid,
            smoothing_mm: m.smoothing_mm,
            max_accel_mm_s2: m.max_accel_mm_s2,
            duration_s: shaper.duration(),
            shaper: ShaperJson {
                impulses: shaper.impulses().to_vec(),
            },
            config: None,
            config_problem: None,
            family,
        }
    }

    /// The shaper back from its impulses.
    pub fn to_shaper(&self) -> Option<Shaper> {
        Shaper::new(self.shaper.impulses.clone()).ok()
    }

    /// The reference score `smoothing (vib^1.5 + 0.2 vib + 0.01)`.
    pub fn score(&self) -> f64 {
        crate::tune::scan::score(self.smoothing_mm, self.vibrations)
    }
}

/// A custom candidate against the fixed pick: custom / fixed for each measure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Comparison {
    /// Reference vibrations, custom / fixed.
    pub vibrations_ratio: f64,
    /// Centroid-clock vibrations, custom / fixed.
    pub vibrations_centroid_ratio: f64,
    /// Smoothing, custom / fixed.
    pub smoothing_ratio: f64,
    /// Whether the custom candidate dominates by the recommendation rule.
    pub dominates: bool,
}

/// Slack on the vibration comparisons: 0.05 percentage points.
pub const VIBRATION_SLACK: f64 = 0.0005;
/// Least improvement, in `V_c` or smoothing, for a custom shaper to be
/// recommended over the fixed pick.
pub const MIN_IMPROVEMENT: f64 = 0.10;

impl Comparison {
    /// Compares `custom` with `fixed`: it dominates when both vibrations are
    /// at most the fixed pick's plus 0.05 percentage points, its smoothing at
    /// most the fixed pick's, and it is at least 10 % better in `V_c` or in
    /// smoothing.
    pub fn new(custom: &Candidate, fixed: &Candidate) -> Self {
        let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::INFINITY };
        let dominates = custom.vibrations <= fixed.vibrations + VIBRATION_SLACK
            && custom.vibrations_centroid <= fixed.vibrations_centroid + VIBRATION_SLACK
            && custom.smoothing_mm <= fixed.smoothing_mm
            && (custom.vibrations_centroid <= (1.0 - MIN_IMPROVEMENT) * fixed.vibrations_centroid
                || custom.smoothing_mm <= (1.0 - MIN_IMPROVEMENT) * fixed.smoothing_mm);
        Self {
            vibrations_ratio: ratio(custom.vibrations, fixed.vibrations),
            vibrations_centroid_ratio: ratio(custom.vibrations_centroid, fixed.vibrations_centroid),
            smoothing_ratio: ratio(custom.smoothing_mm, fixed.smoothing_mm),
            dominates,
        }
    }
}

/// Everything a tune found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TuneResult {
    /// The identified modes.
    pub peaks: Vec<Peak>,
    /// Every family's pick, then the custom shaper.
    pub candidates: Vec<Candidate>,
    /// What the reference selection rule picks.
    pub fixed_pick: Candidate,
    /// The custom shaper: the recommended front point, or the front point of
    /// least reference score when none dominates.
    pub custom: Option<Candidate>,
    /// `custom` or the fixed pick's family name.
    pub recommended: String,
    /// The certified Pareto front of custom shapers, by increasing smoothing.
    pub pareto: Vec<Candidate>,
    /// What the user should know (noisy data, firmware limits, ...).
    pub warnings: Vec<String>,
    /// The custom shaper against the fixed pick (not part of the JSON).
    #[serde(skip)]
    pub comparison: Option<Comparison>,
    /// How long each stage took, with what it counted (not part of the
    /// JSON: it depends on the machine).
    #[serde(skip)]
    pub stages: Vec<StageTime>,
}

/// One stage of a tune: its name, wall time and what it counted.
#[derive(Debug, Clone, PartialEq)]
pub struct StageTime {
    /// The stage (`fixed scan`, `custom design`, ...).
    pub stage: &'static str,
    /// Wall time, seconds.
    pub seconds: f64,
    /// What it did, in words (`5 families, 2950 frequencies`).
    pub counts: String,
}

impl std::fmt::Display for StageTime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {:.3} s, {}", self.stage, self.seconds, self.counts)
    }
}

impl TuneResult {
    /// The recommended candidate.
    pub fn recommendation(&self) -> &Candidate {
        match &self.custom {
            Some(c) if self.recommended == "custom" => c,
            _ => &self.fixed_pick,
        }
    }

    /// The JSON contract (pretty-printed, trailing newline).
    pub fn to_json(&self) -> String {
        // Plain numbers and strings: serialising cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }
}
