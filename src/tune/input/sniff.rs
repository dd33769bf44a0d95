//! Which format a text is: the caller's generic columns, or Klipper's raw
//! recording and spectrum told apart by their headers.

use std::io::BufRead;

use super::error::{InputErrorCode, TuneInputError};
use super::text::{Lines, OwnedLine};
use super::{generic, raw, spectrum_csv};
use super::{Columns, InputFile, SpectrumLayout};
use crate::Error;

/// Parses the text of a file named `source` (used in errors). A byte-order
/// mark at the start is ignored.
pub fn parse(source: &str, text: &str, columns: &Columns) -> Result<InputFile, Error> {
    parse_lines(&mut Lines::new(source, text.as_bytes(), false), columns)
}

/// Parses the lines of a file, one at a time (see the module docs for the
/// formats).
pub(super) fn parse_lines<R: BufRead>(
    lines: &mut Lines<'_, R>,
    columns: &Columns,
) -> Result<InputFile, Error> {
    match columns {
        Columns::Klipper => klipper(lines),
        Columns::Recording { time, accel } => {
            generic::recording(lines, time, accel).map(InputFile::Recording)
        }
        Columns::Spectrum { frequency, psd } => {
            // Klipper's own spectrum file (`freq,psd_x,psd_y,psd_z,psd_xyz`)
            // read through chosen columns keeps that file's normalisation,
            // which needs all its columns: a spectrum is a few hundred rows,
            // so its lines (within the reader's caps) are kept and read
            // twice, once as the columns asked for and once as Klipper's.
            let source = lines.source();
            let mut kept = Vec::new();
            while let Some(line) = lines.next()? {
                kept.extend_from_slice(line.text.as_bytes());
                if line.complete {
                    kept.push(b'\n');
                }
            }
            let mut file =
                generic::spectrum(&mut Lines::new(source, &kept[..], false), frequency, psd)?;
            if let Ok(InputFile::Spectrum(klipper)) =
                klipper(&mut Lines::new(source, &kept[..], false))
            {
                if klipper.layout == SpectrumLayout::Axes {
                    file.normalised = klipper.normalised;
                }
            }
            Ok(InputFile::Spectrum(file))
        }
    }
}

/// Tells Klipper's two formats apart by their headers, and hands the rest of
/// the lines to the format's reader.
fn klipper<R: BufRead>(lines: &mut Lines<'_, R>) -> Result<InputFile, Error> {
    let source = lines.source();
    let mut comments = false;
    while let Some(line) = lines.next()? {
        if line.is_blank() {
            continue;
        }
        if line.is_comment() {
            if raw::is_header(line) {
                let header = line.number;
                return raw::parse(header, lines).map(InputFile::Recording);
            }
            if raw::is_near_header(line) {
                return Err(raw::near_header_error(source, line).into());
            }
            comments = true;
            continue;
        }
        if line.text.trim_start().starts_with("freq") {
            let header = OwnedLine::from(line);
            return spectrum_csv::parse(header, lines).map(InputFile::Spectrum);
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
    if !comments {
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
    Err(TuneInputError::at(
        InputErrorCode::Header,
        source,
        lines.after_end(),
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
