//! Firmware shapers: the named shapers 3D-printer firmware runs, as that
//! firmware defines them (from their published definitions), and reading a
//! firmware's shaper line back as impulses.
//!
//! - [`rrf`]: RepRapFirmware 3.4+ `M593 P"zvd"|"zvdd"|"zvddd"|"mzv"|"ei2"|"ei3"`;
//! - [`marlin`]: Marlin's `M593 F<Hz> D<zeta>` (ZV);
//!
//! [`read_firmware_shaper`] reads every shaper file `check --shaper` takes:
//! the impulse formats of [`crate::shaper::read_shaper`] and these named
//! shapers.

pub mod marlin;
pub mod rrf;

use crate::shaper::{self, ImportError, ImportedShaper, ShaperFormat};

/// Reads a shaper file: impulses (JSON, CSV, Klipper fork lines, `M593
/// P"custom"`), or a firmware's named shaper (`M593 P"zvd" F40 S0.1` of
/// RepRapFirmware, `M593 X F40 D0.1` of Marlin), turned into the impulses
/// that firmware runs (seconds, unit sum).
///
/// ```
/// use inshape::firmware::read_firmware_shaper;
/// use inshape::shaper::ShaperFormat;
/// let zvd = read_firmware_shaper("M593 P\"zvd\" F40 S0.1", ShaperFormat::Auto).unwrap();
/// assert_eq!(zvd.shaper.len(), 3);
/// let zv = read_firmware_shaper("M593 X F40 D0.1", ShaperFormat::Auto).unwrap();
/// assert_eq!(zv.shaper.len(), 2);
/// ```
pub fn read_firmware_shaper(
    text: &str,
    format: ShaperFormat,
) -> Result<ImportedShaper, ImportError> {
    match shaper::read_shaper(text, format) {
        Err(ImportError::Named { .. }) => named_m593(text),
        other => other,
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
