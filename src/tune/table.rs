//! The tune result as a table for people: the peaks, every candidate with its
//! measures (the reference vibrations also with the machine's frequencies
//! drifted either way), what each firmware gets, and the configuration lines
//! of the chosen firmware's recommendation.

use std::fmt::Write;

use crate::firmware::Axis;
use crate::tune::config::candidate_config;
use crate::tune::firmware::Firmware;
use crate::tune::result::{Candidate, CandidateKind, TuneResult};

/// The kind column.
fn kind(c: &Candidate) -> &'static str {
    match c.kind {
        CandidateKind::Fixed => "fixed",
        CandidateKind::Mainline => "tuned",
        CandidateKind::Custom => "custom",
        CandidateKind::Pareto => "front",
    }
}

/// One candidate row: kind, name, frequency, damping, vibrations (reference,
/// at -drift and +drift, centroid clock), smoothing, max_accel and duration.
fn row(out: &mut String, c: &Candidate) {
    let frequency = c
        .frequency_hz
        .map_or_else(|| "-".to_string(), |f| format!("{f:.2}"));
    let _ = writeln!(
        out,
        "  {:<6} {:<20} {:>7} {:>6.3} {:>7.2} {:>7.2} {:>7.2} {:>7.2} {:>9.4} {:>9.0} {:>6.2}",
        kind(c),
        c.name,
        frequency,
        c.damping,
        100.0 * c.vibrations,
        100.0 * c.vibrations_drift[0],
        100.0 * c.vibrations_drift[1],
        100.0 * c.vibrations_centroid,
        c.smoothing_mm,
        c.max_accel_mm_s2,
        1000.0 * c.duration_s
    );
}

/// The table of `result` with the configuration lines of its recommendation
/// on `firmware` for `axis`.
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
    let _ = writeln!(
        out,
        "candidates (vibr % at -drift and +drift: the machine's frequencies lower and higher):"
    );
    let _ = writeln!(
        out,
        "  {:<6} {:<20} {:>7} {:>6} {:>7} {:>7} {:>7} {:>7} {:>9} {:>9} {:>6}",
        "kind",
        "shaper",
        "freq Hz",
        "zeta",
        "vibr %",
        "-drift",
        "+drift",
        "V_c %",
        "smooth mm",
        "max_accel",
        "dur ms"
    );
    for c in &result.candidates {
        row(&mut out, c);
    }
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "fixed pick (reference rule): {}{}",
        result.fixed_pick.name,
        result
            .fixed_pick
            .frequency_hz
            .map_or_else(String::new, |f| format!(" at {f:.1} Hz"))
    );
    let _ = writeln!(out, "what each firmware gets:");
    for r in &result.recommendations {
        let verdict = if r.comparison.dominates {
            format!(
                "beats the fixed pick: {:.0} % of its V_c, {:.0} % of its smoothing",
                100.0 * r.comparison.vibrations_centroid_ratio,
                100.0 * r.comparison.smoothing_ratio
            )
        } else {
            "nothing it runs beats the fixed pick by the rule".to_string()
        };
        let _ = writeln!(
            out,
            "  {:<13} {:<20} {verdict}",
            r.firmware.name(),
            result.candidates[r.index].name
        );
    }
    let _ = writeln!(out);
    let recommended = result.recommendation();
    let _ = writeln!(out, "recommended for {firmware}: {}", recommended.name);
    let _ = writeln!(out);
    let _ = writeln!(out, "config ({firmware}, axis {axis}):");
    match candidate_config(firmware, axis, recommended) {
        Ok(lines) => out.push_str(&lines),
        Err(e) => {
            let _ = writeln!(out, "  ({e})");
        }
    }
    out
}
