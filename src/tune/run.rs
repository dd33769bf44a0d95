//! The tune orchestrator: scan the fixed families, design the custom shaper,
//! certify, compare and recommend.

use std::fmt;
use std::time::Instant;

use crate::firmware::klipper::{written_to, FixedFamily, MainlineType, DESIGN_DAMPING};
use crate::firmware::limits::{CustomLimits, FORK_CUSTOM, RRF_CUSTOM};
use crate::firmware::marlin;
use crate::firmware::Axis;
use crate::shaper::Shaper;
use crate::solve::control::TuneStage;
use crate::solve::{Control, Progress, RunOptions};
use crate::tune::custom::{self, DesignSpectrum, TimingGrid};
use crate::tune::error::TuneError;
use crate::tune::firmware::{fit, Firmware, Runs, FREQUENCY_DECIMALS};
use crate::tune::mainline::{self, Tuned};
use crate::tune::measures::{
    Clock, Measures, Motion, Scorer, SCORING_ACCEL, SQUARE_CORNER_VELOCITY,
};
use crate::tune::peaks::Peak;
use crate::tune::refine::{refine, Bounds, Refined};
use crate::tune::result::{
    domination_problem, Candidate, CandidateKind, Comparison, Recommendation, StageTime, TuneResult,
};
use crate::tune::scan::{self, score};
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
    /// The firmware that runs the result (default mainline Klipper); `None`:
    /// every firmware (`--firmware all`): the result says what each gets,
    /// no configuration text is written, and [`TuneResult::recommendation`]
    /// is mainline Klipper's.
    pub firmware: Option<Firmware>,
    /// The axis the configuration is for (default X).
    pub axis: Axis,
    /// Points of the custom Pareto front, 2 to 50 (default 8).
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
            drift: Self::DEFAULT_DRIFT,
            firmware: Some(Firmware::default()),
            axis: Axis::default(),
            pareto_points: 8,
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
    /// The default frequency drift the custom design is robust to (±3 %).
    pub const DEFAULT_DRIFT: f64 = custom::DEFAULT_DRIFT;

    /// Sets [`Self::drift`].
    pub fn with_drift(mut self, drift: f64) -> Self {
        self.drift = drift;
        self
    }

    /// Sets [`Self::firmware`]: a [`Firmware`], or `None` for every
    /// firmware.
    pub fn with_firmware(mut self, firmware: impl Into<Option<Firmware>>) -> Self {
        self.firmware = firmware.into();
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

/// Custom shapers are designed within what every custom-capable firmware
/// runs (the fork's and RepRapFirmware's limits together), so one shaper
/// serves them all.
fn custom_limits() -> CustomLimits {
    FORK_CUSTOM.and(&RRF_CUSTOM)
}

/// Tunes a shaper for `datasets` (the worst case over them is scored) with
/// the identified `peaks`: the reference fixed-family scan and pick,
/// mainline Klipper's families with their arguments tuned, the custom
/// design (its certified Pareto front and a shaper within every
/// custom-capable firmware's limits), and one recommendation per firmware.
///
/// Each firmware is recommended the candidate of least reference score,
/// among those it runs, that dominates the fixed pick (see
/// [`Comparison::new`]); otherwise the fixed pick (for Marlin, which runs
/// ZV only, the ZV pick).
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
/// // The reference fixed-family scan and mainline's families (no custom design).
/// let options = TuneOptions::default().with_custom(false);
/// let result = tune(&[spectrum], peaks, &options, &inshape::RunOptions::default())?;
/// let chosen = result.recommendation();
/// assert!(chosen.vibrations <= result.fixed_pick.vibrations + 0.0005);
/// assert!(chosen.smoothing_mm <= result.fixed_pick.smoothing_mm);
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
    let drift = options.drift;
    let candidate = |kind, typed: Option<(MainlineType, f64)>, damping, shaper: &Shaper| {
        let m = scorer.measure(shaper)?;
        let at = |factor: f64| {
            shaper
                .time_scaled(factor)
                .map_or(f64::NAN, |s| scorer.remaining(&s, Clock::LastImpulse))
        };
        Ok::<Candidate, Error>(Candidate::new(
            kind,
            typed,
            damping,
            shaper,
            &m,
            [at(1.0 - drift), at(1.0 + drift)],
        ))
    };
    let within_smoothing = |s: f64| options.max_smoothing.is_none_or(|m| s <= m);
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
        let named = MainlineType::Named { family: r.family };
        candidate(
            CandidateKind::Fixed,
            Some((named, r.frequency_hz)),
            DESIGN_DAMPING,
            &shaper,
        )
    };
    let mut candidates = fixed
        .families
        .iter()
        .map(|s| family_candidate(s.pick()))
        .collect::<Result<Vec<_>, _>>()?;
    let fixed_pick = family_candidate(&fixed.pick)?;
    // The reference rule lets any scanned result lower in both measures
    // replace the pick, so it need not be its family's selection.
    if !candidates.iter().any(|c| is_fixed_pick(c, &fixed_pick)) {
        candidates.push(fixed_pick.clone());
    }
    if fixed_pick.vibrations > HIGH_VIBRATIONS {
        warnings.push(format!(
            "the best fixed shaper leaves {:.1} % of the vibrations: the spectrum may be noisy or the recording too short",
            100.0 * fixed_pick.vibrations
        ));
    }
    if peaks.is_empty() {
        warnings.push("no clear peak was identified in the spectrum".into());
    }
    let reference = fixed_pick.measures();
    let mainline_started = Instant::now();
    let tuned = match mainline::search(&scorer, &reference, &control) {
        Some(tuned) => tuned,
        None if control.cancelled() => return Err(TuneError::Cancelled.into()),
        // What was found before the time limit is kept: the fixed families.
        None => {
            warnings.push(format!(
                "the time limit (`timeout`) ended the tuning of mainline's families: the result is the fixed pick {}; raise `timeout` for the tuned and custom shapers",
                fixed_pick.name
            ));
            Vec::new()
        }
    };
    progress(TuneStage::Mainline, 1.0);
    let best_tuned = best_per_family(&tuned, &reference);
    stages.push(StageTime {
        stage: "mainline types",
        seconds: mainline_started.elapsed().as_secs_f64(),
        counts: format!(
            "{} local searches, {} families dominate the fixed pick",
            tuned.len(),
            best_tuned
                .iter()
                .filter(|t| domination_problem(&t.measures, &reference).is_none())
                .count()
        ),
    });
    for t in best_tuned
        .iter()
        .filter(|t| within_smoothing(t.measures.smoothing_mm))
    {
        candidates.push(candidate(
            CandidateKind::Mainline,
            Some((t.shaper_type, t.frequency_hz)),
            t.damping,
            &t.shaper,
        )?);
    }
    // Marlin's ZV: each zv's twin, written so that Marlin's delay (half the
    // undamped period) is the zv's, measured as Marlin runs it.
    let zv = MainlineType::Named {
        family: FixedFamily::Zv,
    };
    let twins = candidates
        .iter()
        .filter(|c| c.shaper_type == Some(zv))
        .filter_map(|c| {
            let f = c.frequency_hz?;
            let written = written_to(f * (1.0 - c.damping * c.damping).sqrt(), FREQUENCY_DECIMALS);
            let shaper = marlin::zv(written, c.damping).ok()?;
            Some(candidate(
                CandidateKind::Marlin,
                Some((zv, written)),
                c.damping,
                &shaper,
            ))
        })
        .collect::<Result<Vec<_>, _>>()?;
    candidates.extend(twins);
    let mut custom = None;
    let mut pareto = Vec::new();
    let custom_started = Instant::now();
    if options.design_custom {
        // Seeds: the fixed pick and the best tuned types that dominate it.
        let mut dominating: Vec<&Tuned> = best_tuned
            .iter()
            .filter(|t| domination_problem(&t.measures, &reference).is_none())
            .collect();
        dominating.sort_by(|a, b| {
            let s = |m: &Measures| score(m.smoothing_mm, m.vibrations);
            s(&a.measures).total_cmp(&s(&b.measures))
        });
        let seeds: Vec<Shaper> = std::iter::once(fixed_pick.to_shaper())
            .flatten()
            .chain(
                dominating
                    .iter()
                    .filter(|t| t.shaper.len() <= custom_limits().max_impulses)
                    .take(TUNED_SEEDS)
                    .map(|t| t.shaper.clone()),
            )
            .collect();
        match design_custom(
            datasets, &scorer, &peaks, &reference, seeds, options, &control,
        ) {
            Ok((front, refined)) => {
                pareto = front
                    .iter()
                    .map(|s| candidate(CandidateKind::Pareto, None, DESIGN_DAMPING, s))
                    .collect::<Result<Vec<_>, _>>()?;
                pareto.sort_by(|a, b| a.smoothing_mm.total_cmp(&b.smoothing_mm));
                // Nothing above the user's smoothing limit is offered.
                pareto.retain(|c| within_smoothing(c.smoothing_mm));
                pareto = non_dominated(pareto);
                if let Some(r) = refined.filter(|r| within_smoothing(r.measures.smoothing_mm)) {
                    let c = candidate(CandidateKind::Custom, None, DESIGN_DAMPING, &r.shaper)?;
                    candidates.push(c.clone());
                    custom = Some(c);
                }
            }
            Err(e @ Error::Tune(TuneError::Cancelled)) => return Err(e),
            // What was found before the time limit is kept.
            Err(Error::Tune(TuneError::TimedOut)) => warnings.push(
                "the time limit (`timeout`) ended the custom design before it finished: the candidates are the fixed and tuned mainline types; raise `timeout` for the custom shaper"
                    .into(),
            ),
            Err(e) => warnings.push(format!("no custom shaper: {e}")),
        }
    }
    let recommendations = recommend(&mut candidates, &fixed_pick);
    let chosen = options
        .firmware
        .and_then(|f| recommendations.iter().find(|r| r.firmware == f))
        .cloned();
    let (recommended, comparison) = match (&chosen, recommendations.first()) {
        (Some(r), _) => (r.candidate.clone(), Some(r.comparison)),
        // Every firmware: mainline Klipper's (the first) is the one shown.
        (None, Some(r)) => (r.candidate.clone(), Some(r.comparison)),
        (None, None) => (fixed_pick.name.clone(), None),
    };
    if let (Some(r), Some(firmware)) = (&chosen, options.firmware) {
        if !r.comparison.dominates {
            warnings.push(format!(
                "nothing {firmware} runs beats {} by the rule (vibrations and V_c no higher, smoothing no higher, 10 % better in V_c or smoothing): recommending {}",
                fixed_pick.name, r.candidate
            ));
        }
    }
    if let (Some(c), Some(firmware)) = (&custom, options.firmware) {
        if let Some(why) = c.left_out.get(firmware.name()) {
            if domination_problem(&c.measures(), &reference).is_none() {
                warnings.push(format!(
                    "a custom shaper would beat {} ({:.0} % of its smoothing, {:.0} % of its V_c) but {firmware} cannot run it: {why}",
                    fixed_pick.name,
                    100.0 * c.smoothing_mm / fixed_pick.smoothing_mm,
                    100.0 * c.vibrations_centroid / fixed_pick.vibrations_centroid.max(f64::MIN_POSITIVE),
                ));
            }
        }
    }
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
        recommendations,
        pareto,
        warnings,
        comparison,
        firmware: options.firmware,
        stages,
    })
}

/// The tuned type of each family that is best against the fixed pick:
/// dominating ones by least reference score, then the others by least
/// violation of the rule.
fn best_per_family(tuned: &[Tuned], fixed: &Measures) -> Vec<Tuned> {
    let bounds = Bounds::dominating(fixed);
    let key = |t: &Tuned| {
        let m = &t.measures;
        let s = score(m.smoothing_mm, m.vibrations);
        match domination_problem(m, fixed) {
            None => (0, s),
            Some(_) => {
                let v = (m.vibrations - bounds.vibrations).max(0.0)
                    + (m.vibrations_centroid - bounds.centroid).max(0.0)
                    + (m.smoothing_mm / bounds.smoothing_mm - 1.0).max(0.0);
                (1, v + 1e-3 * s)
            }
        }
    };
    let mut best: Vec<Tuned> = Vec::new();
    for t in tuned {
        match best
            .iter_mut()
            .find(|b| b.shaper_type.family() == t.shaper_type.family())
        {
            Some(b) => {
                let (kb, kt) = (key(b), key(t));
                if kt.0 < kb.0 || (kt.0 == kb.0 && kt.1 < kb.1) {
                    *b = t.clone();
                }
            }
            None => best.push(t.clone()),
        }
    }
    best
}

/// The points of `front` (sorted by increasing smoothing) that no other
/// point dominates in smoothing and `V_c`: fitting the design's points to
/// the firmware's limits can leave a point worse in both than another. Of
/// equal points the first is kept.
fn non_dominated(front: Vec<Candidate>) -> Vec<Candidate> {
    let mut kept: Vec<Candidate> = Vec::with_capacity(front.len());
    for c in front {
        // Sorted by smoothing: only a kept point of less V_c can stay ahead.
        if kept
            .last()
            .is_some_and(|k| k.vibrations_centroid <= c.vibrations_centroid)
        {
            continue;
        }
        // Equal smoothing and less V_c: the new point dominates the last.
        while kept
            .last()
            .is_some_and(|k| k.smoothing_mm >= c.smoothing_mm)
        {
            kept.pop();
        }
        kept.push(c);
    }
    kept
}

/// Whether `c` is the fixed pick `fixed` (its family at its frequency).
fn is_fixed_pick(c: &Candidate, fixed: &Candidate) -> bool {
    c.kind == CandidateKind::Fixed && c.name == fixed.name && c.frequency_hz == fixed.frequency_hz
}

/// One recommendation per firmware ([`Firmware::ALL`] order): the
/// candidate of least reference score among those it runs that dominate
/// `fixed`, else the fixed pick, else (a firmware that cannot run the fixed
/// pick) its runnable candidate of least score. Every candidate's
/// `left_out` gets, for each firmware that is not recommended it, why.
fn recommend(candidates: &mut [Candidate], fixed: &Candidate) -> Vec<Recommendation> {
    let mut out = Vec::new();
    for firmware in Firmware::ALL {
        let runs: Vec<Result<Runs, String>> =
            candidates.iter().map(|c| c.runs_on(firmware)).collect();
        let dominating = |i: usize| {
            runs[i].is_ok()
                && domination_problem(&candidates[i].measures(), &fixed.measures()).is_none()
        };
        let least = |keep: &dyn Fn(usize) -> bool| {
            (0..candidates.len())
                .filter(|&i| keep(i))
                .min_by(|&a, &b| candidates[a].score().total_cmp(&candidates[b].score()))
        };
        let is_fixed = |i: usize| is_fixed_pick(&candidates[i], fixed);
        // Else the fixed pick; a firmware that cannot run it gets the
        // reference scan's pick of a family it runs (Marlin: ZV).
        let chosen = least(&dominating)
            .or_else(|| least(&|i| runs[i].is_ok() && is_fixed(i)))
            .or_else(|| least(&|i| runs[i].is_ok() && candidates[i].kind == CandidateKind::Fixed))
            .or_else(|| least(&|i| runs[i].is_ok()));
        let Some(index) = chosen else {
            continue;
        };
        let chosen_name = candidates[index].name.clone();
        for (i, c) in candidates.iter_mut().enumerate() {
            if i == index {
                continue;
            }
            let why = match &runs[i] {
                Err(e) => e.clone(),
                Ok(_) => match domination_problem(&c.measures(), &fixed.measures()) {
                    Some(p) if !is_fixed_pick(c, fixed) => p,
                    _ => format!("{chosen_name} has a lower reference score"),
                },
            };
            c.left_out.insert(firmware.name(), why);
        }
        let comparison = Comparison::new(&candidates[index], fixed);
        out.push(Recommendation {
            firmware,
            candidate: candidates[index].name.clone(),
            index,
            comparison,
        });
    }
    out
}

/// The custom design: its certified front, every point fitted to
/// [`custom_limits`] and its amplitudes re-solved on the fitted times, and
/// the best refinement ([`refine`]) from `seeds` and the front's points
/// nearest the fixed pick's smoothing: the refined shaper of least
/// reference score that dominates `reference`, else the one of least
/// robust `V_c`.
fn design_custom(
    datasets: &[Spectrum],
    scorer: &Scorer,
    peaks: &[Peak],
    reference: &Measures,
    seeds: Vec<Shaper>,
    options: &TuneOptions,
    control: &Control<'_>,
) -> Result<(Vec<Shaper>, Option<Refined>), Error> {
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
    let design = custom::design_under(
        &spec,
        scorer,
        &grid,
        reference,
        options.pareto_points,
        control,
    )?;
    let limits = custom_limits();
    let front = custom::parallel(&design.front, control, |p| {
        runnable_point(p, &spec, scorer, &limits)
    })?;
    // Seeds: the given shapers within the limits, and the fitted front
    // points closest to the fixed pick's smoothing.
    let mut near: Vec<&(Shaper, Measures)> = front.iter().collect();
    near.sort_by(|a, b| {
        let d = |m: &Measures| (m.smoothing_mm / reference.smoothing_mm).ln().abs();
        d(&a.1).total_cmp(&d(&b.1))
    });
    let starts: Vec<Shaper> = seeds
        .into_iter()
        .filter(|s| s.len() <= limits.max_impulses && s.len() >= limits.min_impulses)
        .chain(near.iter().take(FRONT_SEEDS).map(|p| p.0.clone()))
        .collect();
    let bounds = Bounds::dominating(reference);
    let refined: Vec<Refined> = custom::parallel(&starts, control, |s| {
        refine(&spec, scorer, &bounds, &limits, s, control)
    })?
    .into_iter()
    .flatten()
    .filter(|r| {
        limits
            .problem(&r.shaper.times(), &r.shaper.amplitudes())
            .is_none()
    })
    .collect();
    custom::check_stop(control)?;
    let best = refined
        .iter()
        .filter(|r| domination_problem(&r.measures, reference).is_none())
        .min_by(|a, b| {
            let s = |m: &Measures| score(m.smoothing_mm, m.vibrations);
            s(&a.measures).total_cmp(&s(&b.measures))
        })
        .or_else(|| refined.iter().min_by(|a, b| a.robust.total_cmp(&b.robust)))
        .cloned();
    Ok((front.into_iter().map(|p| p.0).collect(), best))
}

/// Tuned mainline types that seed a refinement.
const TUNED_SEEDS: usize = 3;

/// Front points nearest the fixed pick's smoothing that seed a refinement.
const FRONT_SEEDS: usize = 1;

/// A front point as every custom-capable firmware can run it: merged to
/// `limits`, then its amplitudes re-solved on the merged times
/// ([`custom::polish`]); the polished shaper is kept when `limits` allow it
/// and it scores better with the centroid measure (`smoothing (V_c^1.5 +
/// 0.2 V_c + 0.01)`). Measures are re-evaluated on `scorer`'s bins at every
/// step.
fn runnable_point(
    p: &custom::DesignPoint,
    spec: &DesignSpectrum,
    scorer: &Scorer,
    limits: &CustomLimits,
) -> (Shaper, Measures) {
    let allowed = |s: &Shaper| limits.problem(&s.times(), &s.amplitudes()).is_none();
    let fitted_of = |s: &Shaper| -> Option<(Shaper, Measures)> {
        let s = if allowed(s) {
            s.clone()
        } else {
            fit(limits, s)?
        };
        let m = scorer.measure(&s).ok()?;
        Some((s, m))
    };
    let fitted = fitted_of(&p.shaper).unwrap_or_else(|| (p.shaper.clone(), p.measures));
    let centroid_score = |m: &Measures| score(m.smoothing_mm, m.vibrations_centroid);
    match custom::polish(spec, &fitted.0, p.solution.goal).and_then(|s| fitted_of(&s)) {
        Some(polished)
            if centroid_score(&polished.1) < centroid_score(&fitted.1) && allowed(&polished.0) =>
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
