//! The configuration text of a tune, as each firmware's parser reads it;
//! [`Firmware::runs`] decides how a firmware runs a candidate.
//!
//! One section per paste, never two: mainline Klipper and the fork read
//! `printer.cfg` with Python's `configparser` (duplicate sections merge and
//! the later value wins), so a second `[input_shaper]` would silently
//! replace the first. [`section`] writes one `[input_shaper]` with the keys
//! of every axis; alternatives are written through [`commented`].
//!
//! - **Mainline Klipper** (`klippy/extras/input_shaper.py`, `shaper_defs.py`):
//!   `shaper_type_<axis>` (a named type, or `mzv(n=N, t=T)` / `ei(v_tol=V)`
//!   with plain decimals), `shaper_freq_<axis>` (a float >= 0) and
//!   `damping_ratio_<axis>` (a float from 0 to the family's maximum); any
//!   other key in the section is refused ("Option ... is not valid"). The
//!   run-time `SET_INPUT_SHAPER` form is given as a comment, a type with
//!   arguments quoted (extended G-code parameters are split shell-style).
//! - **The Klipper fork** (dmbutyugin/klipper, branch advanced-features):
//!   the same keys for its named types (`damping_ratio_<axis>` at most
//!   0.25), or `shaper_type_<axis>: custom` with `shaper_a_<axis>` and
//!   `shaper_t_<axis>` (comma-separated Python floats, at most 5, every
//!   |A| >= 0.001, times sorted, a duration of 0.001 to 0.2 s).
//! - **RepRapFirmware 3.6+** and **3.4/3.5**: one `M593 P"custom" H... T...`
//!   line, which shapes every axis (3.6: `H` each amplitude but the last,
//!   `T` each delay from the first; 3.4/3.5: `H` cumulative, `T` the
//!   durations between impulses).
//! - **Marlin 2.1.2+**: `M593 X|Y F<Hz> D<zeta>` (ZV only, `D` in [0, 1]).

use std::fmt::Write;

use crate::export::ExportError;
use crate::firmware::klipper::{plain_decimal, ARGUMENT_DECIMALS};
use crate::firmware::rrf::{custom_line, custom_line_35};
use crate::firmware::Axis;
use crate::tune::firmware::{Firmware, Runs, FREQUENCY_DECIMALS};
use crate::tune::result::Candidate;
use crate::Error;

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

/// `firmware` cannot run a shaper, for `reason`.
fn refused(firmware: Firmware, reason: String) -> Error {
    ExportError::Firmware {
        firmware: firmware.name(),
        reason,
    }
    .into()
}

fn axis_lines(firmware: Firmware, axis: Axis, candidate: &Candidate) -> Result<AxisLines, Error> {
    let runs = candidate
        .runs_on(firmware)
        .map_err(|reason| refused(firmware, reason))?;
    let shaper = candidate.to_shaper().ok_or_else(|| {
        refused(
            firmware,
            "the candidate's impulses are not a valid shaper".into(),
        )
    })?;
    let imps = shaper.impulses();
    let x = axis.key();
    let up = x.to_ascii_uppercase();
    let mut comments = Vec::new();
    let mut keys = Vec::new();
    match (firmware, runs) {
        (
            Firmware::Klipper | Firmware::KlipperFork,
            Runs::Type {
                shaper_type,
                frequency_hz,
                damping,
            },
        ) => {
            let freq = plain_decimal(frequency_hz, FREQUENCY_DECIMALS);
            let zeta = plain_decimal(damping, ARGUMENT_DECIMALS);
            keys.push(format!("shaper_type_{x}: {}", shaper_type.config_value()));
            keys.push(format!("shaper_freq_{x}: {freq}"));
            keys.push(format!("damping_ratio_{x}: {zeta}"));
            let value = shaper_type.gcode_value();
            let value = if shaper_type.has_arguments() {
                format!("\"{value}\"")
            } else {
                value
            };
            keys.push(format!(
                "# at run time: SET_INPUT_SHAPER SHAPER_TYPE_{up}={value} SHAPER_FREQ_{up}={freq} DAMPING_RATIO_{up}={zeta}"
            ));
        }
        (
            Firmware::Marlin,
            Runs::Type {
                frequency_hz,
                damping,
                ..
            },
        ) => {
            comments.push(format!(
                "; Marlin 2.1.2 or later with INPUT_SHAPING_{up}: ZV at F Hz, damping D"
            ));
            keys.push(format!(
                "M593 {up} F{} D{}",
                plain_decimal(frequency_hz, FREQUENCY_DECIMALS),
                plain_decimal(damping, ARGUMENT_DECIMALS)
            ));
        }
        (Firmware::KlipperFork, _) => {
            // Full precision: the fork parses Python floats, and 9 decimals
            // already move a designed zero.
            let a: Vec<String> = imps.iter().map(|i| format!("{:?}", i.amplitude)).collect();
            let t: Vec<String> = imps.iter().map(|i| format!("{:?}", i.time)).collect();
            comments.push(format!(
                "# axis {up}: a custom shaper for the Klipper fork (dmbutyugin/klipper, branch advanced-features)"
            ));
            keys.push(format!("shaper_type_{x}: custom"));
            keys.push(format!("shaper_a_{x}: {}", a.join(", ")));
            keys.push(format!("shaper_t_{x}: {}", t.join(", ")));
        }
        (Firmware::Rrf, _) => {
            comments.push(
                "; RepRapFirmware 3.6 or later (shapes every axis): H = amplitudes of all impulses but the last, T = delays [s] of all impulses but the first"
                    .into(),
            );
            keys.push(custom_line(imps));
        }
        (Firmware::Rrf35, _) => {
            comments.push(
                "; RepRapFirmware 3.4/3.5 (shapes every axis): H = cumulative amplitudes of all impulses but the last, T = durations [s] between consecutive impulses"
                    .into(),
            );
            keys.push(custom_line_35(imps));
        }
        (Firmware::Klipper | Firmware::Marlin, Runs::Impulses) => {
            return Err(refused(firmware, "it runs no custom impulses".into()))
        }
    }
    Ok(AxisLines { comments, keys })
}

/// One paste from the lines of each axis.
fn join(firmware: Firmware, axes: Vec<AxisLines>) -> Result<String, Error> {
    let mut out = String::new();
    // M593 P"custom" shapes every axis: one line, so one shaper.
    if firmware.shapes_every_axis() && axes.windows(2).any(|w| w[0].keys != w[1].keys) {
        return Err(refused(
            firmware,
            "M593 runs one shaper for every axis; tune the axes together (--shared) for one shaper"
                .into(),
        ));
    }
    let axes: Vec<AxisLines> = if firmware.shapes_every_axis() {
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

/// The configuration lines of a tune candidate on `firmware`, for `axis`;
/// a candidate the firmware cannot run is [`ExportError::Firmware`] (as a
/// design's export in that firmware's format is).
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
        .map(|(axis, c)| axis_lines(firmware, *axis, c))
        .collect::<Result<Vec<_>, _>>()?;
    join(firmware, lines)
}
