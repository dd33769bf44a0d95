//! The tune orchestrator: scan the fixed families, design the custom shaper,
//! certify, compare and recommend.

use std::fmt;
use std::time::Instant;

use crate::firmware::klipper::{FixedFamily, DESIGN_DAMPING};
use crate::firmware::Axis;
use crate::shaper::Shaper;
use crate::solve::control::TuneStage;
use crate::solve::{Control, Progress, RunOptions};
use crate::tune::custom::{self, DesignSpectrum, TimingGrid};
use crate::tune::error::TuneError;
use crate::tune::firmware::Firmware;
use crate::tune::measures::{Measures, Motion, Scorer, SCORING_ACCEL, SQUARE_CORNER_VELOCITY};
use crate::tune::peaks::Peak;
use crate::tune::result::{Candidate, Comparison, StageTime, TuneResult};
use crate::tune::scan;
use crate::tune::Spectrum;
use crate::Error;

/// Options of [`tune`]. Build with [`TuneOptions::default`] and the `with_`
/// setters; values are validated by [`tune`].
#[derive(Clone)]
#[non_exhaustive]
pub struct TuneOptions {
    /// Frequency drift the custom design is robust to, as a fraction in
    /// [0, 0.2] (default 0.03).
    pub drift: f64,
    /// The firmware that runs the result (default mainline Klipper).
    pub firmware: Firmware,
    /// The axis the configuration is for (default X).
    pub axis: Axis,
    /// Points of the custom Pareto front, 2 to 50 (default 12).
    pub pareto_points: usize,
    /// Whether zvd is scanned too (default false, as the reference tool).
    pub include_zvd: bool,
    /// Whether to design the custom shaper at all (default true).
    pub design_custom: bool,
    /// Largest smoothing offered, mm (the reference tool's
    /// `max_smoothing`): the fixed scan stops below the first frequency
    /// whose smoothing exceeds it, and custom points above it are not
    /// offered. None: no limit.
    pub max_smoothing: Option<f64>,
    /// Vibrations a pick should not exceed, fraction (the reference tool's
    /// `max_vibrations`): above it, the selection favours fewer vibrations
    /// over the score. None: no limit.
    pub max_vibrations: Option<f64>,
    /// Square-corner velocity of the smoothing measure, mm/s (default 5).
    pub scv: f64,
    /// Acceleration of the smoothing measure, mm/s² (default 5000).
    pub accel: f64,
}

impl Default for TuneOptions {
    fn default() -> Self {
        Self {
            drift: custom::DEFAULT_DRIFT,
            firmware: Firmware::default(),
            axis: Axis::default(),
            pareto_points: 12,
            include_zvd: false,
            design_custom: true,
            max_smoothing: None,
            max_vibrations: None,
            scv: SQUARE_CORNER_VELOCITY,
            accel: SCORING_ACCEL,
        }
    }
}

impl fmt::Debug for TuneOptions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("TuneOptions")
            .field("drift", &self.drift)
            .field("firmware", &self.firmware)
            .field("axis", &self.axis)
            .field("pareto_points", &self.pareto_points)
            .field("include_zvd", &self.include_zvd)
            .field("design_custom", &self.design_custom)
            .field("max_smoothing", &self.max_smoothing)
            .field("max_vibrations", &self.max_vibrations)
            .field("scv", &self.scv)
            .field("accel", &self.accel)
            .finish()
    }
}

impl TuneOptions {
    /// Sets [`Self::drift`].
    pub fn with_drift(mut self, drift: f64) -> Self {
        self.drift = drift;
        self
    }

    /// Sets [`Self::firmware`].
    pub fn with_firmware(mut self, firmware: Firmware) -> Self {
        self.firmware = firmware;
        self
    }

    /// Sets [`Self::axis`].
    pub fn with_axis(mut self, axis: Axis) -> Self {
        self.axis = axis;
        self
    }

    /// Sets [`Self::pareto_points`].
    pub fn with_pareto_points(mut self, points: usize) -> Self {
        self.pareto_points = points;
        self
    }

    /// Sets [`Self::include_zvd`].
    pub fn with_zvd(mut self, include: bool) -> Self {
        self.include_zvd = include;
        self
    }

    /// Sets [`Self::design_custom`].
    pub fn with_custom(mut self, design: bool) -> Self {
        self.design_custom = design;
        self
    }

    /// Sets [`Self::max_smoothing`].
    pub fn with_max_smoothing(mut self, mm: Option<f64>) -> Self {
        self.max_smoothing = mm;
        self
    }

    /// Sets [`Self::max_vibrations`].
    pub fn with_max_vibrations(mut self, fraction: Option<f64>) -> Self {
        self.max_vibrations = fraction;
        self
    }

    /// Sets [`Self::scv`].
    pub fn with_scv(mut self, mm_s: f64) -> Self {
        self.scv = mm_s;
        self
    }

    /// Sets [`Self::accel`].
    pub fn with_accel(mut self, mm_s2: f64) -> Self {
        self.accel = mm_s2;
        self
    }

    fn validate(&self) -> Result<(), TuneError> {
        if !(0.0..=0.2).contains(&self.drift) {
            return Err(TuneError::Option(format!(
                "`drift` = {} is outside [0, 0.2]; use e.g. 0.03 for ±3 %",
                crate::spec::number(self.drift)
            )));
        }
        let bad = |what: &str, value: f64, range: &str| {
            Err(TuneError::Option(format!(
                "`{what}` = {} is outside {range}",
                crate::spec::number(value)
            )))
        };
        if let Some(s) = self.max_smoothing {
            if !(s.is_finite() && s > 0.0) {
                return bad("max_smoothing", s, "(0, inf) mm");
            }
        }
        if let Some(v) = self.max_vibrations {
            if !(v.is_finite() && v > 0.0 && v <= 1.0) {
                return bad("max_vibrations", v, "(0, 1] (a fraction: 0.05 for 5 %)");
            }
        }
        if !(self.scv.is_finite() && (0.0..=1000.0).contains(&self.scv)) {
            return bad("scv", self.scv, "[0, 1000] mm/s");
        }
        if !(self.accel.is_finite() && self.accel > 0.0 && self.accel <= 1e6) {
            return bad("accel", self.accel, "(0, 1e6] mm/s²");
        }
        if !(2..=50).contains(&self.pareto_points) {
            return Err(TuneError::Option(format!(
                "pareto points {} is outside 2 to 50",
                self.pareto_points
            )));
        }
        Ok(())
    }

    /// The smoothing measure's motion.
    fn motion(&self) -> Motion {
        Motion {
            accel: self.accel,
            scv: self.scv,
        }
    }

    /// The fixed scan's trade-off options.
    fn limits(&self) -> scan::Limits {
        scan::Limits {
            max_smoothing: self.max_smoothing,
            max_vibrations: self.max_vibrations,
        }
    }

    fn families(&self) -> Vec<FixedFamily> {
        let mut f = FixedFamily::DEFAULT_SCAN.to_vec();
        if self.include_zvd {
            f.push(FixedFamily::Zvd);
        }
        f
    }
}

/// Vibrations above which the fixed pick is flagged: a shaper leaves more
/// than a fifth of the vibration, so the spectrum is noisy or unusual.
const HIGH_VIBRATIONS: f64 = 0.2;

/// Tunes a shaper for `datasets` (the worst case over them is scored) with
/// the identified `peaks`: the reference fixed-family scan and pick, the
/// custom design and its certified Pareto front, and the recommendation.
///
/// A custom shaper is recommended only when the firmware can run it and it
/// dominates the fixed pick (see [`Comparison::new`]); otherwise the fixed
/// pick is.
///
/// ```
/// use inshape::tune::{tune, Peak, Spectrum, TuneOptions};
///
/// // The spectrum of one 42 Hz mode with 8 % damping, 0 to 200 Hz.
/// let frequency_hz: Vec<f64> = (0..=400).map(|k| k as f64 * 0.5).collect();
/// let psd = frequency_hz
///     .iter()
///     .map(|&f| {
///         let r = f / 42.0;
///         1.0 / ((1.0 - r * r).powi(2) + (2.0 * 0.08 * r).powi(2))
///     })
///     .collect();
/// let spectrum = Spectrum { frequency_hz, psd };
/// let peaks = vec![Peak::new(42.0, 0.08, 0.01, 1.0)];
/// // The reference fixed-family scan only (no custom design).
/// let options = TuneOptions::default().with_custom(false);
/// let result = tune(&[spectrum], peaks, &options, &inshape::RunOptions::default())?;
/// assert_eq!(result.recommended, result.fixed_pick.name);
/// assert!(result.fixed_pick.vibrations < 0.2, "{:?}", result.fixed_pick);
/// # Ok::<(), inshape::Error>(())
/// ```
pub fn tune(
    datasets: &[Spectrum],
    peaks: Vec<Peak>,
    options: &TuneOptions,
    run: &RunOptions,
) -> Result<TuneResult, Error> {
    options.validate()?;
    let scorer = Scorer::new(datasets)?.with_motion(options.motion());
    let control = run.control();
    let progress = |stage, fraction| control.report(Progress::Tune { stage, fraction });
    let mut warnings = Vec::new();
    let mut stages = Vec::new();
    let started = Instant::now();
    progress(TuneStage::FixedScan, 0.0);
    let fixed = scan::scan(&scorer, &options.families(), &options.limits())?
        .ok_or_else(|| TuneError::Option("no fixed family to scan".into()))?;
    progress(TuneStage::FixedScan, 1.0);
    stages.push(StageTime {
        stage: "fixed scan",
        seconds: started.elapsed().as_secs_f64(),
        counts: format!(
            "{} families, {} test frequencies, pick {} at {:.1} Hz",
            fixed.families.len(),
            fixed
                .families
                .iter()
                .map(|f| f.results.len())
                .sum::<usize>(),
            fixed.pick.family,
            fixed.pick.frequency_hz
        ),
    });
    let family_candidate = |r: &scan::ScanResult| -> Result<Candidate, Error> {
        let shaper = r.family.shaper(r.frequency_hz, DESIGN_DAMPING)?;
        let m = scorer.measure(&shaper)?;
        Ok(Candidate::new(
            Some(r.family),
            Some(r.frequency_hz),
            DESIGN_DAMPING,
            &shaper,
            &m,
        ))
    };
    let mut candidates = fixed
        .families
        .iter()
        .map(|s| family_candidate(s.pick()))
        .collect::<Result<Vec<_>, _>>()?;
    let fixed_pick = family_candidate(&fixed.pick)?;
    if fixed_pick.vibrations > HIGH_VIBRATIONS {
        warnings.push(format!(
            "the best fixed shaper leaves {:.1} % of the vibrations: the spectrum may be noisy or the recording too short",
            100.0 * fixed_pick.vibrations
        ));
    }
    if peaks.is_empty() {
        warnings.push("no clear peak was identified in the spectrum".into());
    }
    let mut custom = None;
    let mut pareto = Vec::new();
    let mut comparison = None;
    let custom_started = Instant::now();
    if options.design_custom {
        match design_custom(datasets, &scorer, &peaks, &fixed_pick, options, &control) {
            Ok(front) => pareto = front,
            Err(e @ Error::Tune(TuneError::Cancelled)) => return Err(e),
            // What was found before the time limit is kept: the fixed pick.
            Err(Error::Tune(TuneError::TimedOut)) => warnings.push(format!(
                "the time limit (`timeout`) ended the custom design before its front was found: the result is the fixed pick {}; raise `timeout` for the custom shaper",
                fixed_pick.name
            )),
            Err(e) => warnings.push(format!("no custom shaper: {e}")),
        }
        let dominating = pareto
            .iter()
            .filter(|c| Comparison::new(c, &fixed_pick).dominates)
            .min_by(|a, b| a.score().total_cmp(&b.score()));
        let chosen =
            dominating.or_else(|| pareto.iter().min_by(|a, b| a.score().total_cmp(&b.score())));
        if let Some(c) = chosen {
            comparison = Some(Comparison::new(c, &fixed_pick));
            custom = Some(c.clone());
            candidates.push(c.clone());
        }
    }
    let runnable = custom
        .as_ref()
        .and_then(Candidate::to_shaper)
        .map(|s| options.firmware.custom_problem(&s));
    let recommended = match (&comparison, runnable) {
        (Some(cmp), Some(None)) if cmp.dominates => "custom".to_string(),
        (Some(cmp), Some(Some(problem))) if cmp.dominates => {
            warnings.push(format!(
                "a custom shaper would beat {} ({:.0} % of its smoothing, {:.0} % of its centroid vibrations) but {} cannot run it: {problem}",
                fixed_pick.name,
                100.0 * cmp.smoothing_ratio,
                100.0 * cmp.vibrations_centroid_ratio,
                options.firmware
            ));
            fixed_pick.name.clone()
        }
        (Some(_), _) => {
            warnings.push(format!(
                "no custom shaper beats {} by the rule (vibrations no higher, smoothing no higher, 10 % better in one): recommending {}",
                fixed_pick.name, fixed_pick.name
            ));
            fixed_pick.name.clone()
        }
        _ => fixed_pick.name.clone(),
    };
    if options.design_custom {
        stages.push(StageTime {
            stage: "custom design",
            seconds: custom_started.elapsed().as_secs_f64(),
            counts: format!(
                "{} front points ({} dominate the fixed pick), recommended {recommended}",
                pareto.len(),
                pareto
                    .iter()
                    .filter(|c| Comparison::new(c, &fixed_pick).dominates)
                    .count()
            ),
        });
    }
    Ok(TuneResult {
        peaks,
        candidates,
        fixed_pick,
        custom,
        recommended,
        pareto,
        warnings,
        comparison,
        stages,
    })
}

/// The custom design's certified front as candidates, each fitted to what
/// the firmware can run (and re-certified) when the firmware runs custom
/// shapers.
fn design_custom(
    datasets: &[Spectrum],
    scorer: &Scorer,
    peaks: &[Peak],
    fixed_pick: &Candidate,
    options: &TuneOptions,
    control: &Control<'_>,
) -> Result<Vec<Candidate>, Error> {
    let lowest = peaks
        .iter()
        .map(|p| p.frequency_hz)
        .filter(|f| f.is_finite() && *f > 0.0)
        .fold(f64::INFINITY, f64::min);
    let lowest = if lowest.is_finite() {
        lowest
    } else {
        // No usable peak: the frequency of the largest bin.
        strongest_bin(scorer)
    };
    let spec = DesignSpectrum::new(datasets, options.drift)?.with_motion(options.motion());
    let grid = TimingGrid::for_lowest_peak(lowest);
    let reference = Measures {
        vibrations: fixed_pick.vibrations,
        vibrations_centroid: fixed_pick.vibrations_centroid,
        smoothing_mm: fixed_pick.smoothing_mm,
        max_accel_mm_s2: fixed_pick.max_accel_mm_s2,
    };
    let design = custom::design_under(
        &spec,
        scorer,
        &grid,
        &reference,
        options.pareto_points,
        control,
    )?;
    let mut front = custom::parallel(&design.front, control, &|p| {
        let (shaper, m) = runnable_point(p, &spec, scorer, options.firmware);
        Candidate::new(None, None, DESIGN_DAMPING, &shaper, &m)
    })?;
    front.sort_by(|a, b| a.smoothing_mm.total_cmp(&b.smoothing_mm));
    // Points above the user's smoothing limit are not offered.
    front.retain(|c| options.max_smoothing.is_none_or(|m| c.smoothing_mm <= m));
    Ok(front)
}

/// A front point as the firmware can run it: merged to what the firmware
/// accepts when it runs custom shapers, then its amplitudes re-solved on the
/// merged times ([`custom::polish`]); the polished shaper is kept when the
/// firmware can run it and it scores better with the centroid measure
/// (`smoothing (V_c^1.5 + 0.2 V_c + 0.01)`). Measures are re-evaluated on
/// `scorer`'s bins at every step.
fn runnable_point(
    p: &custom::DesignPoint,
    spec: &DesignSpectrum,
    scorer: &Scorer,
    firmware: Firmware,
) -> (Shaper, Measures) {
    let fit = |s: &Shaper| -> Option<(Shaper, Measures)> {
        let s = if firmware.runs_custom() && firmware.custom_problem(s).is_some() {
            firmware.fit(s)?
        } else {
            s.clone()
        };
        let m = scorer.measure(&s).ok()?;
        Some((s, m))
    };
    let fitted = fit(&p.shaper).unwrap_or_else(|| (p.shaper.clone(), p.measures));
    let centroid_score = |m: &Measures| scan::score(m.smoothing_mm, m.vibrations_centroid);
    match custom::polish(spec, &fitted.0, p.solution.goal).and_then(|s| fit(&s)) {
        Some(polished)
            if centroid_score(&polished.1) < centroid_score(&fitted.1)
                && (!firmware.runs_custom() || firmware.custom_problem(&polished.0).is_none()) =>
        {
            polished
        }
        _ => fitted,
    }
}

/// Frequency of the largest scored bin over the datasets, Hz (at least 1).
fn strongest_bin(scorer: &Scorer) -> f64 {
    scorer
        .datasets()
        .iter()
        .flat_map(|d| d.frequency_hz().iter().zip(d.psd()))
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map_or(1.0, |(&f, _)| f.max(1.0))
}
