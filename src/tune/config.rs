//! The configuration text of a tune, as each firmware's parser reads it.
//!
//! One section per paste, never two: mainline Klipper and the fork read
//! `printer.cfg` with Python's `configparser` (duplicate sections merge and
//! the later value wins), so a second `[input_shaper]` would silently
//! replace the first. [`section`] writes one `[input_shaper]` with the keys
//! of every axis; alternatives are written through [`commented`].
//!
//! - **Mainline Klipper** (`klippy/extras/input_shaper.py`, `shaper_defs.py`):
//!   `shaper_type_<axis>`, `shaper_freq_<axis>` (a float >= 0) and
//!   `damping_ratio_<axis>` (a float from 0 to the family's maximum);
//!   any other key in the section is refused ("Option ... is not valid").
//! - **The Klipper fork** (dmbutyugin/klipper, branch advanced-features):
//!   the same keys for its named types (`damping_ratio_<axis>` at most
//!   0.25), or `shaper_type_<axis>: custom` with `shaper_a_<axis>` and
//!   `shaper_t_<axis>` (comma-separated Python floats, at most
//!   [`FORK_MAX_IMPULSES`](crate::firmware::klipper::FORK_MAX_IMPULSES), every |A| >= 0.001, times sorted, a duration of
//!   0.001 to 0.2 s).
//! - **RepRapFirmware 3.6+**: one `M593 P"custom" H... T...` line, which
//!   shapes every axis.
//! - **Marlin 2.1.2+**: `M593 X|Y F<Hz> D<zeta>` (ZV only, `D` in [0, 1]).

use std::fmt::Write;

use crate::export::ExportError;
use crate::firmware::klipper::FixedFamily;
use crate::firmware::Axis;
use crate::shaper::Shaper;
use crate::tune::firmware::Firmware;
use crate::tune::result::Candidate;
use crate::Error;

/// What a configuration is written for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Configured<'a> {
    /// A fixed family at a frequency (Hz) and damping.
    Family {
        /// The family.
        family: FixedFamily,
        /// Shaper frequency, Hz.
        frequency_hz: f64,
        /// Design damping.
        damping: f64,
        /// The shaper itself (for firmware that takes impulses).
        shaper: &'a Shaper,
    },
    /// A custom shaper.
    Custom(&'a Shaper),
}

/// The lines of one axis: comments first, then the keys (or the G-code).
struct AxisLines {
    comments: Vec<String>,
    keys: Vec<String>,
}

/// Whether the firmware's config is an `[input_shaper]` section.
fn has_section(firmware: Firmware) -> bool {
    matches!(firmware, Firmware::Klipper | Firmware::KlipperFork)
}

/// The firmware's comment mark: `#` in `printer.cfg`, `;` in G-code.
pub fn comment_mark(firmware: Firmware) -> &'static str {
    if has_section(firmware) {
        "#"
    } else {
        ";"
    }
}

/// `text` with every line commented out for `firmware` (an alternative
/// that pasting the whole output does not configure).
pub fn commented(firmware: Firmware, text: &str) -> String {
    let mark = comment_mark(firmware);
    text.lines()
        .map(|l| {
            if l.starts_with(mark) {
                format!("{l}\n")
            } else {
                format!("{mark} {l}\n")
            }
        })
        .collect()
}

/// The Marlin `M593` note for a family it runs only with Fixed-Time Motion.
fn marlin_refusal(family: FixedFamily) -> String {
    let ei_note = match family {
        FixedFamily::Ei | FixedFamily::TwoHumpEi | FixedFamily::ThreeHumpEi => {
            "; Marlin's EI family is defined differently from Klipper's"
        }
        _ => "",
    };
    format!(
        "M593 runs only ZV; {family} needs Marlin's Fixed-Time Motion (M493, shaper {}){ei_note}",
        family.name().to_ascii_uppercase()
    )
}

fn axis_lines(firmware: Firmware, axis: Axis, what: Configured<'_>) -> Result<AxisLines, Error> {
    let x = axis.key();
    let mut comments = Vec::new();
    let mut keys = Vec::new();
    match (firmware, what) {
        (
            Firmware::Klipper | Firmware::KlipperFork,
            Configured::Family {
                family,
                frequency_hz,
                damping,
                ..
            },
        ) => {
            keys.push(format!("shaper_type_{x}: {family}"));
            keys.push(format!("shaper_freq_{x}: {}", decimal(frequency_hz, 3)));
            keys.push(format!("damping_ratio_{x}: {}", plain(damping)));
        }
        (
            Firmware::Marlin,
            Configured::Family {
                family,
                frequency_hz,
                damping,
                ..
            },
        ) => {
            if family != FixedFamily::Zv {
                return Err(refused(firmware, marlin_refusal(family)));
            }
            if !(0.0..=1.0).contains(&damping) {
                return Err(refused(
                    firmware,
                    format!("its damping {damping} is outside M593's 0 to 1"),
                ));
            }
            comments.push(format!(
                "; Marlin 2.1.2 or later with INPUT_SHAPING_{}: ZV at F Hz, damping D",
                x.to_ascii_uppercase()
            ));
            keys.push(format!(
                "M593 {} F{} D{}",
                x.to_ascii_uppercase(),
                decimal(frequency_hz, 3),
                plain(damping)
            ));
        }
        (Firmware::Klipper, Configured::Custom(_)) => {
            return Err(refused(
                firmware,
                "it runs only its named shaper types".into(),
            ))
        }
        (Firmware::Marlin, Configured::Custom(_)) => {
            return Err(refused(firmware, "M593 runs only ZV".into()))
        }
        (Firmware::KlipperFork, Configured::Custom(s)) => {
            if let Some(reason) = firmware.custom_problem(s) {
                return Err(refused(firmware, reason));
            }
            // Full precision: the fork parses Python floats, and 9 decimals
            // already move a designed zero.
            let a: Vec<String> = s
                .impulses()
                .iter()
                .map(|i| format!("{:?}", i.amplitude))
                .collect();
            let t: Vec<String> = s
                .impulses()
                .iter()
                .map(|i| format!("{:?}", i.time))
                .collect();
            comments.push(format!(
                "# axis {}: a custom shaper for the Klipper fork (dmbutyugin/klipper, branch advanced-features)",
                x.to_ascii_uppercase()
            ));
            keys.push(format!("shaper_type_{x}: custom"));
            keys.push(format!("shaper_a_{x}: {}", a.join(", ")));
            keys.push(format!("shaper_t_{x}: {}", t.join(", ")));
        }
        (Firmware::Rrf, what) => {
            let s = match what {
                Configured::Custom(s) => s,
                Configured::Family { shaper, .. } => shaper,
            };
            if let Some(reason) = firmware.custom_problem(s) {
                return Err(refused(firmware, reason));
            }
            let imps = s.impulses();
            let h: Vec<String> = imps[..imps.len() - 1]
                .iter()
                .map(|i| format!("{:.7}", i.amplitude))
                .collect();
            let t: Vec<String> = imps[1..].iter().map(|i| format!("{:.7}", i.time)).collect();
            comments.push(
                "; RepRapFirmware 3.6 or later (shapes every axis): H = amplitudes of all impulses but the last, T = delays [s] of all impulses but the first"
                    .into(),
            );
            keys.push(format!(
                "M593 P\"custom\" H{} T{}",
                h.join(":"),
                t.join(":")
            ));
        }
    }
    Ok(AxisLines { comments, keys })
}

/// `x` rounded to `places` decimals, trailing zeros dropped down to one
/// (`60.0`, `37.4`, `49.25`): plain digits and a dot, which every
/// firmware's number parser reads.
fn decimal(x: f64, places: usize) -> String {
    let s = format!("{x:.places$}");
    let trimmed = s.trim_end_matches('0');
    if trimmed.ends_with('.') {
        format!("{trimmed}0")
    } else {
        trimmed.to_string()
    }
}

/// `x` in the shortest plain decimal that reads back as `x` (no exponent).
fn plain(x: f64) -> String {
    let s = format!("{x}");
    if s.contains('.') {
        s
    } else {
        format!("{s}.0")
    }
}

/// The configuration lines for `what` on `firmware`, for `axis`, as a
/// complete paste (with `[input_shaper]` for Klipper); a shaper the firmware
/// cannot run is [`ExportError::Firmware`] (as a design's export in that
/// firmware's format is).
pub fn config(firmware: Firmware, axis: Axis, what: Configured<'_>) -> Result<String, Error> {
    join(firmware, vec![axis_lines(firmware, axis, what)?])
}

/// One paste from the lines of each axis.
fn join(firmware: Firmware, axes: Vec<AxisLines>) -> Result<String, Error> {
    let mut out = String::new();
    if firmware == Firmware::Rrf {
        // M593 shapes every axis: one line, so one shaper.
        if axes.windows(2).any(|w| w[0].keys != w[1].keys) {
            return Err(refused(
                firmware,
                "M593 runs one shaper for every axis; tune the axes together (--shared) for one shaper".into(),
            ));
        }
    }
    let axes: Vec<AxisLines> = if firmware == Firmware::Rrf {
        axes.into_iter().take(1).collect()
    } else {
        axes
    };
    for a in &axes {
        for c in &a.comments {
            if !out.contains(c.as_str()) {
                let _ = writeln!(out, "{c}");
            }
        }
    }
    if has_section(firmware) {
        let _ = writeln!(out, "[input_shaper]");
    }
    for a in &axes {
        for k in &a.keys {
            let _ = writeln!(out, "{k}");
        }
    }
    Ok(out)
}

/// `firmware` cannot run a shaper, for `reason`.
fn refused(firmware: Firmware, reason: String) -> Error {
    ExportError::Firmware {
        firmware: firmware.name(),
        reason,
    }
    .into()
}

/// What a tune candidate configures.
fn configured<'a>(candidate: &Candidate, shaper: &'a Shaper) -> Configured<'a> {
    match (candidate.family, candidate.frequency_hz) {
        (Some(family), Some(frequency_hz)) => Configured::Family {
            family,
            frequency_hz,
            damping: candidate.damping,
            shaper,
        },
        _ => Configured::Custom(shaper),
    }
}

fn candidate_shaper(firmware: Firmware, candidate: &Candidate) -> Result<Shaper, Error> {
    candidate.to_shaper().ok_or_else(|| {
        refused(
            firmware,
            "the candidate's impulses are not a valid shaper".into(),
        )
    })
}

/// The configuration lines of a tune candidate (a family pick or a custom
/// shaper) on `firmware`, for `axis`.
pub fn candidate_config(
    firmware: Firmware,
    axis: Axis,
    candidate: &Candidate,
) -> Result<String, Error> {
    section(firmware, &[(axis, candidate)])
}

/// One paste configuring every axis of `picks` (each axis at most once):
/// one `[input_shaper]` section with each axis's keys (Klipper and the
/// fork), one `M593` line per axis (Marlin), or one `M593 P"custom"` line
/// (RepRapFirmware, which needs the same shaper for every axis).
pub fn section(firmware: Firmware, picks: &[(Axis, &Candidate)]) -> Result<String, Error> {
    if let Some(w) = picks
        .iter()
        .enumerate()
        .find(|(i, (a, _))| picks[..*i].iter().any(|(b, _)| b == a))
    {
        return Err(refused(
            firmware,
            format!("axis {} is given twice", (w.1).0),
        ));
    }
    let lines = picks
        .iter()
        .map(|(axis, c)| {
            let shaper = candidate_shaper(firmware, c)?;
            axis_lines(firmware, *axis, configured(c, &shaper))
        })
        .collect::<Result<Vec<_>, _>>()?;
    join(firmware, lines)
}
