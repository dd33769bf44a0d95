//! A tune as a table for people: per axis the datasets, the peaks, every
//! candidate with its measures (the reference vibrations also with the
//! machine's frequencies drifted either way), the custom front with its
//! indices, what each firmware gets; then one configuration to paste,
//! alternatives commented.

use std::fmt::Write;

use crate::tune::config::comment_mark;
use crate::tune::firmware::Firmware;
use crate::tune::measured::Measured;
use crate::tune::report::{AxisTune, TuneReport};
use crate::tune::result::{Candidate, CandidateKind, TuneResult};

/// The kind column.
fn kind(c: &Candidate) -> &'static str {
    match c.kind {
        CandidateKind::Fixed => "fixed",
        CandidateKind::Mainline => "tuned",
        CandidateKind::Custom => "custom",
        CandidateKind::Pareto => "front",
        CandidateKind::Marlin => "marlin",
    }
}

/// The candidates' column headings (after the name columns).
const HEADINGS: [&str; 9] = [
    "freq Hz",
    "zeta",
    "vibr %",
    "-drift",
    "+drift",
    "V_c %",
    "smooth mm",
    "max_accel",
    "dur ms",
];

/// One candidate row after its name columns: frequency, damping,
/// vibrations (reference, at -drift and +drift, centroid clock),
/// smoothing, max_accel and duration.
fn measures(c: &Candidate) -> String {
    let frequency = c
        .frequency_hz
        .map_or_else(|| "-".to_string(), |f| format!("{f:.2}"));
    format!(
        "{:>7} {:>6.3} {:>7.2} {:>7.2} {:>7.2} {:>7.2} {:>9.4} {:>9.0} {:>6.2}",
        frequency,
        c.damping,
        100.0 * c.vibrations,
        100.0 * c.vibrations_drift[0],
        100.0 * c.vibrations_drift[1],
        100.0 * c.vibrations_centroid,
        c.smoothing_mm,
        c.max_accel_mm_s2,
        1000.0 * c.duration_s
    )
}

fn headings() -> String {
    let h = HEADINGS;
    format!(
        "{:>7} {:>6} {:>7} {:>7} {:>7} {:>7} {:>9} {:>9} {:>6}",
        h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]
    )
}

fn datasets(out: &mut String, measured: &Measured) {
    let _ = writeln!(out, "datasets:");
    for (name, n) in measured.dataset_names.iter().zip(&measured.normalisation) {
        let _ = writeln!(out, "  {name} ({})", n.describe());
    }
    let _ = writeln!(out);
}

/// Peaks, candidates, the custom front, the fixed pick and the recommendation.
fn body(out: &mut String, result: &TuneResult) {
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
            "  {:>10.2} {:>8.4} {:>8.4} {:>12.4e}{}",
            p.frequency_hz,
            p.damping,
            p.damping_uncertainty,
            p.height,
            if p.possibly_several {
                "  possibly several modes (closer than 3 bins, or a shoulder)"
            } else {
                ""
            }
        );
    }
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "candidates (vibr % at -drift and +drift: the machine's frequencies lower and higher):"
    );
    let _ = writeln!(out, "  {:<6} {:<20} {}", "kind", "shaper", headings());
    for c in &result.candidates {
        let _ = writeln!(out, "  {:<6} {:<20} {}", kind(c), c.name, measures(c));
    }
    if !result.pareto.is_empty() {
        let _ = writeln!(out);
        let _ = writeln!(
            out,
            "custom front (--point K prints point K's configuration):"
        );
        let _ = writeln!(out, "  {:>3} {:>8} {}", "K", "impulses", headings());
        for (k, c) in result.pareto.iter().enumerate() {
            let _ = writeln!(
                out,
                "  {:>3} {:>8} {}",
                k + 1,
                c.shaper.impulses.len(),
                measures(c)
            );
        }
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
        let c = &result.candidates[r.index];
        let at = c
            .frequency_hz
            .map_or_else(String::new, |f| format!("{f:.2} Hz"));
        let _ = writeln!(
            out,
            "  {:<13} {:<6} {:<20} {at:>9}  {verdict}",
            r.firmware.name(),
            kind(c),
            c.name
        );
    }
    let _ = writeln!(out);
}

/// Where the paste goes.
fn destination(firmware: Firmware) -> &'static str {
    match firmware {
        Firmware::Klipper | Firmware::KlipperFork => "printer.cfg",
        Firmware::Rrf | Firmware::Rrf35 => "config.g",
        Firmware::Marlin => "the start G-code, or send it and save with M500",
    }
}

/// What a configured candidate that is not the recommendation leaves
/// compared with it, as a comment (Marlin's ZV, a chosen front point).
fn compared(firmware: Firmware, shown: &Candidate, result: &TuneResult) -> String {
    let rec = result.recommendation();
    if std::ptr::eq(shown, rec) {
        return String::new();
    }
    let name = |c: &Candidate| match c.frequency_hz {
        Some(f) => format!("{} at {f:.1} Hz", c.name),
        None => c.name.clone(),
    };
    let mark = comment_mark(firmware);
    let mut out = format!(
        "{mark} {} leaves {:.2} % of the vibrations (V_c {:.2} %) at {:.4} mm smoothing; the recommendation, {}, leaves {:.2} % (V_c {:.2} %) at {:.4} mm",
        name(shown),
        100.0 * shown.vibrations,
        100.0 * shown.vibrations_centroid,
        shown.smoothing_mm,
        name(rec),
        100.0 * rec.vibrations,
        100.0 * rec.vibrations_centroid,
        rec.smoothing_mm
    );
    if let Some(why) = &rec.config_problem {
        let _ = write!(out, "; {why}");
    }
    out.push('\n');
    out
}

fn axis_heading(a: &AxisTune) -> String {
    match a.axis {
        Some(x) => format!("== axis {x} =="),
        None => "== axis unknown ==".to_string(),
    }
}

/// The table of a tune: each axis, the shared shaper if any, and the one
/// configuration to paste for [`TuneReport::firmware`].
pub fn render(report: &TuneReport) -> String {
    let mut out = String::new();
    let several = report.axes.len() > 1;
    for a in &report.axes {
        if several {
            let _ = writeln!(out, "{}", axis_heading(a));
        }
        datasets(&mut out, &a.measured);
        body(&mut out, &a.result);
        let _ = writeln!(out);
    }
    if let Some(s) = &report.shared {
        let _ = writeln!(
            out,
            "== shared: one shaper for every axis, designed for the worst case over their spectra =="
        );
        body(&mut out, &s.result);
        if !s.per_axis.is_empty() {
            let _ = writeln!(out, "each axis with the configured shaper:");
            for (axis, m) in &s.per_axis {
                let _ = writeln!(
                    out,
                    "  axis {axis}: vibrations {:.2} %, V_c {:.2} %, smoothing {:.4} mm",
                    100.0 * m.vibrations,
                    100.0 * m.vibrations_centroid,
                    m.smoothing_mm
                );
            }
        }
        let _ = writeln!(out);
    }
    let axes: Vec<String> = report
        .axes
        .iter()
        .filter_map(|a| a.axis.map(|x| x.to_string()))
        .collect();
    match (&report.config, report.firmware) {
        (Ok(text), Some(firmware)) => {
            let _ = writeln!(
                out,
                "config ({firmware}, axis {}; paste into {}):",
                axes.join(" and "),
                destination(firmware)
            );
            let results: Vec<&TuneResult> = match &report.shared {
                Some(s) => vec![&s.result],
                None => report.axes.iter().map(|a| &a.result).collect(),
            };
            out.push_str(text);
            for r in results {
                if let Ok(shown) = report.configured_of(r) {
                    out.push_str(&compared(firmware, shown, r));
                }
            }
            out.push_str(&report.alternatives());
        }
        (Err(why), firmware) => {
            let _ = writeln!(
                out,
                "config ({}): withheld: {why}",
                Firmware::choice_name(firmware)
            );
        }
        // A paste is only ever made for one firmware.
        (Ok(_), None) => {}
    }
    out
}
