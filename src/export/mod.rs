//! Output formats of a design (docs/cli.md): `table` for people;
//! `json`, `toml` and `csv` for tools; `rrf`, `klipper` and `c` for firmware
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
mod json;
mod klipper;
mod marlin;
mod rrf;
mod table;
mod toml;

pub use branches::{branches_json, branches_table, BranchJson};
pub use c::{c_header, c_header_sampled, quantisation_effect, sweep_c};
pub use csv::{csv, sweep_csv};
pub use json::{certificate_json, json, sweep_json, CertificateJson, DesignJson};
pub use klipper::{klipper_fork, klipper_mainline};
pub use marlin::marlin;
pub use rrf::{rrf, rrf35, RRF_MAX_IMPULSES};
pub use table::{certificate_table, fit_table, report_line, sweep_table, table};
pub use toml::toml;

pub use crate::firmware::Axis;
use crate::shaper::Shaper;
use crate::sweep::SweepRow;
use crate::Design;
use crate::Error;

use std::str::FromStr;
use thiserror::Error;

/// An output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Format {
    /// Human-readable table with the certificate summary.
    Table,
    /// One JSON object (docs/cli.md), floats at full precision.
    Json,
    /// The JSON object as TOML.
    Toml,
    /// `time,amplitude` header and one row per impulse (seconds).
    Csv,
    /// A RepRapFirmware `M593 P"custom"` command (RRF 3.6 and later).
    Rrf,
    /// `[input_shaper]` lines for the Klipper fork with custom shapers
    /// (`klipper-fork`; mainline Klipper's lines compare the design with its
    /// spec, see [`klipper_mainline`]).
    KlipperFork,
    /// A self-contained C header with the impulse arrays and metadata.
    C,
    /// A RepRapFirmware 3.4/3.5 `M593 P"custom"` command (cumulative `H`,
    /// durations `T`).
    Rrf35,
    /// Marlin's `M593 F<Hz> D<zeta>` (ZV shapers only).
    Marlin,
}

/// Every format name, as accepted by [`Format::from_str`], in the order of
/// [`Format::ALL`].
pub const FORMAT_NAMES: [&str; Format::ALL.len()] = {
    let mut names = [""; Format::ALL.len()];
    let mut i = 0;
    while i < names.len() {
        names[i] = Format::ALL[i].as_str();
        i += 1;
    }
    names
};

impl Format {
    /// Every format, in the order a front end lists them.
    pub const ALL: [Format; 9] = [
        Format::Table,
        Format::Json,
        Format::Toml,
        Format::Csv,
        Format::Rrf,
        Format::KlipperFork,
        Format::C,
        Format::Rrf35,
        Format::Marlin,
    ];

    /// The format's name.
    pub const fn as_str(self) -> &'static str {
        match self {
            Format::Table => "table",
            Format::Json => "json",
            Format::Toml => "toml",
            Format::Csv => "csv",
            Format::Rrf => "rrf",
            Format::KlipperFork => "klipper-fork",
            Format::C => "c",
            Format::Rrf35 => "rrf35",
            Format::Marlin => "marlin",
        }
    }

    /// What the format is, in one line (a front end's help text).
    pub const fn summary(self) -> &'static str {
        match self {
            Format::Table => "Impulses and the certificate, for people",
            Format::Json => "One JSON object (the fixed contract of docs/cli.md)",
            Format::Toml => "The JSON object as TOML",
            Format::Csv => "`time,amplitude` rows, seconds",
            Format::Rrf => "RepRapFirmware 3.6+ `M593 P\"custom\"` command",
            Format::KlipperFork => {
                "`[input_shaper]` custom shaper lines for the Klipper fork (dmbutyugin/klipper), at most 5 impulses"
            }
            Format::C => "Self-contained C header",
            Format::Rrf35 => {
                "RepRapFirmware 3.4/3.5 `M593 P\"custom\"` command (cumulative H, durations T)"
            }
            Format::Marlin => "Marlin `M593 F<Hz> D<zeta>` (ZV shapers only)",
        }
    }
}

impl FromStr for Format {
    type Err = Error;

    /// The format named `s` (one of [`FORMAT_NAMES`]).
    fn from_str(s: &str) -> Result<Self, Error> {
        Format::ALL
            .into_iter()
            .find(|f| f.as_str() == s)
            .ok_or_else(|| ExportError::UnknownFormat(s.to_string()).into())
    }
}

/// Why a design cannot be written in a format.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ExportError {
    /// Not one of [`FORMAT_NAMES`].
    #[error("unknown format `{0}`")]
    UnknownFormat(String),
    /// The firmware cannot run this shaper.
    #[error("{firmware} cannot run this shaper: {reason}")]
    Firmware {
        /// Which firmware.
        firmware: &'static str,
        /// What it would reject.
        reason: String,
    },
    /// Serialisation failed (a value TOML cannot represent).
    #[error("cannot write {format}: {reason}")]
    Serialize {
        /// Format name.
        format: &'static str,
        /// The serialiser's message.
        reason: String,
    },
}

impl ExportError {
    /// Stable error code.
    pub fn code(&self) -> &'static str {
        match self {
            ExportError::UnknownFormat(_) => "inshape::export::unknown_format",
            ExportError::Firmware { .. } => "inshape::export::firmware",
            ExportError::Serialize { .. } => "inshape::export::serialize",
        }
    }

    /// What to do instead.
    pub fn help(&self) -> String {
        match self {
            ExportError::UnknownFormat(_) => format!("use one of {}", FORMAT_NAMES.join(", ")),
            ExportError::Firmware { .. } => {
                "use `format` = c or json and your own shaper code, or design a shorter shaper (see docs/firmware.md)"
                    .into()
            }
            ExportError::Serialize { .. } => "use `format` = json".into(),
        }
    }
}

/// Renders a design in `format`.
pub fn render(design: &Design, format: Format) -> Result<String, Error> {
    render_for_axis(design, format, Axis::X)
}

/// [`render`] with the axis whose keys the Klipper and Marlin formats write.
pub fn render_for_axis(design: &Design, format: Format, axis: Axis) -> Result<String, Error> {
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
    }
}

/// A comment line after the rows of an uncertified design (CSV readers
/// that take comments skip it; `check --shaper` reads the rows back), so
/// that the file cannot pass for a certified one.
fn csv_failure(design: &Design) -> String {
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
