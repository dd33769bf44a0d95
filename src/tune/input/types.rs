//! What a measurement file holds once read: recordings (times and channels,
//! with their gaps) and spectra (bins and PSD columns), checked on
//! construction.

use std::ops::Range;

use super::error::{InputErrorCode, TuneInputError};
use crate::tune::warning::Warning;
use crate::Error;

/// Intervals longer than this many times the median interval are gaps.
pub(crate) const GAP_FACTOR: f64 = 1.5;
/// Sample rates the resonance test's accelerometers use, Hz.
pub(crate) const USUAL_SAMPLE_RATES: Range<f64> = 400.0..6400.0;
/// Sample rates outside this range are taken as a time column in the wrong
/// unit, Hz.
const PLAUSIBLE_SAMPLE_RATES: Range<f64> = 200.0..100_000.0;

/// The error for a time that does not come after the one before it (at
/// `line` of `source`, where there is one).
pub(super) fn time_order_error(
    source: &str,
    line: Option<usize>,
    before: f64,
    found: f64,
) -> TuneInputError {
    TuneInputError {
        line,
        column: line.map(|_| 1),
        ..TuneInputError::new(
            InputErrorCode::Order,
            Some(source),
            format!("expected a time after {before:.6} s, found {found:.6} s (time must increase)"),
            "recordings from several runs cannot be concatenated: give each as its own file",
        )
    }
}

/// A named series of values (an acceleration axis or a PSD column).
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// The column's name (`accel_x`, `psd_xyz`, a dataset name, ...).
    pub name: String,
    /// One value per sample or bin.
    pub values: Vec<f64>,
}

/// Dropped samples: an interval longer than 1.5 times the median.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gap {
    /// Line of the first sample after the gap (None for a recording not read from a file).
    pub line: Option<usize>,
    /// Index of the first sample after the gap.
    pub index: usize,
    /// Time of the last sample before the gap, s.
    pub time_s: f64,
    /// Length of the interval, s.
    pub duration_s: f64,
}

/// Which format a recording was read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RecordingFormat {
    /// Klipper's raw accelerometer CSV: channels `accel_x`, `accel_y`, `accel_z`.
    KlipperRaw,
    /// A generic CSV with one acceleration channel.
    Generic,
}

/// An accelerometer recording: sample times and one or three channels.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The file as named by the caller.
    pub source: String,
    /// The format it was read from.
    pub format: RecordingFormat,
    /// Sample times, s, strictly increasing.
    pub time: Vec<f64>,
    /// `accel_x`, `accel_y`, `accel_z` for Klipper's format; one for a generic CSV.
    pub channels: Vec<Channel>,
    /// Gaps found in `time`, in order.
    pub gaps: Vec<Gap>,
}

impl Recording {
    /// A recording from its parts, finding its gaps. `lines` holds each
    /// sample's line in the file (for the gaps' locations; may be empty).
    ///
    /// Fails if `time` is not strictly increasing and finite, a channel's
    /// length differs from `time`'s, there are fewer than 2 samples, or the
    /// sample rate is implausible (a time column not in seconds).
    pub fn new(
        source: &str,
        format: RecordingFormat,
        time: Vec<f64>,
        channels: Vec<Channel>,
        lines: &[usize],
    ) -> Result<Self, Error> {
        let whole = |code, message: String, help: &str| {
            TuneInputError::new(code, Some(source), message, help)
        };
        if time.len() < 2 {
            return Err(whole(
                InputErrorCode::TooShort,
                format!("expected at least 2 samples, found {}", time.len()),
                "record for longer: the resonance test takes about 130 s",
            )
            .into());
        }
        if let Some(c) = channels.iter().find(|c| c.values.len() != time.len()) {
            return Err(whole(
                InputErrorCode::FieldCount,
                format!(
                    "channel {} has {} values for {} times",
                    c.name,
                    c.values.len(),
                    time.len()
                ),
                "every channel needs one value per time",
            )
            .into());
        }
        let mut intervals: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
        if let Some(i) = intervals.iter().position(|d| !(d.is_finite() && *d > 0.0)) {
            let line = lines.get(i + 1).copied();
            return Err(time_order_error(source, line, time[i], time[i + 1]).into());
        }
        let middle = intervals.len() / 2;
        let median = *intervals.select_nth_unstable_by(middle, f64::total_cmp).1;
        let gaps = time
            .windows(2)
            .enumerate()
            .filter(|(_, w)| w[1] - w[0] > GAP_FACTOR * median)
            .map(|(i, w)| Gap {
                line: lines.get(i + 1).copied(),
                index: i + 1,
                time_s: w[0],
                duration_s: w[1] - w[0],
            })
            .collect();
        let recording = Self {
            source: source.to_owned(),
            format,
            time,
            channels,
            gaps,
        };
        let rate = recording.sample_rate();
        if !PLAUSIBLE_SAMPLE_RATES.contains(&rate) {
            return Err(whole(
                InputErrorCode::SampleRate,
                format!(
                    "the times give a sample rate of {rate:.4} Hz; accelerometers record at {:.0} to {:.0} Hz",
                    USUAL_SAMPLE_RATES.start, USUAL_SAMPLE_RATES.end
                ),
                "the time column must be in seconds (not milliseconds or clock ticks)",
            ).into());
        }
        Ok(recording)
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Whether there are no samples (never true for a recording that was read).
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// The sample ranges between gaps.
    pub fn runs(&self) -> Vec<Range<usize>> {
        let mut starts = vec![0];
        starts.extend(self.gaps.iter().map(|g| g.index));
        starts.push(self.time.len());
        starts.windows(2).map(|w| w[0]..w[1]).collect()
    }

    /// The sample rate as the reference workflow defines it, samples over
    /// span, `N / (t_last - t_first)`; with gaps, over the runs between them,
    /// `sum N_i / sum (t_last,i - t_first,i)`, so dropped samples do not lower it.
    pub fn sample_rate(&self) -> f64 {
        let (count, span) = self.runs().iter().fold((0usize, 0.0), |(n, s), r| {
            (n + r.len(), s + self.time[r.end - 1] - self.time[r.start])
        });
        count as f64 / span
    }

    /// Warnings about the recording: gaps, an unusual sample rate.
    pub fn warnings(&self) -> Vec<Warning> {
        let mut out = Vec::new();
        if let Some(worst) = self
            .gaps
            .iter()
            .max_by(|a, b| a.duration_s.total_cmp(&b.duration_s))
        {
            let lost: f64 = self.gaps.iter().map(|g| g.duration_s).sum();
            out.push(Warning::new(
                "inshape::tune::gaps",
                format!(
                    "{}: {} gap(s) in the recording ({:.3} s in all, the longest {:.1} ms after {:.6} s{}); \
                     the spectrum is computed over the {} runs between them, so no segment straddles a gap; \
                     what a sweep excited during a gap is missing from the spectrum",
                    self.source,
                    self.gaps.len(),
                    lost,
                    1e3 * worst.duration_s,
                    worst.time_s,
                    worst.line.map_or(String::new(), |l| format!(", line {l}")),
                    self.gaps.len() + 1
                ),
            ));
        }
        let rate = self.sample_rate();
        if !(0.95 * USUAL_SAMPLE_RATES.start..=1.05 * USUAL_SAMPLE_RATES.end).contains(&rate) {
            out.push(Warning::new(
                "inshape::tune::sample_rate",
                format!(
                    "{}: sample rate {rate:.1} Hz is outside the usual {:.0} to {:.0} Hz",
                    self.source, USUAL_SAMPLE_RATES.start, USUAL_SAMPLE_RATES.end
                ),
            ));
        }
        out
    }
}

/// How a spectrum file's PSD columns are organised.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpectrumLayout {
    /// `psd_x,psd_y,psd_z,psd_xyz`: one dataset, four columns.
    Axes,
    /// One column per dataset, named in the header.
    Datasets,
    /// A generic CSV's single PSD column.
    Generic,
}

/// A `shapers:` column of a spectrum file: `name(frequency)` and its values
/// (the shaper's response at each bin, as the writing tool computed it).
#[derive(Debug, Clone, PartialEq)]
pub struct ShaperColumn {
    /// Shaper name, e.g. `mzv`.
    pub name: String,
    /// Shaper frequency, Hz.
    pub frequency_hz: f64,
    /// One value per bin.
    pub values: Vec<f64>,
}

/// A spectrum CSV as read.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectrumFile {
    /// The file as named by the caller.
    pub source: String,
    /// How the PSD columns are organised.
    pub layout: SpectrumLayout,
    /// Bin frequencies, Hz, strictly increasing, >= 0.
    pub frequency_hz: Vec<f64>,
    /// The PSD columns (>= 0), in file order: `psd_x, psd_y, psd_z, psd_xyz`
    /// for [`SpectrumLayout::Axes`].
    pub columns: Vec<Channel>,
    /// Whether the PSD already carries the resonance test's normalisation
    /// (Klipper files with `shapers:` columns, and generic spectra, which are
    /// used as written).
    pub normalised: bool,
    /// The `shapers:` columns, if any.
    pub shapers: Vec<ShaperColumn>,
}

impl SpectrumFile {
    /// A spectrum from its parts (e.g. arrays handed over by a caller, with no
    /// `shapers:` columns), checked as the CSV reader checks rows: at least one
    /// bin, frequencies finite, >= 0 and strictly increasing, every PSD value
    /// finite and >= 0, one value per bin in every column. Errors name
    /// `source`, the column and the bin index.
    pub fn new(
        source: &str,
        layout: SpectrumLayout,
        frequency_hz: Vec<f64>,
        columns: Vec<Channel>,
        normalised: bool,
    ) -> Result<Self, Error> {
        let error = |code, message: String, help: &str| {
            Error::from(TuneInputError::new(code, Some(source), message, help))
        };
        if frequency_hz.is_empty() || columns.is_empty() {
            return Err(error(
                InputErrorCode::NoData,
                format!(
                    "expected at least one bin and one PSD column, found {} bins and {} columns",
                    frequency_hz.len(),
                    columns.len()
                ),
                "give the spectrum's frequencies and its PSD values",
            ));
        }
        for (i, &f) in frequency_hz.iter().enumerate() {
            if !(f.is_finite() && f >= 0.0) {
                return Err(error(
                    InputErrorCode::Number,
                    format!("expected a frequency >= 0 at bin {i}, found {f}"),
                    "frequencies are in Hz, finite and not negative",
                ));
            }
            if i > 0 && f <= frequency_hz[i - 1] {
                return Err(error(
                    InputErrorCode::Order,
                    format!(
                        "expected a frequency above {} at bin {i}, found {f} (frequencies must increase)",
                        frequency_hz[i - 1]
                    ),
                    "sort the bins by frequency and remove repeated ones",
                ));
            }
        }
        for c in &columns {
            if c.values.len() != frequency_hz.len() {
                return Err(error(
                    InputErrorCode::FieldCount,
                    format!(
                        "column {} has {} values for {} bins",
                        c.name,
                        c.values.len(),
                        frequency_hz.len()
                    ),
                    "every PSD column needs one value per frequency",
                ));
            }
            if let Some(i) = c.values.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err(error(
                    InputErrorCode::Number,
                    format!(
                        "expected a PSD >= 0 in column {} at bin {i}, found {}",
                        c.name, c.values[i]
                    ),
                    "a power spectral density is finite and not negative",
                ));
            }
        }
        Ok(Self {
            source: source.to_owned(),
            layout,
            frequency_hz,
            columns,
            normalised,
            shapers: Vec::new(),
        })
    }
}

/// What a file held.
#[derive(Debug, Clone, PartialEq)]
pub enum InputFile {
    /// An accelerometer recording.
    Recording(Recording),
    /// A spectrum.
    Spectrum(SpectrumFile),
}
