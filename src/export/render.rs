//! Designs, certificates, sweeps and branch lists rendered in one of the
//! formats.

use super::format::{ExportError, Format};
use super::{
    branches_json, branches_table, c_header, csv, csv_failure, json, klipper_fork, marlin, rrf,
    rrf35, sweep_c, sweep_csv, sweep_json, sweep_table, table, toml, Axis,
};
use crate::branches::Branch;
use crate::sweep::{Fit, Sweep};
use crate::Design;

/// Renders a design in `format`; a format that is only read
/// ([`Format::writes`] false) is [`ExportError::NotWritten`].
pub fn render(design: &Design, format: Format) -> Result<String, ExportError> {
    render_for_axis(design, format, Axis::X)
}

/// [`render`] with the axis whose keys the Klipper and Marlin formats write.
pub fn render_for_axis(design: &Design, format: Format, axis: Axis) -> Result<String, ExportError> {
    match format {
        Format::Table => Ok(table(design)),
        Format::Json => Ok(json(design)),
        Format::Toml => toml(design),
        Format::Csv => Ok(csv(&design.shaper) + &csv_failure(design)),
        Format::Rrf => rrf(design),
        Format::KlipperFork => klipper_fork(design, axis),
        Format::C => Ok(c_header(design)),
        Format::Rrf35 => rrf35(design),
        Format::Marlin => marlin(design, axis),
        Format::Klipper => Err(ExportError::NotWritten(format)),
    }
}

/// Sweeps with their fits in `format` (times in seconds for a mode of
/// `frequency` Hz, else in periods): `table`, `json`, `csv` or `c`
/// ([`Format::writes_sweeps`]); `None` for the others.
pub fn render_sweeps(
    sweeps: &[(Sweep, Option<Fit>)],
    frequency: Option<f64>,
    format: Format,
) -> Option<String> {
    match format {
        Format::Table => Some(sweep_table(sweeps, frequency)),
        Format::Json => Some(sweep_json(sweeps, frequency)),
        Format::Csv => Some(sweep_csv(sweeps, frequency)),
        Format::C => Some(sweep_c(sweeps, frequency)),
        _ => None,
    }
}

/// A spec's certified branches in `format`: `table` or `json`
/// ([`Format::writes_certificates`]); `None` for the others.
pub fn render_branches(branches: &[Branch], format: Format) -> Option<String> {
    match format {
        Format::Table => Some(branches_table(branches)),
        Format::Json => Some(branches_json(branches)),
        _ => None,
    }
}
