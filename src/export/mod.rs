//! Output formats of a design (docs/cli.md): `table` for people;
//! `json`, `toml` and `csv` for tools; `rrf`, `klipper-fork` and `c` for firmware
//! (see `docs/firmware.md` for the exact firmware versions); and the reading
//! back of a shaper file for `check --shaper`.
//!
//! ```
//! use inshape::builtin::{builtin, BuiltinRequest, Family};
//! use inshape::export::{self, Format};
//!
//! let zvd = builtin(&BuiltinRequest::new(Family::Zvd, 40.0)).unwrap();
//! let csv = export::render(&zvd, Format::Csv).unwrap();
//! assert_eq!(csv.lines().next(), Some("time,amplitude"));
//! assert_eq!(csv.lines().count(), 4);
//! ```

mod branches;
mod c;
mod csv;
mod format;
pub(crate) mod json;
mod klipper;
mod marlin;
mod render;
mod rrf;
mod table;
mod toml;

pub(crate) use branches::{branches_json, branches_table};
pub(crate) use c::{c_header, sweep_c};
pub use c::{c_header_sampled, quantisation_effect};
pub(crate) use csv::{csv, sweep_csv};
pub use format::{ExportError, Format};
pub use json::certificates_json;
pub(crate) use json::{json, sweep_json, DesignJson};
pub(crate) use klipper::klipper_fork;
pub use klipper::klipper_mainline;
pub(crate) use marlin::marlin;
pub use render::{render, render_branches, render_for_axis, render_sweeps};
pub(crate) use rrf::{rrf, rrf35};
pub use table::certificates_table;
pub(crate) use table::{sweep_table, table};
pub(crate) use toml::toml;

use crate::firmware::Axis;
use crate::shaper::Shaper;
use crate::sweep::SweepRow;
use crate::Design;

/// A comment line after the rows of an uncertified design (CSV readers
/// that take comments skip it; `check --shaper` reads the rows back), so
/// that the file cannot pass for a certified one.
pub(super) fn csv_failure(design: &Design) -> String {
    if design.certificate.passed {
        String::new()
    } else {
        format!(
            "# certificate FAILED (max excess {:.3e}): the shaper does not meet its spec\n",
            design.certificate.max_excess
        )
    }
}

/// A name as one line of text: control characters (newlines, NUL) become
/// `?`, so that a name cannot start a line of its own in a firmware file
/// (specs refuse such names; a [`Design`] built in code may still carry one).
fn one_line(name: &str) -> String {
    name.chars()
        .map(|c| if c.is_control() { '?' } else { c })
        .collect()
}

/// One line of provenance for the firmware formats.
fn provenance(design: &Design) -> String {
    format!(
        "inshape {}: {} for {} Hz, damping {}: {} impulses, {:.6} ms; certificate {}",
        env!("CARGO_PKG_VERSION"),
        one_line(&design.name),
        design.frequency,
        design.damping,
        design.shaper.len(),
        1e3 * design.shaper.duration(),
        if design.certificate.passed {
            "PASSED".to_string()
        } else {
            format!("FAILED (max excess {:.3e})", design.certificate.max_excess)
        }
    )
}

/// Row times in the output unit: periods, or seconds for a mode of `frequency` Hz.
fn row_shaper(row: &SweepRow, frequency: Option<f64>) -> Shaper {
    match frequency {
        Some(f) => row
            .shaper
            .in_seconds(f)
            .unwrap_or_else(|_| row.shaper.clone()),
        None => row.shaper.clone(),
    }
}

fn time_unit(frequency: Option<f64>) -> &'static str {
    if frequency.is_some() {
        "s"
    } else {
        "T"
    }
}
