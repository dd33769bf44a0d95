//! `klipper-fork`: `shaper_a`/`shaper_t` lines for the Klipper fork with
//! custom shapers; `klipper` (alias `klipper-mainline`): mainline Klipper's
//! closest fixed family with what it loses against the design
//! (docs/firmware.md).

use super::format::ExportError;
use super::provenance;

use crate::firmware::klipper::{worst_in_region, MainlineComparison, CLOSE_FRACTION};
use crate::firmware::limits::{
    FORK_MAX_DURATION as KLIPPER_MAX_DURATION, FORK_MAX_IMPULSES,
    FORK_MIN_AMPLITUDE as KLIPPER_MIN_AMPLITUDE, FORK_MIN_DURATION as KLIPPER_MIN_DURATION,
};
use crate::firmware::Axis;
use crate::Design;
use std::fmt::Write;

/// `[input_shaper]` lines with `shaper_type_x: custom`, `shaper_a_x` and
/// `shaper_t_x` (times in seconds), as read by the Klipper fork that accepts
/// custom shapers (dmbutyugin/klipper, see `docs/firmware.md`), and the
/// equivalent `SET_INPUT_SHAPER` command as a comment. A shaper the fork
/// refuses or truncates (more than [`FORK_MAX_IMPULSES`] impulses, a tiny
/// amplitude, a duration outside 0.001 to 0.2 s) is an
/// [`ExportError::Firmware`].
pub(crate) fn klipper_fork(design: &Design, axis: Axis) -> Result<String, ExportError> {
    let x = axis.key();
    let imps = design.shaper.impulses();
    let reject = |reason: String| ExportError::Firmware {
        firmware: "the Klipper fork",
        reason,
    };
    if imps.len() > FORK_MAX_IMPULSES {
        return Err(reject(format!(
            "it runs at most {FORK_MAX_IMPULSES} impulses, this shaper has {}",
            imps.len()
        )));
    }
    if let Some((k, i)) = imps
        .iter()
        .enumerate()
        .find(|(_, i)| i.amplitude.abs() < KLIPPER_MIN_AMPLITUDE)
    {
        return Err(reject(format!(
            "impulse {} has amplitude {:.2e}; every |A| must be at least {KLIPPER_MIN_AMPLITUDE}",
            k + 1,
            i.amplitude
        )));
    }
    let d = design.shaper.duration();
    if imps.len() > 1 && d < KLIPPER_MIN_DURATION {
        return Err(reject(format!(
            "its duration {d:.6} s is below {KLIPPER_MIN_DURATION} s"
        )));
    }
    if d > KLIPPER_MAX_DURATION {
        return Err(reject(format!(
            "its duration {d:.6} s is above {KLIPPER_MAX_DURATION} s"
        )));
    }
    let a: Vec<String> = imps.iter().map(|i| format!("{:?}", i.amplitude)).collect();
    let t: Vec<String> = imps.iter().map(|i| format!("{:?}", i.time)).collect();
    let mut out = String::new();
    let _ = writeln!(out, "# {}", provenance(design));
    let _ = writeln!(
        out,
        "# For a Klipper fork with custom shapers (dmbutyugin/klipper), axis {}.",
        x.to_ascii_uppercase()
    );
    let _ = writeln!(out, "[input_shaper]");
    let _ = writeln!(out, "shaper_type_{x}: custom");
    let _ = writeln!(out, "shaper_a_{x}: {}", a.join(", "));
    let _ = writeln!(out, "shaper_t_{x}: {}", t.join(", "));
    let up = x.to_ascii_uppercase();
    let _ = writeln!(
        out,
        "# at run time: SET_INPUT_SHAPER SHAPER_TYPE_{up}=custom SHAPER_A_{up}={} SHAPER_T_{up}={}",
        a.join(","),
        t.join(",")
    );
    Ok(out)
}

/// Mainline Klipper's lines for the closest fixed family of `comparison`
/// (see [`MainlineComparison::of`](crate::firmware::klipper::MainlineComparison::of)), preceded by comments
/// that compare every family with the design: worst V over the spec's region,
/// V at the model, I(limit), duration and certificate. When no family is
/// close the lines are written commented out, so that pasting the output
/// does not configure a shaper far from the design.
pub fn klipper_mainline(design: &Design, comparison: &MainlineComparison, axis: Axis) -> String {
    let x = axis.key();
    let c = comparison.closest();
    let limit = comparison.limit;
    let [lo, hi] = comparison.region;
    let mut out = String::new();
    let _ = writeln!(out, "# {}", provenance(design));
    let _ = writeln!(
        out,
        "# Mainline Klipper (fixed families only), axis {}: each family at {} Hz, damping_ratio {}, held to the design's spec;",
        x.to_ascii_uppercase(),
        comparison.frequency_hz,
        comparison.damping
    );
    let _ = writeln!(
        out,
        "# max |dV|: the largest difference from the design's curve over ratio {lo:.4} to {hi:.4} (the design's I({limit})) and at its pinned zeros."
    );
    let _ = writeln!(
        out,
        "# {:<9} {:>13} {:>20} {:>11} {:>9} {:>10}  certificate",
        "shaper",
        "duration [ms]",
        format!("worst V (limit {limit})"),
        "V at model",
        format!("I({limit})"),
        "max |dV|"
    );
    let row = |out: &mut String,
               name: &str,
               s: &crate::shaper::Shaper,
               cert: &crate::certify::Certificate,
               worst: Option<f64>,
               at_model: f64,
               distance: Option<f64>| {
        let worst = worst.map_or_else(|| "-".to_string(), |w| format!("{w:.6}"));
        let distance = distance.map_or_else(|| "-".to_string(), |d| format!("{d:.3e}"));
        let verdict = if cert.passed {
            "PASSED".to_string()
        } else {
            format!("FAILED (max excess {:.3e})", cert.max_excess)
        };
        let _ = writeln!(
            out,
            "# {name:<9} {:>13.3} {worst:>20} {at_model:>11.3e} {:>9.4} {distance:>10}  {verdict}",
            1e3 * s.duration(),
            cert.insensitivity.width,
        );
    };
    row(
        &mut out,
        "design",
        &design.shaper,
        &design.certificate,
        worst_in_region(&design.certificate),
        comparison.design_at_model,
        None,
    );
    for m in &comparison.candidates {
        row(
            &mut out,
            m.family.name(),
            &m.shaper,
            &m.certificate,
            m.worst,
            m.at_model,
            Some(m.distance),
        );
    }
    for (family, why) in &comparison.left_out {
        let _ = writeln!(out, "# {:<9} left out: {why}", family.name());
    }
    let prefix = if comparison.is_close() {
        let _ = writeln!(
            out,
            "# Closest: {}, within {:.1} % of the limit of the design's curve (close: within {:.0} %).",
            c.family,
            100.0 * c.distance / limit,
            100.0 * CLOSE_FRACTION,
        );
        ""
    } else {
        let _ = writeln!(
            out,
            "# No mainline family is close to this design: the nearest, {}, is {:.0} % of the limit away from its curve (close: within {:.0} %); the lines below are commented out; the Klipper fork with custom shapers runs the design itself (format `klipper-fork`).",
            c.family,
            100.0 * c.distance / limit,
            100.0 * CLOSE_FRACTION
        );
        "# "
    };
    let _ = writeln!(out, "{prefix}[input_shaper]");
    let _ = writeln!(out, "{prefix}shaper_type_{x}: {}", c.family);
    let _ = writeln!(out, "{prefix}shaper_freq_{x}: {}", comparison.frequency_hz);
    let _ = writeln!(out, "{prefix}damping_ratio_{x}: {}", comparison.damping);
    out
}
