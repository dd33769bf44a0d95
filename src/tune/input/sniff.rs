//! Which format a text is: the caller's generic columns, or Klipper's raw
//! recording and spectrum told apart by their headers.

use super::error::{InputErrorCode, TuneInputError};
use super::{generic, raw, spectrum_csv, text};
use super::{Columns, InputFile, SpectrumLayout};
use crate::Error;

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
            let mut file = generic::spectrum(source, text, frequency, psd)?;
            // A column of Klipper's own spectrum file (`freq,psd_x,psd_y,
            // psd_z,psd_xyz`) is that file's column however it is chosen:
            // normalised when the file is not yet.
            if let Ok(klipper) = spectrum_csv::parse(source, text) {
                if klipper.layout == SpectrumLayout::Axes {
                    file.normalised = klipper.normalised;
                }
            }
            Ok(InputFile::Spectrum(file))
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
