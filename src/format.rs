//! The one list of shaper formats: every name, and which of them a shaper is
//! read from ([`crate::shaper::read_shaper`]) and a design written in
//! ([`crate::export::render`]). A leaf, so that reading (layer 0) and writing
//! (the output layer) share it.

/// A format a shaper is read from, a design written in, or both
/// ([`Format::reads`], [`Format::writes`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Format {
    /// Human-readable table with the certificate summary (written).
    Table,
    /// One JSON object (docs/cli.md), floats at full precision; read back
    /// from it, or from any `{"impulses": [{"time", "amplitude"}, ...]}`.
    Json,
    /// The JSON object as TOML (written).
    Toml,
    /// `time,amplitude` header and one row per impulse (seconds).
    Csv,
    /// A RepRapFirmware `M593 P"custom"` command (RRF 3.6 and later): `H`
    /// the amplitudes but the last, `T` the delays of the impulses but the
    /// first.
    Rrf,
    /// Mainline Klipper's named shapers: `shaper_type_x`, `shaper_freq_x`,
    /// `damping_ratio_x` (alias `klipper-mainline`). Read here; written by
    /// [`klipper_mainline`](crate::export::klipper_mainline), which compares
    /// the design with mainline's families, not by
    /// [`render`](crate::export::render).
    Klipper,
    /// `[input_shaper]` lines for the Klipper fork with custom shapers
    /// (`shaper_a_x`/`shaper_t_x`, any axis).
    KlipperFork,
    /// A self-contained C header with the impulse arrays and metadata
    /// (written).
    C,
    /// A RepRapFirmware 3.4/3.5 `M593 P"custom"` command (`H` the cumulative
    /// amplitudes but the last, `T` the durations between impulses).
    Rrf35,
    /// Marlin's `M593 F<Hz> D<zeta>` (ZV shapers only; written).
    Marlin,
}

impl Format {
    /// Every format, in the order a front end lists them.
    pub const ALL: [Format; 10] = [
        Format::Table,
        Format::Json,
        Format::Toml,
        Format::Csv,
        Format::Rrf,
        Format::Klipper,
        Format::KlipperFork,
        Format::C,
        Format::Rrf35,
        Format::Marlin,
    ];

    /// The other name of mainline Klipper's format.
    pub const KLIPPER_ALIAS: &'static str = "klipper-mainline";

    /// The format's name.
    pub const fn as_str(self) -> &'static str {
        match self {
            Format::Table => "table",
            Format::Json => "json",
            Format::Toml => "toml",
            Format::Csv => "csv",
            Format::Rrf => "rrf",
            Format::Klipper => "klipper",
            Format::KlipperFork => "klipper-fork",
            Format::C => "c",
            Format::Rrf35 => "rrf35",
            Format::Marlin => "marlin",
        }
    }

    /// The format of a name ([`Format::as_str`], or
    /// [`Format::KLIPPER_ALIAS`]).
    pub fn from_name(name: &str) -> Option<Format> {
        if name == Format::KLIPPER_ALIAS {
            return Some(Format::Klipper);
        }
        Format::ALL.into_iter().find(|f| f.as_str() == name)
    }

    /// What a design written in the format is, in one line (a front end's
    /// help text).
    pub const fn summary(self) -> &'static str {
        match self {
            Format::Table => "Impulses and the certificate, for people",
            Format::Json => "One JSON object (the fixed contract of docs/cli.md)",
            Format::Toml => "The JSON object as TOML",
            Format::Csv => "`time,amplitude` rows, seconds",
            Format::Rrf => "RepRapFirmware 3.6+ `M593 P\"custom\"` command",
            Format::Klipper => {
                "Mainline Klipper's closest fixed family (`shaper_type_x`, `shaper_freq_x`, `damping_ratio_x`), compared with the design (alias klipper-mainline)"
            }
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

    /// What a shaper read in the format is, in one line (a front end's help
    /// text); `None` for a format that is only written.
    pub const fn read_summary(self) -> Option<&'static str> {
        match self {
            Format::Json => {
                Some("`{\"impulses\": [{\"time\", \"amplitude\"}, ...]}` or a design's JSON")
            }
            Format::Csv => Some("`time,amplitude` rows"),
            Format::Klipper => Some(
                "Mainline Klipper `shaper_type_x`/`shaper_freq_x`/`damping_ratio_x` (config or SET_INPUT_SHAPER; alias klipper-mainline)",
            ),
            Format::KlipperFork => {
                Some("Klipper fork `shaper_a_x`/`shaper_t_x` (config or SET_INPUT_SHAPER)")
            }
            Format::Rrf => Some("RepRapFirmware 3.6+ `M593 P\"custom\" H<amplitudes> T<delays>`"),
            Format::Rrf35 => {
                Some("RepRapFirmware 3.4/3.5 `M593 P\"custom\" H<cumulative> T<durations>`")
            }
            Format::Table | Format::Toml | Format::C | Format::Marlin => None,
        }
    }

    /// Whether a shaper is read from this format.
    pub const fn reads(self) -> bool {
        self.read_summary().is_some()
    }

    /// Whether [`render`](crate::export::render) writes a design in this
    /// format (every format but mainline Klipper's, whose lines
    /// [`klipper_mainline`](crate::export::klipper_mainline) writes from a
    /// comparison with the spec).
    pub const fn writes(self) -> bool {
        !matches!(self, Format::Klipper)
    }

    /// The format a file name's extension settles (`.json`, `.csv`), as
    /// `check --shaper FILE` reads it; `None` to decide from the text.
    pub fn of_file_name(file_name: &str) -> Option<Format> {
        match std::path::Path::new(file_name)
            .extension()
            .and_then(|e| e.to_str())
        {
            Some("json") => Some(Format::Json),
            Some("csv") => Some(Format::Csv),
            _ => None,
        }
    }

    /// The format to read a shaper file named `file_name` in, as `check
    /// --shaper FILE` does: `chosen` if one was given, else the one the
    /// extension settles ([`Format::of_file_name`]); `None` to decide from
    /// the text.
    pub fn of_shaper_file(chosen: Option<Format>, file_name: &str) -> Option<Format> {
        chosen.or_else(|| Format::of_file_name(file_name))
    }

    /// The names of the formats `keep` holds ([`Format::reads`] or
    /// [`Format::writes`]), joined for a message: "json, csv, ...".
    pub fn names_that(keep: fn(Format) -> bool) -> String {
        Format::ALL
            .into_iter()
            .filter(|&f| keep(f))
            .map(Format::as_str)
            .collect::<Vec<_>>()
            .join(", ")
    }
}
