//! Reading measurements: Klipper's raw accelerometer CSV, Klipper's spectrum
//! CSV (single- and multi-dataset), and generic CSVs with explicit columns.
//!
//! # Formats
//!
//! **Raw accelerometer recording** (what `ACCELEROMETER_MEASURE` and the
//! resonance test write, `raw_data_<axis>_<chip>_<date>.csv`):
//!
//! ```text
//! ##drops=0,overflows=0            <- optional comment lines (any line starting with #)
//! #time,accel_x,accel_y,accel_z    <- the header, exactly
//! 1234.567890,-12.345678,3.210000,9806.650000
//! ...
//! ```
//!
//! Time in seconds of the printer's clock (it does not start at 0),
//! accelerations in mm/s² (gravity, about 9806.65, appears on one axis; the
//! spectrum removes each segment's mean, so it does not matter). Time must
//! increase strictly. Intervals longer than 1.5 times the median interval
//! are gaps (dropped samples): they are reported ([`Recording::gaps`]) and the
//! spectrum never lets an analysis segment straddle one (see
//! [`crate::tune::spectrum`]).
//!
//! **Spectrum** (what `TEST_RESONANCES` and `SHAPER_CALIBRATE` write,
//! `resonances_<axis>_<date>.csv`, `calibration_data_<axis>_<date>.csv`):
//!
//! ```text
//! freq,psd_x,psd_y,psd_z,psd_xyz[,shapers:,zv(59.8),mzv(53.2),...]
//! 1.6,1.234e+02,5.678e+01,9.876e+00,1.900e+02[,,0.998,0.999,...]
//! ```
//!
//! or the multi-dataset variant, whose columns are one PSD per dataset named
//! in the header (names may be double-quoted): `freq,"run, A",run B[,shapers:,...]`.
//! Without `shapers:` columns the PSD is the raw Welch estimate (as
//! `TEST_RESONANCES` writes it) and is normalised when loaded; with them it
//! was normalised before writing ([`SpectrumFile::normalised`]). The cell
//! under `shapers:` is empty (a row may also omit it).
//!
//! **Generic CSV** (any other tool), selected with [`Columns`]: a time column
//! and one acceleration column, or a frequency column and one PSD column,
//! named by header name or by 1-based position. The first line that is not a
//! `#` comment is a header if any of its fields is not a number.
//!
//! Every file may start with a UTF-8 byte-order mark, use `\n` or `\r\n`, and
//! be gzip-compressed (detected by its first bytes, whatever its name). Blank
//! lines are skipped. Anything else that does not fit is an error naming the
//! file, line and column: a file is used whole or not at all.

mod error;
mod generic;
mod raw;
mod spectrum_csv;
mod text;

use std::fmt;
use std::io::Read;
use std::ops::Range;
use std::path::Path;
use std::str::FromStr;

pub use error::{InputErrorCode, TuneInputError};
pub use raw::write_klipper_raw;
pub use spectrum_csv::write_klipper_spectrum;

use super::warning::Warning;
use crate::Error;

/// Intervals longer than this many times the median interval are gaps.
pub const GAP_FACTOR: f64 = 1.5;
/// Sample rates the resonance test's accelerometers use, Hz.
pub const USUAL_SAMPLE_RATES: Range<f64> = 400.0..6400.0;
/// Sample rates outside this range are taken as a time column in the wrong
/// unit, Hz.
const PLAUSIBLE_SAMPLE_RATES: Range<f64> = 200.0..100_000.0;

/// The machine axis a measurement belongs to: the firmware's axis, which
/// names its config keys (`shaper_freq_x`, ...).
pub use crate::firmware::Axis;

impl Axis {
    /// The axis Klipper writes into its file names: `raw_data_x_...`,
    /// `resonances_y_...`, `calibration_data_x_...` (the letter followed by
    /// `_`, `.` or the end). None for any other name.
    pub fn from_file_name(path: &Path) -> Option<Axis> {
        let name = path.file_name()?.to_str()?.to_ascii_lowercase();
        ["raw_data_", "resonances_", "calibration_data_"]
            .iter()
            .find_map(|prefix| name.strip_prefix(prefix))
            .and_then(|rest| {
                let mut chars = rest.chars();
                let axis = match chars.next()? {
                    'x' => Axis::X,
                    'y' => Axis::Y,
                    _ => return None,
                };
                matches!(chars.next(), None | Some('_') | Some('.')).then_some(axis)
            })
    }
}

impl FromStr for Axis {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "x" => Ok(Axis::X),
            "y" => Ok(Axis::Y),
            other => Err(TuneInputError::new(
                InputErrorCode::Columns,
                None,
                format!("expected the axis `x` or `y`, found `{other}`"),
                "use `axis` = x or `axis` = y",
            )
            .into()),
        }
    }
}

/// One column of a generic CSV: by 1-based position or by header name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Column {
    /// 1-based position.
    Index(usize),
    /// Header name (matched exactly, else ignoring ASCII case if unique).
    Name(String),
}

impl fmt::Display for Column {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Column::Index(i) => write!(f, "column {i}"),
            Column::Name(n) => write!(f, "column `{n}`"),
        }
    }
}

/// How to read a file's columns.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Columns {
    /// Klipper's formats, recognised by their headers (the default).
    #[default]
    Klipper,
    /// A generic recording: time in seconds and one acceleration column.
    Recording {
        /// The time column, seconds.
        time: Column,
        /// The acceleration column (any unit: the spectrum's scale follows).
        accel: Column,
    },
    /// A generic spectrum: frequency in Hz and one PSD column, used as written.
    Spectrum {
        /// The frequency column, Hz.
        frequency: Column,
        /// The PSD column.
        psd: Column,
    },
}

impl FromStr for Columns {
    type Err = Error;

    /// `klipper`, `time=T,accel=A` or `freq=F,psd=P`, where each of `T`, `A`,
    /// `F`, `P` is a 1-based position or a header name.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = |message: String| {
            Error::from(TuneInputError::new(
                InputErrorCode::Columns,
                None,
                message,
                "write `columns` = time=1,accel=2 (positions from 1 or header names), or `columns` = freq=frequency,psd=psd_x",
            ))
        };
        if s.trim().eq_ignore_ascii_case("klipper") {
            return Ok(Columns::Klipper);
        }
        let mut keys: Vec<(String, Column)> = Vec::new();
        for part in s.split(',') {
            let (key, value) = part
                .split_once('=')
                .ok_or_else(|| bad(format!("expected `key=column`, found `{}`", part.trim())))?;
            let (key, value) = (key.trim().to_ascii_lowercase(), value.trim());
            if value.is_empty() {
                return Err(bad(format!("`{key}=` names no column")));
            }
            let column = match value.parse::<usize>() {
                Ok(0) => return Err(bad("column positions count from 1".into())),
                Ok(i) => Column::Index(i),
                Err(_) => Column::Name(value.to_owned()),
            };
            if keys.iter().any(|(k, _)| *k == key) {
                return Err(bad(format!("`{key}` is given twice")));
            }
            keys.push((key, column));
        }
        let mut take = |name: &str| {
            keys.iter()
                .position(|(k, _)| k == name)
                .map(|i| keys.remove(i).1)
        };
        let result = match (take("time"), take("accel"), take("freq"), take("psd")) {
            (Some(time), Some(accel), None, None) => Columns::Recording { time, accel },
            (None, None, Some(frequency), Some(psd)) => Columns::Spectrum { frequency, psd },
            _ => {
                return Err(bad(format!(
                    "expected the keys time and accel, or freq and psd, in `{}`",
                    s.trim()
                )))
            }
        };
        match keys.first() {
            Some((k, _)) => Err(bad(format!("unknown key `{k}`"))),
            None => Ok(result),
        }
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

/// Dropped samples: an interval longer than [`GAP_FACTOR`] times the median.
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
            return Err(Error::from(TuneInputError {
                line,
                column: line.map(|_| 1),
                ..whole(
                    InputErrorCode::Order,
                    format!(
                        "expected a time after {:.6} s, found {:.6} s (time must increase)",
                        time[i],
                        time[i + 1]
                    ),
                    "recordings from several runs cannot be concatenated: give each as its own file",
                )
            }));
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

/// Reads a file as text: gzip is undone (detected by its magic bytes), the
/// content must be UTF-8, a byte-order mark is dropped.
pub fn read_text(path: &Path) -> Result<String, Error> {
    let name = path.display().to_string();
    let unreadable = |message: String, help: &str| {
        TuneInputError::new(InputErrorCode::Unreadable, Some(&name), message, help)
    };
    let bytes = std::fs::read(path).map_err(|e| {
        unreadable(
            format!("cannot read the file: {e}"),
            "check the path and the file's permissions",
        )
    })?;
    let bytes = if bytes.starts_with(&[0x1f, 0x8b]) {
        let mut out = Vec::new();
        flate2::read::MultiGzDecoder::new(bytes.as_slice())
            .read_to_end(&mut out)
            .map_err(|e| {
                unreadable(
                    format!("the gzip data is damaged: {e}"),
                    "decompress the file with gunzip to see what is wrong, or copy it again",
                )
            })?;
        out
    } else {
        bytes
    };
    Ok(decode(&name, bytes)?)
}

/// UTF-8 text of `bytes` without a byte-order mark.
fn decode(name: &str, bytes: Vec<u8>) -> Result<String, TuneInputError> {
    match String::from_utf8(bytes) {
        Ok(mut text) => {
            if text.starts_with('\u{feff}') {
                text.drain(..'\u{feff}'.len_utf8());
            }
            Ok(text)
        }
        Err(e) => {
            let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
            let line = valid.iter().filter(|&&b| b == b'\n').count() + 1;
            let line_start = valid.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
            let column = String::from_utf8_lossy(&valid[line_start..])
                .chars()
                .count()
                + 1;
            Err(TuneInputError::at(
                InputErrorCode::Unreadable,
                name,
                line,
                column,
                "expected UTF-8 text, found a byte that is not",
                "this does not look like a CSV file; save it as UTF-8 text",
            ))
        }
    }
}

/// Reads and parses one file (see the module docs for the formats).
pub fn read_file(path: &Path, columns: &Columns) -> Result<InputFile, Error> {
    let text = read_text(path)?;
    parse(&path.display().to_string(), &text, columns)
}

/// Reads a recording; a spectrum file is an error.
pub fn read_recording(path: &Path, columns: &Columns) -> Result<Recording, Error> {
    match read_file(path, columns)? {
        InputFile::Recording(r) => Ok(r),
        InputFile::Spectrum(s) => Err(TuneInputError::new(
            InputErrorCode::MixedKinds,
            Some(&s.source),
            "expected an accelerometer recording, found a spectrum",
            "give the raw_data_*.csv file",
        )
        .into()),
    }
}

/// Reads a spectrum; a recording is an error.
pub fn read_spectrum(path: &Path, columns: &Columns) -> Result<SpectrumFile, Error> {
    match read_file(path, columns)? {
        InputFile::Spectrum(s) => Ok(s),
        InputFile::Recording(r) => Err(TuneInputError::new(
            InputErrorCode::MixedKinds,
            Some(&r.source),
            "expected a spectrum, found an accelerometer recording",
            "give the resonances_*.csv file",
        )
        .into()),
    }
}

/// Parses the text of a file named `source` (used in errors). A byte-order
/// mark at the start is ignored.
pub fn parse(source: &str, text: &str, columns: &Columns) -> Result<InputFile, Error> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    match columns {
        Columns::Klipper => klipper(source, text),
        Columns::Recording { time, accel } => {
            generic::recording(source, text, time, accel).map(InputFile::Recording)
        }
        Columns::Spectrum { frequency, psd } => {
            generic::spectrum(source, text, frequency, psd).map(InputFile::Spectrum)
        }
    }
}

/// Tells Klipper's two formats apart by their headers.
fn klipper(source: &str, text: &str) -> Result<InputFile, Error> {
    if text.trim().is_empty() {
        return Err(TuneInputError::at(
            InputErrorCode::Empty,
            source,
            1,
            1,
            format!(
                "expected the header `{}` (a raw recording) or `freq,psd_x,psd_y,psd_z,psd_xyz` (a spectrum), found an empty file",
                raw::HEADER
            ),
            "the recording was not written (check the printer's log), or the wrong file was given",
        ).into());
    }
    // Klipper ends every line with a newline: a last data row without one
    // was cut while the file was written, and its last field may be cut too.
    let data_row = |l: &text::Line<'_>| {
        l.text
            .trim_start()
            .starts_with(|c: char| c.is_ascii_digit() || matches!(c, '-' | '+' | '.'))
    };
    if let Some(last) = text::lines(text).last().filter(data_row) {
        return Err(TuneInputError::at(
            InputErrorCode::Truncated,
            source,
            last.number,
            last.text.chars().count() + 1,
            format!(
                "expected the end of the line, found the end of the file: the file was cut in the middle of line {} (`{}`)",
                last.number,
                abbreviate(last.text)
            ),
            "the file was cut while being written or copied (part of the test is missing): record again, or delete the incomplete last line",
        )
        .into());
    }
    for line in text::lines(text).filter(|l| !l.is_blank()) {
        if line.is_comment() {
            if raw::is_header(line) {
                return raw::parse(source, text).map(InputFile::Recording);
            }
            if raw::is_near_header(line) {
                return Err(raw::near_header_error(source, line).into());
            }
            continue;
        }
        if line.text.trim_start().starts_with("freq") {
            return spectrum_csv::parse(source, text).map(InputFile::Spectrum);
        }
        return Err(TuneInputError::at(
            InputErrorCode::Header,
            source,
            line.number,
            1,
            format!(
                "expected the header `{}` (a raw recording) or `freq,psd_x,psd_y,psd_z,psd_xyz` (a spectrum), found `{}`",
                raw::HEADER,
                abbreviate(line.text)
            ),
            "for another tool's CSV, say which columns to read: `columns` = time=1,accel=2 or `columns` = freq=1,psd=2",
        ).into());
    }
    Err(TuneInputError::at(
        InputErrorCode::Header,
        source,
        text::line_after_end(text),
        1,
        format!(
            "expected the header `{}` or `freq,...`, found only comment lines",
            raw::HEADER
        ),
        "the file holds no data",
    )
    .into())
}

/// The first 40 characters of a line, for messages.
fn abbreviate(text: &str) -> String {
    let mut out: String = text.chars().take(40).collect();
    if text.chars().count() > 40 {
        out.push_str("...");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_from_klipper_file_names() {
        let axis = |n: &str| Axis::from_file_name(Path::new(n));
        assert_eq!(
            axis("/tmp/raw_data_x_adxl345_20240101_120000.csv"),
            Some(Axis::X)
        );
        assert_eq!(axis("resonances_y_20240101_120000.csv"), Some(Axis::Y));
        assert_eq!(axis("calibration_data_x_20240101.csv.gz"), Some(Axis::X));
        assert_eq!(axis("raw_data_y.csv"), Some(Axis::Y));
        assert_eq!(axis("raw_data_xy_foo.csv"), None);
        assert_eq!(axis("raw_data_axis=1.000,-1.000_adxl345.csv"), None);
        assert_eq!(axis("my_x_data.csv"), None);
    }

    #[test]
    fn columns_from_str() {
        assert_eq!(
            "time=1,accel=accel_y".parse::<Columns>().unwrap(),
            Columns::Recording {
                time: Column::Index(1),
                accel: Column::Name("accel_y".into())
            }
        );
        assert_eq!(
            " freq = f , psd = 3 ".parse::<Columns>().unwrap(),
            Columns::Spectrum {
                frequency: Column::Name("f".into()),
                psd: Column::Index(3)
            }
        );
        assert_eq!("klipper".parse::<Columns>().unwrap(), Columns::Klipper);
        for bad in [
            "time=1",
            "time=0,accel=2",
            "time=1,accel=2,psd=3",
            "t=1,a=2",
            "time=1,time=2",
            "time=,accel=1",
            "x",
        ] {
            let e = bad.parse::<Columns>().unwrap_err();
            assert_eq!(e.code(), "inshape::tune::columns", "{bad}");
        }
    }

    #[test]
    fn invalid_utf8_is_located() {
        let e = decode("f", b"#time\n1,2\n3,\xff".to_vec()).unwrap_err();
        assert_eq!((e.line, e.column), (Some(3), Some(3)));
        assert_eq!(decode("f", "\u{feff}abc".into()).unwrap(), "abc");
    }
}
