//! The configuration lines of a tune candidate for the firmware that runs
//! it ([`Firmware::runs`] decides how).

use std::fmt::Write;

use crate::export::ExportError;
use crate::firmware::klipper::{plain_decimal, ARGUMENT_DECIMALS};
use crate::tune::firmware::{Axis, Firmware, Runs, FREQUENCY_DECIMALS};
use crate::tune::result::Candidate;
use crate::Error;

/// `firmware` cannot run a shaper, for `reason`.
fn refused(firmware: Firmware, reason: String) -> Error {
    ExportError::Firmware {
        firmware: firmware.name(),
        reason,
    }
    .into()
}

/// The configuration lines of a tune candidate on `firmware`, for `axis`;
/// a candidate the firmware cannot run is [`ExportError::Firmware`] (as a
/// design's export in that firmware's format is).
pub fn candidate_config(
    firmware: Firmware,
    axis: Axis,
    candidate: &Candidate,
) -> Result<String, Error> {
    let runs = candidate
        .runs_on(firmware)
        .map_err(|reason| refused(firmware, reason))?;
    let x = axis.key();
    let up = x.to_ascii_uppercase();
    let mut out = String::new();
    let shaper = candidate
        .to_shaper()
        .ok_or_else(|| refused(firmware, "its impulses are not a valid shaper".into()))?;
    let imps = shaper.impulses();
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
            let _ = writeln!(out, "[input_shaper]");
            let _ = writeln!(out, "shaper_type_{x}: {}", shaper_type.config_value());
            let _ = writeln!(out, "shaper_freq_{x}: {freq}");
            let _ = writeln!(out, "damping_ratio_{x}: {zeta}");
            let value = shaper_type.gcode_value();
            let value = if shaper_type.has_arguments() {
                format!("\"{value}\"")
            } else {
                value
            };
            let _ = writeln!(
                out,
                "# at run time: SET_INPUT_SHAPER SHAPER_TYPE_{up}={value} SHAPER_FREQ_{up}={freq} DAMPING_RATIO_{up}={zeta}"
            );
        }
        (
            Firmware::Marlin,
            Runs::Type {
                frequency_hz,
                damping,
                ..
            },
        ) => {
            let _ = writeln!(
                out,
                "M593 {up} F{} D{}",
                plain_decimal(frequency_hz, FREQUENCY_DECIMALS),
                plain_decimal(damping, ARGUMENT_DECIMALS)
            );
        }
        (Firmware::KlipperFork, _) => {
            let a: Vec<String> = imps.iter().map(|i| format!("{:.9}", i.amplitude)).collect();
            let t: Vec<String> = imps.iter().map(|i| format!("{:.9}", i.time)).collect();
            let _ = writeln!(
                out,
                "# For a Klipper fork with custom shapers (dmbutyugin/klipper)"
            );
            let _ = writeln!(out, "[input_shaper]");
            let _ = writeln!(out, "shaper_type_{x}: custom");
            let _ = writeln!(out, "shaper_a_{x}: {}", a.join(", "));
            let _ = writeln!(out, "shaper_t_{x}: {}", t.join(", "));
        }
        (Firmware::Rrf, _) => {
            let h: Vec<String> = imps[..imps.len() - 1]
                .iter()
                .map(|i| format!("{:.7}", i.amplitude))
                .collect();
            let t: Vec<String> = imps[1..].iter().map(|i| format!("{:.7}", i.time)).collect();
            let _ = writeln!(
                out,
                "; RepRapFirmware 3.6 or later: H = amplitudes of all impulses but the last, T = delays [s] of all impulses but the first"
            );
            let _ = writeln!(out, "M593 P\"custom\" H{} T{}", h.join(":"), t.join(":"));
        }
        (Firmware::Rrf35, _) => {
            let mut sum = 0.0;
            let h: Vec<String> = imps[..imps.len() - 1]
                .iter()
                .map(|i| {
                    sum += i.amplitude;
                    format!("{sum:.7}")
                })
                .collect();
            let t: Vec<String> = imps
                .windows(2)
                .map(|w| format!("{:.7}", w[1].time - w[0].time))
                .collect();
            let _ = writeln!(
                out,
                "; RepRapFirmware 3.4/3.5: H = cumulative amplitudes of all impulses but the last, T = durations [s] between consecutive impulses"
            );
            let _ = writeln!(out, "M593 P\"custom\" H{} T{}", h.join(":"), t.join(":"));
        }
        (Firmware::Klipper | Firmware::Marlin, Runs::Impulses) => {
            return Err(refused(firmware, "it runs no custom impulses".into()))
        }
    }
    Ok(out)
}
