//! `marlin`: Marlin's `M593 [X|Y] F<Hz> D<zeta>` (docs/firmware.md).

use std::f64::consts::PI;
use std::fmt::Write;

use super::format::ExportError;
use super::provenance;
use crate::firmware::Axis;
use crate::Design;

/// Marlin's `M593` line for a ZV shaper: the only shaper `M593` runs is ZV
/// (two impulses `1/(1+K)`, `K/(1+K)` in 1/128 steps, the echo half the
/// undamped period of `F` after the step: `firmware::marlin`), so a design
/// is written only if it is one; `F` and `D` are recovered from the
/// impulses (`K = A2/A1`, `zeta = L / sqrt(pi^2 + L^2)` with `L = -ln K`,
/// `F = 1 / (2 t2)`). Any other shaper is refused.
pub(crate) fn marlin(design: &Design, axis: Axis) -> Result<String, ExportError> {
    let imps = design.shaper.impulses();
    let reject = |reason: String| -> ExportError {
        ExportError::Firmware {
            firmware: "Marlin's M593",
            reason,
        }
    };
    let [a, b] = imps else {
        return Err(reject(format!(
            "it runs only ZV (two impulses); this shaper has {} (use `format` = c or json with your own code)",
            imps.len()
        )));
    };
    let k = b.amplitude / a.amplitude;
    if !(a.amplitude > 0.0 && k > 0.0 && k <= 1.0) {
        return Err(reject(format!(
            "a ZV shaper has positive amplitudes with A2/A1 in (0, 1]; here {} and {}",
            a.amplitude, b.amplitude
        )));
    }
    let l = -k.ln();
    // Equal amplitudes give l = -0.0; print them as damping 0, not -0.
    let zeta = if l > 0.0 {
        l / (PI * PI + l * l).sqrt()
    } else {
        0.0
    };
    // Marlin's delay is half the undamped period of F.
    let frequency = 1.0 / (2.0 * b.time);
    let mut out = String::new();
    let _ = writeln!(out, "; {}", provenance(design));
    let _ = writeln!(
        out,
        "; Marlin 2.1.2 or later with INPUT_SHAPING_{}: ZV at F Hz, damping D",
        axis.key().to_ascii_uppercase()
    );
    let _ = writeln!(
        out,
        "M593 {} F{frequency:.4} D{zeta:.6}",
        axis.key().to_ascii_uppercase()
    );
    Ok(out)
}
