//! Klipper's raw accelerometer CSV.

use std::io::{self, BufRead, Write};

use super::error::{InputErrorCode, TuneInputError};
use super::text::{self, Line, Lines};
use super::types::time_order_error;
use super::{Channel, Recording, RecordingFormat};
use crate::Error;

/// The header line, exactly.
pub(super) const HEADER: &str = "#time,accel_x,accel_y,accel_z";
const NAMES: [&str; 4] = ["time", "accel_x", "accel_y", "accel_z"];

pub(super) fn is_header(line: Line<'_>) -> bool {
    line.text.trim() == HEADER
}

/// A `#time...` line that is not the header: a mistyped header, not a comment.
pub(super) fn is_near_header(line: Line<'_>) -> bool {
    line.text.trim_start().starts_with("#time") && !is_header(line)
}

pub(super) fn near_header_error(source: &str, line: Line<'_>) -> TuneInputError {
    TuneInputError::at(
        InputErrorCode::Header,
        source,
        line.number,
        1,
        format!("expected the header `{HEADER}`, found `{}`", line.text.trim()),
        "Klipper writes exactly this header; restore it (or read the file with `columns` = time=1,accel=2)",
    )
}

/// A row of exactly four finite numbers, or None (the caller then locates
/// the error); the fast path for well-formed rows.
fn plain_row(text: &str) -> Option<[f64; 4]> {
    let mut fields = text.split(',');
    let mut row = [0.0; 4];
    for v in &mut row {
        *v = fields
            .next()?
            .trim()
            .parse()
            .ok()
            .filter(|x: &f64| x.is_finite())?;
    }
    fields.next().is_none().then_some(row)
}

/// Parses a raw recording from the line after its header (line
/// `header_line`): each row is checked as it is read (fields, numbers, time
/// increasing), so an error is reported before anything after it is read.
pub(super) fn parse<R: BufRead>(
    header_line: usize,
    lines: &mut Lines<'_, R>,
) -> Result<Recording, Error> {
    let source = lines.source();
    let mut time: Vec<f64> = Vec::new();
    let mut accel: [Vec<f64>; 3] = std::array::from_fn(|_| Vec::new());
    let mut numbers = Vec::new();
    while let Some(line) = lines.next()? {
        if line.is_blank() {
            continue;
        }
        if line.is_comment() {
            if is_near_header(line) || is_header(line) {
                return Err(TuneInputError::at(
                    InputErrorCode::Header,
                    source,
                    line.number,
                    1,
                    format!("expected a data row, found a second header `{}`", line.text.trim()),
                    "recordings from several runs cannot be concatenated: give each as its own file",
                ).into());
            }
            continue;
        }
        if !line.complete {
            return Err(text::truncated(source, line).into());
        }
        let row = match plain_row(line.text) {
            Some(row) => row,
            None => {
                // Not four plain numbers: find what is wrong, and where.
                let mut fields = Vec::with_capacity(8);
                text::split(source, line, &mut fields)?;
                if fields.len() != 4 {
                    return Err(text::field_count(
                        source,
                        line,
                        &fields,
                        4,
                        "time,accel_x,accel_y,accel_z",
                    )
                    .into());
                }
                let mut row = [0.0; 4];
                for (k, v) in row.iter_mut().enumerate() {
                    *v = text::number(source, line, &fields[k], NAMES[k])?;
                }
                row
            }
        };
        if let Some(&before) = time.last() {
            if row[0] <= before {
                return Err(time_order_error(source, Some(line.number), before, row[0]).into());
            }
        }
        time.push(row[0]);
        for (channel, v) in accel.iter_mut().zip(&row[1..]) {
            channel.push(*v);
        }
        numbers.push(line.number);
        lines.check_values(time.len(), NAMES.len())?;
    }
    if time.is_empty() {
        return Err(TuneInputError::at(
            InputErrorCode::NoData,
            source,
            lines.after_end(),
            1,
            format!("expected a data row after the header on line {header_line}, found the end of the file"),
            "the recording holds no samples: check that the accelerometer was streaming during the test",
        ).into());
    }
    recording(source, time, accel, &numbers)
}

/// A Klipper raw recording of the three accelerometer channels `accel` (x,
/// y, z) sampled at `time`; `lines` as in [`Recording::new`].
pub(crate) fn recording(
    source: &str,
    time: Vec<f64>,
    accel: [Vec<f64>; 3],
    lines: &[usize],
) -> Result<Recording, Error> {
    let [x, y, z] = accel;
    let channels = [("accel_x", x), ("accel_y", y), ("accel_z", z)]
        .into_iter()
        .map(|(name, values)| Channel {
            name: name.into(),
            values,
        })
        .collect();
    Recording::new(source, RecordingFormat::KlipperRaw, time, channels, lines)
}

/// Writes a three-channel recording in Klipper's raw format: the header, then
/// one row per sample, every number with six decimals (`%.6f`).
///
/// Fails with [`io::ErrorKind::InvalidInput`] if the recording does not have
/// exactly three channels.
pub fn write_klipper_raw(recording: &Recording, out: &mut impl Write) -> io::Result<()> {
    let [x, y, z] = recording.channels.as_slice() else {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "Klipper's raw format needs the three channels accel_x, accel_y, accel_z",
        ));
    };
    let mut out = io::BufWriter::new(out);
    writeln!(out, "{HEADER}")?;
    for (i, t) in recording.time.iter().enumerate() {
        writeln!(
            out,
            "{t:.6},{:.6},{:.6},{:.6}",
            x.values[i], y.values[i], z.values[i]
        )?;
    }
    out.flush()
}
