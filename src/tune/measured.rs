//! From files to identified modes in one call: read every file, check that
//! they belong together, compute each dataset's scored spectrum and find its
//! peaks.

use std::path::{Path, PathBuf};

use super::input::{
    read_file, Columns, InputErrorCode, InputFile, SpectrumFile, SpectrumLayout, TuneInputError,
};
use super::measures::MAX_FREQUENCY_HZ;
use super::peaks::{identify, IdentifyOptions, Peak, WindowKernel};
use super::spectrum::{normalise, PsdChoice, RecordingSpectrum};
use super::warning::Warning;
use super::Spectrum;
use crate::firmware::Axis;
use crate::Error;

/// Everything measured: one scored spectrum per dataset, the peaks of each,
/// the axis and what the user should know.
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    /// The scored spectra (normalised as the resonance test's workflow
    /// normalises them), one per dataset. Scoring takes the worst case over
    /// them.
    pub datasets: Vec<Spectrum>,
    /// A name per dataset: the file, and for a multi-dataset spectrum file
    /// `file: column`.
    pub dataset_names: Vec<String>,
    /// Each dataset's single-axis spectra (`x`, `y`, `z`), normalised as
    /// the scored one is, when its file has them (three-axis recordings,
    /// Klipper spectrum files of axis columns); empty otherwise. For figures.
    pub axis_spectra: Vec<Vec<(PsdChoice, Spectrum)>>,
    /// The peaks of every dataset, by dataset and then frequency
    /// ([`Peak::dataset`] says whose).
    pub peaks: Vec<Peak>,
    /// The axis: from `axis`, else from the file names; None if neither says.
    pub axis: Option<Axis>,
    /// The PSD scored.
    pub psd: PsdChoice,
    /// How each dataset's PSD was normalised.
    pub normalisation: Vec<Normalisation>,
    /// Warnings from reading, the spectrum and the peak search, in that order.
    pub warnings: Vec<Warning>,
}

/// What was done to a dataset's PSD before scoring.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Normalisation {
    /// The resonance test's normalisation was applied here (recordings, and
    /// Klipper spectrum files without `shapers:` columns, however their
    /// column is chosen).
    Applied,
    /// Already normalised in the file (a Klipper spectrum file with
    /// `shapers:` columns).
    InFile,
    /// Used as written (a generic spectrum, or arrays given as `psd`).
    AsWritten,
}

impl Normalisation {
    fn of(file: &SpectrumFile) -> Self {
        match (file.normalised, file.layout) {
            (false, _) => Normalisation::Applied,
            (true, SpectrumLayout::Generic) => Normalisation::AsWritten,
            (true, _) => Normalisation::InFile,
        }
    }

    /// In words, for the table.
    pub fn describe(self) -> &'static str {
        match self {
            Normalisation::Applied => "normalised here as the resonance test needs",
            Normalisation::InFile => "normalised in the file",
            Normalisation::AsWritten => "used as written, not normalised",
        }
    }
}

/// The axis the file names agree on (an error if they disagree), overridden by `axis`.
fn resolve_axis(
    paths: &[&Path],
    axis: Option<Axis>,
    warnings: &mut Vec<Warning>,
) -> Result<Option<Axis>, TuneInputError> {
    let named: Vec<(&Path, Axis)> = paths
        .iter()
        .filter_map(|p| Axis::from_file_name(p).map(|a| (*p, a)))
        .collect();
    if let Some((first, a)) = named.first() {
        if let Some((other, b)) = named.iter().find(|(_, b)| b != a) {
            return Err(TuneInputError::new(
                InputErrorCode::AxisConflict,
                None,
                format!(
                    "expected files of one axis, found {} ({a}) and {} ({b})",
                    first.display(),
                    other.display()
                ),
                "tune each axis on its own: run once with the x files and once with the y files",
            ));
        }
    }
    let from_names = named.first().map(|(_, a)| *a);
    match (axis, from_names) {
        (Some(given), Some(name)) if given != name => {
            warnings.push(Warning::new(
                "inshape::tune::axis",
                format!("the file names say axis {name}; using `axis` = {given} as asked"),
            ));
            Ok(Some(given))
        }
        (Some(given), _) => Ok(Some(given)),
        (None, Some(name)) => Ok(Some(name)),
        (None, None) => {
            warnings.push(Warning::new(
                "inshape::tune::axis",
                "the axis is not in the file names (raw_data_x_..., resonances_y_...); give it with `axis` to get config lines for it",
            ));
            Ok(None)
        }
    }
}

/// The datasets of a spectrum file for `psd`.
fn file_datasets(
    file: &SpectrumFile,
    psd: PsdChoice,
    explicit: bool,
    warnings: &mut Vec<Warning>,
) -> Vec<(String, Spectrum)> {
    let columns: Vec<usize> = match file.layout {
        SpectrumLayout::Axes => vec![psd.index()],
        SpectrumLayout::Datasets | SpectrumLayout::Generic => {
            if explicit && psd != PsdChoice::Xyz {
                warnings.push(Warning::new(
                    "inshape::tune::psd",
                    format!(
                        "{}: the file has one PSD per dataset, so `psd` = {psd} does not apply",
                        file.source
                    ),
                ));
            }
            (0..file.columns.len()).collect()
        }
    };
    columns
        .into_iter()
        .map(|k| {
            let spectrum = Spectrum {
                frequency_hz: file.frequency_hz.clone(),
                psd: file.columns[k].values.clone(),
            };
            let spectrum = if file.normalised {
                spectrum
            } else {
                normalise(&spectrum)
            };
            let name = match file.layout {
                SpectrumLayout::Datasets => format!("{}: {}", file.source, file.columns[k].name),
                _ => file.source.clone(),
            };
            (name, spectrum)
        })
        .collect()
}

/// The single axes, in their order.
const AXES: [PsdChoice; 3] = [PsdChoice::X, PsdChoice::Y, PsdChoice::Z];

/// Fewest bins at or below [`MAX_FREQUENCY_HZ`] a spectrum needs: a peak,
/// its width and the threshold around it take several (Klipper's resonance
/// test gives 128; a tool with 10 Hz bins still gives 20).
pub(crate) const MIN_SPECTRUM_BINS: usize = 10;

/// How many times its largest neighbour a bin may hold. A measured spectrum
/// spreads every resonance over several bins (the analysis window's main
/// lobe), so a lone bin above this is a corrupt value, not a mode.
pub(crate) const MAX_SPIKE_RATIO: f64 = 1e6;

/// Whether a spectrum can support an analysis: enough bins in the scored
/// range, and no bin that alone outweighs the rest (a value a million times
/// its neighbours would set the threshold and drive the recommendation).
fn usable(file: &SpectrumFile) -> Result<(), Error> {
    let scored = file
        .frequency_hz
        .partition_point(|&f| f <= MAX_FREQUENCY_HZ);
    if scored < MIN_SPECTRUM_BINS {
        return Err(TuneInputError::new(
            InputErrorCode::TooShort,
            Some(&file.source),
            format!(
                "expected at least {MIN_SPECTRUM_BINS} bins at or below {MAX_FREQUENCY_HZ} Hz, found {scored}"
            ),
            "give the whole spectrum of the resonance test (Klipper writes 1.6 Hz bins to 200 Hz and beyond)",
        )
        .into());
    }
    for column in &file.columns {
        let v = &column.values[..scored];
        let max = v.iter().copied().fold(0.0, f64::max);
        for i in 0..scored {
            let left = if i > 0 { v[i - 1] } else { 0.0 };
            let right = v.get(i + 1).copied().unwrap_or(0.0);
            let neighbours = left.max(right);
            if v[i] >= 0.1 * max && v[i] > MAX_SPIKE_RATIO * neighbours && max > 0.0 {
                return Err(TuneInputError::new(
                    InputErrorCode::Number,
                    Some(&file.source),
                    format!(
                        "expected a spectrum, found a lone spike: column {} holds {} at {} Hz (bin {i}), more than {MAX_SPIKE_RATIO:e} times its neighbours ({})",
                        column.name,
                        crate::readable::number(v[i]),
                        crate::readable::number(file.frequency_hz[i]),
                        crate::readable::rounded(neighbours, 4)
                    ),
                    "a measured resonance spans several bins: the value is corrupt; fix or delete that row",
                )
                .into());
            }
        }
    }
    Ok(())
}

/// The single-axis spectra of a Klipper spectrum file of axis columns.
fn file_axes(file: &SpectrumFile) -> Vec<(PsdChoice, Spectrum)> {
    if file.layout != SpectrumLayout::Axes {
        return Vec::new();
    }
    AXES.iter()
        .filter_map(|&a| {
            let spectrum = Spectrum {
                frequency_hz: file.frequency_hz.clone(),
                psd: file.columns.get(a.index())?.values.clone(),
            };
            Some((
                a,
                if file.normalised {
                    spectrum
                } else {
                    normalise(&spectrum)
                },
            ))
        })
        .collect()
}

/// Reads `paths` (all recordings or all spectra, of one axis), computes the
/// scored spectrum `psd` (default `xyz`) of every dataset and identifies its
/// peaks. `axis` overrides the axis in the file names; `columns` selects how
/// files are read ([`Columns::Klipper`] for Klipper's formats).
///
/// Fails on the first unreadable or malformed file, on files of different
/// axes or kinds, and on recordings too short for one Welch segment.
pub fn load(
    paths: &[PathBuf],
    psd: Option<PsdChoice>,
    axis: Option<Axis>,
    columns: &Columns,
) -> Result<Measured, Error> {
    // Files of different axes are refused before any is read.
    let names: Vec<&Path> = paths.iter().map(PathBuf::as_path).collect();
    resolve_axis(&names, axis, &mut Vec::new())?;
    let files = paths
        .iter()
        .map(|p| read_file(Path::new(p), columns))
        .collect::<Result<Vec<_>, _>>()?;
    measure(&files, psd, axis)
}

/// The error of a tune given no file.
pub(crate) fn no_files() -> TuneInputError {
    TuneInputError::new(
        InputErrorCode::NoFiles,
        None,
        "expected at least one recording or spectrum file",
        "give the raw_data_*.csv or resonances_*.csv files of one axis or of both",
    )
}

/// [`load`] for inputs already read (or built from arrays with
/// [`crate::tune::input::Recording::new`] and
/// [`crate::tune::input::SpectrumFile::new`]): the axis from `axis`, else from
/// the inputs' sources as file names.
pub fn measure(
    files: &[InputFile],
    psd: Option<PsdChoice>,
    axis: Option<Axis>,
) -> Result<Measured, Error> {
    if files.is_empty() {
        return Err(no_files().into());
    }
    let sources: Vec<&Path> = files
        .iter()
        .map(|f| match f {
            InputFile::Recording(r) => Path::new(&r.source),
            InputFile::Spectrum(s) => Path::new(&s.source),
        })
        .collect();
    let mut warnings = Vec::new();
    let axis = resolve_axis(&sources, axis, &mut warnings)?;
    let choice = psd.unwrap_or_default();
    let recordings = files
        .iter()
        .filter(|f| matches!(f, InputFile::Recording(_)))
        .count();
    if recordings != 0 && recordings != files.len() {
        return Err(TuneInputError::new(
            InputErrorCode::MixedKinds,
            None,
            format!(
                "expected only recordings or only spectra, found {recordings} recording(s) and {} spectrum file(s)",
                files.len() - recordings
            ),
            "give either the raw_data_*.csv files or the resonances_*.csv files",
        ).into());
    }
    let mut named: Vec<(String, Spectrum, Option<WindowKernel>)> = Vec::new();
    let mut axis_spectra = Vec::new();
    let mut normalisation = Vec::new();
    for file in files {
        match file {
            InputFile::Recording(r) => {
                warnings.extend(r.warnings());
                let spectra = RecordingSpectrum::of(r)?;
                let bin = spectra.sample_rate / spectra.segment_length as f64;
                let kernel = WindowKernel::kaiser(spectra.segment_length, bin);
                named.push((r.source.clone(), spectra.normalised(choice), Some(kernel)));
                normalisation.push(Normalisation::Applied);
                axis_spectra.push(if spectra.channels.len() == AXES.len() {
                    AXES.iter().map(|&a| (a, spectra.normalised(a))).collect()
                } else {
                    Vec::new()
                });
            }
            InputFile::Spectrum(s) => {
                usable(s)?;
                for (name, spectrum) in file_datasets(s, choice, psd.is_some(), &mut warnings) {
                    named.push((name, spectrum, None));
                    axis_spectra.push(file_axes(s));
                    normalisation.push(Normalisation::of(s));
                }
            }
        }
    }
    let mut peaks = Vec::new();
    for (index, (name, spectrum, kernel)) in named.iter().enumerate() {
        let options = IdentifyOptions {
            kernel: kernel.clone(),
            ..IdentifyOptions::default()
        };
        let found = identify(spectrum, &options);
        peaks.extend(found.peaks.into_iter().map(|p| Peak {
            dataset: index,
            ..p
        }));
        warnings.extend(found.warnings.into_iter().map(|w| Warning {
            message: format!("{name}: {}", w.message),
            ..w
        }));
    }
    let (dataset_names, datasets) = named.into_iter().map(|(n, s, _)| (n, s)).unzip();
    Ok(Measured {
        datasets,
        dataset_names,
        axis_spectra,
        peaks,
        axis,
        psd: choice,
        normalisation,
        warnings,
    })
}
