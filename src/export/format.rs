//! What the output formats write besides designs, their names, and why a
//! design cannot be written in one.

use std::str::FromStr;

use thiserror::Error;

pub use crate::format::Format;
use crate::shaper::ShaperError;

impl Format {
    /// Whether certificates ([`certificates_table`](super::certificates_table),
    /// [`certificates_json`](super::certificates_json)) and
    /// [`render_branches`](super::render_branches) come in this format.
    pub const fn writes_certificates(self) -> bool {
        matches!(self, Format::Table | Format::Json)
    }

    /// Whether this format holds exactly one shaper (firmware lines and the
    /// C header), so a list of several (a branch census) has no form in it.
    pub const fn takes_one_shaper(self) -> bool {
        !matches!(
            self,
            Format::Table | Format::Json | Format::Toml | Format::Csv
        )
    }

    /// Whether [`render_sweeps`](super::render_sweeps) writes this format.
    pub const fn writes_sweeps(self) -> bool {
        matches!(self, Format::Table | Format::Json | Format::Csv | Format::C)
    }
}

impl FromStr for Format {
    type Err = ExportError;

    /// The format named `s` ([`Format::from_name`]).
    fn from_str(s: &str) -> Result<Self, ExportError> {
        Format::from_name(s).ok_or_else(|| ExportError::UnknownFormat(s.to_string()))
    }
}

/// Why a design cannot be written in a format.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ExportError {
    /// Not the name of a [`Format`].
    #[error("unknown format `{0}`")]
    UnknownFormat(String),
    /// A format shapers are read from but designs are not written in by
    /// [`render`](super::render) (mainline Klipper's lines come from
    /// [`klipper_mainline`](super::klipper_mainline)).
    #[error("`{}` is read, not written by `render`", .0.as_str())]
    NotWritten(Format),
    /// The firmware cannot run this shaper.
    #[error("{firmware} cannot run this shaper: {reason}")]
    Firmware {
        /// Which firmware.
        firmware: &'static str,
        /// What it would reject.
        reason: String,
    },
    /// The shaper cannot be written in the format's units (e.g. its times
    /// overflow in seconds).
    #[error(transparent)]
    Shaper(#[from] ShaperError),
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
            ExportError::NotWritten(_) => "inshape::export::not_written",
            ExportError::Firmware { .. } => "inshape::export::firmware",
            ExportError::Serialize { .. } => "inshape::export::serialize",
            ExportError::Shaper(e) => e.code(),
        }
    }

    /// What to do instead.
    pub fn help(&self) -> String {
        match self {
            ExportError::UnknownFormat(_) => format!("use one of {}", Format::names_that(|_| true)),
            ExportError::NotWritten(Format::Klipper) => format!(
                "write mainline Klipper's lines with `export::klipper_mainline` (they compare the design with its spec), or use one of {}",
                Format::names_that(Format::writes)
            ),
            ExportError::NotWritten(_) => {
                format!("use one of {}", Format::names_that(Format::writes))
            }
            ExportError::Firmware { .. } => {
                "use `format` = c or json and your own shaper code, or design a shorter shaper (see docs/firmware.md)"
                    .into()
            }
            ExportError::Serialize { .. } => "use `format` = json".into(),
            ExportError::Shaper(e) => e.help().into(),
        }
    }
}
