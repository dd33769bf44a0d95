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
//! spectrum never lets an analysis segment straddle one.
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
//! file, line and column: a file is used whole or not at all. A Klipper file
//! whose last data row has no line ending was cut while written (`truncated`).
//!
//! Files are read line by line as they are decompressed, each row checked as
//! it is read, so an error is reported at its line before the rest of the
//! file is read, and within fixed limits (512 MiB of text once decompressed,
//! lines of 64 KiB, 16 million numbers: `too_large`): a small gzip
//! file that expands to gigabytes stops at the limit, holding a few lines.

mod columns;
pub(crate) mod decode;
mod error;
mod generic;
pub(crate) mod raw;
pub(crate) mod read;
pub(crate) mod sniff;
pub(crate) mod spectrum_csv;
mod text;
mod types;

use std::path::Path;

pub use columns::{Column, Columns};
pub use error::{InputErrorCode, TuneInputError};
pub use types::{
    Channel, Gap, InputFile, Recording, RecordingFormat, ShaperColumn, SpectrumFile, SpectrumLayout,
};

use crate::Error;

/// Reads and parses one file (see the module docs for the formats), line by
/// line as it is read (and decompressed): an error is reported where it is,
/// before the rest of the file is read, and no more than
/// 512 MiB of text, lines of 64 KiB and 16 million numbers are taken (`inshape::tune::too_large`).
pub fn read_file(path: &Path, columns: &Columns) -> Result<InputFile, Error> {
    let name = path.display().to_string();
    let (reader, gzip) = decode::open(path)?;
    sniff::parse_lines(&mut text::Lines::new(&name, reader, gzip), columns)
}

/// A file's bytes already in memory (an upload), named `name` in errors,
/// parsed as [`read_file`] parses a file: gzip is undone, refusing more
/// than `max_len` bytes of decompressed text (a small gzip file can expand
/// without bound), the text must be UTF-8 and a byte-order mark is dropped.
pub fn read_bytes(
    name: &str,
    bytes: Vec<u8>,
    max_len: usize,
    columns: &Columns,
) -> Result<InputFile, Error> {
    let text = decode::text_of_bytes(name, bytes, max_len)?;
    sniff::parse(name, &text, columns)
}
