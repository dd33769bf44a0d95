//! The result of a tune and its JSON form.
//!
//! ```text
//! {"peaks": [{frequency_hz, damping, damping_uncertainty, height}],
//!  "candidates": [C...], "fixed_pick": C, "custom": C | null,
//!  "recommended": <candidate name>, "recommendations": [R...],
//!  "pareto": [C...], "warnings": [...]}
//! ```
//!
//! where every candidate `C` is `{name, kind, shaper_type, frequency_hz,
//! damping, vibrations, vibrations_centroid, smoothing_mm, max_accel_mm_s2,
//! vibrations_drift, duration_s, shaper: {impulses: [{time, amplitude}]},
//! left_out}`: `kind` is `fixed` (the reference scan's family picks, and
//! the overall pick where it is another scanned result of its family),
//! `mainline` (a mainline type with its arguments and damping ratio tuned),
//! `custom` (impulses within every custom-capable firmware's limits),
//! `pareto` (a point of the custom front) or `marlin` (Marlin's `M593` ZV
//! twin of a fixed or tuned `zv`, measured as Marlin runs it); `shaper_type` the
//! `shaper_type_x` value (`mzv(n=8, t=2.2)`, null for impulses);
//! vibrations as fractions (reference measure and centroid clock),
//! `vibrations_drift` the reference vibrations with the machine's
//! frequencies `drift` lower and higher; `left_out` names each firmware that
//! does not get the candidate and why. Each `R` is `{firmware, candidate,
//! candidate_index, dominates, vibrations_ratio, vibrations_centroid_ratio, smoothing_ratio}`.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::firmware::klipper::{FixedFamily, MainlineType};
use crate::shaper::{Impulse, Shaper};
use crate::tune::firmware::{Firmware, Runs};
use crate::tune::measures::Measures;
use crate::tune::peaks::Peak;

/// A shaper's impulses (seconds, unit sum).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShaperJson {
    /// Impulses in time order.
    pub impulses: Vec<Impulse>,
}

/// Where a candidate comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CandidateKind {
    /// A family's pick of the reference scan (design damping 0.1).
    Fixed,
    /// A mainline Klipper type with its frequency, arguments and damping
    /// ratio optimised.
    Mainline,
    /// A custom shaper within every custom-capable firmware's limits.
    Custom,
    /// A point of the custom Pareto front.
    Pareto,
    /// Marlin's `M593` ZV at the frequency and damping ratio written (its
    /// delay half the undamped period, its amplitudes in 1/128 steps), the
    /// twin of a fixed or tuned `zv`: only Marlin runs it.
    Marlin,
}

/// One candidate shaper with its measures on the user's data.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// The `shaper_type_x` value (`2hump_ei`, `mzv(n=8, t=2.2)`), or
    /// `custom`.
    pub name: String,
    /// Where it comes from.
    pub kind: CandidateKind,
    /// The mainline type it is (`None` for impulses).
    #[serde(serialize_with = "type_value")]
    pub shaper_type: Option<MainlineType>,
    /// Shaper frequency, Hz (`None` for custom shapers).
    pub frequency_hz: Option<f64>,
    /// Design damping ratio: 0.1 for the fixed picks, the tuned
    /// `damping_ratio` of a mainline type; custom shapers are designed over
    /// 0.075 to 0.15, the central value 0.1.
    pub damping: f64,
    /// Remaining vibrations, reference measure (fraction).
    pub vibrations: f64,
    /// Remaining vibrations with the centroid clock (fraction).
    pub vibrations_centroid: f64,
    /// Smoothing at 5000 mm/s² and 5 mm/s, mm.
    pub smoothing_mm: f64,
    /// Acceleration at which smoothing reaches 0.12 mm, mm/s².
    pub max_accel_mm_s2: f64,
    /// Reference vibrations with the machine's frequencies `drift` lower
    /// and higher (the tune's `drift`), fractions.
    pub vibrations_drift: [f64; 2],
    /// Time of the last impulse, seconds.
    pub duration_s: f64,
    /// The impulses.
    pub shaper: ShaperJson,
    /// Each firmware that is not recommended this candidate, and why.
    pub left_out: BTreeMap<&'static str, String>,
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

fn type_value<S: serde::Serializer>(t: &Option<MainlineType>, s: S) -> Result<S::Ok, S::Error> {
    match t {
        Some(t) => s.serialize_str(&t.config_value()),
        None => s.serialize_none(),
    }
}

impl Candidate {
    /// A candidate from a shaper and its certified measures: a mainline
    /// type at a frequency, or impulses (`typed` `None`).
    pub fn new(
        kind: CandidateKind,
        typed: Option<(MainlineType, f64)>,
        damping: f64,
        shaper: &Shaper,
        m: &Measures,
        drift: [f64; 2],
    ) -> Self {
        Self {
            name: typed.map_or_else(|| "custom".to_string(), |(t, _)| t.config_value()),
            kind,
            shaper_type: typed.map(|t| t.0),
            frequency_hz: typed.map(|t| t.1),
            damping,
            vibrations: m.vibrations,
            vibrations_centroid: m.vibrations_centroid,
            smoothing_mm: m.smoothing_mm,
            max_accel_mm_s2: m.max_accel_mm_s2,
            vibrations_drift: drift,
            duration_s: shaper.duration(),
            shaper: ShaperJson {
                impulses: shaper.impulses().to_vec(),
            },
            left_out: BTreeMap::new(),
            config: None,
            config_problem: None,
            family: typed.map(|t| t.0.family()),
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

    /// How `firmware` runs this candidate, or why it cannot.
    pub fn runs_on(&self, firmware: Firmware) -> Result<Runs, String> {
        let shaper = self
            .to_shaper()
            .ok_or_else(|| "its impulses are not a valid shaper".to_string())?;
        let typed = self.shaper_type.zip(self.frequency_hz);
        let zv = MainlineType::Named {
            family: FixedFamily::Zv,
        };
        match (self.kind == CandidateKind::Marlin, firmware) {
            (true, Firmware::Marlin) => firmware.runs(typed, self.damping, &shaper),
            (true, _) => Err(format!(
                "it is Marlin's M593 ZV (the echo half the undamped period later, amplitudes in 1/128 steps), not {firmware}'s"
            )),
            (false, Firmware::Marlin) if self.shaper_type == Some(zv) => Err(
                "Marlin's ZV is its own (the echo half the undamped period later, amplitudes in 1/128 steps): it runs this shaper's `marlin` twin".into(),
            ),
            (false, _) => firmware.runs(typed, self.damping, &shaper),
        }
    }

    /// The candidate's measures.
    pub fn measures(&self) -> Measures {
        Measures {
            vibrations: self.vibrations,
            vibrations_centroid: self.vibrations_centroid,
            smoothing_mm: self.smoothing_mm,
            max_accel_mm_s2: self.max_accel_mm_s2,
        }
    }
}

/// A candidate against the fixed pick: candidate / fixed for each measure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Comparison {
    /// Reference vibrations, candidate / fixed.
    pub vibrations_ratio: f64,
    /// Centroid-clock vibrations, candidate / fixed.
    pub vibrations_centroid_ratio: f64,
    /// Smoothing, candidate / fixed.
    pub smoothing_ratio: f64,
    /// Whether the candidate dominates by the recommendation rule.
    pub dominates: bool,
}

/// Slack on the vibration comparisons: 0.05 percentage points.
pub const VIBRATION_SLACK: f64 = 0.0005;
/// Least improvement, in `V_c` or smoothing, for a candidate to be
/// recommended over the fixed pick.
pub const MIN_IMPROVEMENT: f64 = 0.10;

/// Why measures `m` do not dominate `fixed` by the rule, if they do not.
pub fn domination_problem(m: &Measures, fixed: &Measures) -> Option<String> {
    let pct = |x: f64| format!("{:.2} %", 100.0 * x);
    if m.vibrations > fixed.vibrations + VIBRATION_SLACK {
        return Some(format!(
            "its vibrations {} exceed the fixed pick's {} by more than 0.05 points",
            pct(m.vibrations),
            pct(fixed.vibrations)
        ));
    }
    if m.vibrations_centroid > fixed.vibrations_centroid + VIBRATION_SLACK {
        return Some(format!(
            "its V_c {} exceeds the fixed pick's {} by more than 0.05 points",
            pct(m.vibrations_centroid),
            pct(fixed.vibrations_centroid)
        ));
    }
    if m.smoothing_mm > fixed.smoothing_mm {
        return Some(format!(
            "its smoothing {:.4} mm exceeds the fixed pick's {:.4} mm",
            m.smoothing_mm, fixed.smoothing_mm
        ));
    }
    let better = m.vibrations_centroid <= (1.0 - MIN_IMPROVEMENT) * fixed.vibrations_centroid
        || m.smoothing_mm <= (1.0 - MIN_IMPROVEMENT) * fixed.smoothing_mm;
    (!better).then(|| {
        format!(
            "it is not 10 % better in V_c ({:.0} % of the fixed pick's) or smoothing ({:.0} %)",
            100.0 * m.vibrations_centroid / fixed.vibrations_centroid.max(f64::MIN_POSITIVE),
            100.0 * m.smoothing_mm / fixed.smoothing_mm.max(f64::MIN_POSITIVE)
        )
    })
}

impl Comparison {
    /// Compares `candidate` with `fixed`: it dominates when both vibrations
    /// are at most the fixed pick's plus 0.05 percentage points, its
    /// smoothing at most the fixed pick's, and it is at least 10 % better in
    /// `V_c` or in smoothing.
    pub fn new(candidate: &Candidate, fixed: &Candidate) -> Self {
        let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::INFINITY };
        Self {
            vibrations_ratio: ratio(candidate.vibrations, fixed.vibrations),
            vibrations_centroid_ratio: ratio(
                candidate.vibrations_centroid,
                fixed.vibrations_centroid,
            ),
            smoothing_ratio: ratio(candidate.smoothing_mm, fixed.smoothing_mm),
            dominates: domination_problem(&candidate.measures(), &fixed.measures()).is_none(),
        }
    }
}

/// What one firmware gets.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Recommendation {
    /// The firmware.
    #[serde(serialize_with = "firmware_name")]
    pub firmware: Firmware,
    /// The recommended candidate's name.
    pub candidate: String,
    /// Its index in [`TuneResult::candidates`].
    #[serde(rename = "candidate_index")]
    pub index: usize,
    /// It against the fixed pick.
    #[serde(flatten)]
    pub comparison: Comparison,
}

fn firmware_name<S: serde::Serializer>(f: &Firmware, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(f.name())
}

/// Everything a tune found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TuneResult {
    /// The identified modes.
    pub peaks: Vec<Peak>,
    /// Every family's pick, the tuned mainline types, then the custom shaper.
    pub candidates: Vec<Candidate>,
    /// What the reference selection rule picks.
    pub fixed_pick: Candidate,
    /// The custom shaper (within every custom-capable firmware's limits),
    /// `None` only when none could be designed.
    pub custom: Option<Candidate>,
    /// The name of the candidate recommended for the chosen firmware
    /// (mainline Klipper's when every firmware was asked).
    pub recommended: String,
    /// What every firmware gets, in [`Firmware::ALL`] order.
    pub recommendations: Vec<Recommendation>,
    /// The certified Pareto front of custom shapers, by increasing smoothing.
    pub pareto: Vec<Candidate>,
    /// What the user should know (noisy data, firmware limits, ...).
    pub warnings: Vec<String>,
    /// The chosen firmware's recommendation against the fixed pick (not
    /// part of the JSON).
    #[serde(skip)]
    pub comparison: Option<Comparison>,
    /// The chosen firmware (`None`: every firmware).
    #[serde(skip)]
    pub firmware: Option<Firmware>,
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
    /// What `firmware` gets.
    pub fn recommendation_for(&self, firmware: Firmware) -> Option<&Recommendation> {
        self.recommendations.iter().find(|r| r.firmware == firmware)
    }

    /// The recommended candidate for the chosen firmware (mainline
    /// Klipper's when every firmware was asked).
    pub fn recommendation(&self) -> &Candidate {
        self.recommendation_for(self.firmware.unwrap_or_default())
            .and_then(|r| self.candidates.get(r.index))
            .unwrap_or(&self.fixed_pick)
    }

    /// The JSON contract (pretty-printed, trailing newline).
    pub fn to_json(&self) -> String {
        // Plain numbers and strings: serialising cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }
}
