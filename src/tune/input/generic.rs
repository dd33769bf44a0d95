//! Generic CSVs: two columns chosen by position or header name.

use std::io::BufRead;

use super::error::{InputErrorCode, TuneInputError};
use super::text::{self, Field, Line, Lines, OwnedLine};
use super::types::time_order_error;
use super::{Channel, Column, Recording, RecordingFormat, SpectrumFile, SpectrumLayout};
use crate::Error;

/// The two chosen columns of every data row, with each row's line number.
struct Table {
    names: [String; 2],
    rows: Vec<[f64; 2]>,
    lines: Vec<usize>,
}

/// The 0-based position of `column`, checked against the header if there is one.
fn resolve(
    source: &str,
    header: Option<(Line<'_>, &[Field<'_>])>,
    column: &Column,
) -> Result<usize, TuneInputError> {
    let columns_error = |message: String, help: String| {
        let mut e = TuneInputError::new(InputErrorCode::Columns, Some(source), message, help);
        if let Some((line, _)) = header {
            e.line = Some(line.number);
            e.column = Some(1);
        }
        e
    };
    match column {
        Column::Index(i) => {
            if let Some((_, fields)) = header {
                if *i > fields.len() {
                    return Err(columns_error(
                        format!(
                            "expected column {i}, but the header has {} columns",
                            fields.len()
                        ),
                        "positions count from 1".into(),
                    ));
                }
            }
            Ok(i - 1)
        }
        Column::Name(name) => {
            let Some((_, fields)) = header else {
                return Err(columns_error(
                    format!("expected a header line to find column `{name}`, found data on the first line"),
                    "name the column by its position instead, e.g. `columns` = time=1,accel=2".into(),
                ));
            };
            if let Some(i) = fields.iter().position(|f| f.text == name.as_str()) {
                return Ok(i);
            }
            let folded: Vec<usize> = (0..fields.len())
                .filter(|&i| fields[i].text.eq_ignore_ascii_case(name))
                .collect();
            match folded.as_slice() {
                [i] => Ok(*i),
                _ => Err(columns_error(
                    format!("expected a column named `{name}`"),
                    format!(
                        "the header's columns are: {}",
                        fields
                            .iter()
                            .map(|f| f.text.as_ref())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )),
            }
        }
    }
}

/// What a row must satisfy given the one before it (None for the first),
/// checked as it is read: the error, at the row's line.
type RowCheck<'c> = &'c dyn Fn(usize, Option<[f64; 2]>, [f64; 2]) -> Result<(), TuneInputError>;

/// The two chosen columns of every data row, each row checked by `check`
/// as it is read (so an error is reported before anything after it is read).
fn read_table<R: BufRead>(
    lines: &mut Lines<'_, R>,
    columns: [&Column; 2],
    what: [&str; 2],
    check: RowCheck<'_>,
) -> Result<Table, TuneInputError> {
    let source = lines.source();
    // The first line that is neither blank nor a comment: a header or a row.
    let mut anything = false;
    let first = loop {
        match lines.next()? {
            Some(l) if l.is_blank() => continue,
            Some(l) if l.is_comment() => anything = true,
            Some(l) => break OwnedLine::from(l),
            None => {
                let (code, line) = if anything {
                    (InputErrorCode::NoData, lines.after_end())
                } else {
                    (InputErrorCode::Empty, 1)
                };
                return Err(TuneInputError::at(
                    code,
                    source,
                    line,
                    1,
                    "expected a header or a data row, found the end of the file",
                    "the file holds no data",
                ));
            }
        }
    };
    let mut fields = Vec::new();
    text::split(source, first.line(), &mut fields)?;
    let has_header = fields.iter().any(|f| !text::is_number(&f.text));
    let header = has_header.then_some((first.line(), fields.as_slice()));
    let index = [
        resolve(source, header, columns[0])?,
        resolve(source, header, columns[1])?,
    ];
    let names: [String; 2] = std::array::from_fn(|k| match header {
        Some((_, f)) => f[index[k]].text.to_string(),
        None => format!("column {}", index[k] + 1),
    });
    let header_line = header.map(|(l, _)| l.number);
    let needed = index[0].max(index[1]) + 1;
    let mut table = Table {
        names,
        rows: Vec::new(),
        lines: Vec::new(),
    };
    let add = |table: &mut Table, line: Line<'_>| -> Result<(), TuneInputError> {
        let mut row = Vec::with_capacity(needed);
        text::split(source, line, &mut row)?;
        if row.len() < needed {
            let what = format!("at least {needed} fields",);
            return Err(text::field_count(source, line, &row, needed, &what));
        }
        let value = |k: usize| {
            text::number(
                source,
                line,
                &row[index[k]],
                &format!("{} ({})", what[k], table.names[k]),
            )
        };
        let values = [value(0)?, value(1)?];
        check(line.number, table.rows.last().copied(), values)?;
        table.rows.push(values);
        table.lines.push(line.number);
        Ok(())
    };
    if !has_header {
        add(&mut table, first.line())?;
    }
    while let Some(line) = lines.next()? {
        if line.is_blank() || line.is_comment() {
            continue;
        }
        add(&mut table, line)?;
        lines.check_values(table.rows.len(), 2)?;
    }
    if table.rows.is_empty() {
        return Err(TuneInputError::at(
            InputErrorCode::NoData,
            source,
            lines.after_end(),
            1,
            format!(
                "expected a data row after the header on line {}, found the end of the file",
                header_line.unwrap_or(1)
            ),
            "the file holds no data",
        ));
    }
    Ok(table)
}

pub(super) fn recording<R: BufRead>(
    lines: &mut Lines<'_, R>,
    time: &Column,
    accel: &Column,
) -> Result<Recording, Error> {
    let source = lines.source();
    let increasing = |line: usize, before: Option<[f64; 2]>, row: [f64; 2]| match before {
        Some(b) if row[0] <= b[0] => Err(time_order_error(source, Some(line), b[0], row[0])),
        _ => Ok(()),
    };
    let table = read_table(lines, [time, accel], ["time", "acceleration"], &increasing)?;
    let [_, accel_name] = table.names;
    let (time, values) = table.rows.iter().map(|r| (r[0], r[1])).unzip();
    Recording::new(
        source,
        RecordingFormat::Generic,
        time,
        vec![Channel {
            name: accel_name,
            values,
        }],
        &table.lines,
    )
}

pub(super) fn spectrum<R: BufRead>(
    lines: &mut Lines<'_, R>,
    frequency: &Column,
    psd: &Column,
) -> Result<SpectrumFile, Error> {
    let source = lines.source();
    let valid = |line: usize, before: Option<[f64; 2]>, row: [f64; 2]| {
        let located = |message: String, code| TuneInputError {
            line: Some(line),
            ..TuneInputError::new(code, Some(source), message, "fix or delete the line")
        };
        if row[0] < 0.0 || row[1] < 0.0 {
            return Err(located(
                format!(
                    "expected a frequency and a PSD >= 0, found {} and {}",
                    row[0], row[1]
                ),
                InputErrorCode::Number,
            ));
        }
        match before {
            Some(b) if row[0] <= b[0] => Err(located(
                format!(
                    "expected a frequency above {}, found {} (frequencies must increase)",
                    b[0], row[0]
                ),
                InputErrorCode::Order,
            )),
            _ => Ok(()),
        }
    };
    let table = read_table(lines, [frequency, psd], ["frequency", "PSD"], &valid)?;
    let [_, psd_name] = table.names;
    let (frequency_hz, values) = table.rows.iter().map(|r| (r[0], r[1])).unzip();
    Ok(SpectrumFile {
        source: source.to_owned(),
        layout: SpectrumLayout::Generic,
        frequency_hz,
        columns: vec![Channel {
            name: psd_name,
            values,
        }],
        normalised: true,
        shapers: Vec::new(),
    })
}
