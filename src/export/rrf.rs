//! `rrf`: a RepRapFirmware `M593 P"custom"` line (docs/firmware.md).

use super::format::ExportError;
use super::provenance;

use crate::Design;
use std::fmt::Write;

use crate::firmware::limits::RRF_MAX_IMPULSES;
use crate::firmware::rrf::{custom_line, custom_line_35};

/// A RepRapFirmware 3.6+ `M593 P"custom"` command: `H` lists the amplitudes of
/// every impulse but the last (RRF sets the last to 1 minus their sum) and `T`
/// the delays of every impulse but the first, in seconds.
pub(crate) fn rrf(design: &Design) -> Result<String, ExportError> {
    let imps = design.shaper.impulses();
    if imps.len() > RRF_MAX_IMPULSES {
        return Err(ExportError::Firmware {
            firmware: "RepRapFirmware 3.6",
            reason: format!(
                "it accepts at most {RRF_MAX_IMPULSES} impulses, this shaper has {}",
                imps.len()
            ),
        });
    }
    if imps.len() < 2 {
        return Err(ExportError::Firmware {
            firmware: "RepRapFirmware 3.6",
            reason: "a custom shaper needs at least two impulses".into(),
        });
    }
    let head: f64 = imps[..imps.len() - 1].iter().map(|i| i.amplitude).sum();
    if head >= 1.0 {
        return Err(ExportError::Firmware {
            firmware: "RepRapFirmware 3.6",
            reason: format!(
                "the amplitudes of all impulses but the last must sum to less than 1, here {head}"
            ),
        });
    }
    let mut out = String::new();
    let _ = writeln!(out, "; {}", provenance(design));
    let _ = writeln!(
        out,
        "; RepRapFirmware 3.6 or later: H = amplitudes of all impulses but the last (the last is 1 - their sum), T = delays [s] of all impulses but the first"
    );
    if imps.iter().any(|i| i.amplitude < 0.0) {
        let _ = writeln!(
            out,
            "; note: negative amplitudes; check that your firmware build accepts them"
        );
    }
    let _ = writeln!(out, "{}", custom_line(imps));
    Ok(out)
}

/// A RepRapFirmware 3.4/3.5 `M593 P"custom"` command: there `H` lists the
/// *cumulative* amplitudes `A_1 + ... + A_k` of every impulse but the last
/// (the last completes the sum to 1) and `T` the *durations* between
/// consecutive impulses, in seconds; at most 5 impulses.
pub(crate) fn rrf35(design: &Design) -> Result<String, ExportError> {
    let imps = design.shaper.impulses();
    let reject = |reason: String| -> ExportError {
        ExportError::Firmware {
            firmware: "RepRapFirmware 3.4/3.5",
            reason,
        }
    };
    if imps.len() > RRF_MAX_IMPULSES {
        return Err(reject(format!(
            "it accepts at most {RRF_MAX_IMPULSES} impulses, this shaper has {}",
            imps.len()
        )));
    }
    if imps.len() < 2 {
        return Err(reject("a custom shaper needs at least two impulses".into()));
    }
    let mut out = String::new();
    let _ = writeln!(out, "; {}", provenance(design));
    let _ = writeln!(
        out,
        "; RepRapFirmware 3.4/3.5: H = cumulative amplitudes of all impulses but the last (the last completes 1), T = durations [s] between consecutive impulses"
    );
    let _ = writeln!(out, "{}", custom_line_35(imps));
    Ok(out)
}
