//! A whole tune of read inputs, one result per machine axis: what
//! `inshape tune`, `inshape.tune` and the server print, composed once.
//!
//! Files are grouped by the axis their names give (`raw_data_x_...`,
//! `resonances_y_...`), or all under `--axis`; files of one axis are scored
//! worst case over them. Each axis gets its own [`TuneResult`]. A shared
//! result, one shaper designed for the worst case over both axes' spectra,
//! is added for RepRapFirmware (whose `M593` shapes every axis with one
//! shaper) and on request ([`TuneRequest::shared`]); each axis's measures
//! of that shaper are reported with it.
//!
//! The axis is never guessed: without an axis in the file names and without
//! [`TuneRequest::axis`], no configuration text is written (each candidate's
//! `config_problem` says how to get it).
//!
//! JSON: one axis gives the single-axis object `R` (docs/tune.md); several
//! give `{"axes": {"x": R, "y": R}, "shared": R or null, "config": ...,
//! "config_problem": ..., "warnings": [...]}`.

use std::collections::BTreeMap;
use std::time::Instant;

use serde::Serialize;

use crate::firmware::Axis;
use crate::solve::RunOptions;
use crate::tune::config::{self, commented};
use crate::tune::firmware::Firmware;
use crate::tune::input::{InputErrorCode, InputFile, TuneInputError};
use crate::tune::measured::{measure, no_files, Measured, Normalisation};
use crate::tune::measures::Scorer;
use crate::tune::peaks::Peak;
use crate::tune::result::{Candidate, CandidateKind, TuneResult};
use crate::tune::run::{tune, TuneOptions};
use crate::tune::spectrum::PsdChoice;
use crate::Error;

/// What to tune and how (the command line's options, files already read).
#[derive(Debug, Clone, Default)]
#[non_exhaustive]
pub struct TuneRequest {
    /// The PSD of a recording that is scored (default `xyz`).
    pub psd: Option<PsdChoice>,
    /// The axis of every file, overriding their names.
    pub axis: Option<Axis>,
    /// Design one shaper for every axis (always so for RepRapFirmware).
    pub shared: bool,
    /// Write the configuration of this custom front point (1-based, by
    /// increasing smoothing) instead of the recommendation.
    pub point: Option<usize>,
    /// The tune's options (firmware, drift, trade-off, deadline, ...).
    pub options: TuneOptions,
}

impl TuneRequest {
    /// A request with `options` and the defaults otherwise.
    pub fn new(options: TuneOptions) -> Self {
        Self {
            options,
            ..Self::default()
        }
    }

    /// Sets [`Self::psd`].
    pub fn with_psd(mut self, psd: Option<PsdChoice>) -> Self {
        self.psd = psd;
        self
    }

    /// Sets [`Self::axis`].
    pub fn with_axis(mut self, axis: Option<Axis>) -> Self {
        self.axis = axis;
        self
    }

    /// Sets [`Self::shared`].
    pub fn with_shared(mut self, shared: bool) -> Self {
        self.shared = shared;
        self
    }

    /// Sets [`Self::point`].
    pub fn with_point(mut self, point: Option<usize>) -> Self {
        self.point = point;
        self
    }
}

/// One axis's tune: what was measured and what was found.
#[derive(Debug, Clone)]
pub struct AxisTune {
    /// The axis (None when neither the file names nor the request say).
    pub axis: Option<Axis>,
    /// The spectra and peaks.
    pub measured: Measured,
    /// The result, with each candidate's configuration text.
    pub result: TuneResult,
}

/// The one shaper for every axis, with each axis's measures of it.
#[derive(Debug, Clone)]
pub struct SharedTune {
    /// Every axis's spectra and peaks together, in axis order, as the
    /// shared result was scored (a peak's `dataset` indexes these; `axis`
    /// is None: it is every axis; no warnings: each axis has its own).
    pub measured: Measured,
    /// The result over every axis's spectra (worst case).
    pub result: TuneResult,
    /// Each axis's measures of the configured shaper.
    pub per_axis: Vec<(Axis, AxisMeasures)>,
}

/// The measures of one shaper on one axis's spectra.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AxisMeasures {
    /// Remaining vibrations, reference measure (fraction).
    pub vibrations: f64,
    /// Remaining vibrations with the centroid clock (fraction).
    pub vibrations_centroid: f64,
    /// Smoothing, mm.
    pub smoothing_mm: f64,
}

/// Everything a tune of files found.
#[derive(Debug, Clone)]
pub struct TuneReport {
    /// The firmware the configuration is for (`None`: every firmware, no
    /// configuration).
    pub firmware: Option<Firmware>,
    /// One tune per axis, in axis order.
    pub axes: Vec<AxisTune>,
    /// The one shaper for every axis (RepRapFirmware, or on request).
    pub shared: Option<SharedTune>,
    /// The paste: one section for every axis tuned, or why there is none.
    pub config: Result<String, String>,
    /// The custom front point configured instead of the recommendation.
    pub point: Option<usize>,
    /// Every warning, reading's first, in order.
    pub warnings: Vec<String>,
    /// The options as given, for the JSON's echo.
    pub echo: OptionsEcho,
    /// One line per stage with its wall time and counts (`-v`), in order.
    pub stages: Vec<String>,
}

/// The options a result was computed with (the JSON's `options`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OptionsEcho {
    /// `--firmware` (`all`: every firmware).
    pub firmware: &'static str,
    /// `--axis` (null: from the file names).
    pub axis: Option<Axis>,
    /// `--psd`.
    pub psd: PsdChoice,
    /// `--drift`.
    pub drift: f64,
    /// `--shared`.
    pub shared: bool,
    /// `--point` (null: the recommendation).
    pub point: Option<usize>,
    /// `--max-smoothing`, mm (null: none).
    pub max_smoothing: Option<f64>,
    /// `--max-vibrations`, fraction (null: none).
    pub max_vibrations: Option<f64>,
    /// `--scv`, mm/s.
    pub scv: f64,
    /// `--accel`, mm/s².
    pub accel: f64,
}

/// The files of one axis (None: not known).
type AxisFiles = (Option<Axis>, Vec<InputFile>);

/// Files grouped by axis: `(axis, files)` in axis order (one group of
/// `None` when no file names its axis and the request does not say).
fn group_by_axis(
    files: Vec<InputFile>,
    axis: Option<Axis>,
) -> Result<Vec<AxisFiles>, TuneInputError> {
    if files.is_empty() {
        return Err(no_files());
    }
    let source = |f: &InputFile| match f {
        InputFile::Recording(r) => r.source.clone(),
        InputFile::Spectrum(s) => s.source.clone(),
    };
    let named: Vec<Option<Axis>> = files
        .iter()
        .map(|f| Axis::from_file_name(std::path::Path::new(&source(f))))
        .collect();
    let distinct = |a: Axis| named.contains(&Some(a));
    if let Some(given) = axis {
        if distinct(Axis::X) && distinct(Axis::Y) {
            return Err(TuneInputError::new(
                InputErrorCode::AxisConflict,
                None,
                format!(
                    "`axis` = {given} applies to every file, but the file names say x and y"
                ),
                "drop `axis` to tune each axis from its own files, or give only the files of one axis",
            ));
        }
        return Ok(vec![(Some(given), files)]);
    }
    if let (Some(k), true) = (
        named.iter().position(Option::is_none),
        named.iter().any(Option::is_some),
    ) {
        let with = named.iter().position(Option::is_some).unwrap_or(0);
        return Err(TuneInputError::new(
            InputErrorCode::AxisConflict,
            None,
            format!(
                "{} names its axis but {} does not",
                source(&files[with]),
                source(&files[k])
            ),
            "give `axis` for files whose names do not say it, and tune those on their own",
        ));
    }
    let mut groups: Vec<AxisFiles> = Vec::new();
    for (file, axis) in files.into_iter().zip(named) {
        match groups.iter_mut().find(|(a, _)| *a == axis) {
            Some((_, g)) => g.push(file),
            None => groups.push((axis, vec![file])),
        }
    }
    groups.sort_by_key(|(a, _)| a.map(|a| a == Axis::Y));
    Ok(groups)
}

/// Why no configuration text is written for every firmware.
const EVERY_FIRMWARE: &str = "no configuration is written for `firmware` = all (what each firmware gets is listed); choose one firmware (e.g. --firmware klipper) for its configuration lines";

/// Why an axis's configuration text is withheld.
const NO_AXIS: &str = "the axis is not known: the file names do not say it (raw_data_x_..., resonances_y_...); rerun with --axis x or --axis y to get the configuration";

/// What is configured for a result on `firmware`: front point `point`
/// (1-based) if asked, else the recommendation when the firmware runs it,
/// else (Marlin) its ZV pick; for every firmware (`None`), the
/// recommendation shown (mainline Klipper's), whose text is withheld.
pub fn configured(
    result: &TuneResult,
    firmware: Option<Firmware>,
    point: Option<usize>,
) -> Result<&Candidate, String> {
    if let Some(k) = point {
        return result.pareto.get(k.wrapping_sub(1)).ok_or_else(|| {
            format!(
                "there is no custom front point {k}: the front has {} (1 to {})",
                result.pareto.len(),
                result.pareto.len()
            )
        });
    }
    let recommended = result.recommendation();
    if recommended.config.is_some() || firmware != Some(Firmware::Marlin) {
        return Ok(recommended);
    }
    result
        .candidates
        .iter()
        .find(|c| c.name == "zv" && c.config.is_some())
        .ok_or_else(|| "Marlin's M593 runs only ZV, and no ZV candidate was scanned".to_string())
}

/// Fills every candidate's configuration text for `axis` on `firmware`.
fn attach(result: &mut TuneResult, firmware: Option<Firmware>, axis: Option<Axis>) {
    fill_configs(result, |c| match (firmware, axis) {
        (None, _) => Err(EVERY_FIRMWARE.to_string()),
        (_, None) => Err(NO_AXIS.to_string()),
        (Some(firmware), Some(axis)) => {
            config::candidate_config(firmware, axis, c).map_err(|e| e.to_string())
        }
    });
}

/// Sets every candidate's configuration text (or the reason it has none)
/// to what `text` makes of it: the scanned ones, the front, the fixed pick
/// and the custom one.
fn fill_configs(result: &mut TuneResult, text: impl Fn(&Candidate) -> Result<String, String>) {
    let fill = |c: &mut Candidate| {
        (c.config, c.config_problem) = match text(c) {
            Ok(t) => (Some(t), None),
            Err(e) => (None, Some(e)),
        };
    };
    result.candidates.iter_mut().for_each(fill);
    result.pareto.iter_mut().for_each(fill);
    fill(&mut result.fixed_pick);
    if let Some(c) = result.custom.as_mut() {
        fill(c);
    }
}

/// Tunes `files` (already read) as `request` says: see the module docs.
/// `run`'s time limit bounds the whole report (every axis and the shared
/// shaper), counted from this call.
pub fn run(
    files: Vec<InputFile>,
    request: &TuneRequest,
    run: &RunOptions,
) -> Result<TuneReport, Error> {
    let run = &match run.timeout() {
        Some(t) => run.clone().with_deadline(Instant::now() + t),
        None => run.clone(),
    };
    let firmware = request.options.firmware;
    let groups = group_by_axis(files, request.axis)?;
    let several = groups.len() > 1;
    let mut warnings = Vec::new();
    let mut axes = Vec::new();
    let mut stages = Vec::new();
    for (axis, files) in groups {
        let label = |stage: &str| match (axis, several) {
            (Some(a), true) => format!("axis {a}: {stage}"),
            _ => stage.to_string(),
        };
        let started = Instant::now();
        let measured = measure(&files, request.psd, axis)?;
        stages.push(format!(
            "{}: {:.3} s, {} dataset(s), {} bins, {} peak(s)",
            label("spectrum and peaks"),
            started.elapsed().as_secs_f64(),
            measured.datasets.len(),
            measured
                .datasets
                .iter()
                .map(|d| d.frequency_hz.len())
                .sum::<usize>(),
            measured.peaks.len()
        ));
        let mut result = tune(
            &measured.datasets,
            measured.peaks.clone(),
            &request.options,
            run,
        )?;
        stages.extend(result.stages.iter().map(|s| label(&s.to_string())));
        // Reading and peak warnings first, as they happened.
        let mut all: Vec<String> = measured
            .warnings
            .iter()
            .map(|w| w.message.clone())
            .collect();
        all.append(&mut result.warnings);
        result.warnings = all;
        warnings.extend(result.warnings.iter().map(|w| match (axis, several) {
            (Some(a), true) => format!("axis {a}: {w}"),
            _ => w.clone(),
        }));
        attach(&mut result, firmware, axis);
        axes.push(AxisTune {
            axis,
            measured,
            result,
        });
    }
    let shared = if several && (request.shared || firmware.is_some_and(Firmware::shapes_every_axis))
    {
        Some(shared_tune(
            &axes,
            request,
            run,
            &mut warnings,
            &mut stages,
        )?)
    } else {
        None
    };
    if let Some(k) = request.point {
        let fronts = axes
            .iter()
            .map(|a| &a.result)
            .chain(shared.as_ref().map(|s| &s.result));
        if let Some(short) = fronts.map(|r| r.pareto.len()).find(|&n| k > n) {
            return Err(Error::Usage {
                message: format!("`point` = {k}, but the custom front has {short} points"),
                help: format!(
                    "give a point from 1 to {short} (the table lists the front with its indices)"
                ),
            });
        }
    }
    let config = paste(&axes, shared.as_ref(), firmware, request.point);
    if firmware.is_some_and(Firmware::shapes_every_axis) && !several && config.is_ok() {
        let note = "RepRapFirmware's M593 shapes every axis with this one shaper, tuned from one axis's measurement: measure the other axis too and tune both files together";
        warnings.push(note.into());
        axes[0].result.warnings.push(note.into());
    }
    let o = &request.options;
    let echo = OptionsEcho {
        firmware: Firmware::choice_name(firmware),
        axis: request.axis,
        psd: request.psd.unwrap_or_default(),
        drift: o.drift,
        shared: request.shared,
        point: request.point,
        max_smoothing: o.max_smoothing,
        max_vibrations: o.max_vibrations,
        scv: o.scv,
        accel: o.accel,
    };
    Ok(TuneReport {
        firmware,
        axes,
        shared,
        config,
        point: request.point,
        warnings,
        echo,
        stages,
    })
}

fn shared_tune(
    axes: &[AxisTune],
    request: &TuneRequest,
    run: &RunOptions,
    warnings: &mut Vec<String>,
    stages: &mut Vec<String>,
) -> Result<SharedTune, Error> {
    let measured = together(axes);
    let mut result = tune(
        &measured.datasets,
        measured.peaks.clone(),
        &request.options,
        run,
    )?;
    warnings.extend(result.warnings.iter().map(|w| format!("shared: {w}")));
    stages.extend(result.stages.iter().map(|s| format!("shared: {s}")));
    let firmware = request.options.firmware;
    // The shared shaper is configured for every axis: its text is the
    // section of all of them.
    let all: Vec<Axis> = axes.iter().filter_map(|a| a.axis).collect();
    fill_configs(&mut result, |c| {
        let picks: Vec<(Axis, &Candidate)> = all.iter().map(|&a| (a, c)).collect();
        match firmware {
            Some(firmware) => config::section(firmware, &picks).map_err(|e| e.to_string()),
            None => Err(EVERY_FIRMWARE.to_string()),
        }
    });
    let chosen = configured(&result, firmware, request.point)
        .ok()
        .and_then(Candidate::to_shaper);
    let mut per_axis = Vec::new();
    if let Some(shaper) = chosen {
        for a in axes {
            let (Some(axis), Ok(scorer)) = (a.axis, Scorer::new(&a.measured.datasets)) else {
                continue;
            };
            let m = scorer.measure(&shaper)?;
            per_axis.push((
                axis,
                AxisMeasures {
                    vibrations: m.vibrations,
                    vibrations_centroid: m.vibrations_centroid,
                    smoothing_mm: m.smoothing_mm,
                },
            ));
        }
    }
    Ok(SharedTune {
        measured,
        result,
        per_axis,
    })
}

/// Every axis's measurements as one (see [`SharedTune::measured`]).
fn together(axes: &[AxisTune]) -> Measured {
    let mut all = Measured {
        datasets: Vec::new(),
        dataset_names: Vec::new(),
        axis_spectra: Vec::new(),
        peaks: Vec::new(),
        axis: None,
        psd: axes.first().map(|a| a.measured.psd).unwrap_or_default(),
        normalisation: Vec::new(),
        warnings: Vec::new(),
    };
    for a in axes {
        let m = &a.measured;
        let offset = all.datasets.len();
        all.peaks.extend(m.peaks.iter().map(|p| Peak {
            dataset: p.dataset + offset,
            ..p.clone()
        }));
        all.datasets.extend(m.datasets.iter().cloned());
        all.dataset_names.extend(m.dataset_names.iter().cloned());
        all.axis_spectra.extend(m.axis_spectra.iter().cloned());
        all.normalisation.extend(m.normalisation.iter().copied());
    }
    all
}

/// The one paste of a report.
fn paste(
    axes: &[AxisTune],
    shared: Option<&SharedTune>,
    firmware: Option<Firmware>,
    point: Option<usize>,
) -> Result<String, String> {
    let Some(firmware) = firmware else {
        return Err(EVERY_FIRMWARE.to_string());
    };
    if let Some(s) = shared {
        return configured(&s.result, Some(firmware), point)
            .and_then(|c| c.config.clone().ok_or_else(|| problem(c)));
    }
    let mut picks = Vec::new();
    for a in axes {
        let axis = a.axis.ok_or_else(|| NO_AXIS.to_string())?;
        let c = configured(&a.result, Some(firmware), point)?;
        if c.config.is_none() {
            return Err(problem(c));
        }
        picks.push((axis, c));
    }
    config::section(firmware, &picks).map_err(|e| e.to_string())
}

fn problem(c: &Candidate) -> String {
    c.config_problem
        .clone()
        .unwrap_or_else(|| "no configuration text".into())
}

/// One result as JSON (`R`): the result's fields, then what the report adds.
#[derive(Serialize)]
struct ResultJson<'a> {
    #[serde(flatten)]
    result: &'a TuneResult,
    axis: Option<Axis>,
    datasets: Vec<DatasetJson<'a>>,
    config: Option<&'a str>,
    config_problem: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    per_axis: Option<BTreeMap<String, AxisMeasures>>,
    options: &'a OptionsEcho,
}

/// One dataset's name and what was done to its PSD.
#[derive(Serialize)]
struct DatasetJson<'a> {
    name: &'a str,
    normalisation: Normalisation,
}

#[derive(Serialize)]
struct ReportJson<'a> {
    axes: BTreeMap<String, ResultJson<'a>>,
    shared: Option<ResultJson<'a>>,
    config: Option<&'a str>,
    config_problem: Option<&'a str>,
    warnings: &'a [String],
    options: &'a OptionsEcho,
}

impl TuneReport {
    /// The configured candidate of an axis's result (see [`configured`]).
    pub fn configured_of<'a>(&self, result: &'a TuneResult) -> Result<&'a Candidate, String> {
        configured(result, self.firmware, self.point)
    }

    fn axis_json<'a>(&'a self, a: &'a AxisTune) -> ResultJson<'a> {
        let (config, config_problem) = self.own_config(&a.result);
        ResultJson {
            result: &a.result,
            axis: a.axis,
            datasets: a
                .measured
                .dataset_names
                .iter()
                .zip(&a.measured.normalisation)
                .map(|(name, &normalisation)| DatasetJson {
                    name,
                    normalisation,
                })
                .collect(),
            config,
            config_problem,
            per_axis: None,
            options: &self.echo,
        }
    }

    /// A result's own paste (its configured candidate's text).
    fn own_config<'a>(&self, result: &'a TuneResult) -> (Option<&'a str>, Option<&'a str>) {
        match configured(result, self.firmware, self.point) {
            Ok(c) => (c.config.as_deref(), c.config_problem.as_deref()),
            Err(_) => (None, Some("no candidate to configure")),
        }
    }

    /// The JSON contract (pretty-printed, trailing newline): `R` for one
    /// axis, `{"axes", "shared", ...}` for several.
    pub fn to_json(&self) -> String {
        let text = if let [one] = self.axes.as_slice() {
            serde_json::to_string_pretty(&self.axis_json(one))
        } else {
            let shared = self.shared.as_ref().map(|s| {
                let (config, config_problem) = self.own_config(&s.result);
                ResultJson {
                    result: &s.result,
                    axis: None,
                    datasets: Vec::new(),
                    config,
                    config_problem,
                    per_axis: Some(
                        s.per_axis
                            .iter()
                            .map(|(a, m)| (a.to_string(), *m))
                            .collect(),
                    ),
                    options: &self.echo,
                }
            });
            let (config, config_problem) = match &self.config {
                Ok(t) => (Some(t.as_str()), None),
                Err(e) => (None, Some(e.as_str())),
            };
            serde_json::to_string_pretty(&ReportJson {
                axes: self
                    .axes
                    .iter()
                    .map(|a| {
                        (
                            a.axis
                                .map_or_else(|| "unknown".to_string(), |x| x.to_string()),
                            self.axis_json(a),
                        )
                    })
                    .collect(),
                shared,
                config,
                config_problem,
                warnings: &self.warnings,
                options: &self.echo,
            })
        };
        // Plain numbers and strings: serialising cannot fail.
        text.unwrap_or_default() + "\n"
    }

    /// The paste's alternatives, commented out: the custom shaper for a
    /// firmware that runs it when it beats what this firmware runs.
    pub fn alternatives(&self) -> String {
        let mut out = String::new();
        if self.firmware != Some(Firmware::Klipper) || self.shared.is_some() || self.point.is_some()
        {
            return out;
        }
        let mut picks = Vec::new();
        for a in &self.axes {
            let (Some(axis), Some(fork)) =
                (a.axis, a.result.recommendation_for(Firmware::KlipperFork))
            else {
                return out;
            };
            let custom = &a.result.candidates[fork.index];
            if !fork.comparison.dominates || custom.kind != CandidateKind::Custom {
                return out;
            }
            picks.push((axis, custom));
        }
        if let Ok(text) = config::section(Firmware::KlipperFork, &picks) {
            out.push_str(&commented(
                Firmware::Klipper,
                "the custom shaper, which beats the fixed pick, for the Klipper fork with custom shapers (--firmware klipper-fork):",
            ));
            out.push_str(&commented(Firmware::Klipper, &text));
        }
        out
    }
}
