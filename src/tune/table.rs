//! The tune result as a table for people: the peaks, every candidate with its
//! measures, the recommendation and the firmware's configuration lines.

use std::fmt::Write;

use crate::firmware::Axis;
use crate::tune::firmware::{candidate_config, Firmware};
use crate::tune::result::{Candidate, TuneResult};

/// One candidate row: name, frequency, vibrations (reference and centroid
/// clock), smoothing, max_accel and duration.
fn row(out: &mut String, c: &Candidate) {
    let frequency = c
        .frequency_hz
        .map_or_else(|| "-".to_string(), |f| format!("{f:.1}"));
    let _ = writeln!(
        out,
        "  {:<8} {:>8} {:>8.2} {:>8.2} {:>10.4} {:>10.0} {:>9.2}",
        c.name,
        frequency,
        100.0 * c.vibrations,
        100.0 * c.vibrations_centroid,
        c.smoothing_mm,
        c.max_accel_mm_s2,
        1000.0 * c.duration_s
    );
}

/// The table of `result` with the configuration lines of its recommendation
/// on `firmware` for `axis`. When the firmware cannot run a custom shaper that
/// beats the fixed pick, the lines a firmware that can (the Klipper fork) are
/// shown as well.
pub fn render(result: &TuneResult, firmware: Firmware, axis: Axis) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "peaks:");
    let _ = writeln!(
        out,
        "  {:>10} {:>8} {:>8} {:>12}",
        "freq Hz", "damping", "±", "height"
    );
    if result.peaks.is_empty() {
        let _ = writeln!(out, "  (none identified)");
    }
    for p in &result.peaks {
        let _ = writeln!(
            out,
            "  {:>10.2} {:>8.4} {:>8.4} {:>12.4e}",
            p.frequency_hz, p.damping, p.damping_uncertainty, p.height
        );
    }
    let _ = writeln!(out);
    let _ = writeln!(out, "candidates:");
    let _ = writeln!(
        out,
        "  {:<8} {:>8} {:>8} {:>8} {:>10} {:>10} {:>9}",
        "shaper", "freq Hz", "vibr %", "V_c %", "smooth mm", "max_accel", "dur ms"
    );
    for c in &result.candidates {
        row(&mut out, c);
    }
    let _ = writeln!(out);
    let recommended = result.recommendation();
    let _ = writeln!(
        out,
        "fixed pick (reference rule): {}{}",
        result.fixed_pick.name,
        result
            .fixed_pick
            .frequency_hz
            .map_or_else(String::new, |f| format!(" at {f:.1} Hz"))
    );
    let _ = write!(out, "recommended: {}", result.recommended);
    if let (Some(cmp), "custom") = (&result.comparison, result.recommended.as_str()) {
        let _ = write!(
            out,
            " ({:.0} % of the fixed pick's smoothing, {:.0} % of its V_c)",
            100.0 * cmp.smoothing_ratio,
            100.0 * cmp.vibrations_centroid_ratio
        );
    }
    let _ = writeln!(out);
    let _ = writeln!(out);
    let _ = writeln!(out, "config ({firmware}, axis {axis}):");
    match candidate_config(firmware, axis, recommended) {
        Ok(lines) => out.push_str(&lines),
        Err(e) => {
            let _ = writeln!(out, "  ({e})");
        }
    }
    let custom_wins = result.comparison.is_some_and(|c| c.dominates);
    if let (Some(custom), true, false) = (&result.custom, custom_wins, firmware.runs_custom()) {
        if let Ok(lines) = candidate_config(Firmware::KlipperFork, axis, custom) {
            let _ = writeln!(out);
            let _ = writeln!(out, "the custom shaper, for a firmware that runs it:");
            out.push_str(&lines);
        }
    }
    out
}
