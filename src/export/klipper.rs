//! `klipper`: `shaper_a`/`shaper_t` lines for Klipper forks with custom shapers
//! (docs/firmware.md).

use super::provenance;
use super::ExportError;
use crate::Error;

use crate::Design;
use std::fmt::Write;

/// Bounds the Klipper fork's `parse_custom_shaper` enforces: every |A| at
/// least 0.001 and a duration between 0.001 s and 0.2 s.
pub(super) const KLIPPER_MIN_AMPLITUDE: f64 = 0.001;

pub(super) const KLIPPER_MIN_DURATION: f64 = 0.001;

pub(super) const KLIPPER_MAX_DURATION: f64 = 0.2;

/// `[input_shaper]` lines with `shaper_type_x: custom`, `shaper_a_x` and
/// `shaper_t_x` (times in seconds), as read by the Klipper fork that accepts
/// custom shapers (dmbutyugin/klipper, see `docs/firmware.md`), and the
/// equivalent `SET_INPUT_SHAPER` command as a comment.
pub fn klipper(design: &Design) -> Result<String, Error> {
    let imps = design.shaper.impulses();
    let reject = |reason: String| ExportError::Firmware {
        firmware: "the Klipper fork",
        reason,
    };
    if let Some((k, i)) = imps
        .iter()
        .enumerate()
        .find(|(_, i)| i.amplitude.abs() < KLIPPER_MIN_AMPLITUDE)
    {
        return Err(reject(format!(
            "impulse {} has amplitude {:.2e}; every |A| must be at least {KLIPPER_MIN_AMPLITUDE}",
            k + 1,
            i.amplitude
        ))
        .into());
    }
    let d = design.shaper.duration();
    if imps.len() > 1 && d < KLIPPER_MIN_DURATION {
        return Err(reject(format!(
            "its duration {d:.6} s is below {KLIPPER_MIN_DURATION} s"
        ))
        .into());
    }
    if d > KLIPPER_MAX_DURATION {
        return Err(reject(format!(
            "its duration {d:.6} s is above {KLIPPER_MAX_DURATION} s"
        ))
        .into());
    }
    let a: Vec<String> = imps.iter().map(|i| format!("{:.9}", i.amplitude)).collect();
    let t: Vec<String> = imps.iter().map(|i| format!("{:.9}", i.time)).collect();
    let mut out = String::new();
    let _ = writeln!(out, "# {}", provenance(design));
    let _ = writeln!(
        out,
        "# For a Klipper fork with custom shapers (dmbutyugin/klipper); for the Y axis use the _y keys."
    );
    let _ = writeln!(out, "[input_shaper]");
    let _ = writeln!(out, "shaper_type_x: custom");
    let _ = writeln!(out, "shaper_a_x: {}", a.join(", "));
    let _ = writeln!(out, "shaper_t_x: {}", t.join(", "));
    let _ = writeln!(
        out,
        "# at run time: SET_INPUT_SHAPER SHAPER_TYPE_X=custom SHAPER_A_X={} SHAPER_T_X={}",
        a.join(","),
        t.join(",")
    );
    Ok(out)
}
