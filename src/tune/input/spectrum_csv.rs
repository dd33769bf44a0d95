//! Klipper's spectrum CSV, single- and multi-dataset.

use std::io::{self, BufRead, Write};

use super::error::{InputErrorCode, TuneInputError};
use super::text::{self, Field, Line, Lines, OwnedLine};
use super::{Channel, ShaperColumn, SpectrumFile, SpectrumLayout};
use crate::Error;

/// The PSD columns of the single-dataset layout.
const AXES: [&str; 4] = ["psd_x", "psd_y", "psd_z", "psd_xyz"];
/// The header cell after which shaper columns follow.
const MARKER: &str = "shapers:";

fn header_error(
    source: &str,
    line: Line<'_>,
    field: &Field<'_>,
    message: String,
    help: &str,
) -> TuneInputError {
    TuneInputError::at(
        InputErrorCode::Header,
        source,
        line.number,
        line.column(field.start),
        message,
        help,
    )
}

/// `name(frequency)`.
fn shaper_name(
    source: &str,
    line: Line<'_>,
    field: &Field<'_>,
) -> Result<(String, f64), TuneInputError> {
    let bad = || {
        header_error(
            source,
            line,
            field,
            format!(
                "expected a shaper column `name(frequency)` such as `mzv(53.2)`, found `{}`",
                field.text
            ),
            "columns after `shapers:` name a shaper and its frequency in Hz",
        )
    };
    let (name, rest) = field.text.split_once('(').ok_or_else(bad)?;
    let number = rest.strip_suffix(')').ok_or_else(bad)?;
    let frequency = number.trim().parse::<f64>().map_err(|_| bad())?;
    if name.trim().is_empty() || !(frequency.is_finite() && frequency > 0.0) {
        return Err(bad());
    }
    Ok((name.trim().to_owned(), frequency))
}

/// Parses a spectrum from its header line on, each row checked as it is
/// read (so an error is reported before anything after it is read).
pub(super) fn parse<R: BufRead>(
    header: OwnedLine,
    lines: &mut Lines<'_, R>,
) -> Result<SpectrumFile, Error> {
    let source = lines.source();
    let header = header.line();
    let mut fields = Vec::new();
    text::split(source, header, &mut fields)?;
    if fields[0].text != "freq" {
        return Err(header_error(
            source,
            header,
            &fields[0],
            format!(
                "expected `freq` as the first column, found `{}`",
                fields[0].text
            ),
            "a spectrum's header is `freq,psd_x,psd_y,psd_z,psd_xyz`",
        )
        .into());
    }
    let marker = fields.iter().position(|f| f.text == MARKER);
    let psd_end = marker.unwrap_or(fields.len());
    let names: Vec<String> = fields[1..psd_end]
        .iter()
        .map(|f| f.text.to_string())
        .collect();
    let help_axes = "Klipper writes `freq,psd_x,psd_y,psd_z,psd_xyz`; a multi-dataset file names one column per dataset";
    if names.is_empty() {
        let at = fields.get(1).unwrap_or(&fields[0]);
        return Err(header_error(
            source,
            header,
            at,
            "expected PSD columns after `freq`".into(),
            help_axes,
        )
        .into());
    }
    let layout = if names.iter().map(String::as_str).eq(AXES) {
        SpectrumLayout::Axes
    } else {
        for (k, field) in fields[1..psd_end].iter().enumerate() {
            if field.text.is_empty() {
                return Err(header_error(
                    source,
                    header,
                    field,
                    "expected a dataset name, found an empty column name".into(),
                    help_axes,
                )
                .into());
            }
            if field.text.starts_with("psd_") {
                return Err(header_error(
                    source,
                    header,
                    field,
                    format!(
                        "expected the columns `{}`, found `{}`",
                        AXES.join(","),
                        names.join(",")
                    ),
                    help_axes,
                )
                .into());
            }
            if names[..k].contains(&names[k]) {
                return Err(header_error(
                    source,
                    header,
                    field,
                    format!("dataset name `{}` appears twice", names[k]),
                    "name each dataset once",
                )
                .into());
            }
        }
        SpectrumLayout::Datasets
    };
    let shaper_fields = marker.map_or(&fields[0..0], |m| &fields[m + 1..]);
    let shaper_names = shaper_fields
        .iter()
        .map(|f| shaper_name(source, header, f))
        .collect::<Result<Vec<_>, _>>()?;
    let width = fields.len();
    let header_number = header.number;
    let mut frequency: Vec<f64> = Vec::new();
    let mut psd: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut shaper_values: Vec<Vec<f64>> = vec![Vec::new(); shaper_names.len()];
    let values_per_row = 1 + names.len() + shaper_names.len();
    while let Some(line) = lines.next()? {
        if line.is_blank() || line.is_comment() {
            continue;
        }
        if !line.complete {
            return Err(text::truncated(source, line).into());
        }
        let mut row = Vec::with_capacity(width);
        text::split(source, line, &mut row)?;
        // A row may omit the empty cell under `shapers:`.
        let marker_cell = match (marker, row.len()) {
            (_, n) if n == width => marker.is_some(),
            (Some(_), n) if n + 1 == width => false,
            _ => {
                let names_text: String = fields
                    .iter()
                    .map(|f| f.text.as_ref())
                    .collect::<Vec<_>>()
                    .join(",");
                return Err(text::field_count(source, line, &row, width, &names_text).into());
            }
        };
        let f = text::number(source, line, &row[0], "freq")?;
        if f < 0.0 {
            return Err(range_error(source, line, &row[0], "a frequency >= 0", f).into());
        }
        if let Some(&last) = frequency.last() {
            if f <= last {
                return Err(TuneInputError::at(
                    InputErrorCode::Order,
                    source,
                    line.number,
                    line.column(row[0].start),
                    format!(
                        "expected a frequency above {last}, found {f} (frequencies must increase)"
                    ),
                    "sort the rows by frequency and remove repeated ones",
                )
                .into());
            }
        }
        frequency.push(f);
        for (k, column) in psd.iter_mut().enumerate() {
            let field = &row[k + 1];
            let v = text::number(source, line, field, &names[k])?;
            if v < 0.0 {
                return Err(range_error(source, line, field, "a PSD >= 0", v).into());
            }
            column.push(v);
        }
        let mut next = psd_end;
        if marker_cell {
            let cell = &row[psd_end];
            if !cell.text.is_empty() {
                return Err(TuneInputError::at(
                    InputErrorCode::FieldCount,
                    source,
                    line.number,
                    line.column(cell.start),
                    format!(
                        "expected an empty cell under `shapers:`, found `{}`",
                        cell.text
                    ),
                    "the row has one value too many before the shaper columns",
                )
                .into());
            }
            next += 1;
        }
        for (k, column) in shaper_values.iter_mut().enumerate() {
            column.push(text::number(
                source,
                line,
                &row[next + k],
                &shaper_names[k].0,
            )?);
        }
        lines.check_values(frequency.len(), values_per_row)?;
    }
    if frequency.is_empty() {
        return Err(TuneInputError::at(
            InputErrorCode::NoData,
            source,
            lines.after_end(),
            1,
            format!("expected a data row after the header on line {header_number}, found the end of the file"),
            "the spectrum holds no bins: the test that wrote it did not finish",
        ).into());
    }
    Ok(SpectrumFile {
        source: source.to_owned(),
        layout,
        frequency_hz: frequency,
        columns: names
            .into_iter()
            .zip(psd)
            .map(|(name, values)| Channel { name, values })
            .collect(),
        normalised: marker.is_some(),
        shapers: shaper_names
            .into_iter()
            .zip(shaper_values)
            .map(|((name, frequency_hz), values)| ShaperColumn {
                name,
                frequency_hz,
                values,
            })
            .collect(),
    })
}

fn range_error(
    source: &str,
    line: Line<'_>,
    field: &Field<'_>,
    expected: &str,
    found: f64,
) -> TuneInputError {
    TuneInputError::at(
        InputErrorCode::Number,
        source,
        line.number,
        line.column(field.start),
        format!("expected {expected}, found {found}"),
        "fix or delete the line",
    )
}

/// A number as C's `%.{digits}e` writes it: `1.234e+05`, `5.000e-07`.
pub(crate) fn c_exponential(x: f64, digits: usize) -> String {
    let s = format!("{x:.digits$e}");
    match s.split_once('e') {
        Some((mantissa, exponent)) => {
            let (sign, magnitude) = match exponent.strip_prefix('-') {
                Some(m) => ('-', m),
                None => ('+', exponent),
            };
            format!("{mantissa}e{sign}{magnitude:0>2}")
        }
        None => s,
    }
}

/// A header cell, quoted if it holds a comma or a quote.
fn header_cell(name: &str) -> String {
    if name.contains([',', '"']) {
        format!("\"{}\"", name.replace('"', "\"\""))
    } else {
        name.to_owned()
    }
}

/// Writes a spectrum in Klipper's format: the header (`freq,psd_x,...` or the
/// dataset names, then `,shapers:,name(%.1f)...` if there are shaper
/// columns), and per bin the frequency `%.1f`, each PSD `%.3e`, then (with
/// shapers) an empty cell and each shaper value `%.3f`.
///
/// Fails with [`io::ErrorKind::InvalidInput`] if a column's length differs
/// from the frequencies'.
pub fn write_klipper_spectrum(spectrum: &SpectrumFile, out: &mut impl Write) -> io::Result<()> {
    let n = spectrum.frequency_hz.len();
    let lengths_ok = spectrum.columns.iter().all(|c| c.values.len() == n)
        && spectrum.shapers.iter().all(|s| s.values.len() == n);
    if !lengths_ok || spectrum.columns.is_empty() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "every PSD and shaper column needs one value per frequency",
        ));
    }
    let mut out = io::BufWriter::new(out);
    write!(out, "freq")?;
    for c in &spectrum.columns {
        write!(out, ",{}", header_cell(&c.name))?;
    }
    if !spectrum.shapers.is_empty() {
        write!(out, ",{MARKER}")?;
        for s in &spectrum.shapers {
            write!(out, ",{}({:.1})", s.name, s.frequency_hz)?;
        }
    }
    writeln!(out)?;
    for (i, f) in spectrum.frequency_hz.iter().enumerate() {
        write!(out, "{f:.1}")?;
        for c in &spectrum.columns {
            write!(out, ",{}", c_exponential(c.values[i], 3))?;
        }
        if !spectrum.shapers.is_empty() {
            write!(out, ",")?;
            for s in &spectrum.shapers {
                write!(out, ",{:.3}", s.values[i])?;
            }
        }
        writeln!(out)?;
    }
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponential_format_matches_c() {
        // Values as C's printf("%.3e") prints them.
        assert_eq!(c_exponential(123456.0, 3), "1.235e+05");
        assert_eq!(c_exponential(0.0000005, 3), "5.000e-07");
        assert_eq!(c_exponential(0.0, 3), "0.000e+00");
        assert_eq!(c_exponential(1.5e-123, 3), "1.500e-123");
        assert_eq!(c_exponential(-2.0, 3), "-2.000e+00");
    }
}
