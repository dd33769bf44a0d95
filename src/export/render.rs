//! A design rendered in one of the formats.

use super::format::{ExportError, Format};
use super::{c_header, csv, csv_failure, json, klipper, marlin, rrf, rrf35, table, toml, Axis};
use crate::Design;

/// Renders a design in `format`.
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
        Format::Klipper => klipper(design, axis),
        Format::C => Ok(c_header(design)),
        Format::Rrf35 => rrf35(design),
        Format::Marlin => marlin(design, axis),
    }
}
