//! Firmware shapers: the named shapers 3D-printer firmware runs, as that
//! firmware defines them (from their published definitions), and reading a
//! firmware's shaper line back as impulses.
//!
//! - [`klipper`]: mainline Klipper's `zv`, `mzv`, `zvd`, `ei`, `2hump_ei`,
//!   `3hump_ei` (and how close one comes to a design), the fork's limits;
//! - `rrf`: RepRapFirmware 3.4+ `M593 P"zvd"|"zvdd"|"zvddd"|"mzv"|"ei2"|"ei3"`;
//! - `marlin`: Marlin's `M593 F<Hz> D<zeta>` (ZV);
//!
//! [`read_firmware_shaper`] reads every shaper file `check --shaper` takes:
//! the impulse formats of [`crate::shaper::read_shaper`] and these named
//! shapers.

pub mod klipper;
pub(crate) mod limits;
pub(crate) mod marlin;
pub(crate) mod rrf;

/// The axis whose configuration keys a firmware line names (and the machine
/// axis a measurement belongs to).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// The X axis.
    #[default]
    X,
    /// The Y axis.
    Y,
}

impl Axis {
    /// `x` or `y`, as in `shaper_type_x`.
    pub fn key(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
        }
    }
}

impl std::fmt::Display for Axis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.key())
    }
}

use crate::builtin::{spec_for, Family};
use crate::certify::requirements;
use crate::error::Error;
use crate::format::Format;
use crate::outcome::Design;
use crate::pipeline::design_of_shaper;
use crate::shaper::{self, ImportError, ImportedShaper, Shaper};
use crate::solve::RunOptions;

/// Every firmware built-in name [`firmware_design`] takes.
pub const FIRMWARE_BUILTINS: [&str; 13] = [
    "klipper:zv",
    "klipper:mzv",
    "klipper:zvd",
    "klipper:ei",
    "klipper:2hump_ei",
    "klipper:3hump_ei",
    "rrf:zvd",
    "rrf:zvdd",
    "rrf:zvddd",
    "rrf:mzv",
    "rrf:ei2",
    "rrf:ei3",
    "marlin:zv",
];

/// A firmware's built-in shaper by name (`klipper:ei`, `rrf:ei2`,
/// `marlin:zv`, see [`FIRMWARE_BUILTINS`]) at `frequency_hz` and `damping`
/// (Klipper's `damping_ratio`, RepRapFirmware's `S`, Marlin's `D`),
/// certified against the inshape family it stands for at the same frequency
/// and damping (the EI family at V = 5 %): the certificate measures what the
/// firmware's definition loses against the exact design (e.g. Klipper's EI
/// curve fit, RepRapFirmware's ei2 on the damped period); a shaper that
/// fails it comes back with its failed certificate.
pub fn firmware_design(name: &str, frequency_hz: f64, damping: f64) -> Result<Design, Error> {
    let lower = name.trim().to_ascii_lowercase();
    let unknown = || Error::Usage {
        message: format!("unknown firmware built-in `{name}`"),
        help: format!("use one of {}", FIRMWARE_BUILTINS.join(", ")),
    };
    let (shaper, family): (Shaper, Family) = match lower.split_once(':') {
        Some(("rrf", kind)) => {
            let kind = rrf::RrfShaper::from_name(kind).ok_or_else(unknown)?;
            let family = match kind {
                rrf::RrfShaper::Zvd => Family::Zvd,
                rrf::RrfShaper::Zvdd => Family::Zvdd,
                rrf::RrfShaper::Zvddd => Family::Zvddd,
                rrf::RrfShaper::Mzv => Family::Mzv,
                rrf::RrfShaper::Ei2 => Family::Ei(2),
                rrf::RrfShaper::Ei3 => Family::Ei(3),
            };
            (rrf::shaper(kind, frequency_hz, damping)?, family)
        }
        Some(("klipper", kind)) => {
            let family = klipper::FixedFamily::from_name(kind).ok_or_else(unknown)?;
            (family.shaper(frequency_hz, damping)?, family.exact_family())
        }
        Some(("marlin", "zv")) => (marlin::zv(frequency_hz, damping)?, Family::Zv),
        _ => return Err(unknown()),
    };
    let spec = spec_for(family, frequency_hz, damping, None).validated()?;
    let control = RunOptions::default();
    let control = control.control();
    let mut design = design_of_shaper(&spec, shaper, &requirements(&spec), control)?;
    design.name = lower;
    design.notes.push(format!(
        "certified against inshape's exact {} at {frequency_hz} Hz, damping {damping}",
        family.name()
    ));
    Ok(design)
}

/// Reads a shaper file: impulses (JSON, CSV, Klipper fork lines, `M593
/// P"custom"`), or a firmware's named shaper (`shaper_type_x: ei` with
/// `shaper_freq_x` of mainline Klipper, `M593 P"zvd" F40 S0.1` of
/// RepRapFirmware, `M593 X F40 D0.1` of Marlin), turned into the impulses
/// that firmware runs (seconds, unit sum). `format` as in
/// [`shaper::read_shaper`] (`None`: decided from the text).
///
/// ```
/// use inshape::firmware::read_firmware_shaper;
/// let zvd = read_firmware_shaper("M593 P\"zvd\" F40 S0.1", None).unwrap();
/// assert_eq!(zvd.shaper.len(), 3);
/// let zv = read_firmware_shaper("M593 X F40 D0.1", None).unwrap();
/// assert_eq!(zv.shaper.len(), 2);
/// let ei = read_firmware_shaper("shaper_type_x: ei\nshaper_freq_x: 48.6", None).unwrap();
/// assert_eq!(ei.shaper.len(), 3);
/// ```
pub fn read_firmware_shaper(text: &str, format: Option<Format>) -> Result<ImportedShaper, Error> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    match shaper::read_shaper(text, format) {
        Err(ImportError::Named { what, .. }) if what.starts_with("M593") => Ok(named_m593(text)?),
        // The fork's format names impulse lines only: mainline lines are an error there.
        Err(e @ ImportError::Named { .. }) if format == Some(Format::KlipperFork) => Err(e.into()),
        Err(ImportError::Named { .. }) => Ok(klipper::read_mainline(text)?),
        other => Ok(other?),
    }
}

/// A named `M593`: RepRapFirmware's `P"name"` with `F` and `S`, or Marlin's
/// ZV (no `P`) with `F` and `D`.
fn named_m593(text: &str) -> Result<ImportedShaper, ImportError> {
    let m = shaper::m593_line(text)?;
    let missing = |what: &str| ImportError::Syntax {
        line: m.line,
        column: 1,
        message: format!("this `M593` needs {what}"),
    };
    let frequency = m
        .number('F')?
        .ok_or_else(|| missing("`F` (the frequency, Hz)"))?;
    let located = |letter: char, e: String| ImportError::Syntax {
        line: m.line,
        column: m.get(letter).map_or(1, |(c, _)| c),
        message: e,
    };
    let (shaper, read_as) = match m.shaper_type() {
        Some(name) => {
            let kind = rrf::RrfShaper::from_name(&name).ok_or_else(|| {
                located(
                    'P',
                    format!(
                        "unknown RepRapFirmware shaper `{name}`; it has {}, custom and none",
                        rrf::RRF_SHAPER_NAMES.join(", ")
                    ),
                )
            })?;
            let damping = m.number('S')?.unwrap_or(rrf::DEFAULT_DAMPING);
            let s =
                rrf::shaper(kind, frequency, damping).map_err(|e| located('S', e.to_string()))?;
            (
                s,
                format!("RepRapFirmware M593 P\"{name}\" at {frequency} Hz, damping {damping}"),
            )
        }
        None => {
            let damping = m.number('D')?.unwrap_or(marlin::DEFAULT_DAMPING);
            let s = marlin::zv(frequency, damping).map_err(|e| located('F', e.to_string()))?;
            (
                s,
                format!("Marlin M593 (ZV) at {frequency} Hz, damping {damping}"),
            )
        }
    };
    Ok(ImportedShaper {
        given_sum: shaper.amplitude_sum(),
        shaper,
        read_as,
    })
}
