//! The output formats, their names, and why a design cannot be written in
//! one.

use std::str::FromStr;

use thiserror::Error;

use crate::shaper::ShaperError;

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
    /// spec, see [`klipper_mainline`](super::klipper_mainline)).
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
pub(crate) const FORMAT_NAMES: [&str; Format::ALL.len()] = {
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

impl Format {
    /// Whether certificates ([`certificates_table`](super::certificates_table),
    /// [`certificates_json`](super::certificates_json)) and
    /// [`render_branches`](super::render_branches) come in this format.
    pub const fn writes_certificates(self) -> bool {
        matches!(self, Format::Table | Format::Json)
    }

    /// Whether [`render_sweeps`](super::render_sweeps) writes this format.
    pub const fn writes_sweeps(self) -> bool {
        matches!(self, Format::Table | Format::Json | Format::Csv | Format::C)
    }
}

impl FromStr for Format {
    type Err = ExportError;

    /// The format named `s` (one of [`Format::ALL`]'s [`Format::as_str`]).
    fn from_str(s: &str) -> Result<Self, ExportError> {
        Format::ALL
            .into_iter()
            .find(|f| f.as_str() == s)
            .ok_or_else(|| ExportError::UnknownFormat(s.to_string()))
    }
}

/// Why a design cannot be written in a format.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ExportError {
    /// Not the name of a [`Format`].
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
            ExportError::Firmware { .. } => "inshape::export::firmware",
            ExportError::Serialize { .. } => "inshape::export::serialize",
            ExportError::Shaper(e) => e.code(),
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
            ExportError::Shaper(e) => e.help().into(),
        }
    }
}
