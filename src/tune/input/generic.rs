//! Generic CSVs: two columns chosen by position or header name.

use super::error::{InputErrorCode, TuneInputError};
use super::text::{self, Field, Line};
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

fn read_table(
    source: &str,
    text: &str,
    columns: [&Column; 2],
    what: [&str; 2],
) -> Result<Table, TuneInputError> {
    let mut lines = text::lines(text)
        .filter(|l| !l.is_blank() && !l.is_comment())
        .peekable();
    let Some(&first) = lines.peek() else {
        let line = if text.trim().is_empty() {
            1
        } else {
            text::line_after_end(text)
        };
        let code = if text.trim().is_empty() {
            InputErrorCode::Empty
        } else {
            InputErrorCode::NoData
        };
        return Err(TuneInputError::at(
            code,
            source,
            line,
            1,
            "expected a header or a data row, found the end of the file",
            "the file holds no data",
        ));
    };
    let mut fields = Vec::new();
    text::split(source, first, &mut fields)?;
    let has_header = fields.iter().any(|f| !text::is_number(&f.text));
    let header = has_header.then_some((first, fields.as_slice()));
    let index = [
        resolve(source, header, columns[0])?,
        resolve(source, header, columns[1])?,
    ];
    let names = std::array::from_fn(|k| match header {
        Some((_, f)) => f[index[k]].text.to_string(),
        None => format!("column {}", index[k] + 1),
    });
    let header_line = header.map(|(l, _)| l.number);
    if has_header {
        lines.next();
    }
    let needed = index[0].max(index[1]) + 1;
    let mut table = Table {
        names,
        rows: Vec::with_capacity(text.len() / 30),
        lines: Vec::with_capacity(text.len() / 30),
    };
    let mut row = Vec::new();
    for line in lines {
        text::split(source, line, &mut row)?;
        if row.len() < needed {
            let what = format!("at least {needed} fields",);
            return Err(text::field_count(source, line, &row, needed, &what));
        }
        let a = text::number(
            source,
            line,
            &row[index[0]],
            &format!("{} ({})", what[0], table.names[0]),
        )?;
        let b = text::number(
            source,
            line,
            &row[index[1]],
            &format!("{} ({})", what[1], table.names[1]),
        )?;
        table.rows.push([a, b]);
        table.lines.push(line.number);
    }
    if table.rows.is_empty() {
        return Err(TuneInputError::at(
            InputErrorCode::NoData,
            source,
            text::line_after_end(text),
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

pub(super) fn recording(
    source: &str,
    text: &str,
    time: &Column,
    accel: &Column,
) -> Result<Recording, Error> {
    let table = read_table(source, text, [time, accel], ["time", "acceleration"])?;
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

pub(super) fn spectrum(
    source: &str,
    text: &str,
    frequency: &Column,
    psd: &Column,
) -> Result<SpectrumFile, Error> {
    let table = read_table(source, text, [frequency, psd], ["frequency", "PSD"])?;
    for (k, (row, &line)) in table.rows.iter().zip(&table.lines).enumerate() {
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
            )
            .into());
        }
        if k > 0 && row[0] <= table.rows[k - 1][0] {
            return Err(located(
                format!(
                    "expected a frequency above {}, found {} (frequencies must increase)",
                    table.rows[k - 1][0],
                    row[0]
                ),
                InputErrorCode::Order,
            )
            .into());
        }
    }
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
